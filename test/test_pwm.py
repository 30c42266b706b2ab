"""PWM scheduler properties (MODEL.md s.5)."""

import random

from hypothesis import given
from hypothesis import strategies as st

from pneumatic_pwm_ctrl.core.laws.mapping import duty_map, VENTING
from pneumatic_pwm_ctrl.core.laws.model import Actuation
from pneumatic_pwm_ctrl.core.pwm.modes import mode_of, MODE_VALVES, switches_between
from pneumatic_pwm_ctrl.core.pwm.scheduler import PwmScheduler, quantise

duties = st.lists(st.floats(0.0, 1.0), min_size=9, max_size=9).filter(lambda d: sum(d) > 0)


@given(duties, st.integers(1, 50))
def test_quantisation_keeps_the_slot_sum_exact(raw, n):
    """Slot counts sum to the period and are within one slot of d_i n."""
    total = sum(raw)
    d = [x / total for x in raw]
    counts = quantise(d, n)
    assert sum(counts) == n
    assert all(abs(c - x * n) < 1.0 + 1e-9 for c, x in zip(counts, d))


def _period_modes(sched, duty):
    return [mode_of(sched.step(0.0, duty)) for _ in range(sched.period_slots)]


@given(st.floats(-1, 1), st.floats(0, 1e4), st.floats(0, 1e4), st.floats(0, 1e4),
       st.floats(0, 1e4))
def test_at_most_two_modes_per_period_and_no_forbidden_state(u, b2, b3, b4, b5):
    """A map's duty gives <= 2 modes a period, in the slot counts the duty quantises to."""
    act = Actuation(b2, b3, b4, b5, 0.0, 0.0)
    sched = PwmScheduler(5)
    duty = duty_map(u, act, 7, VENTING)
    modes = _period_modes(sched, duty)
    assert len(set(modes)) <= 2
    counts = quantise(duty, 5)
    assert sorted(modes) == sorted(m for m in range(1, 10) for _ in range(counts[m - 1]))


def test_mode_runs_are_contiguous_and_start_with_the_last_mode():
    """Paper: a period containing the previous period's last mode starts with it."""
    sched = PwmScheduler(5)
    d = [0.0] * 9
    d[0], d[5] = 0.4, 0.6          # M1 2 slots, M6 3 slots
    first = _period_modes(sched, d)
    assert first in ([1, 1, 6, 6, 6], [6, 6, 6, 1, 1])
    second = _period_modes(sched, d)
    assert second[0] == first[-1]
    assert len([i for i in range(4) if second[i] != second[i + 1]]) == 1


def test_reordering_reduces_switches_on_realistic_sequences():
    """
    On random slowly varying u through the 7-mode map, ordering saves switches.

    On every sequence strictly fewer, and at least a quarter fewer in total (measured:
    0.55-0.62 of the unordered count on each of these 20 sequences).
    """
    rng = random.Random(1)
    totals = [0, 0]
    for trial in range(20):
        act = Actuation(*(rng.uniform(100, 5000) for _ in range(4)), 0.0, 0.0)
        u, us = 0.0, []
        for _ in range(300):
            u = max(-1.0, min(1.0, u + rng.gauss(0, 0.15)))
            us.append(u)
        counts = []
        for reorder in (True, False):
            s = PwmScheduler(5, reorder=reorder)
            for u in us:
                d = duty_map(u, act, 7, VENTING if trial % 2 else 0)
                for _ in range(5):
                    s.step(0.0, d)
            counts.append(s.switches)
        assert counts[0] < counts[1], (trial, counts)
        totals = [totals[0] + counts[0], totals[1] + counts[1]]
    assert totals[0] <= 0.75 * totals[1], totals


def test_switch_count_is_valve_transitions():
    """M1 -> M6 is two switches; M6 -> M4 one (Sec. II example)."""
    assert switches_between(MODE_VALVES[0], MODE_VALVES[5]) == 2
    assert switches_between(MODE_VALVES[5], MODE_VALVES[3]) == 1
    s = PwmScheduler(1)
    for mode in (6, 4, 4, 1, 7):
        d = [0.0] * 9
        d[mode - 1] = 1.0
        s.step(0.0, d)
    assert s.switches == 2 + 1 + 0 + 1 + 2


def test_one_slot_period_applies_the_mode_now():
    """period_slots = 1: each step returns the commanded mode (switched controllers)."""
    s = PwmScheduler(1)
    for mode in (7, 3, 1, 2, 6):
        d = [0.0] * 9
        d[mode - 1] = 1.0
        assert mode_of(s.step(0.0, d)) == mode
