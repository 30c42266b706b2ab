"""
How a file reference should give y_d', y_d'', y_d''': the candidates on MBC7.

The same sine (E5 plant, 15 mm) as ``kind: sine`` and as a CSV table sampled at
100 Hz and 25 Hz, read back with each derivative method:

* linear:   the table's slope, y_d'' = y_d''' = 0 (the method before issue 13);
* cubic:    interpolating cubic spline (y_d''' piecewise constant, steps at every row);
* pchip:    shape-preserving cubic Hermite (C1: y_d'' and y_d''' step at the rows;
  it never rings; auto, the default since issue 21, uses it where the quintic would);
* quintic:  interpolating quintic spline (C4, y_d''' continuous; the default of issue 13,
  and auto's choice for every smooth table);
* filtered: linear interpolation to 500 Hz, zero-phase 4th-order Butterworth (20 Hz,
  scipy.signal.filtfilt: the whole table is known, so no lag), central differences.

Prints MBC7's RMS error (mm, rms_mm: measured position) per frequency and method, and the ratio to
the kind: sine run (same plant noise seed).  Offline, deterministic:

    python bench/file_reference_methods.py [--duration 10]
"""

import argparse
import copy
import os
import tempfile

import numpy as np
from pneumatic_pwm_ctrl.core.experiments.scenarios import SCENARIOS
from pneumatic_pwm_ctrl.core.loop import assembly
from pneumatic_pwm_ctrl.core.loop import experiment

AMPLITUDE = 0.015


class FilteredDifferences:
    """Reference from a table by zero-phase filtered central differences at 500 Hz."""

    def __init__(self, t, y, fs=500.0, cutoff=20.0):
        from scipy.signal import butter, filtfilt
        self.dt = 1.0 / fs
        self.t0 = t[0]
        grid = np.arange(t[0], t[-1] + 1e-12, self.dt)
        b, a = butter(4, cutoff, fs=fs)
        yf = filtfilt(b, a, np.interp(grid, t, y))
        d1 = np.gradient(yf, self.dt)
        d2 = np.gradient(d1, self.dt)
        d3 = np.gradient(d2, self.dt)
        self.cols = np.column_stack([yf, d1, d2, d3])

    def sample(self, t):
        """Return the row nearest t (the runner samples on the same grid)."""
        k = int(round((t - self.t0) / self.dt))
        return tuple(float(v) for v in self.cols[min(max(k, 0), len(self.cols) - 1)])


def _run(reference, duration, make=None):
    sc = copy.deepcopy(SCENARIOS['E5'])
    sc.reference, sc.duration, sc.amplitude = reference, duration, AMPLITUDE
    if make is None:
        return experiment.run(sc, 'MBC7', 0).metrics['rms_mm']
    saved = assembly.make_reference      # where the runner's ReferenceBlock builds it
    assembly.make_reference = make
    try:
        return experiment.run(sc, 'MBC7', 0).metrics['rms_mm']
    finally:
        assembly.make_reference = saved


def main():
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--duration', type=float, default=10.0)
    args = ap.parse_args()
    freqs = (0.1, 1.0, 2.0, 3.0)
    methods = ('linear', 'pchip', 'cubic', 'quintic', 'auto', 'filtered')
    print(f'MBC7 RMS (mm) and ratio to kind: sine, {args.duration:g} s runs, seed 0')
    heads = [f'{m}@{r:g}Hz' for r in (100, 25) for m in methods]
    print(f'{"f (Hz)":>6} {"sine":>7} ' + ' '.join(f'{h:>17}' for h in heads))
    with tempfile.TemporaryDirectory() as tmp:
        for f in freqs:
            ref = {'kind': 'sine', 'amplitude': AMPLITUDE, 'frequency': f}
            base = _run(ref, args.duration)
            cells = []
            for rate in (100, 25):
                t = np.arange(0.0, args.duration + 1.0, 1.0 / rate)
                y = AMPLITUDE * np.sin(2 * np.pi * f * t)
                path = os.path.join(tmp, f'sine_{f:g}_{rate}.csv')
                np.savetxt(path, np.column_stack([t, y]), delimiter=',', header='t,y',
                           comments='')
                for m in methods:
                    if m == 'filtered':
                        fd = FilteredDifferences(t, y)
                        r = _run({'kind': 'sine', 'amplitude': 0.0, 'frequency': 1.0},
                                 args.duration, lambda spec, fd=fd: fd)
                    else:
                        r = _run({'kind': 'file', 'path': path, 'interpolation': m},
                                 args.duration)
                    cells.append(f'{r:7.3f} ({r / base:6.4f})')
            print(f'{f:6.1f} {base:7.3f} ' + ' '.join(f'{c:>17}' for c in cells))


if __name__ == '__main__':
    main()
