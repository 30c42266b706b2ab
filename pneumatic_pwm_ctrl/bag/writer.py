"""
Crash-tolerant rosbag2 writer (MCAP storage, metadata version 9) on rosbags.

What survives a crash
---------------------
rosbags' MCAP writer keeps the current chunk (schemas, channels, messages) in
memory and only writes it once it exceeds 1 MiB or at close(); the chunk
index, summary and footer are written at close() only, and metadata.yaml is
written after that. A process killed without close() would therefore lose
everything since the last 1 MiB boundary.

``BagWriter.flush()`` closes the pending chunk (an ordinary, self-contained,
uncompressed MCAP chunk record), flushes the file to the OS (and fsyncs it if
``fsync=True``) and rewrites a provisional metadata.yaml. ``write()`` calls
flush() itself once ``flush_period_s`` (wall clock) has passed since the last
one. Guarantee: every message written before the last completed flush() is
readable with ``pneumatic_pwm_ctrl.bag.reader.read_bag`` after SIGKILL (or
after power loss if fsync=True); messages written after it may be lost. The
crashed bag has no MCAP footer/summary, so rosbags' own Reader refuses it
('File end magic is invalid.'); read_bag falls back to a sequential scan and
flags the result ``truncated``. ``ros2 bag reindex`` is the ROS-side repair.
After a normal close() (also when the ``with`` body raised) the bag is a
complete, indexed rosbag2 bag.
"""

from __future__ import annotations

from io import StringIO
import json
import os
from pathlib import Path
import struct
import threading
import time
from typing import Any

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness
from rosbags.interfaces import QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

from .messages import TYPESTORE

#: custom_data key holding the parameters (a JSON string).
PARAMETERS_KEY = 'pneumatic_pwm_ctrl/parameters'
#: custom_data key naming the writer.
WRITER_KEY = 'pneumatic_pwm_ctrl/writer'
#: Name of the ROS parameter file written into the bag directory.
PARAMETERS_FILE = 'parameters.yaml'

#: An MCAP Message record's head: opcode, record length, channel id, sequence, log
#: time, publish time (the data follows).
_MESSAGE_RECORD = struct.Struct('<BQHIQQ')

#: RMW_DURATION_INFINITE as rosbag2 Jazzy writes it into metadata.yaml.
INFINITE = QosTime(sec=9223372036, nsec=854775807)


class BagError(Exception):
    """A bag cannot be written or read (one-line message naming the problem)."""


def qos_profile(depth: int = 10, reliability: str = 'reliable',
                durability: str = 'volatile') -> Qos:
    """
    Return an offered QoS profile in the form rosbag2 Jazzy records.

    rosbags' default is an empty profile list; rosbag2 Jazzy writes one
    profile per publisher with string policies and infinite durations.
    """
    return Qos(
        history=QosHistory.KEEP_LAST, depth=int(depth),
        reliability=QosReliability[reliability.upper()],
        durability=QosDurability[durability.upper()],
        deadline=INFINITE, lifespan=INFINITE, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE, avoid_ros_namespace_conventions=False)


def plain(value: Any) -> Any:
    """Return value with numpy scalars/arrays and tuples turned into plain Python."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise BagError(f'parameter value {value!r} of type {type(value).__name__} is not storable')


def _dump_yaml(data: Any) -> str:
    """Return data dumped as block-style YAML (libyaml if present: ~10x faster)."""
    try:
        import yaml as pyyaml
        return pyyaml.dump(data, Dumper=pyyaml.CSafeDumper, default_flow_style=False)
    except (ImportError, AttributeError):
        pass
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    stream = StringIO()
    yaml.dump(data, stream)
    return stream.getvalue()


def _write_atomic(path: Path, text: str) -> None:
    """Write text to path via a temporary file and rename."""
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(text, 'utf8')
    os.replace(tmp, path)


class BagWriter:
    """
    Write a rosbag2 bag directory (MCAP, metadata v9) from rosbags messages.

    Use as a context manager. ``parameters`` ({node_name: {param: value}}) is
    stored as custom_data[PARAMETERS_KEY] (JSON) and as ``parameters.yaml``
    ({node: {ros__parameters: {...}}}, usable with --params-file). See the
    module docstring for what survives a crash; flush_period_s=None disables
    automatic flushes (call flush() yourself).  ``metadata_period_s``: a flush
    rewrites the provisional metadata.yaml at most this often (the MCAP data is
    flushed every time; a crashed bag is read from the MCAP itself).
    """

    def __init__(self, path: str | os.PathLike[str], parameters: dict | None = None, *,
                 flush_period_s: float | None = 1.0, fsync: bool = False,
                 metadata_period_s: float = 0.0,
                 qos_depth: int = 10) -> None:
        """Prepare the writer; the bag directory is created by open()."""
        self.path = Path(path)
        self.parameters = plain(parameters or {})
        if not all(isinstance(v, dict) for v in self.parameters.values()):
            raise BagError('parameters must be nested as {node_name: {param: value}}')
        self.flush_period_s = flush_period_s
        self.fsync = fsync
        self.qos_depth = qos_depth
        self._writer: Writer | None = None
        self._connections: dict[str, Any] = {}
        self._last_flush = 0.0
        self._meta_count = -1
        self._last_meta = 0.0
        self.metadata_period_s = metadata_period_s
        self._closed = False
        self._lock = threading.RLock()

    # context management -------------------------------------------------
    def __enter__(self) -> BagWriter:
        """Open the bag."""
        self.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        """Close the bag, also when the body raised (the data stays valid)."""
        self.close()

    def open(self) -> None:  # noqa: A003 - same name as rosbags.rosbag2.Writer.open
        """Create the bag directory, the MCAP file and parameters.yaml."""
        if self._writer is not None or self._closed:
            raise BagError(f'{self.path}: writer already opened')
        try:
            writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            writer.set_custom_data(WRITER_KEY, 'pneumatic_pwm_ctrl.bag.writer (rosbags)')
            writer.set_custom_data(PARAMETERS_KEY, json.dumps(self.parameters))
            writer.open()
        except WriterError as exc:
            raise BagError(f'{self.path}: {exc}') from None
        self._writer = writer
        params = {node: {'ros__parameters': values} for node, values in self.parameters.items()}
        _write_atomic(self.path / PARAMETERS_FILE,
                      '# ROS parameters of the recorded run (for --ros-args --params-file)\n'
                      + (_dump_yaml(params) if params else '{}\n'))
        self.flush()

    def set_parameters(self, parameters: dict) -> None:
        """
        Replace the stored parameters of an open bag ({node_name: {param: value}}).

        Updates custom_data[PARAMETERS_KEY] and parameters.yaml; the next flush()
        or close() writes them into metadata.yaml. For recorders that learn the
        parameters of the run while it is going.
        """
        values = plain(parameters or {})
        if not all(isinstance(v, dict) for v in values.values()):
            raise BagError('parameters must be nested as {node_name: {param: value}}')
        with self._lock:
            if self._writer is None:
                raise BagError(f'{self.path}: bag is not open')
            self.parameters = values
            self._writer.set_custom_data(PARAMETERS_KEY, json.dumps(values))
            params = {node: {'ros__parameters': v} for node, v in values.items()}
            _write_atomic(self.path / PARAMETERS_FILE,
                          '# ROS parameters of the recorded run (for --ros-args '
                          '--params-file)\n' + (_dump_yaml(params) if params else '{}\n'))
            self._meta_count = -1

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a string under ``key`` in the bag's custom_data (written at close)."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagError('custom_data keys and values must be strings')
        with self._lock:
            if self._writer is None:
                raise BagError(f'{self.path}: bag is not open')
            self._writer.set_custom_data(key, value)
            self._meta_count = -1

    @property
    def closed(self) -> bool:
        """Whether close() has run."""
        return self._closed

    def _storage(self) -> Any:
        """Return the open rosbags McapWriter storage."""
        if self._writer is None or self._writer.storage is None:
            raise BagError(f'{self.path}: bag is not open')
        return self._writer.storage

    # writing ------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, *, depth: int | None = None,
                  reliability: str = 'reliable', durability: str = 'volatile') -> Any:
        """Register a topic explicitly (write() does it on first use)."""
        with self._lock:
            self._storage()
            if topic in self._connections:
                conn = self._connections[topic]
                if conn.msgtype != msgtype:
                    raise BagError(f'topic {topic} already has type {conn.msgtype}, '
                                   f'not {msgtype}')
                return conn
            if msgtype not in TYPESTORE.fielddefs:
                raise BagError(f'message type {msgtype} is unknown to the Jazzy typestore')
            profile = qos_profile(self.qos_depth if depth is None else depth, reliability,
                                  durability)
            conn = self._writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                               offered_qos_profiles=[profile])
            self._connections[topic] = conn
            return conn

    def write(self, topic: str, t_ns: int, msg: Any) -> None:
        """Serialise a rosbags message (type from msg.__msgtype__) and write it."""
        msgtype = getattr(msg, '__msgtype__', None)
        if not isinstance(msgtype, str):
            raise BagError(f'{type(msg).__name__} is not a rosbags message (no __msgtype__)')
        conn = self._connections.get(topic) or self.add_topic(topic, msgtype)
        if conn.msgtype != msgtype:
            raise BagError(f'topic {topic} has type {conn.msgtype}, not {msgtype}')
        self._write(conn, t_ns, TYPESTORE.serialize_cdr(msg, msgtype))

    def write_raw(self, topic: str, msgtype: str, t_ns: int, cdr_bytes: bytes) -> None:
        """Write exact CDR bytes (e.g. from an rclpy raw subscription)."""
        conn = self._connections.get(topic) or self.add_topic(topic, msgtype)
        if conn.msgtype != msgtype:
            raise BagError(f'topic {topic} has type {conn.msgtype}, not {msgtype}')
        self._write(conn, t_ns, bytes(cdr_bytes))

    def connection(self, topic: str, msgtype: str) -> Any:
        """Return the connection of a topic (registered on first use), for write_batch."""
        conn = self._connections.get(topic) or self.add_topic(topic, msgtype)
        if conn.msgtype != msgtype:
            raise BagError(f'topic {topic} has type {conn.msgtype}, not {msgtype}')
        return conn

    def write_batch(self, items: list[tuple[Any, int, bytes]]) -> None:
        """
        Write many (connection, t_ns, CDR bytes) at once: what write_raw does, faster.

        rosbags' McapWriter.write builds every record through BytesIO and per-field
        writes (about 10 us a message); this appends the same Message records (opcode
        0x05: channel id, sequence 0, log time = publish time = t_ns, data) to its
        pending chunk with one struct.pack each and updates the same index, counts and
        time bounds, so the file and metadata.yaml are those write_raw gives
        (test/test_bag.py compares them byte for byte).  The chunk closes past 1 MiB as
        rosbags' does, and the flush period applies after the batch.
        """
        if not items:
            return
        with self._lock:
            storage = self._storage()
            writer = self._writer
            if not hasattr(storage, 'chunk') or not hasattr(storage, 'channel_stats'):
                for conn, t_ns, data in items:
                    self._write(conn, t_ns, data)
                return
            pack = _MESSAGE_RECORD.pack
            counts = writer.counts
            stats = storage.channel_stats
            chunk = storage.chunk
            bio = chunk.bio
            index = chunk.msgs
            lo, hi = writer.min_timestamp, writer.max_timestamp
            c_lo, c_hi = chunk.message_start_time, chunk.message_end_time
            for conn, t_ns, data in items:
                if not 0 <= t_ns < 2**63:
                    raise BagError(f'timestamp {t_ns} ns is outside [0, 2**63)')
                cid = conn.id
                index[cid].append((t_ns, bio.tell()))
                bio.write(pack(0x05, 22 + len(data), cid, 0, t_ns, t_ns))
                bio.write(data)
                stats[cid] += 1
                counts[cid] += 1
                if t_ns < lo:
                    lo = t_ns
                if t_ns > hi:
                    hi = t_ns
                if t_ns < c_lo:
                    c_lo = t_ns
                if t_ns > c_hi:
                    c_hi = t_ns
                if bio.tell() > 2**20:
                    chunk.message_start_time, chunk.message_end_time = c_lo, c_hi
                    storage.close_chunk()
                    chunk = storage.chunk
                    bio, index = chunk.bio, chunk.msgs
                    c_lo, c_hi = chunk.message_start_time, chunk.message_end_time
            chunk.message_start_time, chunk.message_end_time = c_lo, c_hi
            writer.min_timestamp, writer.max_timestamp = lo, hi
            storage.message_start_time = min(storage.message_start_time, lo)
            storage.message_end_time = max(storage.message_end_time, hi)
            period = self.flush_period_s
            if period is not None and time.monotonic() - self._last_flush >= period:
                self.flush()

    def _write(self, conn: Any, t_ns: int, data: bytes | memoryview) -> None:
        """Write one serialised message and flush when the period has passed."""
        t_ns = int(t_ns)
        if not 0 <= t_ns < 2**63:
            raise BagError(f'timestamp {t_ns} ns is outside [0, 2**63)')
        with self._lock:
            self._storage()
            self._writer.write(conn, t_ns, data)
            period = self.flush_period_s
            if period is not None and time.monotonic() - self._last_flush >= period:
                self.flush()

    def flush(self) -> None:
        """
        Make everything written so far survive a kill of this process.

        Closes rosbags' pending in-memory chunk into the file, flushes the file
        (fsync if enabled) and rewrites a provisional metadata.yaml.
        """
        with self._lock:
            storage = self._storage()
            if not all(hasattr(storage, x) for x in ('close_chunk', 'chunk', 'bio')):
                raise BagError('this rosbags McapWriter has no close_chunk/chunk/bio; '
                               'cannot flush')
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
            if self.fsync:
                os.fsync(storage.bio.fileno())
            count = sum(self._writer.counts.values())
            now = time.monotonic()
            if count != self._meta_count and (
                    self._meta_count < 0 or now - self._last_meta >= self.metadata_period_s):
                _write_atomic(self.path / 'metadata.yaml', _dump_yaml(self._metadata()))
                self._meta_count = count
                self._last_meta = now
            self._last_flush = now

    def _metadata(self) -> dict:
        """Return the metadata.yaml content for what has been written so far."""
        writer = self._writer
        count = sum(writer.counts.values())
        start = writer.min_timestamp if count else 0
        duration = max(0, writer.max_timestamp - writer.min_timestamp) if count else 0
        name = f'{self.path.name}.mcap'
        info = {
            'version': 9,
            'storage_identifier': 'mcap',
            'relative_file_paths': [name],
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [{
                'topic_metadata': {
                    'name': c.topic, 'type': c.msgtype,
                    'serialization_format': c.ext.serialization_format,
                    'offered_qos_profiles': dump_qos_v9(c.ext.offered_qos_profiles),
                    'type_description_hash': c.digest,
                },
                'message_count': writer.counts[c.id],
            } for c in writer.connections],
            'compression_format': '',
            'compression_mode': '',
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': dict(writer.custom_data),
            'ros_distro': 'rosbags',
        }
        return {'rosbag2_bagfile_information': info}

    def close(self) -> None:
        """Write the MCAP index/summary/footer and the final metadata.yaml."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            writer, self._writer = self._writer, None
            if writer is None or writer.storage is None:
                return
            try:
                writer.close()
            except BaseException:
                writer.abort()
                raise
