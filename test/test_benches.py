"""
The benches stay runnable (issue 24): every bench/ script imports, and answers --help.

Each script is imported as a module (nothing runs: ``main`` is only called under
``__main__``) and imports only the package, never the test tree; a script with an
argparse command line prints its help and exits 0.  The offline benches with a small
setting also run it (marked slow): bench/file_reference_methods.py, which once
patched a function that had moved, and bench/e7_wall_reach.py.
"""

import importlib.util
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.join(REPO, 'bench')
SCRIPTS = sorted(f for f in os.listdir(BENCH) if f.endswith('.py'))


@pytest.mark.parametrize('script', SCRIPTS)
def test_a_bench_imports_only_the_package_and_has_a_main(script, monkeypatch):
    path = os.path.join(BENCH, script)
    text = open(path).read()
    assert "'test'" not in text and 'from harness' not in text, \
        f'{script} reaches into test/: use pneumatic_pwm_ctrl.launcher.harness'
    monkeypatch.setattr(sys, 'path', list(sys.path))
    spec = importlib.util.spec_from_file_location(f'bench_{script[:-3]}', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert callable(getattr(module, 'main', None)), f'{script} has no main()'
    assert (module.__doc__ or '').strip(), f'{script} has no docstring saying what it measures'


@pytest.mark.parametrize('script', [s for s in SCRIPTS
                                    if 'argparse' in open(os.path.join(BENCH, s)).read()])
def test_a_bench_answers_help(script):
    out = subprocess.run([sys.executable, os.path.join(BENCH, script), '--help'],
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0 and 'usage' in out.stdout, out.stderr[-2000:]


@pytest.mark.slow
@pytest.mark.parametrize('argv', [
    ['file_reference_methods.py', '--duration', '0.5'],
    ['e7_wall_reach.py', '--depths', '0.03', '--seeds', '1'],
])
def test_an_offline_bench_runs_on_its_smallest_setting(argv):
    out = subprocess.run([sys.executable, os.path.join(BENCH, argv[0])] + argv[1:],
                         capture_output=True, text=True, timeout=600, cwd=REPO)
    assert out.returncode == 0, out.stderr[-3000:]
    assert len(out.stdout.splitlines()) >= 3, out.stdout
