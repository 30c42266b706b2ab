"""
A node process's realtime options (nodes.process_options.process_setup, issue 11).

``--cpus`` pins every thread of the process (rclpy's, Fast DDS's, the executor's, the
loop thread), ``--rt-priority`` puts the loop thread (the sample clock and every
callback of the nodes, nodes/sample_path/loop_thread.py) under SCHED_FIFO and leaves
the others alone (the executor's thread and the DDS threads: all of them at one FIFO
priority livelocked the pair, docs/realtime.md), ``--mlock`` locks the process's
memory, ``--gc`` acts after set-up; each is reported in one log line, or refused with
the reason when the OS does not allow it, and the process goes on.  Checked on a
running pwm_scheduler through /proc.
"""

import os
from pathlib import Path
import subprocess
import sys
import time

from harness import graph_env, pick_domain_id, read_stderr_until, sigint_and_wait
import pytest

REPO = Path(__file__).resolve().parents[1]
TIMEOUT = 120.0
PRIORITY = 10


def _threads(pid):
    return [int(t) for t in os.listdir(f'/proc/{pid}/task')]


def _start(args, node='pwm_scheduler'):
    env = dict(graph_env(pick_domain_id()), PYTHONPATH=str(REPO))
    return subprocess.Popen(
        [sys.executable, '-m', f'pneumatic_pwm_ctrl.nodes.{node}', *args,
         '--ros-args', '-p', 'clock_mode:=realtime', '-r', '__ns:=/rt'],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=env, cwd=str(REPO), start_new_session=True)


def _read_until(proc, needle):
    lines = read_stderr_until(proc, needle, TIMEOUT)
    if not lines or needle not in lines[-1]:
        pytest.fail(f'no {needle!r} in the log:\n{"".join(lines)}')
    return lines


def _comm(pid, tid):
    with open(f'/proc/{pid}/task/{tid}/comm') as f:
        return f.read().strip()


def _check_pinned_locked(lines, tids):
    if 'pinned to CPUs [0]' in lines:
        assert all(os.sched_getaffinity(tid) == {0} for tid in tids)
    else:
        assert "cannot pin to CPUs '0'" in lines, lines
    assert 'memory locked (mlockall)' in lines or 'cannot lock memory' in lines, lines


def test_a_plant_runs_its_loop_thread_fifo_and_nothing_else():
    """A process with a sample clock: FIFO on the loop thread alone, every thread pinned."""
    proc = _start(['--rt-priority', str(PRIORITY), '--cpus', '0', '--mlock', '--gc', 'off'],
                  'plant_sim')
    try:
        lines = ''.join(_read_until(proc, 'timer slack'))
        tids = _threads(proc.pid)
        loop = [t for t in tids if _comm(proc.pid, t) == 'sample_loop']
        assert len(loop) == 1, [_comm(proc.pid, t) for t in tids]
        assert f'(tid {loop[0]})' in lines, lines
        if f'loop thread SCHED_FIFO priority {PRIORITY}' in lines:
            assert os.sched_getscheduler(loop[0]) == os.SCHED_FIFO
            assert os.sched_getparam(loop[0]).sched_priority == PRIORITY
            assert all(os.sched_getscheduler(t) == os.SCHED_OTHER
                       for t in tids if t != loop[0])
        else:
            assert f'cannot run the loop thread at SCHED_FIFO priority {PRIORITY}' in lines
        _check_pinned_locked(lines, tids)
    finally:
        _, err = sigint_and_wait(proc)
    assert proc.returncode == 0, (proc.returncode, err[-3000:])


def test_without_a_sample_clock_the_executor_thread_runs_fifo():
    """A scheduler on its own has no loop thread: its main (executor) thread gets FIFO."""
    proc = _start(['--rt-priority', str(PRIORITY), '--cpus', '0', '--mlock', '--gc', 'off'])
    try:
        lines = ''.join(_read_until(proc, 'SCHED_FIFO priority'))
        time.sleep(0.5)     # threads started from the FIFO thread meanwhile are demoted
        tids = _threads(proc.pid)
        assert len(tids) > 1, tids          # rclpy and Fast DDS threads
        assert 'sample_loop' not in [_comm(proc.pid, t) for t in tids]
        if 'cannot use SCHED_FIFO' not in lines:
            assert os.sched_getscheduler(proc.pid) == os.SCHED_FIFO
            assert os.sched_getparam(proc.pid).sched_priority == PRIORITY
            assert all(os.sched_getscheduler(t) == os.SCHED_OTHER
                       for t in tids if t != proc.pid)
        _check_pinned_locked(lines, tids)
    finally:
        _, err = sigint_and_wait(proc)
    assert proc.returncode == 0, (proc.returncode, err[-3000:])


def test_without_options_the_threads_keep_the_normal_policy():
    proc = _start([])
    try:
        _read_until(proc, 'garbage collector: freeze')
        assert all(os.sched_getscheduler(t) == os.SCHED_OTHER for t in _threads(proc.pid))
    finally:
        sigint_and_wait(proc)
