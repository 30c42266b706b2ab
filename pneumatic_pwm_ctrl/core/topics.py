"""
The one table of the package's messages: topic, type, rate, stamp, fields and units.

Every reader derives from :data:`MESSAGES`: the node table (core/loop/graph.py: each
node's endpoints take their type and rate from here), the recorder (which topics of an
actuator it records, which carry no header and which are latched), the bag builders
and readers (bag/messages.py: types, the multi-array layout labels), the nodes'
multi-array layouts, the runner's trace and the analysis (the controller_state
labels), and docs/GRAPH.md's message table.  Adding a field of controller_state is
one line here (and the law that fills it); adding a topic is one entry here and its
endpoints in the node table.

Names are relative to the actuator namespace (/actuator, /master, /slave) except the
absolute /clock and /diagnostics.  ``stamp`` says where a message's sample time is:
``header`` (header.stamp = t_k), ``clock`` (the message is a time), ``none`` (no header:
the n-th message of a sample topic answers sample n; the recorder stamps it so) or
``latched`` (transient local, depth 1, published once and on a change).
"""

from typing import NamedTuple

from .pwm.modes import MODE_NAMES


class Field(NamedTuple):
    """One value of a message: its label, where it travels, unit and meaning."""

    name: str
    where: str
    unit: str
    desc: str


class Message(NamedTuple):
    """One topic's message: type, rate, where its time is, fields; recorded per actuator."""

    name: str
    type: str  # noqa: A003 - the field name the tables and docs use
    rate: str
    stamp: str
    fields: tuple
    actuator: bool = True   # in the actuator namespace (else in the root namespace)
    recorded: bool = True   # the bag recorder records it
    label: str = ''     # multi-array layout label prefix ('mode', 'valve', 'state')
    desc: str = ''

    @property
    def qos(self) -> str:
        """Return the QoS class: 'sample' (nodes/common.py data_qos), 'latched' or 'default'."""
        if self.stamp == 'latched':
            return 'latched'
        return 'sample' if self.rate == SAMPLE else 'default'


SAMPLE = 'every sample (500 Hz)'
JS = 'sensor_msgs/msg/JointState'
FP = 'sensor_msgs/msg/FluidPressure'
WS = 'geometry_msgs/msg/WrenchStamped'
F64 = 'std_msgs/msg/Float64MultiArray'
U8 = 'std_msgs/msg/UInt8MultiArray'
JT = 'trajectory_msgs/msg/JointTrajectory'
CLOCK = 'rosgraph_msgs/msg/Clock'
STRING = 'std_msgs/msg/String'
DIAG = 'diagnostic_msgs/msg/DiagnosticArray'

#: The valves U1..U4 (the modes M1..M9: core/pwm/modes.py): the multi-arrays' elements.
VALVE_NAMES = ('U1', 'U2', 'U3', 'U4')

_FAULTS = ("the sample's safe-state cause, core.safety.guard.FAULT_CODES (0: the law ran; "
           'docs/GRAPH.md lists them)')

MESSAGES = {m.name: m for m in (
    Message('joint_states', JS, SAMPLE, 'header', (
        Field('y', 'position[0]', 'm', 'measured piston position, centred frame'),
        Field('velocity', 'velocity[0]', 'm/s', "plant_sim: the simulator's true y'; "
              'sensor_driver: filtered difference of the LVDT (logging only, no law uses it)'),
        Field('tau', 'effort[0]', 'N', 'actuator force A_P P_P - A_N P_N - (A_P - A_N) P_atm '
              'from the measured pressures'),
    ), desc='name ["piston"], the joint of robot_description'),
    Message('pressure_p', FP, SAMPLE, 'header', (
        Field('p_p', 'fluid_pressure', 'Pa', 'chamber P pressure, absolute (variance: the '
              "sensor noise's)"),
    )),
    Message('pressure_n', FP, SAMPLE, 'header', (
        Field('p_n', 'fluid_pressure', 'Pa', 'chamber N pressure, absolute'),
    )),
    Message('load_cell', WS, SAMPLE, 'header', (
        Field('force', 'wrench.force.x', 'N', 'measured external force on the piston along +y '
              '(the hand on the master, the environment on the slave)'),
    )),
    Message('external_force', WS, SAMPLE, 'header', (
        Field('hand_force', 'wrench.force.x', 'N', 'input of plant_sim: the force applied on '
              "the piston along +y (operator_sim's hand)"),
    )),
    Message('reference', JT, SAMPLE, 'header', (
        Field('y_d', 'points[0].positions[0]', 'm', 'position reference'),
        Field("y_d'", 'points[0].velocities[0]', 'm/s', 'its velocity'),
        Field("y_d''", 'points[0].accelerations[0]', 'm/s^2', 'its acceleration'),
        Field("y_d'''", 'points[0].effort[0]', 'm/s^3', 'its jerk (the MBC feed-forward, '
              'eq. (15))'),
    ), desc='joint_names ["piston"]'),
    Message('force_reference', WS, SAMPLE, 'header', (
        Field('tau_d', 'wrench.force.x', 'N', "the master's desired actuator force"),
    )),
    Message('duty_cycle', F64, SAMPLE, 'none', tuple(
        Field(m, f'data[{i}]', '1', f'duty cycle d_{i + 1} of mode {m} over the PWM period')
        for i, m in enumerate(MODE_NAMES)), label='mode', desc='sum 1'),
    Message('valve_command', U8, SAMPLE, 'none', tuple(
        Field(u, f'data[{i}]', '0/1', f'valve {u} open') for i, u in enumerate(VALVE_NAMES)),
        label='valve', desc='one of the nine modes of Table I'),
    Message('controller_state', F64, SAMPLE, 'none', (
        Field('u', 'data[0]', '1', 'the law input u in [-1, 1] (eq. (17))'),
        Field('s', 'data[1]', 'm/s^2', 'sliding surface s (eq. (11); the force law: s_f, N)'),
        Field('f', 'data[2]', 'm/s^3', 'model drift f (eq. (3); the force law: filtered e_f)'),
        Field('b6', 'data[3]', 'm/s^3', 'b2 + b4, the gain of u >= 0 (eq. (9))'),
        Field('b7', 'data[4]', 'm/s^3', 'b3 + b5, the gain of u < 0'),
        Field('profile', 'data[5]', '0/1/2', '7-mode profile in force: 0 pressurising '
              '(Table III), 1 venting (Table IV); 2 the 9-mode map'),
        Field('fault', 'data[6]', 'code', _FAULTS),
    ), label='state', desc='law internals for analysis, every sample (publish_state), also '
       'in a safe state; the bag report and summary count the safe state from fault'),
    Message('lockstep_ready', CLOCK, SAMPLE, 'clock', (
        Field('t', 'clock', 's', 'a follower plant stepped to t_{k+1}'),
    )),
    Message('robot_description', STRING, 'once, transient local, and on a rig.* change '
            '(URDF of the actuator, core/plant/description.py)', 'latched', (
                Field('urdf', 'data', '', 'the URDF of the actuator'),
            )),
    Message('/clock', CLOCK, SAMPLE, 'clock', (
        Field('t', 'clock', 's', 'simulated time t_k (lockstep)'),
    ), actuator=False),
    Message('/diagnostics', DIAG, '1 Hz', 'header', (
        Field('status', 'status[]', '', "every node's health and counters"),
    ), actuator=False),
    Message('stiffness_setpoint', FP, 'on change (MBC9: P_P + P_N set point, Pa)', 'header', (
        Field('pressure_sum', 'fluid_pressure', 'Pa', "the 9-mode law's P_P + P_N set point"),
    ), recorded=False),
    Message('/emergency_stop', 'std_msgs/msg/Bool', 'on demand (true: latch M1)', 'none', (
        Field('stop', 'data', 'bool', 'true: every valve-side node latches M1 (docs/rig.md)'),
    ), actuator=False, recorded=False),
    Message('/run_end', 'std_msgs/msg/Empty', 'once, when the plant ends its run as planned',
            'none', (), actuator=False, recorded=False,
            desc='the watchdogs of the other processes stand down on it'),
)}

#: Topics recorded per actuator namespace and their types.
ACTUATOR_TOPICS = {m.name: m.type for m in MESSAGES.values() if m.actuator and m.recorded}
#: Every recorded topic (actuator ones relative, root ones absolute) and its type.
RECORDED_TYPES = {m.name: m.type for m in MESSAGES.values() if m.recorded}
#: Actuator topics without a header: the recorder stamps the n-th message with sample n.
UNSTAMPED = tuple(m.name for m in MESSAGES.values() if m.actuator and m.stamp == 'none')
#: Latched actuator topics: the recorder takes their history, stamped with the run's clock.
LATCHED = tuple(m.name for m in MESSAGES.values() if m.actuator and m.stamp == 'latched')


def labels(topic: str) -> tuple:
    """Return the field labels of ``topic`` in message order."""
    return tuple(f.name for f in MESSAGES[topic].fields)


def layout_label(topic: str) -> str:
    """Return a multi-array's layout label, e.g. 'state:u,s,f,b6,b7,profile,fault'."""
    m = MESSAGES[topic]
    return f'{m.label}:' + ','.join(labels(topic))


#: controller_state's fields: the law's outputs (core.laws.position.ControlOutput after
#: ``duty``) and the safe-state cause.
CONTROLLER_STATE_LABELS = labels('controller_state')
LAW_STATE_FIELDS = CONTROLLER_STATE_LABELS[:-1]
