"""
Two measurements of the master force loop (investigation (b) of the reproduction).

* :func:`force_quantum` - how much one sample (2 ms) of a mode changes the actuator
  force tau = A_P P_P - A_N P_N on the default plant (mid-stroke, 2 bar / 2 bar, piston
  free), with the valve delays: the smallest force step the one-mode-per-sample law
  can make, to compare with its thresholds eps = 0.5 N and beta = 1.7 N.
* :func:`surface_gain` - the gain from the actuator force to the switching function
  s_f of (B1) as implemented (2nd-order Butterworth, then two backward differences):
  H(z) = B(z) (D(z)^2 / w_f^2 + 2 xi D(z) / w_f + 1), D(z) = (1 - z^-1) / T.  At high
  frequency it tends to (w_c / w_f)^2 (times the discrete-time factors), so the 10 Hz
  filter does not keep fast force oscillations out of s_f.
"""

import numpy as np
from scipy.signal import butter, freqz

from ..core.params import ForceParams, PlantParams, RigParams
from ..core.plant.cylinder import PneumaticPlant
from ..core.pwm.modes import MODE_VALVES


def force_quantum(mode=6, samples=1, plant=None, dt=0.002, settle=0.01):
    """Return (tau step at the end of the pulse, peak |tau step|) in N for a pulse."""
    p = plant or PlantParams(position_noise=0.0, pressure_noise=0.0, force_noise=0.0,
                             coulomb_friction=0.0, static_friction=0.0)
    pl = PneumaticPlant(RigParams(), p, 0)
    tau0 = pl.measure(0.0).tau
    t = 0.0
    taus = []
    n = samples + int(round(settle / dt))
    for k in range(n):
        pl.command(t, MODE_VALVES[mode - 1] if k < samples else MODE_VALVES[0])
        t = (k + 1) * dt
        pl.advance(t)
        taus.append(pl.measure(t).tau - tau0)
    taus = np.array(taus)
    return float(taus[samples - 1 + int(round(0.002 / dt))]), float(np.max(np.abs(taus)))


def surface_gain(freq_hz, force=None, fs=500.0):
    """Return |H| of force -> s_f at freq_hz (Hz) for the law's filter and derivatives."""
    f = force or ForceParams()
    b, a = butter(2, f.filter_cutoff, btype='low', fs=fs)
    w = 2 * np.pi * np.atleast_1d(np.asarray(freq_hz, dtype=float)) / fs
    _, hb = freqz(b, a, worN=w)
    z = np.exp(1j * w)
    d = (1 - 1 / z) * fs
    h = hb * (d * d / f.omega ** 2 + 2 * f.xi * d / f.omega + 1)
    return np.abs(h)
