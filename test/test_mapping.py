"""Duty-cycle maps of Tables II-IV: the averaged model f + b u (eq. (9)) for every map."""

from hypothesis import given, settings
from hypothesis import strategies as st
from pneumatic_pwm_ctrl.core.laws.mapping import duty_map, PRESSURISING, ProfileSelector, VENTING
from pneumatic_pwm_ctrl.core.laws.model import Actuation, mode_jerks
import pytest

b = st.floats(0.0, 1e4)
maps = st.sampled_from([(3, PRESSURISING), (5, PRESSURISING), (7, PRESSURISING),
                        (7, VENTING)])


def averaged_jerk(duty, act):
    """sum_i d_i f_i (eq. (6))."""
    return sum(d * f for d, f in zip(duty, mode_jerks(act)))


@settings(max_examples=400)
@given(b, b, b, b, st.floats(-1e4, 1e4), st.floats(-1.0, 1.0), maps)
def test_every_map_averages_to_f_plus_b_u(b2, b3, b4, b5, f, u, m):
    """Average sum d_i f_i = f + b6 u (u >= 0) or f + b7 u (u < 0); duties sum to 1."""
    act = Actuation(b2, b3, b4, b5, f, 0.0)
    duty = duty_map(u, act, *m)
    assert sum(duty) == pytest.approx(1.0, abs=1e-12)
    assert all(-1e-12 <= d <= 1 + 1e-12 for d in duty)
    assert sum(1 for d in duty if d > 1e-12) <= 2
    expected = f + ((b2 + b4) * u if u >= 0 else (b3 + b5) * u)
    assert averaged_jerk(duty, act) == pytest.approx(expected, abs=1e-9 * (1e4 + abs(f)))


@given(b, b, b, b, maps)
def test_averaged_jerk_is_continuous_and_monotonic_in_u(b2, b3, b4, b5, m):
    """A fine sweep of u never decreases the averaged jerk and has no jumps."""
    act = Actuation(b2, b3, b4, b5, 0.0, 0.0)
    us = [-1 + 2 * i / 400 for i in range(401)]
    jerks = [averaged_jerk(duty_map(u, act, *m), act) for u in us]
    scale = max(b2 + b4, b3 + b5, 1e-9)
    for a, c in zip(jerks, jerks[1:]):
        assert c >= a - 1e-9 * scale
        assert c - a <= scale * 2 / 400 * 1.0001 + 1e-9


def test_mode_sets_are_the_papers():
    """3 modes use M1/M6/M7; 5 adds M2/M5; 7-mode venting uses M3/M4."""
    act = Actuation(100.0, 200.0, 300.0, 400.0, 0.0, 0.0)
    used = {n: set() for n in ('3', '5', '7v')}
    for i in range(-20, 21):
        u = i / 20
        for key, args in (('3', (3,)), ('5', (5,)), ('7v', (7, VENTING))):
            used[key] |= {k + 1 for k, d in enumerate(duty_map(u, act, *args)) if d > 0}
    assert used['3'] == {1, 6, 7}
    assert used['5'] == {1, 2, 5, 6, 7}
    assert used['7v'] == {1, 3, 4, 6, 7}


def test_profile_selector_respects_the_dwell():
    """E1 rule: pressurise when E1 > 0; no second change within the dwell time."""
    sel = ProfileSelector('E1', dwell=0.04)
    pos, neg = Actuation(1, 1, 1, 1, 0, 1e4), Actuation(1, 1, 1, 1, 0, -1e4)
    assert sel.update(0.0, neg) == VENTING
    assert sel.update(0.01, pos) == VENTING
    assert sel.update(0.039, pos) == VENTING
    assert sel.update(0.04, pos) == PRESSURISING
    max_b = ProfileSelector('max_b', dwell=0.0)
    assert max_b.update(0.0, Actuation(1.0, 5.0, 5.0, 1.0, 0, 0)) == VENTING
    assert max_b.update(0.1, Actuation(5.0, 1.0, 1.0, 5.0, 0, 0)) == PRESSURISING


def test_fixed_profiles_never_change():
    """'pressurising' and 'venting' rules hold Table III or IV whatever the state."""
    for rule, prof in (('pressurising', PRESSURISING), ('venting', VENTING)):
        sel = ProfileSelector(rule, dwell=0.0)
        for e1 in (-1e5, 1e5):
            assert sel.update(0.0, Actuation(1.0, 9.0, 9.0, 1.0, 0.0, e1)) == prof
