"""
Streaming filters, differentiators and the state estimator the laws use.

The 2nd-order Butterworth low-pass is designed in closed form (bilinear transform
with the cutoff pre-warped, the design scipy.signal.butter(2, fc, fs=fs) makes; a
test checks the coefficients against it), so no process that filters needs scipy,
and runs sample by sample in plain Python (direct form II transposed): one object
serves the offline runner and a node at 500 Hz without per-sample array overhead.
"""

import math

from ..params import EstimatorParams


def butter2_lowpass(fc, fs):
    """
    Return (b0, b1, b2, a1, a2) of the 2nd-order Butterworth low-pass (a0 = 1).

    Bilinear transform of H(s) = w_c^2 / (s^2 + sqrt(2) w_c s + w_c^2) with
    K = tan(pi fc / fs) (pre-warped cutoff):

        b0 = b2 = K^2 / D,  b1 = 2 K^2 / D,  a1 = 2 (K^2 - 1) / D,
        a2 = (1 - sqrt(2) K + K^2) / D,      D = 1 + sqrt(2) K + K^2.
    """
    if not 0.0 < fc < fs / 2:
        raise ValueError(f'cutoff {fc} Hz must lie in (0, {fs / 2}) Hz')
    k = math.tan(math.pi * fc / fs)
    k2 = k * k
    d = 1.0 + math.sqrt(2.0) * k + k2
    b0 = k2 / d
    return b0, 2.0 * b0, b0, 2.0 * (k2 - 1.0) / d, (1.0 - math.sqrt(2.0) * k + k2) / d


class Butterworth2:
    """Second-order Butterworth low-pass, cutoff ``fc`` (Hz) at sample rate ``fs`` (Hz)."""

    def __init__(self, fc, fs):
        self.b0, self.b1, self.b2, self.a1, self.a2 = butter2_lowpass(fc, fs)
        self._z1 = self._z2 = 0.0
        self._primed = False

    def reset(self, x):
        """Set the state to the steady state for a constant input x."""
        # Steady state of DF-II transposed for constant x (unit DC gain): y = x.
        self._z1 = x - self.b0 * x
        self._z2 = self.b2 * x - self.a2 * x
        self._primed = True

    def __call__(self, x):
        """Filter one sample; the first sample primes the filter at steady state."""
        if not self._primed:
            self.reset(x)
        y = self.b0 * x + self._z1
        self._z1 = self.b1 * x - self.a1 * y + self._z2
        self._z2 = self.b2 * x - self.a2 * y
        return y


class Differentiator:
    """Backward difference (x_k - x_{k-1}) / (t_k - t_{k-1}); 0 on the first sample."""

    def __init__(self):
        self._x = None
        self._t = None

    def __call__(self, t, x):
        """Return the derivative estimate at time t."""
        if self._t is None or t <= self._t:
            d = 0.0 if self._t is None else self._last
        else:
            d = (x - self._x) / (t - self._t)
        self._x, self._t, self._last = x, t, d
        return d


class StateEstimator:
    """
    y' and y'' from the rig's sensors, never from the simulator's state (MODEL.md s.10).

    Velocity: Butterworth-filtered position, differentiated.  Acceleration either
    from the force balance with measured pressures and load cell,
    ``y'' = (tau - b_v y' + F_load) / M`` (model parameters), low-pass filtered, or
    from a second filtered difference of the position.
    """

    def __init__(self, params: EstimatorParams, model, sample_rate):
        self.params = params.validate()
        self.model = model
        self._fpos = Butterworth2(params.velocity_cutoff, sample_rate)
        self._dpos = Differentiator()
        self._facc = (Butterworth2(params.acceleration_cutoff, sample_rate)
                      if params.acceleration_cutoff > 0 else (lambda x: x))
        self._dvel = Differentiator()
        self._force_balance = params.acceleration_source == 'force_balance'

    def __call__(self, t, y, p_p, p_n, f_load):
        """Return (y', y'') estimates at time t from y (m), pressures (Pa), load (N)."""
        v = self._dpos(t, self._fpos(y))
        mp = self.model.params
        if self._force_balance:
            raw = (self.model.actuator_force(p_p, p_n) - mp.viscous * v + f_load) / mp.mass
        else:
            raw = self._dvel(t, v)
        return v, self._facc(raw)
