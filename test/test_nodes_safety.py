"""
The nodes' safety layer in-process: settle after a restart, watchdogs, soft limits.

In-process rclpy nodes (own domain id, localhost discovery, never spun); their
callbacks are called directly and their publishers captured.  What is checked:
a lockstep controller that joins a running graph answers only the newest sample
of the replayed history; stale and out-of-order stamps never reach the law; the
realtime watchdogs of controller and scheduler put out the all-closed state and
an ERROR, and recover on the next good input; the soft limit holds M1 until it is
released (hardware: ``simulated_plant`` false) or drives back at a bounded duty and
hands over to the law (``simulated_plant`` true), controller_state carrying the fault
code every sample; an invalid law output never leaves the node; bad parameters are
refused at start-up and at run time and change nothing.
"""

import math
import time

from harness import pick_domain_id
from pneumatic_pwm_ctrl.core.params import ParameterError
from pneumatic_pwm_ctrl.core.safety.guard import CLOSED_VALVES, SAFE_DUTY
from pneumatic_pwm_ctrl.core.safety.validation import check_duty
import pytest

DT_NS = 2_000_000


def _param(name, value):
    from rclpy.parameter import Parameter
    return Parameter(name, value=value)


def _stamp(msg, t_ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
    return msg


def _feed(node, t_ns, y=0.0, y_d=0.01, only=None):
    """Call the controller's input callbacks with one consistent sample stamped t_ns."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import FluidPressure, JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    inp = node.inputs
    ref = JointTrajectory(points=[JointTrajectoryPoint(positions=[y_d], velocities=[0.0],
                                                       accelerations=[0.0], effort=[0.0])])
    calls = {
        'pressure_p': (inp._on_pp, FluidPressure(fluid_pressure=2.0e5)),
        'pressure_n': (inp._on_pn, FluidPressure(fluid_pressure=2.0e5)),
        'load_cell': (inp._on_lc, WrenchStamped()),
        'reference': (inp._on_ref, ref),
        'joint_states': (inp._on_js, JointState(position=[y], velocity=[0.0], effort=[0.0])),
    }
    for name, (cb, msg) in calls.items():
        if only is None or name in only:
            cb(_stamp(msg, t_ns))


def _capture(pub):
    sent = []
    pub.publish = lambda msg: sent.append(list(msg.data))
    return sent


def _realtime():
    return [_param('clock_mode', 'realtime')]


def test_lockstep_controller_joining_a_running_graph_answers_only_the_newest_sample(ros):
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController()
    try:
        sent = _capture(ctrl.pub_duty)
        for k in range(200, 205):                 # replayed history of samples 200..204
            _feed(ctrl, k * DT_NS)
        assert sent == [] and ctrl.inputs.settling
        ctrl.inputs._settle_check()               # not quiet yet: nothing happens
        assert sent == []
        ctrl.inputs._last_input = time.monotonic() - 1.0
        ctrl.inputs._settle_check()
        assert len(sent) == 1 and ctrl.inputs.done == 204 * DT_NS
        rejected = ctrl.counters['rejected']
        _feed(ctrl, 203 * DT_NS)                  # history that arrives late: stale
        assert len(sent) == 1 and ctrl.counters['rejected'] == rejected + 5
        _feed(ctrl, 205 * DT_NS)                  # the live next sample
        assert len(sent) == 2 and ctrl.inputs.done == 205 * DT_NS
        _feed(ctrl, 205 * DT_NS + 1000)           # off the sample grid
        _feed(ctrl, 230 * DT_NS)                  # far ahead of the chain
        assert len(sent) == 2
        assert any('grid' in c for c in ctrl.rejections)
        assert any('ahead' in c for c in ctrl.rejections)
    finally:
        ctrl.destroy_node()


def test_realtime_controller_watchdog_holds_m1_and_recovers(ros):
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController(parameter_overrides=_realtime())
    try:
        sent = _capture(ctrl.pub_duty)
        diag = _capture_diag(ctrl)
        ctrl._watchdog_check()                    # never fed: not a fault yet
        assert sent == [] and not ctrl.faults
        now = ctrl.wall_ns()
        _feed(ctrl, now)
        assert len(sent) == 1 and check_duty(sent[0]) == ''
        ctrl.watchdog.last -= 1.0                 # one second without a sample
        ctrl._watchdog_check()
        ctrl._watchdog_check()
        assert sent[1:] == [list(SAFE_DUTY)]         # sent once, not repeated
        assert 'no_sensor_data' in ctrl.faults and ctrl.counters['watchdog_trips'] == 1
        assert diag[-1][0] == 2 and 'no_sensor_data' in diag[-1][1]['faults']
        _feed(ctrl, ctrl.wall_ns())
        assert not ctrl.faults and ctrl.counters['law_resets'] == 1
        assert diag[-1][0] == 0 and diag[-1][1]['faults'] == ''
        n = len(sent)
        _feed(ctrl, ctrl.wall_ns() - 200_000_000)   # 200 ms old: stale, rejected
        _feed(ctrl, ctrl.wall_ns() + 100_000_000)   # 100 ms ahead: rejected
        assert len(sent) == n
        assert any('stale' in c for c in ctrl.rejections)
        assert any('future' in c for c in ctrl.rejections)
        _feed(ctrl, ctrl.wall_ns())
        assert len(sent) == n + 1
    finally:
        ctrl.destroy_node()


def _capture_diag(node):
    """Capture (level, {key: value}) of every /diagnostics publication of a node."""
    out = []

    def publish(arr):
        st = arr.status[0]
        out.append((st.level[0] if isinstance(st.level, bytes) else st.level,
                    {kv.key: kv.value for kv in st.values}))
    node._diag_pub.publish = publish
    return out


def test_realtime_controller_needs_fresh_inputs_besides_joint_states(ros):
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController(parameter_overrides=_realtime())
    try:
        sent = _capture(ctrl.pub_duty)
        _feed(ctrl, ctrl.wall_ns() - 10_000_000)      # all inputs 10 ms old: fresh
        assert len(sent) == 1
        _feed(ctrl, ctrl.wall_ns(), only=('joint_states',))   # the others 10 ms older
        assert len(sent) == 2 and ctrl.counters['incomplete_samples'] == 0
        time.sleep(0.06)
        _feed(ctrl, ctrl.wall_ns(), only=('joint_states',))   # the others > 50 ms older
        assert len(sent) == 2
        assert ctrl.counters['incomplete_samples'] >= 1
    finally:
        ctrl.destroy_node()


def test_soft_limit_holds_m1_until_released(ros):
    """Hardware default (auto, simulated_plant false): M1 latched until clear_fault."""
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    from std_srvs.srv import Trigger
    ctrl = PositionController()
    ctrl.inputs.settling = False
    assert ctrl.block.recovery == 'hold'
    try:
        sent = _capture(ctrl.pub_duty)
        states = _capture(ctrl.pub_state)
        _feed(ctrl, 0, y=0.0)
        assert sent[-1] != list(SAFE_DUTY) and states[-1][-1] == 0.0
        _feed(ctrl, DT_NS, y=0.047)                  # past the +46 mm soft limit
        assert sent[-1] == list(SAFE_DUTY) and 'soft_limit' in ctrl.faults
        assert states[-1][-1] == 1.0                 # FAULT_CODES['soft_limit']
        _feed(ctrl, 2 * DT_NS, y=0.045)              # inside, but not by the hysteresis
        assert sent[-1] == list(SAFE_DUTY)
        res = ctrl._on_clear_fault(Trigger.Request(), Trigger.Response())
        assert res.success and 'released' in res.message
        _feed(ctrl, 3 * DT_NS, y=0.045)
        assert sent[-1] != list(SAFE_DUTY) and not ctrl.faults
        assert ctrl.counters['law_resets'] == 1
        _feed(ctrl, 4 * DT_NS, y=-0.05)              # the other end stop
        assert sent[-1] == list(SAFE_DUTY)
        for k in range(5, 30):                       # back well inside: still latched
            _feed(ctrl, k * DT_NS, y=0.0)
            assert sent[-1] == list(SAFE_DUTY) and 'soft_limit' in ctrl.faults
        assert len(states) == len(sent)              # one controller_state per sample
        res = ctrl._on_clear_fault(Trigger.Request(), Trigger.Response())
        _feed(ctrl, 30 * DT_NS, y=0.0)
        assert res.success and sent[-1] != list(SAFE_DUTY) and not ctrl.faults
    finally:
        ctrl.destroy_node()


def test_soft_limit_returns_at_a_bounded_duty_on_a_simulated_plant(ros):
    """simulated_plant (as pneumatic_graph sets it): the return drive, then the law."""
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController(parameter_overrides=[_param('simulated_plant', True)])
    ctrl.inputs.settling = False
    assert ctrl.block.recovery == 'return'
    d_max = ctrl.p.groups['safety'].return_duty
    try:
        sent = _capture(ctrl.pub_duty)
        _feed(ctrl, 0, y=0.047)                      # past the +46 mm soft limit
        for k in range(1, 20):                       # the piston stays out there
            _feed(ctrl, k * DT_NS, y=0.047)
            assert 'soft_limit' in ctrl.faults
            assert check_duty(sent[-1]) == '' and sent[-1][0] >= 1.0 - d_max - 1e-12
        assert any(d != list(SAFE_DUTY) for d in sent), 'the return drive never pushed'
        pushed = [d.index(max(d[1:])) + 1 for d in sent if d[0] < 1.0]
        assert set(pushed) <= {3, 5}, pushed         # half modes toward -y
        _feed(ctrl, 20 * DT_NS, y=0.0435)            # inside by the hysteresis: the law
        assert not ctrl.faults and ctrl.counters['law_resets'] == 1
    finally:
        ctrl.destroy_node()


def test_invalid_law_output_never_leaves_the_controller(ros):
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController()
    ctrl.inputs.settling = False
    try:
        sent = _capture(ctrl.pub_duty)
        real_step = ctrl.law.step

        def broken(t, m, ref):
            out = real_step(t, m, ref)
            return out._replace(duty=[math.nan] * 9)
        ctrl.law.step = broken
        _feed(ctrl, 0)
        assert sent == [list(SAFE_DUTY)] and 'law_output_invalid' in ctrl.faults
        _feed(ctrl, DT_NS)                           # a fresh law replaced the broken one
        assert check_duty(sent[-1]) == '' and not ctrl.faults
    finally:
        ctrl.destroy_node()


def test_realtime_scheduler_watchdog_closes_every_valve_and_recovers(ros):
    from pneumatic_pwm_ctrl.nodes.pwm_scheduler import PwmSchedulerNode
    from std_msgs.msg import Float64MultiArray
    sched = PwmSchedulerNode(parameter_overrides=_realtime())
    try:
        sent = _capture(sched.pub)
        duty = Float64MultiArray(data=[0.4, 0, 0, 0, 0, 0.6, 0, 0, 0])
        sched._on_duty(duty)
        assert len(sent) == 1
        sched.watchdog.last -= 1.0
        sched._watchdog_check()
        sched._watchdog_check()
        assert sent[1:] == [list(CLOSED_VALVES)] and 'no_duty_cycle' in sched.faults
        sched._on_duty(Float64MultiArray(data=[math.nan] * 9))    # bad: still tripped
        assert 'no_duty_cycle' in sched.faults
        sched._on_duty(Float64MultiArray(data=[0, 0, 0, 0, 0, 1.0, 0, 0, 0]))   # M6
        assert not sched.faults and sched.counters['watchdog_trips'] == 1
        assert sent[-1] != list(CLOSED_VALVES)
    finally:
        sched.destroy_node()


def test_rejections_counted_per_cause(ros):
    from pneumatic_pwm_ctrl.nodes.pwm_scheduler import PwmSchedulerNode
    from std_msgs.msg import Float64MultiArray
    sched = PwmSchedulerNode()
    try:
        for v in (1.5, 2.5, 3.5):
            sched._on_duty(Float64MultiArray(data=[v] + [0.0] * 8))
        sched._on_duty(Float64MultiArray(data=[1.0]))
        assert sched.counters['rejected'] == 4
        assert sorted(sched.rejections.values()) == [1, 3]
        level, _ = sched.diagnostic_level()
        assert level == 1
        sched.publish_diagnostics()
        assert sched.diagnostic_level()[0] == 0     # WARN only for fresh rejections
    finally:
        sched.destroy_node()


@pytest.mark.parametrize('node_cls, name, value, words', [
    ('position_controller.PositionController', 'safety.sensor_timeout', 0.0,
     'sensor_timeout'),
    ('plant_sim.PlantSim', 'rig.supply_pressure', 5e4, 'above'),
    ('plant_sim.PlantSim', 'plant.wall_stiffness', -1.0, 'wall_stiffness'),
    ('position_controller.PositionController', 'model.mass', 1000.0, 'mass'),
    ('pwm_scheduler.PwmSchedulerNode', 'safety.duty_timeout', -1.0, 'duty_timeout'),
])
def test_bad_parameters_refused_at_start_and_at_run_time(ros, node_cls, name, value, words):
    import importlib
    from rclpy.exceptions import InvalidParameterValueException
    mod, cls = node_cls.split('.')
    cls = getattr(importlib.import_module(f'pneumatic_pwm_ctrl.nodes.{mod}'), cls)
    with pytest.raises((ParameterError, InvalidParameterValueException)) as exc:
        cls(parameter_overrides=[_param(name, value)])
    assert name.split('.')[1] in str(exc.value) or words in str(exc.value)
    node = cls()
    try:
        before = node.get_parameter(name).value
        res = node.set_parameters([_param(name, value)])[0]
        assert not res.successful and res.reason
        assert node.get_parameter(name).value == before
        assert node.p.groups[name.split('.')[0]].to_dict()[name.split('.')[1]] == before
    finally:
        node.destroy_node()


@pytest.mark.parametrize('node, arg, words', [
    ('pwm_scheduler', 'safety.duty_timeout:=-1.0', 'safety.duty_timeout out of range'),
    ('plant_sim', 'rig.supply_pressure:=5.0e4', 'must be above rig.exhaust_pressure'),
    ('position_controller', 'model.area_p:=0.0', 'model.area_p = 0.0 m^2 is outside'),
])
def test_node_refuses_to_start_with_a_bad_parameter(node, arg, words):
    """The process exits with status 2 and one line naming the parameter, no traceback."""
    import subprocess
    import sys
    from pathlib import Path
    from harness import graph_env
    env = graph_env(pick_domain_id())
    env['PYTHONPATH'] = str(Path(__file__).resolve().parents[1])
    proc = subprocess.run([sys.executable, '-m', f'pneumatic_pwm_ctrl.nodes.{node}',
                           '--ros-args', '-p', arg], env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr and 'Traceback' not in proc.stderr, proc.stderr


def test_realtime_plant_closes_its_valves_where_the_watchdog_expires_inside_a_late_tick(ros):
    """
    A tick that comes 0.2 s late (the plant's process stalled) still closes at t_c.

    The ERROR status published at once at the trip says valves 0000 (a CI run saw
    it report the valves of the last command: it was published before they closed).
    """
    from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
    from pneumatic_pwm_ctrl.nodes.plant_sim import PlantSim
    from std_msgs.msg import UInt8MultiArray
    node = PlantSim(parameter_overrides=_realtime())
    try:
        dt_ns = node.clock.dt_ns
        node.publish_sensors(0)     # the first tick's sample 0: the plant arms on it
        node._on_valves(UInt8MultiArray(data=[1, 0, 0, 1]))     # pressurise P, vent N
        now = time.monotonic_ns()
        rt = node.drive.rt
        rt.t0 = now - dt_ns - dt_ns // 2                          # one sample is due
        rt.prev_tick = now
        node.drive.tick()
        assert node.k == 1 and node.applied == (1, 0, 0, 1)
        rt.t0 -= 99 * dt_ns                                       # 100 samples are due
        timeout = node.block.groups['safety'].valve_timeout
        node.drive._last_cmd = rt.t0 + 5 * dt_ns - int(timeout * 1e9)
        statuses = []
        node._diag_pub.publish = lambda arr: statuses.extend(arr.status)
        node.drive.tick()
        assert node.k >= 100 and node.applied == CLOSED_VALVES
        assert 'no_valve_command' in node.faults
        # The ERROR published at the trip already reports the valves it closed.
        assert len(statuses) == 1 and statuses[0].level == bytes([2])
        assert {kv.key: kv.value for kv in statuses[0].values}['valves'] == '0000'
        ref = PneumaticPlant(node.plant.rig, node.plant.params, node.p['seed'])
        ref.command(0.0, (1, 0, 0, 1))
        ref.advance(node.dt)
        ref.command(node.dt, (1, 0, 0, 1))
        ref.advance(5 * node.dt)
        ref.command(5 * node.dt, CLOSED_VALVES)
        ref.advance(node.k * node.dt)
        assert list(ref.x) == list(node.plant.x)
        node._on_valves(UInt8MultiArray(data=[0, 0, 0, 0]))
        assert not node.faults
    finally:
        node.destroy_node()


def test_lockstep_plant_reports_a_stall_from_its_timer_not_from_its_report(ros):
    """lockstep_stalled comes from the 1 Hz check; building a report changes nothing."""
    from pneumatic_pwm_ctrl.nodes.plant_clocks import STALL_AFTER
    from pneumatic_pwm_ctrl.nodes.plant_sim import PlantSim
    node = PlantSim(parameter_overrides=[_param('clock_mode', 'lockstep')])
    try:
        statuses = []
        node._diag_pub.publish = lambda arr: statuses.extend(arr.status)
        node.drive.protocol.published = 0
        node._last_progress = time.monotonic() - STALL_AFTER - 1.0
        node.diagnostic_values()
        assert not node.faults and node.counters['stalled_waits'] == 0
        node.drive.check_stall()
        assert 'lockstep_stalled' in node.faults and node.counters['stalled_waits'] == 1
        assert len(statuses) == 1 and statuses[0].level == bytes([2])
        node._last_progress = time.monotonic()
        node.drive.check_stall()
        assert node.counters['stalled_waits'] == 1
    finally:
        node.destroy_node()


def test_lockstep_protocol_rejects_stray_clock_and_ready_samples(ros):
    """A stray lockstep_ready or /clock (off the grid, ahead, backwards) changes nothing."""
    from pneumatic_pwm_ctrl.nodes.common import set_stamp
    from pneumatic_pwm_ctrl.nodes.plant_sim import PlantSim
    from rosgraph_msgs.msg import Clock
    owner = PlantSim(parameter_overrides=[_param('clock_mode', 'lockstep'),
                                          _param('clock_owner', True),
                                          _param('lockstep_peers', '/slave/plant_sim')])
    follower = PlantSim(parameter_overrides=[_param('clock_mode', 'lockstep')])

    def clock(t_ns):
        msg = Clock()
        set_stamp(msg.clock, t_ns)
        return msg

    try:
        peer = '/slave/plant_sim'

        def ready(node, t_ns):
            node.drive.on_peer_ready(peer, clock(t_ns))

        owner.drive.protocol.published = 10             # /clock of sample 10 is out
        ready(owner, 11 * DT_NS)                  # the peer stepped to 11: fine
        assert owner.drive.protocol.peer_ready[peer] == 11 and not owner.rejections
        for bad in (12 * DT_NS, 10 * DT_NS, 11 * DT_NS + 1, 10**15):
            ready(owner, bad)                     # ahead, back, off grid, far ahead
        assert owner.drive.protocol.peer_ready[peer] == 11
        assert sum(owner.rejections.values()) == 4, owner.rejections
        follower.drive.protocol.k, follower.drive.protocol.published = 5, 4
        for bad in (7 * DT_NS, 5 * DT_NS + 3, 10**15):
            follower.drive.on_clock(clock(bad))
        protocol = follower.drive.protocol
        assert protocol.pending_clock is None and protocol.published == 4
        assert sum(follower.rejections.values()) == 3, follower.rejections
    finally:
        owner.destroy_node()
        follower.destroy_node()


def test_a_foreign_publisher_on_valve_command_is_a_fault_and_valves_stay_closed(ros):
    """A second publisher of valve_command: ERROR foreign_publisher, commands ignored (M1)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import UInt8MultiArray
    from pneumatic_pwm_ctrl.nodes.common import data_qos
    from pneumatic_pwm_ctrl.nodes.plant_sim import PlantSim
    plant = PlantSim(namespace='/g', parameter_overrides=[
        *_realtime(), _param('command_source', '/g/pwm_scheduler')])
    own = rclpy.create_node('pwm_scheduler', namespace='/g')
    stray = rclpy.create_node('stray', namespace='/g')
    ex = EventsExecutor()
    for n in (plant, own, stray):
        ex.add_node(n)
    try:
        own_pub = own.create_publisher(UInt8MultiArray, 'valve_command', data_qos('realtime'))

        def spin_until(cond, timeout=10.0):
            end = time.monotonic() + timeout
            while time.monotonic() < end and not cond():
                ex.spin_once(timeout_sec=0.05)
            return cond()

        assert spin_until(lambda: plant.guard.publishers() == ['/g/pwm_scheduler'])
        plant.guard.check()
        assert plant.guard.ok and 'foreign_publisher' not in plant.faults
        plant._on_valves(UInt8MultiArray(data=[1, 0, 0, 1]))
        assert plant.drive.latest_valves == (1, 0, 0, 1)
        stray_pub = stray.create_publisher(UInt8MultiArray, 'valve_command',
                                           data_qos('realtime'))
        assert spin_until(lambda: 'foreign_publisher' in plant.faults)
        assert '/g/stray' in plant.faults['foreign_publisher']
        plant._on_valves(UInt8MultiArray(data=[0, 1, 1, 0]))      # whoever sent it
        assert plant.drive.latest_valves == CLOSED_VALVES
        stray.destroy_publisher(stray_pub)
        assert spin_until(lambda: 'foreign_publisher' not in plant.faults)
        plant._on_valves(UInt8MultiArray(data=[0, 1, 1, 0]))
        assert plant.drive.latest_valves == (0, 1, 1, 0)
        assert own_pub.get_subscription_count() >= 1
    finally:
        for n in (plant, own, stray):
            n.destroy_node()


def test_realtime_reference_watchdog_holds_the_position_then_m1_then_recovers(ros):
    """Issue 21.5: silent reference: hold the measured position, then M1; a fresh one resumes."""
    from pneumatic_pwm_ctrl.core.safety.guard import FAULT_CODES
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController(parameter_overrides=_realtime() + [
        _param('safety.reference_timeout', 0.02), _param('safety.reference_hold', 0.08)])
    sensors = ('pressure_p', 'pressure_n', 'load_cell', 'joint_states')
    try:
        sent = _capture(ctrl.pub_duty)
        states = _capture(ctrl.pub_state)
        held = []
        step = ctrl.guard.step
        ctrl.guard.step = lambda t, meas, ref: (held.append(ref), step(t, meas, ref))[1]
        _feed(ctrl, ctrl.wall_ns(), y=0.003, y_d=0.01)
        assert held[-1][0] == 0.01 and states[-1][-1] == 0 and not ctrl.faults
        t_end = time.monotonic() + 0.3
        while time.monotonic() < t_end:      # the sensors go on, the reference is silent
            _feed(ctrl, ctrl.wall_ns(), y=0.003, only=sensors)
            time.sleep(0.004)
        codes = [s[-1] for s in states]
        hold = [i for i, c in enumerate(codes) if c == FAULT_CODES['reference_hold']]
        m1 = [i for i, c in enumerate(codes) if c == FAULT_CODES['no_reference']]
        assert hold and m1 and max(hold) < min(m1), codes     # first the hold, then M1
        # the law saw the reference while it was fresh, then the measured position
        assert all(held[i][0] == 0.01 for i in range(min(hold)))
        assert all(held[i] == (0.003, 0.0, 0.0, 0.0) for i in hold)
        assert all(sent[i] == list(SAFE_DUTY) for i in m1)
        assert 'no_reference' in ctrl.faults and 'reference_hold' not in ctrl.faults
        assert ctrl.counters['reference_holds'] == 1
        _feed(ctrl, ctrl.wall_ns(), y=0.003, y_d=0.012)     # the link is back
        assert held[-1][0] == 0.012 and states[-1][-1] == 0
        assert not ctrl.faults and check_duty(sent[-1]) == ''
    finally:
        ctrl.destroy_node()


def test_lockstep_controller_has_no_reference_watchdog(ros):
    """In lockstep nothing advances without the reference: the watchdog is realtime's."""
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController()
    try:
        assert ctrl.lockstep
        ref, state = ctrl._reference(10.0, None)
        assert state == '' and ref is ctrl.inputs.ref
    finally:
        ctrl.destroy_node()


def test_lockstep_plant_ends_when_the_clock_owner_left_the_graph(ros):
    """Issue 21.5: a non-owner plant whose /clock owner, once seen, is gone ends (status 1)."""
    from pneumatic_pwm_ctrl.nodes import plant_clocks, plant_sim
    plant = plant_sim.PlantSim(parameter_overrides=[_param('clock_owner', False)])
    try:
        publishers = [0]
        plant.count_publishers = lambda topic: publishers[0] if topic == '/clock' else 0
        plant.drive.check_owner()                      # never seen: the owner may come later
        assert plant.drive._owner_gone is None and not plant.stop_future.done()
        publishers[0] = 1
        plant.drive.check_owner()
        publishers[0] = 0
        plant.drive.check_owner()                      # gone: the wait starts
        assert plant.drive._owner_gone is not None and not plant.stop_future.done()
        plant.drive._owner_gone -= plant_clocks.OWNER_GONE_AFTER
        plant.drive.check_owner()
        assert plant.stop_future.done() and plant.exit_code == 1
    finally:
        plant.destroy_node()


def test_controller_reports_its_laws_compute_per_sample(ros):
    """Issue 23: /diagnostics carries the law step's median and p99 over the last samples."""
    from pneumatic_pwm_ctrl.nodes.controller_base import LAW_WINDOW
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    ctrl = PositionController(parameter_overrides=_realtime())
    try:
        assert 'law_p99_us' not in ctrl.diagnostic_values()      # no sample yet
        sent = _capture(ctrl.pub_duty)
        for _ in range(30):
            _feed(ctrl, ctrl.wall_ns())
            time.sleep(0.001)                     # fresh, increasing stamps
        assert len(sent) == 30 and len(ctrl.law_ns) == 30
        values = ctrl.diagnostic_values()
        median, p99 = float(values['law_median_us']), float(values['law_p99_us'])
        ns = sorted(ctrl.law_ns)
        assert 0.0 < median <= p99
        assert median == round(ns[15] / 1e3, 1) and p99 == round(ns[28] / 1e3, 1)
        assert ctrl.law_ns.maxlen == LAW_WINDOW
    finally:
        ctrl.destroy_node()
