"""
ISO 6358 valve mass flow with a laminar branch (MODEL.md section 2).

``Q(pu, pd)`` in kg/s through an open valve from pressure ``pu`` to ``pd``:

    r = pd / pu
    Q = C rho0 pu sqrt(T0/T)                                   r <= b_cr   (choked)
    Q = C rho0 pu sqrt(T0/T) sqrt(1 - ((r - b_cr)/(1 - b_cr))^2)  b_cr < r <= r_lam
    Q = Q(r_lam) (1 - r) / (1 - r_lam)                         r > r_lam   (laminar)

The laminar branch is linear in ``pu - pd`` (its slope does not depend on ``pu``),
so the flow is smooth through zero, continuous at both break points, and odd:
``Q(pd, pu) = -Q(pu, pd)``.
"""

import math

from .._jit import kernel

RHO0 = 1.185      # kg/m^3, ISO 6358 reference density
T0 = 293.15       # K, ISO 6358 reference temperature


@kernel
def mass_flow(pu, pd, conductance, critical_ratio, laminar_ratio, temperature):
    """Signed mass flow (kg/s) from ``pu`` to ``pd`` through sonic conductance C."""
    if pu >= pd:
        hi, lo, sign = pu, pd, 1.0
    else:
        hi, lo, sign = pd, pu, -1.0
    if hi <= 0.0:
        return 0.0
    k = conductance * RHO0 * math.sqrt(T0 / temperature)
    r = lo / hi
    if r <= critical_ratio:
        return sign * k * hi
    if r <= laminar_ratio:
        x = (r - critical_ratio) / (1.0 - critical_ratio)
        return sign * k * hi * math.sqrt(1.0 - x * x)
    x = (laminar_ratio - critical_ratio) / (1.0 - critical_ratio)
    slope = k * math.sqrt(1.0 - x * x) / (1.0 - laminar_ratio)
    return sign * slope * (hi - lo)


@kernel
def valve_flows(p_s, p_e, p_p, p_n, c1, c2, c3, c4, critical_ratio, laminar_ratio,
                temperature):
    """
    Return the four open-valve flows of MODEL.md s.3, each clamped at 0 (kg/s).

    (Q(P_S, P_P) through U1, Q(P_P, P_E) through U2, Q(P_N, P_E) through U4, Q(P_S, P_N)
    through U3): the flows behind b2, b3, b4 and b5, each through its own valve's
    sonic conductance C1..C4.  A reversed pressure difference gives no useful
    actuation, hence 0.
    """
    b, r, t = critical_ratio, laminar_ratio, temperature
    return (max(mass_flow(p_s, p_p, c1, b, r, t), 0.0), max(mass_flow(p_p, p_e, c2, b, r, t), 0.0),
            max(mass_flow(p_n, p_e, c4, b, r, t), 0.0), max(mass_flow(p_s, p_n, c3, b, r, t), 0.0))
