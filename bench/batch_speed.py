"""
Throughput of the batch path (core/loop/batch.py) across a population.

Issue 16 asks for >= 2000 simulated seconds per wall second.

    nice -n 10 python bench/batch_speed.py [--sets 32] [--jobs 2] [--seconds 60]

The valve commands of one EXCITE identification run (config/identification.yaml) drive
a population of drawn rigs (ident/rigs.py) through the executor (one chunk of sets per
worker), for the whole plant and for the pressure path, at several integration steps.
Convergence: each step's states against a 1e-5 s reference on the same commands
(largest pressure and position difference over the population).
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from pneumatic_pwm_ctrl.core.loop.batch import (parameter_arrays, simulate_full,  # noqa: E402
                                                simulate_pressures)
from pneumatic_pwm_ctrl.core.loop.executors import make_executor  # noqa: E402
from pneumatic_pwm_ctrl.core.params import PlantParams, RigParams  # noqa: E402
from pneumatic_pwm_ctrl.ident.rigs import draw_rig, groups_of, record_of, run_rig  # noqa: E402


def full_job(sets, shared):
    """Simulate a chunk of parameter sets (whole plant); return the states."""
    vecs, delays, steps = parameter_arrays(sets)
    return simulate_full(vecs, delays, steps, shared['commands'], shared['dt'], shared['x0'])


def pressure_job(sets, shared):
    """Simulate a chunk of parameter sets (pressure path on the recorded position)."""
    vecs, delays, steps = parameter_arrays(sets)
    return simulate_pressures(vecs, delays, steps, shared['commands'], shared['dt'],
                              shared['y'], shared['x0'][2:4])


def main(argv=None):
    """Run the bench and print one line per path and step."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('--sets', type=int, default=32)
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--seconds', type=float, default=60.0)
    args = p.parse_args(argv)
    rec = record_of(run_rig({}, duration=args.seconds, unmodelled=False))
    rng = np.random.default_rng(0)
    shared = {'commands': rec.commands, 'dt': rec.dt, 'y': rec.y,
              'x0': np.array([rec.y[0], 0.0, rec.p_p[0], rec.p_n[0], 0.0, 0.0])}
    rigs = [draw_rig(rng) for _ in range(args.sets)]
    print(f'load {os.getloadavg()[0]:.1f}, {args.sets} sets x {rec.n * rec.dt:.0f} s, '
          f'{args.jobs} worker(s)')
    with make_executor(args.jobs) as ex:
        ref = None
        for h in (1e-5, 5e-5, 1e-4, 2e-4):
            sets = [(RigParams.from_dict(g['rig']),
                     PlantParams.from_dict(dict(g['plant'], integration_step=h)))
                    for g in map(groups_of, rigs)]
            chunks = [sets[i::ex.workers] for i in range(ex.workers)]
            ex.run(full_job, [c[:1] for c in chunks], shared)     # compile / warm up
            ex.run(pressure_job, [c[:1] for c in chunks], shared)
            for name, job in (('full', full_job), ('pressure', pressure_job)):
                t0 = time.perf_counter()
                parts = ex.run(job, chunks, shared)
                wall = time.perf_counter() - t0
                states = np.zeros((args.sets,) + parts[0].shape[1:])
                for i, part in enumerate(parts):
                    states[i::ex.workers] = part
                if name == 'full':
                    if ref is None:
                        ref = states
                    err = states[..., 2:] - ref[..., 2:]
                    dp, rp = np.abs(err).max(), np.sqrt(np.mean(err ** 2))
                    dy = np.abs(states[..., 0] - ref[..., 0]).max()
                    conv = (f'vs 1e-5 s: |dP| max {dp:7.1f} Pa, RMS {rp:6.1f} Pa; '
                            f'|dy| max {dy * 1e3:.4f} mm')
                else:
                    conv = ''
                rate = args.sets * rec.n * rec.dt / wall
                ns_step = wall * ex.workers / (args.sets * rec.n * rec.dt / h) * 1e9
                print(f'{name:8s} step {h:.0e} s: {rate:7.0f} simulated s per wall s '
                      f'({wall:.2f} s, {ns_step:.0f} ns per RK4 step and worker)  {conv}',
                      flush=True)
    print(f'load {os.getloadavg()[0]:.1f} at the end')
    return 0


if __name__ == '__main__':
    sys.exit(main())
