"""Parameters, scenario files and the pneumatic_experiment command line."""

import json
import os
import signal
import subprocess
import sys
import time

from pneumatic_pwm_ctrl.bag.reader import read_bag, valve_states
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.params import (GROUPS, ModelParams, ParameterError, PlantParams,
                                            ReferenceParams, RigParams)
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*args, timeout=300):
    """Run pneumatic_experiment as a subprocess from the repository."""
    env = dict(os.environ, PYTHONPATH=REPO)
    return subprocess.run([sys.executable, '-m', 'pneumatic_pwm_ctrl.cli.experiment', *args],
                          capture_output=True, text=True, env=env, timeout=timeout)


@pytest.mark.parametrize('cls,bad,word', [
    (RigParams, {'mass': -1.0}, 'rig.mass'), (RigParams, {'mass': float('nan')}, 'not finite'),
    (RigParams, {'supply_pressure': 1e5, 'exhaust_pressure': 2e5}, 'above'),
    (PlantParams, {'bogus': 1.0}, 'unknown parameter'),
    (PlantParams, {'wall_enabled': 1}, 'true or false'),
    (RigParams, {'mass': 'heavy'}, 'number'), (ModelParams, {'mass': 1000.0}, 'model.mass'),
    (ReferenceParams, {'levels': []}, 'empty'), (ReferenceParams, {'kind': 'spline'}, 'one of'),
    (ReferenceParams, {'levels': [0.01, float('nan')]}, 'not finite')])
def test_bad_parameters_are_refused_with_the_reason(cls, bad, word):
    """Out of range, non-finite, inconsistent, unknown or mistyped: ParameterError."""
    with pytest.raises(ParameterError, match=word):
        cls.from_dict(bad)


@pytest.mark.parametrize('group', sorted(GROUPS))
def test_every_parameter_has_unit_range_and_source(group):
    """Every field of every group has a description, a source and a range holding its default."""
    cls = GROUPS[group]
    for name, default, unit, lo, hi, desc, source, _ in cls.describe():
        assert desc and source, f'{group}.{name}'
        values = default if isinstance(default, tuple) else (default,)
        for v in values:
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                assert lo <= v <= hi or (cls.metadata(name)['inherit'] and v < 0), name
                if not isinstance(v, bool) and isinstance(lo, (int, float)):
                    assert lo <= hi, name
            if isinstance(v, str):
                choices = cls.metadata(name)['choices']
                assert choices is None or v in choices, name


def test_scenario_file_round_trip(tmp_path):
    """A user scenario in ROS-parameter YAML: base, reference and group overrides."""
    f = tmp_path / 'my.yaml'
    f.write_text('/**:\n  ros__parameters:\n    scenario:\n      base: E1\n      duration: 1.5\n'
                 '      reference: {kind: sine, amplitude: 0.01, frequency: 2.0}\n'
                 '    rig: {mass: 1.2}\n    mbc: {omega: 50.0}\n')
    sc = load_scenario(str(f))
    assert sc.duration == 1.5 and sc.reference['kind'] == 'sine'
    assert sc.build('rig').mass == 1.2 and sc.build('mbc').omega == 50.0
    assert sc.build('reference').frequency == 2.0
    f.write_text('/**:\n  ros__parameters:\n    scenario: {base: E1}\n    rig: {mass: -3}\n')
    with pytest.raises(ParameterError, match='rig.mass'):
        load_scenario(str(f))


def test_json_output_has_the_documented_keys():
    """--json prints one object with the metric keys of the issue."""
    res = cli('--scenario', 'E1', '--controller', 'MBC3', '--duration', '1', '--json')
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    for k in ('rms_mm', 'rms_percent', 'tnss_hz', 'total_switches', 'overshoot_mm',
              'simulated_s', 'wall_s'):
        assert k in out
    assert out['simulated_s'] == pytest.approx(1.0)


@pytest.mark.parametrize('args,word', [
    (('--scenario', 'E9'), 'unknown scenario'), (('--controller', 'PID'), 'invalid choice'),
    (('--duration', '-1'), 'duration'), (('--params', '/nonexistent.yaml'), 'no such file'),
    (('--scenario', 'E7', '--controller', 'SC3'), 'teleoperation'),
    (('--scenario', 'E7', '--duration', '5'), 'too short')])
def test_bad_arguments_get_one_line_and_status_2(args, word):
    """Every mistake: exit status 2 and a single stderr line that names it."""
    res = cli(*args)
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and word in lines[0], res.stderr


def test_bag_holds_the_run(tmp_path):
    """--bag writes the graph's topics; valve states in the bag match the run's switches."""
    bag = tmp_path / 'b'
    res = cli('--scenario', 'E1', '--duration', '1', '--bag', str(bag), '--json')
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    data = read_bag(bag)
    assert not data.truncated
    assert '/actuator/joint_states' in data.topics and '/clock' in data.topics
    _, v = valve_states(data, '/actuator')
    assert len(v) == 500
    switches = int(abs(v[1:].astype(int) - v[:-1]).sum() + v[0].sum())
    assert switches == out['total_switches']
    assert data.parameters['pneumatic_experiment']['controller'] == 'MBC7'


def test_sigint_keeps_what_ran(tmp_path):
    """Ctrl-C in a long run: exit 130, the bag holds the part simulated so far."""
    bag = tmp_path / 'stopped'
    env = dict(os.environ, PYTHONPATH=REPO)
    proc = subprocess.Popen([sys.executable, '-m', 'pneumatic_pwm_ctrl.cli.experiment',
                             '--scenario', 'E2', '--duration', '600', '--bag', str(bag),
                             '--json'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    time.sleep(2.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    result = json.loads(out)
    assert result['interrupted'] is True and 0 < result['simulated_s'] < 600
    data = read_bag(bag)
    n = len(data.topics['/actuator/joint_states'])
    assert n == pytest.approx(result['simulated_s'] / 0.002, abs=1)


def test_config_core_defaults_is_generated_from_the_code():
    """config/core_defaults.yaml matches core/params.py (scripts/gen_config.py --check)."""
    res = subprocess.run([sys.executable, os.path.join(REPO, 'scripts', 'gen_config.py'),
                          '--check'], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    sc = load_scenario('E1')
    from pneumatic_pwm_ctrl.core.experiments.scenarios import read_param_yaml, split_groups
    _, groups = split_groups(read_param_yaml(os.path.join(REPO, 'config',
                                                          'core_defaults.yaml')))
    for g, cls in GROUPS.items():
        assert sc.with_overrides(groups).build(g) == cls() or g in ('plant', 'reference'), g
