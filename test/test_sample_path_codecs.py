"""The sample path's snapshots give the exact CDR bytes: rosbags' and those DDS carries."""

import math
import time

from hypothesis import given, settings, strategies as st
from pneumatic_pwm_ctrl.bag import messages as rb
from pneumatic_pwm_ctrl.nodes.sample_path.generic import codec, GenericCodec
import pytest

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
any_float = st.floats(width=64)
names = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=12)
stamps = st.tuples(st.integers(0, 2 ** 31 - 1), st.integers(0, 10 ** 9 - 1))
short = st.lists(finite, max_size=4)


def _same(a, b):
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def _msgs():
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, UInt8MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    return {'JointState': JointState, 'FluidPressure': FluidPressure,
            'WrenchStamped': WrenchStamped, 'Float64MultiArray': Float64MultiArray,
            'UInt8MultiArray': UInt8MultiArray, 'MultiArrayDimension': MultiArrayDimension,
            'JointTrajectory': JointTrajectory, 'JointTrajectoryPoint': JointTrajectoryPoint,
            'Clock': Clock}


def _stamp(msg, stamp, frame=''):
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame


@st.composite
def messages(draw):
    """Draw an rclpy message of one of the sample types, any shape and values."""
    m = _msgs()
    kind = draw(st.sampled_from(['js', 'fp', 'ws', 'f64', 'u8', 'jt', 'clock']))
    stamp, frame = draw(stamps), draw(names)
    if kind == 'js':
        msg = m['JointState'](name=draw(st.lists(names, max_size=3)),
                              position=draw(short), velocity=draw(short), effort=draw(short))
    elif kind == 'fp':
        msg = m['FluidPressure'](fluid_pressure=draw(any_float), variance=draw(finite))
    elif kind == 'ws':
        msg = m['WrenchStamped']()
        for v in (msg.wrench.force, msg.wrench.torque):
            v.x, v.y, v.z = draw(finite), draw(finite), draw(finite)
    elif kind in ('f64', 'u8'):
        msg = m['Float64MultiArray']() if kind == 'f64' else m['UInt8MultiArray']()
        msg.layout.dim = [m['MultiArrayDimension'](label=draw(names), size=draw(
            st.integers(0, 2 ** 32 - 1)), stride=draw(st.integers(0, 2 ** 32 - 1)))
            for _ in range(draw(st.integers(0, 2)))]
        msg.layout.data_offset = draw(st.integers(0, 2 ** 32 - 1))
        msg.data = draw(short) if kind == 'f64' else draw(st.lists(st.integers(0, 255),
                                                                   max_size=9))
        return msg
    elif kind == 'jt':
        msg = m['JointTrajectory'](joint_names=draw(st.lists(names, max_size=2)))
        msg.points = [m['JointTrajectoryPoint'](
            positions=draw(short), velocities=draw(short), accelerations=draw(short),
            effort=draw(short)) for _ in range(draw(st.integers(0, 2)))]
        for p in msg.points:
            p.time_from_start.sec = draw(st.integers(-2 ** 31, 2 ** 31 - 1))
            p.time_from_start.nanosec = draw(st.integers(0, 2 ** 32 - 1))
    else:
        msg = m['Clock']()
        msg.clock.sec, msg.clock.nanosec = stamp
        return msg
    _stamp(msg, stamp, frame)
    return msg


@settings(max_examples=300, deadline=None)
@given(messages())
def test_snapshot_bytes_equal_rosbags_serialization(msg):
    c = codec(type(msg))
    assert not isinstance(c, GenericCodec)
    snap = c.snapshot(msg)
    expected = bytes(rb.TYPESTORE.serialize_cdr(c.rosbags(snap), c.typename))
    assert c.cdr(snap) == expected
    back = rb.TYPESTORE.deserialize_cdr(c.cdr(snap), c.typename)
    assert back.__msgtype__ == c.typename


@settings(max_examples=100, deadline=None)
@given(messages())
def test_snapshot_survives_a_refill(msg):
    c = codec(type(msg))
    snap = c.snapshot(msg)
    before = c.cdr(snap)
    if hasattr(msg, 'header'):
        msg.header.stamp.sec = (msg.header.stamp.sec + 1) % 2 ** 31
    elif hasattr(msg, 'layout'):
        msg.layout.data_offset = (msg.layout.data_offset + 1) % 2 ** 32
    else:
        msg.clock.sec = (msg.clock.sec + 1) % 2 ** 31
    assert c.cdr(snap) == before


def test_snapshot_values_round_trip_through_rosbags():
    m = _msgs()
    js = m['JointState'](name=['piston'], position=[0.01], velocity=[-0.2], effort=[3.5])
    _stamp(js, (12, 345))
    c = codec(type(js))
    back = rb.TYPESTORE.deserialize_cdr(c.cdr(c.snapshot(js)), c.typename)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (12, 345)
    assert list(back.name) == ['piston']
    assert [back.position[0], back.velocity[0], back.effort[0]] == [0.01, -0.2, 3.5]


def test_other_types_fall_back_with_padding_zeroed():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    msg = DiagnosticArray(status=[DiagnosticStatus(level=b'\x01', name='/a/b', message='m',
                                                   values=[KeyValue(key='k', value='v')])])
    c = codec(type(msg))
    assert isinstance(c, GenericCodec)
    data = c.cdr(c.snapshot(msg))
    back = rb.TYPESTORE.deserialize_cdr(data, 'diagnostic_msgs/msg/DiagnosticArray')
    assert back.status[0].name == '/a/b' and back.status[0].values[0].value == 'v'
    assert data == bytes(rb.TYPESTORE.serialize_cdr(back, c.typename))


def test_bytes_equal_what_a_raw_dds_subscription_receives(ros):
    """Publish messages of every sample type in one process; compare the raw bytes."""
    import random

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    rng = random.Random(7)
    node = rclpy.create_node('codec_probe')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    m = _msgs()
    got = {}
    cases = []
    try:
        for i, (name, build) in enumerate([
                ('js', lambda: m['JointState'](name=['piston'], position=[rng.random()],
                                               velocity=[rng.random()], effort=[0.5])),
                ('fp', lambda: m['FluidPressure'](fluid_pressure=rng.random() * 1e6,
                                                  variance=9e4)),
                ('ws', lambda: m['WrenchStamped']()),
                ('f64', lambda: _labelled(m, 'Float64MultiArray', 'mode:M1,M2,M3',
                                          [rng.random() for _ in range(9)])),
                ('u8', lambda: _labelled(m, 'UInt8MultiArray', 'valve:U1,U2,U3,U4',
                                         [1, 0, 0, 1])),
                ('jt', lambda: _trajectory(m, rng)),
                ('clock', lambda: m['Clock']())]):
            msg = build()
            if hasattr(msg, 'header'):
                _stamp(msg, (rng.randrange(2 ** 31), rng.randrange(10 ** 9)))
            topic = f'/codec_probe/t{i}'
            pub = node.create_publisher(type(msg), topic, 10)
            node.create_subscription(type(msg), topic,
                                     lambda data, i=i: got.setdefault(i, bytes(data)), 10,
                                     raw=True)
            cases.append((i, name, pub, msg))
        deadline = time.monotonic() + 10
        while len(got) < len(cases) and time.monotonic() < deadline:
            for i, _, pub, msg in cases:
                if i not in got:
                    pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        for i, name, _, msg in cases:
            c = codec(type(msg))
            assert got.get(i) == c.cdr(c.snapshot(msg)), name
            assert c.decode(got[i]) == c.snapshot(msg), name
    finally:
        executor.shutdown()
        node.destroy_node()


def _labelled(m, cls, label, data):
    msg = m[cls]()
    msg.layout.dim = [m['MultiArrayDimension'](label=label, size=len(data), stride=len(data))]
    msg.data = data
    return msg


def _trajectory(m, rng):
    msg = m['JointTrajectory'](joint_names=['piston'])
    msg.points = [m['JointTrajectoryPoint'](positions=[rng.random()], velocities=[0.1],
                                            accelerations=[0.2], effort=[0.3])]
    return msg


@settings(max_examples=300, deadline=None)
@given(messages())
def test_decoding_the_bytes_gives_the_snapshot_back(msg):
    c = codec(type(msg))
    snap = c.snapshot(msg)
    back = c.decode(c.cdr(snap))
    assert len(back) == len(snap)
    assert repr(back) == repr(snap)          # NaN-safe equality of nested tuples
    with pytest.raises(ValueError):
        c.decode(c.cdr(snap)[:-1] if len(c.cdr(snap)) > 4 else b'')


def test_decoding_refuses_what_is_not_plain_little_endian_cdr():
    c = codec('sensor_msgs/msg/FluidPressure')
    with pytest.raises(ValueError):
        c.decode(b'\x00\x00\x00\x00' + bytes(32))      # big-endian CDR
    with pytest.raises(ValueError):
        c.decode(b'\x00\x01\x00\x00' + bytes(8))       # too short


@settings(max_examples=100, deadline=None)
@given(st.lists(messages(), min_size=1, max_size=6), st.randoms())
def test_decoding_many_equals_decoding_each(msgs, rnd):
    """Messages of one type, mixed shapes, some corrupt: decode_many equals decode."""
    by_type = {}
    for m in msgs:
        by_type.setdefault(codec(type(m)).typename, []).append(m)
    for name, group in by_type.items():
        c = codec(name)
        raws = [c.cdr(c.snapshot(m)) for m in group for _ in range(3)]
        raws.append(raws[0][:-1])                       # cut short
        raws.append(b'\x00\x00\x00\x00' + raws[0][4:])  # big-endian flag
        rnd.shuffle(raws)
        many = c.decode_many(raws)
        for raw, snap in zip(raws, many):
            try:
                want = c.decode(raw)
            except ValueError:
                want = None
            assert repr(snap) == repr(want)
