"""
Why the 3-mode master of E7 does not bring the slave to the wall (issue 21.6).

The same operator (core.params.OperatorParams: hand k_h = 135 N/m, b_h = 6.5 N s/m,
the contact push toward ``push_depth``) on the 3-mode and the 7-mode pair, offline,
the wall at plant.wall_position (14.5 mm).  For each law and push depth, over
seeds 0-2 (means): the master's and the slave's furthest position, the contact
fraction, the peak wall force, and the hand force k_h (x_i - y_m) + b_h (x_i' - y_m')
at the master's furthest point of the push (what the hand pushes with while the
master no longer moves).  Deterministic:

    python bench/e7_wall_reach.py [--depths 0.03,0.05,0.08] [--seeds 3]
"""

import argparse

import numpy as np
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run


def _one(law, depth, seed):
    sc = load_scenario('E7').with_overrides({'operator': {'push_depth': depth}})
    r = run(sc, law, seed)
    m, s = r.actuators['master'].data, r.actuators['slave'].data
    k = int(np.argmax(m['y']))
    return {'master_max_mm': 1e3 * float(m['y'].max()),
            'slave_max_mm': 1e3 * float(s['y'].max()),
            'contact_fraction': r.metrics['contact_fraction'],
            'peak_env_force_n': r.metrics['peak_env_force_n'],
            'hand_force_at_max_n': float(m['hand_force'][k])}


def main():
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--depths', default='0.03,0.05,0.08')
    ap.add_argument('--seeds', type=int, default=3)
    args = ap.parse_args()
    depths = [float(d) for d in args.depths.split(',')]
    wall = load_scenario('E7').build('slave_plant').wall_position
    print(f'E7, wall at {1e3 * wall:g} mm, seeds 0-{args.seeds - 1} (means)')
    keys = ('master_max_mm', 'slave_max_mm', 'contact_fraction', 'peak_env_force_n',
            'hand_force_at_max_n')
    print(f'{"law":5} {"push (mm)":>9} ' + ' '.join(f'{k:>20}' for k in keys))
    for law in ('MBC3', 'MBC7'):
        for depth in depths:
            rows = [_one(law, depth, seed) for seed in range(args.seeds)]
            means = {k: float(np.mean([r[k] for r in rows])) for k in keys}
            print(f'{law:5} {1e3 * depth:9.0f} '
                  + ' '.join(f'{means[k]:20.3f}' for k in keys), flush=True)


if __name__ == '__main__':
    main()
