"""
File references (issue 13): y_d', y_d'', y_d''' from the table, steps as repeated times.

Closed forms: a quintic spline reproduces a polynomial of degree <= 5 and its
derivatives exactly (a cubic one and pchip of degree <= 3 and <= 1), linear
interpolation gives the slope; properties: every interpolation passes through every
row, pchip never leaves the range of two neighbouring rows whatever the table,
the default (auto) is the quintic within the bound and pchip otherwise
(issue 21), a spline either stays within OVERSHOOT_BOUND of the rows' range or is
refused naming the rows, a jump's two sides are separate segments; and issue 13's
acceptance test: a sine sampled at 100 Hz or coarser from a CSV and ``kind: sine``
give MBC7 RMS errors within 5 % of each other from 0.1 to 3 Hz (offline, same plant
noise seed).  Issue 21's staircase with 0.5 ms ramps runs 20 s without one soft-limit
trip under the default; a reference beyond the stroke is refused.
"""

import copy
import math

from hypothesis import given, settings, strategies as st
import numpy as np
from pneumatic_pwm_ctrl.core.experiments.references import (check_reference_spec, make_reference,
                                                            OVERSHOOT_BOUND, ReferenceSpecError,
                                                            Sine, Table)
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario, SCENARIOS
from pneumatic_pwm_ctrl.core.loop import experiment
from pneumatic_pwm_ctrl.core.params import ParameterError
import pytest


def _poly(coef, t):
    """Return (p, p', p'', p''') of sum coef[j] t^j at t."""
    out = []
    c = list(coef)
    for _ in range(4):
        out.append(sum(cj * t ** j for j, cj in enumerate(c)))
        c = [j * cj for j, cj in enumerate(c)][1:] or [0.0]
    return out


@pytest.mark.parametrize('method,order', [('quintic', 5), ('cubic', 3), ('linear', 1),
                                          ('pchip', 1)])
def test_spline_reproduces_polynomials_of_its_degree(method, order):
    """Rows of a polynomial of degree <= k: the degree-k spline and its derivatives are it."""
    coef = [0.01, -0.02, 0.03, -0.015, 0.004, -0.0005][:order + 1]
    t = np.linspace(0.0, 3.0, 31) + np.r_[0.0, np.sin(np.arange(1, 30)) * 0.02, 0.0]
    tab = Table(t, [_poly(coef, x)[0] for x in t], method)
    for x in np.linspace(0.01, 2.99, 97):
        want = _poly(coef, x)
        got = tab.sample(x)
        for k in range(4):
            assert got[k] == pytest.approx(want[k], abs=1e-9 * (1 + abs(want[k]))), (x, k)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.001, 1.0), min_size=2, max_size=40),
       st.lists(st.floats(-0.04, 0.04), min_size=41, max_size=41),
       st.sampled_from(['pchip', 'linear']))
def test_interpolation_passes_through_every_row(gaps, ys, method):
    """Whatever the rows, the reference equals y at each row's time (inside the table)."""
    t = np.concatenate([[0.0], np.cumsum(gaps)])
    y = np.asarray(ys[:len(t)])
    tab = Table(t, y, method)
    for ti, yi in zip(t[:-1], y[:-1]):
        assert tab.sample(ti)[0] == pytest.approx(yi, abs=1e-9)
    assert tab.sample(t[-1]) == (y[-1], 0.0, 0.0, 0.0)
    assert tab.sample(t[0] - 1.0) == (y[0], 0.0, 0.0, 0.0)


def _table_rows(draw_gaps, draw_ys):
    t = np.concatenate([[0.0], np.cumsum(draw_gaps)])
    return t, np.asarray(draw_ys[:len(t)])


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(1e-4, 2.0), min_size=1, max_size=60),
       st.lists(st.floats(-0.05, 0.05), min_size=61, max_size=61))
def test_pchip_never_leaves_the_range_of_neighbouring_rows(gaps, ys):
    """Issue 21: between rows i and i+1, pchip stays within [min, max] of their values."""
    t, y = _table_rows(gaps, ys)
    tab = Table(t, y, 'pchip')
    for i in range(len(t) - 1):
        lo, hi = min(y[i], y[i + 1]), max(y[i], y[i + 1])
        for x in np.linspace(t[i], t[i + 1], 9)[1:-1]:
            v = tab.sample(x)[0]
            assert lo - 1e-12 <= v <= hi + 1e-12, (i, x, v, lo, hi)
    lo, hi = tab.extent()
    assert lo == pytest.approx(y.min(), abs=1e-12) and hi == pytest.approx(y.max(), abs=1e-12)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(1e-4, 2.0), min_size=1, max_size=40),
       st.lists(st.floats(-0.05, 0.05), min_size=41, max_size=41),
       st.sampled_from(['quintic', 'cubic']))
def test_a_spline_stays_near_the_rows_or_is_refused(gaps, ys, method):
    """Random tables: a spline is accepted only within OVERSHOOT_BOUND of the rows' range."""
    t, y = _table_rows(gaps, ys)
    fraction, floor = OVERSHOOT_BOUND
    bound = max(fraction * (y.max() - y.min()), floor)
    try:
        tab = Table(t, y, method)
    except ValueError as exc:
        assert 'outside the rows' in str(exc) and 'interpolation: auto' in str(exc)
        return
    grid = np.linspace(t[0], t[-1], 4001)
    v = np.array([tab.sample(x)[0] for x in grid])
    assert v.max() <= y.max() + bound * 1.001 and v.min() >= y.min() - bound * 1.001


STAIRCASE_LEVELS = (0.035, -0.02, 0.01, -0.035, 0.025, 0.0, -0.01, 0.03)


def _staircase_csv(path, duration=20.0, hold=1.0, ramp=5e-4):
    """Issue 21's table: levels within +-35 mm changing through 0.5 ms ramps."""
    t, y = [0.0], [0.0]
    k = 0
    while t[-1] + hold + ramp < duration:
        level = STAIRCASE_LEVELS[k % len(STAIRCASE_LEVELS)]
        t += [t[-1] + ramp, t[-1] + ramp + hold]
        y += [level, level]
        k += 1
    _write_csv(path, t, y)
    return t, y


def test_issue_staircase_rings_under_a_spline_and_is_refused_naming_the_rows(tmp_path):
    """The quintic (the former default) and the cubic ring: refused in one line, rows and fix."""
    path = tmp_path / 'staircase.csv'
    _staircase_csv(path)
    for method in ('quintic', 'cubic'):
        with pytest.raises(ReferenceSpecError) as info:
            make_reference({'kind': 'file', 'path': str(path), 'interpolation': method})
        msg = str(info.value)
        assert msg.startswith('path: ') and '\n' not in msg
        assert f'{path} line' in msg and 'interpolation: auto' in msg, msg


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(1e-4, 2.0), min_size=1, max_size=40),
       st.lists(st.floats(-0.05, 0.05), min_size=41, max_size=41))
def test_auto_is_the_quintic_within_the_bound_else_pchip(gaps, ys):
    """The default: the quintic where it keeps within the bound, else pchip (and why)."""
    t, y = _table_rows(gaps, ys)
    tab = Table(t, y)
    assert tab.requested == 'auto'
    try:
        quintic = Table(t, y, 'quintic')
    except ValueError as exc:
        assert tab.interpolation == 'pchip' and tab.fallback == str(exc).split('; use')[0]
        assert 'pchip, the quintic would ring' in tab.note()
        assert tab.extent() == Table(t, y, 'pchip').extent()
        return
    assert tab.interpolation == 'quintic' and tab.fallback is None
    for x in np.linspace(t[0], t[-1], 37):
        assert tab.sample(x) == quintic.sample(x)


def test_issue_staircase_runs_without_a_soft_limit_trip(tmp_path):
    """Default interpolation: within the rows' range, 20 s of MBC7 without one trip."""
    path = tmp_path / 'staircase.csv'
    t, y = _staircase_csv(path)
    ref = make_reference({'kind': 'file', 'path': str(path)})
    assert ref.interpolation == 'pchip' and 'line' in ref.fallback
    assert ref.extent() == pytest.approx((min(y), max(y)), abs=1e-12)
    sc = copy.deepcopy(SCENARIOS['E1'])
    sc.reference, sc.duration, sc.amplitude = {'kind': 'file', 'path': str(path)}, 20.0, 0.04
    result = experiment.run(sc.validate(), 'MBC7', 0)
    assert result.metrics['safe_state_trips'] == 0, result.metrics
    assert np.isfinite(result.metrics['rms_mm'])


def test_a_reference_beyond_the_stroke_is_refused(tmp_path):
    """y_d that reaches past +-stroke/2: one ParameterError before any run."""
    f = tmp_path / 'far.yaml'
    f.write_text('/**:\n  ros__parameters:\n    scenario:\n      amplitude: 0.04\n'
                 '      reference: {kind: sine, amplitude: 0.051, frequency: 1.0}\n')
    with pytest.raises(ParameterError, match=r'stroke \+-rig.stroke/2 = \+-0.05 m'):
        load_scenario(str(f))
    f.write_text(f.read_text().replace('0.051', '0.048'))   # past the soft limit: allowed
    assert load_scenario(str(f)).reference['amplitude'] == 0.048


def test_repeated_times_are_steps_with_zero_derivatives():
    """Two rows at one time: a jump; flat sides give derivatives 0 on both sides."""
    tab = Table([0, 1, 1, 2, 2, 3], [0, 0, 0.02, 0.02, -0.02, -0.02])
    assert tab.sample(0.999999) == pytest.approx((0, 0, 0, 0), abs=1e-12)
    assert tab.sample(1.0) == pytest.approx((0.02, 0, 0, 0), abs=1e-12)
    assert tab.sample(1.5) == pytest.approx((0.02, 0, 0, 0), abs=1e-12)
    assert tab.sample(2.0) == pytest.approx((-0.02, 0, 0, 0), abs=1e-12)
    assert tab.sample(10.0) == (-0.02, 0.0, 0.0, 0.0)


def test_each_side_of_a_jump_is_its_own_segment():
    """A sawtooth written with a repeated time: each ramp keeps its slope up to the jump."""
    t = [0.0, 0.5, 1.0, 1.0, 1.5, 2.0]
    y = [0.0, 0.01, 0.02, 0.0, 0.01, 0.02]
    tab = Table(t, y)
    for x in (0.1, 0.9, 1.0, 1.7):
        v = tab.sample(x)
        assert v[0] == pytest.approx(0.02 * (x % 1.0), abs=1e-12)
        assert v[1:] == pytest.approx((0.02, 0.0, 0.0), abs=1e-9)


@pytest.mark.parametrize('t,word', [
    ([0, 1, 1, 1, 2], 'three rows'), ([0, 2, 1], 'must not decrease'),
    ([0, 0], 'two different times'), ([], 'no rows'), ([0, float('nan')], 'not finite')])
def test_bad_times_are_refused(t, word):
    """Decreasing, triple, single-time, empty or non-finite times: ValueError naming it."""
    with pytest.raises(ValueError, match=word):
        Table(t, [0.0] * len(t))


def test_sine_table_derivatives_match_the_sine_closely():
    """100 Hz rows of a 3 Hz sine, quintic: y_d''' within 0.1 % of w^3 A."""
    a, f = 0.015, 3.0
    t = np.arange(0.0, 5.0, 0.01)
    tab, sine = Table(t, a * np.sin(2 * np.pi * f * t), 'quintic'), Sine(a, f)
    scale = [a * (2 * np.pi * f) ** k for k in range(4)]
    for x in np.linspace(0.2, 4.8, 301):
        for k, (u, v) in enumerate(zip(tab.sample(x), sine.sample(x))):
            assert abs(u - v) <= 1e-3 * scale[k], (x, k)


def _write_csv(path, t, y, header=True):
    with open(path, 'w') as fh:
        if header:
            fh.write('t,y\n')
        for a, b in zip(t, y):
            fh.write(f'{float(a)!r},{float(b)!r}\n')


def test_relative_csv_path_resolves_against_the_yaml_file(tmp_path, monkeypatch):
    """scenario.reference.path 'ref.csv' means the file next to the scenario YAML."""
    d = tmp_path / 'cfg'
    d.mkdir()
    _write_csv(d / 'ref.csv', [0, 1, 1, 2], [0, 0, 0.01, 0.01])
    (d / 'sc.yaml').write_text('/**:\n  ros__parameters:\n    scenario:\n'
                               '      reference: {kind: file, path: ref.csv}\n')
    other = tmp_path / 'elsewhere'
    other.mkdir()
    monkeypatch.chdir(other)
    sc = load_scenario(str(d / 'sc.yaml'))
    assert sc.reference['path'] == str(d / 'ref.csv')
    assert sc.amplitude == pytest.approx(0.01)       # derived: the one step
    assert make_reference(sc.reference).sample(1.5)[0] == pytest.approx(0.01)
    _write_csv(other / 'ref.csv', [0, 1], [0, 0])    # a same-named file in the cwd
    assert load_scenario(str(d / 'sc.yaml')).reference['path'] == str(d / 'ref.csv')


def test_spec_check_names_the_key():
    """check_reference_spec: the message starts with the offending key."""
    cases = [({'kind': 'sine', 'amplitude': 0.01, 'frequency': 'x'}, 'frequency'),
             ({'kind': 'steps', 'levels': [0.0, float('nan')], 'hold': 1}, 'levels[1]'),
             ({'kind': 'file', 'path': 'a.csv', 'interpolation': 'akima'}, 'interpolation'),
             ({'kind': 'sawtooth', 'low': 0, 'high': 0.01}, 'period')]
    for spec, key in cases:
        with pytest.raises(ReferenceSpecError) as info:
            check_reference_spec(spec)
        assert info.value.key == key and str(info.value).startswith(key + ':')


def test_csv_header_comments_and_trailing_cells(tmp_path):
    """One header line, '#' comments, blank lines and trailing empty cells are accepted."""
    p = tmp_path / 'r.csv'
    p.write_text('# my reference\ntime_s,y_m\n\n0,0,\n1,0.01\n# end\n2,0.02\n')
    ref = make_reference({'kind': 'file', 'path': str(p), 'interpolation': 'linear'})
    assert ref.sample(1.5) == pytest.approx((0.015, 0.01, 0.0, 0.0))
    p.write_text('t,y\n0,0\nt,y\n1,0\n')
    with pytest.raises(ValueError, match='line 3'):
        make_reference({'kind': 'file', 'path': str(p)})


def _rms(reference, duration, amplitude):
    sc = copy.deepcopy(SCENARIOS['E5'])
    sc.reference, sc.duration, sc.amplitude = reference, duration, amplitude
    return experiment.run(sc.validate(), 'MBC7', 0).metrics['rms_mm']


@pytest.mark.parametrize('freq,duration', [(0.1, 5.0), (1.0, 3.0), (3.0, 3.0)])
def test_csv_sine_and_kind_sine_give_the_same_rms(tmp_path, freq, duration):
    """Issue 13: a CSV sine at 100 Hz (and 50 Hz) and kind: sine, RMS within 5 % (MBC7)."""
    a = 0.015
    base = _rms({'kind': 'sine', 'amplitude': a, 'frequency': freq}, duration, a)
    assert 0.3 < base < 3.0
    for rate in (100.0, 50.0):
        t = np.arange(0.0, duration + 0.5, 1.0 / rate)
        path = tmp_path / f'sine_{rate:g}.csv'
        _write_csv(path, t, a * np.sin(2 * math.pi * freq * t))
        got = _rms({'kind': 'file', 'path': str(path)}, duration, a)
        assert abs(got / base - 1.0) <= 0.05, (rate, got, base)


def test_missing_amplitude_of_a_constant_reference_is_refused(tmp_path):
    """A flat reference gives no amplitude for the RMS %: one error naming the key."""
    f = tmp_path / 'flat.yaml'
    f.write_text('/**:\n  ros__parameters:\n    scenario:\n'
                 '      reference: {kind: steps, levels: [0.01], hold: 1.0}\n')
    with pytest.raises(ParameterError, match='scenario.amplitude'):
        load_scenario(str(f))
