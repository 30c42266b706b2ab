"""Beyond the paper: delay-aware PWM, error-carrying quantisation, 9-mode stiffness."""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.laws.mapping import duty_map, VENTING
from pneumatic_pwm_ctrl.core.laws.model import Actuation, ActuatorModel, mode_jerks
from pneumatic_pwm_ctrl.core.laws.stiffness import StiffnessMapping
from pneumatic_pwm_ctrl.core.loop.experiment import run
from pneumatic_pwm_ctrl.core.params import PlantParams, StiffnessParams
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
from pneumatic_pwm_ctrl.core.pwm.modes import MODE_VALVES
from pneumatic_pwm_ctrl.core.pwm.scheduler import PwmScheduler
import pytest

SLOT = 0.002
PAIRS = [(1, 6), (1, 2), (2, 6), (1, 4), (4, 6), (1, 7), (5, 7), (3, 7)]


def delivered_open_time(duty_pulse, pair, periods, compensate, carry):
    """Run a delayed-valve plant through the scheduler; return (open, commanded) of a valve."""
    base, pulse = pair
    plant = PneumaticPlant(params=PlantParams.from_dict({'position_noise': 0.0}))
    sched = PwmScheduler(5, carry=carry, delay_compensation=compensate)
    d = [0.0] * 9
    d[base - 1], d[pulse - 1] = 1.0 - duty_pulse, duty_pulse
    valve = next(i for i in range(4) if MODE_VALVES[pulse - 1][i] and
                 not MODE_VALVES[base - 1][i])
    t = 0.0
    for _ in range(periods * 5):
        plant.command(t, sched.step(t, d))
        t += SLOT
        plant.advance(t)
    plant.command(t, (0, 0, 0, 0))
    plant.advance(t + 0.01)
    return plant.open_time[valve], duty_pulse * t


@settings(max_examples=40, deadline=None)
@given(st.floats(0.03, 0.97), st.sampled_from(PAIRS))
def test_compensated_pulses_deliver_the_commanded_open_time(duty, pair):
    """Delay-aware PWM with carry: open time within one slot of d x elapsed (1.3/0.2 ms)."""
    opened, wanted = delivered_open_time(duty, pair, 60, True, True)
    assert abs(opened - wanted) <= SLOT + 1e-9


def test_uncompensated_short_pulses_lose_air():
    """
    Paper's PWM at d = 0.2 loses 1.1 ms per rising edge.

    The mode ordering merges the 2 ms pulses of consecutive periods (M1 M1 M1 M1 M6 |
    M6 M1 ...), so each 4 ms pulse is open 2.9 ms: 72.5 % of the commanded air, not the
    45 % of isolated 2 ms pulses.
    """
    opened, wanted = delivered_open_time(0.2, (1, 6), 50, False, False)
    assert opened == pytest.approx(0.725 * wanted, rel=0.02)
    fixed, _ = delivered_open_time(0.2, (1, 6), 50, True, True)
    assert abs(fixed - wanted) <= SLOT


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=60), st.booleans())
def test_carried_quantisation_error_stays_within_one_slot(us, compensate):
    """Sigma-delta per mode: |carry| < 1 slot for any duty sequence of the 7-mode map."""
    act = Actuation(3000.0, 2500.0, 2000.0, 3500.0, 0.0, 0.0)
    sched = PwmScheduler(5, carry=True, delay_compensation=compensate)
    for u in us:
        d = duty_map(u, act, 7, VENTING)
        for _ in range(5):
            sched.step(0.0, d)
        assert max(abs(c) for c in sched.carry) <= 1.0 + 1e-9


def test_carry_makes_the_average_duty_exact():
    """A constant duty of 0.34 (0.2 resolution) averages to 0.34 with carry, 0.4 without."""
    for carry, expected in ((True, 0.34), (False, 0.4)):
        sched = PwmScheduler(5, carry=carry)
        d = [0.0] * 9
        d[0], d[5] = 0.66, 0.34
        slots = [sched.step(0.0, d) for _ in range(5 * 100)]
        share = np.mean([v == (1, 0, 0, 1) for v in slots])
        assert share == pytest.approx(expected, abs=0.011)


@settings(max_examples=100, deadline=None)
@given(st.floats(-1, 1), st.floats(10, 1e4), st.floats(10, 1e4), st.floats(10, 1e4),
       st.floats(10, 1e4), st.floats(-1e3, 1e3), st.floats(1.2e5, 2.8e5), st.floats(1.2e5, 2.8e5))
def test_nine_mode_map_keeps_the_averaged_model(u, b2, b3, b4, b5, f, pp, pn):
    """Whatever pair the stiffness map picks, sum d_i f_i = f + b u (eq. (9))."""
    m = StiffnessMapping(ActuatorModel(), StiffnessParams(pressure_sum=4e5))
    act = Actuation(b2, b3, b4, b5, f, 0.0)
    d = m.duty(u, act, pp, pn)
    assert sum(d) == pytest.approx(1.0) and sum(1 for x in d if x > 1e-12) <= 2
    expected = f + ((b2 + b4) * u if u >= 0 else (b3 + b5) * u)
    avg = sum(x * y for x, y in zip(d, mode_jerks(act)))
    assert avg == pytest.approx(expected, abs=1e-6 * (1e4 + abs(f)))


@pytest.mark.parametrize('setpoint', [3.2e5, 4.0e5, 4.8e5])
def test_stiffness_loop_holds_the_pressure_sum_on_the_e5_sine(setpoint):
    """
    MBC9 holds P_P + P_N on E5 (20 mm, 1.5 Hz).

    After 1 s the mean sum is within 0.25 bar of the set point and 90 % of the samples
    within 0.7 bar, while the tracking error stays under 1.5 mm RMS.
    """
    sc = load_scenario('E5').with_overrides({'stiffness': {'pressure_sum': setpoint}})
    r = run(sc, 'MBC9', 0)
    d = r.actuators['actuator'].data
    s = (d['p_p'] + d['p_n'])[r.t > 1.0]
    assert abs(s.mean() - setpoint) < 0.25e5
    assert np.quantile(np.abs(s - setpoint), 0.9) < 0.7e5
    assert r.metrics['rms_mm'] < 1.5


def test_pressure_sum_set_point_changes_live_and_refuses_bad_values():
    """MBC9's set point moves while running; NaN, out of range or a non-9-mode law fail."""
    from pneumatic_pwm_ctrl.core.laws.controllers import make_position_controller
    law = make_position_controller('MBC9')
    law.set_pressure_sum(4.5e5)
    assert law.stiffness.pressure_sum == 4.5e5
    for bad in (float('nan'), 1.0, 1e9):
        with pytest.raises(ValueError):
            law.set_pressure_sum(bad)
    assert law.stiffness.pressure_sum == 4.5e5
    with pytest.raises(ValueError, match='9 modes'):
        make_position_controller('MBC7').set_pressure_sum(4e5)
