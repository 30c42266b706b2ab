"""
Read rosbag2 bags (also ones cut short by a crash) into numpy-friendly series.

read_bag() first lets rosbags read the bag (needs metadata.yaml and a
complete MCAP with footer). If that fails it tries rosbags on the bare .mcap
file (complete MCAP, metadata.yaml lost), and then scans the MCAP records
sequentially, keeping every complete record and stopping at the first
incomplete or corrupt one. The last two cases give ``truncated=True`` and a
``message`` saying why.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import struct
from typing import Any, Callable, Collection
import zlib

import numpy as np
from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML

from .messages import layout_labels, stamp_ns, TYPESTORE
from .writer import BagError, PARAMETERS_FILE, PARAMETERS_KEY

MCAP_MAGIC = b'\x89MCAP0\r\n'
#: custom_data key of what the recorder set aside: messages from outside the graph on
#: an edge the recorder's process feeds itself ({topic: {'messages': n, 'publishers':
#: [...]}}, JSON; nodes/bag_recorder.py writes it, set_aside() reads it).
SET_ASIDE_KEY = 'pneumatic_pwm_ctrl/set_aside'
#: The prefix of the hidden topics that hold what was set aside.
OUTSIDE_PREFIX = '/_outside'
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_MSG_HEAD = struct.Struct('<HIQQ')
_CHUNK_HEAD = struct.Struct('<QQQI')


class TopicSeries:
    """
    Messages of one topic in time order: msgtype, t_ns (int64), raw bytes, messages.

    ``messages`` (rosbags message objects; the raw bytes where they do not
    deserialise) are made on first use; the extractors below read the sample types
    through ``snapshots`` (bag/codecs.py: a few microseconds a message instead of
    rosbags' thirty), None for a message that is not one of its type.
    """

    def __init__(self, msgtype: str, t_ns: np.ndarray, messages: list | None = None,
                 raw: list[bytes] | None = None, keep_raw: bool = True) -> None:
        """Hold a topic's records (``raw``; or ready ``messages``); deserialise nothing yet."""
        self.msgtype = msgtype
        self.t_ns = t_ns
        self._raw = raw
        self.keep_raw = keep_raw and raw is not None
        self._messages: list | None = messages
        self._snapshots: list | None = None

    @property
    def raw(self) -> list[bytes] | None:
        """Return the CDR bytes of every message (None unless read with keep_raw)."""
        return self._raw if self.keep_raw else None

    @property
    def messages(self) -> list:
        """Return the rosbags message objects (the bytes where they do not deserialise)."""
        if self._messages is None:
            msgs = []
            for raw in self._raw:
                try:
                    msgs.append(TYPESTORE.deserialize_cdr(raw, self.msgtype))
                except Exception:  # noqa: B902 - unknown type or bad CDR: keep the bytes
                    msgs.append(raw)
            self._messages = msgs
        return self._messages

    @property
    def snapshots(self) -> list | None:
        """Return the codec snapshot of each message (None where it is not one)."""
        if self._snapshots is None:
            if self._raw is None:
                return None
            from .codecs import CODECS
            codec = CODECS.get(self.msgtype)
            if codec is None:
                return None
            self._snapshots = codec.decode_many(self._raw)
        return self._snapshots

    def __len__(self) -> int:
        """Return the number of messages."""
        return len(self._raw if self._raw is not None else self._messages)


@dataclass
class BagData:
    """Content of a bag: topics, parameters, and whether it was cut short."""

    path: Path
    topics: dict[str, TopicSeries] = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    truncated: bool = False
    message: str = ''
    custom_data: dict = field(default_factory=dict)
    #: topic -> number of messages the series helpers left out because they lack
    #: the expected fields or sizes (e.g. malformed messages a node rejected).
    skipped: dict = field(default_factory=dict)

    @property
    def reason(self) -> str:
        """Alias of message: why the bag counts as truncated ('' if complete)."""
        return self.message


# --------------------------------------------------------------------------
# metadata and parameters
def _load_yaml(path: Path) -> tuple[Any, str]:
    """Return (parsed YAML or None, problem)."""
    if not path.is_file():
        return None, f'{path.name} missing'
    try:
        return YAML(typ='safe').load(path.read_text('utf8')), ''
    except Exception as exc:  # noqa: B902 - any parse problem means "unusable"
        return None, f'{path.name} unreadable ({type(exc).__name__})'


def _bag_info(meta: Any) -> dict | None:
    """Return the rosbag2_bagfile_information mapping of metadata or None."""
    info = meta.get('rosbag2_bagfile_information') if isinstance(meta, dict) else None
    return info if isinstance(info, dict) else None


def _parameters(bagdir: Path, custom: dict) -> dict:
    """Return the stored parameters from custom_data, else from parameters.yaml."""
    text = custom.get(PARAMETERS_KEY)
    if isinstance(text, str):
        try:
            params = json.loads(text)
            if isinstance(params, dict):
                return params
        except ValueError:
            pass
    data, _ = _load_yaml(bagdir / PARAMETERS_FILE)
    if not isinstance(data, dict):
        return {}
    return {node: (v.get('ros__parameters', v) if isinstance(v, dict) else v)
            for node, v in data.items()}


# --------------------------------------------------------------------------
# sequential MCAP scan
def _string(buf: Any, pos: int) -> tuple[str, int]:
    """Return (utf-8 string with u32 length prefix at pos, next pos)."""
    (size,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + size
    if end > len(buf):
        raise ValueError('string exceeds its record')
    return bytes(buf[pos + 4:end]).decode('utf8'), end


def _decompress(compression: str, data: Any, size: int) -> Any:
    """Return decompressed chunk records (rosbags writes '' or, on request, zstd)."""
    if compression == '':
        return data
    if compression == 'zstd':
        try:
            from compression import zstd  # Python >= 3.14
        except ImportError:
            from backports import zstd  # rosbags dependency
        return zstd.decompress(bytes(data))
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(bytes(data))
    raise ValueError(f'unsupported chunk compression {compression!r}')


class _Scan:
    """State of a sequential scan: schemas, channels and messages found."""

    def __init__(self) -> None:
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, tuple[str, str]] = {}
        self.messages: list[tuple[str, str, int, bytes]] = []

    def records(self, buf: Any, pos: int, end: int, nested: bool) -> tuple[int, str]:
        """Parse records in buf[pos:end]; return (offset reached, problem or '')."""
        while pos < end:
            if end - pos < 9:
                return pos, 'incomplete record header'
            opcode = buf[pos]
            (length,) = _U64.unpack_from(buf, pos + 1)
            body, stop = pos + 9, pos + 9 + length
            if stop > end:
                return pos, f'incomplete record (opcode 0x{opcode:02x})'
            try:
                if opcode == 0x03:  # Schema
                    (sid,) = _U16.unpack_from(buf, body)
                    self.schemas[sid], _ = _string(buf, body + 2)
                elif opcode == 0x04:  # Channel
                    cid, sid = struct.unpack_from('<HH', buf, body)
                    topic, _ = _string(buf, body + 4)
                    self.channels[cid] = (topic, self.schemas.get(sid, ''))
                elif opcode == 0x05:  # Message
                    cid, _, log_time, _ = _MSG_HEAD.unpack_from(buf, body)
                    topic, msgtype = self.channels[cid]
                    self.messages.append((topic, msgtype, log_time,
                                          bytes(buf[body + _MSG_HEAD.size:stop])))
                elif opcode == 0x06 and not nested:  # Chunk
                    _, _, size, crc = _CHUNK_HEAD.unpack_from(buf, body)
                    compression, off = _string(buf, body + _CHUNK_HEAD.size)
                    (rlen,) = _U64.unpack_from(buf, off)
                    if off + 8 + rlen > stop:
                        raise ValueError('chunk records exceed the chunk')
                    inner = _decompress(compression, buf[off + 8:off + 8 + rlen], size)
                    if crc and zlib.crc32(inner) != crc:
                        raise ValueError('chunk CRC mismatch')
                    _, problem = self.records(inner, 0, len(inner), True)
                    if problem:
                        raise ValueError(problem)
                elif opcode in (0x02, 0x0F) and not nested:  # Footer, DataEnd
                    return stop, ''
            except Exception as exc:  # noqa: B902 - whatever is broken ends the scan
                return pos, f'corrupt record (opcode 0x{opcode:02x}: {exc})'
            pos = stop
        return pos, ''


def _scan_mcap(path: Path, scan: _Scan) -> str:
    """Scan one MCAP file into scan; return '' if complete, else the problem."""
    data = memoryview(path.read_bytes())
    if len(data) < len(MCAP_MAGIC):
        if MCAP_MAGIC.startswith(bytes(data)):
            return f'{path.name} is {len(data)} bytes (writer stopped before its first flush)'
        raise BagError(f'{path}: not an MCAP file (bad magic)')
    if bytes(data[:8]) != MCAP_MAGIC:
        raise BagError(f'{path}: not an MCAP file (bad magic)')
    pos, problem = scan.records(data, 8, len(data), False)
    if problem:
        return f'{path.name}: {problem} at byte {pos} of {len(data)}'
    if pos >= len(data):
        return f'{path.name}: ends after byte {pos} without MCAP summary/footer'
    return ''


# --------------------------------------------------------------------------
def _one_line(exc: BaseException) -> str:
    """Return the message of exc on one line."""
    return ' '.join(str(exc).split()) or type(exc).__name__


def _with_rosbags(path: Path, topics: Collection[str] | None = None
                  ) -> list[tuple[str, str, int, bytes]]:
    """Return the messages of path (of ``topics`` only, if given) read by rosbags."""
    out = []
    with Reader(path) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, t_ns, raw in reader.messages(connections=conns):
            out.append((conn.topic, conn.msgtype, t_ns, bytes(raw)))
    return out


def _ends_with_magic(path: Path) -> bool:
    """Tell whether an MCAP file ends with its closing magic (it was closed)."""
    try:
        with open(path, 'rb') as f:
            f.seek(-len(MCAP_MAGIC), os.SEEK_END)
            return f.read() == MCAP_MAGIC
    except OSError:
        return False


def _meta_count(info: dict | None) -> int | None:
    """Return metadata.yaml's message_count, or None."""
    count = (info or {}).get('message_count')
    return count if isinstance(count, int) else None


def _storage_files(bagdir: Path, info: dict | None) -> list[Path]:
    """Return the storage files of a bag directory (metadata order, else *.mcap)."""
    if info and isinstance(info.get('relative_file_paths'), list):
        files = [bagdir / Path(str(x)).name for x in info['relative_file_paths']]
        files = [x for x in files if x.is_file()]
        if files:
            return files
    return sorted(bagdir.glob('*.mcap'))


def set_aside(data: BagData) -> dict:
    """Return {topic: {'messages': n, 'publishers': [...]}} the recorder set aside ({})."""
    try:
        out = json.loads((data.custom_data or {}).get(SET_ASIDE_KEY) or '{}')
    except ValueError:
        return {}
    return out if isinstance(out, dict) else {}


def read_bag(path: str | os.PathLike[str], *, keep_raw: bool = False,
             topics: Collection[str] | None = None) -> BagData:
    """
    Read a bag directory (or a bare .mcap file) into a BagData.

    Raises BagError if path is not a bag. Never raises for a bag cut short
    by a crash: it is read as far as it goes and flagged truncated.  ``topics``
    limits what is deserialised (a long run's bag holds /diagnostics and more).
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_dir():
        bagdir = path
        meta, meta_problem = _load_yaml(path / 'metadata.yaml')
        info = _bag_info(meta)
        if meta is not None and info is None:
            meta_problem = 'metadata.yaml is not rosbag2 metadata'
        files = _storage_files(path, info)
        if not files:
            if info is None:
                raise BagError(f'{path}: not a rosbag2 bag ({meta_problem}, no .mcap file)')
            raise BagError(f'{path}: metadata.yaml lists no existing storage file')
    elif path.suffix == '.mcap':
        bagdir, files, meta_problem = path.parent, [path], ''
        info = _bag_info(_load_yaml(path.parent / 'metadata.yaml')[0])
    else:
        raise BagError(f'{path}: not a rosbag2 bag directory or .mcap file')
    custom = info.get('custom_data') if info else None
    custom = custom if isinstance(custom, dict) else {}

    problems = [meta_problem] if meta_problem else []
    records = None
    if path.is_dir() and not meta_problem and len(files) == 1:
        # A complete bag of one file: the sequential scan reads it to its footer in a
        # third of the time rosbags' reader takes, the same records in the same order
        # per topic (test/test_bag.py); the count must match metadata.yaml's.
        scan = _Scan()
        if _ends_with_magic(files[0]) and not _scan_mcap(files[0], scan) and \
                len(scan.messages) == _meta_count(info):
            records = scan.messages
            if topics is not None:
                records = [r for r in records if r[0] in topics]
    if records is None and path.is_dir() and not meta_problem:
        try:
            records = _with_rosbags(path, topics)
        except Exception as exc:  # noqa: B902 - rosbags raises many types on bad bags
            problems.append(f'rosbags: {_one_line(exc)}')
    if records is None and len(files) == 1 and (problems or not path.is_dir()):
        try:
            records = _with_rosbags(files[0], topics)
        except Exception as exc:  # noqa: B902
            if not path.is_dir():
                problems.append(f'rosbags: {_one_line(exc)}')
    if records is None:
        scan = _Scan()
        for file in files:
            problem = _scan_mcap(file, scan)
            if problem:
                problems.append(problem)
                break
        records = scan.messages
        problems.append(f'sequential scan kept {len(records)} messages')
        if topics is not None:
            records = [r for r in records if r[0] in topics]
    bag = BagData(path=path, parameters=_parameters(bagdir, custom),
                  truncated=bool(problems), message='; '.join(problems), custom_data=custom)
    bag.topics = _group(records, keep_raw)
    return bag


def _group(records: list[tuple[str, str, int, bytes]], keep_raw: bool) -> dict:
    """Group records into TopicSeries per topic, stably sorted by time."""
    by_topic: dict[str, list] = {}
    for rec in records:
        by_topic.setdefault(rec[0], []).append(rec)
    topics = {}
    for topic, recs in by_topic.items():
        t_ns = np.array([r[2] for r in recs], dtype=np.int64)
        order = np.argsort(t_ns, kind='stable')
        topics[topic] = TopicSeries(recs[0][1], t_ns[order],
                                    raw=[recs[i][3] for i in order], keep_raw=keep_raw)
    return topics


# --------------------------------------------------------------------------
# extractors
def topic_name(ns: str, name: str) -> str:
    """Return the absolute topic name of name inside namespace ns ('' = root)."""
    if name.startswith('/'):
        return name
    ns = ns.strip('/')
    return f'/{ns}/{name}' if ns else f'/{name}'


def _topic(bag: BagData, topic: str) -> TopicSeries:
    """Return bag.topics[topic] or raise BagError naming what is there."""
    try:
        return bag.topics[topic]
    except KeyError:
        raise BagError(f'topic {topic} not in bag {bag.path} (has {sorted(bag.topics)})') \
            from None


def series(bag: BagData, topic: str, field_fn: Callable[[Any], Any],
           dtype: Any = np.float64, size: int | None = None,
           fast: Callable[[Any], Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (t_ns int64 array, array of field_fn(msg)) for an absolute topic.

    A message that lacks the field (field_fn raises IndexError, AttributeError or
    TypeError) or, with ``size``, does not give exactly ``size`` values is left out
    and counted in ``bag.skipped[topic]``: a bag records every message on the wire,
    including malformed ones the nodes rejected.  ``fast`` reads the same field from
    the message's codec snapshot (bag/codecs.py) instead of a rosbags message.
    """
    ts = _topic(bag, topic)
    items = ts.snapshots if fast is not None else None
    if items is None or any(s is None for s in items):
        items, fn = ts.messages, field_fn
    else:
        fn = fast
    values = []
    keep = []
    for i, m in enumerate(items):
        try:
            v = fn(m)
            if size is not None and len(v) != size:
                continue
        except (IndexError, AttributeError, TypeError):
            continue
        values.append(v)
        keep.append(i)
    if len(keep) != len(items):
        bag.skipped[topic] = len(items) - len(keep)
    try:
        arr = np.array(values, dtype=dtype)
    except ValueError:
        raise BagError(f'{topic}: field values have inconsistent sizes') from None
    if not values:
        arr = arr.reshape(0) if size is None else arr.reshape(0, size)
    return ts.t_ns[np.asarray(keep, dtype=np.int64)], arr


def _fixed(bag: BagData, topic: str, field_fn: Callable[[Any], Any], size: int,
           dtype: Any, fast: Callable[[Any], Any] | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, N x size array) of the messages with exactly size values."""
    return series(bag, topic, field_fn, dtype, size, fast)


# The codec snapshots' layout (bag/codecs.py): stamped types start (sec, nanosec,
# frame_id); JointState (.., names, position, velocity, effort); FluidPressure (..,
# fluid_pressure, variance); WrenchStamped (.., force x y z, torque x y z); the
# multi-arrays (layout, data); JointTrajectory (.., joint_names, points).
def joint_position(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, y) from <ns>/joint_states position[0]."""
    return series(bag, topic_name(ns, 'joint_states'), lambda m: m.position[0],
                  fast=lambda s: s[4][0])


def joint_velocity(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, y') from <ns>/joint_states velocity[0] (simulator truth)."""
    return series(bag, topic_name(ns, 'joint_states'), lambda m: m.velocity[0],
                  fast=lambda s: s[5][0])


def joint_effort(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, tau) from <ns>/joint_states effort[0]."""
    return series(bag, topic_name(ns, 'joint_states'), lambda m: m.effort[0],
                  fast=lambda s: s[6][0])


def pressures(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (t_ns of pressure_p, N x 2 [P_p, P_n] in Pa).

    Each pressure_p sample is paired with the latest pressure_n sample whose
    header stamp is not later; pressure_p samples before the first
    pressure_n are dropped.
    """
    tp = _topic(bag, topic_name(ns, 'pressure_p'))
    tn = _topic(bag, topic_name(ns, 'pressure_n'))
    sp, pp = _stamped_pressures(tp)
    sn, pn = _stamped_pressures(tn)
    order = np.argsort(sn, kind='stable')
    sn, pn = sn[order], pn[order]
    idx = np.searchsorted(sn, sp, side='right') - 1
    keep = idx >= 0
    return tp.t_ns[keep].copy(), np.column_stack([pp[keep], pn[idx[keep]]])


def _stamped_pressures(ts: TopicSeries) -> tuple[np.ndarray, np.ndarray]:
    """Return (header stamps ns, fluid_pressure) of a FluidPressure topic."""
    snaps = ts.snapshots
    if snaps is not None and all(s is not None for s in snaps):
        stamps = np.array([s[0] * 1_000_000_000 + s[1] for s in snaps], dtype=np.int64)
        return stamps, np.array([s[3] for s in snaps], dtype=np.float64)
    return (np.array([stamp_ns(m.header.stamp) for m in ts.messages], dtype=np.int64),
            np.array([m.fluid_pressure for m in ts.messages], dtype=np.float64))


def duty_cycles(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, N x 9 duty cycles d_1..d_9)."""
    return _fixed(bag, topic_name(ns, 'duty_cycle'), lambda m: m.data, 9, np.float64,
                  fast=lambda s: s[1])


def valve_states(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, N x 4 uint8 valve states U1..U4)."""
    return _fixed(bag, topic_name(ns, 'valve_command'), lambda m: m.data, 4, np.uint8,
                  fast=lambda s: list(s[1]))


def reference(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, N x 4 [y_d, y_d', y_d'', y_d''']) from <ns>/reference."""
    def point(msg: Any) -> list[float]:
        p = msg.points[0]
        return [p.positions[0], p.velocities[0], p.accelerations[0], p.effort[0]]

    def fast(s: Any) -> list[float]:
        p = s[4][0]
        return [p[0][0], p[1][0], p[2][0], p[3][0]]
    return _fixed(bag, topic_name(ns, 'reference'), point, 4, np.float64, fast)


def load_cell(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (t_ns, measured external force along +y in N) from <ns>/load_cell."""
    return series(bag, topic_name(ns, 'load_cell'), lambda m: m.wrench.force.x,
                  fast=lambda s: s[3])


def controller_state(bag: BagData, ns: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Return (t_ns, N x k values, labels) from <ns>/controller_state."""
    ts = _topic(bag, topic_name(ns, 'controller_state'))
    snaps = ts.snapshots
    if snaps and snaps[0] is not None:
        dims = snaps[0][0][0]
        label = dims[0][0].decode() if dims else ''
        labels = label.split(':', 1)[1].split(',') if ':' in label else []
        width = len(snaps[0][1])
    else:
        labels = layout_labels(ts.messages[0]) if len(ts) else []
        width = len(ts.messages[0].data) if len(ts) else len(labels)
    t_ns, arr = _fixed(bag, topic_name(ns, 'controller_state'), lambda m: m.data, width,
                       np.float64, fast=lambda s: s[1])
    return t_ns, arr, labels
