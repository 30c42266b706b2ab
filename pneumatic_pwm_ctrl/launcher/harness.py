"""
Run the graph scripts from tests and benches, and always clean up after them.

``GraphRun`` starts scripts/position_loop.sh or scripts/teleop_pair.sh in a new
process group with its own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
waits for it with a timeout and kills the whole process group on exit, whatever
happened (``prefix`` runs it inside a network namespace: :class:`NetnsPair`, two
namespaces joined by a veth pair, one side of a split run in each).
``node_pid`` finds one node's process among the script's descendants
(by executable name and namespace, from /proc), ``pids`` lists what of the run is
alive, so fault tests can signal a single node.  No rclpy import here.
"""

import contextlib
import os
import random
import signal
import subprocess
import threading
import time


def domain_ids_in_use():
    """Return the ROS_DOMAIN_ID values in the environment of the running processes."""
    used = set()
    for pid in _all_pids():
        try:
            with open(f'/proc/{pid}/environ', 'rb') as f:
                env = f.read()
        except OSError:
            continue
        for item in env.split(b'\0'):
            if item.startswith(b'ROS_DOMAIN_ID='):
                value = item[len(b'ROS_DOMAIN_ID='):]
                if value.isdigit():
                    used.add(int(value))
    return used


def pick_domain_id(seed=None):
    """
    Return a ROS_DOMAIN_ID in 1..100, different per process and call.

    Avoids the ids other running processes (graph runs of other tests or benches on
    the machine) have in their environment, as far as /proc shows them.
    """
    rng = random.Random(seed if seed is not None else (os.getpid() * 7919 + time.time_ns()))
    free = sorted(set(range(1, 101)) - domain_ids_in_use())
    return rng.choice(free) if free else rng.randint(1, 100)


def graph_env(domain_id):
    """Return os.environ with this run's domain id and localhost-only discovery."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    return env


def _stat(pid):
    """Return (state, ppid, pgrp) of a process from /proc/PID/stat, or None if gone."""
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            text = f.read().decode('utf8', 'replace')
    except OSError:
        return None
    fields = text[text.rfind(')') + 2:].split()
    return fields[0], int(fields[1]), int(fields[2])


def _cmdline(pid):
    """Return the argv of a process (empty if gone)."""
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            raw = f.read()
    except OSError:
        return []
    return [a.decode('utf8', 'replace') for a in raw.split(b'\0') if a]


def _all_pids():
    """Return the pids of every process in /proc."""
    return [int(d) for d in os.listdir('/proc') if d.isdigit()]


def descendants(pid):
    """Return the pids of the live (not zombie) descendants of pid."""
    children = {}
    for p in _all_pids():
        st = _stat(p)
        if st is not None and st[0] != 'Z':
            children.setdefault(st[1], []).append(p)
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def group_pids(pgid):
    """Return the pids of the live (not zombie) processes in process group pgid."""
    out = []
    for p in _all_pids():
        st = _stat(p)
        if st is not None and st[0] != 'Z' and st[2] == pgid:
            out.append(p)
    return out


def is_node(argv, name, namespace=None):
    """
    Tell whether argv runs node executable ``name`` (in ``namespace`` if given).

    Matches the installed executable (.../NAME), ``ros2 run PKG NAME`` and
    ``python -m pneumatic_pwm_ctrl.nodes.NAME`` (--from-source); the namespace is
    the ``__ns:=`` remapping the scripts pass.
    """
    if not any(os.path.basename(a) == name or a == f'pneumatic_pwm_ctrl.nodes.{name}'
               for a in argv):
        return False
    if namespace is None:
        return True
    ns = '/' + namespace.strip('/')
    return any(a == f'__ns:={ns}' for a in argv)


def kill_group(proc, grace=5.0):
    """SIGTERM the process group of proc, then SIGKILL what is left after ``grace`` s."""
    if proc is None:
        return
    try:
        pgid = os.getpgid(proc.pid)
    except ProcessLookupError:
        pgid = None
    for sig in (signal.SIGTERM, signal.SIGKILL):
        if pgid is not None:
            try:
                os.killpg(pgid, sig)
            except ProcessLookupError:
                pass
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            pass


def read_stderr_until(proc, needle, timeout):
    """Return proc's stderr lines up to the first holding needle (or EOF, or timeout)."""
    lines = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if needle in line:
            break
    return lines


def sigint_and_wait(proc, timeout=30):
    """SIGINT proc, return its (stdout, stderr) rest; SIGKILL its group if it stays."""
    try:
        proc.send_signal(signal.SIGINT)
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@contextlib.contextmanager
def _sigint_default():
    """
    Let a child started here receive SIGINT even if this process ignores it.

    A test run launched in the background of a non-interactive shell (``cmd &``)
    starts with SIGINT ignored; its children inherit that, and bash cannot trap a
    signal ignored at entry, so Ctrl-C to the script would do nothing.  The default
    disposition is restored for the Popen call only (main thread only).
    """
    restore = None
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        restore = signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        yield
    finally:
        if restore is not None:
            signal.signal(signal.SIGINT, restore)


class GraphRun:
    """
    A graph script run: ``with GraphRun(repo, script, args) as run: run.wait(t)``.

    ``prefix``: a command the script runs under (``NetnsPair.exec_prefix``: inside a
    network namespace; ``ip netns exec`` execs, so the process group is the same).
    """

    def __init__(self, repo, script, args, domain_id=None, from_source=None, prefix=()):
        self.domain_id = domain_id if domain_id is not None else pick_domain_id()
        if from_source is None:
            from_source = os.environ.get('PNEUMATIC_GRAPH_FROM_SOURCE') == '1'
        cmd = [*prefix, 'bash', os.path.join(str(repo), 'scripts', script), *args,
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
        """Start the script in its own session (process group), SIGINT not ignored."""
        self.t0 = time.monotonic()
        with _sigint_default():
            self.proc = subprocess.Popen(
                self.cmd, cwd=self.cwd, env=graph_env(self.domain_id),
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                text=True, start_new_session=True)
        return self

    def pids(self):
        """Return the pids of what is alive of the run: its process group, descendants."""
        if self.proc is None:
            return []
        return sorted(set(group_pids(self.proc.pid)) | set(descendants(self.proc.pid)))

    def node_pid(self, name, namespace='/', timeout=0.0):
        """
        Return the pid of node executable ``name`` in ``namespace``, or None.

        Searches the script's descendants (the deepest match, so the node itself and
        not a ``ros2 run`` wrapper), retrying for up to ``timeout`` s.
        """
        deadline = time.monotonic() + timeout
        while True:
            found = None
            if self.proc is not None:
                for pid in descendants(self.proc.pid):
                    if is_node(_cmdline(pid), name, namespace):
                        found = pid      # descendants() lists parents before children
            if found is not None or time.monotonic() >= deadline:
                return found
            time.sleep(0.1)

    def signal(self, sig):
        """Send sig to the script process (not its nodes)."""
        self.proc.send_signal(sig)

    def wait(self, timeout):
        """Wait for the script; return its exit code (raises TimeoutExpired)."""
        self.stdout, self.stderr = self.proc.communicate(timeout=timeout)
        self.wall_s = time.monotonic() - self.t0
        return self.proc.returncode

    def __exit__(self, *exc):
        """Kill whatever of the run is still alive."""
        kill_group(self.proc)
        return False


class NetnsPair:
    """
    Two Linux network namespaces joined by a veth pair: ``with NetnsPair() as net``.

    Namespace ``a`` holds veth end ``veth_a`` with address ``addr_a`` and ``b`` the
    other end (a /24 of their own: the addresses exist only inside the namespaces),
    loopback up in both.  ``exec_prefix(ns)`` runs a command inside one;
    ``counters(ns)`` reads its veth end's byte and packet counters.  On exit (and on
    a failed set-up) every process still inside either namespace is killed and both
    namespaces are deleted (which removes the veth pair).  ``unavailable()`` says
    why the machine cannot do this (not root, no ``ip``), or ''.
    """

    def __init__(self, tag=None):
        tag = tag or f'{os.getpid() % 100000}'
        self.a, self.b = f'pnA{tag}', f'pnB{tag}'
        self.veth_a, self.veth_b = f'pva{tag}', f'pvb{tag}'
        self.addr_a, self.addr_b = '10.217.0.1', '10.217.0.2'

    @staticmethod
    def unavailable():
        """Return why two network namespaces cannot be made here, or ''."""
        import shutil
        if os.geteuid() != 0:
            return 'needs root for ip netns'
        if not shutil.which('ip'):
            return 'no ip command (iproute2)'
        return ''

    def _ip(self, *args):
        subprocess.run(['ip', *args], check=True, capture_output=True, text=True)

    def __enter__(self):
        """Create both namespaces and the veth pair; clean up if any step fails."""
        try:
            self._ip('netns', 'add', self.a)
            self._ip('netns', 'add', self.b)
            self._ip('link', 'add', self.veth_a, 'type', 'veth', 'peer', 'name', self.veth_b)
            for ns, dev, addr in ((self.a, self.veth_a, self.addr_a),
                                  (self.b, self.veth_b, self.addr_b)):
                self._ip('link', 'set', dev, 'netns', ns)
                self._ip('-n', ns, 'addr', 'add', f'{addr}/24', 'dev', dev)
                self._ip('-n', ns, 'link', 'set', dev, 'up')
                self._ip('-n', ns, 'link', 'set', 'lo', 'up')
        except BaseException:
            self.__exit__()
            raise
        return self

    def exec_prefix(self, ns):
        """Return the command prefix that runs a command inside namespace ``ns``."""
        return ['ip', 'netns', 'exec', ns]

    def counters(self, ns):
        """Return {rx_bytes, tx_bytes, rx_packets, tx_packets} of the namespace's veth end."""
        dev = self.veth_a if ns == self.a else self.veth_b
        out = {}
        for name in ('rx_bytes', 'tx_bytes', 'rx_packets', 'tx_packets'):
            r = subprocess.run(['ip', 'netns', 'exec', ns, 'cat',
                                f'/sys/class/net/{dev}/statistics/{name}'],
                               check=True, capture_output=True, text=True)
            out[name] = int(r.stdout)
        return out

    def pids(self, ns):
        """Return the pids of the processes inside namespace ``ns``."""
        r = subprocess.run(['ip', 'netns', 'pids', ns], capture_output=True, text=True)
        return [int(p) for p in r.stdout.split()]

    def __exit__(self, *exc):
        """Kill what runs inside the namespaces, delete them (and the veth pair)."""
        for sig in (signal.SIGTERM, signal.SIGKILL):
            pids = self.pids(self.a) + self.pids(self.b)
            for pid in pids:
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + 3.0
            while pids and time.monotonic() < deadline and \
                    (self.pids(self.a) or self.pids(self.b)):
                time.sleep(0.1)
        for ns in (self.a, self.b):
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)
        subprocess.run(['ip', 'link', 'del', self.veth_a], capture_output=True)
        return False
