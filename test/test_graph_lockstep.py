"""
The single position loop as separate processes over DDS, lockstep, vs the offline runner.

scripts/position_loop.sh starts plant_sim, reference_generator, position_controller,
pwm_scheduler and bag_recorder (own ROS_DOMAIN_ID, localhost discovery); the bag it
records must equal core.loop.experiment.run_position of the same scenario and seed sample
for sample: positions, duty cycles and valve states to 1e-9 relative, whatever the
composition (the whole loop in one process here, one process per node, loop and
recorder in one process; the pair test
runs the default, one process per actuator).  The runs are
shortened to a few simulated seconds for CI time (the full 12 s E1 was run by hand).
"""

from pathlib import Path

from harness import GraphRun
import numpy as np
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run_position
import pytest

REPO = Path(__file__).resolve().parents[1]
DURATION = 2.5  # simulated s


def _run_graph(tmp_path, controller, seed, composition):
    bag = tmp_path / f'bag_{controller}'
    args = ['--scenario', 'E1', '--controller', controller, '--duration', str(DURATION),
            '--seed', str(seed), '--bag', str(bag), '--composition', composition]
    with GraphRun(REPO, 'position_loop.sh', args) as run:
        rc = run.wait(timeout=240)
    assert rc == 0, f'position_loop.sh exited {rc}\n{run.stdout}\n{run.stderr}'
    return bag, run


def _offline(controller, seed):
    scenario = load_scenario('E1')
    scenario.duration = DURATION
    return run_position(scenario, controller, seed).actuators['actuator'].data


@pytest.mark.parametrize('controller, seed, composition',
                         [('MBC7', 0, 'single'), ('SC7', 3, 'node'), ('MBC3', 1, 'all')])
def test_lockstep_equals_offline(tmp_path, controller, seed, composition):
    bag_dir, run = _run_graph(tmp_path, controller, seed, composition)
    bag = reader.read_bag(bag_dir)
    assert not bag.truncated, bag.message
    ref = _offline(controller, seed)
    n = int(round(DURATION / 0.002))
    _, y = reader.joint_position(bag, '/actuator')
    _, duty = reader.duty_cycles(bag, '/actuator')
    _, valves = reader.valve_states(bag, '/actuator')
    _, r = reader.reference(bag, '/actuator')
    assert len(y) == len(duty) == len(valves) == len(r) == n
    np.testing.assert_allclose(y, ref['y'], rtol=1e-9, atol=0)
    np.testing.assert_allclose(duty, ref['duty'], rtol=1e-9, atol=0)
    np.testing.assert_array_equal(valves, ref['valves'])
    np.testing.assert_allclose(r, ref['ref'], rtol=1e-9, atol=0)
    # The bag carries the parameters in force of every node.
    nodes = set(bag.parameters)
    for name in ('plant_sim', 'position_controller', 'pwm_scheduler', 'reference_generator'):
        assert f'/actuator/{name}' in nodes, sorted(nodes)
    assert bag.parameters['/actuator/position_controller']['law'] == controller
    assert bag.parameters['/actuator/plant_sim']['seed'] == seed
    assert 'run metrics' in run.stdout
