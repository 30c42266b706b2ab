"""
Every scenario, reference and command-line value is checked before the run (issue 13).

A bad value gives exit status 2 and one stderr line naming the file, the key and the
problem, never a traceback, never a run; a valid file runs and gives finite metrics.
The issue's cases one by one, then a hypothesis property over generated scenario files,
--params files and CSV tables, valid and invalid (one fault each, whose key the line
must name).  pneumatic_experiment's main() runs in-process; the cwd is elsewhere, so
relative CSV paths must resolve against the scenario file.
"""

import contextlib
import io
import json
import math
import os
import tempfile

from hypothesis import event, given, HealthCheck, settings, strategies as st
from pneumatic_pwm_ctrl.cli import experiment
import pytest
import yaml

NAN, INF = float('nan'), float('inf')
SINE = {'kind': 'sine', 'amplitude': 0.01, 'frequency': 1.0}
FINITE_KEYS = ('rms_mm', 'rms_percent', 'tnss_hz', 'total_switches', 'overshoot_mm',
               'max_overshoot_mm', 'simulated_s')


def _main(argv, cwd):
    """Run main() in ``cwd``; return (rc, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = experiment.main(argv)
    finally:
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue()


def _write_yaml(path, scenario=None, groups=None):
    params = dict(groups or {})
    if scenario is not None:
        params['scenario'] = scenario
    with open(path, 'w') as fh:
        yaml.safe_dump({'/**': {'ros__parameters': params}}, fh)


def _write_rows(path, rows, header=True):
    with open(path, 'w') as fh:
        if header:
            fh.write('t,y\n')
        for r in rows:
            fh.write(','.join(c if isinstance(c, str) else repr(float(c)) for c in r) + '\n')


def _assert_refused(rc, out, err, *words):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and out == '', (rc, out, err)
    assert len(lines) == 1, err
    assert 'Traceback' not in err and lines[0].startswith('pneumatic_experiment: error: ')
    for w in words:
        assert w in lines[0], (w, lines[0])


GOOD_ROWS = [(0, 0), (0.05, 0.005), (0.1, 0.0)]
ISSUE_CASES = {
    # name: (scenario section, CSV rows or None, --params groups, words the line must name)
    'csv_non_monotonic': ({'reference': {'kind': 'file', 'path': 'r.csv'}},
                          [(0, 0), (0.2, 0.01), (0.1, 0.0)], None,
                          ('scenario.reference.path', 'r.csv', 'line 4', 'decrease')),
    'csv_three_equal_times': ({'reference': {'kind': 'file', 'path': 'r.csv'}},
                              [(0, 0), (0.1, 0), (0.1, 0.01), (0.1, 0.02), (1, 0)], None,
                              ('scenario.reference.path', 'r.csv', 'line 5', 'three rows')),
    'csv_missing_cell': ({'reference': {'kind': 'file', 'path': 'r.csv'}},
                         [(0, 0), ('0.1',), (0.2, 0.01)], None,
                         ('scenario.reference.path', 'line 3', '1 cell')),
    'csv_empty_cell': ({'reference': {'kind': 'file', 'path': 'r.csv'}},
                       [(0, 0), ('', '0.01'), (0.2, 0.01)], None,
                       ('scenario.reference.path', 'line 3')),
    'csv_missing_column': ({'reference': {'kind': 'file', 'path': 'r.csv'}},
                           [('0',), ('1',)], None, ('scenario.reference.path', '1 cell')),
    'csv_empty': ({'reference': {'kind': 'file', 'path': 'r.csv'}}, [], None,
                  ('scenario.reference.path', 'r.csv', 'no data rows')),
    'csv_missing_file': ({'reference': {'kind': 'file', 'path': 'nothere.csv'}}, None, None,
                         ('scenario.reference.path', 'nothere.csv', 'no such file')),
    'csv_nan': ({'reference': {'kind': 'file', 'path': 'r.csv'}},
                [(0, 0), (0.1, 'nan'), (0.2, 0)], None,
                ('scenario.reference.path', 'line 3', 'not finite')),
    'unknown_kind': ({'reference': {'kind': 'chirp', 'amplitude': 0.01}}, None, None,
                     ('scenario.reference.kind', 'chirp')),
    'string_frequency': ({'reference': dict(SINE, frequency='fast')}, None, None,
                         ('scenario.reference.frequency', 'fast')),
    'hold_0': ({'reference': {'kind': 'steps', 'levels': [0.01, -0.01], 'hold': 0}}, None,
               None, ('scenario.reference.hold',)),
    'missing_levels': ({'reference': {'kind': 'steps', 'hold': 1.0}}, None, None,
                       ('scenario.reference.levels', 'missing')),
    'duration_inf': ({'reference': SINE, 'duration': INF}, None, None,
                     ('scenario.duration', 'not finite')),
    'amplitude_big': ({'reference': SINE, 'amplitude': 'big'}, None, None,
                      ('scenario.amplitude', 'big')),
    'sample_period_vs_filters': ({'reference': SINE}, None, {'sampling': {'period': 0.02}},
                                 ('params.yaml', 'estimator.velocity_cutoff', 'Nyquist')),
    'nan_sine_amplitude': ({'reference': dict(SINE, amplitude=NAN)}, None, None,
                           ('scenario.reference.amplitude', 'not finite')),
    'nan_disturbance': ({'reference': SINE,
                         'disturbance': {'kind': 'step', 'time': 0.01, 'force': NAN}}, None,
                        None, ('scenario.disturbance.force', 'not finite')),
}


@pytest.mark.parametrize('case', sorted(ISSUE_CASES))
def test_issue_cases_are_refused_before_the_run(tmp_path, case):
    """The issue's list: exit 2, one line naming file, key and problem."""
    scen, rows, groups, words = ISSUE_CASES[case]
    d = tmp_path / 'cfg'
    d.mkdir()
    if rows is not None:
        _write_rows(d / 'r.csv', rows, header=bool(rows))
    _write_yaml(d / 'sc.yaml', dict(scen, duration=scen.get('duration', 0.1)))
    argv = ['--scenario', str(d / 'sc.yaml'), '--json', '--quiet']
    if groups:
        _write_yaml(d / 'params.yaml', groups=groups)
        argv += ['--params', str(d / 'params.yaml')]
    rc, out, err = _main(argv, tmp_path)
    file_named = 'params.yaml' if groups else 'sc.yaml'
    _assert_refused(rc, out, err, file_named, *words)


@pytest.mark.parametrize('argv,word', [
    (['--seed', '-1'], '--seed'), (['--duration', 'nan'], '--duration'),
    (['--duration', 'inf'], '--duration'), (['--duration', '0.001'], 'two samples'),
    (['--bag', '/nonexistent_dir/b'], '--bag')])
def test_bad_command_line_values_are_refused(tmp_path, argv, word):
    """Command-line values: the same one line and exit 2."""
    rc, out, err = _main(['--scenario', 'E1', '--json', '--quiet'] + argv, tmp_path)
    _assert_refused(rc, out, err, word)


# ---------------------------------------------------------------------------------
# the property: generated files, valid or with one fault whose key must be named
level = st.floats(-0.03, 0.03)
# the splines by name may ring on random rows (refused: test_references.py), so a
# valid file reference names one of the interpolations that never do
file_reference = st.fixed_dictionaries(
    {'kind': st.just('file'), 'path': st.just('ref.csv')},
    optional={'interpolation': st.sampled_from(['auto', 'pchip', 'linear'])})
good_reference = st.one_of(
    st.fixed_dictionaries({'kind': st.just('steps'),
                           'levels': st.lists(level, min_size=1, max_size=4),
                           'hold': st.floats(0.005, 0.1)}),
    st.fixed_dictionaries({'kind': st.just('sine'), 'amplitude': st.floats(0.0, 0.03),
                           'frequency': st.floats(0.1, 5.0)},
                          optional={'offset': st.floats(-0.01, 0.01)}),
    st.fixed_dictionaries({'kind': st.just('sawtooth'), 'low': level, 'high': level,
                           'period': st.floats(0.01, 1.0)}),
    file_reference)


@st.composite
def table_rows(draw):
    """Draw valid rows: increasing times, some repeated once (a jump), values in the stroke."""
    n = draw(st.integers(2, 30))
    gaps = draw(st.lists(st.floats(0.001, 0.05), min_size=n - 1, max_size=n - 1))
    jumps = draw(st.lists(st.booleans(), min_size=n - 1, max_size=n - 1))
    t, rows = 0.0, [(0.0, draw(level))]
    for gap, jump in zip(gaps, jumps):
        t += gap
        rows.append((t, draw(level)))
        if jump:
            rows.append((t, draw(level)))
    return rows


# fault name -> (where: scenario|reference|disturbance|params|csv, key named, mutation)
FAULTS = {
    'duration': ('scenario', 'scenario.duration',
                 st.sampled_from([INF, -INF, NAN, 0.0, -1.0, 'long', True, 0.001])),
    'amplitude': ('scenario', 'scenario.amplitude',
                  st.sampled_from(['big', 0.0, -0.01, NAN, INF, [0.01]])),
    'kind': ('scenario', 'scenario.kind', st.sampled_from(['pos', 3, None, ['position']])),
    'name': ('scenario', 'scenario.name', st.sampled_from([5, '', ['a']])),
    'base': ('scenario', 'scenario.base', st.sampled_from(['E8', 7, ['E1'], {'a': 1}])),
    'unknown_scenario_key': ('scenario', 'unknown scenario key', st.just(1.0)),
    'reference': ('scenario', 'scenario.reference',
                  st.sampled_from([5, 'sine', [1, 2], None])),
    'ref_kind': ('reference', 'scenario.reference.kind',
                 st.sampled_from(['chirp', 5, None, '', ['sine'], {'k': 1}])),
    'frequency': ('sine', 'scenario.reference.frequency',
                  st.sampled_from(['fast', NAN, 0.0, -1.0, INF, 1e3, False])),
    'sine_amplitude': ('sine', 'scenario.reference.amplitude',
                       st.sampled_from([NAN, 'x', 2.0, -0.1])),
    'hold': ('steps', 'scenario.reference.hold', st.sampled_from([0, -1.0, 'x', NAN])),
    'levels': ('steps', 'scenario.reference.levels',
               st.sampled_from([[], 'a', ['a'], [NAN], [0.0, 5.0], None])),
    'period': ('sawtooth', 'scenario.reference.period', st.sampled_from([0.0, NAN, 'p'])),
    'interpolation': ('file', 'scenario.reference.interpolation',
                      st.sampled_from(['akima', 5, ['linear']])),
    'ref_unknown_key': ('reference', 'scenario.reference.bogus', st.just(1.0)),
    'disturbance': ('disturbance', 'scenario.disturbance',
                    st.sampled_from([{'kind': 'ramp'}, 5, {'kind': 'step', 'time': 0.0},
                                     {'kind': 'step', 'time': 0.0, 'force': NAN},
                                     {'kind': 'step', 'time': 'x', 'force': 1.0},
                                     {'kind': 'step', 'time': INF, 'force': 1.0},
                                     {'kind': 'step', 'time': 0.0, 'force': 1.0, 'f': 1}])),
    'sample_period': ('params', 'estimator.velocity_cutoff',
                      st.sampled_from([0.01, 0.02, 0.05, 0.1])),
    'rig_mass': ('params', 'rig.mass', st.sampled_from([-1.0, NAN, 'heavy'])),
    'csv_decreasing': ('csv', 'must not decrease', st.just(None)),
    'csv_triple': ('csv', 'three rows', st.just(None)),
    'csv_cell': ('csv', 'cell', st.sampled_from([('0.5',), ('0.5', '0.1', '0.2')])),
    'csv_text': ('csv', 'not two numbers', st.sampled_from([('x', '0.1'), ('0.5', 'y')])),
    'csv_nan': ('csv', 'not finite', st.sampled_from(['nan', 'inf', '-inf'])),
    'csv_empty': ('csv', 'no data rows', st.just(None)),
    'csv_missing': ('csv', 'no such file', st.just(None)),
}
KIND_OF_FAULT = {'sine': 'sine', 'steps': 'steps', 'sawtooth': 'sawtooth', 'file': 'file'}


def _apply_fault(fault, value, scen, rows, params):
    """Mutate the files' contents in place; return (scen, rows, params, csv written)."""
    where, _, _ = FAULTS[fault]
    write_csv = True
    if where == 'scenario':
        key = 'extra' if fault == 'unknown_scenario_key' else fault
        scen[key] = value
    elif where == 'reference':
        key = 'kind' if fault == 'ref_kind' else 'bogus'
        scen['reference'][key] = value
    elif where in KIND_OF_FAULT:
        key = {'sine_amplitude': 'amplitude'}.get(fault, fault)
        scen['reference'][key] = value
    elif where == 'disturbance':
        scen['disturbance'] = value
    elif where == 'params':
        params.setdefault('sampling' if fault == 'sample_period' else 'rig', {})[
            'period' if fault == 'sample_period' else 'mass'] = value
    elif fault == 'csv_decreasing':
        rows.append((rows[-1][0] - 0.01, 0.0))
    elif fault == 'csv_triple':
        rows += [(rows[-1][0], 0.0), (rows[-1][0], 0.01)]
    elif fault in ('csv_cell', 'csv_text'):
        rows.insert(1, value)
    elif fault == 'csv_nan':
        rows.insert(1, (rows[0][0], value))
    elif fault == 'csv_empty':
        rows.clear()
    elif fault == 'csv_missing':
        write_csv = False
    return write_csv


def _reference_for(fault, draw):
    """Return a valid reference of the kind the fault needs (any kind otherwise)."""
    where = FAULTS[fault][0] if fault else None
    if where == 'sine':
        return dict(SINE)
    if where == 'steps':
        return {'kind': 'steps', 'levels': [0.01, -0.01], 'hold': 0.05}
    if where == 'sawtooth':
        return {'kind': 'sawtooth', 'low': -0.01, 'high': 0.01, 'period': 0.05}
    if where in ('file', 'csv'):
        return {'kind': 'file', 'path': 'ref.csv'}
    return draw(st.one_of(file_reference, good_reference))


@st.composite
def scenario_case(draw, fault):
    """Return (scenario section, CSV rows, params groups, fault, its value, controller)."""
    scen = {'duration': draw(st.floats(0.01, 0.08)),
            'amplitude': draw(st.floats(0.005, 0.05)),
            'reference': _reference_for(fault, draw)}
    if draw(st.booleans()):
        scen['disturbance'] = {'kind': 'step', 'time': draw(st.floats(0.0, 0.1)),
                               'force': draw(st.floats(-5.0, 5.0))}
    if draw(st.booleans()):
        scen['base'] = draw(st.sampled_from(['E1', 'E5']))
    rows = draw(table_rows())
    params = {'mbc': {'omega': draw(st.floats(30.0, 80.0))}} if draw(st.booleans()) else {}
    value = draw(FAULTS[fault][2]) if fault else None
    return scen, rows, params, fault, value, draw(st.sampled_from(['MBC3', 'MBC7', 'SC3']))


def _run_case(scen, rows, params, fault, value, controller, header):
    """Write the files of one case in a fresh directory; run main() from elsewhere."""
    with tempfile.TemporaryDirectory() as tmp:
        cfg = os.path.join(tmp, 'cfg')
        os.mkdir(cfg)
        write_csv = _apply_fault(fault, value, scen, rows, params) if fault else True
        if write_csv:
            _write_rows(os.path.join(cfg, 'ref.csv'), rows, header=header and bool(rows))
        sc_path = os.path.join(cfg, 'scen.yaml')
        _write_yaml(sc_path, scen)
        argv = ['--scenario', sc_path, '--controller', controller, '--json', '--quiet']
        if params:
            _write_yaml(os.path.join(cfg, 'over.yaml'), groups=params)
            argv += ['--params', os.path.join(cfg, 'over.yaml')]
        return _main(argv, tmp)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), header=st.booleans())
def test_generated_valid_scenarios_run_with_finite_metrics(data, header):
    """A valid scenario file (any kind, CSV tables with jumps, overrides) runs: exit 0."""
    case = data.draw(scenario_case(None))
    event(case[0]['reference']['kind'])
    rc, out, err = _run_case(*case, header)
    assert rc == 0, err
    res = json.loads(out)
    for k in FINITE_KEYS:
        assert isinstance(res[k], (int, float)) and math.isfinite(res[k]), (k, res)


@pytest.mark.parametrize('fault', sorted(FAULTS))
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), header=st.booleans())
def test_generated_faults_are_refused_in_one_line(fault, data, header):
    """One fault in a generated file: exit 2, one line naming the file and the key."""
    case = data.draw(scenario_case(fault))
    event(repr(case[4]))
    rc, out, err = _run_case(*case, header)
    where, key, _ = FAULTS[fault]
    file_named = 'over.yaml' if where == 'params' else 'scen.yaml'
    words = [file_named, key] + (['ref.csv', 'scenario.reference.path'] if where == 'csv'
                                 else [])
    _assert_refused(rc, out, err, *words)
