"""
Realtime soak of the teleoperation pair: memory growth and missed samples over time.

Usage: python bench/soak_pair.py [--duration S] [--modes 3|7] [--from-source]
           [--interval S] [--warmup S] [--bag DIR] [--domain-id N] [--md FILE]
           [--json FILE] [--figure FILE]

Runs scripts/teleop_pair.sh --clock realtime --duration S (default 600 wall s;
separate processes, DDS, the bag recorder included) through harness.GraphRun (own
ROS_DOMAIN_ID, default 101, which the tests never draw; localhost discovery; the
process group killed at the end). Every --interval s (default 10) it reads, for
every node process (the script's descendants started with --ros-args), VmRSS
from /proc/PID/status, PSS and USS (private pages) from /proc/PID/smaps_rollup
and the CPU time from /proc/PID/stat, with the load average and the machine's
busy share from /proc/stat; one progress line per minute.

After the run it reads the bag's /diagnostics (every node's counters, 1 Hz) and
computes per minute of the run (t = 0 at the master plant's sample 0): the
missed-sample rate of both plants (missed_samples / samples in that minute), late
and skipped ticks, the plants' latency percentiles (as reported at the minute's
end: they cover the last 65536 samples, ~131 s), the rejections, watchdog trips
and ERROR reports of every node, and the memory per node and in total. Memory
growth is the slope of a linear fit (scipy.stats.linregress) of the samples after
the warm-up (--warmup, default 60 s), checked on the second half of the run too;
the missed-sample trend is the fit of the per-minute rates after the first minute.
Writes the report (--md, default docs/soak.md), the data (--json, docs/soak.json)
and a figure (--figure, docs/figures/soak.png). Ctrl-C (or SIGTERM) stops the
graph and still writes what was measured.
"""

import argparse
import bisect
import datetime
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from pneumatic_pwm_ctrl.launcher.harness import GraphRun  # noqa: E402

PLANTS = ('/master/plant_sim', '/slave/plant_sim')
#: Counters of bad input and safety reactions reported per node when present.
FAULT_KEYS = ('rejected', 'watchdog_trips')
#: A node whose fitted RSS slope stays below this counts as flat (MB/min; 6 MB/h);
#: for all nodes together the limit is this times the node count.
FLAT_MB_PER_MIN = 0.1
#: Significance of a trend (p-value of the linear fit's slope).
P_TREND = 0.01
TICK = os.sysconf('SC_CLK_TCK')
PAGE_KB = os.sysconf('SC_PAGE_SIZE') / 1024.0


def is_fault_key(key):
    """Return whether a /diagnostics key is a watchdog or rejection counter."""
    return key in FAULT_KEYS or 'watchdog' in key


def is_cause_key(key):
    """Return whether a /diagnostics key counts the rejections of one cause."""
    return key.startswith('rejected: ')


class Stop(Exception):
    """SIGTERM to the bench: stop like Ctrl-C."""


def _on_term(signum, frame):
    raise Stop()


# --------------------------------------------------------------------------
# /proc sampling
def _read(path):
    try:
        with open(path, 'rb') as fh:
            return fh.read()
    except OSError:
        return None


def _stat(pid):
    """Return (ppid, utime + stime ticks) of pid, or None if it is gone."""
    raw = _read(f'/proc/{pid}/stat')
    if raw is None:
        return None
    fields = raw[raw.rindex(b')') + 2:].split()
    return int(fields[1]), int(fields[11]) + int(fields[12])


def descendants(root):
    """Return {pid: depth} of every live descendant of root (root excluded)."""
    children = {}
    for name in os.listdir('/proc'):
        if name.isdigit():
            st = _stat(int(name))
            if st is not None:
                children.setdefault(st[0], []).append(int(name))
    out, todo = {}, [(root, 0)]
    while todo:
        pid, depth = todo.pop()
        for child in children.get(pid, ()):
            out[child] = depth + 1
            todo.append((child, depth + 1))
    return out


def _busy():
    """Spin forever (the stated background load, as bench/bench_graph.py --load)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)   # not the soak's own Stop handler
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C stops the soak, which stops this
    x = 0
    while True:
        x += 1


def node_label(pid):
    """Return the fully qualified node name of a node process ('/master/plant_sim'), or None."""
    raw = _read(f'/proc/{pid}/cmdline')
    if not raw:
        return None
    argv = [a.decode('utf8', 'replace') for a in raw.split(b'\0') if a]
    if '--ros-args' not in argv:
        return None
    pre = argv[:argv.index('--ros-args')]
    fqns = [a for a in pre if a.startswith('/') and not os.path.exists(a)]
    if fqns:                                # a node_container: the nodes it hosts
        return ' + '.join(fqns)
    if '-m' in pre and pre.index('-m') + 1 < len(pre):
        name = pre[pre.index('-m') + 1].rsplit('.', 1)[-1]
    else:
        name = os.path.basename(pre[-1])
    ns = '/'
    for arg in argv:
        if arg.startswith('__ns:='):
            ns = arg[len('__ns:='):] or '/'
    return f"{ns.rstrip('/')}/{name}"


def memory(pid):
    """Return {'rss', 'pss', 'uss'} of pid in MB (pss / uss None if unreadable), or None."""
    status = _read(f'/proc/{pid}/status')
    if status is None:
        return None
    rss = None
    for line in status.splitlines():
        if line.startswith(b'VmRSS:'):
            rss = int(line.split()[1]) / 1024.0
    if rss is None:
        return None  # a zombie has no VmRSS
    pss = uss = None
    rollup = _read(f'/proc/{pid}/smaps_rollup')
    if rollup:
        kv = {}
        for line in rollup.splitlines()[1:]:
            parts = line.split()
            if len(parts) >= 2 and parts[0].endswith(b':'):
                kv[parts[0][:-1].decode()] = int(parts[1])
        if 'Pss' in kv:
            pss = kv['Pss'] / 1024.0
        if 'Private_Clean' in kv:
            uss = (kv['Private_Clean'] + kv.get('Private_Dirty', 0)) / 1024.0
    return {'rss': rss, 'pss': pss, 'uss': uss}


def machine_ticks():
    """Return (busy, total) jiffies of the machine from /proc/stat."""
    first = _read('/proc/stat').split(b'\n', 1)[0].split()[1:]
    vals = [int(x) for x in first[:8]]
    idle = vals[3] + vals[4]
    return sum(vals) - idle, sum(vals)


def take_sample(root):
    """Return one sample: time, load, machine ticks and every node process's memory and CPU."""
    nodes, others = {}, {}
    depth = descendants(root)
    for pid in sorted(depth, key=depth.get):
        label = node_label(pid)
        mem = memory(pid)
        st = _stat(pid)
        if mem is None or st is None:
            continue
        entry = {'pid': pid, **{k: None if v is None else round(v, 3) for k, v in mem.items()},
                 'cpu_s': st[1] / TICK}
        if label is None:
            raw = _read(f'/proc/{pid}/cmdline') or b''
            argv = [a.decode('utf8', 'replace') for a in raw.split(b'\0') if a]
            if any('analysis.summary' in a for a in argv):
                others['summary'] = entry
            continue
        # ros2 run wraps the node in a child process: the deepest one is the node.
        nodes[label] = entry
    busy, total = machine_ticks()
    return {'t': time.time(), 'load1': os.getloadavg()[0], 'busy': busy, 'ticks': total,
            'nodes': nodes, 'others': others, 'other_node_procs': other_node_procs(depth)}


def other_node_procs(mine):
    """Return how many of this package's node processes run outside the soak (other graphs)."""
    n = 0
    for name in os.listdir('/proc'):
        if name.isdigit() and int(name) not in mine:
            raw = _read(f'/proc/{name}/cmdline') or b''
            if b'--ros-args' in raw and b'pneumatic_pwm_ctrl' in raw:
                n += 1
    return n


def graph_t0(logdir):
    """Return the wall time of the master plant's sample 0 from its log, or None."""
    import glob
    raw = b''.join(_read(f) or b'' for f in sorted(glob.glob(os.path.join(logdir, '*.log'))))
    if not raw:
        return None
    for line in raw.decode('utf8', 'replace').splitlines():
        if 'graph up, starting at t = 0' in line and 'master.plant_sim' in line:
            try:
                return float(line.split('[')[2].split(']')[0])
            except (IndexError, ValueError):
                return None
    return None


# --------------------------------------------------------------------------
# the run
def run_soak(args, bag, log):
    """Run the pair and sample it; return (samples, rc, interrupted, stdout, stderr, t0_log)."""
    script_args = ['--modes', str(args.modes), '--clock', 'realtime',
                   '--duration', str(args.duration), '--bag', bag]
    if args.composition:
        script_args += ['--composition', args.composition]
    for _ in range(args.load):
        import multiprocessing
        multiprocessing.Process(target=_busy, daemon=True).start()
    samples = []
    rc, interrupted = None, False
    t0 = None
    last_minute = 0
    over = False
    with GraphRun(REPO, 'teleop_pair.sh', script_args, domain_id=args.domain_id,
                  from_source=args.from_source) as run:
        log(f'[soak] {" ".join(run.cmd[1:])} (ROS_DOMAIN_ID {run.domain_id})')
        start = time.time()
        deadline = start + args.duration + 600
        k = 1
        try:
            while True:
                now = time.time()
                try:
                    rc = run.wait(timeout=max(0.05, start + k * args.interval - now))
                    break
                except subprocess.TimeoutExpired:
                    pass
                k += 1
                s = take_sample(run.proc.pid)
                samples.append(s)
                if t0 is None:
                    t0 = graph_t0(bag + '.logs')
                ref = t0 if t0 is not None else start
                minute = int((s['t'] - ref) // 60)
                if minute > last_minute and s['nodes']:
                    last_minute = minute
                    if t0 is not None and s['t'] - ref > args.duration + 30:
                        if not over:
                            log('[soak] the run is over: waiting for the script (nodes '
                                'exiting, the recorder closing its bag, the metrics summary)')
                        over = True
                    else:
                        log(progress_line(samples, ref, minute, args.duration, t0 is not None))
                if time.time() > deadline:
                    log('[soak] the script did not end 600 s after its duration: stopping it')
                    raise Stop()
        except (KeyboardInterrupt, Stop):
            interrupted = True
            log('[soak] interrupted: stopping the graph (the bag is closed by the recorder)')
            try:
                os.killpg(os.getpgid(run.proc.pid), signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                rc = run.wait(timeout=90)
            except (subprocess.TimeoutExpired, KeyboardInterrupt, Stop):
                rc = None
        out, err = run.stdout, run.stderr
    if t0 is None:
        t0 = graph_t0(bag + '.logs')
    return samples, rc, interrupted, out, err, t0


def progress_line(samples, ref, minute, duration, started):
    """Return the one-line progress report at the end of a minute."""
    s = samples[-1]
    rss = sum(n['rss'] for n in s['nodes'].values())
    pss = sum(n['pss'] or 0.0 for n in s['nodes'].values())
    first = next((x for x in samples if x['t'] - ref >= 60 and x['nodes']), None)
    grow = ''
    if first is not None and first is not s:
        grow = f', {rss - sum(n["rss"] for n in first["nodes"].values()):+.1f} MB since 1:00'
    cpu = ''
    prev = next((x for x in reversed(samples[:-1]) if s['t'] - x['t'] >= 55), None)
    if prev is not None:
        used = sum(n['cpu_s'] - prev['nodes'][k]['cpu_s'] for k, n in s['nodes'].items()
                   if k in prev['nodes'])
        cpu = f', graph CPU {100 * used / (s["t"] - prev["t"]):.0f} %'
    when = f'minute {minute}/{math.ceil(duration / 60)}' if started else \
        f'{minute} min since launch (sample 0 not yet seen)'
    return (f'[soak] {when}: {len(s["nodes"])} processes, RSS {rss:.1f} MB (PSS {pss:.1f}){grow}'
            f'{cpu}, load {s["load1"]:.2f}')


# --------------------------------------------------------------------------
# the bag's /diagnostics
class _OnlyTopic(list):
    """A list that keeps the records of one topic (for the reader's sequential scan)."""

    def __init__(self, topic):
        super().__init__()
        self.topic = topic

    def append(self, rec):
        """Keep rec if it is of self.topic."""
        if rec[0] == self.topic:
            super().append(rec)


def read_diagnostics(bag):
    """
    Return ([(t_s, node, level, {key: value})...], problem) from the bag's /diagnostics.

    Reads only /diagnostics with rosbags (a 10-minute pair bag holds millions of
    data messages); a bag cut short falls back to the reader's sequential scan.
    """
    from rosbags.rosbag2 import Reader

    from pneumatic_pwm_ctrl.bag import reader as bag_reader
    from pneumatic_pwm_ctrl.bag.messages import TYPESTORE
    records, problem = [], ''
    try:
        with Reader(bag) as rd:
            conns = [c for c in rd.connections if c.topic == '/diagnostics']
            for conn, t_ns, raw in rd.messages(connections=conns):
                records.append((conn.topic, conn.msgtype, t_ns, bytes(raw)))
    except Exception as exc:  # noqa: B902 - rosbags raises many types on a cut bag
        problem = f'rosbags: {" ".join(str(exc).split())}; sequential scan'
        scan = bag_reader._Scan()
        scan.messages = _OnlyTopic('/diagnostics')
        for path in sorted(bag_reader.Path(bag).glob('*.mcap')):
            p = bag_reader._scan_mcap(path, scan)
            if p:
                problem += f' ({p})'
                break
        records = list(scan.messages)
    out = []
    for _, msgtype, t_ns, raw in records:
        msg = TYPESTORE.deserialize_cdr(raw, msgtype)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        t = stamp if stamp > 1e9 else t_ns * 1e-9
        for st in msg.status:
            level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
            out.append((t, st.name, level, {kv.key: kv.value for kv in st.values}))
    out.sort(key=lambda r: r[0])
    return out, problem


def _num(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


class Series:
    """Diagnostics of one node: values at a time (the last message at or before it)."""

    def __init__(self, rows):
        self.t = [r[0] for r in rows]
        self.levels = [r[2] for r in rows]
        self.values = [r[3] for r in rows]

    def at(self, t, key, default=0.0):
        """Return the numeric value of key in the last message at or before t."""
        i = bisect.bisect_right(self.t, t) - 1
        while i >= 0:
            v = _num(self.values[i].get(key))
            if v is not None:
                return v
            i -= 1
        return default

    def last(self, key, default=None):
        """Return the numeric value of key in the last message holding it."""
        for vals in reversed(self.values):
            v = _num(vals.get(key))
            if v is not None:
                return v
        return default

    def keys(self):
        """Return every key seen."""
        out = set()
        for vals in self.values:
            out.update(vals)
        return out


def estimate_t0(diag, plant=PLANTS[0]):
    """Return a plant's sample-0 wall time from its diagnostics (stamp - sim_time)."""
    for t, name, _, vals in diag:
        if name == plant and (_num(vals.get('sim_time')) or 0.0) > 0.0:
            return t - float(vals['sim_time'])
    return None


# --------------------------------------------------------------------------
# analysis
def linear_trend(x, y):
    """Return the linregress of y on x as a dict (None with fewer than 3 points)."""
    if len(x) < 3 or len(set(x)) < 2:
        return None
    from scipy.stats import linregress
    r = linregress(x, y)
    p = float(r.pvalue) if not math.isnan(r.pvalue) else 1.0
    return {'slope': float(r.slope), 'intercept': float(r.intercept),
            'r': float(r.rvalue) if not math.isnan(r.rvalue) else 0.0, 'p': p, 'n': len(x)}


def memory_fits(samples, t0, warmup, t_end):
    """Return per node and total: the fit of RSS / PSS (MB) on minutes after the warm-up."""
    samples = [s for s in samples if s['t'] <= t_end]
    labels = sorted({k for s in samples for k in s['nodes']})
    out = {}
    for label in labels + ['total']:
        entry = {}
        for kind in ('rss', 'pss', 'uss'):
            xs, ys = [], []
            for s in samples:
                if s['t'] - t0 < warmup or not s['nodes']:
                    continue
                if label == 'total':
                    vals = [n[kind] for n in s['nodes'].values()]
                    if len(s['nodes']) < len(labels) or any(v is None for v in vals):
                        continue
                    v = sum(vals)
                else:
                    n = s['nodes'].get(label)
                    if n is None or n[kind] is None:
                        continue
                    v = n[kind]
                xs.append((s['t'] - t0) / 60.0)
                ys.append(v)
            fit = linear_trend(xs, ys)
            if fit is None:
                continue
            span = xs[-1] - xs[0]
            fit.update(first_mb=ys[0], last_mb=ys[-1], max_mb=max(ys), span_min=span,
                       measured_growth_mb=ys[-1] - ys[0], fitted_growth_mb=fit['slope'] * span)
            limit = FLAT_MB_PER_MIN * (len(labels) if label == 'total' else 1)
            fit['flat_limit_mb_per_min'] = limit
            # A leak keeps growing: the second half of the span must grow too (a buffer
            # filled once, like the plants' 65536-sample latency ring, does not).
            half = [(x, y) for x, y in zip(xs, ys) if x >= xs[0] + span / 2]
            late = linear_trend([h[0] for h in half], [h[1] for h in half])
            fit['second_half'] = late
            fit['grows'] = bool(fit['slope'] > limit and fit['p'] < P_TREND and late is not None
                                and late['slope'] > limit and late['p'] < P_TREND)
            entry[kind] = fit
        pids = sorted({s['nodes'][label]['pid'] for s in samples if label in s['nodes']}) \
            if label != 'total' else []
        entry['pids'] = pids
        out[label] = entry
    return out


def minute_rows(samples, diag, t0, t_end, mem_end):
    """Return one row per minute of the run: diagnostics deltas and memory means."""
    by_node = {}
    for row in diag:
        by_node.setdefault(row[1], []).append(row)
    series = {name: Series(rows) for name, rows in by_node.items()}
    n_min = max(1, math.ceil((t_end - t0) / 60.0 - 1e-3))
    # Each plant's minutes count from its own sample 0 (the slave starts a few s
    # before the master: it waits for no other node); the first minute starts
    # from zero and the last takes the final diagnostics, so the rows add up.
    plant_t0 = {p: estimate_t0(diag, p) for p in PLANTS}
    rows = []
    for m in range(n_min):
        a, b = t0 + 60 * m, min(t0 + 60 * (m + 1), t_end)
        if m == 0:
            a = -math.inf
        if m == n_min - 1:
            b = math.inf
        row = {'minute': m + 1, 't_start_s': 60 * m, 't_end_s': min(60 * (m + 1), t_end - t0)}
        samples_sum = missed_sum = 0.0
        for plant in PLANTS:
            key = plant.split('/')[1]
            s = series.get(plant)
            if s is None:
                continue
            pt0 = plant_t0[plant] if plant_t0[plant] is not None else t0
            pa = -math.inf if m == 0 else pt0 + 60 * m
            pb = math.inf if m == n_min - 1 else pt0 + 60 * (m + 1)
            d = {k: s.at(pb, k) - s.at(pa, k) for k in
                 ('samples', 'missed_samples', 'late_ticks', 'skipped_ticks', 'latency_resyncs')}
            row[f'{key}_samples'] = int(d['samples'])
            row[f'{key}_missed'] = int(d['missed_samples'])
            row[f'{key}_missed_pct'] = 100.0 * d['missed_samples'] / d['samples'] \
                if d['samples'] else None
            row[f'{key}_late_ticks'] = int(d['late_ticks'])
            row[f'{key}_skipped_ticks'] = int(d['skipped_ticks'])
            row[f'{key}_latency_resyncs'] = int(d['latency_resyncs'])
            for q in ('p50', 'p99', 'max'):
                v = s.at(pb, f'latency_{q}_us', None)
                row[f'{key}_latency_{q}_ms'] = None if v is None else v / 1000.0
            samples_sum += d['samples']
            missed_sum += d['missed_samples']
        row['samples'] = int(samples_sum)
        row['missed'] = int(missed_sum)
        row['missed_pct'] = 100.0 * missed_sum / samples_sum if samples_sum else None
        faults = {}
        for name, s in series.items():
            for key in s.keys():
                if is_fault_key(key) or is_cause_key(key):
                    delta = s.at(b, key) - s.at(a, key)
                    if delta:
                        faults[f'{name} {key}'] = int(delta)
        row['fault_counters'] = faults
        for key in FAULT_KEYS:
            row[f'{key}_all'] = int(sum(s.at(b, key) - s.at(a, key) for s in series.values()))
        row['error_reports'] = int(sum(
            1 for s in series.values() for t, lv in zip(s.t, s.levels) if a < t <= b and lv >= 2))
        row['faults_seen'] = sorted({
            f'{name} {f}' for name, s in series.items() for t, vals in zip(s.t, s.values)
            if a < t <= b for f in str(vals.get('faults', '')).split(',') if f})
        ma, mb = a, min(t0 + 60 * (m + 1), mem_end + 0.5)
        inside = [x for x in samples if ma <= x['t'] < mb and x['nodes']]
        row['memory_samples'] = len(inside)
        labels = sorted({k for x in inside for k in x['nodes']})
        row['rss_mb'] = {k: sum(x['nodes'][k]['rss'] for x in inside if k in x['nodes'])
                         / sum(1 for x in inside if k in x['nodes']) for k in labels}
        row['rss_total_mb'] = (sum(sum(n['rss'] for n in x['nodes'].values()) for x in inside)
                               / len(inside)) if inside else None
        pss = [sum(n['pss'] for n in x['nodes'].values()) for x in inside
               if all(n['pss'] is not None for n in x['nodes'].values())]
        row['pss_total_mb'] = sum(pss) / len(pss) if pss else None
        row['load1'] = inside[-1]['load1'] if inside else None
        others = [x['other_node_procs'] for x in inside if x.get('other_node_procs') is not None]
        row['other_node_procs'] = sum(others) / len(others) if others else None
        # CPU of the graph and of the machine over the minute (first to last sample in it).
        cpu = busy = None
        before = [x for x in samples if x['t'] < ma and x['nodes']]
        lo = before[-1] if before else (inside[0] if inside else None)
        hi = inside[-1] if inside else None
        if lo is not None and hi is not None and hi['t'] > lo['t']:
            used = sum(n['cpu_s'] - lo['nodes'][k]['cpu_s'] for k, n in hi['nodes'].items()
                       if k in lo['nodes'] and lo['nodes'][k]['pid'] == n['pid'])
            cpu = 100.0 * used / (hi['t'] - lo['t'])
            ticks = max(1, hi['ticks'] - lo['ticks'])
            busy = 100.0 * os.cpu_count() * (hi['busy'] - lo['busy']) / ticks
        row['graph_cpu_pct'] = cpu
        row['machine_busy_pct'] = busy
        rows.append(row)
    return rows, series


def final_counters(series):
    """Return {node: {key: final value}} of the sample and fault counters."""
    out = {}
    for name, s in sorted(series.items()):
        vals = {}
        for key in sorted(s.keys()):
            if key in ('samples', 'missed_samples', 'late_ticks', 'skipped_ticks',
                       'latency_resyncs', 'latency_p50_us', 'latency_p99_us',
                       'latency_max_us', 'stalled_waits') or is_fault_key(key):
                v = s.last(key)
                if v is not None:
                    vals[key] = v
        vals['error_status_messages'] = sum(1 for lv in s.levels if lv >= 2)
        vals['warn_status_messages'] = sum(1 for lv in s.levels if lv == 1)
        vals['rejection_causes'] = {k[len('rejected: '):]: s.last(k) for k in sorted(s.keys())
                                    if is_cause_key(k) and s.last(k)}
        vals['faults_seen'] = sorted({f for v in s.values
                                      for f in str(v.get('faults', '')).split(',') if f})
        out[name] = vals
    return out


def analyse(samples, diag, t0, warmup):
    """Return the report dict (rows, fits, verdicts) of a run."""
    t_end = max([r[0] for r in diag if r[1] in PLANTS] or [samples[-1]['t'] if samples else t0])
    # Memory counts up to the first plant's end: the processes shut down after it.
    ends = [max(r[0] for r in diag if r[1] == p) for p in PLANTS if any(r[1] == p for r in diag)]
    mem_end = min(ends) - 1.0 if ends else t_end
    rows, series = minute_rows(samples, diag, t0, t_end, mem_end)
    fits = memory_fits(samples, t0, warmup, mem_end)
    tot = {'samples': sum(r['samples'] for r in rows), 'missed': sum(r['missed'] for r in rows)}
    overall = {}
    for plant in PLANTS:
        s = series.get(plant)
        if s is not None:
            n = s.last('samples', 0.0)
            overall[plant] = {
                'samples': int(n), 'missed_samples': int(s.last('missed_samples', 0.0)),
                'missed_pct': 100.0 * s.last('missed_samples', 0.0) / n if n else None,
                'late_ticks': int(s.last('late_ticks', 0.0)),
                'skipped_ticks': int(s.last('skipped_ticks', 0.0)),
                'latency_resyncs': int(s.last('latency_resyncs', 0.0)),
                'late_tick_pct': 100.0 * s.last('late_ticks', 0.0) / n if n else None}
    overall['both'] = {'samples': tot['samples'], 'missed_samples': tot['missed'],
                       'missed_pct': 100.0 * tot['missed'] / tot['samples']
                       if tot['samples'] else None}
    pts = [(r['minute'], r['missed_pct']) for r in rows if r['minute'] > 1
           and r['missed_pct'] is not None and r['t_end_s'] - r['t_start_s'] > 30]
    trend = linear_trend([p[0] for p in pts], [p[1] for p in pts])
    if trend is not None:
        trend['upward'] = bool(trend['slope'] > 0 and trend['p'] < P_TREND)
        half = len(pts) // 2
        if half:
            trend['first_half_mean_pct'] = sum(p[1] for p in pts[:half]) / half
            trend['second_half_mean_pct'] = sum(p[1] for p in pts[half:]) / (len(pts) - half)
    return {'t0': t0, 't_end': t_end, 'mem_end': mem_end, 'run_s': t_end - t0, 'rows': rows,
            'memory': fits,
            'missed_overall': overall, 'missed_trend': trend,
            'counters': final_counters(series)}


# --------------------------------------------------------------------------
# output
def _f(v, fmt='.2f', none='-'):
    return none if v is None else format(v, fmt)


def _short(label):
    """'/master/plant_sim' -> 'master plant_sim'; a container's ' + '-joined nodes each."""
    return ' + '.join(part.strip('/').replace('/', ' ') for part in label.split(' + '))


def figure(report, samples, path):
    """Write RSS vs time per node and in total, and missed-sample % per minute."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t0, warm = report['t0'], report['warmup_s']
    samples = [s for s in samples if t0 <= s['t'] <= report['mem_end'] + 0.5]
    labels = sorted({k for s in samples for k in s['nodes']})
    fig, axes = plt.subplots(3, 1, figsize=(9, 10), sharex=True)
    ax = axes[0]
    for label in labels:
        pts = [((s['t'] - t0) / 60, s['nodes'][label]['rss']) for s in samples
               if label in s['nodes']]
        ref = next((p[1] for p in pts if p[0] >= warm / 60), pts[0][1])
        ax.plot([p[0] for p in pts], [p[1] - ref for p in pts], lw=1.2,
                label=f'{_short(label)} ({pts[-1][1]:.0f} MB)')
    ax.axvline(warm / 60, color='grey', lw=0.8, ls=':')
    ax.axhline(0.0, color='grey', lw=0.5)
    ax.set_ylabel(f'RSS per node - RSS at {warm:g} s (MB)')
    ax.legend(fontsize=7, ncol=3, loc='lower right', title='node (RSS at the end)',
              title_fontsize=7)
    ax = axes[1]
    full = [s for s in samples if len(s['nodes']) == len(labels)]
    x = [(s['t'] - t0) / 60 for s in full]
    ax.plot(x, [sum(n['rss'] for n in s['nodes'].values()) for s in full], label='RSS', lw=1.5)
    for kind in ('pss', 'uss'):
        if all(n[kind] is not None for s in full for n in s['nodes'].values()):
            ax.plot(x, [sum(n[kind] for n in s['nodes'].values()) for s in full],
                    label=kind.upper(), lw=1.5)
    for kind, style in (('rss', 'C0--'), ('pss', 'C1--'), ('uss', 'C2--')):
        fit = report['memory'].get('total', {}).get(kind)
        if fit:
            xs = [warm / 60, warm / 60 + fit['span_min']]
            ax.plot(xs, [fit['intercept'] + fit['slope'] * v for v in xs], style, lw=1,
                    label=f'{kind.upper()} fit {fit["slope"]:+.3f} MB/min')
    ax.axvline(warm / 60, color='grey', lw=0.8, ls=':')
    ax.set_ylabel('all nodes (MB)')
    ax.legend(fontsize=8, loc='lower right')
    ax = axes[2]
    rows = report['rows']
    mid = [(r['t_start_s'] + r['t_end_s']) / 120 for r in rows]
    for key, lab in (('master_missed_pct', 'master plant'), ('slave_missed_pct', 'slave plant'),
                     ('missed_pct', 'both')):
        ax.plot(mid, [r.get(key) if r.get(key) is not None else float('nan') for r in rows],
                'o-', label=lab, ms=4, lw=1.8 if key == 'missed_pct' else 1)
    ax.set_ylabel('missed samples per minute (%)')
    ax.set_xlabel('time since sample 0 (min)')
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    fig.suptitle(f'Realtime soak of the pair (E7, {report["config"]["modes"]} modes, 500 Hz, '
                 f'{report["run_s"] / 60:.1f} min, {os.cpu_count()} shared cores)', fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def verdict_lines(report):
    """Return the verdict sentences (memory and missed samples)."""
    out = []
    mem = report['memory']
    tot = mem.get('total', {}).get('rss')
    if tot:
        pss, uss = mem['total'].get('pss'), mem['total'].get('uss')
        word = 'grows' if tot['grows'] else 'flat'
        out.append(
            f'- Memory, all nodes: **{word}**. RSS {tot["first_mb"]:.1f} -> '
            f'{tot["last_mb"]:.1f} MB '
            f'over {tot["span_min"]:.1f} min after the warm-up ({tot["measured_growth_mb"]:+.1f} '
            f'MB measured), fit {tot["slope"]:+.3f} MB/min (p {tot["p"]:.2g})'
            + (f'; PSS fit {pss["slope"]:+.3f} MB/min ({pss["measured_growth_mb"]:+.1f} MB)'
               if pss else '')
            + (f'; USS fit {uss["slope"]:+.3f} MB/min ({uss["measured_growth_mb"]:+.1f} MB)'
               if uss else '') + '.')
        growing = [k for k, v in mem.items() if k != 'total' and v.get('rss', {}).get('grows')]
        out.append(f'- Processes whose RSS grows (fit > {FLAT_MB_PER_MIN:g} MB/min with p < '
                   f'{P_TREND:g}, over the span and over its second half): '
                   + (', '.join(f'{_short(k)} {mem[k]["rss"]["slope"]:+.3f} MB/min'
                                for k in growing) or 'none') + '.')
        restarted = [k for k, v in mem.items() if k != 'total' and len(v.get('pids', [])) > 1]
        if restarted:
            out.append(f'- Restarted during the run (more than one pid): {", ".join(restarted)}.')
    else:
        out.append('- Memory: not enough samples after the warm-up for a fit.')
    both = report['missed_overall'].get('both', {})
    tr = report['missed_trend']
    if both.get('missed_pct') is not None:
        per = ', '.join(f'{p.split("/")[1]} {report["missed_overall"][p]["missed_pct"]:.2f} %'
                        for p in PLANTS if report['missed_overall'].get(p, {}).get('missed_pct')
                        is not None)
        rate = []
        for plant in PLANTS:
            o = report['missed_overall'].get(plant, {})
            if o.get('samples') is not None and o.get('skipped_ticks') is not None:
                periods = o['samples'] + o['skipped_ticks']
                rate.append(f'{plant.split("/")[1]} {o["samples"]} of {periods} sample '
                            f'periods ({100 * o["samples"] / max(1, periods):.1f} %)')
        if rate:
            out.append('- Loop rate: the plants published a sensor sample in '
                       + ', '.join(rate) + '; in the others they stepped on through a '
                       'late tick and the controllers never saw that sample.')
        s = (f'- Missed samples, whole run: **{both["missed_pct"]:.2f} %** of '
             f'{both["samples"]} plant samples ({per}).')
        if tr:
            word = '**upward**' if tr['upward'] else 'no upward trend'
            s += (f' Trend after the first minute: {word}'
                  f' (fit {tr["slope"]:+.4f} %-points per minute, p {tr["p"]:.2g}, '
                  f'{tr["n"]} minutes')
            if 'first_half_mean_pct' in tr:
                s += (f'; first half {tr["first_half_mean_pct"]:.2f} %, second half '
                      f'{tr["second_half_mean_pct"]:.2f} %')
            s += ').'
        pts = [(r['load1'], r['missed_pct']) for r in report['rows']
               if r['load1'] is not None and r['missed_pct'] is not None]
        vs = linear_trend([q[0] for q in pts], [q[1] for q in pts])
        if vs is not None:
            s += (f' Per minute it follows the machine load instead: missed % on the 1-min load '
                  f'average, r = {vs["r"]:.2f} (p {vs["p"]:.2g}, {vs["slope"]:+.2f} %-points '
                  'per unit of load).' if vs['p'] < 0.05 else
                  f' Missed % against the 1-min load average: r = {vs["r"]:.2f} '
                  f'(p {vs["p"]:.2g}).')
        out.append(s)
    counters = report['counters']
    seen = sorted({k for vals in counters.values() for k in vals if is_fault_key(k)})
    for key in seen:
        per = {_short(n): int(v[key]) for n, v in counters.items() if v.get(key)}
        out.append(f'- {key} (all nodes): **{sum(per.values())}**'
                   + (' (' + ', '.join(f'{n} {v}' for n, v in per.items()) + ')' if per else '')
                   + '.')
    errors = {_short(n): v['error_status_messages'] for n, v in counters.items()
              if v['error_status_messages']}
    faults = {_short(n): v['faults_seen'] for n, v in counters.items() if v['faults_seen']}
    raised = '; '.join(f'{n}: {", ".join(v)}' for n, v in faults.items())
    out.append('- ERROR reports on /diagnostics: '
               + (', '.join(f'{n} {v}' for n, v in errors.items()) if errors else 'none')
               + (f'; faults raised: {raised}' if faults else '') + '.')
    return out


def _count_word(n):
    words = 'zero one two three four five six seven eight nine ten eleven twelve'.split()
    return words[n] if n < len(words) else str(n)


def markdown(report, fig_rel):
    """Return docs/soak.md."""
    c, m = report['config'], report['machine']
    lines = [
        '# Realtime soak of the teleoperation pair',
        '',
        f'Generated by `{command_line(c)}` on {c["date"]} '
        f'(commit {c["commit"]}{", from source" if c["from_source"] else ", installed package"}).',
        f'The pair (E7, {c["modes"]} modes, `scripts/teleop_pair.sh --clock realtime'
        f'{" --composition " + c["composition"] if c.get("composition") else ""}`, '
        f'{_count_word(len(report["memory"]) - 1)} processes, the bag recorder included; '
        f'{c.get("load", 0)} busy loop(s) started by the bench) ran '
        f'{report["run_s"]:.0f} s of wall time at 500 Hz'
        + (' (interrupted)' if report['interrupted'] else '')
        + f'; the script exited with status {report["rc"]}.',
        f'Machine: {m["cpus"]} cores, shared with other work; load average (1/5/15 min) '
        f'{" / ".join(f"{v:.2f}" for v in m["load_start"])} at the start, '
        f'{" / ".join(f"{v:.2f}" for v in m["load_end"])} at the end; the machine was busy '
        f'{_f(m.get("busy_pct_mean"), ".0f")} % on average during the run (200 % = both '
        f'cores), the graph itself {_f(m.get("graph_cpu_pct_mean"), ".0f")} %.',
        '',
        "Memory: every node process (the script's descendants started with `--ros-args`) "
        f'every {c["interval_s"]:g} s, VmRSS from /proc/PID/status, PSS (it splits the '
        'shared libraries between the processes, so '
        'the PSS total is what the graph really occupies, but it also moves when other '
        'processes on the machine map the same files) and USS (private pages, where a leak '
        'shows) from /proc/PID/smaps_rollup. Growth: linear fit of the '
        f'samples after the first {c["warmup_s"]:g} s (scipy.stats.linregress); "grows" means '
        f'a slope above {FLAT_MB_PER_MIN:g} MB/min per node ({FLAT_MB_PER_MIN * 60:g} MB/h; for '
        f'all nodes together that times the node count) with p < {P_TREND:g}, over the span '
        'and over its second half (a buffer filled once stops; a leak does not). Missed '
        "samples: the plants' /diagnostics counters from the bag, differenced per minute "
        '(a missed sample is a tick with no fresh valve_command since the previous one); '
        "latency percentiles are as the plant reports them at the minute's end (its "
        "window is the last 65536 samples, ~131 s). Graph CPU: the nodes' CPU time over "
        'the minute (200 % = both cores); machine busy: /proc/stat, the same scale; other '
        "node processes: this package's nodes running outside the soak (other graphs on "
        'the machine).',
        '',
        '## Verdict',
        '',
        *verdict_lines(report),
        '',
        f'![RSS per node and in total, missed samples per minute]({fig_rel})',
        '',
        '## Per minute',
        '',
        '| min | plant samples | missed % master | missed % slave | missed % both | '
        'late ticks (master / slave) | skipped ticks (master / slave) | latency p99 ms '
        '(master / slave) | latency max ms (master / slave) | '
        'rejected (all nodes) | watchdog trips (all nodes) | ERROR reports | '
        'RSS total MB | PSS total MB | graph CPU % | machine busy % | load 1 min | '
        'other node processes |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for r in report['rows']:
        lines.append(
            f'| {r["minute"]} | {r["samples"]} | {_f(r.get("master_missed_pct"))} | '
            f'{_f(r.get("slave_missed_pct"))} | {_f(r["missed_pct"])} | '
            f'{r.get("master_late_ticks", "-")} / {r.get("slave_late_ticks", "-")} | '
            f'{r.get("master_skipped_ticks", "-")} / {r.get("slave_skipped_ticks", "-")} | '
            f'{_f(r.get("master_latency_p99_ms"), ".1f")} / '
            f'{_f(r.get("slave_latency_p99_ms"), ".1f")} | '
            f'{_f(r.get("master_latency_max_ms"), ".1f")} / '
            f'{_f(r.get("slave_latency_max_ms"), ".1f")} | '
            f'{r["rejected_all"]} | {r["watchdog_trips_all"]} | {r["error_reports"]} | '
            f'{_f(r["rss_total_mb"], ".1f")} | {_f(r["pss_total_mb"], ".1f")} | '
            f'{_f(r["graph_cpu_pct"], ".0f")} | {_f(r["machine_busy_pct"], ".0f")} | '
            f'{_f(r["load1"])} | {_f(r.get("other_node_procs"), ".0f")} |')
    last = report['rows'][-1] if report['rows'] else None
    if last and last['t_end_s'] - last['t_start_s'] < 59:
        lines.append('')
        lines.append(f'The last row covers {last["t_end_s"] - last["t_start_s"]:.0f} s.')
    labels = sorted(k for k in report['memory'] if k != 'total')
    lines += ['', '## Memory per node', '',
              '| node | RSS after warm-up MB | RSS end MB | RSS growth MB | RSS fit MB/min | p | '
              'RSS fit, second half MB/min | PSS end MB | PSS fit MB/min | USS fit MB/min | '
              'verdict |',
              '|---|---|---|---|---|---|---|---|---|---|---|']
    for label in labels + ['total']:
        e = report['memory'][label]
        r, p, u = e.get('rss'), e.get('pss'), e.get('uss')
        if not r:
            continue
        lines.append(
            f'| {_short(label) if label != "total" else "**all nodes**"} | {r["first_mb"]:.1f} | '
            f'{r["last_mb"]:.1f} | {r["measured_growth_mb"]:+.1f} | {r["slope"]:+.3f} | '
            f'{r["p"]:.2g} | {_f(r.get("second_half") and r["second_half"]["slope"], "+.3f")} | '
            f'{_f(p and p["last_mb"], ".1f")} | '
            f'{_f(p and p["slope"], "+.3f")} | {_f(u and u["slope"], "+.3f")} | '
            f'{"grows" if r["grows"] else "flat"} |')
    lines += ['', '## RSS per node and minute (MB, mean of the samples in the minute)', '',
              '| min | ' + ' | '.join(_short(k) for k in labels) + ' |',
              '|---|' + '---|' * len(labels)]
    for r in report['rows']:
        lines.append(f'| {r["minute"]} | '
                     + ' | '.join(_f(r['rss_mb'].get(k), '.1f') for k in labels) + ' |')
    counters = report['counters']
    plant_keys = ('samples', 'missed_samples', 'late_ticks', 'skipped_ticks',
                  'latency_resyncs', 'latency_p50_us', 'latency_p99_us', 'latency_max_us')
    lines += ['', '## Counters at the end (from /diagnostics)', '',
              '| plant | ' + ' | '.join(plant_keys) + ' |', '|---|' + '---|' * len(plant_keys)]
    for plant in PLANTS:
        if plant in counters:
            lines.append(f'| {plant} | ' + ' | '.join(
                _f(counters[plant].get(k), 'g') for k in plant_keys) + ' |')
    fault_keys = sorted({k for v in counters.values() for k in v
                         if is_fault_key(k)})
    node_keys = ['samples', *fault_keys, 'warn_status_messages', 'error_status_messages']
    lines += ['', '| node | ' + ' | '.join(node_keys) + ' | faults raised |',
              '|---|' + '---|' * (len(node_keys) + 1)]
    for node, vals in counters.items():
        lines.append(f'| {node} | ' + ' | '.join(_f(vals.get(k), 'g') for k in node_keys)
                     + f' | {", ".join(vals["faults_seen"]) or "-"} |')
    lines += ['', 'warn / error_status_messages: /diagnostics messages of the node at level '
              'WARN (1: messages rejected since the previous report) / ERROR (2: a fault '
              'active); a node reports every second and at once when a fault is raised or '
              'cleared.']
    causes = [(n, c, v) for n, vals in counters.items()
              for c, v in vals['rejection_causes'].items()]
    if causes:
        lines += ['', 'Rejections by cause:', '']
        lines += [f'- {n}: {c}: {v:g}' for n, c, v in causes]
    if report.get('summary_process'):
        sp = report['summary_process']
        lines += ['', f"The script's metrics summary after the run (`nodes.summary`, reads "
                  f'the whole bag of {report["bag_mb"]:.0f} MB) peaked at {sp["rss_max_mb"]:.0f} '
                  f'MB RSS and ran at least {sp["seen_s"]:.0f} s.']
    metrics = (report.get('script_stdout_tail') or '').split('run metrics', 1)
    if len(metrics) == 2:
        lines += ['', "The script's own metrics of the run (`nodes.summary`):", '', '```',
                  'run metrics' + metrics[1].rstrip(), '```']
    if report.get('notes'):
        lines += ['', '## Notes', ''] + [f'- {n}' for n in report['notes']]
    lines.append('')
    return '\n'.join(lines)


def command_line(c):
    """Return the bench's command line without the output and bag paths."""
    out = ['python bench/soak_pair.py']
    if c['duration_s'] != 600.0:
        out.append(f'--duration {c["duration_s"]:g}')
    if c['modes'] != 7:
        out.append(f'--modes {c["modes"]}')
    if c['interval_s'] != 10.0:
        out.append(f'--interval {c["interval_s"]:g}')
    if c['warmup_s'] != 60.0:
        out.append(f'--warmup {c["warmup_s"]:g}')
    if c.get('composition'):
        out.append(f'--composition {c["composition"]}')
    if c.get('load'):
        out.append(f'--load {c["load"]}')
    if c['from_source']:
        out.append('--from-source')
    return ' '.join(out)


def git_commit():
    """Return the short commit of the checkout (with -dirty)."""
    try:
        return subprocess.run(['git', 'describe', '--always', '--dirty'], cwd=REPO, text=True,
                              capture_output=True, timeout=10).stdout.strip() or '?'
    except (OSError, subprocess.SubprocessError):
        return '?'


def dir_mb(path):
    """Return the size of the files under path in MB."""
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                total += os.path.getsize(os.path.join(root, name))
            except OSError:
                pass
    return total / 1e6


def write_outputs(report, samples, args, log):
    """Write the figure, the JSON and the Markdown report; print the verdicts."""
    for path in (args.md, args.json, args.figure):
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    if samples and report['rows']:
        try:
            figure(report, samples, args.figure)
        except Exception as exc:  # noqa: B902 - the tables matter more than the figure
            report['notes'].append(f'figure failed: {type(exc).__name__}: {exc}')
    with open(args.json, 'w') as fh:
        json.dump(report, fh, indent=1, default=float)
        fh.write('\n')
    fig_rel = os.path.relpath(os.path.abspath(args.figure),
                              os.path.dirname(os.path.abspath(args.md)))
    with open(args.md, 'w') as fh:
        fh.write(markdown(report, fig_rel))
    for line in verdict_lines(report):
        log(line.replace('**', ''))
    log(f'[soak] wrote {args.md}, {args.json}, {args.figure}')


def main():
    """Run the soak (or --render a JSON again); write the report, the data and the figure."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--duration', type=float, default=600.0, help='wall s (default 600)')
    ap.add_argument('--modes', type=int, choices=(3, 7), default=7)
    ap.add_argument('--interval', type=float, default=10.0, help='memory sample period (s)')
    ap.add_argument('--warmup', type=float, default=60.0, help='s left out of the fits')
    ap.add_argument('--bag', help='keep the bag here (default: a temporary one, removed)')
    ap.add_argument('--md', default=os.path.join(REPO, 'docs', 'soak.md'))
    ap.add_argument('--json', default=os.path.join(REPO, 'docs', 'soak.json'))
    ap.add_argument('--figure', default=os.path.join(REPO, 'docs', 'figures', 'soak.png'))
    ap.add_argument('--composition', choices=('node', 'actuator', 'single', 'all'),
                    help="the scripts' --composition (default: the scripts' default)")
    ap.add_argument('--load', type=int, default=0,
                    help='busy loops started for the run (stated background load)')
    ap.add_argument('--domain-id', type=int, default=101,
                    help='ROS_DOMAIN_ID (default 101: the tests and other benches draw '
                    '1..100, and a 10-minute run must not meet another graph)')
    ap.add_argument('--from-source', action='store_true',
                    help='run this checkout instead of the installed executables')
    ap.add_argument('--render', metavar='JSON',
                    help='no run: write the report and the figure again from a soak JSON')
    ap.add_argument('--note', action='append', default=[],
                    help='add a line to the notes of the report (repeatable)')
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, _on_term)
    signal.signal(signal.SIGINT, signal.default_int_handler)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    if args.render:
        with open(args.render) as fh:
            report = json.load(fh)
        report['notes'] = report.get('notes', []) + [
            n for n in args.note if n not in report.get('notes', [])]
        samples = [{'t': report['t0'] + m['t_s'], 'load1': m['load1'], 'nodes': m['nodes']}
                   for m in report['memory_samples']]
        write_outputs(report, samples, args, log)
        return 0

    tmp = None
    if args.bag:
        bag = os.path.abspath(args.bag)
    else:
        tmp = tempfile.mkdtemp(prefix='soak_pair_')
        bag = os.path.join(tmp, 'bag')
    load_start = os.getloadavg()
    date = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    log(f'[soak] {date}, {os.cpu_count()} CPUs, load {load_start[0]:.2f} / '
        f'{load_start[1]:.2f} / {load_start[2]:.2f}, bag {bag}')
    samples, rc, interrupted, out, err, t0_log = run_soak(args, bag, log)
    load_end = os.getloadavg()
    notes = []
    try:
        log('[soak] reading /diagnostics from the bag')
        diag, problem = read_diagnostics(bag)
    except Exception as exc:  # noqa: B902 - report what there is
        diag, problem = [], f'no diagnostics: {type(exc).__name__}: {exc}'
    if problem:
        notes.append(f'bag: {problem}')
    t0_diag = estimate_t0(diag)
    t0 = t0_log if t0_log is not None else t0_diag
    if t0 is None:
        t0 = samples[0]['t'] if samples else time.time()
        notes.append('sample 0 of the master plant not found: t = 0 is the first memory sample')
    elif t0_log is not None and t0_diag is not None and abs(t0_log - t0_diag) > 1.0:
        notes.append(f'sample 0 from the log and from the diagnostics differ by '
                     f'{t0_log - t0_diag:+.2f} s')
    node_samples = [s for s in samples if s['nodes']]
    report = analyse(node_samples, diag, t0, args.warmup)
    busy = [r['machine_busy_pct'] for r in report['rows'] if r['machine_busy_pct'] is not None]
    cpu = [r['graph_cpu_pct'] for r in report['rows'] if r['graph_cpu_pct'] is not None]
    report.update(
        config={'argv': sys.argv[1:], 'date': date, 'commit': git_commit(),
                'duration_s': args.duration, 'modes': args.modes, 'interval_s': args.interval,
                'warmup_s': args.warmup, 'from_source': args.from_source,
                'domain_id': args.domain_id, 'composition': args.composition,
                'load': args.load,
                'flat_mb_per_min': FLAT_MB_PER_MIN, 'p_trend': P_TREND},
        machine={'cpus': os.cpu_count(), 'load_start': list(load_start),
                 'load_end': list(load_end),
                 'busy_pct_mean': sum(busy) / len(busy) if busy else None,
                 'graph_cpu_pct_mean': sum(cpu) / len(cpu) if cpu else None},
        rc=rc, interrupted=interrupted, warmup_s=args.warmup, bag_mb=dir_mb(bag),
        script_stdout_tail=(out or '')[-3000:], script_stderr_tail=(err or '')[-3000:],
        notes=notes)
    summ = [s['others']['summary'] for s in samples if 'summary' in s['others']]
    if summ:
        seen = [s['t'] for s in samples if 'summary' in s['others']]
        report['summary_process'] = {'rss_max_mb': max(x['rss'] for x in summ),
                                     'seen_s': seen[-1] - seen[0] + args.interval}
    if rc not in (0, None) and not interrupted:
        tail = ' '.join((err or '').split())[-400:]
        notes.append(f'teleop_pair.sh exited with status {rc}: {tail}')
    report['memory_samples'] = [
        {'t_s': round(s['t'] - t0, 2), 'load1': s['load1'],
         'other_node_procs': s.get('other_node_procs'),
         'nodes': {k: {kk: n[kk] for kk in ('pid', 'rss', 'pss', 'uss', 'cpu_s')}
                   for k, n in s['nodes'].items()}} for s in node_samples]
    notes.extend(args.note)
    write_outputs(report, node_samples, args, log)
    if tmp is not None:
        if rc == 0 and not interrupted:
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            log(f'[soak] kept the bag and its logs: {bag}')
    return 130 if interrupted else (0 if rc == 0 else 1)


if __name__ == '__main__':
    sys.exit(main())
