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

from . import registry as laws
from .mapping import duty_map, PRESSURISING, ProfileSelector
from .model import ActuatorModel, B_FLOOR
from .signals import StateEstimator
from .stiffness import StiffnessMapping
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


def one_hot(mode):
    """Duty vector that runs ``mode`` for the whole period."""
    d = [0.0] * 9
    d[mode - 1] = 1.0
    return d


class IntegralSurface:
    """
    Measured errors and the sliding surface s of eq. (11) (bandwidth w per call).

    The bandwidth is an argument of :meth:`update`, not a copy held here: the law that
    owns the surface owns its w.
    """

    def __init__(self, model: ActuatorModel, estimator: StateEstimator, integral=True):
        self.use_integral = integral
        self.model = model
        self.estimator = estimator
        self.integral = 0.0
        self._t = None
        self._e = 0.0
        self.freeze = False   # anti-windup: skip integration on this sample

    def update(self, t, meas, ref, w):
        """Return (s, e, e', e'', actuation) at time t, bandwidth w (rad/s)."""
        yv, ya = self.estimator(t, meas.y, meas.p_p, meas.p_n, meas.force)
        act = self.model.evaluate(meas.y, yv, ya, meas.p_p, meas.p_n)
        e0, e1, e2 = meas.y - ref[0], yv - ref[1], ya - ref[2]
        if self._t is not None and t > self._t and not self.freeze:
            self.integral += 0.5 * (e0 + self._e) * (t - self._t)
        self._t, self._e = t, e0
        if self.use_integral:
            s = e2 + 3 * w * e1 + 3 * w * w * e0 + w ** 3 * self.integral
        else:
            s = e2 + 2 * w * e1 + w * w * e0
        return s, e0, e1, e2, act


def build_surface(model_rig, estimator_params, sample_rate, integral=True):
    """Return an IntegralSurface on a fresh model and estimator (``integral``: eq. (11))."""
    model = ActuatorModel(model_rig or RigParams())
    est = StateEstimator(estimator_params or EstimatorParams(), model, sample_rate)
    return IntegralSurface(model, est, integral)


class MBCController:
    """
    Model-based PWM sliding-mode position control for 3, 5, 7 or 9 modes (eqs. 11-18).

    9 modes (beyond the paper) map u through core.laws.stiffness.StiffnessMapping, which
    keeps eq. (9) and steers P_P + P_N to ``stiffness.pressure_sum``.  ``model`` is the
    controller's rig description (the rig with the ``model`` overrides resolved).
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
        self.set_params(mbc=params or MBCParams())

    def set_params(self, mbc: Optional[MBCParams] = None, model: Optional[RigParams] = None,
                   stiffness: Optional[StiffnessParams] = None):
        """Take new gains (mbc), model rig or stiffness parameters; the state stays."""
        if mbc is not None:
            self.params = mbc.validate()
            self.selector.set_rule(mbc.profile_rule, mbc.profile_dwell)
        if model is not None:
            self.surface.model.set_params(model)
        if stiffness is not None and self.stiffness is not None:
            self.stiffness.set_params(stiffness)

    def set_pressure_sum(self, pressure_sum):
        """Change the 9-mode pressure-sum set point (Pa) while running."""
        if self.stiffness is None:
            raise ValueError('the pressure-sum set point needs 9 modes (MBC9)')
        pressure_sum = float(pressure_sum)
        if not 1e4 <= pressure_sum <= 4e6:     # also refuses NaN
            raise ValueError(f'pressure sum {pressure_sum} Pa outside [1e4, 4e6] Pa')
        self.stiffness.pressure_sum = pressure_sum

    def step(self, t, meas, ref):
        """One sample: measurement (Measurement-like), ref (y_d, y_d', y_d'', y_d''')."""
        p = self.params
        w = p.omega
        s, e0, e1, e2, act = self.surface.update(t, meas, ref, w)
        f = act.f
        u_hat = ref[3] - f - 3 * w * e2 - 3 * w * w * e1 - w ** 3 * e0
        k_gain = p.beta_gm * (p.alpha * abs(f) + p.eta) + (p.beta_gm - 1.0) * abs(u_hat)
        if p.boundary_layer > 0.0:
            sg = min(max(s / p.boundary_layer, -1.0), 1.0)
        else:
            sg = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
        v = u_hat - k_gain * sg
        b6, b7 = act.b2 + act.b4, act.b3 + act.b5
        u = v / max(b6, B_FLOOR) if v >= 0.0 else v / max(b7, B_FLOOR)
        if p.anti_windup:
            # Conditional integration: hold int(e) while u saturates in the direction
            # the integral is pushing it.
            self.surface.freeze = abs(u) >= 1.0 and (u > 0.0) == (e0 < 0.0)
        u = min(max(u, -1.0), 1.0)
        if self.stiffness is not None:
            duty = self.stiffness.duty(u, act, meas.p_p, meas.p_n)
            return ControlOutput(duty, u, s, f, b6, b7, 2)
        profile = self.selector.update(t, act) if self.n_modes == 7 else PRESSURISING
        return ControlOutput(duty_map(u, act, self.n_modes, profile), u, s, f, b6, b7, profile)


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

    def set_params(self, sc: Optional[SCParams] = None, model: Optional[RigParams] = None):
        """Take new thresholds and gains (sc) or model rig; the state stays."""
        if sc is not None:
            self.params = sc.validate()
            self.surface.use_integral = sc.integral
            self.selector.set_rule('E1', sc.dwell)
        if model is not None:
            self.surface.model.set_params(model)

    def step(self, t, meas, ref):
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


def uses_pwm(name):
    """
    Return True if law ``name`` commands a duty cycle over a PWM period (MBC).

    The switched laws (SC, the master force law) pick one mode per sample: their
    scheduler runs one-slot periods ("apply this mode now", MODEL.md s.5).
    """
    return laws.law(name).pwm


def pwm_slots_for(name, period_slots):
    """Slots per PWM period a controller needs: its own for MBC, 1 (mode now) otherwise."""
    return period_slots if uses_pwm(name) else 1
