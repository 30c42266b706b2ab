"""
The ROS graph in every composition, side by side: lockstep speed, realtime deadline.

Usage: python bench/bench_graph.py [--compositions node,actuator,single]
           [--repeats N] [--lockstep-loop S] [--lockstep-pair S] [--realtime-loop S]
           [--realtime-pair S] [--load N] [--rt-priority P] [--only lockstep|realtime]
           [--from-source] [--json FILE]

Runs the scripts (scripts/position_loop.sh E1 MBC7, scripts/teleop_pair.sh E7 7
modes; the bag recorder included, own ROS_DOMAIN_ID) in each composition, the
compositions alternated within each repeat so that a change of machine load hits
them alike, and reports per configuration:

* lockstep: the real-time factor (the clock owner's simulated time over the wall time
  from sample 0 to the last sample: its log line), and the CPU seconds per simulated
  second of all its processes (each process reports the CPU it spent spinning:
  PNEUMATIC_NODE_CPU=1);
* realtime: the plants' sensor-to-valve latency p50 / p99 / max and the shares of
  late ticks and missed samples (their last /diagnostics in the bag);
* memory: RSS and PSS of every process of the run (the largest of 1 s samples of
  /proc/PID/smaps_rollup), and their sum.

``--load N`` starts N busy loops (unpinned, normal priority: pure-Python spin) for the
whole bench, so figures from different days compare; the machine's load average is
printed with the results.  Medians over the repeats.
"""

import argparse
import glob
import json
import multiprocessing
import os
import re
import statistics
import sys
import tempfile
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from pneumatic_pwm_ctrl.bag import reader  # noqa: E402
from pneumatic_pwm_ctrl.launcher.harness import _cmdline, GraphRun  # noqa: E402

RTF = re.compile(r'real-time factor ([0-9.]+)')
CPU = re.compile(r'^\S+: spin cpu ([0-9.]+) s', re.M)


def busy():
    """Spin forever (a background load process)."""
    x = 0
    while True:
        x += 1


def _memory(pid):
    """Return (rss MB, pss MB) of a process, or None."""
    try:
        with open(f'/proc/{pid}/smaps_rollup') as f:
            text = f.read()
    except OSError:
        return None
    kb = {m.group(1): int(m.group(2)) for m in re.finditer(r'^(\w+):\s+(\d+) kB', text, re.M)}
    return kb.get('Rss', 0) / 1024.0, kb.get('Pss', 0) / 1024.0


def _label(pid):
    argv = _cmdline(pid)
    if not argv:
        return str(pid)
    if any('node_container' in a or a.endswith('nodes.container') for a in argv):
        fqns = [a for a in argv if a.startswith('/') and a.count('/') >= 1 and
                not a.startswith(('/usr', '/work', '/tmp', '/root', '/opt'))]
        return 'container ' + ' '.join(fqns)
    for a in argv:
        base = os.path.basename(a)
        if base in ('plant_sim', 'position_controller', 'force_controller', 'pwm_scheduler',
                    'reference_generator', 'teleop_coordinator', 'operator_sim',
                    'bag_recorder'):
            ns = next((x.split(':=')[1] for x in argv if x.startswith('__ns:=')), '/')
            return f'{ns.rstrip("/")}/{base}'
        if a.startswith('pneumatic_pwm_ctrl.nodes.'):
            ns = next((x.split(':=')[1] for x in argv if x.startswith('__ns:=')), '/')
            return f'{ns.rstrip("/")}/{a.rsplit(".", 1)[1]}'
    return None


class MemorySampler(threading.Thread):
    """Sample the RSS/PSS of a run's node processes every second."""

    def __init__(self, run):
        super().__init__(daemon=True)
        self.run_ = run
        self.peak = {}
        self.stop = threading.Event()

    def run(self):
        """Sample until stopped."""
        while not self.stop.wait(1.0):
            for pid in self.run_.pids():
                label = _label(pid)
                mem = _memory(pid) if label else None
                if mem is None:
                    continue
                old = self.peak.get(label, (0.0, 0.0))
                self.peak[label] = (max(old[0], mem[0]), max(old[1], mem[1]))


def one_run(kind, clock, composition, seconds, opts):
    """Run one graph; return its figures."""
    bag = os.path.join(tempfile.mkdtemp(prefix='bench_graph_'), 'bag')
    script = 'teleop_pair.sh' if kind == 'pair' else 'position_loop.sh'
    args = ['--clock', clock, '--duration', str(seconds), '--bag', bag,
            '--composition', composition]
    if kind == 'loop':
        args += ['--scenario', 'E1', '--controller', 'MBC7']
    if opts.rt_priority:
        args += ['--rt-priority', str(opts.rt_priority)]
    if opts.gc:
        args += ['--gc', opts.gc]
    os.environ['PNEUMATIC_NODE_CPU'] = '1'
    try:
        with GraphRun(REPO, script, args, from_source=opts.from_source) as run:
            sampler = MemorySampler(run)
            sampler.start()
            rc = run.wait(timeout=120 + 20 * seconds)
            sampler.stop.set()
    finally:
        os.environ.pop('PNEUMATIC_NODE_CPU', None)
    if rc != 0:
        raise SystemExit(f'{script} {composition} failed ({rc}):\n{run.stderr[-2000:]}')
    logs = glob.glob(os.path.join(bag + '.logs', '*.log'))
    out = {'rss_mb': {k: round(v[0], 1) for k, v in sampler.peak.items()},
           'pss_mb': {k: round(v[1], 1) for k, v in sampler.peak.items()}}
    out['rss_total_mb'] = round(sum(out['rss_mb'].values()), 1)
    out['pss_total_mb'] = round(sum(out['pss_mb'].values()), 1)
    cpu = 0.0
    rtf = None
    for log in logs:
        with open(log) as fh:
            text = fh.read()
        cpu += sum(float(c) for c in CPU.findall(text))
        m = RTF.search(text)
        if m and ('clock_owner' not in text or rtf is None):
            rtf = float(m.group(1)) if rtf is None else min(rtf, float(m.group(1)))
    out['cpu_s_per_sim_s'] = round(cpu / seconds, 3)
    if clock == 'lockstep':
        out['rtf'] = rtf
    else:
        out.update(_realtime_figures(bag))
    return out


def _realtime_figures(bag_dir):
    """Return the plants' latency and shares from their last /diagnostics in the bag."""
    bag = reader.read_bag(bag_dir, topics={'/diagnostics'})
    last = {}
    for msg in bag.topics['/diagnostics'].messages:
        for st in msg.status:
            if st.name.endswith('/plant_sim'):
                last[st.name] = {kv.key: kv.value for kv in st.values}
    out = {}
    samples = sum(int(d['samples']) for d in last.values())
    for key in ('late_ticks', 'missed_samples'):
        out[f'{key}_share'] = sum(int(d[key]) for d in last.values()) / max(1, samples)
    # Sample periods the plants stepped through on a late tick, publishing no sample of
    # them (the controllers never saw those samples): a share of all sample periods.
    skipped = sum(int(d['skipped_ticks']) for d in last.values())
    out['skipped_ticks_share'] = skipped / max(1, samples + skipped)
    for key in ('latency_p50_us', 'latency_p99_us', 'latency_max_us'):
        vals = [float(d[key]) for d in last.values() if key in d]
        out[key] = max(vals) if vals else None
    return out


def _median(runs, key):
    vals = [r[key] for r in runs if r.get(key) is not None]
    return statistics.median(vals) if vals else None


def main():
    """Run the configurations, print a table and one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--compositions', default='node,actuator,single')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--lockstep-loop', type=float, default=10.0)
    ap.add_argument('--lockstep-pair', type=float, default=20.0)
    ap.add_argument('--realtime-loop', type=float, default=30.0)
    ap.add_argument('--realtime-pair', type=float, default=30.0)
    ap.add_argument('--load', type=int, default=0, help='busy loops started for the bench')
    ap.add_argument('--rt-priority', type=int, help='SCHED_FIFO priority of the loop')
    ap.add_argument('--gc', choices=('default', 'freeze', 'off'),
                    help="the loop processes' garbage collector (default: the scripts')")
    ap.add_argument('--only', choices=('lockstep', 'realtime'))
    ap.add_argument('--from-source', action='store_true')
    ap.add_argument('--json', help='also write the results to this file')
    ap.add_argument('--md', help='also write the results as a markdown table to this file')
    opts = ap.parse_args()
    loads = [multiprocessing.Process(target=busy, daemon=True) for _ in range(opts.load)]
    for p in loads:
        p.start()
    configs = []
    if opts.only != 'realtime':
        configs += [('loop', 'lockstep', opts.lockstep_loop), ('pair', 'lockstep',
                                                               opts.lockstep_pair)]
    if opts.only != 'lockstep':
        configs += [('loop', 'realtime', opts.realtime_loop), ('pair', 'realtime',
                                                               opts.realtime_pair)]
    comps = opts.compositions.split(',')
    results = {(k, c, comp): [] for k, c, _ in configs for comp in comps}
    load0 = os.getloadavg()
    try:
        for i in range(opts.repeats):
            for kind, clock, seconds in configs:
                for comp in comps:
                    r = one_run(kind, clock, comp, seconds, opts)
                    results[(kind, clock, comp)].append(r)
                    print(f'[{i + 1}/{opts.repeats}] {kind} {clock} {comp}: '
                          f'{json.dumps({k: v for k, v in r.items() if "_mb" not in k})} '
                          f'rss {r["rss_total_mb"]} MB', file=sys.stderr, flush=True)
    finally:
        for p in loads:
            p.terminate()
    load1 = os.getloadavg()
    summary = {'cpus': os.cpu_count(), 'background_busy_loops': opts.load,
               'load_average_start': [round(x, 2) for x in load0],
               'load_average_end': [round(x, 2) for x in load1], 'repeats': opts.repeats,
               'rt_priority': opts.rt_priority, 'gc': opts.gc or 'freeze',
               'configs': []}
    keys = ('rtf', 'cpu_s_per_sim_s', 'latency_p50_us', 'latency_p99_us', 'latency_max_us',
            'late_ticks_share', 'skipped_ticks_share', 'missed_samples_share', 'rss_total_mb',
            'pss_total_mb')
    print(f'\n{"config":38s} ' + ' '.join(f'{k[:14]:>14s}' for k in keys))
    for (kind, clock, comp), runs in results.items():
        row = {k: _median(runs, k) for k in keys}
        row.update(kind=kind, clock=clock, composition=comp,
                   rss_mb_per_process=runs[-1]['rss_mb'])
        summary['configs'].append(row)
        cells = ' '.join(f'{row[k]:14.4g}' if isinstance(row[k], (int, float)) else
                         f'{"-":>14s}' for k in keys)
        print(f'{kind + " " + clock + " " + comp:38s} {cells}')
    print(json.dumps(summary))
    if opts.json:
        with open(opts.json, 'w') as f:
            json.dump(summary, f, indent=1)
    if opts.md:
        with open(opts.md, 'w') as f:
            f.write(markdown(summary, ' '.join(sys.argv[1:])))


def _cell(value, scale=1.0, fmt='.2f'):
    return '-' if value is None else f'{value * scale:{fmt}}'


def markdown(summary, args):
    """Return the bench's summary as a markdown section (tables per clock)."""
    head = (f'Generated by `python bench/bench_graph.py {args}` on '
            f'{time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}: {summary["cpus"]} cores, '
            f'{summary["background_busy_loops"]} busy loop(s) started by the bench, load '
            f'average (1/5/15 min) {" / ".join(map(str, summary["load_average_start"]))} at '
            f'the start, {" / ".join(map(str, summary["load_average_end"]))} at the end; '
            f'SCHED_FIFO priority {summary["rt_priority"] or "none"}; garbage collector '
            f'{summary.get("gc", "freeze")}; medians over '
            f'{summary["repeats"]} repeat(s), the recorder included.\n')
    out = [head]
    rows = summary['configs']
    lock = [r for r in rows if r['clock'] == 'lockstep']
    if lock:
        out += ['| graph | composition | real-time factor | CPU s per sim s | RSS MB | '
                'PSS MB | processes |', '|---|---|---|---|---|---|---|']
        out += [f'| {r["kind"]} | {r["composition"]} | {_cell(r["rtf"])} | '
                f'{_cell(r["cpu_s_per_sim_s"])} | {_cell(r["rss_total_mb"], fmt=".0f")} | '
                f'{_cell(r["pss_total_mb"], fmt=".0f")} | {len(r["rss_mb_per_process"])} |'
                for r in lock]
        out.append('')
    real = [r for r in rows if r['clock'] == 'realtime']
    if real:
        out += ['| graph | composition | latency p50 ms | p99 ms | max ms | late ticks % | '
                'periods skipped % | missed samples % | CPU s per s | RSS MB |',
                '|---|---|---|---|---|---|---|---|---|---|']
        out += [f'| {r["kind"]} | {r["composition"]} | {_cell(r["latency_p50_us"], 1e-3)} | '
                f'{_cell(r["latency_p99_us"], 1e-3)} | {_cell(r["latency_max_us"], 1e-3)} | '
                f'{_cell(r["late_ticks_share"], 100)} | '
                f'{_cell(r.get("skipped_ticks_share"), 100)} | '
                f'{_cell(r["missed_samples_share"], 100)} | '
                f'{_cell(r["cpu_s_per_sim_s"])} | {_cell(r["rss_total_mb"], fmt=".0f")} |'
                for r in real]
        out.append('')
    return '\n'.join(out)


if __name__ == '__main__':
    main()
