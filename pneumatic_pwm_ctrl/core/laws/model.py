"""
What the controllers see: b_i, f and E1 from measurements (MODEL.md section 3).

Third-order model (paper eqs. (1)-(3) corrected: their "y-double-dot" is the jerk):

    y''' = f + (k r T / M) (Q_P / L_P - Q_N / L_N) + tau_Ext' / M
    f    = -(b_v / M) y'' - (k / M) (A_P P_P / L_P + A_N P_N / L_N) y'
    b2 = c_P Q(P_S, P_P)   b3 = c_P Q(P_P, P_E)   b4 = c_N Q(P_N, P_E)   b5 = c_N Q(P_S, P_N)
    b6 = b2 + b4   b7 = b3 + b5   b8 = b4 - b3   b9 = b5 - b2,   c_q = k r T / (M L_q)

and in mode Mi the jerk is f_i = f + (-1)^i b_i (f_1 = f).  The parameters are the
controller's own: the rig (RigParams) with the ``model`` group's overrides applied
(``ModelParams.resolve``), never the simulator's state.  Each b_i uses the sonic
conductance of its own valve (b2: U1, b3: U2, b4: U4, b5: U3).
"""

from collections import namedtuple
from typing import Optional

import numpy as np

from .._jit import kernel
from ..params import RigParams
from ..plant import flow

Actuation = namedtuple('Actuation', 'b2 b3 b4 b5 f e1')
Actuation.__doc__ = 'Mode gains b2..b5 (m/s^3), drift f (m/s^3) and E1 = (P_S+P_E)-(P_P+P_N) (Pa).'

#: Smallest b treated as nonzero (m/s^3): guards the divisions by b6, b7 in the laws.
B_FLOOR = 1e-6

# Index layout of the model vector handed to the kernels (ActuatorModel.vector).
(_KRT_M, _HALF, _LP0, _LN0, _PS, _PE, _C1, _C2, _C3, _C4, _BCR, _RLAM, _TEMP, _VISC,
 _MASS, _POLY, _AP, _AN, _PATM, _NMODEL) = range(20)


def model_vector(p: RigParams, v=None) -> np.ndarray:
    """Pack the controller's rig description into the kernels' float vector (in place)."""
    v = np.zeros(_NMODEL) if v is None else v
    v[_KRT_M] = p.polytropic * p.gas_constant * p.temperature / p.mass
    v[_HALF] = p.stroke / 2
    v[_LP0], v[_LN0] = p.dead_volume_p / p.area_p, p.dead_volume_n / p.area_n
    v[_PS], v[_PE] = p.supply_pressure, p.exhaust_pressure
    v[_C1], v[_C2], v[_C3], v[_C4] = (p.conductance_1, p.conductance_2, p.conductance_3,
                                      p.conductance_4)
    v[_BCR], v[_RLAM], v[_TEMP] = p.critical_ratio, p.laminar_ratio, p.temperature
    v[_VISC], v[_MASS], v[_POLY] = p.viscous, p.mass, p.polytropic
    v[_AP], v[_AN], v[_PATM] = p.area_p, p.area_n, p.atmospheric_pressure
    return v


@kernel
def evaluate_model(m, y, yd, ydd, p_p, p_n):
    """
    Return (b2, b3, b4, b5, f, E1) of model vector m at y (m), y' (m/s), y'' (m/s^2).

    L_P = V_P / A_P and L_N = V_N / A_N with dead volumes, y clamped to the stroke;
    the flows through an open valve in its intended direction, a reversed pressure
    difference (P_P > P_S, say) clamped at 0, so b_i >= 0.
    """
    half = m[_HALF]
    yc = min(max(y, -half), half)
    lp = half + yc + m[_LP0]
    ln = half - yc + m[_LN0]
    cp = m[_KRT_M] / lp
    cn = m[_KRT_M] / ln
    ps, pe = m[_PS], m[_PE]
    q2, q3, q4, q5 = flow.valve_flows(ps, pe, p_p, p_n, m[_C1], m[_C2], m[_C3], m[_C4],
                                      m[_BCR], m[_RLAM], m[_TEMP])
    f = (-(m[_VISC] / m[_MASS]) * ydd
         - (m[_POLY] / m[_MASS]) * (m[_AP] * p_p / lp + m[_AN] * p_n / ln) * yd)
    return cp * q2, cp * q3, cn * q4, cn * q5, f, (ps + pe) - (p_p + p_n)


@kernel
def model_actuator_force(m, p_p, p_n):
    """Return tau = A_P P_P - A_N P_N - (A_P - A_N) P_atm (N) of model vector m."""
    return m[_AP] * p_p - m[_AN] * p_n - (m[_AP] - m[_AN]) * m[_PATM]


class ActuatorModel:
    """
    Evaluate the controller's model of one actuator each sample (MODEL.md s.3).

    ``vector`` is the rig description packed for the kernels (evaluate_model); a
    parameter change repacks it in place, so every kernel caller holding it sees it.
    """

    def __init__(self, params: Optional[RigParams] = None):
        self.vector = np.zeros(_NMODEL)
        self.set_params(params or RigParams())

    def set_params(self, params: RigParams) -> None:
        """Take the model's rig description (the rig with model overrides resolved)."""
        self.params = params.validate()
        model_vector(self.params, self.vector)

    def effective_lengths(self, y: float) -> tuple:
        """L_P = V_P / A_P and L_N = V_N / A_N with dead volumes, y clamped to the stroke."""
        m = self.vector
        half = m[_HALF]
        y = min(max(y, -half), half)
        return (float(half + y + m[_LP0]), float(half - y + m[_LN0]))

    def evaluate(self, y: float, yd: float, ydd: float, p_p: float, p_n: float) -> Actuation:
        """Return Actuation(b2, b3, b4, b5, f, E1) at position y (m), y' (m/s), y'' (m/s^2)."""
        return Actuation(*evaluate_model(self.vector, float(y), float(yd), float(ydd),
                                         float(p_p), float(p_n)))

    def actuator_force(self, p_p: float, p_n: float) -> float:
        """Return the actuator force tau = A_P P_P - A_N P_N - (A_P - A_N) P_atm (N)."""
        return float(model_actuator_force(self.vector, float(p_p), float(p_n)))


def mode_jerks(act: Actuation) -> tuple:
    """Return the nine mode jerks f_i = f + (-1)^i b_i (eq. (3)), index i - 1."""
    b2, b3, b4, b5, f = act.b2, act.b3, act.b4, act.b5, act.f
    b6, b7 = b2 + b4, b3 + b5
    b8, b9 = b4 - b3, b5 - b2
    return (f, f + b2, f - b3, f + b4, f - b5, f + b6, f - b7, f + b8, f - b9)
