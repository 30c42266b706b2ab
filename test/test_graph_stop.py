"""
Stopping a running graph (issue 5): every way of stopping leaves a readable bag.

(a) SIGINT or SIGTERM to the composing script in the middle of a run (lockstep and
    realtime single loop, the lockstep pair with SIGINT to the whole process group as
    Ctrl-C sends it): the script exits (130) within ``STOP_BOUND``, no process of the
    run is left, and the bag is complete: read back by pneumatic_pwm_ctrl.bag.reader
    and by rosbags directly, its metadata.yaml counts equal what reads back and the
    recorder's own final counts (custom_data and its ``bag closed`` log line), and it
    holds the samples up to the stop (lockstep: samples 0..n-1 without a gap, up to the
    plant's last reported sim time; realtime: last sample within ``NEAR`` s of the
    signal).
(b) SIGTERM to one node of the lockstep pair (the clock owner, a controller, a
    scheduler, the coordinator, the recorder): the script ends on its own (exit 1: a
    node ended early, the rest is stopped), nothing of the run is left and the bag is
    complete as in (a).
(c) SIGKILL to the recorder of the single loop: the bag has no MCAP footer, reads back
    through the reader's sequential scan (truncated) and holds at least what its last
    provisional metadata.yaml (written at every flush) counted.

Plus the recorder's unusable header stamps, in-process: recorded at receive time and
counted, never a crash.  Bounds are generous (2 shared cores); the runs are stopped
a second or two into the run.
"""

import os
from pathlib import Path
import re
import signal
import time

from harness import _cmdline, GraphRun, pick_domain_id
import numpy as np
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.nodes.bag_recorder import recorded_counts
import pytest
from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML

REPO = Path(__file__).resolve().parents[1]
DT_NS = 2_000_000
START_BOUND = 240.0   # s until the run records samples (startup on a loaded machine)
STOP_BOUND = 60.0     # s from the signal to the script's exit
RUN_SAMPLES = 250     # joint_states samples in the bag before the signal
NEAR = 2.5            # s: realtime, last recorded sample to the signal


# --- helpers -------------------------------------------------------------------------
def _metadata(bag):
    """Return ({topic: message_count}, total) of metadata.yaml, or ({}, 0)."""
    path = bag / 'metadata.yaml'
    try:
        info = YAML(typ='safe').load(path.read_text('utf8'))['rosbag2_bagfile_information']
    except (OSError, TypeError, KeyError, ValueError):
        return {}, 0
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    return counts, info['message_count']


def _wait_samples(run, bag, topic, n, timeout=START_BOUND):
    """Wait until the bag's provisional metadata counts n messages on topic."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert run.proc.poll() is None, f'script ended early\n{run.proc.communicate()}'
        if _metadata(bag)[0].get(topic, 0) >= n:
            print(f'{topic}: {n} samples {time.monotonic() - run.t0:.1f} s after the start')
            return
        time.sleep(0.2)
    pytest.fail(f'{topic}: fewer than {n} samples after {timeout} s')


def _stop(run, sig, group=False):
    """Send sig to the script (or its process group); return (rc, s to exit)."""
    t0 = time.monotonic()
    if group:
        os.killpg(run.proc.pid, sig)
    else:
        run.signal(sig)
    rc = run.wait(timeout=STOP_BOUND)
    took = time.monotonic() - t0
    print(f'{sig.name} to the script{" group" if group else ""}: exit {rc} after {took:.1f} s')
    return rc, took


def _rosbags_counts(bag):
    """Return {topic: n} read by rosbags' own Reader (needs a complete bag)."""
    counts = {}
    with Reader(bag) as rd:
        for conn, _, _ in rd.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def _closed_line(bag):
    """Return (messages, topics) of the recorder's 'bag closed' log line (any process)."""
    text = ''.join(p.read_text('utf8', 'replace')
                   for p in sorted(Path(f'{bag}.logs').glob('*.log')))
    found = re.findall(r'bag closed: (\d+) messages on (\d+) topics', text)
    assert found, f'no "bag closed" line in the recorder log:\n{text[-2000:]}'
    return tuple(int(x) for x in found[-1])


def _check_complete(bag, namespaces):
    """Assert the bag is complete and equals what the recorder received; return it."""
    data = reader.read_bag(bag)
    assert not data.truncated, data.message
    read = {t: len(s) for t, s in data.topics.items()}
    assert _rosbags_counts(bag) == read
    meta, total = _metadata(bag)
    assert meta == read and total == sum(read.values())
    assert recorded_counts(data.custom_data) == read
    assert _closed_line(bag) == (sum(read.values()), len(read))
    for ns in namespaces:
        assert read.get(f'{ns}/joint_states', 0) >= RUN_SAMPLES, read
    return data


def _check_lockstep_samples(data, ns):
    """Assert samples 0..n-1 without a gap, up to the plant's last reported sim time."""
    t_ns, _ = reader.joint_position(data, ns)
    n = len(t_ns)
    np.testing.assert_array_equal(t_ns, np.arange(n, dtype=np.int64) * DT_NS)
    for topic in ('duty_cycle', 'valve_command'):
        assert abs(len(data.topics[f'{ns}/{topic}']) - n) <= 2, (topic, n)
    last_sim = _last_sim_time(data, f'{ns}/plant_sim')
    assert last_sim is not None
    assert t_ns[-1] * 1e-9 >= last_sim - 0.1, (t_ns[-1], last_sim)
    return n


def _last_sim_time(data, node):
    """Return the last sim_time a node reported on /diagnostics, or None."""
    last = None
    for msg in data.topics['/diagnostics'].messages:
        for st in msg.status:
            if st.name == node:
                for kv in st.values:
                    if kv.key == 'sim_time':
                        last = float(kv.value)
    return last


def _assert_all_gone(run, grace=3.0):
    """Assert no process of the run is left (a SIGKILLed one gets ``grace`` s to go)."""
    deadline = time.monotonic() + grace
    left = run.pids()
    while left and time.monotonic() < deadline:
        time.sleep(0.1)
        left = run.pids()
    assert not left, f'processes of the run still alive: {left}'


# --- (a) signal to the composing script ----------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize('script, clock, sig, group', [
    ('position_loop.sh', 'lockstep', signal.SIGINT, False),
    ('position_loop.sh', 'lockstep', signal.SIGTERM, False),
    ('position_loop.sh', 'realtime', signal.SIGTERM, False),
    ('teleop_pair.sh', 'lockstep', signal.SIGINT, True),
], ids=['loop-lockstep-INT', 'loop-lockstep-TERM', 'loop-realtime-TERM',
        'pair-lockstep-INT-group'])
def test_signal_to_script_leaves_complete_bag(tmp_path, script, clock, sig, group):
    bag = tmp_path / 'bag'
    pair = script == 'teleop_pair.sh'
    namespaces = ('/master', '/slave') if pair else ('/actuator',)
    args = ['--clock', clock, '--duration', '60', '--bag', str(bag)]
    with GraphRun(REPO, script, args) as run:
        _wait_samples(run, bag, f'{namespaces[0]}/joint_states', RUN_SAMPLES)
        time.sleep(0.5)
        t_signal_ns = time.time_ns()
        rc, took = _stop(run, sig, group)
        assert rc == 130, f'{script} exited {rc}\n{run.stdout}\n{run.stderr}'
        assert took < STOP_BOUND
        _assert_all_gone(run)
    data = _check_complete(bag, namespaces)
    assert 'run metrics' in run.stdout
    for ns in namespaces:
        if clock == 'lockstep':
            _check_lockstep_samples(data, ns)
        else:
            t_ns, _ = reader.joint_position(data, ns)
            assert abs(t_ns[-1] - t_signal_ns) * 1e-9 < NEAR, (t_ns[-1], t_signal_ns)
            span = (t_ns[-1] - t_ns[0]) * 1e-9
            # 500 Hz on the wall clock; a loaded machine skips ticks, never adds any.
            assert 0.3 * span / 2e-3 <= len(t_ns) <= span / 2e-3 + 50, (len(t_ns), span)
    if pair:
        # The pair's two plants stop together: neither runs ahead by more than a sample.
        assert abs(len(data.topics['/master/joint_states'])
                   - len(data.topics['/slave/joint_states'])) <= 1


# --- (b) SIGTERM to one node of the pair ---------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize('name, namespace', [
    ('plant_sim', '/master'),
    ('position_controller', '/slave'),
    ('pwm_scheduler', '/master'),
    ('teleop_coordinator', '/'),
    ('bag_recorder', '/'),
])
def test_sigterm_to_a_node_ends_the_run_with_complete_bag(tmp_path, name, namespace):
    bag = tmp_path / 'bag'
    args = ['--duration', '60', '--bag', str(bag), '--composition', 'node']
    with GraphRun(REPO, 'teleop_pair.sh', args) as run:
        _wait_samples(run, bag, '/master/joint_states', RUN_SAMPLES)
        pid = run.node_pid(name, namespace, timeout=5.0)
        assert pid is not None, f'no {namespace} {name} among {run.pids()}'
        before = run.pids()
        t0 = time.monotonic()
        os.kill(pid, signal.SIGTERM)
        rc = run.wait(timeout=STOP_BOUND)
        print(f'SIGTERM to {namespace} {name}: exit {rc} after {time.monotonic() - t0:.1f} s')
        print(run.stderr)
        assert rc == 1, f'teleop_pair.sh exited {rc}\n{run.stdout}\n{run.stderr}'
        label = name if namespace == '/' else f'{namespace.strip("/")}_{name}'
        # the supervisor's word, or the slave plant's own when the clock owner left
        assert ('exited early' in run.stderr or 'a plant ended' in run.stderr
                or 'the clock owner' in run.stderr), run.stderr
        assert label in run.stderr or name == 'plant_sim', run.stderr
        _assert_all_gone(run)
        assert len(before) >= 10, before   # the script and its nine nodes were there
    data = _check_complete(bag, ('/master', '/slave'))
    for ns in ('/master', '/slave'):
        t_ns, _ = reader.joint_position(data, ns)
        np.testing.assert_array_equal(t_ns, np.arange(len(t_ns), dtype=np.int64) * DT_NS)


# --- (c) SIGKILL to the recorder -----------------------------------------------------
@pytest.mark.slow
def test_sigkill_to_recorder_leaves_readable_bag(tmp_path):
    bag = tmp_path / 'bag'
    args = ['--duration', '60', '--bag', str(bag), '--composition', 'node']
    with GraphRun(REPO, 'position_loop.sh', args) as run:
        _wait_samples(run, bag, '/actuator/joint_states', RUN_SAMPLES)
        pid = run.node_pid('bag_recorder', '/', timeout=5.0)
        assert pid is not None
        flushed, flushed_total = _metadata(bag)
        os.kill(pid, signal.SIGKILL)
        rc = run.wait(timeout=STOP_BOUND)
        assert rc == 1, f'position_loop.sh exited {rc}\n{run.stdout}\n{run.stderr}'
        assert 'bag_recorder exited early' in run.stderr
        _assert_all_gone(run)
    data = reader.read_bag(bag)
    assert data.truncated and 'sequential scan' in data.message, data.message
    read = {t: len(s) for t, s in data.topics.items()}
    assert sum(read.values()) >= flushed_total >= RUN_SAMPLES
    for topic, n in flushed.items():
        assert read.get(topic, 0) >= n, (topic, read.get(topic), n)
    t_ns, _ = reader.joint_position(data, '/actuator')
    np.testing.assert_array_equal(t_ns, np.arange(len(t_ns), dtype=np.int64) * DT_NS)
    print(f'ROS_DOMAIN_ID {run.domain_id}: flushed {flushed_total}, read {read}')


# --- the recorder's stamps are on the run's clock (in-process, no graph) -------------
def _serialized(cls, stamp_ns, **fields):
    from rclpy.serialization import serialize_message
    msg = cls(**fields)
    target = msg.header.stamp if hasattr(msg, 'header') else (
        msg.clock if hasattr(msg, 'clock') else msg.stamp)
    target.sec, target.nanosec = divmod(stamp_ns, 1_000_000_000)
    return serialize_message(msg)


def _stamped_joint_state(sec, nanosec):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    msg = JointState(name=['piston'], position=[0.0], velocity=[0.0], effort=[0.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return serialize_message(msg)


def test_recorder_puts_every_stamp_on_the_run_clock(tmp_path, monkeypatch):
    """
    Lockstep: unusable, wall-clock and far-ahead stamps get the latest /clock.

    /parameter_events and /diagnostics stamped ahead of the recorder's /clock (a
    wall-clock stamp from before use_sim_time took effect) and sample stamps more
    than MAX_LEAD ahead are restamped; the metadata's start and duration are then
    the run's (0 to the last sample), not 57 years.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from pneumatic_pwm_ctrl.nodes.bag_recorder import BagRecorder, header_stamp_ns, MAX_LEAD
    from rcl_interfaces.msg import ParameterEvent
    import rclpy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    import yaml
    assert header_stamp_ns(b'\x00\x01\x00\x00' + b'\x05\x00\x00\x00' + b'\x07\x00\x00\x00') \
        == 5_000_000_007
    assert header_stamp_ns(b'\x00\x01\x00\x00\x05') is None
    bag = tmp_path / 'bag'
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init(args=['x', '--ros-args', '-p', f'bag_path:={bag}', '-p',
                     'namespaces:=/actuator'], domain_id=pick_domain_id())
    wall = time.time_ns()
    lead = int(MAX_LEAD * 1e9)
    try:
        node = BagRecorder()
        js, _ = node._make_callbacks('/actuator/joint_states', 'sensor_msgs/msg/JointState',
                                     False, False)
        clock, _ = node._make_callbacks('/clock', 'rosgraph_msgs/msg/Clock', False, False)
        events, _ = node._make_callbacks('/parameter_events',
                                         'rcl_interfaces/msg/ParameterEvent', False, True)
        diag, _ = node._make_callbacks('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                                       False, True)
        events(_serialized(ParameterEvent, wall, node='/actuator/plant_sim'))  # -> 0
        events(_serialized(ParameterEvent, 0, node='/actuator/plant_sim'))     # kept
        clock(_serialized(Clock, 0))
        js(_stamped_joint_state(0, 0))
        clock(_serialized(Clock, 2_000_000))
        js(_stamped_joint_state(0, 4_000_000))          # ahead of /clock, by delivery order
        clock(_serialized(Clock, 4_000_000))
        js(_stamped_joint_state(-3, 0))                 # unusable -> 4 ms
        js(_stamped_joint_state(1, 1_500_000_000))      # unusable -> 4 ms
        diag(_serialized(DiagnosticArray, wall))        # wall clock -> 4 ms
        diag(_serialized(DiagnosticArray, 2_000_000))   # behind the clock: kept
        js(_serialized(JointState, wall))               # hand-published header: auto -> 4 ms
        js(_stamped_joint_state(0, 6_000_000))
        clock(_serialized(Clock, 4_000_000 + lead + 1))  # a stray /clock far ahead -> 4 ms
        clock(_serialized(Clock, 6_000_000))
        assert node.counters['bad_stamps'] == 2
        assert node.counters['restamped'] == 4
        assert node.counters['messages'] == 15
        assert node.diagnostic_level()[0] == 1          # unusable stamps: WARN
        node.close()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    data = reader.read_bag(bag)
    assert not data.truncated, data.message
    assert sorted(data.topics['/actuator/joint_states'].t_ns) == [
        0, 4_000_000, 4_000_000, 4_000_000, 4_000_000, 6_000_000]
    assert sorted(data.topics['/parameter_events'].t_ns) == [0, 0]
    assert sorted(data.topics['/diagnostics'].t_ns) == [2_000_000, 4_000_000]
    assert sorted(data.topics['/clock'].t_ns) == [0, 2_000_000, 4_000_000, 4_000_000,
                                                  6_000_000]
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['starting_time']['nanoseconds_since_epoch'] == 0
    assert info['duration']['nanoseconds'] == 6_000_000
    assert recorded_counts(data.custom_data)['/actuator/joint_states'] == 6


# --- (d) nodes started through `ros2 run`, which forwards no signal ------------------
#: A stand-in for Jazzy's `ros2 run` (ros2run): it starts the executable as a child and
#: forwards nothing: it swallows SIGINT (its child gets one only when the whole process
#: group does) and dies on SIGTERM, leaving its child behind.
ROS2_STANDIN = """#!/usr/bin/env python3
import os
import signal
import subprocess
import sys
_, pkg, exe, *rest = sys.argv[1:]
child = subprocess.Popen([os.path.join(os.environ['VIRTUAL_ENV'], 'lib', pkg, exe), *rest])
signal.signal(signal.SIGINT, signal.SIG_IGN)
sys.exit(child.wait())
"""


@pytest.mark.slow
@pytest.mark.parametrize('how', ['end', 'TERM'])
def test_every_node_started_through_ros2_run_is_stopped(tmp_path, monkeypatch, how):
    """With a ros2 CLI on PATH the nodes run under `ros2 run`: none is left, on any path."""
    bindir = tmp_path / 'bin'
    bindir.mkdir()
    (bindir / 'ros2').write_text(ROS2_STANDIN)
    (bindir / 'ros2').chmod(0o755)
    monkeypatch.setenv('PATH', f'{bindir}{os.pathsep}{os.environ["PATH"]}')
    bag = tmp_path / 'bag'
    duration = '9' if how == 'end' else '60'
    args = ['--duration', duration, '--bag', str(bag), '--composition', 'node']
    with GraphRun(REPO, 'teleop_pair.sh', args) as run:
        wrappers = []
        if how == 'TERM':
            _wait_samples(run, bag, '/master/joint_states', RUN_SAMPLES)
            wrappers = [p for p in run.pids() if 'ros2' in ' '.join(_cmdline(p))]
            rc, _ = _stop(run, signal.SIGTERM)
            assert rc == 130, run.stderr
        else:
            rc = run.wait(timeout=STOP_BOUND + 120)
            assert rc == 0, run.stderr
        _assert_all_gone(run)
        if how == 'TERM':
            assert len(wrappers) >= 9, wrappers       # every node ran under `ros2 run`
    _check_complete(bag, ('/master', '/slave'))


# --- (e) a composed process killed: the recorder keeps the bag, the valves go safe ----
@pytest.mark.slow
def test_sigkill_of_a_composed_process_leaves_a_complete_bag_and_closed_valves(tmp_path):
    """
    Realtime pair, one process per actuator: SIGKILL the master's process.

    The slave's process loses its reference (the coordinator died with the master)
    and holds the last one; the launcher sees the master's process gone and stops the
    run (exit 1): the slave's samples end within ``NEAR`` s of the master's last one,
    and the recorder, in a process of its own, closes a complete bag.  Whatever the
    slave's plant reported faulted (a watchdog can trip while DDS drops the dead
    peer: seen here, not on every machine) came with valves 0000.
    """
    bag = tmp_path / 'bag'
    args = ['--clock', 'realtime', '--duration', '60', '--bag', str(bag),
            '--composition', 'actuator']
    with GraphRun(REPO, 'teleop_pair.sh', args) as run:
        _wait_samples(run, bag, '/master/joint_states', RUN_SAMPLES)
        master = [p for p in run.pids() if '/master/plant_sim' in _cmdline(p)]
        assert len(master) == 1, [(p, _cmdline(p)) for p in run.pids()]
        os.kill(master[0], signal.SIGKILL)
        rc = run.wait(timeout=STOP_BOUND)
        assert rc == 1, f'teleop_pair.sh exited {rc}\n{run.stderr}'
        assert 'master exited' in run.stderr, run.stderr
        _assert_all_gone(run)
    data = reader.read_bag(bag)
    assert not data.truncated, data.message
    assert _rosbags_counts(bag) == {t: len(s) for t, s in data.topics.items()}
    slave = [{kv.key: kv.value for kv in st.values} for msg in data.topics['/diagnostics']
             .messages for st in msg.status if st.name == '/slave/plant_sim']
    assert slave, 'no /slave/plant_sim diagnostics in the bag'
    assert all(d.get('valves') == '0000' for d in slave
               if 'no_valve_command' in d.get('faults', '')), slave[-3:]
    last = {side: int(max(data.topics[f'/{side}/joint_states'].t_ns))
            for side in ('master', 'slave')}
    assert 0.0 <= last['slave'] - last['master'] <= NEAR * 1e9, last
