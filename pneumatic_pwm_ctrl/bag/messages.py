"""
Builders for the package's ROS 2 messages as rosbags message objects.

Every builder takes plain Python / numpy values and returns an instance of
the ROS 2 Jazzy type from the rosbags typestore, ready for
``BagWriter.write``. Times are integer nanoseconds (simulated time or
receive time, see docs/INTERFACES.md). No rclpy is needed.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from rosbags.typesys import get_typestore, Stores

from ..core import topics

#: The ROS 2 Jazzy typestore used to build, serialise and deserialise messages.
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

#: Message type of every recorded topic (core/topics.py: relative names, except the
#: absolute /diagnostics and /clock).
TOPIC_TYPES: dict[str, str] = dict(topics.RECORDED_TYPES)

#: Joint name of the piston.
JOINT_NAME = 'piston'
#: Mode labels of the duty cycle vector and its layout label (core/topics.py).
MODE_LABELS = topics.labels('duty_cycle')
DUTY_CYCLE_LABEL = topics.layout_label('duty_cycle')
#: Valve labels of the valve command vector and its layout label.
VALVE_LABELS = topics.labels('valve_command')
VALVE_COMMAND_LABEL = topics.layout_label('valve_command')
#: Labels of controller_state and the prefix of its layout label (``fault``: the
#: sample's safe-state cause, core.safety.guard.FAULT_CODES, 0 = the law ran).
CONTROLLER_STATE_LABELS = topics.CONTROLLER_STATE_LABELS
CONTROLLER_STATE_PREFIX = topics.MESSAGES['controller_state'].label + ':'

_T = TYPESTORE.types
Time = _T['builtin_interfaces/msg/Time']
Duration = _T['builtin_interfaces/msg/Duration']
Header = _T['std_msgs/msg/Header']
JointState = _T['sensor_msgs/msg/JointState']
FluidPressure = _T['sensor_msgs/msg/FluidPressure']
Vector3 = _T['geometry_msgs/msg/Vector3']
Wrench = _T['geometry_msgs/msg/Wrench']
WrenchStamped = _T['geometry_msgs/msg/WrenchStamped']
MultiArrayDimension = _T['std_msgs/msg/MultiArrayDimension']
MultiArrayLayout = _T['std_msgs/msg/MultiArrayLayout']
Float64MultiArray = _T['std_msgs/msg/Float64MultiArray']
UInt8MultiArray = _T['std_msgs/msg/UInt8MultiArray']
JointTrajectory = _T['trajectory_msgs/msg/JointTrajectory']
JointTrajectoryPoint = _T['trajectory_msgs/msg/JointTrajectoryPoint']
Clock = _T['rosgraph_msgs/msg/Clock']
KeyValue = _T['diagnostic_msgs/msg/KeyValue']
DiagnosticStatus = _T['diagnostic_msgs/msg/DiagnosticStatus']
DiagnosticArray = _T['diagnostic_msgs/msg/DiagnosticArray']


def stamp(t_ns: int) -> Any:
    """Return a builtin_interfaces/Time for an integer time in ns."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(time_msg: Any) -> int:
    """Return the integer ns of a builtin_interfaces/Time (inverse of stamp)."""
    return int(time_msg.sec) * 1_000_000_000 + int(time_msg.nanosec)


def header(t_ns: int, frame_id: str = '') -> Any:
    """Return a std_msgs/Header with the stamp t_ns."""
    return Header(stamp=stamp(t_ns), frame_id=frame_id)


def _f64(values: Any) -> np.ndarray:
    """Return values (scalar, sequence or None) as a 1-D float64 array."""
    if values is None:
        return np.zeros(0, dtype=np.float64)
    return np.array(values, dtype=np.float64, ndmin=1).reshape(-1)


def _layout(label: str, size: int) -> Any:
    """Return a one-dimensional MultiArrayLayout."""
    return MultiArrayLayout(
        dim=[MultiArrayDimension(label=label, size=size, stride=size)], data_offset=0)


def joint_state(t_ns: int, position: Any, velocity: Any, effort: Any,
                name: str | Sequence[str] = JOINT_NAME) -> Any:
    """Return a sensor_msgs/JointState (scalars or sequences; None = empty)."""
    names = [name] if isinstance(name, str) else [str(x) for x in name]
    return JointState(header=header(t_ns), name=names, position=_f64(position),
                      velocity=_f64(velocity), effort=_f64(effort))


def fluid_pressure(t_ns: int, pa: float, variance: float = 0.0, frame_id: str = '') -> Any:
    """Return a sensor_msgs/FluidPressure (absolute pressure in Pa)."""
    return FluidPressure(header=header(t_ns, frame_id), fluid_pressure=float(pa),
                         variance=float(variance))


def wrench_x(t_ns: int, force_x: float, frame_id: str = '') -> Any:
    """Return a geometry_msgs/WrenchStamped with only wrench.force.x set."""
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    return WrenchStamped(header=header(t_ns, frame_id), wrench=Wrench(
        force=Vector3(x=float(force_x), y=0.0, z=0.0), torque=zero))


def duty_cycle(values9: Iterable[float]) -> Any:
    """Return the std_msgs/Float64MultiArray of the 9 duty cycles d_1..d_9."""
    data = _f64(list(values9))
    if data.size != 9:
        raise ValueError(f'duty_cycle needs 9 values, got {data.size}')
    return Float64MultiArray(layout=_layout(DUTY_CYCLE_LABEL, 9), data=data)


def valve_command(values4: Iterable[int]) -> Any:
    """Return the std_msgs/UInt8MultiArray of the 4 valve states U1..U4 (0/1)."""
    raw = [int(v) for v in values4]
    if len(raw) != 4 or any(v not in (0, 1) for v in raw):
        raise ValueError(f'valve_command needs 4 values in {{0, 1}}, got {raw}')
    return UInt8MultiArray(layout=_layout(VALVE_COMMAND_LABEL, 4),
                           data=np.array(raw, dtype=np.uint8))


def controller_state(values: Iterable[float],
                     labels: Sequence[str] = CONTROLLER_STATE_LABELS) -> Any:
    """Return controller_state: Float64MultiArray labelled 'state:u,s,...'."""
    data = _f64(list(values))
    labels = [str(x) for x in labels]
    if data.size != len(labels):
        raise ValueError(f'{data.size} values but {len(labels)} labels')
    if any(',' in x for x in labels):
        raise ValueError(f'labels must not contain commas: {labels}')
    return Float64MultiArray(
        layout=_layout(CONTROLLER_STATE_PREFIX + ','.join(labels), data.size), data=data)


def layout_labels(msg: Any) -> list[str]:
    """Return the labels of a 'kind:a,b,c' labelled 1-D multi-array (else [])."""
    if not msg.layout.dim:
        return []
    label = msg.layout.dim[0].label
    return label.split(':', 1)[1].split(',') if ':' in label else []


def reference(t_ns: int, y: float, yd: float, ydd: float, yddd: float) -> Any:
    """Return the trajectory_msgs/JointTrajectory reference sample (one point)."""
    point = JointTrajectoryPoint(
        positions=_f64(y), velocities=_f64(yd), accelerations=_f64(ydd),
        effort=_f64(yddd), time_from_start=Duration(sec=0, nanosec=0))
    return JointTrajectory(header=header(t_ns), joint_names=[JOINT_NAME], points=[point])


def clock(t_ns: int) -> Any:
    """Return a rosgraph_msgs/Clock."""
    return Clock(clock=stamp(t_ns))


def diagnostics(t_ns: int, statuses: Iterable[Sequence[Any]]) -> Any:
    """
    Return a diagnostic_msgs/DiagnosticArray.

    statuses: (level, name, message, {key: value}) tuples, optionally with a
    fifth element hardware_id; values are converted with str().
    """
    out = []
    for entry in statuses:
        level, name, message, values = entry[:4]
        hardware_id = entry[4] if len(entry) > 4 else ''
        level = int(level)
        if not 0 <= level <= 255:
            raise ValueError(f'diagnostic level {level} is not a byte')
        kvs: Mapping[Any, Any] = values or {}
        out.append(DiagnosticStatus(
            level=level, name=str(name), message=str(message), hardware_id=str(hardware_id),
            values=[KeyValue(key=str(k), value=str(v)) for k, v in kvs.items()]))
    return DiagnosticArray(header=header(t_ns), status=out)
