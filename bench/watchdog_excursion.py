"""
How far one stuck valve command drives the piston before a watchdog closes the valves.

Usage: python bench/watchdog_excursion.py [--start-mm -20,0]

The watchdogs of pwm_scheduler (safety.duty_timeout), plant_sim
(safety.valve_timeout) and valve_driver (watchdog_timeout) hold the last command for
their timeout before all valves close.  The worst last command is a drive mode:
(1, 0, 0, 1) (P from supply, N to exhaust) or (0, 1, 1, 0).  This holds one of them
on the default plant (Table V, docs/MODEL.md s.2) from rest at each start position, for hold
times from 2 to 100 ms, then closes every valve (0000) and integrates 1.5 s more.
It prints the largest |y| reached and whether it left the soft window
+-(stroke/2 - safety.soft_limit_margin) or reached the end stop.  Offline and
deterministic (no noise enters the state).

A CI run of the fault suite saw this: a Fast DDS stall froze the scheduler right
after a (1, 0, 0, 1) pulse and the plant held it for its 50 ms timeout; the piston
went from mid-stroke to the +50 mm end stop.
"""

import argparse

from pneumatic_pwm_ctrl.core.params import PlantParams, SafetyParams
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
from pneumatic_pwm_ctrl.core.safety.guard import CLOSED_VALVES

HOLDS_MS = (2, 5, 10, 20, 30, 50, 100)
DRIVES = {'extend (1,0,0,1)': (1, 0, 0, 1), 'retract (0,1,1,0)': (0, 1, 1, 0)}
SETTLE = 1.5    # s with every valve closed after the hold
DT = 1e-3       # s between position samples


def excursion(start, drive, hold):
    """Return the largest |y| (m) after holding ``drive`` for ``hold`` s, then 0000."""
    plant = PneumaticPlant(PlantParams(initial_position=start))
    plant.command(0.0, drive)
    plant.command(hold, CLOSED_VALVES)
    worst, t = abs(start), 0.0
    while t < hold + SETTLE:
        t += DT
        plant.advance(t)
        worst = max(worst, abs(float(plant.x[0])))
    return worst


def main():
    """Print max |y| per start position, drive mode and hold time."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--start-mm', default='-20,0',
                    help='comma-separated start positions y(0) in mm (default -20,0)')
    args = ap.parse_args()
    plant = PlantParams()
    half = plant.stroke / 2
    window = half - SafetyParams().soft_limit_margin
    print(f'soft window +-{window * 1e3:.1f} mm, end stops +-{half * 1e3:.1f} mm; '
          f'safety.valve_timeout default {SafetyParams().valve_timeout * 1e3:.0f} ms')
    print(f'{"start":>8s} {"drive":18s} ' + ' '.join(f'{h:>6d}ms' for h in HOLDS_MS))
    for start_mm in (float(s) for s in args.start_mm.split(',')):
        for name, drive in DRIVES.items():
            row = []
            for hold_ms in HOLDS_MS:
                y = excursion(start_mm * 1e-3, drive, hold_ms * 1e-3)
                mark = '*' if y >= half - 1e-4 else ('!' if y > window else ' ')
                row.append(f'{y * 1e3:6.1f}{mark}')
            print(f'{start_mm:6.1f}mm {name:18s} ' + '  '.join(row), flush=True)
    print('max |y| in mm after the hold; ! outside the soft window, * at the end stop')


if __name__ == '__main__':
    main()
