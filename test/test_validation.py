"""Input checks (core/safety/validation.py): what may reach a law or a valve."""

import itertools
import math

from hypothesis import given
from hypothesis import strategies as st
from pneumatic_pwm_ctrl.core.pwm.modes import MODE_VALVES
from pneumatic_pwm_ctrl.core.safety.validation import check_duty, check_valves, finite, Watchdog
import pytest


def test_exactly_the_nine_table_i_modes_pass_the_valve_check():
    """Of the 16 on/off combinations, the 9 functional modes pass and the 7 others fail."""
    passed = {v for v in itertools.product((0, 1), repeat=4) if check_valves(v) == ''}
    assert passed == set(MODE_VALVES)
    assert 'supply and exhaust' in check_valves((1, 1, 0, 0))


@pytest.mark.parametrize('bad,word', [((0, 0, 0), '4 values'), ((0, 2, 0, 0), 'not 0 or 1'),
                                      ((0, 0, 1, 1), 'supply and exhaust')])
def test_bad_valve_commands_name_the_problem(bad, word):
    """Wrong length, non-binary value, forbidden pair: each has its reason."""
    assert word in check_valves(bad)


@st.composite
def valid_duties(draw):
    """Duty 9-vectors by construction: one mode, two modes (the maps), or slot counts."""
    shape = draw(st.sampled_from(('one', 'two', 'slots')))
    d = [0.0] * 9
    if shape == 'one':
        d[draw(st.integers(0, 8))] = 1.0
    elif shape == 'two':
        i, j = draw(st.lists(st.integers(0, 8), min_size=2, max_size=2, unique=True))
        x = draw(st.floats(0.0, 1.0))
        d[i], d[j] = x, 1.0 - x
    else:
        n = draw(st.integers(1, 1000))
        cuts = sorted(draw(st.lists(st.integers(0, n), min_size=8, max_size=8)))
        counts = [b - a for a, b in zip([0] + cuts, cuts + [n])]
        d = [c / n for c in counts]
    return d


@given(valid_duties())
def test_every_valid_duty_vector_passes(d):
    """9 values in [0, 1] summing to 1 (within rounding) pass."""
    assert check_duty(d) == ''


#: One defect each: (how to break a valid duty, word of the reason).
DEFECTS = {
    'short': (lambda d, x: d[:8], '9 values'),
    'long': (lambda d, x: d + [0.0], '9 values'),
    'nan': (lambda d, x: [math.nan] + d[1:], 'non-finite'),
    'inf': (lambda d, x: d[:8] + [math.inf], 'non-finite'),
    'negative': (lambda d, x: [d[0] + x, -x] + d[2:], 'outside [0, 1]'),
    'above_one': (lambda d, x: [1.0 + x] + [-x / 8] * 8, 'outside [0, 1]'),
    'sum': (lambda d, x: [d[0] * 0.5] + d[1:] if d[0] > 1e-6 else [0.5] + d[1:], 'sums to'),
}


@given(valid_duties(), st.sampled_from(sorted(DEFECTS)), st.floats(1e-6, 0.5))
def test_every_broken_duty_vector_is_refused_with_its_reason(d, defect, x):
    """A valid vector with one defect (length, NaN, range, sum) is refused, naming it."""
    broken, word = DEFECTS[defect]
    reason = check_duty(broken(list(d), x))
    assert reason and word in reason, (defect, reason)


def test_finite_and_watchdog():
    """NaN/Inf are not finite; the watchdog expires after its timeout, not before."""
    assert finite(1.0, -2.0) and not finite(1.0, float('nan')) and not finite(float('inf'))
    w = Watchdog(0.05)
    assert w.expired(0.0)
    w.feed(1.0)
    assert not w.expired(1.04) and w.expired(1.0501)
    with pytest.raises(ValueError):
        Watchdog(0.0)
