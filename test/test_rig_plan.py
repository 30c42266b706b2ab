"""
The rig loop as data and as processes, without ROS.

core.loop.wiring.rig_position_loop and the launcher.

The rig stack is one process (rig_clock first: it makes the fake tree before
sensor_driver opens it), its clock starts the run as a clock owner does, the fake
rig's tree is every node's sensors.sysfs_root, and the launcher refuses what cannot
work (a real rig in lockstep, the rig split over processes, --fake-rig alone).
"""

from pneumatic_pwm_ctrl.core.loop.wiring import rig_position_loop
from pneumatic_pwm_ctrl.launcher import cli, plan
import pytest


def test_rig_loop_parts_and_wiring():
    loop = rig_position_loop('SC7', 'E1', 3, fake_rig=True)
    kinds = [p.kind for p in loop.parts]
    assert kinds[:3] == ['rig_clock', 'sensor_driver', 'valve_driver']
    assert 'plant_sim' not in kinds and loop.is_rig and loop.actuators == ('/actuator',)
    assert loop.part('valve_driver').params == {'output_clock': 'external', 'auto_arm': True,
                                                'gpio_backend': 'external'}
    assert loop.part('pwm_scheduler').params['mode_per_sample'] is True
    real = rig_position_loop('MBC7', 'E1', 0)
    assert real.part('valve_driver').params['gpio_backend'] == 'gpiod'
    assert real.part('valve_driver').params['auto_arm'] is False


def test_run_parameters_and_one_process(tmp_path):
    loop = rig_position_loop('MBC7', 'E1', 0, fake_rig=True)
    params = plan.run_parameters(loop, 'lockstep', 4.0, str(tmp_path / 'bag'),
                                 fake_iio_root='/x/fake_iio')
    assert params['/**']['sensors.sysfs_root'] == '/x/fake_iio'
    clock = params['/actuator/rig_clock']
    assert clock['duration'] == 4.0 and clock['wait_for_recorder'] == plan.RECORDER
    assert '/actuator/valve_driver' in clock['wait_for_nodes'].split(',')
    assert params['/actuator/valve_driver']['command_source'] == '/actuator/pwm_scheduler'
    with pytest.raises(ValueError):
        plan.run_parameters(loop, 'lockstep', 4.0, '', fake_iio_root=None)
    for composition in ('actuator', 'single'):
        procs = plan.processes(loop, composition, ['run.yaml'], '', from_source=True)
        assert len(procs) == 1 and procs[0].has_plant
        assert procs[0].fqns[0] == '/actuator/rig_clock'


@pytest.mark.parametrize('args', [['loop', '--rig'],
                                  ['loop', '--rig', '--clock', 'realtime', '--composition',
                                   'node'],
                                  ['loop', '--fake-rig']])
def test_launcher_refuses_what_cannot_run(args, capsys):
    assert cli.main(args + ['--print']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('pneumatic_graph: error:')
