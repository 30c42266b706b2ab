"""
docs/MODEL.md and docs/EXPERIMENTS.md are the repository's own reference: they must resolve.

* Every citation ``MODEL.md s.N``, ``MODEL.md section N`` or ``MODEL.md s.N-M`` in a
  tracked text file names a numbered section (``## N. ...``) of docs/MODEL.md, and
  the modules that implement sections 1-9 cite the section they implement.
* docs/EXPERIMENTS.md has a section per named scenario (E1-E7) and a row per
  comparison of analysis/comparisons.py, with the same id, experiment and statement.
* No tracked file but this one points outside the repository (a shared design folder).
"""

import inspect
from pathlib import Path
import re
import subprocess

import pytest

REPO = Path(__file__).resolve().parents[1]
MODEL_MD = REPO / 'docs' / 'MODEL.md'
EXPERIMENTS_MD = REPO / 'docs' / 'EXPERIMENTS.md'

HEADING = re.compile(r'^## (\d+)\. \S', re.M)
CITATION = re.compile(r'MODEL\.md\s+(?:s\.\s*|section\s+)(\d+)(?:\s*-\s*(\d+))?')
TEXT_SUFFIXES = ('.py', '.md', '.yaml', '.yml', '.sh', '.cfg', '.ini', '.txt', '.xml')
OUTSIDE = ('../shared/', '/work/shared')
#: Files left out of the outside-reference check (this test names the patterns).
NOT_YET_CHECKED = ('test/test_docs_model.py',)
SKIP_DIRS = {'build', 'install', 'log', 'runs', '__pycache__'}


def tracked_files():
    """Return the repository's tracked files (relative POSIX paths)."""
    try:
        out = subprocess.run(['git', '-C', str(REPO), 'ls-files', '-z'], check=True,
                             capture_output=True).stdout.decode()
        files = [f for f in out.split('\0') if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
    if not files:   # not a git checkout: every file outside build and dot directories
        files = [p.relative_to(REPO).as_posix() for p in REPO.rglob('*') if p.is_file()
                 and not any(part.startswith('.') or part in SKIP_DIRS
                             for part in p.relative_to(REPO).parts[:-1])]
    return sorted(f for f in files if (REPO / f).is_file())


def model_sections():
    """Return the section numbers of docs/MODEL.md's numbered headings, in order."""
    return [int(n) for n in HEADING.findall(MODEL_MD.read_text())]


def citations(text):
    """Yield (line number, section numbers) of each MODEL.md citation in text."""
    for m in CITATION.finditer(text):
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) else lo
        numbers = list(range(lo, hi + 1)) if hi >= lo else [lo, hi]
        yield text.count('\n', 0, m.start()) + 1, numbers


def test_model_sections_are_numbered_once_each_from_1():
    sections = model_sections()
    assert sections, f'{MODEL_MD} has no "## N. title" headings'
    assert sections == list(range(1, len(sections) + 1)), sections
    # 1-9 follow the paper (valves .. teleoperation); the code cites them by number.
    assert len(sections) >= 9, sections


def test_every_model_citation_names_a_section():
    sections = set(model_sections())
    bad, found = [], 0
    for f in tracked_files():
        if not f.endswith(TEXT_SUFFIXES):
            continue
        text = (REPO / f).read_text(errors='replace')
        for line, numbers in citations(text):
            found += f.endswith('.py')
            missing = [n for n in numbers if n not in sections]
            if missing:
                bad.append(f'{f}:{line}: MODEL.md s.{missing[0]}')
    assert found, 'no "MODEL.md s.N" citation found in any .py file: is the pattern stale?'
    assert not bad, ('citations of sections docs/MODEL.md does not have '
                     f'(it has {sorted(sections)}):\n' + '\n'.join(bad))


def _law_objects():
    from pneumatic_pwm_ctrl.core.laws import force
    from pneumatic_pwm_ctrl.core.laws import mapping
    from pneumatic_pwm_ctrl.core.laws import model
    from pneumatic_pwm_ctrl.core.laws import position
    from pneumatic_pwm_ctrl.core.plant import cylinder as plant
    from pneumatic_pwm_ctrl.core.pwm import modes
    from pneumatic_pwm_ctrl.core.pwm import scheduler as pwm
    from pneumatic_pwm_ctrl.core.teleop import operator as teleop
    return {1: modes.mode_of, 2: plant.PneumaticPlant, 3: model.ActuatorModel,
            4: mapping.duty_map, 5: pwm.PwmScheduler, 6: position.MBCController,
            7: position.SwitchedController, 8: force.ForceController,
            9: teleop.Coordinator}


@pytest.mark.parametrize('section', range(1, 10))
def test_the_module_of_each_paper_section_cites_it(section):
    path = Path(inspect.getsourcefile(_law_objects()[section]))
    cited = {n for _, numbers in citations(path.read_text()) for n in numbers}
    assert section in cited, (f'{path.relative_to(REPO)} implements docs/MODEL.md '
                              f's.{section} but cites only {sorted(cited)}')


def test_experiments_md_has_every_scenario_and_comparison():
    from pneumatic_pwm_ctrl.analysis import comparisons, plan
    from pneumatic_pwm_ctrl.core.experiments.scenarios import SCENARIOS
    text = EXPERIMENTS_MD.read_text()
    missing = [f'section "## {name}:"' for name in SCENARIOS
               if not re.search(rf'^## {re.escape(name)}:', text, re.M)]
    for c in comparisons.build(plan.E4_MASSES, plan.E5_FREQS, plan.E6_FREQS, plan.E6_LOADS):
        row = f'| {c.id} | {c.scenario} | {c.text} |'
        if row not in text:
            missing.append(f'row "{row}"')
    assert not missing, f'{EXPERIMENTS_MD} lacks:\n' + '\n'.join(missing)


def test_no_file_points_outside_the_repository():
    bad = []
    for f in tracked_files():
        if f.startswith(NOT_YET_CHECKED):
            continue
        data = (REPO / f).read_bytes()
        for pattern in OUTSIDE:
            at = data.find(pattern.encode())
            if at >= 0:
                line = data.count(b'\n', 0, at) + 1
                bad.append(f'{f}:{line}: {pattern}')
    assert not bad, 'references outside the repository:\n' + '\n'.join(bad)
