"""
The comparison rules accept the paper's own numbers and reject their opposites.

A rule that marked the paper's Tables VI-X as "does not hold" would be judging the
simulation by a stricter standard than the paper meets; these tests pin that down.
"""

from pneumatic_pwm_ctrl.analysis import comparisons as cmp
from pneumatic_pwm_ctrl.analysis import paper
from pneumatic_pwm_ctrl.analysis.plan import E4_MASSES, E5_FREQS, E6_FREQS, E6_LOADS
import pytest

COMPS = {c.id: c for c in cmp.build(E4_MASSES, E5_FREQS, E6_FREQS, (0.0,) + E6_LOADS)}


def paper_getter(swap=False):
    """Return get(exp, ctrl, metric, param) serving the paper's numbers."""
    def get(exp, ctrl, metric, param=None):
        if swap:   # exchange the 3- and 7-mode / SC and MBC values to reverse every claim
            ctrl = {'SC3': 'MBC7', 'SC7': 'MBC3', 'MBC3': 'SC7', 'MBC7': 'SC3'}[ctrl]
        if exp == 'E1':
            return paper.TABLE_VI[ctrl][metric]
        if exp == 'E2':
            return {**paper.TABLE_VII[ctrl], **paper.TABLE_VIII[ctrl]}[metric]
        if exp == 'E3':
            return paper.TABLE_IX[ctrl][metric]
        if exp == 'E4':
            return paper.TABLE_X[ctrl][param]
        if exp == 'E5':   # Fig. 10 in words: grows with f, 7 modes lower
            base = 0.5 + param
            return base * (0.8 if ctrl == 'MBC7' else 1.0) * (10 if metric == 'tnss_hz' else 1)
        if exp == 'E6':
            load, fr = param
            return (0.5 + fr) * (1 + 0.05 * load) * (10 if metric == 'tnss_hz' else 1)
        if exp == 'E7':
            return {'total_switches': paper.E7_SWITCHES[ctrl],
                    'position_rms_mm': 1.0 if ctrl == 'MBC3' else 0.89}[metric]
        raise KeyError(exp)
    return get


@pytest.mark.parametrize('cid', sorted(COMPS))
def test_paper_numbers_pass_every_rule(cid):
    """The paper's tables (and Figs. 10-15 in words) satisfy C1-C16."""
    ok, text = COMPS[cid].evaluate(paper_getter())
    assert ok, f'{cid}: {text}'
    assert text


@pytest.mark.parametrize('cid', ['C1', 'C2', 'C3', 'C6', 'C7', 'C9'])
def test_reversed_orderings_fail(cid):
    """Swapping SC and MBC, 3 and 7 modes reverses the switching orderings."""
    ok, _ = COMPS[cid].evaluate(paper_getter(swap=True))
    assert not ok


def test_margin_rule():
    """Within the 5 % margin is not 'greater'."""
    c = COMPS['C3']
    ok, _ = c.evaluate(lambda e, k, m, p=None: {'MBC3': 10.4, 'MBC7': 10.0}[k])
    assert not ok
    ok, _ = c.evaluate(lambda e, k, m, p=None: {'MBC3': 10.5, 'MBC7': 10.0}[k])
    assert ok


def test_spread_rule():
    """Read 'within a few %' as a 7 % spread over the four."""
    vals = {'SC3': 10.0, 'SC7': 10.3, 'MBC3': 10.6, 'MBC7': 10.2}
    assert COMPS['C4'].evaluate(lambda e, k, m, p=None: vals[k])[0]
    vals['MBC3'] = 11.0
    assert not COMPS['C4'].evaluate(lambda e, k, m, p=None: vals[k])[0]
