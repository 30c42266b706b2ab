"""
From one input u in [-1, 1] to a duty-cycle vector D (paper Tables II-IV, MODEL.md s.4).

``d(u) = (u_H - u) / (u_H - u_L)`` on each region; at most two modes are used, the
duties sum to 1, and the averaged jerk is ``sum_i d_i f_i = f + b6 u`` for u >= 0 and
``f + b7 u`` for u < 0 (eq. (9)) with every mapping, so one law serves 3, 5 and 7 modes.
"""

PRESSURISING = 0   # Table III: M7 M5 M1 M2 M6 (also the 5-mode mapping)
VENTING = 1        # Table IV:  M7 M3 M1 M4 M6


def _two(mode_a, d_a, mode_b):
    """Duty 9-vector with d_a on mode_a and 1 - d_a on mode_b."""
    d = [0.0] * 9
    d[mode_a - 1] = d_a
    d[mode_b - 1] += 1.0 - d_a
    return d


def duty_3mode(u):
    """Table II: u in [-1, 0] mixes M7/M1, u in [0, 1] mixes M1/M6."""
    u = min(max(u, -1.0), 1.0)
    if u < 0.0:
        return _two(7, -u, 1)          # d7 = d(u) = -u, d1 = 1 - d(u)
    return _two(1, 1.0 - u, 6)         # d1 = d(u) = 1 - u, d6 = u


def _four_region(u, g_pos, g_neg, half_pos, half_neg):
    """Tables III/IV with transition points g_pos (gamma_2|4) and g_neg (gamma_5|3)."""
    if u >= 0.0:
        if u < g_pos:                              # region 3 / 7
            return _two(1, (g_pos - u) / g_pos, half_pos)
        if g_pos >= 1.0:
            return _two(half_pos, 1.0, 6)
        return _two(half_pos, (1.0 - u) / (1.0 - g_pos), 6)   # region 4 / 8
    if u > -g_neg:                                 # region 2 / 6
        return _two(half_neg, -u / g_neg, 1)
    if g_neg >= 1.0:
        return _two(7, 0.0, half_neg)
    return _two(7, (-g_neg - u) / (1.0 - g_neg), half_neg)    # region 1 / 5


def _ratio(num, den):
    """Return num/den clamped to [0, 1]; 0 when den is 0 (then the full mode alone acts)."""
    if den <= 0.0:
        return 0.0
    return min(max(num / den, 0.0), 1.0)


def duty_pressurising(u, b2, b3, b4, b5):
    """Table III (5-mode and 7-mode pressurising): gamma_2 = b2/b6, gamma_5 = b5/b7."""
    u = min(max(u, -1.0), 1.0)
    return _four_region(u, _ratio(b2, b2 + b4), _ratio(b5, b3 + b5), 2, 5)


def duty_venting(u, b2, b3, b4, b5):
    """Table IV (7-mode venting): gamma_4 = b4/b6, gamma_3 = b3/b7."""
    u = min(max(u, -1.0), 1.0)
    return _four_region(u, _ratio(b4, b2 + b4), _ratio(b3, b3 + b5), 4, 3)


def duty_map(u, act, n_modes, profile=PRESSURISING):
    """D for ``n_modes`` in {3, 5, 7}; ``profile`` only matters for 7 modes."""
    if n_modes == 3:
        return duty_3mode(u)
    if n_modes == 5 or profile == PRESSURISING:
        return duty_pressurising(u, act.b2, act.b3, act.b4, act.b5)
    return duty_venting(u, act.b2, act.b3, act.b4, act.b5)


class ProfileSelector:
    """
    7-mode profile choice with a minimum dwell time (MODEL.md s.4).

    rule 'max_b': pressurise when the pressurising half-modes deliver more,
    b2 + b5 >= b3 + b4 (Sec. IV: "based on the larger output actuation b_i");
    rule 'E1': pressurise when E1 = (P_S + P_E) - (P_P + P_N) > 0 (eq. (B4));
    rules 'pressurising' and 'venting' fix the profile (Table III or IV).
    """

    RULES = ('max_b', 'E1', 'pressurising', 'venting')

    def __init__(self, rule='max_b', dwell=0.01):
        self.profile = VENTING if rule == 'venting' else PRESSURISING
        self._t_change = None
        self.set_rule(rule, dwell)

    def set_rule(self, rule, dwell):
        """Change the rule and the dwell (s); the profile in force stays."""
        if rule not in self.RULES:
            raise ValueError(f'unknown profile rule {rule!r}: use one of {self.RULES}')
        self.rule = rule
        self.dwell = dwell
        if rule in ('pressurising', 'venting'):
            self.profile = VENTING if rule == 'venting' else PRESSURISING

    def preferred(self, act):
        """Return the profile the rule asks for now, ignoring the dwell."""
        if self.rule == 'E1':
            return PRESSURISING if act.e1 > 0.0 else VENTING
        if self.rule in ('pressurising', 'venting'):
            return self.profile
        return PRESSURISING if act.b2 + act.b5 >= act.b3 + act.b4 else VENTING

    def update(self, t, act):
        """Return the profile in force at time t (changes at most once per dwell)."""
        want = self.preferred(act)
        if want != self.profile and (self._t_change is None
                                     or t - self._t_change >= self.dwell - 1e-12):
            self.profile = want
            self._t_change = t
        return self.profile
