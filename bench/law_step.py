"""
Per-sample cost of each law's step, as a node runs it (issue 23), and its share offline.

Usage: python bench/law_step.py [--samples N] [--repeats R] [--tree PATH]

Records the sensor samples and references of an offline run (E1 for the position
laws, E7's master for the force law), then times ``ControllerBlock.step`` (the law
behind its safety layer, what a controller node calls each sample) sample by sample
with perf_counter_ns on a fresh block, and prints per law the median and p99 in us
and the offline E1 MBC7 real-time factor (median of R warm runs).  ``--tree`` runs
against another checkout of the package (its module layout before or after issue
24's subpackages), so one command measures before and after on the same machine.
"""

import argparse
import json
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _imports(tree):
    sys.path.insert(0, tree)
    try:
        from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
        from pneumatic_pwm_ctrl.core.loop import assembly
        from pneumatic_pwm_ctrl.core.loop.experiment import run
        from pneumatic_pwm_ctrl.core.plant.measurement import Measurement
    except ImportError:                    # the flat core/ of before issue 24
        from pneumatic_pwm_ctrl.core import assembly
        from pneumatic_pwm_ctrl.core.experiment import run
        from pneumatic_pwm_ctrl.core.measurement import Measurement
        from pneumatic_pwm_ctrl.core.scenarios import load_scenario
    return load_scenario, assembly, run, Measurement


def _inputs(run, load_scenario, Measurement, scenario, law, side, n, force=False):
    r = run(load_scenario(scenario), law, 0)
    d = r.actuators[side].data
    t = r.t[:n]
    meas = [Measurement(float(t[k]), d['y'][k], d['p_p'][k], d['p_n'][k], d['force'][k],
                        d['tau'][k], d['v_true'][k]) for k in range(len(t))]
    refs = [float(d['ref'][k][0]) if force else tuple(float(x) for x in d['ref'][k])
            for k in range(len(t))]
    return r, t, meas, refs


def main():
    """Run the benchmark and print a JSON summary."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--samples', type=int, default=5000)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--tree', default=HERE, help='checkout to measure (default: this one)')
    args = ap.parse_args()
    load_scenario, assembly, run, Measurement = _imports(os.path.abspath(args.tree))
    out = {'tree': os.path.abspath(args.tree), 'laws': {}}
    for law in ('MBC3', 'MBC5', 'MBC7', 'MBC9', 'SC3', 'SC7', 'FORCE7'):
        scenario, side = ('E7', 'master') if law == 'FORCE7' else ('E1', 'actuator')
        r, t, meas, refs = _inputs(run, load_scenario, Measurement, scenario,
                                   'MBC7' if law == 'FORCE7' else law, side, args.samples,
                                   force=law == 'FORCE7')
        groups = load_scenario(scenario).groups('/' + side)
        block = assembly.ControllerBlock(groups, law, True)
        for k in range(min(50, len(t))):          # warm: kernels loaded, caches primed
            block.step(float(t[k]), meas[k], refs[k])
        block = assembly.ControllerBlock(groups, law, True)
        ns = []
        clock = time.perf_counter_ns
        for k in range(len(t)):
            t0 = clock()
            block.step(float(t[k]), meas[k], refs[k])
            ns.append(clock() - t0)
        ns.sort()
        out['laws'][law] = {'median_us': round(ns[len(ns) // 2] / 1e3, 2),
                            'p99_us': round(ns[int(0.99 * len(ns))] / 1e3, 2),
                            'samples': len(ns)}
    sc = load_scenario('E1')
    run(sc, 'MBC7', 0)
    rtf = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = run(sc, 'MBC7', 0)
        rtf.append(res.metrics['simulated_s'] / (time.perf_counter() - t0))
    out['offline_E1_MBC7_rtf_median'] = round(statistics.median(rtf), 1)
    print(json.dumps(out, indent=1))


if __name__ == '__main__':
    main()
