"""
Streaming filters, differentiators and the state estimator the laws use.

The 2nd-order Butterworth low-pass is designed in closed form (bilinear transform
with the cutoff pre-warped, the design scipy.signal.butter(2, fc, fs=fs) makes; a
test checks the coefficients against it), so no process that filters needs scipy,
and runs sample by sample (direct form II transposed) as kernels on small state
arrays (core/_jit.py: compiled where numba runs, the same functions in Python with
PNEUMATIC_NO_JIT=1): one implementation serves the offline runner, a node at 500 Hz,
and a compiled loop that calls the kernels directly.
"""

import math

import numpy as np

from .model import _MASS, _VISC, model_actuator_force
from .._jit import compile_kernels, kernel
from ..params import EstimatorParams

# A filter's state: z1, z2, primed; a differentiator's: x, t, last, has_sample.
_FILTER_STATE = 3
_DIFF_STATE = 4
# The estimator's state array: the position filter, the position differentiator, the
# acceleration filter, the velocity differentiator.
_FPOS, _DPOS, _FACC, _DVEL = 0, 3, 7, 10
_NEST = 14
# The estimator's coefficient vector: both filters' (b0, b1, b2, a1, a2), then the flags.
_CPOS, _CACC, _ACC_FILTERED, _FORCE_BALANCE = 0, 5, 10, 11
_NCOEF = 12


def butter2_lowpass(fc: float, fs: float) -> tuple:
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


@kernel
def filter_reset(st, i, c, j, x):
    """Set filter state st[i:i+3] (coefficients c[j:j+5]) to the steady state of x."""
    # Steady state of DF-II transposed for constant x (unit DC gain): y = x.
    st[i] = x - c[j] * x
    st[i + 1] = c[j + 2] * x - c[j + 4] * x
    st[i + 2] = 1.0


@kernel
def filter_step(st, i, c, j, x):
    """Filter one sample; the first sample primes the filter at steady state."""
    if st[i + 2] == 0.0:
        filter_reset(st, i, c, j, x)
    y = c[j] * x + st[i]
    st[i] = c[j + 1] * x - c[j + 3] * y + st[i + 1]
    st[i + 1] = c[j + 2] * x - c[j + 4] * y
    return y


@kernel
def diff_step(st, i, t, x):
    """Backward difference of state st[i:i+4] at time t; 0 on the first sample."""
    if st[i + 3] == 0.0 or t <= st[i + 1]:
        d = 0.0 if st[i + 3] == 0.0 else st[i + 2]
    else:
        d = (x - st[i]) / (t - st[i + 1])
    st[i] = x
    st[i + 1] = t
    st[i + 2] = d
    st[i + 3] = 1.0
    return d


@kernel
def estimate(st, c, m, t, y, p_p, p_n, f_load):
    """
    Return (y', y'') at time t from y (m), pressures (Pa) and load (N); m: model vector.

    y' = d/dt of the filtered position; y'' from the force balance
    (tau - b_v y' + F_load) / M or from the difference of y', then low-pass filtered
    when the coefficient flags say so (StateEstimator).
    """
    v = diff_step(st, _DPOS, t, filter_step(st, _FPOS, c, _CPOS, y))
    if c[_FORCE_BALANCE] != 0.0:
        raw = (model_actuator_force(m, p_p, p_n) - m[_VISC] * v + f_load) / m[_MASS]
    else:
        raw = diff_step(st, _DVEL, t, v)
    if c[_ACC_FILTERED] != 0.0:
        return v, filter_step(st, _FACC, c, _CACC, raw)
    return v, raw


class Butterworth2:
    """
    Second-order Butterworth low-pass, cutoff ``fc`` (Hz) at sample rate ``fs`` (Hz).

    A filter alone does not compile the kernels (a coordinator or sensor process stays
    without numba): it runs compiled once a law or a plant in its process compiled them.
    """

    def __init__(self, fc: float, fs: float):
        #: (b0, b1, b2, a1, a2) of butter2_lowpass, and z1, z2, primed: the kernels' arrays.
        self.coefficients = np.array(butter2_lowpass(fc, fs))
        self.state = np.zeros(_FILTER_STATE)

    def reset(self, x: float) -> None:
        """Set the state to the steady state for a constant input x."""
        filter_reset(self.state, 0, self.coefficients, 0, float(x))

    def __call__(self, x: float) -> float:
        """Filter one sample; the first sample primes the filter at steady state."""
        return float(filter_step(self.state, 0, self.coefficients, 0, float(x)))


class Differentiator:
    """Backward difference (x_k - x_{k-1}) / (t_k - t_{k-1}); 0 on the first sample."""

    def __init__(self):
        self.state = np.zeros(_DIFF_STATE)      # x, t, last, has_sample (diff_step)

    def __call__(self, t: float, x: float) -> float:
        """Return the derivative estimate at time t."""
        return float(diff_step(self.state, 0, float(t), float(x)))


class StateEstimator:
    """
    y' and y'' from the rig's sensors, never from the simulator's state (MODEL.md s.10).

    Velocity: Butterworth-filtered position, differentiated.  Acceleration either
    from the force balance with measured pressures and load cell,
    ``y'' = (tau - b_v y' + F_load) / M`` (model parameters), low-pass filtered, or
    from a second filtered difference of the position.  The state and coefficients
    are arrays for the kernel :func:`estimate` (the model's own vector is read live).
    """

    def __init__(self, params: EstimatorParams, model, sample_rate: float):
        self.params = params.validate()
        self.model = model
        compile_kernels()
        c = np.zeros(_NCOEF)
        c[_CPOS:_CPOS + 5] = butter2_lowpass(params.velocity_cutoff, sample_rate)
        if params.acceleration_cutoff > 0:
            c[_CACC:_CACC + 5] = butter2_lowpass(params.acceleration_cutoff, sample_rate)
            c[_ACC_FILTERED] = 1.0
        c[_FORCE_BALANCE] = float(params.acceleration_source == 'force_balance')
        self.coefficients = c
        self.state = np.zeros(_NEST)

    def __call__(self, t: float, y: float, p_p: float, p_n: float,
                 f_load: float) -> tuple:
        """Return (y', y'') estimates at time t from y (m), pressures (Pa), load (N)."""
        v, a = estimate(self.state, self.coefficients, self.model.vector, float(t), float(y),
                        float(p_p), float(p_n), float(f_load))
        return float(v), float(a)
