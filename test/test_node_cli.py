"""
The node executables' command line: --help, bad ROS arguments, unknown overrides.

``--help`` lists every parameter of the node (spec.node_param_names) with unit,
range, default and read-only; a params file that is missing, a directory or not
YAML, or a malformed ``-p``, ends in one line on stderr and exit status 2, not a
traceback; a ``-p`` override or a params-file key for this node that matches no
declared parameter is named in a warning (a likely typo), while keys of ``/**``
sections that other nodes declare are not.  The installed executables'
``--help`` is checked in test_install_layout.py.
"""

from pathlib import Path
import subprocess
import sys

from harness import graph_env, pick_domain_id, read_stderr_until, sigint_and_wait
from pneumatic_pwm_ctrl.core.loop import graph as spec
from pneumatic_pwm_ctrl.nodes import param_table, ros_args
import pytest

REPO = Path(__file__).resolve().parents[1]
TIMEOUT = 120  # s; a first import may compile numba kernels


def _node(kind, *args, timeout=TIMEOUT):
    env = dict(graph_env(pick_domain_id()), PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, '-m', f'pneumatic_pwm_ctrl.nodes.{kind}', *args],
                          stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=str(REPO))


@pytest.mark.parametrize('kind', sorted(spec.NODES))
def test_help_text_lists_every_parameter(kind):
    text = param_table.help_text(kind)
    listed = {line.split(' = ', 1)[0].strip() for line in text.splitlines()
              if line.startswith('  ') and not line.startswith('      ')}
    assert listed == set(spec.node_param_names(kind))
    for r in param_table.rows(kind):
        if r.unit:
            assert f'{r.name} = {param_table.fmt(r.default)} {r.unit}' in text
        if r.constraint.startswith('['):
            assert f'range {r.constraint}' in text.split(f'  {r.name} = ', 1)[1].split('\n')[0]


def test_help_of_a_node_process():
    proc = _node('plant_sim', '--help')
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert out.startswith('usage: plant_sim')
    for name in spec.node_param_names('plant_sim'):
        assert f'  {name} = ' in out, name
    assert param_table.help_text('plant_sim') in out
    mass = next(r for r in param_table.rows('plant_sim') if r.name == 'rig.mass')
    assert (f'  rig.mass = {param_table.fmt(mass.default)} kg, range {mass.constraint}, '
            'read-only\n') in out
    assert 'GRAPH.md' in out and 'see docs/GRAPH.md' not in out


@pytest.mark.parametrize('args, expect', [
    (['--params-file', '/nonexistent/params.yaml'], 'no such file'),
    (['--params-file', '{tmp}'], 'is a directory'),
    (['--params-file', '{tmp}/bad.yaml'], 'not valid YAML'),
    (['--params-file', '{tmp}/list.yaml'], 'expected node sections'),
    (['-p', 'seed'], 'expected NAME:=VALUE'),
    (['-r', 'foo'], 'remap rule'),
])
def test_bad_ros_args_give_one_line_and_status_2(tmp_path, args, expect):
    (tmp_path / 'bad.yaml').write_text('/**:\n  ros__parameters: {a: [1, 2\n',
                                       encoding='utf-8')
    (tmp_path / 'list.yaml').write_text('- 1\n- 2\n', encoding='utf-8')
    args = [a.format(tmp=tmp_path) for a in args]
    proc = _node('pwm_scheduler', '--ros-args', *args)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith('pwm_scheduler: error: '), proc.stderr
    assert expect in lines[0] and 'Traceback' not in proc.stderr and ', at /' not in lines[0]


def test_check_ros_args_accepts_what_rcl_accepts(tmp_path):
    empty = tmp_path / 'empty.yaml'
    empty.write_text('', encoding='utf-8')
    for argv in (['x'], ['x', '--ros-args', '-p', 'a:=1', '--params-file', str(empty)],
                 ['x', '--ros-args', '--params-file', str(REPO / 'config' / 'sc_thresholds.yaml')],
                 ['x', '--params-file', 'not/a/ros/arg', '--ros-args', '-r', '__ns:=/a']):
        assert ros_args.check_ros_args(argv) is None, argv
    assert ros_args.check_ros_args(['x', '--ros-args', '-p']) == '-p needs a value'


def test_params_file_patterns():
    m = ros_args.pattern_matches
    assert m('/**', '/actuator/plant_sim') and m('/**', '/plant_sim')
    assert m('/**/plant_sim', '/actuator/plant_sim') and m('/**/plant_sim', '/plant_sim')
    assert m('/actuator/*', '/actuator/plant_sim') and not m('/actuator/*', '/master/plant_sim')
    assert m('plant_sim', '/plant_sim') and not m('plant_sim', '/actuator/plant_sim')
    assert not m('/**/pwm_scheduler', '/actuator/plant_sim')


def test_override_sources_and_unknown(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    mbc.omega: 60.0\n    bogus: 1\n'
                 '/**/pwm_scheduler:\n  ros__parameters:\n    sc.epsilon: 3.0\n'
                 '    pwm: {period_slots: 5}\n'
                 'actuator:\n  plant_sim:\n    ros__parameters: {plant.mas: 1.0}\n',
                 encoding='utf-8')
    argv = ['x', '--ros-args', '-p', 'pwm.sample_perod:=0.002', '-p', 'pwm_scheduler:seeed:=1',
            '-p', 'other:law:=SC3', '--params-file', str(f)]
    explicit, specific = ros_args.override_sources(argv, 'pwm_scheduler',
                                                   '/actuator/pwm_scheduler')
    assert explicit == {'pwm.sample_perod', 'seeed'}
    assert specific == {'sc.epsilon', 'pwm.period_slots'}
    known = set().union(*(spec.node_param_names(k) for k in spec.NODES))
    declared = set(spec.node_param_names('pwm_scheduler'))
    overrides = ['mbc.omega', 'bogus', 'sc.epsilon', 'pwm.period_slots', 'pwm.sample_perod',
                 'seeed']
    assert ros_args.unknown_overrides(overrides, declared, explicit, specific, known) == [
        'bogus', 'pwm.sample_perod', 'sc.epsilon', 'seeed']


def test_unknown_override_warning_in_process(ros, tmp_path):
    from pneumatic_pwm_ctrl.nodes.node_cli import warn_unknown_overrides
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    plant.load_mass: 0.0\n    mbc.omegaa: 1.0\n'
                 '/**/position_controller:\n  ros__parameters:\n    plant.wall_stiffness: 1.0\n',
                 encoding='utf-8')
    argv = ['position_controller', '--ros-args', '-p', 'mbc.omega:=70.0', '-p', 'lawz:=SC3',
            '--params-file', str(f)]
    node = PositionController(cli_args=argv[1:], use_global_arguments=False)
    try:
        assert node.get_parameter('mbc.omega').value == 70.0
        names = warn_unknown_overrides(node, argv, 'position_controller')
    finally:
        node.destroy_node()
    # plant.load_mass is the plant's (a /** key); plant.wall_stiffness names this node.
    assert names == ['lawz', 'mbc.omegaa', 'plant.wall_stiffness']


def test_unknown_override_warning_from_a_node_process():
    env = dict(graph_env(pick_domain_id()), PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, '-m', 'pneumatic_pwm_ctrl.nodes.pwm_scheduler', '--ros-args',
         '-p', 'clock_mode:=realtime', '-p', 'pwm.period_slot:=5'],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=env, cwd=str(REPO), start_new_session=True)
    lines = []
    try:
        lines = read_stderr_until(proc, 'pwm.period_slot', TIMEOUT)
    finally:
        rest = sigint_and_wait(proc)[1]
    warned = [ln for ln in lines + rest.splitlines() if 'matches no parameter' in ln]
    assert len(warned) == 1, ''.join(lines) + rest
    assert "'pwm.period_slot'" in warned[0] and '[WARN]' in warned[0]
