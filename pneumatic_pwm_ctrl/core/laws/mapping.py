"""
From one input u in [-1, 1] to a duty-cycle vector D (paper Tables II-IV, MODEL.md s.4).

``d(u) = (u_H - u) / (u_H - u_L)`` on each region; at most two modes are used, the
duties sum to 1, and the averaged jerk is ``sum_i d_i f_i = f + b6 u`` for u >= 0 and
``f + b7 u`` for u < 0 (eq. (9)) with every mapping, so one law serves 3, 5 and 7 modes.
"""

import numpy as np

from .._jit import kernel

PRESSURISING = 0   # Table III: M7 M5 M1 M2 M6 (also the 5-mode mapping)
VENTING = 1        # Table IV:  M7 M3 M1 M4 M6

#: Profile rules as the kernels' codes (ProfileSelector.RULES in this order).
RULES = ('max_b', 'E1', 'pressurising', 'venting')


@kernel
def _two(out, mode_a, d_a, mode_b):
    """Write the duty 9-vector with d_a on mode_a and 1 - d_a on mode_b into ``out``."""
    for i in range(9):
        out[i] = 0.0
    out[mode_a - 1] = d_a
    out[mode_b - 1] += 1.0 - d_a


@kernel
def _four_region(out, u, g_pos, g_neg, half_pos, half_neg):
    """Tables III/IV with transition points g_pos (gamma_2|4) and g_neg (gamma_5|3)."""
    if u >= 0.0:
        if u < g_pos:                              # region 3 / 7
            _two(out, 1, (g_pos - u) / g_pos, half_pos)
        elif g_pos >= 1.0:
            _two(out, half_pos, 1.0, 6)
        else:
            _two(out, half_pos, (1.0 - u) / (1.0 - g_pos), 6)   # region 4 / 8
    elif u > -g_neg:                               # region 2 / 6
        _two(out, half_neg, -u / g_neg, 1)
    elif g_neg >= 1.0:
        _two(out, 7, 0.0, half_neg)
    else:
        _two(out, 7, (-g_neg - u) / (1.0 - g_neg), half_neg)    # region 1 / 5


@kernel
def _ratio(num, den):
    """Return num/den clamped to [0, 1]; 0 when den is 0 (then the full mode alone acts)."""
    if den <= 0.0:
        return 0.0
    return min(max(num / den, 0.0), 1.0)


@kernel
def duty_into(out, u, b2, b3, b4, b5, n_modes, profile):
    """
    Write D for ``n_modes`` in {3, 5, 7} into ``out`` (9 entries); u is clipped to [-1, 1].

    Table II (3 modes): u in [-1, 0] mixes M7/M1, u in [0, 1] mixes M1/M6.  Table III
    (5 modes, and 7 modes pressurising): gamma_2 = b2/b6, gamma_5 = b5/b7.  Table IV
    (7 modes venting): gamma_4 = b4/b6, gamma_3 = b3/b7.
    """
    u = min(max(u, -1.0), 1.0)
    if n_modes == 3:
        if u < 0.0:
            _two(out, 7, -u, 1)          # d7 = d(u) = -u, d1 = 1 - d(u)
        else:
            _two(out, 1, 1.0 - u, 6)     # d1 = d(u) = 1 - u, d6 = u
    elif n_modes == 5 or profile == PRESSURISING:
        _four_region(out, u, _ratio(b2, b2 + b4), _ratio(b5, b3 + b5), 2, 5)
    else:
        _four_region(out, u, _ratio(b4, b2 + b4), _ratio(b3, b3 + b5), 4, 3)


@kernel
def select_profile(st, rule, dwell, t, b2, b3, b4, b5, e1):
    """
    Return the 7-mode profile in force at time t; st = [profile, t_change, has_change].

    rule codes of RULES: 0 max_b (pressurise when b2 + b5 >= b3 + b4), 1 E1 (when
    E1 > 0), 2 and 3 fixed; the profile changes at most once per ``dwell`` s.
    """
    if rule == 1:
        want = PRESSURISING if e1 > 0.0 else VENTING
    elif rule >= 2:
        want = int(st[0])
    else:
        want = PRESSURISING if b2 + b5 >= b3 + b4 else VENTING
    if want != int(st[0]) and (st[2] == 0.0 or t - st[1] >= dwell - 1e-12):
        st[0] = want
        st[1] = t
        st[2] = 1.0
    return int(st[0])


def _duty(u: float, b2: float, b3: float, b4: float, b5: float, n_modes: int,
          profile: int) -> list:
    out = np.zeros(9)
    duty_into(out, float(u), float(b2), float(b3), float(b4), float(b5), n_modes, profile)
    return out.tolist()


def duty_3mode(u: float) -> list:
    """Table II: u in [-1, 0] mixes M7/M1, u in [0, 1] mixes M1/M6."""
    return _duty(u, 0.0, 0.0, 0.0, 0.0, 3, PRESSURISING)


def duty_pressurising(u: float, b2: float, b3: float, b4: float, b5: float) -> list:
    """Table III (5-mode and 7-mode pressurising): gamma_2 = b2/b6, gamma_5 = b5/b7."""
    return _duty(u, b2, b3, b4, b5, 5, PRESSURISING)


def duty_venting(u: float, b2: float, b3: float, b4: float, b5: float) -> list:
    """Table IV (7-mode venting): gamma_4 = b4/b6, gamma_3 = b3/b7."""
    return _duty(u, b2, b3, b4, b5, 7, VENTING)


def duty_map(u: float, act, n_modes: int, profile: int = PRESSURISING) -> list:
    """D for ``n_modes`` in {3, 5, 7}; ``profile`` only matters for 7 modes."""
    return _duty(u, act.b2, act.b3, act.b4, act.b5, n_modes, profile)


class ProfileSelector:
    """
    7-mode profile choice with a minimum dwell time (MODEL.md s.4).

    rule 'max_b': pressurise when the pressurising half-modes deliver more,
    b2 + b5 >= b3 + b4 (Sec. IV: "based on the larger output actuation b_i");
    rule 'E1': pressurise when E1 = (P_S + P_E) - (P_P + P_N) > 0 (eq. (B4));
    rules 'pressurising' and 'venting' fix the profile (Table III or IV).  The state
    [profile, t_change, has_change] is an array for the kernel :func:`select_profile`.
    """

    RULES = RULES

    def __init__(self, rule: str = 'max_b', dwell: float = 0.01):
        self.state = np.array([float(VENTING if rule == 'venting' else PRESSURISING), 0.0, 0.0])
        self.set_rule(rule, dwell)

    @property
    def profile(self) -> int:
        """Return the profile in force (PRESSURISING or VENTING)."""
        return int(self.state[0])

    def set_rule(self, rule: str, dwell: float) -> None:
        """Change the rule and the dwell (s); the profile in force stays."""
        if rule not in self.RULES:
            raise ValueError(f'unknown profile rule {rule!r}: use one of {self.RULES}')
        self.rule = rule
        self.rule_code = self.RULES.index(rule)
        self.dwell = dwell
        if rule in ('pressurising', 'venting'):
            self.state[0] = VENTING if rule == 'venting' else PRESSURISING

    def update(self, t: float, act) -> int:
        """Return the profile in force at time t (changes at most once per dwell)."""
        return self.update_from(t, act.b2, act.b3, act.b4, act.b5, act.e1)

    def update_from(self, t: float, b2: float, b3: float, b4: float, b5: float,
                    e1: float) -> int:
        """Return the profile in force at time t from b2..b5 (m/s^3) and E1 (Pa)."""
        return select_profile(self.state, self.rule_code, float(self.dwell), float(t),
                              float(b2), float(b3), float(b4), float(b5), float(e1))
