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

from ..params import RigParams
from ..plant import flow

Actuation = namedtuple('Actuation', 'b2 b3 b4 b5 f e1')
Actuation.__doc__ = 'Mode gains b2..b5 (m/s^3), drift f (m/s^3) and E1 = (P_S+P_E)-(P_P+P_N) (Pa).'

#: Smallest b treated as nonzero (m/s^3): guards the divisions by b6, b7 in the laws.
B_FLOOR = 1e-6


class ActuatorModel:
    """Evaluate the controller's model of one actuator each sample (MODEL.md s.3)."""

    def __init__(self, params: Optional[RigParams] = None):
        self.set_params(params or RigParams())

    def set_params(self, params: RigParams):
        """Take the model's rig description (the rig with model overrides resolved)."""
        self.params = params.validate()
        p = self.params
        self._krt_m = p.polytropic * p.gas_constant * p.temperature / p.mass
        self._half = p.stroke / 2

    def effective_lengths(self, y):
        """L_P = V_P / A_P and L_N = V_N / A_N with dead volumes, y clamped to the stroke."""
        p = self.params
        y = min(max(y, -self._half), self._half)
        return (self._half + y + p.dead_volume_p / p.area_p,
                self._half - y + p.dead_volume_n / p.area_n)

    def evaluate(self, y, yd, ydd, p_p, p_n):
        """Return Actuation(b2, b3, b4, b5, f, E1) at position y (m), y' (m/s), y'' (m/s^2)."""
        p = self.params
        lp, ln = self.effective_lengths(y)
        cp = self._krt_m / lp
        cn = self._krt_m / ln
        ps, pe = p.supply_pressure, p.exhaust_pressure
        # Flows through an open valve in its intended direction; a reversed pressure
        # difference (P_P > P_S, say) gives no useful actuation: clamped at 0, b_i >= 0.
        q2, q3, q4, q5 = flow.valve_flows(ps, pe, float(p_p), float(p_n), p.conductance_1,
                                          p.conductance_2, p.conductance_3, p.conductance_4,
                                          p.critical_ratio, p.laminar_ratio, p.temperature)
        b2, b3, b4, b5 = cp * q2, cp * q3, cn * q4, cn * q5
        f = (-(p.viscous / p.mass) * ydd
             - (p.polytropic / p.mass) * (p.area_p * p_p / lp + p.area_n * p_n / ln) * yd)
        return Actuation(b2, b3, b4, b5, f, (ps + pe) - (p_p + p_n))

    def actuator_force(self, p_p, p_n):
        """Return the actuator force tau = A_P P_P - A_N P_N - (A_P - A_N) P_atm (N)."""
        p = self.params
        return p.area_p * p_p - p.area_n * p_n - (p.area_p - p.area_n) * p.atmospheric_pressure


def mode_jerks(act: Actuation):
    """Return the nine mode jerks f_i = f + (-1)^i b_i (eq. (3)), index i - 1."""
    b2, b3, b4, b5, f = act.b2, act.b3, act.b4, act.b5, act.f
    b6, b7 = b2 + b4, b3 + b5
    b8, b9 = b4 - b3, b5 - b2
    return (f, f + b2, f - b3, f + b4, f - b5, f + b6, f - b7, f + b8, f - b9)
