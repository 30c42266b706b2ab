"""The identification excitation EXCITE: safe, every mode, deterministic, runnable by name."""

import numpy as np
from pneumatic_pwm_ctrl.cli.experiment import main as experiment_main
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.laws.controllers import make_position_controller
from pneumatic_pwm_ctrl.core.laws.position import pwm_slots_for
from pneumatic_pwm_ctrl.core.loop.experiment import run
from pneumatic_pwm_ctrl.core.pwm.modes import mode_of
import pytest

SCENARIO = 'config/identification.yaml'


@pytest.fixture(scope='module')
def excite_run():
    """40 s of the identification scenario on a rig with more friction than the default."""
    sc = load_scenario(SCENARIO).with_overrides(
        {'plant': {'coulomb_friction': 2.5, 'static_friction': 3.5},
         'rig': {'dead_volume_p': 5e-6}})
    sc.duration = 40.0
    return run(sc, 'EXCITE', 3)


def test_excitation_stays_inside_the_soft_window_and_uses_every_mode(excite_run):
    """No soft-limit trip (the law was never replaced), every mode M1-M9 occurs."""
    d = excite_run.actuators['actuator'].data
    soft = 0.05 - 0.004
    assert np.abs(d['y_true']).max() < soft - 0.002
    modes = np.array([mode_of(v) for v in d['valves']])
    assert (modes > 0).all()
    assert set(np.unique(modes)) == set(range(1, 10))
    # Drive modes are brief events: the piston is held (M1 between pulses) most of the time.
    assert np.isin(modes, (6, 7)).mean() < 0.05
    # Slow ramps: the piston moves slowly for a good part of the run, both ways.
    v = d['v_true']
    slow = (np.abs(v) > 0.003) & (np.abs(v) < 0.1)
    assert slow.mean() > 0.1 and (v[slow] > 0).any() and (v[slow] < 0).any()


def test_excitation_is_the_same_every_run(excite_run):
    """Seeded schedule: two runs with the same seed command the same valves."""
    sc = load_scenario(SCENARIO).with_overrides(
        {'plant': {'coulomb_friction': 2.5, 'static_friction': 3.5},
         'rig': {'dead_volume_p': 5e-6}})
    sc.duration = 40.0
    again = run(sc, 'EXCITE', 3)
    np.testing.assert_array_equal(again.actuators['actuator'].data['valves'],
                                  excite_run.actuators['actuator'].data['valves'])


def test_excite_is_a_law_by_name():
    """make_position_controller builds it; it runs one mode per sample (1-slot PWM)."""
    law = make_position_controller('excite')
    assert type(law).__name__ == 'IdentificationExcitation'
    assert pwm_slots_for('EXCITE', 5) == 1
    assert pwm_slots_for('MBC7', 5) == 5


def test_the_command_line_records_an_identification_bag(tmp_path, capsys):
    """pneumatic_experiment --controller EXCITE --bag writes the bag the identifier reads."""
    bag = tmp_path / 'id'
    assert experiment_main(['--scenario', SCENARIO, '--controller', 'EXCITE', '--duration',
                            '3', '--bag', str(bag), '--quiet']) == 0
    assert (bag / 'metadata.yaml').is_file()


def test_the_graph_table_lists_every_position_law():
    """The node's law choices (core.loop.graph: position_controller ``law``) are the registry's."""
    from pneumatic_pwm_ctrl.core.laws.registry import POSITION_LAWS
    from pneumatic_pwm_ctrl.core.loop.graph import NODES
    param = next(p for p in NODES['position_controller']['params'] if p.name == 'law')
    assert tuple(param.choices) == POSITION_LAWS and 'EXCITE' in POSITION_LAWS


def test_every_registered_law_builds_and_says_whether_it_runs_pwm():
    """core/laws/registry.py: each name builds its law; the MBC family alone commands PWM duty."""
    from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
    from pneumatic_pwm_ctrl.core.laws.position import uses_pwm
    from pneumatic_pwm_ctrl.core.laws.registry import LAWS
    from pneumatic_pwm_ctrl.core.loop.assembly import ControllerBlock
    groups = load_scenario('E1').groups()
    for name, entry in LAWS.items():
        block = ControllerBlock(groups, name, True)
        assert block.law is not None, name
        assert uses_pwm(name) == (entry.family == 'MBC'), name
        assert getattr(block.law, 'n_modes', entry.modes) == entry.modes, name
