"""
The rates and rate limits README.md, docs/GRAPH.md and docs/INTERFACES.md state are the code's.

Each quantity comes from the constant or table that sets it: the rejection log
period (nodes/common.py REJECT_LOG_PERIOD), the /diagnostics rate (DIAG_PERIOD and
spec.DIAG_TOPIC), the sample rate (core.params SamplingParams.period and
spec.SAMPLE), the recorder's MAX_LEAD, the scripts' respawn delay and limit
(pneumatic_pwm_ctrl/launcher/supervise.py).  Every statement of a quantity found in the docs must
equal it, and each document must state the quantities it is expected to state
(so rewording one away from the patterns fails here instead of going unchecked).
"""

from pathlib import Path
import re

from pneumatic_pwm_ctrl.core.loop import graph as spec
from pneumatic_pwm_ctrl.core.params import SamplingParams
from pneumatic_pwm_ctrl.nodes import bag_recorder, common
import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = ('README.md', 'docs/GRAPH.md', 'docs/INTERFACES.md')
NUM = r'(\d+(?:\.\d+)?)'


def _text(doc):
    """Return a document with its whitespace (line breaks) collapsed to single spaces."""
    return ' '.join((REPO / doc).read_text(encoding='utf-8').split())


def _respawn():
    from pneumatic_pwm_ctrl.launcher import supervise
    return supervise.RESPAWN_DELAY, supervise.RESPAWN_MAX


#: quantity -> (value, [regexes, one number group each], documents that must state it)
QUANTITIES = {
    'rejection log period (s)': (
        common.REJECT_LOG_PERIOD,
        [r'reject[^.]*? at most every ' + NUM + r' s\b'],
        DOCS),
    'diagnostics rate (Hz)': (
        1.0 / common.DIAG_PERIOD,
        [r'publishes `/diagnostics` at ' + NUM + ' Hz', r'published at ' + NUM + ' Hz',
         r'\| `/diagnostics` \| `diagnostic_msgs/msg/DiagnosticArray` \| pub \| ' + NUM
         + r' Hz \|'],
        ('docs/GRAPH.md', 'docs/INTERFACES.md')),
    'sample rate (Hz)': (
        1.0 / SamplingParams().period,
        [r'every sample \(' + NUM + r' Hz\)', r'wall clock at ' + NUM + ' Hz',
         r'single loop at ' + NUM + ' Hz', r'Sec\. V-A: ' + NUM + ' Hz'],
        ('README.md', 'docs/GRAPH.md')),
    'recorder MAX_LEAD (s)': (
        bag_recorder.MAX_LEAD,
        [r'`MAX_LEAD` = ' + NUM + ' s'],
        ('docs/INTERFACES.md',)),
    'respawn delay (s)': (
        _respawn()[0],
        [r'started again with the same command line after ' + NUM + ' s'],
        ('README.md',)),
    'respawn limit': (
        _respawn()[1],
        [r'after [\d.]+ s, at most ' + NUM + ' times'],
        ('README.md',)),
}

#: Wordings of a rate limit that state none of the numbers above: never allowed.
VAGUE = [r'at most once a (?:second|minute)', r'at most once per (?:second|minute)']


def statements(regexes, text):
    """Return the numbers the regexes find in text."""
    return [float(m.group(1)) for rx in regexes for m in re.finditer(rx, text)]


@pytest.mark.parametrize('quantity', sorted(QUANTITIES))
def test_docs_state_the_code_value(quantity):
    value, regexes, required = QUANTITIES[quantity]
    for doc in DOCS:
        found = statements(regexes, _text(doc))
        if doc in required:
            assert found, f'{doc} does not state the {quantity} ({value:g})'
        wrong = [x for x in found if abs(x - value) > 1e-9 * max(1.0, value)]
        assert not wrong, f'{doc} states the {quantity} as {wrong}, the code has {value:g}'


@pytest.mark.parametrize('doc', DOCS)
def test_no_vague_rate_limit(doc):
    text = _text(doc)
    found = [m.group(0) for rx in VAGUE for m in re.finditer(rx, text)]
    assert not found, f'{doc} says {found}: state the period'


def test_the_tables_the_docs_are_generated_from():
    """The rate strings of nodes/spec.py (GRAPH.md's topic tables) follow the constants."""
    assert spec.DIAG_TOPIC.rate == f'{1.0 / common.DIAG_PERIOD:g} Hz'
    assert spec.SAMPLE == f'every sample ({1.0 / SamplingParams().period:g} Hz)'


def test_patterns_catch_a_wrong_statement():
    value, regexes, _ = QUANTITIES['rejection log period (s)']
    assert statements(regexes, 'rejected and logged, then at most every 3 s, ok') == [3.0]
    assert statements(regexes, 'rejected messages at most every 10 s') == [10.0]
    value, regexes, _ = QUANTITIES['diagnostics rate (Hz)']
    assert statements(regexes, 'Every node publishes `/diagnostics` at 2 Hz (steady)') == [2.0]
