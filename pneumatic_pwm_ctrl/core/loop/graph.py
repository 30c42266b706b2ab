"""
The ROS graph as data: nodes, their parameters, topics and data flow (no rclpy).

One table serves every reader: the nodes declare their parameters from it
(``nodes/params.py``), the offline runner (core/loop/experiment.py) steps the blocks in
the order of :data:`FLOW`, the launcher wires the processes from it,
``scripts/gen_graph_doc.py`` writes docs/GRAPH.md from it, and
test/test_graph_introspection.py checks the running graph against it.  Parameter
groups come from the core ParamSet classes (names ``<group>.<field>``, units, ranges,
descriptions, sources and whether they may change while running, from the field
metadata).
"""

from typing import Any, NamedTuple, Optional

from ..laws.registry import POSITION_LAWS
from ..params import GROUPS
from ..topics import CLOCK, DIAG, MESSAGES, SAMPLE


class Param(NamedTuple):
    """A node-level parameter (units in ``desc``; ``range`` (lo, hi) or None)."""

    name: str
    default: Any
    desc: str
    read_only: bool = False
    range: Optional[tuple] = None  # noqa: A003 - the field name the tables use
    choices: Optional[tuple] = None


class Topic(NamedTuple):
    """A topic endpoint: relative or absolute name, type, 'pub' | 'sub', rate, when."""

    name: str
    type: str  # noqa: A003 - the field name the tables and docs use
    direction: str
    rate: str
    when: str = 'always'


class Service(NamedTuple):
    """A service of a node: relative or private name, type, what it does, when."""

    name: str
    type: str  # noqa: A003 - the field name the tables and docs use
    desc: str
    when: str = 'always'


CLOCK_MODES = ('lockstep', 'realtime')
#: The position_controller's laws: core/laws/registry.py (plain data, no law imported).
LAWS = POSITION_LAWS

COMMON = [
    Param('clock_mode', 'lockstep', "time base: 'lockstep' (sample by sample on /clock, "
          "use_sim_time) or 'realtime' (wall clock, never waits)", True, None, CLOCK_MODES),
    Param('scenario', '', 'named scenario (E1..E7) or scenario YAML whose values become '
          "this node's parameter defaults; '' = the core defaults", True),
    Param('outside_inputs', 'refuse', 'an input topic a node of the same process '
          "publishes (the message is handed over, no DDS): 'refuse' = only that node "
          'drives it, messages from other processes are set aside and counted '
          "(/diagnostics 'outside: TOPIC'); 'accept' = ROS's usual rule, any "
          "publisher's valid message is taken too (nodes/sample_path/bus.py)", True, None,
          ('refuse', 'accept')),
]

PEV = 'rcl_interfaces/msg/ParameterEvent'


def pub(name: str, when: str = 'always') -> Topic:
    """Return the publisher of message ``name`` (core/topics.py: type, rate; a prefix kept)."""
    return _endpoint(name, 'pub', when)


def sub(name: str, when: str = 'always') -> Topic:
    """Return the subscription of message ``name`` (core/topics.py: type, rate)."""
    return _endpoint(name, 'sub', when)


def _endpoint(name, direction, when):
    base = name if name in MESSAGES else name.rpartition('/')[2]
    m = MESSAGES[base]
    return Topic(name, m.type, direction, m.rate, when)


#: The controllers' flag of the simulated stack (core.loop.wiring sets it for its loops).
SIMULATED_PLANT = Param('simulated_plant', False,
                        "the loop's plant is plant_sim (set by pneumatic_graph and the "
                        "offline runner): safety.soft_limit_recovery 'auto' then returns; "
                        'false (hardware) holds', True)
DIAG_TOPIC = pub('/diagnostics')
ESTOP_TOPIC = sub('/emergency_stop')
#: A plant that ends its run as planned says so once; the watchdogs of the nodes in
#: other processes stand down on it (nodes/spin.py does the same inside a process).
RUN_END_PUB = pub('/run_end')
RUN_END_SUB = sub('/run_end')
TRANSITION_TOPIC = Topic('~/transition_event', 'lifecycle_msgs/msg/TransitionEvent', 'pub',
                         'on each lifecycle transition', 'lifecycle node')

#: The sensor topics of one actuator sample: the offline runner passes them as one
#: core Measurement (signal ``<ns>/sensors``), a node receives them as four messages.
SENSOR_TOPICS = ('pressure_p', 'pressure_n', 'load_cell', 'joint_states')


#: The sensor topics as the tables list them: joint_states first.
SENSORS_LISTED = SENSOR_TOPICS[-1:] + SENSOR_TOPICS[:-1]


def sensor_publishers() -> list:
    """Return the endpoints of what publishes an actuator's sensors (and its URDF)."""
    return [pub(t) for t in SENSORS_LISTED] + [pub('robot_description')]


def controller_topics(reference: str, *extra: Topic) -> list:
    """Return a controller's endpoints: the four sensors, its ``reference``, then its outputs."""
    return ([sub(t) for t in SENSORS_LISTED] + [sub(reference), *extra]
            + [pub('duty_cycle'), pub('controller_state', 'publish_state'), RUN_END_SUB,
               DIAG_TOPIC])


AUTO_ARM_SIM = Param('auto_arm', True, 'arm (lifecycle activate) by itself at the first '
                     'plausible sensor sample (core.safety.arming.arm_check)', True)
AUTO_ARM_RIG = Param('auto_arm', False, 'arm (lifecycle activate) by itself at the first '
                     "plausible sensor sample; false: only on 'ros2 lifecycle set NODE "
                     "activate'", True)

NODES = {
    'plant_sim': {
        'summary': 'one simulated actuator (core.plant.cylinder.PneumaticPlant); in lockstep the '
                   'clock owner publishes /clock and advances it when every plant stepped',
        'groups': ['rig', 'plant', 'sampling', 'safety', 'arming'],
        'params': [
            AUTO_ARM_SIM,
            Param('command_source', '', 'fully qualified name of the node whose valve_command '
                  'this node acts on; another publisher on the topic is a fault and the safe '
                  "state holds (nodes/command_guard.py); '' = the first publisher seen", True),
            Param('clock_owner', False, 'lockstep: this plant publishes /clock (exactly one '
                  'per run)', True),
            Param('seed', 0, 'sensor-noise seed (the pair: master N, slave N + 1)', True,
                  (0, 2 ** 31 - 1)),
            Param('duration', 0.0, 'stop after this long (s; simulated in lockstep, wall in '
                  'realtime); 0 = the scenario duration if a scenario is set, else run '
                  'until stopped', True, (0.0, 1e6)),
            Param('plant_group', 'plant', 'scenario group that gives the plant defaults: '
                  "'plant', 'master_plant' or 'slave_plant'", True, None,
                  ('plant', 'master_plant', 'slave_plant')),
            Param('wait_for_external_force', False, 'lockstep: wait for external_force of '
                  'sample k before stepping (the master with operator_sim)', True),
            Param('lockstep_peers', '', 'clock owner: comma-separated namespaces of the '
                  'other plants whose lockstep_ready it waits for', True),
            Param('wait_for_nodes', '', 'clock owner: comma-separated node names '
                  '(/ns/name) that must be up before sample 0', True),
            Param('startup_delay', 1.0, 'clock owner: settle time after the graph is up '
                  'before sample 0 (s)', True, (0.0, 60.0)),
            Param('wait_for_recorder', '', 'clock owner or realtime plant: start sample 0 '
                  'only after this bag_recorder (/ns/name) published <name>/ready; '
                  "'' = do not wait", True),
        ],
        'topics': sensor_publishers() + [
            RUN_END_PUB,
            sub('valve_command'),
            sub('external_force'),
            pub('/clock', 'lockstep, clock owner'),
            sub('/clock', 'lockstep, follower'),
            pub('lockstep_ready', 'lockstep, follower'),
            sub('<peer>/lockstep_ready', 'lockstep, clock owner with lockstep_peers'),
            Topic('<recorder>/ready', 'std_msgs/msg/String', 'sub', 'once',
                  'wait_for_recorder'),
            Topic('<recorder>/progress', CLOCK, 'sub', 'every 50 samples',
                  'lockstep, wait_for_recorder in another process'),
            ESTOP_TOPIC, TRANSITION_TOPIC,
            DIAG_TOPIC,
        ],
    },
    'position_controller': {
        'summary': 'position law MBC3/5/7/9 (sliding mode, PWM duty) or SC3/SC7 (one '
                   'mode per sample)',
        'groups': ['rig', 'model', 'estimator', 'mbc', 'sc', 'stiffness', 'sampling', 'safety'],
        'params': [
            Param('law', 'MBC7', 'position law', True, None, LAWS),
            Param('publish_state', True, 'publish controller_state (law internals)', False),
            SIMULATED_PLANT,
        ],
        'topics': controller_topics('reference', sub('stiffness_setpoint')),
    },
    'force_controller': {
        'summary': 'master force switching law, 3 or 7 modes (one mode per sample)',
        'groups': ['rig', 'model', 'force', 'sampling', 'safety'],
        'params': [
            Param('modes', 7, 'mode count: 3 or 7', True, (3, 7)),
            Param('publish_state', True, 'publish controller_state (law internals)', False),
            SIMULATED_PLANT,
        ],
        'topics': controller_topics('force_reference'),
    },
    'pwm_scheduler': {
        'summary': 'duty-cycle vector -> valve states per slot (core.pwm.scheduler.PwmScheduler)',
        'groups': ['rig', 'model', 'pwm', 'sampling', 'safety'],
        'params': [
            Param('command_source', '', 'fully qualified name of the node whose duty_cycle '
                  'this node acts on; another publisher on the topic is a fault and the safe '
                  "state holds (nodes/command_guard.py); '' = the first publisher seen", True),
            Param('mode_per_sample', False, 'one-slot periods: apply the commanded mode now '
                  '(SC laws and the force controller)', True),
        ],
        'topics': [
            sub('duty_cycle'),
            pub('valve_command'),
            RUN_END_SUB,
            DIAG_TOPIC,
        ],
    },
    'reference_generator': {
        'summary': 'position reference y_d and derivatives for each joint_states sample',
        'groups': ['reference', 'sampling', 'safety'],
        'params': [],
        'topics': [
            sub('joint_states'),
            pub('reference'),
            DIAG_TOPIC,
        ],
    },
    'teleop_coordinator': {
        'summary': 'master position -> slave reference, slave contact force -> master '
                   'force reference, across the link (core.teleop.link.TeleopLink: delay, jitter, '
                   'loss, optional TDPA)',
        'groups': ['teleop', 'sampling', 'safety'],
        'params': [],
        'topics': [
            sub('master/joint_states'),
            sub('slave/load_cell'),
            pub('slave/reference'),
            pub('master/force_reference'),
            DIAG_TOPIC,
        ],
    },
    'operator_sim': {
        'summary': 'simulated hand on the master: HandImpedance toward OperatorIntent',
        'groups': ['operator', 'sampling', 'safety'],
        'params': [
            Param('duration', 20.0, 'run length the intent pattern spans (s)', True,
                  (1e-3, 1e6)),
        ],
        'topics': [
            sub('joint_states'),
            pub('external_force'),
            DIAG_TOPIC,
        ],
    },
    'valve_driver': {
        'summary': 'four real valves on Linux GPIO (gpiod v2), watchdog, interlock and '
                   'arming (lifecycle)',
        'groups': ['rig', 'arming'],
        'params': [
            AUTO_ARM_RIG,
            Param('output_clock', 'immediate', "'immediate': write each valid command at "
                  "once; 'external': hold it until the process's sample clock releases it "
                  '(the composed rig stack; no sensor subscriptions then)', True, None,
                  ('immediate', 'external')),
            Param('gpio_backend', 'gpiod', "'gpiod': the GPIO character device; 'external': "
                  'the process sets the lines (the fake rig, a composed process only)', True,
                  None, ('gpiod', 'external')),
            Param('command_source', '', 'fully qualified name of the node whose valve_command '
                  'this node acts on; another publisher on the topic is a fault and the safe '
                  "state holds (nodes/command_guard.py); '' = the first publisher seen", True),
            Param('chip', '/dev/gpiochip0', 'GPIO character device', True),
            Param('lines', [0, 1, 2, 3], 'GPIO line offsets of U1, U2, U3, U4', True),
            Param('active_low', False, 'valve lines are active-low', True),
            Param('watchdog_timeout', 0.05, 'close every valve (M1) when no valve_command '
                  'came for this long (s)', False, (1e-3, 10.0)),
            Param('consumer', 'pneumatic_valve_driver', 'GPIO consumer label', True),
        ],
        'topics': [
            sub('valve_command'),
            sub('joint_states', "output_clock 'immediate' (arming)"),
            sub('pressure_p', "output_clock 'immediate' (arming)"),
            sub('pressure_n', "output_clock 'immediate' (arming)"),
            ESTOP_TOPIC, TRANSITION_TOPIC,
            DIAG_TOPIC,
        ],
    },
    'bag_recorder': {
        'summary': 'records every topic of the run (raw CDR) into a rosbag2 MCAP bag, '
                   'with the parameters of every node',
        'groups': ['sampling'],
        'params': [
            Param('bag_path', '', 'bag directory to create (must not exist)', True),
            Param('namespaces', '/actuator', 'comma-separated actuator namespaces to '
                  'record', True),
            Param('idle_exit', 0.0, 'close the bag and exit when no sample topic delivered '
                  'for this long after the first (s); 0 = run until stopped', True,
                  (0.0, 3600.0)),
            Param('wait_for_nodes', '', 'comma-separated nodes (/ns/name) whose publishers '
                  "must all be matched before ~/ready is published; '' = no handshake",
                  True),
        ],
        'topics': [
            Topic('<ns>/<every actuator topic>', '(as published)', 'sub', SAMPLE),
            sub('/clock'),
            Topic('/diagnostics', DIAG, 'sub', '1 Hz per node'),
            Topic('/parameter_events', PEV, 'sub', 'on change'),
            Topic('~/ready', 'std_msgs/msg/String', 'pub', 'once', 'wait_for_nodes'),
            Topic('~/progress', CLOCK, 'pub', 'every 50 samples', 'lockstep'),
        ],
    },
    'rig_clock': {
        'summary': 'the one sample clock of the composed rig stack: releases the valve '
                   'command, then samples the sensors (sensor_driver.sample_once); with '
                   'fake_rig the simulated plant behind a fake IIO tree (lockstep owner)',
        'groups': ['rig', 'plant', 'sampling', 'sensors'],
        'params': [
            Param('fake_rig', False, "the package's plant writes a fake IIO tree at "
                  'sensors.sysfs_root and reads the valve lines (valve_driver gpio_backend '
                  'external): the rig stack on any machine', True),
            Param('fake_adc', 'ADC16', 'fake_rig: the ADC of the fake tree (16-bit '
                  'ADS8688-like or 12-bit signed)', True, None, ('ADC16', 'ADC12')),
            Param('seed', 0, 'fake_rig: sensor-noise seed of the plant', True,
                  (0, 2 ** 31 - 1)),
            Param('duration', 0.0, 'stop after this long (s; simulated in lockstep, wall in '
                  'realtime); 0 = the scenario duration in lockstep, else until stopped',
                  True, (0.0, 1e6)),
            Param('wait_for_nodes', '', 'comma-separated node names (/ns/name) that must '
                  'be up before sample 0', True),
            Param('startup_delay', 1.0, 'settle time after the graph is up before sample 0 '
                  '(s)', True, (0.0, 60.0)),
            Param('wait_for_recorder', '', 'start sample 0 only after this bag_recorder '
                  "(/ns/name) published <name>/ready; '' = do not wait", True),
        ],
        'topics': [
            pub('/clock', 'lockstep (fake_rig)'),
            Topic('<recorder>/progress', CLOCK, 'sub', 'every 50 samples',
                  'lockstep, wait_for_recorder in another process'),
            DIAG_TOPIC,
        ],
    },
    'sensor_driver': {
        'summary': "the rig's LVDT, chamber pressures and load cell through a Linux IIO "
                   'ADC (sysfs or buffered), published as plant_sim publishes them; a '
                   'faulty sample is withheld (ERROR)',
        'groups': ['sensors', 'rig', 'model', 'sampling', 'arming'],
        'params': [
            Param('auto_arm', True, 'activate (publish) by itself at the first sample that '
                  'passes the fault rules and core.safety.arming.arm_check; inactive it publishes '
                  'nothing', True),
            Param('sample_clock', 'auto', "'auto': a steady timer at sampling.period "
                  "(realtime) or each /clock t_k (lockstep); 'external': only when the "
                  'process calls sample_once(t_ns) (a composed rig stack)', True, None,
                  ('auto', 'external')),
        ],
        'topics': sensor_publishers() + [
            sub('/clock', 'lockstep, sample_clock auto'),
            TRANSITION_TOPIC,
            DIAG_TOPIC,
        ],
    },
}

#: Parameters every rclpy node has besides the declared ones (`ros2 param list`).
BUILTIN_PARAMS = ('use_sim_time', 'start_type_description_service')


def group_params(group):
    """
    Yield (name, default, unit, lo, hi, desc, source, fixed) for a group's fields.

    ``fixed``: the field may not change on a running node (read-only, or not live).
    """
    cls = GROUPS[group]
    live = set(cls.live_fields())
    for name, default, unit, lo, hi, desc, source, _ in cls.describe():
        yield (f'{group}.{name}', default, unit, lo, hi, desc, source, name not in live)


#: Every rclpy node's parameter services (``ros2 param``) and type description service.
NODE_SERVICES = [
    Service(f'~/{name}', f'rcl_interfaces/srv/{srv}', desc) for name, srv, desc in (
        ('describe_parameters', 'DescribeParameters', 'ros2 param describe'),
        ('get_parameter_types', 'GetParameterTypes', 'parameter types'),
        ('get_parameters', 'GetParameters', 'ros2 param get'),
        ('list_parameters', 'ListParameters', 'ros2 param list'),
        ('set_parameters', 'SetParameters', 'ros2 param set (fields marked live)'),
        ('set_parameters_atomically', 'SetParametersAtomically', 'several at once'))
] + [Service('~/get_type_description', 'type_description_interfaces/srv/GetTypeDescription',
             'the message types of its topics (start_type_description_service)')]
#: A lifecycle node's services (``ros2 lifecycle``).
LIFECYCLE_SERVICES = [
    Service(f'~/{name}', f'lifecycle_msgs/srv/{srv}', desc) for name, srv, desc in (
        ('change_state', 'ChangeState', 'ros2 lifecycle set NODE activate|deactivate|...: '
                                        'activate arms the valve side'),
        ('get_state', 'GetState', 'ros2 lifecycle get NODE'),
        ('get_available_states', 'GetAvailableStates', 'the states'),
        ('get_available_transitions', 'GetAvailableTransitions', 'the transitions from now'),
        ('get_transition_graph', 'GetAvailableTransitions', 'every transition'))
]
TRIGGER = 'std_srvs/srv/Trigger'
#: The valve side's emergency stop (nodes/arming_node.py).
ARMING_SERVICES = [
    Service('~/emergency_stop', TRIGGER, 'latch M1 (every valve closed) and deactivate'),
    Service('~/clear_emergency_stop', TRIGGER, 'release the latch into inactive: the valves '
                                               'stay closed until activate'),
]
#: A controller's release of a latched soft limit (nodes/controller_base.py).
CLEAR_FAULT = Service('~/clear_fault', TRIGGER,
                      'release a latched soft limit once the piston is inside the window again')
#: The node kinds' own services, besides NODE_SERVICES.
SERVICES = {
    'plant_sim': LIFECYCLE_SERVICES + ARMING_SERVICES,
    'valve_driver': LIFECYCLE_SERVICES + ARMING_SERVICES,
    'sensor_driver': LIFECYCLE_SERVICES,
    'position_controller': [CLEAR_FAULT],
    'force_controller': [CLEAR_FAULT],
}


def node_services(node: str) -> list:
    """Return every Service a node of kind ``node`` offers (``ros2 service list``)."""
    return NODE_SERVICES + SERVICES.get(node, [])


def node_param_names(node: str) -> list:
    """Return the sorted parameter names `ros2 param list` shows for a node."""
    spec = NODES[node]
    names = [p.name for p in (*COMMON, *spec['params'])]
    for g in spec['groups']:
        names.extend(n for n, *_ in group_params(g))
    return sorted(set(names) | set(BUILTIN_PARAMS))


#: Per-sample data flow of each node kind: (output topic, input topics, block method).
#: Topic names are relative to the node's namespace, as in NODES (a test checks that
#: every entry is a sample topic the node publishes or subscribes).  The plants are the
#: sources: their sensor sample exists at the start of a sample; they consume their
#: valve_command and external_force at its end.
FLOW = {
    'plant_sim': [],
    'reference_generator': [('reference', ('joint_states',), 'step')],
    'position_controller': [('duty_cycle', ('joint_states', 'reference'), 'step')],
    'force_controller': [('duty_cycle', ('joint_states', 'force_reference'), 'step')],
    'pwm_scheduler': [('valve_command', ('duty_cycle',), 'step')],
    'operator_sim': [('external_force', ('joint_states',), 'step')],
    'teleop_coordinator': [
        ('slave/reference', ('master/joint_states', 'slave/load_cell'), 'slave_reference'),
        ('master/force_reference', ('master/joint_states', 'slave/load_cell'),
         'master_force_reference'),
    ],
}
#: What a plant consumes at the end of each sample (a missing producer: zero force).
PLANT_INPUTS = ('valve_command', 'external_force')


def resolve(namespace: str, name: str) -> str:
    """Return the absolute name of a topic ``name`` of a node in ``namespace``."""
    if name.startswith('/'):
        return name
    return f"{namespace.rstrip('/')}/{name}"


def signal(namespace: str, topic: str) -> str:
    """Return the offline runner's signal for a topic: the four sensor topics are one."""
    full = resolve(namespace, topic)
    head, _, base = full.rpartition('/')
    return f'{head}/sensors' if base in SENSOR_TOPICS else full
