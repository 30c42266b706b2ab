"""
Identify simulated rigs drawn at random and check issue 16's targets (the bench).

    nice -n 10 python bench/identify_rigs.py [--rigs 10] [--first-seed 0] [--jobs 2]

Each rig (pneumatic_pwm_ctrl/ident/rigs.py: C per valve +-50 %, b 0.2-0.5, opening
delay 0.5-2.5 ms, dead volumes x0.3-x3, Coulomb friction 0-3 N with static 1-1.5x) is
run with the EXCITE law on config/identification.yaml (60 s) with a 0.4 ms
conductance ramp and a 1e-5 s integration step (both left out of the fitted model)
and the default sensor noise, written to a bag without its parameters and
identified from the package defaults.  Validation: E1 with MBC7 on the true rig,
its valve commands replayed on the identified simulator (pressure RMS; 'val' on the
recorded position, 'val full' the whole plant restarted every second, 'open' one
open-loop run), and MBC7 on E1 and E5 on the identified simulator against the true
rig (RMS, TNSS; means over 4 noise seeds, true/identified).  Prints one table.
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from pneumatic_pwm_ctrl.core.loop.executors import make_executor  # noqa: E402
from pneumatic_pwm_ctrl.ident.rigs import evaluate_rig  # noqa: E402

COLS = ('conductance_1', 'conductance_2', 'conductance_3', 'conductance_4', 'critical_ratio',
        'delay_difference', 'dead_volume_p', 'dead_volume_n', 'coulomb_friction')
HEAD = ('C1 %', 'C2 %', 'C3 %', 'C4 %', 'b', 'dt ms', 'V0P %', 'V0N %', 'Fc N')


def cell(name, e):
    """Format one error: % for relative targets, absolute otherwise; * marks a miss."""
    true, est, err, ok = e
    if name.startswith(('conductance', 'dead_volume')):
        txt = f'{100 * err:+.1f}'
    elif name == 'delay_difference':
        txt = f'{1e3 * err:+.3f}'
    elif name == 'coulomb_friction':
        txt = f'{err:+.3f}'
    else:
        txt = f'{err:+.3f}'
    return txt + ('' if ok else '*')


def main(argv=None):
    """Run the bench; print the table and a summary."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('--rigs', type=int, default=10)
    p.add_argument('--first-seed', type=int, default=0)
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--json', metavar='FILE', help='also write the rows as JSON')
    args = p.parse_args(argv)
    rows = []
    t0 = time.perf_counter()
    with make_executor(args.jobs) as ex:
        for seed in range(args.first_seed, args.first_seed + args.rigs):
            row = evaluate_rig(seed, ex)
            rows.append(row)
            print(f'[bench] rig {seed}: identified in {row["identify_s"]:.1f} s (load '
                  f'{row["load"]:.1f})', file=sys.stderr, flush=True)
    head = ['rig'] + list(HEAD) + ['Fs N true/est', 'fit kPa', 'val kPa', 'val full kPa',
                                   'open kPa', 'E1 RMS mm', 'E1 TNSS Hz', 'E5 RMS mm',
                                   'E5 TNSS Hz', 'ident s', 'load']
    print('| ' + ' | '.join(head) + ' |')
    print('|' + '---|' * len(head))
    misses = 0
    closed_misses = {f'{s} {k}': 0 for s in ('E1', 'E5') for k in ('rms_mm', 'tnss_hz')}
    for r in rows:
        e = r['errors']
        cells = [cell(n, e[n]) for n in COLS]
        misses += sum(not e[n][3] for n in COLS)
        closed = []
        for scen in ('E1', 'E5'):
            for key, fmt in (('rms_mm', '.2f'), ('tnss_hz', '.1f')):
                true, sim = r[f'{scen}_true_{key}'], r[f'{scen}_sim_{key}']
                ok = abs(sim / true - 1) <= 0.1
                closed_misses[f'{scen} {key}'] += not ok
                closed.append(f'{true:{fmt}}/{sim:{fmt}}' + ('' if ok else '*'))
        fs = r['static_friction']
        print('| ' + ' | '.join([str(r['seed'])] + cells + [
            f'{fs[0]:.2f}/{fs[1]:.2f}',
            f'{r["pressure_fit_kpa"]:.2f}', f'{r["val_pressure_kpa"]:.2f}',
            f'{r["val_full_pressure_kpa"]:.2f}', f'{r["val_open_loop_pressure_kpa"]:.2f}']
            + closed + [f'{r["identify_s"]:.0f}', f'{r["load"]:.1f}']) + ' |')
    worst = {n: max(abs(r['errors'][n][2]) for r in rows) for n in COLS}
    print(f'\n{len(rows)} rigs, {misses} parameter misses (*), '
          f'wall {time.perf_counter() - t0:.0f} s')
    print('worst: ' + ', '.join(f'{n} {v:.3g}' for n, v in worst.items()))
    print('closed-loop misses (> 10 %): '
          + ', '.join(f'{k} {v}' for k, v in closed_misses.items()))
    ident = [r['identify_s'] for r in rows]
    print(f'identification time: median {sorted(ident)[len(ident) // 2]:.1f} s, max '
          f'{max(ident):.1f} s (loads {min(r["load"] for r in rows):.1f}-'
          f'{max(r["load"] for r in rows):.1f})')
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump(rows, fh, indent=1, default=float)
    return 0


if __name__ == '__main__':
    sys.exit(main())
