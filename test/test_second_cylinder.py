"""
The README's worked example of a second cylinder, end to end (issue 13).

config/cylinder_25x200.yaml describes the cylinder (the ``rig`` group only) and
config/steps_25x200.yaml runs E1's steps scaled to its stroke, naming the rig file in
``scenario.params``.  Offline it controls: no safe state, every step settles inside
2 mm, RMS within 15 % of the step; the model and the soft limits follow the rig with
no ``model.*`` set; a controller whose model stroke departs from the rig's says so
in one line at start-up; the README's scenario example is a valid file, and a bad
file named in ``scenario.params`` is refused in one line naming it.  The lockstep
graph on the cylinder, with a reference past
the soft window, equals the offline runner sample for sample through the trip, the
return drive and the law's resumption, and its bag reports the same safe-state time.
"""

import contextlib
import io
import json
from pathlib import Path

from harness import GraphRun
import numpy as np
from pneumatic_pwm_ctrl.analysis import summary
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.cli import experiment
from pneumatic_pwm_ctrl.core.experiments.metrics import settles
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop import assembly
from pneumatic_pwm_ctrl.core.loop.experiment import run_position
import pytest

REPO = Path(__file__).resolve().parents[1]
CYLINDER = REPO / 'config' / 'cylinder_25x200.yaml'
SCENARIO = REPO / 'config' / 'steps_25x200.yaml'
DURATION = 6.0     # s: the first step from -40 mm and the two 80 mm steps


def _json(argv):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = experiment.main(argv)
    return rc, json.loads(buf.getvalue())


def test_the_rig_file_is_the_whole_description():
    """Plant, model and soft limits all take the rig file's cylinder; model.* stays -1."""
    sc = load_scenario(str(SCENARIO))
    groups = sc.groups('/actuator')
    rig = groups['rig']
    assert (rig.stroke, rig.mass, rig.supply_pressure) == (0.2, 2.0, 7.0e5)
    assert rig.area_p == pytest.approx(np.pi / 4 * 0.025 ** 2, rel=1e-4)
    assert groups['model'].overridden() == {}
    assert assembly.model_rig(groups) == rig
    ctrl = assembly.ControllerBlock(groups, 'MBC7', simulated=True)
    assert (ctrl.soft_limit.low, ctrl.soft_limit.high) == (pytest.approx(-0.096),
                                                           pytest.approx(0.096))
    assert ctrl.law.surface.model.params == rig
    assert assembly.PlantBlock(groups).plant.rig == rig


@pytest.mark.parametrize('law', ['MBC7', 'SC7', 'MBC3'])
def test_worked_example_controls_offline(law):
    """No safe state, every step inside 2 mm before the next, RMS within 15 % of a step."""
    sc = load_scenario(str(SCENARIO))
    sc.duration = DURATION
    r = run_position(sc, law, 0)
    d, m = r.actuators['actuator'].data, r.metrics
    assert m['safe_state_s'] == 0.0 and m['safe_state_trips'] == 0
    assert m['control_result'] is True
    assert all(settles(r.t, d['y_true'], d['ref'][:, 0], 0.002)), 'a step did not settle'
    assert m['rms_percent'] < 15.0, m['rms_percent']


def test_worked_example_command_line():
    """The README's command: exit 0, control_result true, no safe state."""
    rc, out = _json(['--scenario', str(SCENARIO), '--controller', 'MBC7', '--duration',
                     '3', '--json', '--quiet'])
    assert rc == 0
    assert out['control_result'] is True and out['safe_state_s'] == 0.0
    assert out['first_trip_s'] is None


def _main(argv):
    """Run pneumatic_experiment; return (rc, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = experiment.main(argv)
    return rc, out.getvalue(), err.getvalue()


def test_readme_scenario_example_runs(tmp_path):
    """The README's scenario-file example (rig, plant, model groups) is a valid file."""
    text = (REPO / 'README.md').read_text()
    start = text.index('```yaml\n') + len('```yaml\n')
    path = tmp_path / 'example.yaml'
    path.write_text(text[start:text.index('```', start)])
    rc, out, err = _main(['--scenario', str(path), '--duration', '0.2', '--json', '--quiet'])
    assert rc == 0, err
    sc = load_scenario(str(path))
    assert sc.build('rig').mass == 1.4 and sc.build('model').overridden() == {'mass': 0.9}


@pytest.mark.parametrize('params, rig, words', [
    ('[missing.yaml]', None, ('missing.yaml', 'no such file')),
    ('[rig.yaml]', 'rig: {mass: -2.0}', ('rig.yaml', 'rig.mass')),
    ('[rig.yaml]', 'scenario: {name: x}', ('rig.yaml', 'groups only')),
    ('5', None, ('scenario.params', 'file name')),
])
def test_scenario_params_errors_name_the_file(tmp_path, params, rig, words):
    """A bad file named in scenario.params: one line naming it, exit 2, no run."""
    if rig is not None:
        (tmp_path / 'rig.yaml').write_text(f'/**:\n  ros__parameters:\n    {rig}\n')
    path = tmp_path / 'scen.yaml'
    path.write_text('/**:\n  ros__parameters:\n    scenario:\n      name: s\n'
                    f'      params: {params}\n'
                    '      reference: {kind: steps, levels: [0.01], hold: 1.0}\n')
    rc, out, err = _main(['--scenario', str(path), '--json', '--quiet'])
    assert rc == 2 and out == ''
    assert len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, (w, err)


def test_model_stroke_departing_from_the_rig_is_named_at_start_up(ros, capfd):
    """model.stroke 0.1 on the 200 mm rig: one warning line; the soft limits stay the rig's."""
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    from rclpy.parameter import Parameter
    ctrl = PositionController(parameter_overrides=[
        Parameter('scenario', value=str(SCENARIO)), Parameter('model.stroke', value=0.1)])
    try:
        err = capfd.readouterr().err
        lines = [x for x in err.splitlines() if 'differs from rig.stroke' in x]
        assert len(lines) == 1, err
        assert 'model.stroke 0.1 m' in lines[0] and 'rig.stroke 0.2 m' in lines[0]
        assert ctrl.soft_limit.high == pytest.approx(0.096)
    finally:
        ctrl.destroy_node()


GRAPH_DURATION = 2.0


def _trip_scenario(tmp_path):
    """Write the cylinder with a step past the soft window: trip, return, law, trip ..."""
    path = tmp_path / 'past_window.yaml'
    path.write_text(
        '/**:\n  ros__parameters:\n    scenario:\n      name: past_window\n'
        f'      params: [{CYLINDER}]\n      duration: {GRAPH_DURATION}\n'
        '      amplitude: 0.05\n'
        '      reference: {kind: steps, levels: [0.098], hold: 100.0}\n'
        '    plant: {initial_position: 0.05}\n')
    return path


def test_lockstep_graph_equals_offline_through_a_trip_and_return(tmp_path):
    """position_loop.sh lockstep on the cylinder: the same samples as offline, faults too."""
    scen = _trip_scenario(tmp_path)
    sc = load_scenario(str(scen))
    ref = run_position(sc, 'MBC7', 0)
    d = ref.actuators['actuator'].data
    assert ref.metrics['safe_state_trips'] >= 2, 'the scenario must trip and return'
    bag_dir = tmp_path / 'bag'
    args = ['--scenario', str(scen), '--controller', 'MBC7', '--seed', '0',
            '--bag', str(bag_dir)]
    with GraphRun(REPO, 'position_loop.sh', args) as run:
        rc = run.wait(timeout=300)
    assert rc == 0, f'position_loop.sh exited {rc}\n{run.stdout}\n{run.stderr}'
    bag = reader.read_bag(bag_dir)
    assert not bag.truncated, bag.message
    n = int(round(GRAPH_DURATION / 0.002))
    _, y = reader.joint_position(bag, '/actuator')
    _, duty = reader.duty_cycles(bag, '/actuator')
    _, valves = reader.valve_states(bag, '/actuator')
    _, state, labels = reader.controller_state(bag, '/actuator')
    assert len(y) == len(duty) == len(valves) == len(state) == n
    np.testing.assert_array_equal(y, d['y'])
    np.testing.assert_array_equal(duty, d['duty'])
    np.testing.assert_array_equal(valves, d['valves'])
    np.testing.assert_array_equal(state[:, labels.index('fault')], d['fault'])
    assert bag.parameters['/actuator/position_controller']['simulated_plant'] is True
    summ = summary.summarize(str(bag_dir))
    for key in ('safe_state_s', 'safe_state_percent', 'first_trip_s'):
        assert summ[key] == pytest.approx(ref.metrics[key], rel=1e-9), key
    assert summ['safe_state_trips'] == ref.metrics['safe_state_trips']
    assert summ['control_result'] is False
