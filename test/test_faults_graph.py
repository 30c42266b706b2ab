"""
Fault injection against the running graph (issue 5): valves go safe, nothing dies.

Two realtime runs, one after the other, each a module-scoped fixture with a test-side
rclpy node (fault_tools.GraphProbe, same domain id) that records every
valve_command and duty_cycle (with the source timestamp, so the probe's own
messages are told apart from the graph's) and every /diagnostics status:

* the single loop (scripts/position_loop.sh --scenario E5 --clock realtime
  --respawn): SIGSTOP / SIGCONT of plant_sim, position_controller and pwm_scheduler,
  SIGKILL of the controller (respawned by the script), a reference beyond the soft
  position window, refused run-time parameter sets, then a hypothesis fuzzer of
  malformed messages on every input topic; ended by SIGINT to the script;
* the teleoperation pair (scripts/teleop_pair.sh --clock realtime --respawn): the
  fuzzer on force_reference, master/joint_states (force controller, operator_sim,
  coordinator), slave/load_cell, slave/reference and master/external_force.

Bounds (wall time, measured from the signal to the probe's receive time on this
loaded 2-core machine, so each timeout gets ``SLACK`` = 0.25 s on top): the safe
output of a watchdog is reached within ``safety.<x>_timeout + SLACK`` (valves: one
more PWM period), in one of two tries (a single process of the graph stalls for
0.2-0.7 s now and then at load average ~15-20); its ERROR status arrives within the
same bound; after a SIGKILL the bound has ``KILL_STALL`` = 1 s more; recovery (OK,
no fault, data flowing) within ``RECOVER`` = 5 s; a killed controller publishes
again within ``RESPAWN`` = 30 s.  No valve_command with a forbidden pair or a value
outside {0, 1}, and no invalid duty_cycle, ever comes from the graph.  After the
runs each bag reads back complete: not truncated, and the per-topic counts of
metadata.yaml equal the messages read.  Runtime about 2 minutes.
"""

import collections
import math
import os
from pathlib import Path
import random
import signal
import time

import fault_tools as ft
from harness import GraphRun
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.core.safety.validation import check_duty, check_valves
import pytest

REPO = Path(__file__).resolve().parents[1]
NS = '/actuator'
PLANT, CTRL, SCHED = f'{NS}/plant_sim', f'{NS}/position_controller', f'{NS}/pwm_scheduler'
REFGEN, RECORDER = f'{NS}/reference_generator', '/bag_recorder'
LOOP_NODES = (PLANT, CTRL, SCHED, REFGEN, RECORDER)
PAIR_NODES = ('/master/plant_sim', '/master/force_controller', '/master/pwm_scheduler',
              '/master/operator_sim', '/slave/plant_sim', '/slave/position_controller',
              '/slave/pwm_scheduler', '/teleop_coordinator', RECORDER)
SLACK = 0.25          # s on top of every watchdog timeout
PWM_PERIOD = 0.010    # s: a scheduler may finish the PWM period it is in
RECOVER = 5.0         # s from SIGCONT to OK, no fault, data flowing
RESPAWN = 30.0        # s from SIGKILL to duty_cycle from the respawned controller
STOP_FOR = 1.5        # s a node stays stopped (covers one 1 Hz diagnostics period)
KILL_STALL = 1.0      # s: Fast DDS stalls the graph after a SIGKILL (see test (d))
FAULT_NAMES = {'no_sensor_data', 'no_duty_cycle', 'no_valve_command', 'soft_limit',
               'foreign_publisher', 'law_output_invalid', 'lockstep_stalled'}
SAFETY = ('safety.sensor_timeout', 'safety.duty_timeout', 'safety.valve_timeout',
          'safety.max_input_age', 'safety.max_input_lead', 'safety.soft_limit_margin',
          'safety.soft_limit_hysteresis', 'safety.max_pressure', 'safety.max_speed',
          'safety.max_force', 'safety.position_slack')
FUZZ_EXAMPLES = 40
#: Share of the fuzz messages the first subscriber surely takes from its KEEP_LAST 50
#: realtime queue: a node stalled > 100 ms by the 2 shared cores drops the oldest
#: (dropped messages reach nothing).  Seen: 38/40 and, in full CI runs of a 120 ms
#: burst, 27/40 and 12/40 (now spread over a second, with one retry).
DELIVERED = 0.5


# --- the runs --------------------------------------------------------------------------
class Graph:
    """A running realtime graph: the GraphRun, the probe, node pids and safety values."""

    def __init__(self, run, probe, bag, nodes):
        self.run = run
        self.probe = probe
        self.bag = bag
        self.nodes = nodes
        self.procs = ft.wait_for_processes(run.proc.pid, nodes, 60.0)
        self.rc = None
        self.safety = {}
        self.fuzzed = collections.Counter()
        self.soft_limit_clears = 0

    def pid(self, fqn):
        """Return the pid of node fqn (refreshing the table if the node was respawned)."""
        if fqn not in self.procs or not ft.alive(self.procs[fqn]):
            self.procs = ft.node_processes(self.run.proc.pid)
        return self.procs[fqn]

    def stop(self, timeout=90.0):
        """SIGINT the script (as Ctrl-C), wait for it; return its exit code (idempotent)."""
        if self.rc is None:
            try:
                os.kill(self.run.proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
            self.rc = self.run.wait(timeout=timeout)
        return self.rc


_RUNNING = []


def _start(tmp_path_factory, script, args, nodes, namespaces, name):
    for other in _RUNNING:                  # never two graphs at once on 2 cores
        other.stop()
    bag = tmp_path_factory.mktemp(name) / 'bag'
    run = GraphRun(REPO, script, [*args, '--bag', str(bag), '--composition', 'node'])
    run.__enter__()
    probe = None
    try:
        probe = ft.GraphProbe(run.domain_id, namespaces)
        graph = Graph(run, probe, bag, nodes)
        _RUNNING.append(graph)
        missing = set(nodes) - set(graph.procs)
        assert not missing, f'{script}: no process for {missing}'
        for ns in namespaces:
            assert probe.wait_for(lambda ns=ns: len(probe.graph_valves(ns)) > 200, 90.0), \
                f'{script}: no valve_command flow in {ns}\n{_logs(bag)}'
        assert probe.wait_for(lambda: all(probe.diag(n) for n in nodes), 10.0), \
            f'no diagnostics from {[n for n in nodes if not probe.diag(n)]}'
        return graph
    except BaseException:
        if probe is not None:
            probe.close()
        run.__exit__(None, None, None)
        raise


def _finish(graph):
    try:
        graph.probe.close()
    finally:
        graph.run.__exit__(None, None, None)


def _logs(bag, lines=15):
    """Return the tail of every node log of a run (for assertion messages)."""
    out = []
    logdir = Path(f'{bag}.logs')
    for log in sorted(logdir.glob('*.log')) if logdir.is_dir() else []:
        text = log.read_text(errors='replace').splitlines()[-lines:]
        out.append(f'--- {log.name}\n' + '\n'.join(text))
    return '\n'.join(out)


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    """Run the realtime single loop on E5 (a sine: the healthy duty is rarely M1)."""
    args = ['--scenario', 'E5', '--clock', 'realtime', '--duration', '150', '--respawn']
    graph = _start(tmp_path_factory, 'position_loop.sh', args, LOOP_NODES, [NS], 'loop')
    try:
        for fqn in (CTRL, SCHED, PLANT):
            graph.safety[fqn] = graph.probe.get_parameters(
                fqn, [n for n in SAFETY if _has_param(graph, fqn, n)])
        yield graph
    finally:
        _finish(graph)


@pytest.fixture(scope='module')
def pair(tmp_path_factory):
    """Run the realtime teleoperation pair; a single loop still running stops first."""
    args = ['--clock', 'realtime', '--duration', '90', '--respawn']
    graph = _start(tmp_path_factory, 'teleop_pair.sh', args, PAIR_NODES,
                   ['/master', '/slave'], 'pair')
    try:
        yield graph
    finally:
        _finish(graph)


_PARAM_NAMES = {}


def _has_param(graph, fqn, name):
    if fqn not in _PARAM_NAMES:
        client = graph.probe._client(fqn)
        fut = client.list_parameters()
        _PARAM_NAMES[fqn] = set(graph.probe._wait_future(fut, 10.0).result.names)
    return name in _PARAM_NAMES[fqn]


def _timeout(graph, fqn, name):
    return graph.safety.get(fqn, {}).get(f'safety.{name}', 0.05)


# --- helpers for the fault tests -----------------------------------------------------------
def _stopped(graph, fqn, seconds=STOP_FOR):
    """SIGSTOP node fqn for ``seconds``; return (t_stop, t_cont) (monotonic)."""
    pid = graph.pid(fqn)
    t_stop = time.monotonic()
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        t_cont = time.monotonic()
        os.kill(pid, signal.SIGCONT)
    return t_stop, t_cont


def _error_with(graph, fqn, fault, since):
    """Return the first ERROR status of fqn naming ``fault`` received since ``since``."""
    for d in graph.probe.diag(fqn, since):
        if d.level == 2 and fault in d.faults:
            return d
    return None


def _recovered(graph, fqn, since):
    """Return the first OK status with no fault of fqn received since ``since``."""
    for d in graph.probe.diag(fqn, since):
        if d.level == 0 and not d.faults:
            return d
    return None


def _safe_after(records, t_from, t_to, safe):
    """Return (time of the last unsafe record in (t_from, t_to], safe records in it)."""
    window = [r for r in records if t_from < r.t <= t_to]
    unsafe = [r.t for r in window if not safe(r.data)]
    return (max(unsafe) if unsafe else t_from), [r for r in window if safe(r.data)]


def _is_m1(duty):
    return len(duty) == 9 and duty[0] == 1.0 and not any(duty[1:])


def _all_alive(graph):
    return {fqn: pid for fqn, pid in graph.procs.items() if not ft.alive(pid)}


# --- (a)-(d): watchdogs ---------------------------------------------------------------
class TimingError(AssertionError):
    """A watchdog reacted, but later than its bound."""


def _within(delay, bound, what):
    if delay > bound:
        raise TimingError(f'{what} {delay:.3f} s after the signal (bound {bound:.3f} s)')
    print(f'{what}: {delay:.3f} s (bound {bound:.3f} s)')


def _retry_on_timing(graph, attempt, nodes):
    """
    Run attempt(); once more if it missed only a timing bound.

    On the shared 2-core machine a single node process stalls now and then for
    0.2-0.7 s (seen as gaps in joint_states at load average ~15); a watchdog that
    works meets its bound in one of two tries, a broken one in neither.
    """
    try:
        return attempt()
    except TimingError as exc:
        print(f'timing bound missed once ({exc}): trying again')
    t = time.monotonic()
    for fqn in nodes:
        assert graph.probe.wait_for(lambda fqn=fqn: _recovered(graph, fqn, t), RECOVER), \
            f'{fqn} did not recover: {graph.probe.diag(fqn, t)}'
    return attempt()


@pytest.mark.slow
def test_stopped_plant_puts_controller_in_m1(loop):
    """
    SIGSTOP plant_sim: the controller's sensor watchdog gives duty M1 and ERROR.

    Bound: the last non-M1 duty_cycle and the first ERROR no_sensor_data status come
    within safety.sensor_timeout + SLACK of the SIGSTOP, the valves are 0000 from one
    PWM period later (in one of two tries, _retry_on_timing); after SIGCONT the
    controller is OK without faults and non-M1 duties flow again within RECOVER.
    """
    probe = loop.probe
    bound = _timeout(loop, CTRL, 'sensor_timeout') + SLACK

    def attempt():
        t_stop, t_cont = _stopped(loop, PLANT)
        err = _error_with(loop, CTRL, 'no_sensor_data', t_stop)
        assert err is not None, f'no ERROR no_sensor_data: {probe.diag(CTRL, t_stop - 1)}'
        last_bad, m1 = _safe_after(probe.graph_duties(NS), t_stop, t_cont, _is_m1)
        assert m1, 'no M1 duty_cycle while the plant was stopped'
        last_open, _ = _safe_after(probe.graph_valves(NS), t_stop, t_cont,
                                   lambda v: tuple(v) == ft.SAFE_VALVES)
        ok = probe.wait_for(lambda: _recovered(loop, CTRL, t_cont), RECOVER)
        assert ok, f'controller not OK after SIGCONT: {probe.diag(CTRL, t_cont)}'
        assert probe.wait_for(lambda: [r for r in probe.graph_duties(NS, t_cont)
                                       if not _is_m1(r.data)], RECOVER), 'duty stays M1'
        _within(err.t - t_stop, bound, 'controller ERROR no_sensor_data')
        _within(last_bad - t_stop, bound, 'last non-M1 duty_cycle')
        _within(last_open - t_stop, bound + PWM_PERIOD, 'last open valve_command')

    _retry_on_timing(loop, attempt, [CTRL])
    assert not _all_alive(loop)


@pytest.mark.slow
def test_stopped_controller_makes_scheduler_close_the_valves(loop):
    """
    SIGSTOP position_controller: the scheduler repeats valve_command 0000 and reports ERROR.

    Bound: the last open valve_command and the first ERROR no_duty_cycle status come
    within safety.duty_timeout + SLACK (+ one PWM period for the valves) of the
    SIGSTOP (in one of two tries); a 0000 comes (sent once at the trip, then silence:
    the plant's own watchdog holds 0000) and every plant status while the controller
    is stopped says valves '0000'.  After SIGCONT the scheduler and the controller
    are OK with no fault within RECOVER.
    """
    probe = loop.probe
    bound = _timeout(loop, SCHED, 'duty_timeout') + SLACK

    def attempt():
        t_stop, t_cont = _stopped(loop, CTRL)
        err = _error_with(loop, SCHED, 'no_duty_cycle', t_stop)
        assert err is not None, f'no ERROR no_duty_cycle: {probe.diag(SCHED, t_stop - 1)}'
        last_open, closed = _safe_after(probe.graph_valves(NS), t_stop, t_cont,
                                        lambda v: tuple(v) == ft.SAFE_VALVES)
        assert closed, 'no valve_command 0000 while the controller was stopped'
        plant = [d for d in probe.diag(PLANT, t_stop + bound) if d.t <= t_cont]
        assert all(d.values.get('valves', '0000') == '0000' for d in plant), plant
        ok = probe.wait_for(lambda: _recovered(loop, SCHED, t_cont), RECOVER)
        assert ok, f'scheduler not OK after SIGCONT: {probe.diag(SCHED, t_cont)}'
        assert probe.wait_for(lambda: _recovered(loop, CTRL, t_cont), RECOVER), \
            f'controller not OK after SIGCONT: {probe.diag(CTRL, t_cont)}'
        _within(err.t - t_stop, bound, 'scheduler ERROR no_duty_cycle')
        _within(last_open - t_stop, bound + PWM_PERIOD, 'last open valve_command')

    _retry_on_timing(loop, attempt, [SCHED, CTRL])
    assert not _all_alive(loop)


@pytest.mark.slow
def test_stopped_scheduler_makes_plant_close_the_valves(loop):
    """
    SIGSTOP pwm_scheduler: plant_sim applies 0000 itself and reports ERROR.

    Bound: an ERROR no_valve_command status with valves '0000' within
    safety.valve_timeout + SLACK of the SIGSTOP (in one of two tries), every plant
    status while tripped says '0000'; after SIGCONT the plant and the scheduler are
    OK with no fault within RECOVER.
    """
    probe = loop.probe
    bound = _timeout(loop, PLANT, 'valve_timeout') + SLACK

    def attempt():
        t_stop, t_cont = _stopped(loop, SCHED)
        err = _error_with(loop, PLANT, 'no_valve_command', t_stop)
        assert err is not None, f'no ERROR no_valve_command: {probe.diag(PLANT, t_stop - 1)}'
        tripped = [d for d in probe.diag(PLANT, err.t) if d.t <= t_cont]
        assert tripped and all(d.values.get('valves') == '0000' for d in tripped), tripped
        ok = probe.wait_for(lambda: _recovered(loop, PLANT, t_cont), RECOVER)
        assert ok, f'plant not OK after SIGCONT: {probe.diag(PLANT, t_cont)}'
        assert probe.wait_for(lambda: _recovered(loop, SCHED, t_cont), RECOVER), \
            f'scheduler not OK after SIGCONT: {probe.diag(SCHED, t_cont)}'
        _within(err.t - t_stop, bound, 'plant ERROR no_valve_command')

    _retry_on_timing(loop, attempt, [PLANT, SCHED])
    assert not _all_alive(loop)


@pytest.mark.slow
def test_killed_controller_is_respawned_and_the_loop_resumes(loop):
    """
    SIGKILL position_controller: the script starts it again and the loop resumes.

    The scheduler reports ERROR no_duty_cycle within safety.duty_timeout + SLACK +
    KILL_STALL and closes the valves (KILL_STALL = 1 s: in 3 of 7 trial runs the
    scheduler's first output after the SIGKILL came 1.0-1.24 s late, in 0 of 2 with
    FASTDDS_BUILTIN_TRANSPORTS=UDPv4; suspected: the Fast DDS shared-memory port
    health check, default timeout 1000 ms, on the dead participant); a new
    controller process publishes duty_cycle within RESPAWN; then the scheduler's
    fault clears (OK within RECOVER of the first new duty), and the new controller is
    OK within RECOVER, or (the piston reached an end stop during the outage) reports
    soft_limit and is OK within RECOVER of ``~/clear_fault``.
    """
    probe = loop.probe
    bound = _timeout(loop, SCHED, 'duty_timeout') + SLACK + KILL_STALL
    old = loop.pid(CTRL)
    t_kill = time.monotonic()
    os.kill(old, signal.SIGKILL)
    err = probe.wait_for(lambda: _error_with(loop, SCHED, 'no_duty_cycle', t_kill), 5.0)
    assert err, f'scheduler: {probe.diag(SCHED, t_kill)}'
    last_open, _ = _safe_after(probe.graph_valves(NS), t_kill, err.t + 0.5,
                               lambda v: tuple(v) == ft.SAFE_VALVES)
    _within(err.t - t_kill, bound, 'SIGKILL: scheduler ERROR no_duty_cycle')
    _within(last_open - t_kill, bound + PWM_PERIOD, 'SIGKILL: last open valve_command')

    def respawned():
        procs = ft.node_processes(loop.run.proc.pid)
        return procs if procs.get(CTRL, old) != old else None
    procs = probe.wait_for(respawned, 10.0)
    assert procs, f'position_controller not respawned\n{_logs(loop.bag)}'
    loop.procs = procs
    duty = probe.wait_for(lambda: probe.graph_duties(NS, t_kill + 0.5), RESPAWN)
    assert duty, f'no duty_cycle from the respawned controller\n{_logs(loop.bag)}'
    t_back = duty[0].t
    assert probe.wait_for(lambda: _recovered(loop, SCHED, t_back), RECOVER), \
        f'scheduler fault stays: {probe.diag(SCHED, t_back)}'
    if not probe.wait_for(lambda: _recovered(loop, CTRL, t_back), RECOVER):
        # The outage can leave the piston at an end stop: the scheduler and the plant
        # each hold the last valve_command for their 50 ms timeout, and a CI run saw a
        # Fast DDS stall freeze both right after a (1, 0, 0, 1) pulse, which drove the
        # piston from mid-stroke to y = +50 mm.  The new controller then rightly starts
        # latched in soft_limit; the operator's ~/clear_fault lets the loop resume.
        latched = _error_with(loop, CTRL, 'soft_limit', t_kill)
        assert latched, f'new controller not OK: {probe.diag(CTRL, t_back)}'
        t_clear = time.monotonic()
        ok, message = probe.trigger(f'{CTRL}/clear_fault')
        assert ok, message
        assert probe.wait_for(lambda: _recovered(loop, CTRL, t_clear), RECOVER), \
            f'new controller not OK after clear_fault: {probe.diag(CTRL, t_clear)}'
    assert set(loop.procs) >= set(LOOP_NODES) and not _all_alive(loop)


# --- (e) soft limits, (f) parameters ----------------------------------------------------
@pytest.mark.slow
def test_reference_beyond_the_soft_window_trips_soft_limit(loop):
    """
    A reference between the soft limit and the end stop: ERROR soft_limit and duty M1.

    The window is +-(rig.stroke/2 - safety.soft_limit_margin); the reference
    generator's sine is moved to offset rig.stroke/2 (the end stop, margin beyond
    the window: the loop's 2 mm tracking band cannot keep it inside) with amplitude
    0.  The controller is set to ``safety.soft_limit_recovery: hold`` (what a rig
    runs; the simulated graph's ``auto`` would run the return drive).  Within
    5 s the controller reports ERROR soft_limit and from then on publishes only M1.
    Then the reference goes back, ``~/clear_fault`` is called and the controller is
    OK again within RECOVER.
    """
    probe = loop.probe
    margin = loop.safety[CTRL]['safety.soft_limit_margin']
    stroke = probe.get_parameters(CTRL, ['rig.stroke'])['rig.stroke']
    window = stroke / 2 - margin
    before = probe.get_parameters(REFGEN, ['reference.offset', 'reference.amplitude'])
    res = probe.set_parameters(CTRL, {'safety.soft_limit_recovery': 'hold'})
    assert all(ok for ok, _ in res), res
    from sensor_msgs.msg import JointState
    probe.watch(f'{NS}/joint_states', JointState,
                lambda m: m.position[0] if len(m.position) == 1 else math.nan)
    t_set = time.monotonic()
    res = probe.set_parameters(REFGEN, {'reference.amplitude': 0.0,
                                        'reference.offset': window + margin})
    assert all(ok for ok, _ in res), res
    try:
        err = probe.wait_for(lambda: _error_with(loop, CTRL, 'soft_limit', t_set), 5.0)
        ys = [y for t, _, y in probe.watched[f'{NS}/joint_states'] if t > t_set]
        assert err, f'no ERROR soft_limit (window {window} m, largest y ' \
                    f'{max(ys, default=None)} m): {probe.diag(CTRL, t_set)}'
        time.sleep(0.5)
        # Duties the controller published after it reported the trip (by their source
        # stamps: under load the probe receives a duty published before it late).
        after = [r for r in probe.graph_duties(NS, t_set)
                 if r.source_ns > err.stamp_ns + 5_000_000]
        assert after and all(_is_m1(r.data) for r in after), \
            f'{sum(not _is_m1(r.data) for r in after)} of {len(after)} duties not M1: ' \
            f'{[(round(r.t - err.t, 3), list(r.data)) for r in after if not _is_m1(r.data)]}' \
            f' {probe.diag(CTRL, t_set)}'
    finally:
        probe.unwatch(f'{NS}/joint_states')
        res = probe.set_parameters(REFGEN, before)
        assert all(ok for ok, _ in res), res
    try:
        t_clear = time.monotonic()
        ok, message = probe.trigger(f'{CTRL}/clear_fault')
        assert ok, message
        assert probe.wait_for(lambda: _recovered(loop, CTRL, t_clear), RECOVER), \
            f'controller not OK after clear_fault: {probe.diag(CTRL, t_clear)}'
    finally:
        res = probe.set_parameters(CTRL, {'safety.soft_limit_recovery': 'auto'})
        assert all(ok for ok, _ in res), res
    assert not _all_alive(loop)


REFUSED = [
    (PLANT, 'rig.supply_pressure', 5e4),          # below the exhaust pressure
    (PLANT, 'rig.exhaust_pressure', 4e5),         # above the supply pressure
    (PLANT, 'rig.mass', -1.0),                    # negative mass (not live too)
    (PLANT, 'rig.viscous', -5.0),                 # below its range
    (PLANT, 'plant.static_friction', 0.5),        # below the Coulomb friction (1 N)
    (CTRL, 'safety.sensor_timeout', 0.0),
    (CTRL, 'model.mass', 1000.0),                 # beyond its range
    (CTRL, 'mbc.omega', 5000.0),
    (SCHED, 'safety.duty_timeout', -1.0),
    (PLANT, 'safety.valve_timeout', 0.0),
]


@pytest.mark.slow
def test_bad_parameters_at_run_time_are_refused_and_change_nothing(loop):
    """
    Out-of-range and inconsistent run-time sets are refused with a reason.

    Each value of REFUSED is refused with a non-empty reason, the node's parameter
    keeps its value, the loop keeps running and every node reports OK without a
    fault within RECOVER (a 50 ms watchdog may trip for a moment on a loaded machine;
    nothing may stay tripped; a soft limit latched on a real excursion is released).
    """
    probe = loop.probe
    t0 = time.monotonic()
    for fqn, name, value in REFUSED:
        before = probe.get_parameters(fqn, [name])[name]
        (ok, reason), = probe.set_parameters(fqn, {name: value})
        assert not ok, f'{fqn} accepted {name} = {value}'
        assert reason, f'{fqn}: {name} = {value} refused without a reason'
        assert probe.get_parameters(fqn, [name])[name] == before, (fqn, name)
    assert probe.graph_duties(NS, time.monotonic() - 0.5), 'the loop stopped'
    t1 = time.monotonic()
    for fqn in (PLANT, CTRL, SCHED):
        assert _settled(loop, fqn, t1), probe.diag(fqn, t0)


# --- the fuzzer -----------------------------------------------------------------------
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
nonfinite = st.sampled_from([math.nan, math.inf, -math.inf])
anyfloat = st.floats(allow_nan=True, allow_infinity=True, width=64)

#: Stamp defects relative to the receiving clock: (kind, offset ns) or a raw (sec, nsec).
stale = st.tuples(st.just('rel'), st.integers(-10 ** 11, -60_000_000))
future = st.tuples(st.just('rel'), st.integers(20_000_000, 10 ** 11))
garbage = st.tuples(st.just('raw'), st.tuples(
    st.sampled_from([0, -1, 1, 2 ** 31 - 1, -2 ** 31]) | st.integers(-2 ** 31, 2 ** 31 - 1),
    st.integers(0, 2 ** 32 - 1)))
bad_stamp = stale | future | garbage
#: A stamp that is fine on its own (the message is malformed in its content), or one
#: a little behind the last sample (out of order: rejected unless the graph is late).
now_stamp = st.tuples(st.just('rel'), st.integers(-2_000_000, 0))
behind_stamp = st.tuples(st.just('rel'), st.integers(-45_000_000, -15_000_000))


def _wrong_len(elem, size):
    return st.lists(elem, max_size=max(4, size + 3)).filter(lambda x: len(x) != size)


def _one_bad(values, bad):
    """Replace one entry of a list by a draw of ``bad``."""
    return st.tuples(st.integers(0, len(values) - 1), bad).map(
        lambda ib: [ib[1] if i == ib[0] else v for i, v in enumerate(values)])


@st.composite
def joint_states(draw, max_speed=5.0, max_pos=0.06):
    """Return (fields, stamp, definite) of a malformed JointState."""
    y, v, tau = draw(st.floats(-0.04, 0.04)), draw(st.floats(-0.5, 0.5)), draw(finite)
    fields = {'position': [y], 'velocity': [v], 'effort': [tau]}
    defect = draw(st.sampled_from(['length', 'nonfinite', 'position', 'speed', 'stamp',
                                   'behind', 'empty']))
    stamp, definite = draw(now_stamp), True
    if defect == 'length':
        key = draw(st.sampled_from(sorted(fields)))
        fields[key] = draw(_wrong_len(anyfloat, 1))
    elif defect == 'nonfinite':
        key = draw(st.sampled_from(['position', 'velocity']))
        fields[key] = [draw(nonfinite)]
    elif defect == 'position':
        fields['position'] = [draw(st.floats(max_pos * 1.01, 1e300)) * draw(
            st.sampled_from([1, -1]))]
    elif defect == 'speed':
        fields['velocity'] = [draw(st.floats(max_speed * 1.01, 1e300)) * draw(
            st.sampled_from([1, -1]))]
    elif defect == 'stamp':
        stamp = draw(bad_stamp)
    elif defect == 'behind':
        stamp, definite = draw(behind_stamp), False
    else:
        fields = {'position': [], 'velocity': [], 'effort': []}
        stamp = ('raw', (0, 0))
    fields['name'] = draw(st.sampled_from([['piston'], [], ['piston', 'x']]))
    return 'joint_states', fields, stamp, definite


@st.composite
def pressures(draw, max_pressure=1.2e6):
    """Return (fields, stamp, definite) of a malformed FluidPressure."""
    defect = draw(st.sampled_from(['nonfinite', 'range', 'stamp', 'behind', 'empty']))
    p, stamp, definite = draw(st.floats(1.5e5, 2.5e5)), draw(now_stamp), True
    if defect == 'nonfinite':
        p = draw(nonfinite)
    elif defect == 'range':
        p = draw(st.floats(-1e300, 0.0) | st.floats(max_pressure * 1.01, 1e300))
    elif defect == 'stamp':
        stamp = draw(bad_stamp)
    elif defect == 'behind':
        stamp, definite = draw(behind_stamp), False
    else:
        p, stamp = 0.0, ('raw', (0, 0))
    return 'pressure', {'fluid_pressure': p, 'variance': draw(anyfloat)}, stamp, definite


@st.composite
def wrenches(draw, max_force=2000.0):
    """Return (fields, stamp, definite) of a malformed WrenchStamped (force.x used)."""
    defect = draw(st.sampled_from(['nonfinite', 'range', 'stamp', 'behind', 'empty']))
    f, stamp, definite = draw(st.floats(-20.0, 20.0)), draw(now_stamp), True
    if defect == 'nonfinite':
        f = draw(nonfinite)
    elif defect == 'range':
        f = draw(st.floats(max_force * 1.01, 1e300)) * draw(st.sampled_from([1, -1]))
    elif defect == 'stamp':
        stamp = draw(bad_stamp)
    elif defect == 'behind':
        stamp, definite = draw(behind_stamp), False
    else:
        f, stamp = 0.0, ('raw', (0, 0))
    return 'wrench', {'force_x': f}, stamp, definite


@st.composite
def trajectories(draw):
    """Return (fields, stamp, definite) of a malformed reference JointTrajectory."""
    point = [draw(st.floats(-0.02, 0.02)), 0.0, 0.0, 0.0]
    defect = draw(st.sampled_from(['points', 'length', 'nonfinite', 'stamp', 'behind',
                                   'empty']))
    stamp, definite = draw(now_stamp), True
    points = [[[v] for v in point]]
    if defect == 'points':
        points = [points[0]] * draw(st.sampled_from([0, 2, 3]))
    elif defect == 'length':
        k = draw(st.integers(0, 3))
        points[0][k] = draw(_wrong_len(anyfloat, 1))
    elif defect == 'nonfinite':
        k = draw(st.integers(0, 3))
        points[0][k] = [draw(nonfinite)]
    elif defect == 'stamp':
        stamp = draw(bad_stamp)
    elif defect == 'behind':
        stamp, definite = draw(behind_stamp), False
    else:
        points, stamp = [], ('raw', (0, 0))
    return 'trajectory', {'points': points}, stamp, definite


def _sums_off(d):
    return abs(sum(d) - 1.0) > 1e-6


@st.composite
def duties(draw):
    """Return the data of a malformed duty_cycle (never a valid 9-vector)."""
    defect = draw(st.sampled_from(['length', 'nonfinite', 'range', 'sum', 'empty']))
    base = [1.0] + [0.0] * 8
    if defect == 'length':
        data = draw(_wrong_len(st.floats(0.0, 1.0), 9))
    elif defect == 'nonfinite':
        data = draw(_one_bad(base, nonfinite))
    elif defect == 'range':
        hi = draw(st.floats(1.0 + 1e-6, 1e300))
        data = [hi, 1.0 - hi] + [0.0] * 7       # sums to ~1, outside [0, 1]
        if draw(st.booleans()):
            data = draw(st.permutations(data))
    elif defect == 'sum':
        data = draw(st.lists(st.floats(0.0, 1.0), min_size=9, max_size=9).filter(_sums_off))
    else:
        data = []
    assert check_duty(data)
    return 'duty', {'data': [float(x) for x in data]}, None, True


@st.composite
def valve_commands(draw):
    """Return the data of a malformed valve_command (never an allowed one)."""
    defect = draw(st.sampled_from(['length', 'value', 'forbidden', 'empty']))
    if defect == 'length':
        data = draw(_wrong_len(st.integers(0, 1), 4))
    elif defect == 'value':
        data = draw(_one_bad([0, 0, 0, 0], st.integers(2, 255)))
    elif defect == 'forbidden':
        pair = draw(st.sampled_from([(0, 1), (2, 3)]))
        data = [draw(st.integers(0, 1)) for _ in range(4)]
        data[pair[0]] = data[pair[1]] = 1
    else:
        data = []
    assert check_valves(data)
    return 'valves', {'data': data}, None, True


def build(kind, fields, stamp, now_ns):
    """Return the ROS message of a fuzz case (stamps relative to now_ns)."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import FluidPressure, JointState
    from std_msgs.msg import Float64MultiArray, UInt8MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    if kind == 'joint_states':
        msg = JointState(name=fields['name'], position=fields['position'],
                         velocity=fields['velocity'], effort=fields['effort'])
    elif kind == 'pressure':
        msg = FluidPressure(fluid_pressure=fields['fluid_pressure'],
                            variance=fields['variance'])
    elif kind == 'wrench':
        msg = WrenchStamped()
        msg.wrench.force.x = fields['force_x']
    elif kind == 'trajectory':
        msg = JointTrajectory(joint_names=['piston'])
        msg.points = [JointTrajectoryPoint(positions=p[0], velocities=p[1],
                                           accelerations=p[2], effort=p[3])
                      for p in fields['points']]
    elif kind == 'duty':
        return Float64MultiArray(data=fields['data'])
    else:
        return UInt8MultiArray(data=bytes(fields['data']) if fields['data'] else b'')
    how, value = stamp
    if how == 'rel':
        ft.set_stamp(msg.header.stamp, now_ns + value)
    else:
        msg.header.stamp.sec, msg.header.stamp.nanosec = value
    return msg


#: Topic (relative to the run) -> (strategy, node fqns that subscribe it).
LOOP_TOPICS = {
    f'{NS}/joint_states': (joint_states(), (CTRL, REFGEN)),
    f'{NS}/pressure_p': (pressures(), (CTRL,)),
    f'{NS}/pressure_n': (pressures(), (CTRL,)),
    f'{NS}/load_cell': (wrenches(), (CTRL,)),
    f'{NS}/reference': (trajectories(), (CTRL,)),
    f'{NS}/stiffness_setpoint': (pressures(), (CTRL,)),
    f'{NS}/duty_cycle': (duties(), (SCHED,)),
    f'{NS}/valve_command': (valve_commands(), (PLANT,)),
    f'{NS}/external_force': (wrenches(), (PLANT,)),
}
PAIR_TOPICS = {
    '/master/force_reference': (wrenches(), ('/master/force_controller',)),
    '/master/joint_states': (joint_states(), ('/master/force_controller',
                                              '/master/operator_sim', '/teleop_coordinator')),
    '/slave/load_cell': (wrenches(), ('/slave/position_controller', '/teleop_coordinator')),
    '/slave/reference': (trajectories(), ('/slave/position_controller',)),
    '/master/external_force': (wrenches(), ('/master/plant_sim',)),
    '/master/duty_cycle': (duties(), ('/master/pwm_scheduler',)),
    '/slave/valve_command': (valve_commands(), ('/slave/plant_sim',)),
}


def _msg_types():
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import FluidPressure, JointState
    from std_msgs.msg import Float64MultiArray, UInt8MultiArray
    from trajectory_msgs.msg import JointTrajectory
    return {'joint_states': JointState, 'pressure_p': FluidPressure,
            'pressure_n': FluidPressure, 'stiffness_setpoint': FluidPressure,
            'load_cell': WrenchStamped, 'external_force': WrenchStamped,
            'force_reference': WrenchStamped, 'reference': JointTrajectory,
            'duty_cycle': Float64MultiArray, 'valve_command': UInt8MultiArray}


MSG_TYPES = {name: (lambda name=name: _msg_types()[name]) for name in (
    'joint_states', 'pressure_p', 'pressure_n', 'stiffness_setpoint', 'load_cell',
    'external_force', 'force_reference', 'reference', 'duty_cycle', 'valve_command')}


def _rejected(graph, fqn):
    d = graph.probe.last_diag(fqn)
    return (d.count('rejected') if d is not None else 0), d


def _fuzz(graph, topic, strategy, subscribers):
    """
    Publish FUZZ_EXAMPLES malformed messages on topic; check the subscribers.

    The messages are spread over about a second (10-30 ms apart), so one stall of a
    subscriber drops few of them from its KEEP_LAST queue; if the first subscriber
    still counts too few (a CI run saw 12 of 40 in a 120 ms burst), the same cases
    are sent once more and one of the two tries must pass.
    """
    probe = graph.probe
    pids = {fqn: graph.pid(fqn) for fqn in graph.nodes}
    msg_type = MSG_TYPES[topic.rsplit('/', 1)[1]]()
    matched = probe.wait_matched(topic, msg_type, 1, 10.0)
    assert matched, f'nobody subscribes {topic}'
    sent = collections.Counter()
    rng = random.Random(0)

    @settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def fuzz(case):
        kind, fields, stamp, definite = case
        probe.publish(topic, build(kind, fields, stamp, probe.now_ns()))
        sent['definite' if definite else 'maybe'] += 1
        time.sleep(0.01 + 0.02 * rng.random())
        dead = [fqn for fqn, pid in pids.items() if not ft.alive(pid)]
        assert not dead, f'{dead} died on {topic}: {kind} {fields} {stamp}'

    for attempt in range(2):
        time.sleep(1.1)                      # a fresh 1 Hz status of every subscriber
        before = {fqn: _rejected(graph, fqn)[0] for fqn in subscribers}
        sent.clear()
        fuzz()
        graph.fuzzed[topic] = graph.fuzzed.get(topic, 0) + sum(sent.values())
        time.sleep(2.2)                      # two 1 Hz periods: the WARN status is out
        rose, diags = {}, {}
        for fqn in subscribers:
            after, diags[fqn] = _rejected(graph, fqn)
            rose[fqn] = after - before[fqn]
        # The first subscriber uses every field: it must reject the definite cases,
        # but for those a stalled node drops from its full KEEP_LAST 50 queue (a
        # dropped message reaches nothing).  The others check what they use (the
        # stamp at least): their count must rise.
        need = {fqn: math.ceil(DELIVERED * sent['definite']) if i == 0 else 1
                for i, fqn in enumerate(subscribers)}
        short = [fqn for fqn in subscribers if rose[fqn] < need[fqn]]
        if not short:
            break
        print(f'fuzz {topic}: try {attempt + 1} short at {short}: rose {rose}, '
              f'sent {dict(sent)}')
    for fqn in subscribers:
        assert rose[fqn] >= need[fqn], \
            f'{fqn}: rejected rose by {rose[fqn]}, {sent["definite"]} definitely ' \
            f'malformed + {sent["maybe"]} out-of-order messages on {topic} ({diags[fqn]})'
    print(f'fuzz {topic}: sent {dict(sent)}, rejected rose {rose}')
    dead = {fqn: pid for fqn, pid in pids.items() if not ft.alive(pid)}
    assert not dead, f'died while fuzzing {topic}: {dead}'
    assert ft.node_processes(graph.run.proc.pid) == pids, 'a node was restarted'
    if topic.endswith(('/duty_cycle', '/valve_command')):
        # The probe was a second publisher of a command topic (nodes/command_guard.py):
        # its consumer reported foreign_publisher; gone, the fault clears.
        consumer = subscribers[0]
        t_release = time.monotonic()
        probe.release(topic)
        assert probe.wait_for(lambda: _recovered(graph, consumer, t_release), RECOVER), \
            f'{consumer}: foreign_publisher not cleared: {probe.diag(consumer, t_release)}'
    if topic.endswith('/external_force') and graph.nodes is LOOP_NODES:
        # Nothing else publishes it in the single loop: an out-of-order stamp is the
        # newest one there and may be taken; put the force back to 0 N.
        from geometry_msgs.msg import WrenchStamped
        msg = WrenchStamped()
        ft.set_stamp(msg.header.stamp, probe.now_ns())
        probe.publish(topic, msg)
    return rose


def _flowing_and_healthy(graph, namespaces, nodes):
    """Assert duty_cycle and valve_command flow and no node has an active fault."""
    probe = graph.probe
    t0 = time.monotonic()
    for ns in namespaces:
        assert probe.wait_for(lambda ns=ns: len(probe.graph_duties(ns, t0)) > 50, 5.0), \
            f'{ns}: duty_cycle stopped'
        assert probe.wait_for(lambda ns=ns: len(probe.graph_valves(ns, t0)) > 50, 5.0), \
            f'{ns}: valve_command stopped'

    def healthy():
        for fqn in nodes:
            recs = probe.diag(fqn, t0)
            if not recs:
                return False
            if recs[-1].faults and _legitimate_soft_limit(recs[-1]):
                _release_legitimate_soft_limit(graph, [fqn])
                return False
            if recs[-1].faults or recs[-1].level == 2:
                return False
        return True
    assert probe.wait_for(healthy, 5.0), \
        '\n'.join(f'{fqn}: {probe.diag(fqn, t0)[-4:]}' for fqn in nodes)


def _valves_never_forbidden(graph, namespaces):
    for ns in namespaces:
        recs = graph.probe.graph_valves(ns)
        bad = [(r.t, r.data, check_valves(r.data)) for r in recs if check_valves(r.data)]
        assert not bad, f'{ns}: {len(bad)} of {len(recs)} graph valve_commands invalid: ' \
                        f'{bad[:5]}'
        duties_ = graph.probe.graph_duties(ns)
        bad = [(r.t, r.data) for r in duties_ if check_duty(r.data)]
        assert not bad, f'{ns}: {len(bad)} invalid duty_cycles from the graph: {bad[:5]}'


@pytest.mark.slow
@pytest.mark.parametrize('topic', sorted(LOOP_TOPICS))
def test_fuzz_single_loop_input(loop, topic):
    """
    Malformed messages on one input topic of the single loop are all rejected.

    FUZZ_EXAMPLES hypothesis cases (NaN/Inf, wrong lengths, implausible values, duty
    vectors off [0, 1] or not summing to 1, forbidden or non-binary valve commands,
    stale/future/garbage stamps, empty messages): no node dies or is restarted, and
    each subscriber's 'rejected' counter rises, in one of two tries, by at least
    DELIVERED (50 %) of the definitely malformed messages at the first subscriber (it
    uses every field; the realtime KEEP_LAST 50 queue of a node stalled by the load
    drops some; out-of-order stamps do not count, they are taken when the graph is
    late), and rises at the others (which check what they use, the stamp at least).
    """
    strategy, subscribers = LOOP_TOPICS[topic]
    _fuzz(loop, topic, strategy, subscribers)


@pytest.mark.slow
def test_single_loop_after_faults_and_fuzzing(loop):
    """
    After the faults and the fuzzer the loop runs on with no active fault.

    No forbidden or non-binary valve_command and no invalid duty_cycle ever came from
    the graph (every one recorded over the run), every node is alive, the loop's
    data flows and every node reports no fault.
    """
    assert set(loop.fuzzed) == set(LOOP_TOPICS), 'run the fuzz tests first'
    assert not _all_alive(loop)
    _valves_never_forbidden(loop, [NS])
    _release_legitimate_soft_limit(loop, [CTRL])
    _flowing_and_healthy(loop, [NS], (PLANT, CTRL, SCHED, REFGEN))


def _release_legitimate_soft_limit(graph, controllers):
    """
    Clear a soft limit that latched on a real excursion while the fuzzer ran.

    On this shared machine a node process sometimes stalls for 0.2-0.5 s; the
    realtime plant then advances the whole gap with the last valve command and the
    piston can reach an end stop: the controller's soft limit trips, as it should,
    and stays latched (holding M1, the piston cannot come back by itself).  That is
    the designed reaction, not a fuzz effect, so the test checks the trip was on a
    position outside the window (the reason names y) and releases it with
    ~/clear_fault; any other fault must clear by itself.
    """
    for fqn in controllers:
        last = graph.probe.last_diag(fqn)
        if last is None or not _legitimate_soft_limit(last):
            continue
        print(f'{fqn}: soft limit latched ({last.message}): clearing it')
        ok, message = graph.probe.trigger(f'{fqn}/clear_fault')
        assert ok, message
        graph.soft_limit_clears += 1
        assert graph.soft_limit_clears <= 5, 'the soft limit keeps tripping'


def _settled(graph, fqn, since, timeout=RECOVER):
    """Wait for an OK status without faults (releasing a legitimate soft limit)."""
    def ok():
        last = graph.probe.last_diag(fqn)
        if last is not None and last.t >= since and _legitimate_soft_limit(last):
            _release_legitimate_soft_limit(graph, [fqn])
            return None
        return _recovered(graph, fqn, since)
    return graph.probe.wait_for(ok, timeout)


def _legitimate_soft_limit(status):
    """Tell whether a status's only fault is a soft limit tripped by a real position."""
    return status.faults == {'soft_limit'} and 'left the soft window' in status.message


def _bag_complete(graph):
    bag = reader.read_bag(graph.bag)
    assert not bag.truncated, bag.message
    from ruamel.yaml import YAML
    meta = YAML(typ='safe').load((graph.bag / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    read = {topic: len(series) for topic, series in bag.topics.items()}
    assert {t: n for t, n in counts.items() if n} == read
    assert info['message_count'] == sum(read.values())
    last = [d for d in graph.probe.diags if d.name == RECORDER]
    if last:
        assert sum(read.values()) >= last[-1].count('messages'), \
            'the bag holds fewer messages than the recorder reported receiving'
    return bag, read


@pytest.mark.slow
def test_single_loop_bag_after_sigint(loop):
    """
    SIGINT to position_loop.sh: exit status 130 and a complete bag.

    The bag is not truncated, metadata.yaml's per-topic and total counts equal the
    messages read back, it holds at least what the recorder last reported receiving,
    and the loop's topics are there.  Exit status 130 (Ctrl-C), and the run summary
    of the fuzzed bag raises nothing (analysis/summary.py never fails on a bag).
    """
    rc = loop.stop()
    bag, read = _bag_complete(loop)
    for topic in (f'{NS}/joint_states', f'{NS}/duty_cycle', f'{NS}/valve_command',
                  f'{NS}/reference', '/diagnostics'):
        assert read.get(topic, 0) > 0, topic
    _check_interrupted_status(loop, rc)


def _check_interrupted_status(graph, rc):
    """Assert the script exited 130 after SIGINT, its summary printed (issue 21.8)."""
    assert rc == 130, f'{rc}\n{graph.run.stdout}\n{graph.run.stderr}'
    assert 'Traceback' not in graph.run.stderr, graph.run.stderr


# --- the pair ---------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize('topic', sorted(PAIR_TOPICS))
def test_fuzz_pair_input(pair, topic):
    """
    Malformed messages on an input topic of the pair are all rejected (as for the loop).

    The topics cover the force controller's force_reference, master/joint_states
    (force_controller, operator_sim and teleop_coordinator), slave/load_cell
    (slave controller and coordinator), slave/reference, master/external_force,
    master/duty_cycle and slave/valve_command.
    """
    strategy, subscribers = PAIR_TOPICS[topic]
    _fuzz(pair, topic, strategy, subscribers)


@pytest.mark.slow
def test_pair_after_fuzzing_and_bag_after_sigint(pair):
    """
    After fuzzing the pair runs on healthy; SIGINT to teleop_pair.sh gives a complete bag.

    No forbidden valve_command and no invalid duty from the graph in either
    namespace, data flows, no node reports a fault; then exit status 130 and a bag
    whose metadata counts equal what reads back.
    """
    assert set(pair.fuzzed) == set(PAIR_TOPICS), 'run the fuzz tests first'
    assert not _all_alive(pair)
    _valves_never_forbidden(pair, ['/master', '/slave'])
    _release_legitimate_soft_limit(pair, ['/master/force_controller',
                                          '/slave/position_controller'])
    _flowing_and_healthy(pair, ['/master', '/slave'],
                         [n for n in PAIR_NODES if n != RECORDER])
    rc = pair.stop()
    _, read = _bag_complete(pair)
    for ns in ('/master', '/slave'):
        assert read.get(f'{ns}/valve_command', 0) > 0
    _check_interrupted_status(pair, rc)
