"""
Snapshots of the sample topics' messages, their exact CDR bytes, and back.

A message handed over in one process belongs to its publisher, which refills it for
the next sample; whoever keeps it past the hand-over (the in-process recorder, the
DDS outbox of the realtime path) takes a *snapshot*: a tuple of its values, taken in
about a microsecond on the sample thread.  A writer thread turns the snapshot into
the CDR bytes rosbag2 and DDS carry (little-endian CDR with its 4-byte encapsulation
header, padding zeroed), with one ``struct`` format per message shape, built once and
cached: a few microseconds a message where rosbags' serializer takes about ten.  The
bytes equal rosbags' serialization of the same message and what a raw DDS
subscription receives (test/test_sample_path_codecs.py checks both, over random
messages); :meth:`Codec.rosbags` gives the rosbags message for that check.

``CODECS`` holds the codec of each sample type of core/loop/graph.py; any other type
(diagnostics, parameter events, strings) goes through nodes/sample_path/generic.py
(``rclpy.serialize_message`` on the publishing thread, a rosbags round trip on the
writer thread, which zeroes the padding ``serialize_message`` leaves uninitialised).

:meth:`Codec.decode` is the way back, bytes to snapshot, for the bag reader
(bag/reader.py): a few microseconds a message where rosbags' deserializer takes
thirty, so a run's summary reads its bag in a fraction of a second.  No rclpy here:
a snapshot reads an rclpy message's fields by name.
"""

import struct

from . import messages as rb

_TS = rb.TYPESTORE
#: The encapsulation header of little-endian plain CDR (CDR_LE, options 0).
CDR_LE = b'\x00\x01\x00\x00'


class _Layout:
    """
    Build a struct format for one message shape, CDR alignment by offset.

    ``kinds`` says what each packed value is: ``leaf`` (a value of the snapshot),
    ``len`` (a string length or sequence count, fixed by the shape) or ``str`` (a
    string with its NUL).
    """

    def __init__(self):
        self.parts = ['<']
        self.off = 0
        self.kinds = []

    def align(self, n):
        pad = (-self.off) % n
        if pad:
            self.parts.append(f'{pad}x')
            self.off += pad

    def prim(self, code, size, kind='leaf'):
        self.align(size)
        self.parts.append(code)
        self.off += size
        self.kinds.append(kind)

    def count(self):
        """Add a sequence's element count."""
        self.prim('I', 4, 'len')

    def string(self, nbytes):
        """Add a string of ``nbytes`` encoded bytes: length (with NUL), bytes, NUL."""
        self.prim('I', 4, 'len')
        self.parts.append(f'{nbytes + 1}s')
        self.off += nbytes + 1
        self.kinds.append('str')

    def f64seq(self, n):
        self.count()
        if n:
            self.align(8)
            self.parts.append(f'{n}d')
            self.off += 8 * n
            self.kinds.extend(['leaf'] * n)

    def bytes_seq(self, n):
        self.count()
        self.parts.append(f'{n}s')
        self.off += n
        self.kinds.append('leaf')

    def struct(self):
        return _Shape(struct.Struct(''.join(self.parts)), tuple(self.kinds))


class _Shape:
    """One message shape: its struct and what each of its values is (_Layout.kinds)."""

    __slots__ = ('st', 'kinds', 'size', 'pack', 'unpack_from', 'fixed', 'strings')

    def __init__(self, st, kinds):
        self.st = st
        self.kinds = kinds
        self.size = st.size
        self.pack = st.pack
        self.unpack_from = st.unpack_from
        self.fixed = [i for i, k in enumerate(kinds) if k == 'len']
        self.strings = [i for i, k in enumerate(kinds) if k == 'str']


class _Cursor:
    """Read little-endian CDR from a message's bytes, aligned by offset (ValueError if short)."""

    _I = struct.Struct('<i')
    _U = struct.Struct('<I')
    _D = struct.Struct('<d')

    def __init__(self, data):
        data = memoryview(data)
        if len(data) < 4 or bytes(data[:2]) != b'\x00\x01':
            raise ValueError('not little-endian plain CDR')
        self.buf = data[4:]
        self.off = 0

    def _take(self, st, size):
        pad = (-self.off) % size
        start = self.off + pad
        end = start + size
        if end > len(self.buf):
            raise ValueError('message ends early')
        self.off = end
        return st.unpack_from(self.buf, start)[0]

    def i32(self):
        return self._take(self._I, 4)

    def u32(self):
        return self._take(self._U, 4)

    def f64(self):
        return self._take(self._D, 8)

    def string(self):
        n = self.u32()
        if n < 1 or self.off + n > len(self.buf):
            raise ValueError('bad string length')
        raw = bytes(self.buf[self.off:self.off + n - 1])
        self.off += n
        return raw

    def f64seq(self):
        n = self.u32()
        if not n:
            return ()
        pad = (-self.off) % 8
        start = self.off + pad
        end = start + 8 * n
        if end > len(self.buf):
            raise ValueError('sequence ends early')
        self.off = end
        return struct.unpack_from(f'<{n}d', self.buf, start)

    def bytes_seq(self):
        n = self.u32()
        if self.off + n > len(self.buf):
            raise ValueError('sequence ends early')
        raw = bytes(self.buf[self.off:self.off + n])
        self.off += n
        return raw

    def header(self):
        return (self.i32(), self.u32(), self.string())


def _header_layout(lay, frame):
    lay.prim('i', 4)
    lay.prim('I', 4)
    lay.string(len(frame))


def _f64(values):
    return rb._f64(values)


class Codec:
    """A message type's snapshot (publishing thread) and CDR bytes (writer thread)."""

    typename = ''

    def __init__(self):
        self._structs = {}

    def snapshot(self, msg):
        """Return the message's values as a tuple (the message may be refilled after)."""
        raise NotImplementedError

    def cdr(self, snap):
        """Return the CDR bytes (encapsulation header included) of a snapshot."""
        key, values = self._flat(snap)
        st = self._structs.get(key)
        if st is None:
            st = self._structs[key] = self._layout(snap)
        return CDR_LE + st.pack(*values)

    def rosbags(self, snap):
        """Return the rosbags message of a snapshot (the reference for the bytes)."""
        raise NotImplementedError

    def decode(self, data):
        """Return the snapshot of a message's CDR bytes (ValueError if they are not one)."""
        return self._decode(_Cursor(data))

    def decode_many(self, raws):
        """
        Return the snapshots of many messages' bytes (None for one that is not one).

        The messages of one shape (a topic's, nearly always) are unpacked with that
        shape's struct, the first of each length decoded in full to learn it: a
        microsecond or two a message.  A message whose lengths and counts differ from
        its shape's is decoded in full; one that is not a message of the type gives None.
        """
        shapes = {}
        out = []
        for raw in raws:
            entry = shapes.get(len(raw))
            if entry is None:
                snap = self._try_decode(raw)
                if snap is not None:
                    key, values = self._flat(snap)
                    shape = self._structs.get(key) or self._layout(snap)
                    self._structs[key] = shape
                    shapes[len(raw)] = (shape, values, _builder(snap, shape.kinds))
                out.append(snap)
                continue
            shape, ref, build = entry
            snap = None
            if len(raw) == 4 + shape.size and raw[:2] == b'\x00\x01':
                values = shape.unpack_from(raw, 4)
                if all(values[i] == ref[i] for i in shape.fixed) and \
                        all(values[i][-1:] == b'\x00' for i in shape.strings):
                    snap = build(values)
            out.append(snap if snap is not None else self._try_decode(raw))
        return out

    def _try_decode(self, raw):
        try:
            return self.decode(raw)
        except (ValueError, struct.error):
            return None


def _builder(template, kinds):
    """
    Return a function: a shape's unpacked struct values -> the snapshot they make.

    The snapshot's nesting of tuples is ``template``'s; each of its leaves is the next
    value that is not a length (``kinds``), strings without their NUL.  Built once per
    shape as one expression (as namedtuple builds its class), so a message costs one
    call instead of a walk of the nesting.
    """
    index = iter([f'v[{i}][:-1]' if k == 'str' else f'v[{i}]'
                  for i, k in enumerate(kinds) if k != 'len'])

    def expr(t):
        if isinstance(t, tuple):
            inner = ', '.join(expr(x) for x in t)
            return f'({inner},)' if len(t) == 1 else f'({inner})'
        return next(index)
    return eval(f'lambda v: {expr(template)}')  # noqa: S307 - built from indices only


# The snapshots read rosidl's slots (``_header``, ``_position``...) instead of the
# properties that wrap them: a property read is a Python call, and a snapshot makes
# ten to twenty of them (test/test_sample_path_codecs.py checks every field).
def _hdr(m):
    h = m._header
    s = h._stamp
    return s._sec, s._nanosec, h._frame_id.encode()


def _rb_header(s):
    return rb.Header(stamp=rb.Time(sec=s[0], nanosec=s[1]), frame_id=s[2].decode())


class JointStateCodec(Codec):
    """sensor_msgs/JointState."""

    typename = 'sensor_msgs/msg/JointState'

    def snapshot(self, m):
        return _hdr(m) + (tuple(n.encode() for n in m._name), tuple(m._position),
                          tuple(m._velocity), tuple(m._effort))

    def _flat(self, s):
        names = s[3]
        key = (len(s[2]), tuple(len(n) for n in names), len(s[4]), len(s[5]), len(s[6]))
        values = [s[0], s[1], len(s[2]) + 1, s[2], len(names)]
        for n in names:
            values += (len(n) + 1, n)
        for seq in (s[4], s[5], s[6]):
            values.append(len(seq))
            values.extend(seq)
        return key, values

    def _layout(self, s):
        lay = _Layout()
        _header_layout(lay, s[2])
        lay.count()
        for n in s[3]:
            lay.string(len(n))
        for seq in (s[4], s[5], s[6]):
            lay.f64seq(len(seq))
        return lay.struct()

    def _decode(self, c):
        head = c.header()
        names = tuple(c.string() for _ in range(c.u32()))
        return head + (names, c.f64seq(), c.f64seq(), c.f64seq())

    def rosbags(self, s):
        return rb.JointState(header=_rb_header(s), name=[n.decode() for n in s[3]],
                             position=_f64(s[4]), velocity=_f64(s[5]), effort=_f64(s[6]))


class FluidPressureCodec(Codec):
    """sensor_msgs/FluidPressure."""

    typename = 'sensor_msgs/msg/FluidPressure'

    def snapshot(self, m):
        return _hdr(m) + (m._fluid_pressure, m._variance)

    def _flat(self, s):
        return len(s[2]), [s[0], s[1], len(s[2]) + 1, s[2], s[3], s[4]]

    def _layout(self, s):
        lay = _Layout()
        _header_layout(lay, s[2])
        lay.prim('d', 8)
        lay.prim('d', 8)
        return lay.struct()

    def _decode(self, c):
        return c.header() + (c.f64(), c.f64())

    def rosbags(self, s):
        return rb.FluidPressure(header=_rb_header(s), fluid_pressure=s[3], variance=s[4])


class WrenchStampedCodec(Codec):
    """geometry_msgs/WrenchStamped."""

    typename = 'geometry_msgs/msg/WrenchStamped'

    def snapshot(self, m):
        w = m._wrench
        f, t = w._force, w._torque
        return _hdr(m) + (f._x, f._y, f._z, t._x, t._y, t._z)

    def _flat(self, s):
        return len(s[2]), [s[0], s[1], len(s[2]) + 1, s[2]] + list(s[3:9])

    def _layout(self, s):
        lay = _Layout()
        _header_layout(lay, s[2])
        for _ in range(6):
            lay.prim('d', 8)
        return lay.struct()

    def _decode(self, c):
        return c.header() + tuple(c.f64() for _ in range(6))

    def rosbags(self, s):
        return rb.WrenchStamped(header=_rb_header(s), wrench=rb.Wrench(
            force=rb.Vector3(x=s[3], y=s[4], z=s[5]),
            torque=rb.Vector3(x=s[6], y=s[7], z=s[8])))


def _layout_snap(m):
    layout = m._layout
    return (tuple((d._label.encode(), d._size, d._stride) for d in layout._dim),
            layout._data_offset)


def _layout_flat(snap, values):
    dims, offset = snap
    values.append(len(dims))
    for label, size, stride in dims:
        values += (len(label) + 1, label, size, stride)
    values.append(offset)
    return tuple(len(d[0]) for d in dims)


def _layout_layout(lay, snap):
    lay.count()
    for label, _, _ in snap[0]:
        lay.string(len(label))
        lay.prim('I', 4)
        lay.prim('I', 4)
    lay.prim('I', 4)


def _decode_layout(c):
    dims = tuple((c.string(), c.u32(), c.u32()) for _ in range(c.u32()))
    return (dims, c.u32())


def _rb_layout(snap):
    return rb.MultiArrayLayout(
        dim=[rb.MultiArrayDimension(label=lb.decode(), size=sz, stride=st)
             for lb, sz, st in snap[0]], data_offset=snap[1])


class Float64MultiArrayCodec(Codec):
    """std_msgs/Float64MultiArray (duty_cycle, controller_state)."""

    typename = 'std_msgs/msg/Float64MultiArray'

    def snapshot(self, m):
        return (_layout_snap(m), tuple(m._data))

    def _flat(self, s):
        values = []
        key = _layout_flat(s[0], values)
        values.append(len(s[1]))
        values.extend(s[1])
        return (key, len(s[1])), values

    def _layout(self, s):
        lay = _Layout()
        _layout_layout(lay, s[0])
        lay.f64seq(len(s[1]))
        return lay.struct()

    def _decode(self, c):
        return (_decode_layout(c), c.f64seq())

    def rosbags(self, s):
        return rb.Float64MultiArray(layout=_rb_layout(s[0]), data=_f64(s[1]))


class UInt8MultiArrayCodec(Codec):
    """std_msgs/UInt8MultiArray (valve_command)."""

    typename = 'std_msgs/msg/UInt8MultiArray'

    def snapshot(self, m):
        return (_layout_snap(m), bytes(m._data))

    def _flat(self, s):
        values = []
        key = _layout_flat(s[0], values)
        values += (len(s[1]), s[1])
        return (key, len(s[1])), values

    def _layout(self, s):
        lay = _Layout()
        _layout_layout(lay, s[0])
        lay.bytes_seq(len(s[1]))
        return lay.struct()

    def _decode(self, c):
        return (_decode_layout(c), c.bytes_seq())

    def rosbags(self, s):
        import numpy as np
        return rb.UInt8MultiArray(layout=_rb_layout(s[0]),
                                  data=np.frombuffer(s[1], dtype=np.uint8).copy())


class JointTrajectoryCodec(Codec):
    """trajectory_msgs/JointTrajectory (reference: one point)."""

    typename = 'trajectory_msgs/msg/JointTrajectory'

    def snapshot(self, m):
        points = tuple((tuple(p._positions), tuple(p._velocities), tuple(p._accelerations),
                        tuple(p._effort), p._time_from_start._sec, p._time_from_start._nanosec)
                       for p in m._points)
        return _hdr(m) + (tuple(n.encode() for n in m._joint_names), points)

    def _flat(self, s):
        names, points = s[3], s[4]
        values = [s[0], s[1], len(s[2]) + 1, s[2], len(names)]
        for n in names:
            values += (len(n) + 1, n)
        values.append(len(points))
        for p in points:
            for seq in p[:4]:
                values.append(len(seq))
                values.extend(seq)
            values += (p[4], p[5])
        key = (len(s[2]), tuple(len(n) for n in names),
               tuple(tuple(len(q) for q in p[:4]) for p in points))
        return key, values

    def _layout(self, s):
        lay = _Layout()
        _header_layout(lay, s[2])
        lay.count()
        for n in s[3]:
            lay.string(len(n))
        lay.count()
        for p in s[4]:
            for seq in p[:4]:
                lay.f64seq(len(seq))
            lay.prim('i', 4)
            lay.prim('I', 4)
        return lay.struct()

    def _decode(self, c):
        head = c.header()
        names = tuple(c.string() for _ in range(c.u32()))
        points = tuple((c.f64seq(), c.f64seq(), c.f64seq(), c.f64seq(), c.i32(), c.u32())
                       for _ in range(c.u32()))
        return head + (names, points)

    def rosbags(self, s):
        points = [rb.JointTrajectoryPoint(positions=_f64(p[0]), velocities=_f64(p[1]),
                                          accelerations=_f64(p[2]), effort=_f64(p[3]),
                                          time_from_start=rb.Duration(sec=p[4], nanosec=p[5]))
                  for p in s[4]]
        return rb.JointTrajectory(header=_rb_header(s),
                                  joint_names=[n.decode() for n in s[3]], points=points)


class ClockCodec(Codec):
    """rosgraph_msgs/Clock."""

    typename = 'rosgraph_msgs/msg/Clock'
    _ST = struct.Struct('<iI')

    def snapshot(self, m):
        c = m._clock
        return (c._sec, c._nanosec)

    def cdr(self, s):
        return CDR_LE + self._ST.pack(*s)

    def _decode(self, c):
        return (c.i32(), c.u32())

    def _flat(self, s):
        return (), [s[0], s[1]]

    def _layout(self, s):
        lay = _Layout()
        lay.prim('i', 4)
        lay.prim('I', 4)
        return lay.struct()

    def rosbags(self, s):
        return rb.Clock(clock=rb.Time(sec=s[0], nanosec=s[1]))


CODECS = {c.typename: c for c in (
    JointStateCodec(), FluidPressureCodec(), WrenchStampedCodec(), Float64MultiArrayCodec(),
    UInt8MultiArrayCodec(), JointTrajectoryCodec(), ClockCodec())}
