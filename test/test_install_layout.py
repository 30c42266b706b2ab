"""
Install layout: every executable where `ros2 run` looks, under pip and colcon.

``ros2 run pneumatic_pwm_ctrl NAME`` runs ``<prefix>/lib/pneumatic_pwm_ctrl/NAME``
where ``<prefix>`` is the package's entry on AMENT_PREFIX_PATH. Two install
paths must give that layout:

* pip (``pip install .``, done by scripts/setup_env.sh into the venv that runs
  these tests): console scripts go to ``<prefix>/bin``; setup.py adds sh
  wrappers in ``<prefix>/lib/pneumatic_pwm_ctrl`` that exec them.
* colcon (``colcon build``, standard isolated layout): setup.cfg sends the
  console scripts themselves to ``install/pneumatic_pwm_ctrl/lib/pneumatic_pwm_ctrl``.
"""

import importlib.metadata
import importlib.util
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import sysconfig

import pytest

PACKAGE = 'pneumatic_pwm_ctrl'
REPO = Path(__file__).resolve().parents[1]
INTERFACES_MD = REPO / 'docs' / 'INTERFACES.md'

# The executables table of docs/INTERFACES.md (name -> module:function); kept
# here too so that the layout tests run where docs/ is absent, and checked
# against the document where it is present.
EXECUTABLES = {
    'pneumatic_experiment': 'pneumatic_pwm_ctrl.cli.experiment:main',
    'pneumatic_bag_report': 'pneumatic_pwm_ctrl.analysis.report:main',
    'pneumatic_reproduce': 'pneumatic_pwm_ctrl.analysis.reproduce:main',
    'pneumatic_identify': 'pneumatic_pwm_ctrl.cli.identify:main',
    'plant_sim': 'pneumatic_pwm_ctrl.nodes.plant_sim:main',
    'valve_driver': 'pneumatic_pwm_ctrl.nodes.valve_driver:main',
    'position_controller': 'pneumatic_pwm_ctrl.nodes.position_controller:main',
    'force_controller': 'pneumatic_pwm_ctrl.nodes.force_controller:main',
    'pwm_scheduler': 'pneumatic_pwm_ctrl.nodes.pwm_scheduler:main',
    'reference_generator': 'pneumatic_pwm_ctrl.nodes.reference_generator:main',
    'teleop_coordinator': 'pneumatic_pwm_ctrl.nodes.teleop_coordinator:main',
    'operator_sim': 'pneumatic_pwm_ctrl.nodes.operator_sim:main',
    'bag_recorder': 'pneumatic_pwm_ctrl.nodes.bag_recorder:main',
    'node_container': 'pneumatic_pwm_ctrl.nodes.container:main',
    'pneumatic_graph': 'pneumatic_pwm_ctrl.launcher.cli:main',
    'sensor_driver': 'pneumatic_pwm_ctrl.nodes.sensor_driver:main',
    'pneumatic_calibrate': 'pneumatic_pwm_ctrl.hardware.calibration:main',
}
NAMES = sorted(EXECUTABLES)

# What the colcon build needs from the repository (copied to a temporary
# workspace, so that colcon never crawls .venv, build/ or runs/).
PACKAGE_FILES = ['package.xml', 'LICENSE', 'setup.py', 'setup.cfg', 'resource', 'config',
                 'docs', 'scripts', 'launch', PACKAGE]
HELP_TIMEOUT = 120  # s; a first import may compile numba kernels
BUILD_TIMEOUT = 600  # s


def _interfaces_executables():
    """Parse the Executables table of docs/INTERFACES.md."""
    text = INTERFACES_MD.read_text(encoding='utf-8')
    section = text.split('## Executables', 1)[1].split('\n## ', 1)[0]
    rows = re.findall(r'^\|\s*([A-Za-z_][\w]*)\s*\|\s*([\w.]+:\w+)\s*\|\s*$', section, re.M)
    return {name: target for name, target in rows if name != 'name'}


def _config_files(sub='config'):
    """Return the repository's config/ (or ``sub``/) files, relative to that directory."""
    root = REPO / sub
    return sorted(str(p.relative_to(root)) for p in root.rglob('*')
                  if p.is_file() and not p.name.startswith('.') and '__pycache__' not in p.parts)


def _run_help(argv, env=None, cwd=None):
    proc = subprocess.run(
        [*argv, '--help'], stdin=subprocess.DEVNULL, capture_output=True, text=True,
        timeout=HELP_TIMEOUT, env=env, cwd=cwd)
    assert proc.returncode == 0, (
        '%s --help exited %d\nstdout:\n%s\nstderr:\n%s'
        % (argv[-1], proc.returncode, proc.stdout, proc.stderr))
    assert 'usage' in proc.stdout.lower(), proc.stdout
    return proc.stdout


def _check_node_help(name, text, share):
    """Check that a node's --help lists each of its parameters and the installed docs."""
    from pneumatic_pwm_ctrl.core.loop import graph as spec
    if name not in spec.NODES:
        return
    missing = [p for p in spec.node_param_names(name) if f'  {p} = ' not in text]
    assert not missing, '%s --help does not list %s' % (name, missing)
    graph = Path(share) / 'docs' / 'GRAPH.md'
    assert str(graph) in text, text[-500:]
    assert graph.is_file(), graph


def test_executables_match_interfaces_md():
    if not INTERFACES_MD.is_file():
        pytest.skip('docs/INTERFACES.md is not in this checkout')
    assert _interfaces_executables() == EXECUTABLES


# --- pip: the venv running the tests --------------------------------------------------


def _installed_dist():
    """
    Return the pip-installed distribution in this venv's site-packages, or None.

    Looked up there explicitly: ``python -m pytest`` puts the repository on
    sys.path, where pip's in-tree build leaves a pneumatic_pwm_ctrl.egg-info.
    """
    paths = sysconfig.get_paths()
    site_dirs = sorted({paths['purelib'], paths['platlib']})
    return next(iter(importlib.metadata.distributions(name=PACKAGE, path=site_dirs)), None)


@pytest.fixture(scope='module')
def pip_prefix():
    if _installed_dist() is None:
        pytest.fail('%s is not pip-installed in %s: run scripts/setup_env.sh'
                    % (PACKAGE, sys.prefix))
    return Path(sys.prefix).resolve()


def test_pip_entry_points_match(pip_prefix):
    eps = _installed_dist().entry_points
    scripts = {ep.name: ep.value for ep in eps if ep.group == 'console_scripts'}
    assert scripts == EXECUTABLES


def test_pip_install_is_current(pip_prefix):
    """The installed package.xml and config/ are the repository's: no stale install."""
    share = pip_prefix / 'share' / PACKAGE
    assert (share / 'package.xml').read_bytes() == (REPO / 'package.xml').read_bytes(), (
        'installed package.xml differs from the repository: run scripts/setup_env.sh')
    for rel in _config_files():
        assert (share / 'config' / rel).read_bytes() == (REPO / 'config' / rel).read_bytes(), rel
    for rel in _config_files('docs'):
        assert (share / 'docs' / rel).read_bytes() == (REPO / 'docs' / rel).read_bytes(), rel
    for rel in _config_files('launch'):          # where ros2 launch looks for them
        assert (share / 'launch' / rel).read_bytes() == (REPO / 'launch' / rel).read_bytes(), rel
    assert _config_files('launch'), 'no launch files'
    assert (share / 'LICENSE').read_bytes() == (REPO / 'LICENSE').read_bytes()


def test_pip_ament_index_and_share(pip_prefix, monkeypatch):
    marker = pip_prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    assert marker.is_file()
    share = pip_prefix / 'share' / PACKAGE
    assert (share / 'package.xml').is_file()
    assert (share / 'config').is_dir()
    installed = sorted(str(p.relative_to(share / 'config'))
                       for p in (share / 'config').rglob('*') if p.is_file())
    assert set(_config_files()) <= set(installed)
    assert _config_files(), 'config/ holds no file'

    from ament_index_python.packages import get_package_prefix
    from ament_index_python.packages import get_package_share_directory
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(pip_prefix))
    assert Path(get_package_share_directory(PACKAGE)).resolve() == share
    assert Path(get_package_prefix(PACKAGE)).resolve() == pip_prefix


def test_pip_lib_wrappers_are_recorded(pip_prefix):
    """The lib/ wrappers are in pip's RECORD, so `pip uninstall` removes them."""
    dist = _installed_dist()
    files = {Path(dist.locate_file(f)).resolve() for f in dist.files}
    for name in NAMES:
        assert pip_prefix / 'lib' / PACKAGE / name in files, name


@pytest.mark.parametrize('name', NAMES)
def test_pip_executable_in_lib(pip_prefix, name):
    console_script = pip_prefix / 'bin' / name
    assert console_script.is_file(), console_script
    exe = pip_prefix / 'lib' / PACKAGE / name
    assert exe.is_file(), '%s missing (ros2 run looks there)' % exe
    assert os.access(exe, os.X_OK), '%s is not executable' % exe
    env = dict(os.environ, AMENT_PREFIX_PATH=str(pip_prefix))
    _check_node_help(name, _run_help([str(exe)], env=env), pip_prefix / 'share' / PACKAGE)


# --- colcon: standard isolated layout in a temporary workspace ------------------------


def _colcon_available():
    return (importlib.util.find_spec('colcon_core') is not None
            and importlib.util.find_spec('colcon_ros') is not None)


def _copy_package(dst):
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '*.egg-info', '.*')
    dst.mkdir(parents=True)
    for item in PACKAGE_FILES:
        src = REPO / item
        if src.is_dir():
            shutil.copytree(src, dst / item, ignore=ignore)
        else:
            shutil.copy2(src, dst / item)


@pytest.fixture(scope='module', params=['install', 'symlink-install'])
def colcon_ws(request, tmp_path_factory):
    if not _colcon_available():
        pytest.skip('colcon_core / colcon_ros are not importable in %s' % sys.executable)
    ws = tmp_path_factory.mktemp('colcon_' + request.param.replace('-', '_'))
    src = ws / 'src'
    _copy_package(src / PACKAGE)
    argv = [sys.executable, '-m', 'colcon', '--log-base', str(ws / 'log'), 'build',
            '--base-paths', str(src), '--build-base', str(ws / 'build'),
            '--install-base', str(ws / 'install')]
    if request.param == 'symlink-install':
        argv.append('--symlink-install')
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    proc = subprocess.run(argv, cwd=ws, stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, timeout=BUILD_TIMEOUT, env=env)
    assert proc.returncode == 0, (
        'colcon build failed (%d)\nstdout:\n%s\nstderr:\n%s'
        % (proc.returncode, proc.stdout[-8000:], proc.stderr[-8000:]))
    return ws


def test_colcon_layout(colcon_ws):
    prefix = colcon_ws / 'install' / PACKAGE
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / PACKAGE).is_file()
    share = prefix / 'share' / PACKAGE
    assert (share / 'package.xml').is_file()
    for rel in _config_files():
        assert (share / 'config' / rel).is_file(), rel
    for rel in _config_files('docs'):
        assert (share / 'docs' / rel).is_file(), rel
    for name in NAMES:
        exe = prefix / 'lib' / PACKAGE / name
        assert exe.is_file(), '%s missing (ros2 run looks there)' % exe
        assert os.access(exe, os.X_OK), '%s is not executable' % exe
        # The console script itself, not setup.py's pip-only sh wrapper.
        first_line = exe.read_text(encoding='utf-8').splitlines()[0]
        assert first_line.startswith('#!') and 'python' in first_line, (exe, first_line)


@pytest.mark.parametrize('name', ['pneumatic_experiment', 'plant_sim'])
def test_colcon_executable_runs(colcon_ws, name):
    """Run a colcon-installed executable the ROS way: source local_setup.sh first."""
    install = colcon_ws / 'install'
    exe = install / PACKAGE / 'lib' / PACKAGE / name
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    script = ('. "%s" && "%s" -c "import %s, sys; sys.stdout.write(%s.__file__)"'
              % (install / 'local_setup.sh', sys.executable, PACKAGE, PACKAGE))
    # cwd: the workspace, so that the repository is not on sys.path.
    proc = subprocess.run(['bash', '-c', script], stdin=subprocess.DEVNULL, cwd=colcon_ws,
                          capture_output=True, text=True, timeout=HELP_TIMEOUT, env=env)
    assert proc.returncode == 0, proc.stderr
    module_file = Path(proc.stdout.strip()).resolve()
    assert Path(colcon_ws).resolve() in module_file.parents, (
        'sourcing the colcon install imports %s from %s' % (PACKAGE, module_file))
    text = _run_help(['bash', '-c', '. "%s" && exec "%s" "$@"' % (install / 'local_setup.sh',
                                                                  exe), name],
                     env=env, cwd=colcon_ws)
    _check_node_help(name, text, install / PACKAGE / 'share' / PACKAGE)
