"""Input checks (core/validation.py): what may reach a law or a valve."""

import itertools
import math

from hypothesis import given
from hypothesis import strategies as st
from pneumatic_pwm_ctrl.core.modes import MODE_VALVES
from pneumatic_pwm_ctrl.core.validation import check_duty, check_valves, finite, Watchdog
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


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=12))
def test_duty_check_accepts_exactly_the_valid_vectors(d):
    """Valid iff 9 finite values in [0, 1] summing to 1 within 1e-9."""
    valid = (len(d) == 9 and all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in d)
             and abs(sum(d) - 1.0) <= 1e-9)
    assert (check_duty(d) == '') == valid


@given(st.lists(st.floats(0.0, 1.0), min_size=9, max_size=9).filter(lambda d: sum(d) > 0))
def test_normalised_duties_pass(raw):
    """Any non-negative 9-vector scaled to sum 1 is accepted."""
    total = sum(raw)
    d = [x / total for x in raw]
    if abs(sum(d) - 1.0) <= 1e-9 and all(x <= 1.0 for x in d):
        assert check_duty(d) == ''


def test_finite_and_watchdog():
    """NaN/Inf are not finite; the watchdog expires after its timeout, not before."""
    assert finite(1.0, -2.0) and not finite(1.0, float('nan')) and not finite(float('inf'))
    w = Watchdog(0.05)
    assert w.expired(0.0)
    w.feed(1.0)
    assert not w.expired(1.04) and w.expired(1.0501)
    with pytest.raises(ValueError):
        Watchdog(0.0)
