"""
core.safety.guard: stamp gates, plausibility bounds, soft limits and the plant interlock.

Properties over many random inputs (hypothesis) where the rule is a closed form:
a soft limit is tripped exactly when the piston is outside the window (until it is
back by the hysteresis; latched, until released), a stamp gate passes exactly the
fresh, ordered stamps.
"""

from hypothesis import given, settings, strategies as st
from pneumatic_pwm_ctrl.core.params import ParameterError, SafetyParams
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
from pneumatic_pwm_ctrl.core.pwm.modes import MODE_VALVES
from pneumatic_pwm_ctrl.core.safety.guard import (CLOSED_VALVES, LOCKSTEP_LEAD, SAFE_DUTY,
                                                  SensorBounds, SoftLimit, StampGate)
from pneumatic_pwm_ctrl.core.safety.validation import check_duty, check_valves
import pytest

DT_NS = 2_000_000
MS = 1_000_000


def test_safe_state_is_mode_m1_all_closed():
    assert check_duty(SAFE_DUTY) == '' and SAFE_DUTY[0] == 1.0
    assert MODE_VALVES[0] == CLOSED_VALVES and check_valves(CLOSED_VALVES) == ''


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(-20, 20), min_size=1, max_size=40))
def test_lockstep_gate_passes_exactly_on_grid_stamps_ahead_of_the_answered(steps):
    gate = StampGate('x', DT_NS, True, 0.05, 0.01)
    done = -1
    for k in steps:
        for t in (k * DT_NS, k * DT_NS + 1):
            reason = gate.check(t, floor_ns=done * DT_NS if done >= 0 else None)
            on_grid = t % DT_NS == 0 and t >= 0
            fresh = done < 0 or done < k <= done + LOCKSTEP_LEAD
            assert (reason == '') == (on_grid and fresh), (t, done, reason)
            if not reason:
                done = k
                gate.accept(t)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(-200, 200), min_size=1, max_size=40), st.integers(0, 10 ** 12))
def test_realtime_gate_passes_exactly_fresh_increasing_stamps(offsets_ms, now):
    gate = StampGate('x', DT_NS, False, 0.05, 0.01)
    last = None
    for off in offsets_ms:
        t = now + off * MS
        reason = gate.check(t, now)
        ok = t >= 0 and -50 <= off <= 10 and (last is None or t > last)
        assert (reason == '') == ok, (off, last, reason)
        if ok:
            gate.accept(t)
            last = t
    later = now + 60 * MS                  # a stamp 60 ms old always exists
    assert 'stale' in StampGate('j', DT_NS, False, 0.05, 0.01).check(later - 60 * MS, later)


def test_gate_reasons_name_the_problem():
    gate = StampGate('pressure_p', DT_NS, False, 0.05, 0.01)
    now = 10 ** 12
    assert 'stale' in gate.check(now - 51 * MS, now)
    assert 'future' in gate.check(now + 11 * MS, now)
    gate.accept(now)
    assert 'duplicates' in gate.check(now, now)
    assert 'out of order' in gate.check(now - MS, now)
    assert 'negative' in gate.check(-1, now)
    lock = StampGate('reference', DT_NS, True, 0.05, 0.01)
    assert 'grid' in lock.check(DT_NS + 7)
    assert 'stale' in lock.check(3 * DT_NS, floor_ns=3 * DT_NS)
    assert 'ahead' in lock.check(6 * DT_NS, floor_ns=3 * DT_NS)


def test_sensor_bounds():
    b = SensorBounds(SafetyParams(), stroke=0.1)
    assert b.joint_state(0.0, 0.1, 5.0) == ''
    assert 'outside' in b.joint_state(0.07, 0.0, 0.0)
    assert 'velocity' in b.joint_state(0.0, 6.0, 0.0)
    assert 'non-finite' in b.joint_state(float('nan'), 0.0, 0.0)
    assert b.pressure('pressure_p', 3e5) == ''
    for p in (0.0, -1.0, 2e6, float('inf'), float('nan')):
        assert b.pressure('pressure_p', p) != ''
    assert b.force('load_cell', -100.0) == '' and b.force('load_cell', 1e4) != ''


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-0.06, 0.06), min_size=1, max_size=60))
def test_soft_limit_trips_outside_and_clears_only_back_inside_by_the_hysteresis(ys):
    lim = SoftLimit(-0.046, 0.046, 0.002)
    tripped = False
    for y in ys:
        if not tripped and abs(y) > 0.046:
            tripped = True
        elif tripped and abs(y) <= 0.044:
            tripped = False
        assert lim.update(y) == tripped, y


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-0.06, 0.06), min_size=1, max_size=60))
def test_latched_soft_limit_holds_from_the_first_excursion_on(ys):
    """Hold (hardware): tripped exactly once y has left the window, wherever y goes next."""
    lim = SoftLimit(-0.046, 0.046, 0.002, latch=True)
    left = False
    for y in ys:
        left = left or abs(y) > 0.046
        assert lim.update(y) == left, y
    assert lim.trips == int(left)
    if left:
        assert 'released' in lim.clear(0.0) and not lim.update(0.0)


def test_soft_limit_release_lets_the_piston_come_back_but_not_go_further():
    lim = SoftLimit(-0.046, 0.046, 0.002)
    assert lim.update(0.047) and lim.trips == 1
    assert 'released' in lim.clear(0.047)
    assert not lim.update(0.0475)          # within the hysteresis of the release point
    assert not lim.update(0.046)           # back inside: armed as usual again
    assert lim.update(0.0465) and lim.trips == 2
    lim.clear(0.0465)
    assert lim.update(0.049) and lim.trips == 3   # excursion grew: trips again
    assert lim.clear(0.0) and not lim.update(0.0)
    assert 'not tripped' in lim.clear(0.0)
    lim2 = SoftLimit.from_params(SafetyParams(), 0.1)
    assert (lim2.low, lim2.high) == (pytest.approx(-0.046), pytest.approx(0.046))
    with pytest.raises(ValueError):
        SoftLimit(0.01, -0.01, 0.0)


def test_safety_params_are_validated():
    with pytest.raises(ParameterError, match='sensor_timeout'):
        SafetyParams.from_dict({'sensor_timeout': 0.0})
    with pytest.raises(ParameterError, match='max_pressure'):
        SafetyParams.from_dict({'max_pressure': float('nan')})


@pytest.mark.parametrize('bad', [(1, 1, 0, 0), (0, 0, 1, 1), (1, 1, 1, 1), (2, 0, 0, 0),
                                 (0, 0, 0), (0.5, 0, 0, 0)])
def test_plant_interlock_refuses_forbidden_or_malformed_valves(bad):
    plant = PneumaticPlant()
    with pytest.raises(ValueError):
        plant.command(0.0, bad)
    plant.advance(0.01)
    ref = PneumaticPlant()      # never commanded: the refused command changed nothing
    ref.advance(0.01)
    assert plant.measure(0.01) == ref.measure(0.01)


def test_offline_runner_holds_m1_at_the_soft_limit():
    """hold: a reference past the soft window stops the loop at the limit, not the end stop."""
    import numpy as np
    from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
    from pneumatic_pwm_ctrl.core.loop.experiment import run_position
    from pneumatic_pwm_ctrl.core.safety.guard import SAFE_DUTY
    sc = load_scenario('E1')
    sc.duration = 1.5
    sc.reference = {'kind': 'steps', 'levels': [0.049], 'hold': 10.0}
    sc.params = dict(sc.params, safety={'soft_limit_recovery': 'hold'})
    d = run_position(sc, 'MBC7', 0).actuators['actuator'].data
    y, duty = d['y_true'], d['duty']
    crossed = int(np.argmax(y > 0.046))
    assert crossed > 0, 'the step never reached the soft limit'
    held = np.all(duty[crossed + 1:] == np.array(SAFE_DUTY), axis=1)
    assert held.all(), 'after the trip every sample is M1'
    assert y.max() < 0.05 - 1e-4, f'hit the end stop: max y {y.max()}'
    assert np.all(d['fault'][crossed + 1:] == 1), 'every held sample says soft_limit'
    sc.params = dict(sc.params, safety={'soft_limit_margin': 0.0, 'soft_limit_hysteresis': 0.0,
                                        'soft_limit_recovery': 'hold'})
    d0 = run_position(sc, 'MBC7', 0).actuators['actuator'].data
    assert not np.all(d0['duty'][crossed + 1:] == np.array(SAFE_DUTY), axis=1).all()


@settings(max_examples=200, deadline=None)
@given(st.floats(1e-3, 1.0), st.floats(0.0, 2.0),
       st.lists(st.floats(0.0, 3.0), min_size=1, max_size=30))
def test_reference_watchdog_states_follow_the_reference_age(timeout, hold, ages):
    """ReferenceWatchdog: fresh -> the reference; stale -> hold for ``hold`` s -> M1."""
    from pneumatic_pwm_ctrl.core.safety.guard import ReferenceWatchdog
    wd = ReferenceWatchdog(timeout, hold)
    t, since = 0.0, None
    for k, age in enumerate(sorted(ages)):        # one silence that grows
        t = 10.0 + age
        ref, state = wd.step(t, 10.0, ('fresh',), lambda k=k: ('hold', k))
        if t - 10.0 <= timeout:
            assert (ref, state) == (('fresh',), '')
            continue
        since = t if since is None else since
        if t - since <= hold:
            assert state == 'reference_hold' and ref[0] == 'hold'
            assert ref == wd.held                # taken at the silence's first sample
        else:
            assert (ref, state) == (None, 'no_reference')
    assert wd.holds == (1 if since is not None else 0)
    ref, state = wd.step(t + 1.0, t + 1.0, ('fresh',), None)   # a fresh reference
    assert (ref, state) == (('fresh',), '') and wd.since is None
