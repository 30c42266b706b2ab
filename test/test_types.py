"""
core/ type-checks with mypy (issue 24): every annotation there is consistent.

mypy reads the settings of setup.cfg [mypy]; a parameter that defaults to None is
``Optional[...]``.  Skipped where mypy is not installed (requirements-dev.txt has it).
"""

import importlib.util
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.skipif(importlib.util.find_spec('mypy') is None, reason='mypy is not installed')
def test_core_type_checks():
    out = subprocess.run([sys.executable, '-m', 'mypy', '--cache-dir',
                          os.path.join(REPO, 'build', 'mypy_cache'), 'pneumatic_pwm_ctrl/core'],
                         cwd=REPO, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
