"""
Run the graph scripts from tests and benches, and always clean up after them.

``GraphRun`` starts scripts/position_loop.sh or scripts/teleop_pair.sh in a new
process group with its own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
waits for it with a timeout and kills the whole process group on exit, whatever
happened.  No rclpy import here.
"""

import os
import random
import signal
import subprocess
import time


def pick_domain_id(seed=None):
    """Return a ROS_DOMAIN_ID in 1..100, different per process and call."""
    rng = random.Random(seed if seed is not None else (os.getpid() * 7919 + time.time_ns()))
    return rng.randint(1, 100)


def graph_env(domain_id):
    """Return os.environ with this run's domain id and localhost-only discovery."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    return env


def kill_group(proc, grace=5.0):
    """SIGTERM the process group of proc, then SIGKILL what is left after ``grace`` s."""
    if proc is None:
        return
    try:
        pgid = os.getpgid(proc.pid)
    except ProcessLookupError:
        pgid = None
    if pgid is not None:
        try:
            os.killpg(pgid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        pass
    if pgid is not None:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        pass


class GraphRun:
    """A graph script run: ``with GraphRun(repo, script, args) as run: run.wait(t)``."""

    def __init__(self, repo, script, args, domain_id=None, from_source=None):
        self.domain_id = domain_id if domain_id is not None else pick_domain_id()
        if from_source is None:
            from_source = os.environ.get('PNEUMATIC_GRAPH_FROM_SOURCE') == '1'
        cmd = ['bash', os.path.join(str(repo), 'scripts', script), *args,
               '--domain-id', str(self.domain_id)]
        if from_source:
            cmd.append('--from-source')
        self.cmd = cmd
        self.cwd = str(repo)
        self.proc = None
        self.stdout = ''
        self.stderr = ''
        self.wall_s = None

    def __enter__(self):
        """Start the script in its own session (process group)."""
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen(
            self.cmd, cwd=self.cwd, env=graph_env(self.domain_id), stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True)
        return self

    def wait(self, timeout):
        """Wait for the script; return its exit code (raises TimeoutExpired)."""
        self.stdout, self.stderr = self.proc.communicate(timeout=timeout)
        self.wall_s = time.monotonic() - self.t0
        return self.proc.returncode

    def __exit__(self, *exc):
        """Kill whatever of the run is still alive."""
        kill_group(self.proc)
        return False
