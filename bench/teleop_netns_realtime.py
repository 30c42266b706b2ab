"""
Realtime E7 pair on one host and split across two network namespaces: same metrics.

Usage: python bench/teleop_netns_realtime.py [--repeats N] [--duration S] [--json FILE]

Runs scripts/teleop_pair.sh --clock realtime (20 wall s by default) alternately on
one host (every node in the root network namespace, as the tests run it) and split
across two network namespaces joined by a veth pair (harness.NetnsPair: --side
master in one with the recorder and the coordinator, --side slave in the other, DDS
over UDPv4 to the --peer address), --repeats times each (default 3), and compares
the summary metrics of the bags (analysis.summary, the metrics the scripts print):
"within noise" is judged against the spread of the repeated single-host runs (a
realtime run is not reproducible: the plants tick on the wall clock, late ticks and
missed samples differ run to run).  Also reports the bytes that crossed the veth.
Needs root (ip netns).  Writes --json (default
docs/teleop_netns_realtime.json).
"""

import argparse
import json
import os
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

import numpy as np  # noqa: E402
from pneumatic_pwm_ctrl.analysis import summary  # noqa: E402
from pneumatic_pwm_ctrl.core.experiments.metrics import TELEOP_KEYS  # noqa: E402
from pneumatic_pwm_ctrl.launcher.harness import GraphRun, NetnsPair, pick_domain_id  # noqa: E402

#: The pair's summary metrics (the ones the scripts print), compared one by one.
KEYS = TELEOP_KEYS


def lost(bag):
    """Tell whether a side reached its soft position limit (the run is lost)."""
    from pneumatic_pwm_ctrl.bag import reader
    from pneumatic_pwm_ctrl.core.params import RigParams, SafetyParams
    limit = RigParams().stroke / 2 - SafetyParams().soft_limit_margin
    b = reader.read_bag(bag, topics=['/master/joint_states', '/slave/joint_states'])
    return bool(any(np.max(np.abs(reader.joint_position(b, ns)[1])) > limit
                    for ns in ('/master', '/slave')))


def _single(tmp, i, duration):
    bag = os.path.join(tmp, f'single{i}')
    args = ['--clock', 'realtime', '--duration', str(duration), '--bag', bag]
    with GraphRun(REPO, 'teleop_pair.sh', args) as run:
        rc = run.wait(timeout=300)
    if rc:
        raise RuntimeError(f'single-host run exited {rc}: {run.stderr[-2000:]}')
    return bag, None


def _split(net, tmp, i, duration):
    bag = os.path.join(tmp, f'split{i}')
    args = ['--clock', 'realtime', '--duration', str(duration), '--bag', bag]
    domain = pick_domain_id()
    before = net.counters(net.a)
    with GraphRun(REPO, 'teleop_pair.sh', args + ['--side', 'slave', '--peer', net.addr_a],
                  domain, prefix=net.exec_prefix(net.b)) as slave, \
            GraphRun(REPO, 'teleop_pair.sh', args + ['--side', 'master', '--peer', net.addr_b],
                     domain, prefix=net.exec_prefix(net.a)) as master:
        rc_m = master.wait(timeout=300)
        rc_s = slave.wait(timeout=120)
    if rc_m or rc_s:
        raise RuntimeError(f'split run exited {rc_m}/{rc_s}: {master.stderr[-1500:]}\n'
                           f'{slave.stderr[-1500:]}')
    after = net.counters(net.a)
    return bag, {k: after[k] - before[k] for k in after}


def main(argv=None):
    """Run the comparison; print and write the table."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('--repeats', type=int, default=3)
    p.add_argument('--duration', type=float, default=20.0)
    p.add_argument('--tmp', default='/tmp/pneumatic_netns_realtime')
    p.add_argument('--json', default=os.path.join(REPO, 'docs', 'teleop_netns_realtime.json'))
    args = p.parse_args(argv)
    why = NetnsPair.unavailable()
    if why:
        print(f'cannot run: {why}', file=sys.stderr)
        return 2
    os.makedirs(args.tmp, exist_ok=True)
    tmp = os.path.join(args.tmp, time.strftime('%Y%m%d_%H%M%S'))
    runs = {'single': [], 'split': []}
    t0 = time.time()
    with NetnsPair() as net:
        for i in range(args.repeats):
            for kind in ('single', 'split'):
                bag, crossed = (_single(tmp, i, args.duration) if kind == 'single'
                                else _split(net, tmp, i, args.duration))
                m = summary.summarize(bag)
                m['lost'] = lost(bag)
                m = {k: (float(v) if isinstance(v, (int, float, np.floating, np.integer))
                         else v) for k, v in m.items()}
                m['veth'] = crossed
                runs[kind].append(m)
                values = ' '.join(f'{k}={m.get(k, float("nan")):.3g}' for k in KEYS)
                veth = f' veth_tx={crossed["tx_bytes"] / 1e6:.1f}MB' if crossed else ''
                print(f'{kind:6s} {i}: lost={int(m["lost"])} {values}{veth}', flush=True)
    table = {'lost_runs': {kind: sum(r['lost'] for r in rs) for kind, rs in runs.items()}}
    print(f'lost runs (a side at its soft limit): {table["lost_runs"]}; the metrics below '
          f'are of the other runs')
    for k in KEYS:
        s = np.array([r.get(k, np.nan) for r in runs['single'] if not r['lost']], dtype=float)
        x = np.array([r.get(k, np.nan) for r in runs['split'] if not r['lost']], dtype=float)
        if not (len(s) and len(x)):
            continue
        spread = float(np.nanmax(s) - np.nanmin(s))
        diff = float(np.nanmean(x) - np.nanmean(s))
        table[k] = {'single_mean': float(np.nanmean(s)), 'single_min': float(np.nanmin(s)),
                    'single_max': float(np.nanmax(s)), 'split_mean': float(np.nanmean(x)),
                    'split_min': float(np.nanmin(x)), 'split_max': float(np.nanmax(x)),
                    'difference': diff,
                    'within_noise': bool(np.nanmin(s) - spread <= np.nanmean(x)
                                         <= np.nanmax(s) + spread)}
        print(f'{k:22s} single {np.nanmean(s):8.3f} [{np.nanmin(s):.3f}, {np.nanmax(s):.3f}]'
              f'  split {np.nanmean(x):8.3f} [{np.nanmin(x):.3f}, {np.nanmax(x):.3f}]  '
              f'{"within" if table[k]["within_noise"] else "OUTSIDE"} noise')
    out = {'command': 'python bench/teleop_netns_realtime.py ' + ' '.join(argv or sys.argv[1:]),
           'duration_s': args.duration, 'repeats': args.repeats, 'table': table,
           'runs': runs, 'wall_s': time.time() - t0, 'loadavg': os.getloadavg(),
           'rule': 'within noise: the split mean lies within the single-host [min, max] '
                   'widened by that range on each side'}
    with open(args.json, 'w') as f:
        json.dump(out, f, indent=1, default=float)
    print(f'wrote {args.json} ({time.time() - t0:.0f} s, load {os.getloadavg()[0]:.1f})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
