"""The simulator's physics: conservation laws, valve delays, end stops, the third-order model."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
from pneumatic_pwm_ctrl.core.laws.model import ActuatorModel, mode_jerks
from pneumatic_pwm_ctrl.core.params import PlantParams, RigParams
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
from pneumatic_pwm_ctrl.core.pwm.modes import MODE_VALVES
import pytest

IDEAL = {'position_noise': 0.0, 'pressure_noise': 0.0, 'force_noise': 0.0,
         'coulomb_friction': 0.0, 'static_friction': 0.0, 'opening_delay': 0.0,
         'closing_delay': 0.0, 'integration_step': 1e-6}


def plant(**kw):
    """Noise-free, friction-free, delay-free plant with overrides."""
    return PneumaticPlant.with_values(**{**IDEAL, **kw})


def test_sealed_chambers_keep_p_v_to_the_k_constant():
    """All valves closed, piston pushed by an external force: P V^k is invariant."""
    p = plant(polytropic=1.2)
    k = p.rig.polytropic
    vp0, vn0 = p.chamber_volumes()
    inv0 = (p.x[2] * vp0 ** k, p.x[3] * vn0 ** k)
    t = 0.0
    for force in (20.0, -30.0, 10.0):
        t += 0.05
        p.advance(t, force)
    vp, vn = p.chamber_volumes()
    assert abs(p.x[0]) > 1e-3  # it did move
    assert p.x[2] * vp ** k == pytest.approx(inv0[0], rel=1e-8)
    assert p.x[3] * vn ** k == pytest.approx(inv0[1], rel=1e-8)


def test_flows_integrate_to_the_chambers_mass_change():
    """Isothermal (k = 1): m = P V / (r T) changes by exactly the integrated flows."""
    p = plant(polytropic=1.0)
    rt = p.rig.gas_constant * p.rig.temperature

    def masses():
        vp, vn = p.chamber_volumes()
        return p.x[2] * vp / rt, p.x[3] * vn / rt

    m0 = masses()
    t = 0.0
    for valves in ((1, 0, 0, 1), (0, 1, 1, 0), (0, 0, 0, 1), (1, 0, 1, 0), (0, 1, 0, 1)):
        p.command(t, valves)
        t += 0.013
        p.advance(t)
    m1 = masses()
    assert m1[0] - m0[0] == pytest.approx(p.x[4], rel=1e-7)
    assert m1[1] - m0[1] == pytest.approx(p.x[5], rel=1e-7)
    assert abs(p.x[4]) > 1e-7


@pytest.mark.parametrize('mode', [1, 2, 3, 4, 5, 6, 7, 8, 9])
def test_third_derivative_matches_the_controllers_model(mode):
    """Finite-difference y''' of the simulation equals f + (-1)^i b_i (MODEL.md s.3)."""
    p = plant(integration_step=1e-6)
    model = ActuatorModel(RigParams())
    p.command(0.0, MODE_VALVES[mode - 1])
    h = 2e-5
    ts = [0.004 + i * h for i in range(5)]
    ys, states = [], []
    for t in ts:
        p.advance(t)
        ys.append(p.x[0])
        states.append(p.x.copy())
    y = np.array(ys)
    jerk_fd = (y[4] - 2 * y[3] + 2 * y[1] - y[0]) / (2 * h ** 3)
    x = states[2]
    acc = (ys[3] - 2 * ys[2] + ys[1]) / h ** 2
    act = model.evaluate(x[0], x[1], acc, x[2], x[3])
    jerk_model = mode_jerks(act)[mode - 1]
    scale = max(abs(act.b2), abs(act.b3), abs(act.b4), abs(act.b5), abs(act.f), 1.0)
    assert jerk_fd == pytest.approx(jerk_model, abs=2e-3 * scale)


def test_a_pulse_shorter_than_the_opening_delay_passes_no_air():
    """1.3 ms opening / 0.2 ms closing: a 1.0 ms pulse never opens the valve."""
    p = PneumaticPlant.with_values(**{**IDEAL, 'opening_delay': 1.3e-3,
                                      'closing_delay': 0.2e-3})
    p.command(0.0, (1, 0, 0, 0))
    p.command(1.0e-3, (0, 0, 0, 0))
    p.advance(0.01)
    assert p.x[4] == 0.0
    assert p.valve_switches == 0


def test_a_2ms_pulse_is_open_for_0p9ms():
    """A pulse of width T is open T - (1.3 - 0.2) ms: the air matches that window."""
    delayed = PneumaticPlant.with_values(**{**IDEAL, 'opening_delay': 1.3e-3,
                                            'closing_delay': 0.2e-3})
    ideal = plant()
    delayed.command(0.0, (1, 0, 0, 0))
    delayed.command(2.0e-3, (0, 0, 0, 0))
    ideal.command(0.0, (1, 0, 0, 0))
    ideal.command(0.9e-3, (0, 0, 0, 0))
    delayed.advance(0.01)
    ideal.advance(0.01)
    assert delayed.x[4] == pytest.approx(ideal.x[4], rel=2e-3)
    assert delayed.valve_switches == 2


def test_full_drive_into_an_end_stop_for_10s_stays_finite():
    """M6 for 10 s: the piston rests on +l/2, pressures go to P_S and P_E, no NaN."""
    p = PneumaticPlant()
    p.command(0.0, MODE_VALVES[5])
    for k in range(1, 501):
        p.advance(k * 0.02)
        assert np.all(np.isfinite(p.x))
    assert p.x[0] == pytest.approx(p.rig.stroke / 2)
    assert p.x[1] == 0.0
    assert p.x[2] == pytest.approx(p.rig.supply_pressure, rel=1e-3)
    assert p.x[3] == pytest.approx(p.rig.exhaust_pressure, rel=1e-3)


def test_load_mass_adds_weight_and_inertia():
    """A mass on the pulley accelerates the free piston at g m/(M + m)."""
    p = plant(load_mass=1.0, viscous=0.0, initial_pressure_p=2e5, initial_pressure_n=2e5)
    p.advance(1e-3)
    acc = 2 * p.x[0] / (1e-3) ** 2
    assert acc == pytest.approx(9.81 * 1.0 / 1.9, rel=1e-2)


def test_measurement_noise_is_seeded_and_switchable():
    """Same seed, same noise; zero std, exact readings."""
    a, b = PneumaticPlant(seed=3), PneumaticPlant(seed=3)
    assert a.measure() == b.measure()
    c = plant()
    m = c.measure()
    assert m.y == c.x[0] and m.p_p == c.x[2] and m.p_n == c.x[3]


def test_wall_pushes_back_only_in_contact():
    """The soft wall gives -k_e (y - y_w) - b_e y' when y > y_w and never pulls."""
    p = plant(wall_enabled=True, wall_position=0.0, initial_position=0.001)
    assert p.external_force() == pytest.approx(-p.params.wall_stiffness * 0.001)
    q = plant(wall_enabled=True, wall_position=0.01)
    assert q.external_force() == 0.0


def test_model_and_plant_share_the_pneumatic_spring():
    """Closed valves at 2/2 bar: the stiffness k (A_P P_P/V_P + A_N P_N/V_N) A ~ 1.4 kN/m."""
    p = plant()
    vp, vn = p.chamber_volumes()
    a, k = p.rig.area_p, p.rig.polytropic
    stiffness = k * (a * p.x[2] / vp + a * p.x[3] / vn) * a
    p.advance(0.5, 1.0)
    # 1 N against the spring, after the viscous transient: deflection 1 N / stiffness.
    assert abs(p.x[0]) == pytest.approx(1.0 / stiffness, rel=0.05)
    assert 1000 < stiffness < 2000
    assert math.isfinite(stiffness)


def test_set_params_keeps_the_state_and_changes_the_physics():
    """A live parameter change keeps x and takes effect at once (viscous off: faster)."""
    p = plant(viscous=50.0)
    p.advance(0.05, 10.0)
    x = p.x.copy()
    q = plant(viscous=50.0)
    q.advance(0.05, 10.0)
    q.set_params(rig=q.rig.with_changes(viscous=0.0))
    assert np.array_equal(q.x, x)
    p.advance(0.1, 10.0)
    q.advance(0.1, 10.0)
    assert q.x[1] > p.x[1]


def test_conductance_ramp_keeps_a_long_pulse_open_for_t_minus_the_delay_difference():
    """A symmetric ramp r loses r/2 opening and gives r/2 back closing: T - 1.1 ms."""
    ramped = plant(opening_delay=1.3e-3, closing_delay=0.2e-3, conductance_ramp=0.5e-3,
                   integration_step=5e-5)
    ramped.command(0.0, (1, 0, 0, 0))
    ramped.advance(1.3e-3 + 0.25e-3)
    assert 0.0 < ramped.valve_openings[0] < 1.0 and ramped.effective_valves[0] == 1
    ramped.command(5.0e-3, (0, 0, 0, 0))
    ramped.advance(0.01)
    assert ramped.open_time[0] == pytest.approx(5.0e-3 - 1.1e-3, abs=1e-12)
    assert ramped.valve_openings == (0.0, 0.0, 0.0, 0.0) and ramped.valve_switches == 2


def test_a_pulse_shorter_than_the_ramp_opens_w_squared_over_r():
    """Pulse w < ramp r: the opening peaks at w/r and falls back at the same rate."""
    w, r = 0.4e-3, 1.0e-3
    ramped = plant(conductance_ramp=r, integration_step=1e-5)
    ramped.command(0.0, (1, 0, 0, 0))
    ramped.command(w, (0, 0, 0, 0))
    ramped.advance(0.01)
    assert ramped.open_time[0] == pytest.approx(w * w / r, rel=2e-2)
    # The air passed is that of a full opening for the same equivalent time (a short
    # pulse barely moves the chamber pressure, so the flow is nearly constant).
    square = plant(integration_step=1e-5)
    square.command(0.0, (1, 0, 0, 0))
    square.command(ramped.open_time[0], (0, 0, 0, 0))
    square.advance(0.01)
    assert ramped.x[4] == pytest.approx(square.x[4], rel=1e-2)
    assert ramped.valve_switches == 2


def test_a_vanishing_ramp_converges_to_the_switched_valve():
    """Ramp 1 us against no ramp: the same state within 1e-3 after a 3 ms drive."""
    results = []
    for ramp in (0.0, 1e-6):
        p = plant(conductance_ramp=ramp, integration_step=1e-6)
        p.command(0.0, (1, 0, 0, 1))
        p.command(3e-3, (0, 0, 0, 0))
        p.advance(0.02)
        results.append(p.x.copy())
    assert np.allclose(results[0], results[1], rtol=1e-3, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(1e-4, 4e-3), st.integers(0, len(MODE_VALVES) - 1)),
                min_size=1, max_size=12),
       st.floats(0.0, 2e-3))
def test_ramped_valve_openings_stay_in_0_1_and_end_at_the_command(commands, ramp):
    """Any command sequence, any ramp: openings in [0, 1], then exactly the last command."""
    plant = PneumaticPlant(params=PlantParams(conductance_ramp=ramp, integration_step=1e-4))
    t = 0.0
    for gap, mode in commands:
        plant.command(t, MODE_VALVES[mode])
        t += gap
        plant.advance(t)
        assert all(0.0 <= u <= 1.0 for u in plant.valve_openings)
    plant.advance(t + 0.01)     # beyond every delay and ramp
    assert plant.valve_openings == tuple(float(v) for v in MODE_VALVES[commands[-1][1]])
