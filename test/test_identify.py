"""pneumatic_identify: errors for unusable bags, the parameter file, and drawn rigs recovered."""

from pneumatic_pwm_ctrl.bag.from_run import write_run_bag
from pneumatic_pwm_ctrl.bag.writer import BagWriter
from pneumatic_pwm_ctrl.cli.experiment import main as experiment_main
from pneumatic_pwm_ctrl.cli.identify import main as identify_main
from pneumatic_pwm_ctrl.core.experiments.scenarios import (load_scenario, read_param_yaml,
                                                           split_groups)
from pneumatic_pwm_ctrl.ident.rigs import evaluate_rig, run_rig, strip_parameters
import pytest


def test_a_bag_without_the_needed_topics_is_refused_with_one_line(tmp_path, capsys):
    """A bag lacking valve commands and pressures: exit 2, one line naming them."""
    from pneumatic_pwm_ctrl.bag import messages as msg
    bag = tmp_path / 'only_joints'
    with BagWriter(bag, {}) as w:
        for k in range(200):
            t = k * 2_000_000
            w.write('/actuator/joint_states', t, msg.joint_state(t, [0.0], [0.0], [0.0]))
    assert identify_main([str(bag), '--out', str(tmp_path / 'rig.yaml'), '--quiet']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert 'lacks' in err[0] and '/actuator/valve_command' in err[0]
    assert '/actuator/pressure_p' in err[0]
    assert not (tmp_path / 'rig.yaml').exists()


def test_not_a_bag_is_refused(tmp_path, capsys):
    """A directory that is no bag: exit 2, one line."""
    assert identify_main([str(tmp_path), '--out', str(tmp_path / 'rig.yaml'), '--quiet']) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_identify_writes_a_parameter_file_the_runner_loads(tmp_path, capsys):
    """A short identification run: the file loads with --params, the figure exists."""
    rig = {'conductance_1': 4e-9, 'conductance_4': 6.5e-9, 'critical_ratio': 0.4,
           'opening_delay': 1.8e-3, 'dead_volume_n': 4e-6, 'coulomb_friction': 2.0,
           'static_friction': 2.4}
    run = run_rig(rig, duration=25.0)
    bag = tmp_path / 'id'
    write_run_bag(str(bag), strip_parameters(run))
    out = tmp_path / 'rig.yaml'
    assert identify_main([str(bag), '--out', str(out), '--quiet', '--jobs', '1']) == 0
    text = capsys.readouterr().out
    assert 'delay_difference' in text and 'wrote' in text
    assert (tmp_path / 'rig.png').stat().st_size > 10_000
    _, groups = split_groups(read_param_yaml(str(out)), str(out))
    assert set(groups) == {'rig', 'plant'}
    sc = load_scenario('E1').with_overrides(groups)
    rig, plant = sc.build('rig'), sc.build('plant')
    assert rig.conductance_1 == pytest.approx(4e-9, rel=0.05)
    assert rig.conductance_4 == pytest.approx(6.5e-9, rel=0.05)
    assert rig.opening_delay - rig.closing_delay == pytest.approx(1.6e-3, abs=2e-4)
    assert plant.coulomb_friction == pytest.approx(2.0, rel=0.2)
    assert plant.initial_position == -0.02     # the scenario's, not overwritten
    assert experiment_main(['--scenario', 'E1', '--params', str(out), '--duration', '1',
                            '--quiet', '--json']) == 0


@pytest.mark.slow
@pytest.mark.parametrize('seed', [1, 2])
def test_drawn_rigs_are_recovered_within_the_targets(seed):
    """
    Issue 16's targets on drawn rigs (ramp and finer step unmodelled, default noise).

    Closed loop: RMS on E1 and E5 and TNSS on E5 within 10 % of the true rig's.  E1's
    TNSS is left to the bench: on the true rig itself 1 % more static friction moves it
    by 9-14 % (docs/identification.md), no identification can pin it to 10 %.
    """
    row = evaluate_rig(seed)
    for name, (true, est, err, ok) in row['errors'].items():
        assert ok, f'rig {seed}: {name} true {true:.4g} estimated {est:.4g}'
    assert row['val_pressure_kpa'] < 5.0
    assert row['val_full_pressure_kpa'] < 5.0
    for key in ('E1_{}_rms_mm', 'E5_{}_rms_mm', 'E5_{}_tnss_hz'):
        assert row[key.format('sim')] == pytest.approx(row[key.format('true')], rel=0.1), key
