"""
Sliding force control of the master actuator (paper App. A, MODEL.md s.8).

    e_f = tau - tau_d,   s_f = e_f'' / w_f^2 + 2 xi e_f' / w_f + e_f      (B1, corrected)

tau is the controlled force (``force.force_source``: the load cell, or the actuator
force from the measured pressures); the force error is low-pass filtered (2nd-order
Butterworth, 10 Hz, Sec. V-A) and differentiated numerically.  Modes by the regions of
s_f (Table XII): s_f > beta M7; eps < s_f <= beta M3|M5; |s_f| <= eps M1;
-beta <= s_f < -eps M2|M4; s_f < -beta M6; the half-mode choice by the sign of E1
(B4), changed at most once per dwell.  3 modes: M7 / M1 / M6 (Fig. 16a).

Band rule (``force.band_rule``).  A relay that picks one mode per 2 ms sample cannot
make a force change smaller than one sample of its weakest mode.  By (B3) the actuator
force changes at tau' = (-1)^i M b_i in mode Mi (piston at rest), and an isolated
one-sample pulse is open T_open = T_s - (t_open - t_close) (0.9 ms with the 1.3 / 0.2
ms valves), so one sample moves tau by

    dtau_i = M b_i T_open                                   (:func:`force_steps`)

(about 4 N for M6 at 2 / 2 bar, 1.7-2.3 N for a half mode), and s_f by g dtau_i, g the
peak of the s_f response to a unit force step (:func:`surface_step_gain`, 1.76 with
the paper's w_f = 50 rad/s, xi = 1, 10 Hz).  With the paper's eps = 0.5 N, beta = 1.7
N (``band_rule: fixed``) the smallest action jumps across the whole M1 band, so the
relay cannot come to rest: it limit-cycles (docs/teleop_master.md).  ``force_step``
sizes the bands from the model at the measured pressures every sample so that the
smallest action lands inside them:

    eps  = max(force.epsilon, m g dtau_inner / 2)      dtau_inner: the inner action
    beta = max(force.beta, m g dtau_full - eps, eps)   (3 modes M6/M7; 7 modes the half
                                                       modes of the profile in force)

(m = ``force.band_margin``, 1 by default), i.e. from just outside the M1 band one inner
pulse lands inside it, and from just outside beta one full pulse lands no further than
-eps.  The paper's values stay the floors.  dtau is the actuator force step; the load
cell sees at once only the share m_h / (M + m_h) of it (the hand's mass), the rest
through the hand's spring, so for the load-cell force the rule is conservative: it
holds for any hand.  The price is a dead band of the size of the actuator's own
resolution at 500 Hz: a force error below eps is not corrected (docs/teleop_master.md
measures what that does to a soft hand).
"""

from typing import Optional

import numpy as np

from .mapping import PRESSURISING, ProfileSelector, select_profile
from .model import (_MASS, _PE, _PS, ActuatorModel, evaluate_model,
                    model_actuator_force)
from .position import ControlOutput, one_hot, region_mode
from .signals import Butterworth2, diff_step, Differentiator, filter_step
from .._jit import compile_kernels, kernel
from ..params import ForceParams, RigParams


def surface_step_gain(params: ForceParams, sample_rate=500.0, seconds=0.4):
    """
    Return the peak of s_f (B1 as implemented) after a unit step of the force error.

    The chain of :class:`ForceController`: 2nd-order Butterworth at
    ``force.filter_cutoff``, two backward differences, s_f = e'' / w_f^2 + 2 xi e' / w_f
    + e.  It tends to 1 (the step itself); the lead of the derivative terms makes the
    peak larger (1.76 for w_f = 50 rad/s, xi = 1, 10 Hz at 500 Hz).
    """
    filt = Butterworth2(params.filter_cutoff, sample_rate)
    d1, d2 = Differentiator(), Differentiator()
    dt = 1.0 / sample_rate
    peak = 0.0
    for k in range(int(round(seconds * sample_rate))):
        e = filt(1.0 if k > 0 else 0.0)
        e1 = d1(k * dt, e)
        e2 = d2(k * dt, e1)
        peak = max(peak, abs(e2 / params.omega ** 2 + 2 * params.xi * e1 / params.omega + e))
    return peak


def pulse_open_time(sample_period, opening_delay, closing_delay):
    """Return how long a valve commanded open for one sample passes air (s, >= 0)."""
    return max(0.0, sample_period - (opening_delay - closing_delay))


def force_steps(model: ActuatorModel, y, p_p, p_n, open_time):
    """
    Return {mode: |tau change| (N)} of an isolated one-sample pulse of M2..M7.

    (B3) with the piston at rest: tau' = (-1)^i M b_i, held for ``open_time`` (s), with
    b_i from the controller's model at position y (m) and pressures p_p, p_n (Pa).
    """
    act = model.evaluate(y, 0.0, 0.0, p_p, p_n)
    m = model.params.mass * open_time
    return {2: m * act.b2, 3: m * act.b3, 4: m * act.b4, 5: m * act.b5,
            6: m * (act.b2 + act.b4), 7: m * (act.b3 + act.b5)}


# The force law's gains as the kernels' vector (ForceController.gains): w_f, w_f^2, xi,
# the force source (1: load cell), the band rule (1: force_step), the s_f step gain,
# the band margin, the fixed bands epsilon and beta (N), the one-sample open time (s).
(_OMEGA, _OMEGA2, _XI, _FROM_LOAD_CELL, _SIZED, _GAIN, _MARGIN, _EPSILON, _BETA, _OPEN,
 _NFORCE) = range(11)


@kernel
def force_bands(m, g, y, p_p, p_n, profile, n_modes):
    """
    Return (eps, beta) in N (ForceController.bands): fixed, or sized by the force steps.

    The force step of an isolated one-sample pulse of mode i is M b_i t_open ((B3) with
    the piston at rest, force_steps); eps = max(epsilon, g dtau_inner / 2), beta =
    max(beta, g dtau_full - eps, eps), g = band_margin x the s_f step gain.
    """
    if g[_SIZED] == 0.0:
        return g[_EPSILON], g[_BETA]
    b2, b3, b4, b5, _, _ = evaluate_model(m, y, 0.0, 0.0, p_p, p_n)
    mo = m[_MASS] * g[_OPEN]
    full = max(mo * (b2 + b4), mo * (b3 + b5))
    if n_modes == 3:
        inner = full
    elif profile == PRESSURISING:
        inner = max(mo * b2, mo * b5)
    else:
        inner = max(mo * b3, mo * b4)
    gain = g[_MARGIN] * g[_GAIN]
    eps = max(g[_EPSILON], 0.5 * gain * inner)
    beta = max(g[_BETA], max(gain * full - eps, eps))
    return eps, beta


@kernel
def force_step(filt, coef, d1, d2, m, sel, g, t, y, p_p, p_n, force, tau_d, n_modes, rule,
               dwell):
    """
    One sample of the master's force law (App. A, (B1) corrected, Table XII).

    Return (mode, s_f, e_f, profile, eps, beta): the force error filtered, its two
    backward differences, s_f = e'' / w_f^2 + 2 xi e' / w_f + e, the E1 profile rule
    (7 modes) and the bands, then the region of s_f.
    """
    if g[_FROM_LOAD_CELL] != 0.0:
        tau = -force       # force the piston exerts on the hand (-tau_h, Sec. V-C)
    else:
        tau = model_actuator_force(m, p_p, p_n)
    ef = filter_step(filt, 0, coef, 0, tau - tau_d)
    ef1 = diff_step(d1, 0, t, ef)
    ef2 = diff_step(d2, 0, t, ef1)
    s = ef2 / g[_OMEGA2] + 2 * g[_XI] * ef1 / g[_OMEGA] + ef       # (B1), corrected
    e1 = (m[_PS] + m[_PE]) - (p_p + p_n)                          # (B4)
    profile = PRESSURISING
    if n_modes == 7:
        profile = select_profile(sel, rule, dwell, t, 0.0, 0.0, 0.0, 0.0, e1)
    eps, beta = force_bands(m, g, y, p_p, p_n, profile, n_modes)
    return region_mode(s, eps, beta, n_modes, profile), s, ef, profile, eps, beta


class ForceController:
    """Master force switching law for 3 or 7 modes; one mode per sample."""

    #: The parameter groups of the law itself (besides its model rig).
    PARAM_GROUPS = ('force',)

    def __init__(self, n_modes=7, params: Optional[ForceParams] = None,
                 model: Optional[RigParams] = None,
                 sample_rate=500.0):
        if n_modes not in (3, 7):
            raise ValueError(f'force control supports 3 or 7 modes, not {n_modes}')
        self.n_modes = n_modes
        self.sample_rate = sample_rate
        compile_kernels()        # its filters, model and profile rule run compiled
        params = (params or ForceParams()).validate()
        self.model = ActuatorModel(model or RigParams())
        self._filter = Butterworth2(params.filter_cutoff, sample_rate)
        self._d1 = Differentiator()
        self._d2 = Differentiator()
        self.selector = ProfileSelector('E1')
        self.gains = np.zeros(_NFORCE)
        self.set_params(force=params, model=self.model.params)

    def set_params(self, force: Optional[ForceParams] = None, model: Optional[RigParams] = None):
        """
        Take new gains and bands (force) or model rig; the filter state stays.

        The open time of a one-sample pulse comes from the model rig's valve delays,
        the s_f step gain from the force gains: both are derived here, once.
        """
        if force is not None:
            self.params = force.validate()
            self.selector.set_rule('E1', force.dwell)
            sized = force.band_rule == 'force_step'
            self.gain = surface_step_gain(force, self.sample_rate) if sized else 1.0
            self.epsilon, self.beta = force.epsilon, force.beta
        if model is not None:
            self.model.set_params(model)
            self.open_time = pulse_open_time(1.0 / self.sample_rate, model.opening_delay,
                                             model.closing_delay)
        p, g = self.params, self.gains
        g[_OMEGA], g[_OMEGA2], g[_XI] = p.omega, p.omega ** 2, p.xi
        g[_FROM_LOAD_CELL] = float(p.force_source == 'load_cell')
        g[_SIZED] = float(p.band_rule == 'force_step')
        g[_GAIN], g[_MARGIN] = self.gain, p.band_margin
        g[_EPSILON], g[_BETA], g[_OPEN] = p.epsilon, p.beta, self.open_time

    def bands(self, y, p_p, p_n, profile):
        """
        Return (eps, beta) in N for the measured state (``force.band_rule``).

        'fixed': force.epsilon, force.beta.  'force_step': sized by the force step per
        sample of the inner and the full action (module docstring; kernel force_bands).
        """
        eps, beta = force_bands(self.model.vector, self.gains, float(y), float(p_p),
                                float(p_n), int(profile), self.n_modes)
        return float(eps), float(beta)

    def step(self, t, meas, tau_d):
        """
        One sample from the measurement and the desired force tau_d (N).

        The controlled force is ``force.force_source``: 'load_cell' (default) uses the
        interaction force the piston exerts on what holds it, -F_load (the paper's
        e_f = -tau_h - tau_e of Sec. V-C); 'pressures' uses the actuator force
        tau = A_P P_P - A_N P_N - (A_P - A_N) P_atm (App. A, tau' = M y''').
        """
        mode, s, ef, profile, eps, beta = force_step(
            self._filter.state, self._filter.coefficients, self._d1.state, self._d2.state,
            self.model.vector, self.selector.state, self.gains, float(t), float(meas.y),
            float(meas.p_p), float(meas.p_n), float(meas.force), float(tau_d), self.n_modes,
            self.selector.rule_code, float(self.selector.dwell))
        self.epsilon, self.beta = float(eps), float(beta)
        return ControlOutput(one_hot(int(mode)), 0.0, float(s), float(ef), 0.0, 0.0,
                             int(profile))
