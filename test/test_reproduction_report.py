"""
The reproduction report is its facts rendered through a template that names them.

* The template names only facts that exist: the committed docs/reproduction.json
  renders without a missing key, to the committed docs/reproduction.md; and the facts
  of a full plan (synthetic metrics for every run of it, so no simulation) render every
  section, whatever the verdicts.
* The template retypes no constant: no number in its prose is a value defined in
  analysis/paper.py, analysis/comparisons.py, core/params.py (defaults, also in the
  units the prose uses) or the other analysis modules and scenarios the report states;
  its code holds no number but a format precision or an index.
"""

import ast
import json
import math
from pathlib import Path
import re

import numpy as np
from pneumatic_pwm_ctrl.analysis import facts as rfacts, reproduce, writeup
from pneumatic_pwm_ctrl.analysis.ablations import LOAD_REFERENCE, LOAD_VARIANTS, SC_VARIANTS
from pneumatic_pwm_ctrl.analysis.metrics import SPLIT_KEYS
from pneumatic_pwm_ctrl.analysis.plan import build_jobs, FULL, QUICK, SMOKE
from pneumatic_pwm_ctrl.analysis.results import Results
from pneumatic_pwm_ctrl.core.experiments import metrics as cm
from pneumatic_pwm_ctrl.core.experiments.scenarios import SCENARIOS
from pneumatic_pwm_ctrl.core.params import GROUPS
import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / 'pneumatic_pwm_ctrl'
TEMPLATES = sorted(Path(writeup.TEMPLATE_DIR).glob('*.j2'))
DOCS = REPO / 'docs'

#: The metrics run_job gives a position run and a teleoperation run (core/experiments/metrics.py,
#: analysis/metrics.py and jobs.py's extras).
POSITION_KEYS = (cm.POSITION_KEYS + cm.TRUE_KEYS + SPLIT_KEYS
                 + ('steady_fraction', 'active_window_hz', 'switches_per_active_window',
                    'rest_rms_mm', 'rest_rms_mean_mm', 'rest_ptp_mm', 'rest_ptp_mean_mm',
                    'rest_drift_mm', 'rest_tnss_hz'))
TELEOP_KEYS = cm.TELEOP_KEYS + (
    'master_full_mode_fraction', 'master_half_mode_fraction', 'master_m1_fraction',
    'master_median_run_samples', 'master_cycle_hz', 'master_tau_fast_rms_n', 'master_s_rms',
    'master_y_fast_rms_mm', 'slave_tnss_hz')


def synthetic_results(plan, seed):
    """Return Results with random metrics, of the keys run_job gives, for every job."""
    rng = np.random.default_rng(seed)
    results = Results()
    for job in build_jobs(plan, {}):
        exp = job.key[0]
        keys = TELEOP_KEYS if job.scenario == 'E7' else POSITION_KEYS
        metrics = {k: float(rng.uniform(0.1, 100.0)) for k in keys}
        if job.scenario == 'E4':
            metrics['ramp_rms_mm'] = float(rng.uniform(0.1, 10.0))
        if exp == 'E7' and rng.random() < 0.3:
            metrics['contact_force_rms_n'] = None     # no contact in this run
        if job.scenario == 'E7' and (job.key[2].endswith('hand_still') or rng.random() < 0.2):
            metrics['master_switches'] = metrics['slave_switches'] = 0.0   # a quiet loop
        results.add({'key': job.key, 'metrics': metrics, 'wall_s': 0.0})
    for v in tuple(SC_VARIANTS) + tuple(LOAD_VARIANTS):
        results.fallback[v] = LOAD_REFERENCE.get(v, 'default')
    return results


def synthetic_facts(plan, seed, out):
    """Return the facts of a plan's synthetic results (what write_all writes)."""
    results = synthetic_results(plan, seed)
    variants = ('default',) + plan.variants + plan.sc_variants + plan.load_variants
    ctx = rfacts.Context(
        plan=plan, results=results, verdicts=reproduce.evaluate(results, plan, variants),
        per_seed=reproduce.per_seed(results, plan), comparisons=reproduce.comparison_list(plan),
        out=str(out), sc_params={'sc': {'epsilon': 3.0, 'beta': 70.0}}, sc_source='test',
        run_wall_s=1.0, commit='', date='today', command='pneumatic_reproduce')
    return rfacts.build(ctx, {'e1_steps_fig5': 'figures/e1_steps_fig5.png'})


@pytest.mark.parametrize('plan, seed', [(FULL, 0), (FULL, 1), (QUICK, 2), (SMOKE, 3)])
def test_every_section_of_a_plan_renders(tmp_path, plan, seed):
    """Full, quick and smoke plans render; the sections of their experiments are there."""
    facts = synthetic_facts(plan, seed, tmp_path)
    look = writeup.FactsLookup(facts)
    md = writeup.render(facts, 'BEYOND', look)
    for exp in plan.experiments:
        assert f'## {exp}: ' in md
    assert ('## E2: ' in md) == ('E2' in plan.experiments)
    assert ('## Ablations' in md) == bool(plan.variants)
    assert '## Beyond the paper' in md and 'BEYOND' in md
    assert '![e1_steps_fig5](figures/e1_steps_fig5.png)' not in md   # alt text is 'E1'
    assert '![E1](figures/e1_steps_fig5.png)' in md
    assert 'nan' not in md.split() and '{{' not in md and '{%' not in md
    # What the JSON keeps renders to the same text (ablation metrics cut to those read).
    pruned = json.loads(json.dumps(look.pruned()))
    assert writeup.render(pruned, 'BEYOND') == md
    if plan.variants:
        def stored(table):
            return sum(len(m) for runs in table.values() for by_ctrl in runs.values()
                       for m in by_ctrl.values())
        assert 0 < stored(pruned['ablation_metrics']) < stored(facts['ablation_metrics'])


def test_a_name_the_facts_lack_is_an_error(tmp_path):
    """A missing run or key fails the render: StrictUndefined and the strict m()."""
    facts = synthetic_facts(QUICK, 4, tmp_path)
    broken = json.loads(json.dumps(facts))
    del broken['metrics']['E1']['SC3']
    with pytest.raises(KeyError, match='no run E1 SC3'):
        writeup.render(broken)
    broken = json.loads(json.dumps(facts))
    del broken['paper']['table_vi']
    with pytest.raises(Exception, match='table_vi'):
        writeup.render(broken)


def test_committed_report_is_the_rendering_of_the_committed_facts():
    """docs/reproduction.json renders (no missing key) to docs/reproduction.md."""
    data = json.loads((DOCS / 'reproduction.json').read_text())
    assert data.get('format') == rfacts.FORMAT, (
        'docs/reproduction.json predates the facts format: regenerate the full '
        'reproduction (pneumatic_reproduce)')
    md = writeup.render(data, writeup.beyond_paper_text(str(DOCS)))
    assert md == (DOCS / 'reproduction.md').read_text(), (
        'docs/reproduction.md is not the rendering of docs/reproduction.json: '
        'pneumatic_reproduce --render docs/reproduction.json')


# --------------------------------------------------------------------------
# retyped constants
#: Module-level numbers of these analysis modules are constants the report states.
CONSTANT_MODULES = ('paper', 'comparisons', 'ablations', 'sctune', 'metrics', 'jobs', 'plan',
                    'facts')
#: Scalings by which the prose states a value: as is, in %, in ms / mm, um, cm, bar.
SCALES = (1.0, 100.0, 1e3, 1e6, 1e2, 1e-5)
#: Numbers that are no constant wherever they appear: zero and one (counts, identities).
ALLOWED = {0.0, 1.0}
#: Contexts whose numbers are names, not values (removed before the scan), with why.
ALLOWED_CONTEXTS = (
    (r'\b(?:Figs?|Tables?|eqs?|Sec|App)\.?\s*\(?[0-9IVX]+(?:-[0-9IVX]+)?\)?', 'references'),
    (r'\bs\.\d+(?:-\d+)?', 'MODEL.md section numbers'),
    (r'\^\d', 'exponents (w^2, m/s^3)'),
    (r'\b[3579](?=(?:-| )modes?\b|: | vs | fewer)|(?<=vs )[3579]\b|(?<=than )[3579]\b',
     "mode counts (the laws' names)"),
    (r'\bstage \d', "the tuning's stages"),
    (r'\bcommit [0-9a-f]{7,}', 'commit hashes'),
    (r"\b2 w e'", "the surface's coefficient s = e'' + 2 w e' + w^2 e"),
)
NUMBER = re.compile(r'(?<![\w.])\d+(?:\.\d+)?(?:e-?\d+)?(?![\w.])')
CODE = re.compile(r'{{.*?}}|{%.*?%}', re.S)
COMMENT = re.compile(r'{#.*?#}', re.S)


def _numbers_in_source(path):
    """Return the numeric literals of a Python file (every one, module-level or not)."""
    tree = ast.parse(path.read_text())
    return {float(n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, (int, float))
            and not isinstance(n.value, bool)}


def defined_constants():
    """Return the values defined where the report takes them from, in the prose's units."""
    vals = set()
    for name in CONSTANT_MODULES:
        vals |= _numbers_in_source(PACKAGE / 'analysis' / f'{name}.py')
    for cls in GROUPS.values():
        for v in cls().to_dict().values():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                vals.add(float(v))
    for s in SCENARIOS.values():
        vals |= {float(s.amplitude), float(s.duration)}
        vals |= {float(v) for v in (s.reference or {}).values()
                 if isinstance(v, (int, float)) and not isinstance(v, bool)}
    vals.add(100 * rfacts.cmp.paper_switch_reduction())
    # the rules as factors: 'A >= 1.05 B' from MARGIN 0.05
    vals |= {1.0 + v for v in _numbers_in_source(PACKAGE / 'analysis' / 'comparisons.py')
             if 0.0 < v < 1.0}
    scaled = {round(v * k, 9) for v in vals for k in SCALES}
    return {v for v in scaled if math.isfinite(v)} - ALLOWED


def prose_and_code(text):
    """Return (the template's prose, its jinja code) as two strings; comments go."""
    text = COMMENT.sub(' ', text)
    code = ' '.join(CODE.findall(text))
    return CODE.sub(' ', text), code


def retyped(text, constants):
    """Return the numbers of template prose that are defined constants."""
    for pattern, _ in ALLOWED_CONTEXTS:
        text = re.sub(pattern, ' ', text)
    return sorted({m.group(0) for m in NUMBER.finditer(text)
                   if round(float(m.group(0)), 9) in constants})


def test_the_check_finds_a_retyped_constant():
    """The heuristic catches what it is for: a rule margin, a paper value, a default."""
    constants = defined_constants()
    assert retyped('A >= 1.05 B, 5 % margin', constants) == ['1.05', '5']
    assert retyped('paper 149 Hz; friction F_c 1.5 N; delay 1.3 ms', constants) == [
        '1.3', '1.5', '149']
    assert retyped('Fig. 10, Table IX, MODEL.md s.8-9, 7 modes, m/s^2', constants) == []


@pytest.mark.parametrize('path', TEMPLATES, ids=lambda p: p.name)
def test_templates_retype_no_constant(path):
    """No defined constant in the prose; only precisions and indexes (0-3) in the code."""
    prose, code = prose_and_code(path.read_text())
    assert retyped(prose, defined_constants()) == [], path.name
    code = re.sub(r"'[^']*'", "''", code)   # strings in the code are labels
    assert sorted({n for n in NUMBER.findall(code) if float(n) > 3}) == [], path.name
