"""
The sample path against the machine's own limit: the issue-20 targets in one run.

Usage: python bench/sample_path.py [--repo DIR] [--load N] [--realtime S]
           [--cyclictest S] [--composition C] [--skip cyclictest,loop,pair,lockstep]
           [--json FILE]

On this machine and load (``--load N`` busy loops, pure-Python spin, started for the
whole bench), it runs, with the scripts of the checkout ``--repo`` (default: this
one; each with its own .venv, so two commits compare in one sitting):

* cyclictest (rt-tests), one thread at 500 Hz, normal priority like the loop: the
  wake-up latency the machine gives a sleeping thread (p50 / p99 / max, and how many
  wake-ups came more than one period late);
* the realtime single loop (scripts/position_loop.sh E1 MBC7) and the realtime pair
  (scripts/teleop_pair.sh), each ``--realtime`` s, the recorder on: per plant the
  sensor-to-valve latency p50 / p99 / max and the share of sample periods without a
  fresh valve command (``unserved``: periods the plant stepped through on a late tick,
  plus ticks with no valve command since the previous one, over all periods; from
  its last /diagnostics in the bag), the pair's slave-master position RMS;
* the lockstep pair of the same length with the same seed (its slave-master RMS is
  the reference for the realtime pair's), and the main job's runs as a user waits for
  them: the 20 s lockstep pair and the 12 s lockstep E1 loop, wall time from the
  script's start to its exit, start-up included;
* the peak resident memory of the pair's processes (sum of RSS, 1 s samples).

Prints one JSON object (and writes it with ``--json``).  Timings on a shared 2-core
machine are noisy: compare two checkouts within one run, not across days.
"""

import argparse
import json
import multiprocessing
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, HERE)

from pneumatic_pwm_ctrl.bag import reader  # noqa: E402


def busy():
    """Spin forever (a background load process)."""
    x = 0
    while True:
        x += 1


def _pgid_members(pgid):
    """Return the pids of the live processes of a process group."""
    out = []
    for d in os.listdir('/proc'):
        if not d.isdigit():
            continue
        try:
            with open(f'/proc/{d}/stat', 'rb') as f:
                text = f.read().decode('utf8', 'replace')
        except OSError:
            continue
        fields = text[text.rfind(')') + 2:].split()
        if int(fields[2]) == pgid and fields[0] != 'Z':
            out.append(int(d))
    return out


def _rss_mb(pid):
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def run_script(repo, script, args, timeout, domain_id):
    """Run a graph script; return (exit code, wall s, peak RSS MB of its processes, stderr)."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('VIRTUAL_ENV', None)
    env['PATH'] = ':'.join(p for p in env['PATH'].split(':') if '.venv' not in p)
    err = tempfile.TemporaryFile()
    t0 = time.monotonic()
    proc = subprocess.Popen(['bash', os.path.join(repo, 'scripts', script)] + args,
                            cwd=repo, env=env, stdout=subprocess.DEVNULL, stderr=err,
                            start_new_session=True)
    peak = [0.0]
    stop = threading.Event()

    def sample():
        while not stop.wait(1.0):
            total = sum(_rss_mb(p) for p in _pgid_members(proc.pid)
                        if p != proc.pid)
            peak[0] = max(peak[0], total)
    th = threading.Thread(target=sample, daemon=True)
    th.start()
    try:
        code = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        code = 'timeout'
    finally:
        wall = time.monotonic() - t0
        stop.set()
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    err.seek(0)
    text = err.read().decode('utf8', 'replace')
    return code, wall, peak[0], text


def plant_figures(bag_dir):
    """Return {plant fqn: figures} from each plant's last /diagnostics in the bag."""
    bag = reader.read_bag(bag_dir, topics={'/diagnostics'})
    last = {}
    for msg in bag.topics['/diagnostics'].messages:
        for st in msg.status:
            if st.name.endswith('/plant_sim'):
                last[st.name] = {kv.key: kv.value for kv in st.values}
    out = {}
    for name, d in last.items():
        samples = int(d.get('samples', 0))
        skipped = int(d.get('skipped_ticks', 0))
        missed = int(d.get('missed_samples', 0))
        fig = {'samples': samples, 'skipped_periods': skipped, 'missed_samples': missed,
               'unserved_share': (skipped + missed) / max(1, samples + skipped)}
        for key in ('latency_p50_us', 'latency_p99_us', 'latency_max_us',
                    'cycle_wakeup_p99_us', 'cycle_exec_p99_us', 'watchdog_trips'):
            if key in d:
                fig[key] = float(d[key])
        out[name] = fig
    return out


def summary_json(repo, bag):
    """Return the bag's run summary (the checkout's own summary module) as a dict."""
    py = os.path.join(repo, '.venv', 'bin', 'python')
    res = subprocess.run([py, '-m', 'pneumatic_pwm_ctrl.analysis.summary', bag, '--json'],
                         cwd=repo, capture_output=True, text=True, timeout=300)
    m = re.search(r'\{.*\}', res.stdout, re.S)
    if not m:
        return {'error': (res.stderr or res.stdout)[-500:]}
    return json.loads(m.group(0))


def cyclictest(seconds, priority=None):
    """
    Return cyclictest's wake-up latency at 500 Hz (us): normal priority, or FIFO.

    cyclictest holds /dev/cpu_dma_latency at 0 while it runs, as the realtime runs do
    (pneumatic_graph --cpu-dma-latency, default 0 with --clock realtime).
    """
    prio = ['-p', str(priority)] if priority else []
    try:
        res = subprocess.run(['cyclictest', '-q', '-t1', '-i', '2000', '-D', str(seconds),
                              '-h', '5000'] + prio,
                             capture_output=True, text=True, timeout=seconds + 30)
    except FileNotFoundError:
        return {'error': 'cyclictest not found (apt-get install -y rt-tests)'}
    hist = {}
    overflows = 0
    for line in res.stdout.splitlines():
        if line.startswith('#'):
            m = re.match(r'# Histogram Overflows: (\d+)', line)
            if m:
                overflows = int(m.group(1))
            continue
        parts = line.split()
        if len(parts) == 2 and parts[0].isdigit():
            hist[int(parts[0])] = int(parts[1])
    total = sum(hist.values()) + overflows
    if not total:
        return {'error': res.stdout[-500:] + res.stderr[-500:]}

    def pct(q):
        acc = 0
        for us in sorted(hist):
            acc += hist[us]
            if acc >= q * total:
                return us
        return None
    mx = re.search(r'Max Latencies:\s+(\d+)', res.stdout)
    return {'samples': total, 'p50_us': pct(0.5), 'p99_us': pct(0.99),
            'max_us': int(mx.group(1)) if mx else None,
            'over_2ms': sum(n for us, n in hist.items() if us > 2000) + overflows}


def main():
    """Run the bench; print (and write) one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--repo', default=HERE, help='checkout whose scripts run (own .venv)')
    ap.add_argument('--load', type=int, default=1)
    ap.add_argument('--realtime', type=float, default=60.0, help='realtime run length (s)')
    ap.add_argument('--cyclictest', type=float, default=30.0)
    ap.add_argument('--composition', help='--composition of the scripts (default theirs)')
    ap.add_argument('--skip', default='', help='comma list of cyclictest,loop,pair,lockstep')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--json')
    opts = ap.parse_args()
    skip = set(filter(None, opts.skip.split(',')))
    repo = os.path.abspath(opts.repo)
    loads = [multiprocessing.Process(target=busy, daemon=True) for _ in range(opts.load)]
    for p in loads:
        p.start()
    out = {'repo': repo, 'cpus': os.cpu_count(), 'load': opts.load,
           'load_average_start': [round(x, 2) for x in os.getloadavg()]}
    try:
        git = subprocess.run(['git', '-C', repo, 'rev-parse', '--short', 'HEAD'],
                             capture_output=True, text=True)
        out['commit'] = git.stdout.strip()
    except OSError:
        pass
    tmp = tempfile.mkdtemp(prefix='sample_path_')
    comp = ['--composition', opts.composition] if opts.composition else []
    dom = 40 + os.getpid() % 50
    try:
        if 'cyclictest' not in skip:
            out['cyclictest'] = cyclictest(int(opts.cyclictest))
            out['cyclictest_fifo50'] = cyclictest(int(opts.cyclictest), 50)
            print(f'cyclictest {out["cyclictest"]} fifo50 {out["cyclictest_fifo50"]}',
                  file=sys.stderr, flush=True)
        runs = []
        if 'loop' not in skip:
            runs.append(('realtime_loop', 'position_loop.sh',
                         ['--scenario', 'E1', '--controller', 'MBC7', '--clock', 'realtime',
                          '--duration', str(opts.realtime)]))
        if 'pair' not in skip:
            runs.append(('realtime_pair', 'teleop_pair.sh',
                         ['--clock', 'realtime', '--duration', str(opts.realtime)]))
            runs.append(('lockstep_pair_same_length', 'teleop_pair.sh',
                         ['--clock', 'lockstep', '--duration', str(opts.realtime)]))
        if 'lockstep' not in skip:
            runs.append(('lockstep_pair_20s', 'teleop_pair.sh', ['--duration', '20']))
            runs.append(('lockstep_loop_E1', 'position_loop.sh',
                         ['--scenario', 'E1', '--controller', 'MBC7']))
        for name, script, args in runs:
            bag = os.path.join(tmp, name)
            code, wall, rss, err = run_script(
                repo, script, args + ['--bag', bag, '--seed', str(opts.seed)] + comp,
                timeout=300 + 3 * opts.realtime, domain_id=dom)
            r = {'exit': code, 'wall_s': round(wall, 2), 'rss_peak_mb': round(rss, 1)}
            if os.path.isfile(os.path.join(bag, 'metadata.yaml')):
                s = summary_json(repo, bag)
                r['summary'] = {k: s.get(k) for k in (
                    'position_rms_mm', 'rms_mm', 'force_rms_n', 'contact_force_rms_n',
                    'peak_env_force_n', 'total_switches', 'tnss_hz', 'control_result',
                    'safe_state_trips', 'master_safe_state_trips',
                    'slave_safe_state_trips', 'error') if k in s}
                if name.startswith('realtime'):
                    r['plants'] = plant_figures(bag)
            else:
                r['stderr_tail'] = err[-1500:]
            out[name] = r
            print(f'{name}: {json.dumps(r)}', file=sys.stderr, flush=True)
        if 'realtime_pair' in out and 'lockstep_pair_same_length' in out:
            a = out['realtime_pair'].get('summary', {}).get('position_rms_mm')
            b = out['lockstep_pair_same_length'].get('summary', {}).get('position_rms_mm')
            if a and b:
                out['pair_rms_realtime_over_lockstep'] = round(a / b, 3)
        for name in ('realtime_loop', 'realtime_pair'):
            plants = out.get(name, {}).get('plants', {})
            if plants:
                out[f'{name}_worst'] = {
                    'latency_p99_us': max(p.get('latency_p99_us', 0) for p in plants.values()),
                    'unserved_share': max(p['unserved_share'] for p in plants.values())}
                cyc = out.get('cyclictest', {}).get('p99_us')
                if cyc:
                    out[f'{name}_worst']['p99_over_cyclictest_p99'] = round(
                        out[f'{name}_worst']['latency_p99_us'] / cyc, 1)
    finally:
        for p in loads:
            p.terminate()
    out['load_average_end'] = [round(x, 2) for x in os.getloadavg()]
    text = json.dumps(out, indent=1)
    print(text)
    if opts.json:
        with open(opts.json, 'w') as f:
            f.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
