"""
What the sensor noise does to the law's estimates (investigation (a)).

:func:`estimate_noise` feeds the law's state estimator (core.laws.signals.StateEstimator,
the model and estimator parameters of the defaults) with the default plant's sensor
noise on a piston at rest at the plant's initial pressures, and returns the standard
deviation of its y' and y'', of the sliding variable s = e'' + 2 w e' + w^2 e the SC law
sees and of the feedback part of the MBC's u_hat, 3 w e'' + 3 w^2 e' + w^3 e (w = 60 rad/s).
Compared with the SC threshold eps, and with the u of one PWM slot, it tells whether
noise alone can make the valves switch at rest.
"""

import numpy as np

from ..core.laws.model import ActuatorModel
from ..core.laws.signals import StateEstimator
from ..core.params import EstimatorParams, PlantParams, RigParams
from ..core.plant.cylinder import initial_pressures


def estimate_noise(source='force_balance', seconds=4.0, fs=500.0, omega=60.0, seed=0,
                   plant=None):
    """
    Return noise standard deviations (SI units) and b6 at the initial pressures, mid-stroke.

    Keys: velocity, acceleration, s, u_hat (m/s^3) and b6 (m/s^3, so u_hat / b6 is
    the noise in u).
    """
    p = plant or PlantParams()
    model = ActuatorModel(RigParams())
    est = StateEstimator(EstimatorParams(acceleration_source=source), model, fs)
    p_p, p_n = initial_pressures(RigParams(), p)
    act = model.evaluate(0.0, 0.0, 0.0, p_p, p_n)
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    sigma = [p.position_noise, p.pressure_noise, p.pressure_noise, p.force_noise]
    noise = rng.standard_normal((n, 4)) * sigma
    v, a, s, uh = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        y = noise[k, 0]
        v[k], a[k] = est(k / fs, y, p_p + noise[k, 1], p_n + noise[k, 2], noise[k, 3])
        s[k] = a[k] + 2 * omega * v[k] + omega ** 2 * y
        uh[k] = 3 * omega * a[k] + 3 * omega ** 2 * v[k] + omega ** 3 * y
    keep = slice(int(0.5 * fs), None)
    return {'velocity': float(np.std(v[keep])), 'acceleration': float(np.std(a[keep])),
            's': float(np.std(s[keep])), 'u_hat': float(np.std(uh[keep])),
            'b6': float(act.b2 + act.b4)}
