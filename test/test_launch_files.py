"""
Issue 22: the launch files start what the scripts start (compared, not assumed).

Always: each launch file's arguments become the pneumatic_graph command line whose
processes and parameters file equal the script's own ``--print`` output, for the
defaults and for changed options.  Where the real ROS 2 ``launch`` package can be
imported (it is not on PyPI: a ROS install, or ros2/launch jazzy installed with
--no-deps), the launch files also run: a 3 s position loop ends by itself with a
complete bag, and SIGINT to a running pair stops every node with a complete bag.
"""

import os
import signal
import subprocess
import sys
import time

from pneumatic_pwm_ctrl.launcher.launch_files import graph_argv, LAUNCH_FILES
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _has_launch():
    # the repository's own launch/ folder is a namespace package to the import
    # system: only the real package has LaunchDescription
    try:
        from launch import LaunchDescription  # noqa: F401
    except ImportError:
        return False
    return True


HAS_LAUNCH = _has_launch()
NEEDS_LAUNCH = pytest.mark.skipif(not HAS_LAUNCH, reason='the ROS 2 launch package is not '
                                  'installed (not on PyPI; see the README)')


def _script_print(script, options, bag):
    out = subprocess.run(['bash', os.path.join(REPO, 'scripts', script), '--print',
                          '--bag', bag] + options, capture_output=True, text=True,
                         timeout=120, check=True)
    return out.stdout


def _launch_print(launch_file, values, bag):
    argv = graph_argv(launch_file, dict(values, bag=bag)) + ['--print']
    out = subprocess.run([sys.executable, '-m', 'pneumatic_pwm_ctrl.launcher'] + argv,
                         capture_output=True, text=True, timeout=120, check=True)
    return out.stdout


@pytest.mark.parametrize('script, launch_file, options, values', [
    ('position_loop.sh', 'position_loop.launch.py', [], {}),
    ('teleop_pair.sh', 'teleop_pair.launch.py', [], {}),
    ('teleop_pair.sh', 'teleop_pair.launch.py',
     ['--modes', '3', '--clock', 'realtime', '--duration', '12', '--composition', 'node'],
     {'modes': '3', 'clock': 'realtime', 'duration': '12', 'composition': 'node'}),
    ('position_loop.sh', 'rig.launch.py', ['--rig', '--fake-rig'], {'fake_rig': 'true'}),
    ('teleop_pair.sh', 'pair_side.launch.py', ['--side', 'slave', '--peer', '10.0.0.1'],
     {'side': 'slave', 'peer': '10.0.0.1'}),
])
def test_a_launch_file_plans_the_scripts_processes_and_parameters(tmp_path, script,
                                                                  launch_file, options,
                                                                  values):
    bag = str(tmp_path / 'bag')
    assert _launch_print(launch_file, values, bag) == _script_print(script, options, bag)


def test_every_launch_file_is_installed_and_calls_the_shared_body():
    for name in LAUNCH_FILES:
        text = open(os.path.join(REPO, 'launch', name)).read()
        assert f"_generate('{name}')" in text, name
    found = [f for f in os.listdir(os.path.join(REPO, 'launch')) if f.endswith('.launch.py')]
    assert sorted(found) == sorted(LAUNCH_FILES)


def test_an_unknown_argument_or_a_side_less_split_is_refused():
    with pytest.raises(ValueError, match='unknown launch argument'):
        graph_argv('teleop_pair.launch.py', {'controller': 'MBC3'})
    with pytest.raises(ValueError, match='side:=master or side:=slave'):
        graph_argv('pair_side.launch.py', {})


_RUNNER = """
import sys
from launch import LaunchDescription, LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
args = dict(a.split(':=', 1) for a in sys.argv[2:])
ls = LaunchService(argv=[])
ls.include_launch_description(LaunchDescription([IncludeLaunchDescription(
    PythonLaunchDescriptionSource(sys.argv[1]), launch_arguments=args.items())]))
sys.exit(ls.run())
"""


def _launch(launch_file, args, env):
    return subprocess.Popen([sys.executable, '-c', _RUNNER,
                             os.path.join(REPO, 'launch', launch_file)]
                            + [f'{k}:={v}' for k, v in args.items()],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, start_new_session=True)


def _complete(bag):
    from pneumatic_pwm_ctrl.bag import reader
    data = reader.read_bag(str(bag))
    assert not data.truncated, data.message
    return data


@NEEDS_LAUNCH
@pytest.mark.slow
def test_the_position_loop_launch_file_runs_to_its_end_with_a_complete_bag(tmp_path):
    bag = tmp_path / 'bag'
    proc = _launch('position_loop.launch.py', {'duration': '3', 'bag': str(bag)},
                   dict(os.environ))
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, out
    data = _complete(bag)
    assert len(data.topics['/actuator/joint_states']) == 1500


@NEEDS_LAUNCH
@pytest.mark.slow
def test_sigint_to_the_pair_launch_stops_every_node_with_a_complete_bag(tmp_path):
    bag = tmp_path / 'bag'
    proc = _launch('teleop_pair.launch.py', {'duration': '60', 'bag': str(bag),
                                             'composition': 'node'}, dict(os.environ))
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not (bag / 'metadata.yaml').exists():
            time.sleep(0.5)
        time.sleep(3.0)
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert 'process has finished cleanly' in out, out
    data = _complete(bag)
    assert len(data.topics['/master/joint_states']) > 100
    left = subprocess.run(['pgrep', '-f', str(bag)], capture_output=True, text=True).stdout
    assert left.strip() == '', left
