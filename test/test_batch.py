"""The batch path (core/loop/batch.py) against PneumaticPlant on the same valve commands."""

import numpy as np
from pneumatic_pwm_ctrl.core.loop.batch import parameter_arrays, simulate_full, simulate_pressures
from pneumatic_pwm_ctrl.core.params import PlantParams, RigParams
from pneumatic_pwm_ctrl.core.plant.cylinder import initial_pressures, PneumaticPlant
from pneumatic_pwm_ctrl.core.pwm.modes import MODE_VALVES

DT = 0.002


def random_commands(rng, n):
    """Modes held 1-12 samples, every one of the nine, as (n, 4) valve states."""
    out = np.zeros((n, 4), np.uint8)
    k = 0
    while k < n:
        hold = int(rng.integers(1, 13))
        out[k:k + hold] = MODE_VALVES[int(rng.integers(0, 9))]
        k += hold
    return out


def random_params(rng, ramp=0.0):
    """(rig, plant) parameters spread like the identification's drawn rigs."""
    rig = RigParams.from_dict({
        'conductance_1': 5e-9 * rng.uniform(0.5, 1.5),
        'conductance_2': 5e-9 * rng.uniform(0.5, 1.5),
        'conductance_3': 5e-9 * rng.uniform(0.5, 1.5),
        'conductance_4': 5e-9 * rng.uniform(0.5, 1.5),
        'critical_ratio': rng.uniform(0.2, 0.5),
        'opening_delay': rng.uniform(0.5e-3, 2.5e-3),
        'closing_delay': rng.uniform(0.1e-3, 0.4e-3),
        'dead_volume_p': 2e-6 * rng.uniform(0.3, 3.0),
        'dead_volume_n': 2e-6 * rng.uniform(0.3, 3.0),
        'viscous': rng.uniform(20.0, 80.0)})
    plant = PlantParams.from_dict({
        'conductance_ramp': ramp, 'coulomb_friction': rng.uniform(0.0, 3.0),
        'static_friction': 4.5, 'initial_position': rng.uniform(-0.02, 0.02)})
    return rig, plant


def plant_run(params, commands, f_ext):
    """Return PneumaticPlant's true (y, y', P_P, P_N) before each sample's command."""
    plant = PneumaticPlant(*params)
    out = np.zeros((len(commands), 4))
    for k, valves in enumerate(commands):
        t = k * DT
        out[k] = plant.x[:4]
        plant.command(t, tuple(int(u) for u in valves))
        plant.advance((k + 1) * DT, f_ext[k])
    return out


def test_population_equals_the_plant_for_several_parameter_sets():
    """Whole record: every member equals its own PneumaticPlant run to rounding."""
    rng = np.random.default_rng(3)
    n = 1500
    commands = random_commands(rng, n)
    f_ext = np.where(np.arange(n) > 700, 3.0, 0.0)
    sets = [random_params(rng, ramp) for ramp in (0.0, 0.0, 4e-4, 1.3e-3)]
    vecs, delays, steps = parameter_arrays(sets)
    x0 = np.array([[p.initial_position, 0.0, *initial_pressures(RigParams(), p),
                    0.0, 0.0] for _, p in sets])
    got = simulate_full(vecs, delays, steps, commands, DT, x0, f_ext)
    for m, p in enumerate(sets):
        want = plant_run(p, commands, f_ext)
        assert np.abs(want[:, 0]).max() > 5e-3          # the piston moved
        np.testing.assert_allclose(got[m], want, rtol=1e-9, atol=1e-9)


def test_members_starting_mid_record_take_up_the_pending_valve_edges():
    """A segment started from the plant's state at sample s continues its trajectory."""
    rng = np.random.default_rng(5)
    n = 600
    commands = random_commands(rng, n)
    p = random_params(rng, 7e-4)
    want = plant_run(p, commands, np.zeros(n))
    plant = PneumaticPlant(*p)
    states = []
    for k, valves in enumerate(commands):
        states.append(plant.x.copy())
        plant.command(k * DT, tuple(int(u) for u in valves))
        plant.advance((k + 1) * DT)
    starts = np.array([37, 211, 400])
    vecs, delays, steps = parameter_arrays([p])
    got = simulate_full(vecs, delays, steps, commands, DT, np.array(states)[starts],
                        index=np.zeros(3, int), start=starts, length=150)
    for m, s in enumerate(starts):
        np.testing.assert_allclose(got[m], want[s:s + 150], rtol=1e-9, atol=1e-9)


def test_pressure_path_on_the_plants_own_position_matches_its_pressures():
    """Driven by the simulated position, the pressure path reproduces the plant's P."""
    rng = np.random.default_rng(11)
    n = 800
    commands = random_commands(rng, n)
    sets = [random_params(rng) for _ in range(3)]
    vecs, delays, steps = parameter_arrays(sets)
    for m, p in enumerate(sets):
        want = plant_run(p, commands, np.zeros(n))
        got = simulate_pressures(vecs, delays, steps, commands, DT, want[:, 0],
                                 want[0, 2:], index=[m])[0]
        # The path is linear between samples, the plant's is not: kPa-level agreement.
        err = np.abs(got - want[:, 2:]).max()
        assert err < 3e3, err
        assert np.abs(want[:, 2:] - want[0, 2:]).max() > 5e4   # the pressures moved
