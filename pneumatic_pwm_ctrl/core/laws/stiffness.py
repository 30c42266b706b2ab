"""
9-mode stiffness-holding duty map (beyond the paper, its Sec. VI future work; MODEL.md s.13).

The position law asks for an averaged jerk ``J = f + b6 u`` (u >= 0) or ``f + b7 u``
(u < 0), eq. (9).  Any two modes i, j whose jerks bracket J deliver it exactly with
``d_j = (J - f_i) / (f_j - f_i)``, ``d_i = 1 - d_j`` (eq. (6)), so among all such pairs
of the nine modes (Table I) this map picks the one whose averaged rate of change of
the chamber pressure sum is closest to

    Sigma'* = lambda (Sigma_ref - Sigma),      Sigma = P_P + P_N.

The mode rates follow from the same flows as the b_i (MODEL.md s.3):
``k r T Q_P / V_P = b2 M / A_P`` (M2), ``-b3 M / A_P`` (M3), ``-b4 M / A_N`` (M4),
``b5 M / A_N`` (M5), and sums of these for M6..M9; M8 (vent both) and M9 (pressurise
both) move the sum while barely moving the piston.  The pneumatic spring of the
actuator, ``K = k (A_P^2 P_P / V_P + A_N^2 P_N / V_N)``, grows with the pressure sum,
so holding Sigma holds the actuator's stiffness.
"""

from typing import Optional

from .model import Actuation, ActuatorModel, mode_jerks
from ..params import StiffnessParams
from ..pwm.modes import MODE_VALVES


def pneumatic_stiffness(model: ActuatorModel, y: float, p_p: float, p_n: float) -> float:
    """Return K = k (A_P^2 P_P / V_P + A_N^2 P_N / V_N) in N/m at position y."""
    p = model.params
    lp, ln = model.effective_lengths(y)
    return p.polytropic * (p.area_p * p_p / lp + p.area_n * p_n / ln)


def pressure_sum_for_stiffness(model: ActuatorModel, stiffness: float, y: float = 0.0) -> float:
    """Return the pressure sum that gives stiffness K at y with equal pressures (Pa)."""
    half = pneumatic_stiffness(model, y, 1.0, 1.0)
    return 2.0 * stiffness / half


class StiffnessMapping:
    """Pick the two-mode duty of the nine modes that also steers P_P + P_N."""

    def __init__(self, model, params: Optional[StiffnessParams] = None):
        self.model = model            # the law's ActuatorModel (shared, not copied)
        self._pair = None
        self.set_params(params or StiffnessParams())

    def set_params(self, params: StiffnessParams):
        """Take new stiffness parameters; the set point becomes params.pressure_sum."""
        self.params = params.validate()
        self.pressure_sum = params.pressure_sum

    def mode_rates(self, act: Actuation) -> tuple:
        """Return d(P_P + P_N)/dt of each mode from inflow alone (Pa/s), index i - 1."""
        m = self.model.params
        kp, kn = m.mass / m.area_p, m.mass / m.area_n
        qp = (act.b2 * kp, -act.b3 * kp)     # U1, U2 contributions
        qn = (act.b5 * kn, -act.b4 * kn)     # U3, U4 contributions
        return tuple(u1 * qp[0] + u2 * qp[1] + u3 * qn[0] + u4 * qn[1]
                     for u1, u2, u3, u4 in MODE_VALVES)

    def duty(self, u, act, p_p, p_n):
        """Return the duty 9-vector for input u in [-1, 1] (eq. (9) preserved)."""
        u = min(max(u, -1.0), 1.0)
        jerk = act.f + ((act.b2 + act.b4) * u if u >= 0.0 else (act.b3 + act.b5) * u)
        fj = mode_jerks(act)
        rates = self.mode_rates(act)
        want = self.params.bandwidth * (self.pressure_sum - (p_p + p_n))
        best, best_cost, last_cost = None, float('inf'), None
        for i in range(9):
            for j in range(9):
                if fj[i] > jerk or fj[j] < jerk:
                    continue
                if i == j:
                    if fj[i] != jerk:
                        continue
                    dj = 1.0
                else:
                    span = fj[j] - fj[i]
                    if span <= 1e-12:
                        continue
                    dj = (jerk - fj[i]) / span
                cost = abs((1.0 - dj) * rates[i] + dj * rates[j] - want)
                if (i, j) == self._pair:
                    last_cost = (cost, dj)
                if cost < best_cost:
                    best, best_cost = (i, j, dj), cost
        if best is None:            # cannot happen for |u| <= 1; keep the paper's map
            from .mapping import duty_pressurising
            return duty_pressurising(u, act.b2, act.b3, act.b4, act.b5)
        if (last_cost is not None
                and last_cost[0] <= best_cost * (1 + self.params.hysteresis) + 1.0):
            i, j = self._pair
            dj = last_cost[1]
        else:
            i, j, dj = best
            self._pair = (i, j)
        d = [0.0] * 9
        d[i] += 1.0 - dj
        d[j] += dj
        return d
