"""
A controller killed in the middle of a lockstep run and respawned: the loop resumes.

scripts/position_loop.sh --respawn runs E1 (MBC7) for ``DURATION`` simulated s; once
the run is under way the position_controller gets SIGKILL.  The script starts it again
(``[graph] respawned position_controller (1)``); the lockstep chain waits for it, the
new controller lets the replayed TRANSIENT_LOCAL history settle and answers the newest
sample (``safety.restart_settle``), and the run goes on.  Checked:

* the script completes (exit 0) and the bag is complete with exactly the samples of an
  uninterrupted run: joint_states, duty_cycle and valve_command ``DURATION / 0.002``
  each, joint_states stamped 0..N-1 without a gap;
* the kill happened early enough to matter: the plant's /diagnostics show the chain
  stalled at a sample before ``DURATION - 1.2`` s (the respawn takes seconds of wall
  time, the 1 Hz sim_time repeats), the sample the new controller says it joined at;
* up to that sample the run equals the uninterrupted one value for value;
* tracking is sane afterwards: RMS(y - y_d) over the last second (a hold after the
  t = 2 s step) within ``RMS_BOUND_MM``; the uninterrupted run (the offline runner,
  which the lockstep graph equals sample for sample) gives 0.72 mm there.
"""

import os
from pathlib import Path
import re
import signal
import time

from harness import GraphRun
import numpy as np
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run_position
import pytest
from ruamel.yaml import YAML

REPO = Path(__file__).resolve().parents[1]
DURATION = 4.0                      # simulated s
DT = 0.002
N = int(round(DURATION / DT))
KILL_AFTER = 100                    # joint_states samples in the bag before the kill
RMS_BOUND_MM = 3.0                  # last second; uninterrupted: 0.72 mm
START_BOUND = 240.0                 # s until the run records samples (loaded machine)


def _joint_states_flushed(bag):
    """Return the joint_states count of the bag's provisional metadata.yaml (0 if none)."""
    try:
        info = YAML(typ='safe').load((bag / 'metadata.yaml').read_text('utf8'))
        topics = info['rosbag2_bagfile_information']['topics_with_message_count']
    except (OSError, TypeError, KeyError, ValueError):
        return 0
    for t in topics:
        if t['topic_metadata']['name'] == '/actuator/joint_states':
            return t['message_count']
    return 0


def _stalled_at(bag_data):
    """Return the sim times (s) the plant reported in consecutive diagnostics twice."""
    times = []
    for msg in bag_data.topics['/diagnostics'].messages:
        for st in msg.status:
            if st.name == '/actuator/plant_sim':
                for kv in st.values:
                    if kv.key == 'sim_time':
                        times.append(float(kv.value))
    return sorted({a for a, b in zip(times, times[1:]) if a == b and 0.0 < a < DURATION})


def _last_second_rms_mm(y, y_d):
    i = int(round((DURATION - 1.0) / DT))
    return 1e3 * float(np.sqrt(np.mean((np.asarray(y[i:]) - np.asarray(y_d[i:])) ** 2)))


@pytest.mark.slow
def test_lockstep_loop_resumes_after_controller_sigkill(tmp_path):
    bag = tmp_path / 'bag'
    args = ['--scenario', 'E1', '--controller', 'MBC7', '--duration', str(DURATION),
            '--respawn', '--bag', str(bag), '--composition', 'node']
    with GraphRun(REPO, 'position_loop.sh', args) as run:
        deadline = time.monotonic() + START_BOUND
        while _joint_states_flushed(bag) < KILL_AFTER:
            assert run.proc.poll() is None, 'the run ended before the kill'
            assert time.monotonic() < deadline, 'the run did not start'
            time.sleep(0.1)
        pid = run.node_pid('position_controller', '/actuator', timeout=5.0)
        assert pid is not None, run.pids()
        flushed = _joint_states_flushed(bag)
        os.kill(pid, signal.SIGKILL)
        rc = run.wait(timeout=START_BOUND)
        assert rc == 0, f'position_loop.sh exited {rc}\n{run.stdout}\n{run.stderr}'
        assert not run.pids()
    assert '[graph] respawned position_controller (1)' in run.stderr, run.stderr
    assert 'respawned position_controller (2)' not in run.stderr, run.stderr
    log = (Path(f'{bag}.logs') / 'position_controller.log').read_text('utf8', 'replace')
    joined = re.findall(r'joined a running lockstep graph at sample ([0-9.]+) s', log)

    data = reader.read_bag(bag)
    assert not data.truncated, data.message
    t_ns, y = reader.joint_position(data, '/actuator')
    _, duty = reader.duty_cycles(data, '/actuator')
    _, valves = reader.valve_states(data, '/actuator')
    _, ref = reader.reference(data, '/actuator')
    counts = {t: len(v) for t, v in data.topics.items()}
    assert len(y) == len(duty) == len(valves) == len(ref) == N, \
        f'ROS_DOMAIN_ID {run.domain_id}: {counts}; parameters of {sorted(data.parameters)}'
    np.testing.assert_array_equal(t_ns, np.arange(N, dtype=np.int64) * int(DT * 1e9))

    # The chain waits at the sample the killed controller did not answer: the plant's
    # 1 Hz sim_time repeats there, and the new controller logs where it joined.
    stalls = [t for t in _stalled_at(data) if t >= (flushed - 1) * DT]
    assert stalls, 'the plant never reported a stalled sim_time: was the kill too late?'
    kill_t = float(joined[0]) if joined else stalls[0]
    assert any(abs(kill_t - t) < DT / 2 for t in stalls), (joined, stalls)
    assert kill_t < DURATION - 1.2, (flushed, stalls, joined)

    scenario = load_scenario('E1')
    scenario.duration = DURATION
    offline = run_position(scenario, 'MBC7', 0).actuators['actuator'].data
    k = int(round(kill_t / DT))
    # Up to the kill the run is the uninterrupted one, value for value.
    np.testing.assert_allclose(y[:k], offline['y'][:k], rtol=1e-9, atol=0)
    rms = _last_second_rms_mm(y, ref[:, 0])
    rms_offline = _last_second_rms_mm(offline['y'], np.asarray(offline['ref'])[:, 0])
    print(f'killed at {kill_t:.3f} s (joined {joined}); last-second RMS {rms:.2f} mm, '
          f'uninterrupted {rms_offline:.2f} mm')
    assert rms < RMS_BOUND_MM, (rms, rms_offline)
