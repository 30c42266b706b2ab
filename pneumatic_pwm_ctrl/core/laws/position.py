"""
Position laws: the MBC sliding-mode controller (Sec. IV) and the SC baselines.

Integral sliding surface (eq. (11); (12) and (15) corrected, MODEL.md s.6), e = y - y_d:

    s  = e'' + 3 w e' + 3 w^2 e + w^3 int(e)
    u_hat = y_d''' - f - 3 w e'' - 3 w^2 e' - w^3 e                      (15)
    K  = beta_gm (alpha |f| + eta_p) + (beta_gm - 1) |u_hat|              (18)
    u  = (u_hat - K sgn(s)) / b6  (>= 0)   or  / b7  (< 0), clipped to [-1, 1]  (17)

The switched controllers (MODEL.md s.7, ref. [30]) pick one mode per sample from the
same s: SC3 M7 / M1 / M6 by s > eps, |s| <= eps, s < -eps; SC7 adds the half modes
M3|M5 (eps < s <= beta) and M2|M4 (-beta <= s < -eps), the choice by the sign of E1.
"""

from typing import Any, NamedTuple, Optional

import numpy as np

from . import registry as laws
from .mapping import duty_into, PRESSURISING, ProfileSelector, select_profile
from .model import Actuation, ActuatorModel, B_FLOOR, evaluate_model
from .signals import StateEstimator
from .stiffness import StiffnessMapping
from .._jit import kernel
from ..params import EstimatorParams, MBCParams, RigParams, SCParams, StiffnessParams


class ControlOutput(NamedTuple):
    """
    One sample of a law: the duty 9-vector and what controller_state carries of it.

    The fields after ``duty`` are core/topics.py LAW_STATE_FIELDS, in that order
    (test/test_topics.py): input u, surface s, drift f, b6, b7 and the 7-mode profile
    in force (0 pressurising, 1 venting, 2 the 9-mode map).
    """

    duty: Any
    u: float
    s: float
    f: float
    b6: float
    b7: float
    profile: int


def one_hot(mode: int) -> list:
    """Duty vector that runs ``mode`` for the whole period."""
    d = [0.0] * 9
    d[mode - 1] = 1.0
    return d


# The surface's state array: int(e), the previous sample's t and e, whether there was
# one, the anti-windup freeze of the next integration.
_INTEGRAL, _T_PREV, _E_PREV, _HAS_PREV, _FREEZE, _NSURF = range(6)


@kernel
def surface_step(st, m, t, y, yv, ya, p_p, p_n, r0, r1, r2, w, w3, use_integral):
    """
    One sample of eq. (11) and the model: (s, e, e', e'', b2, b3, b4, b5, f, E1).

    st: the surface state, m: the model vector (core.laws.model), y and its estimated
    y', y'' against the reference (r0, r1, r2), bandwidth w (rad/s) and w3 = w ** 3;
    the integral of e by the trapezoid rule, held while st[_FREEZE] (anti-windup).
    """
    b2, b3, b4, b5, f, e1_gap = evaluate_model(m, y, yv, ya, p_p, p_n)
    e0, e1, e2 = y - r0, yv - r1, ya - r2
    if st[_HAS_PREV] != 0.0 and t > st[_T_PREV] and st[_FREEZE] == 0.0:
        st[_INTEGRAL] += 0.5 * (e0 + st[_E_PREV]) * (t - st[_T_PREV])
    st[_T_PREV] = t
    st[_E_PREV] = e0
    st[_HAS_PREV] = 1.0
    if use_integral:
        s = e2 + 3 * w * e1 + 3 * w * w * e0 + w3 * st[_INTEGRAL]
    else:
        s = e2 + 2 * w * e1 + w * w * e0
    return s, e0, e1, e2, b2, b3, b4, b5, f, e1_gap


class IntegralSurface:
    """
    Measured errors and the sliding surface s of eq. (11) (bandwidth w per call).

    The bandwidth is an argument of :meth:`update`, not a copy held here: the law that
    owns the surface owns its w.  The state lives in an array for the kernel
    :func:`surface_step`; ``integral`` and ``freeze`` read and write it.
    """

    def __init__(self, model: ActuatorModel, estimator: StateEstimator, integral=True):
        self.use_integral = integral
        self.model = model
        self.estimator = estimator
        self.state = np.zeros(_NSURF)

    @property
    def integral(self) -> float:
        """Return int(e) dt so far (m s)."""
        return float(self.state[_INTEGRAL])

    @integral.setter
    def integral(self, value: float) -> None:
        self.state[_INTEGRAL] = value

    @property
    def freeze(self) -> bool:
        """Tell whether the next sample skips the integration (anti-windup)."""
        return bool(self.state[_FREEZE])

    @freeze.setter
    def freeze(self, value: bool) -> None:
        self.state[_FREEZE] = 1.0 if value else 0.0

    def update(self, t: float, meas, ref, w: float) -> tuple:
        """Return (s, e, e', e'', actuation) at time t, bandwidth w (rad/s)."""
        yv, ya = self.estimator(t, meas.y, meas.p_p, meas.p_n, meas.force)
        (s, e0, e1, e2, b2, b3, b4, b5, f, gap) = surface_step(
            self.state, self.model.vector, float(t), float(meas.y), yv, ya, float(meas.p_p),
            float(meas.p_n), float(ref[0]), float(ref[1]), float(ref[2]), float(w),
            float(w ** 3), bool(self.use_integral))
        return (float(s), float(e0), float(e1), float(e2),
                Actuation(float(b2), float(b3), float(b4), float(b5), float(f), float(gap)))


def build_surface(model_rig: Optional[RigParams], estimator_params: Optional[EstimatorParams],
                  sample_rate: float, integral: bool = True) -> IntegralSurface:
    """Return an IntegralSurface on a fresh model and estimator (``integral``: eq. (11))."""
    model = ActuatorModel(model_rig or RigParams())
    est = StateEstimator(estimator_params or EstimatorParams(), model, sample_rate)
    return IntegralSurface(model, est, integral)


# The MBC's gains as the kernel's vector (MBCController.gains): w, w^3, beta_gm,
# alpha, eta, the boundary layer and the anti-windup flag.
_W, _W3, _BETA_GM, _ALPHA, _ETA, _LAYER, _ANTI_WINDUP, _NGAIN = range(8)


@kernel
def mbc_step(surf, m, sel, gains, duty, t, y, yv, ya, p_p, p_n, r0, r1, r2, r3, n_modes,
             rule, dwell, use_integral):
    """
    One MBC sample (eqs. (11), (15), (17), (18)): writes D into ``duty`` for 3, 5, 7 modes.

    Return (u, s, f, b6, b7, profile, b2, b3, b4, b5, E1); surf, sel: the surface's and
    the profile selector's state, m: the model vector, gains: MBCController.gains; y' and
    y'' come from the estimator.  9 modes: u only (profile 2), the stiffness map makes D.
    """
    s, e0, e1, e2, b2, b3, b4, b5, f, gap = surface_step(
        surf, m, t, y, yv, ya, p_p, p_n, r0, r1, r2, gains[_W], gains[_W3], use_integral)
    w = gains[_W]
    u_hat = r3 - f - 3 * w * e2 - 3 * w * w * e1 - gains[_W3] * e0
    k_gain = (gains[_BETA_GM] * (gains[_ALPHA] * abs(f) + gains[_ETA])
              + (gains[_BETA_GM] - 1.0) * abs(u_hat))
    if gains[_LAYER] > 0.0:
        sg = min(max(s / gains[_LAYER], -1.0), 1.0)
    else:
        sg = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    v = u_hat - k_gain * sg
    b6 = b2 + b4
    b7 = b3 + b5
    u = v / max(b6, B_FLOOR) if v >= 0.0 else v / max(b7, B_FLOOR)
    if gains[_ANTI_WINDUP] != 0.0:
        # Conditional integration: hold int(e) while u saturates in the direction
        # the integral is pushing it.
        surf[_FREEZE] = 1.0 if abs(u) >= 1.0 and (u > 0.0) == (e0 < 0.0) else 0.0
    u = min(max(u, -1.0), 1.0)
    profile = PRESSURISING
    if n_modes == 9:
        profile = 2
    else:
        if n_modes == 7:
            profile = select_profile(sel, rule, dwell, t, b2, b3, b4, b5, gap)
        duty_into(duty, u, b2, b3, b4, b5, n_modes, profile)
    return u, s, f, b6, b7, profile, b2, b3, b4, b5, gap


class MBCController:
    """
    Model-based PWM sliding-mode position control for 3, 5, 7 or 9 modes (eqs. 11-18).

    9 modes (beyond the paper) map u through core.laws.stiffness.StiffnessMapping, which
    keeps eq. (9) and steers P_P + P_N to ``stiffness.pressure_sum``.  ``model`` is the
    controller's rig description (the rig with the ``model`` overrides resolved).  Each
    sample is the estimator's kernel and :func:`mbc_step`.
    """

    #: The parameter groups of the law itself (besides its model rig).
    PARAM_GROUPS = ('mbc', 'stiffness')

    def __init__(self, n_modes=7, params: Optional[MBCParams] = None,
                 model: Optional[RigParams] = None,
                 estimator: Optional[EstimatorParams] = None, sample_rate=500.0,
                 stiffness: Optional[StiffnessParams] = None):
        if n_modes not in (3, 5, 7, 9):
            raise ValueError(f'MBC supports 3, 5, 7 or 9 modes, not {n_modes}')
        self.n_modes = n_modes
        self.surface = build_surface(model, estimator, sample_rate)
        self.selector = ProfileSelector()
        self.stiffness = None
        if n_modes == 9:
            self.stiffness = StiffnessMapping(self.surface.model, stiffness or StiffnessParams())
        self.gains = np.zeros(_NGAIN)
        self._duty = np.zeros(9)
        self.set_params(mbc=params or MBCParams())

    def set_params(self, mbc: Optional[MBCParams] = None, model: Optional[RigParams] = None,
                   stiffness: Optional[StiffnessParams] = None) -> None:
        """Take new gains (mbc), model rig or stiffness parameters; the state stays."""
        if mbc is not None:
            self.params = p = mbc.validate()
            self.selector.set_rule(mbc.profile_rule, mbc.profile_dwell)
            g = self.gains
            g[_W], g[_W3], g[_BETA_GM], g[_ALPHA] = p.omega, p.omega ** 3, p.beta_gm, p.alpha
            g[_ETA], g[_LAYER], g[_ANTI_WINDUP] = p.eta, p.boundary_layer, float(p.anti_windup)
        if model is not None:
            self.surface.model.set_params(model)
        if stiffness is not None and self.stiffness is not None:
            self.stiffness.set_params(stiffness)

    def set_pressure_sum(self, pressure_sum: float) -> None:
        """Change the 9-mode pressure-sum set point (Pa) while running."""
        if self.stiffness is None:
            raise ValueError('the pressure-sum set point needs 9 modes (MBC9)')
        pressure_sum = float(pressure_sum)
        if not 1e4 <= pressure_sum <= 4e6:     # also refuses NaN
            raise ValueError(f'pressure sum {pressure_sum} Pa outside [1e4, 4e6] Pa')
        self.stiffness.pressure_sum = pressure_sum

    def step(self, t: float, meas, ref) -> ControlOutput:
        """One sample: measurement (Measurement-like), ref (y_d, y_d', y_d'', y_d''')."""
        sf, sel = self.surface, self.selector
        yv, ya = sf.estimator(t, meas.y, meas.p_p, meas.p_n, meas.force)
        u, s, f, b6, b7, profile, b2, b3, b4, b5, gap = mbc_step(
            sf.state, sf.model.vector, sel.state, self.gains, self._duty, float(t),
            float(meas.y), float(yv), float(ya), float(meas.p_p), float(meas.p_n),
            float(ref[0]), float(ref[1]), float(ref[2]), float(ref[3]), self.n_modes,
            sel.rule_code, float(sel.dwell), bool(sf.use_integral))
        u, s, f, b6, b7 = float(u), float(s), float(f), float(b6), float(b7)
        if self.stiffness is not None:
            act = Actuation(float(b2), float(b3), float(b4), float(b5), f, float(gap))
            return ControlOutput(self.stiffness.duty(u, act, meas.p_p, meas.p_n), u, s, f,
                                 b6, b7, 2)
        return ControlOutput(self._duty.tolist(), u, s, f, b6, b7, int(profile))


@kernel
def region_mode(s, eps, beta, n_modes, profile):
    """
    Mode for switching variable s by the regions of Table XII (positive s -> M7 side).

    3 modes: M7 / M1 / M6.  7 modes: M7, M5|M3, M1, M2|M4, M6, the half modes
    pressurising (M5, M2) for profile 0 and venting (M3, M4) for profile 1.
    """
    if n_modes == 3:
        return 7 if s > eps else (6 if s < -eps else 1)
    if s > beta:
        return 7
    if s > eps:
        return 5 if profile == PRESSURISING else 3
    if s >= -eps:
        return 1
    if s >= -beta:
        return 2 if profile == PRESSURISING else 4
    return 6


class SwitchedController:
    """SC3 / SC7 baselines: one mode per sample from the regions of s (MODEL.md s.7)."""

    #: The parameter groups of the law itself (besides its model rig).
    PARAM_GROUPS = ('sc',)

    def __init__(self, n_modes=7, params: Optional[SCParams] = None,
                 model: Optional[RigParams] = None,
                 estimator: Optional[EstimatorParams] = None, sample_rate=500.0):
        if n_modes not in (3, 7):
            raise ValueError(f'SC supports 3 or 7 modes, not {n_modes}')
        self.n_modes = n_modes
        params = (params or SCParams()).validate()
        self.surface = build_surface(model, estimator, sample_rate, params.integral)
        self.selector = ProfileSelector('E1')
        self.set_params(sc=params)

    def set_params(self, sc: Optional[SCParams] = None,
                   model: Optional[RigParams] = None) -> None:
        """Take new thresholds and gains (sc) or model rig; the state stays."""
        if sc is not None:
            self.params = sc.validate()
            self.surface.use_integral = sc.integral
            self.selector.set_rule('E1', sc.dwell)
        if model is not None:
            self.surface.model.set_params(model)

    def step(self, t: float, meas, ref) -> ControlOutput:
        """One sample: the mode to apply now, as a one-hot duty vector."""
        p = self.params
        s, _, _, _, act = self.surface.update(t, meas, ref, p.omega)
        profile = self.selector.update(t, act) if self.n_modes == 7 else PRESSURISING
        mode = region_mode(s, p.epsilon, p.beta, self.n_modes, profile)
        u = {7: -1.0, 6: 1.0, 1: 0.0}.get(mode, -0.5 if mode in (3, 5) else 0.5)
        return ControlOutput(one_hot(mode), u, s, act.f, act.b2 + act.b4,
                             act.b3 + act.b5, profile)


#: The position laws by name: core/laws/registry.py (EXCITE: the identification excitation).
POSITION_LAWS = laws.POSITION_LAWS


def uses_pwm(name: str) -> bool:
    """
    Return True if law ``name`` commands a duty cycle over a PWM period (MBC).

    The switched laws (SC, the master force law) pick one mode per sample: their
    scheduler runs one-slot periods ("apply this mode now", MODEL.md s.5).
    """
    return laws.law(name).pwm


def pwm_slots_for(name: str, period_slots: int) -> int:
    """Slots per PWM period a controller needs: its own for MBC, 1 (mode now) otherwise."""
    return period_slots if uses_pwm(name) else 1
