"""
core.safety.arming without ROS: the plausibility rule and the state machine.

Property: whatever the sequence of events (arm requests with any sample, waits,
observed samples, disarms, emergency stops, clears), a valve command passes the
gate only while armed, never while e-stopped, and armed is reached only from a
sample that passed the rule after the last clear; checked against an independent
model of the rules written from the docstring.
"""

from hypothesis import given, settings, strategies as st
from pneumatic_pwm_ctrl.core.params import ArmingParams, RigParams
from pneumatic_pwm_ctrl.core.plant.cylinder import initial_pressures
from pneumatic_pwm_ctrl.core.plant.measurement import Measurement
from pneumatic_pwm_ctrl.core.safety.arming import (arm_check, ARMED, Arming, ESTOPPED, INACTIVE,
                                                   supply_threshold, WAITING)
from pneumatic_pwm_ctrl.core.safety.guard import CLOSED_VALVES
import pytest

RIG = RigParams()
ARM = ArmingParams()


def _meas(y=0.0, p_p=2e5, p_n=2e5):
    return Measurement(0.0, y, p_p, p_n, 0.0, 0.0, 0.0)


def test_threshold_is_the_stated_fraction_of_the_supply_span():
    assert supply_threshold(RIG, ARM) == pytest.approx(1e5 + 0.25 * 2e5)
    need = supply_threshold(RIG, ARM)
    assert arm_check(_meas(p_p=need, p_n=1e5), RIG, ARM) == ''
    assert 'no supply' in arm_check(_meas(p_p=need - 1.0, p_n=need - 1.0), RIG, ARM)
    assert arm_check(_meas(p_p=1e5, p_n=need + 1.0), RIG, ARM) == ''


def test_position_must_lie_inside_the_stroke():
    half = RIG.stroke / 2
    assert arm_check(_meas(y=half), RIG, ARM) == ''
    assert 'outside the stroke' in arm_check(_meas(y=-half - 1e-6), RIG, ARM)
    margin = ARM.with_changes(position_margin=0.01)
    assert 'outside the stroke' in arm_check(_meas(y=half - 0.005), RIG, margin)


def test_over_supply_and_non_finite_are_refused():
    ceiling = RIG.supply_pressure * 1.1
    assert arm_check(_meas(p_p=ceiling), RIG, ARM) == ''
    assert 'above the supply' in arm_check(_meas(p_n=ceiling + 1.0), RIG, ARM)
    assert 'not finite' in arm_check(_meas(y=float('nan')), RIG, ARM)
    assert arm_check(None, RIG, ARM) == 'no sensor sample yet'


def test_the_simulated_initial_state_is_plausible():
    from pneumatic_pwm_ctrl.core.params import PlantParams
    plant = PlantParams()
    assert arm_check(_meas(plant.initial_position, *initial_pressures(RIG, plant)), RIG,
                     ARM) == ''


def test_estop_latches_until_cleared_then_needs_a_new_arm():
    a = Arming(RIG, ARM)
    assert a.state == INACTIVE and a.gate((1, 0, 0, 1)) == CLOSED_VALVES
    assert a.arm(_meas()) == '' and a.gate((1, 0, 0, 1)) == (1, 0, 0, 1)
    assert a.emergency_stop('test') and not a.emergency_stop('again')
    assert a.gate((1, 0, 0, 1)) == CLOSED_VALVES
    assert 'clear it first' in a.arm(_meas())
    a.disarm()
    assert a.state == ESTOPPED
    assert a.clear() == '' and a.state == INACTIVE
    assert a.gate((1, 0, 0, 1)) == CLOSED_VALVES
    assert a.clear() == 'no emergency stop latched'
    assert a.arm(_meas()) == '' and a.armed
    assert a.counters == {'held_commands': 3, 'estops': 1, 'arms': 2}


def test_auto_arm_waits_for_the_first_plausible_sample():
    a = Arming(RIG, ARM, auto_arm=True)
    assert a.state == WAITING
    assert not a.observe(_meas(p_p=1e5, p_n=1e5))
    assert a.state == WAITING
    assert a.observe(_meas()) and a.state == ARMED
    assert not a.observe(_meas())


finite = {'allow_nan': False, 'allow_infinity': False}
measurements = st.one_of(
    st.none(),
    st.builds(_meas, st.floats(-0.08, 0.08, **finite), st.floats(0.5e5, 4e5, **finite),
              st.floats(0.5e5, 4e5, **finite)),
    st.just(_meas(y=float('nan'))))
valves = st.sampled_from([(0, 0, 0, 0), (1, 0, 0, 1), (0, 1, 1, 0), (1, 0, 0, 0),
                          (0, 0, 1, 0), (0, 1, 0, 1)])
events = st.lists(st.one_of(
    st.tuples(st.just('arm'), measurements), st.tuples(st.just('observe'), measurements),
    st.tuples(st.just('wait'), st.none()), st.tuples(st.just('disarm'), st.none()),
    st.tuples(st.just('estop'), st.none()), st.tuples(st.just('clear'), st.none()),
    st.tuples(st.just('gate'), valves)), max_size=60)


def _plausible(m):
    """Return the rule, written again from the docstring (not by calling arm_check)."""
    if m is None or m.y != m.y:
        return False
    high = max(m.p_p, m.p_n)
    return (abs(m.y) <= RIG.stroke / 2 and high >= 1e5 + 0.25 * (3e5 - 1e5)
            and high <= 3e5 * 1.1)


@settings(max_examples=400, deadline=None)
@given(events, st.booleans())
def test_no_command_passes_unless_armed_whatever_the_events(seq, auto):
    a = Arming(RIG, ARM, auto_arm=auto)
    est, armed, waiting = False, False, auto
    for kind, arg in seq:
        if kind == 'arm':
            a.arm(arg)
            if not est and not armed and _plausible(arg):
                armed, waiting = True, False
        elif kind == 'observe':
            a.observe(arg)
            if waiting and _plausible(arg):
                armed, waiting = True, False
        elif kind == 'wait':
            a.wait()
            if not est and not armed:
                waiting = True
        elif kind == 'disarm':
            a.disarm()
            if not est:
                armed = waiting = False
        elif kind == 'estop':
            a.emergency_stop()
            est, armed, waiting = True, False, False
        elif kind == 'clear':
            a.clear()
            est = False if est else est
        else:
            out = a.gate(arg)
            assert out == (arg if armed else CLOSED_VALVES)
            if est:
                assert out == CLOSED_VALVES
        assert a.armed == armed and a.estopped == est
        assert a.state == (ESTOPPED if est else ARMED if armed else
                           WAITING if waiting else INACTIVE)
