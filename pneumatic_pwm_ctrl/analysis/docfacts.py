"""
The numbers the prose docs quote, rendered from the facts (issue 24: prose from facts).

A document marks each block of numbers it quotes with ``<!-- facts: NAME -->`` and
``<!-- /facts -->``; :func:`render_blocks` rewrites what lies between from
analysis/paper.py (the paper's tables, copied once) and docs/reproduction.json (what
the package measured, seed means), so no number is typed twice.
``scripts/gen_doc_facts.py`` writes them, its ``--check`` (a test) fails on a stale one.
"""

import json
import re

from . import paper

LAWS = paper.CONTROLLERS
BLOCK = re.compile(r'(<!-- facts: (?P<name>[\w.@-]+) -->\n)(?P<body>.*?)(<!-- /facts -->)', re.S)


def _table(header, rows):
    out = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    out += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return '\n'.join(out) + '\n'


def _g(x):
    return f'{x:g}'


def paper_table(name):
    """Return the markdown of the paper's table ``name`` (VI, VII, VIII, IX, X)."""
    pct = paper.PRINTED_PERCENT
    if name == 'VI':
        t = paper.TABLE_VI
        return _table(('law', 'RMS (mm)', 'RMS (%) as printed', 'TNSS (Hz)'),
                      [(c, _g(t[c]['rms_mm']), _g(t[c]['rms_percent']), _g(t[c]['tnss_hz']))
                       for c in LAWS])
    if name == 'VII':
        t = paper.TABLE_VII
        return _table(('law', 'RMS (mm)', 'RMS (%)', 'mean abs error (mm)', 'oscillation (mm)',
                       'TNSS (Hz)'),
                      [(c, _g(t[c]['steady_rms_mm']), f"{pct['VII'][c]:.1f}",
                        _g(t[c]['steady_mean_abs_mm']), _g(t[c]['steady_oscillation_mm']),
                        _g(t[c]['steady_tnss_hz'])) for c in LAWS])
    if name == 'VIII':
        t = paper.TABLE_VIII
        return _table(('law', 'mean overshoot (mm)', '(%)', 'TNSS (Hz)'),
                      [(c, _g(t[c]['transient_overshoot_mm']), _g(pct['VIII'][c]),
                        _g(t[c]['transient_tnss_hz'])) for c in LAWS])
    if name == 'IX':
        t = paper.TABLE_IX
        return _table(('law', 'RMS (mm)', 'RMS (%)', 'TNSS (Hz)'),
                      [(c, f"{t[c]['rms_mm']:.1f}", _g(t[c]['rms_percent']), _g(t[c]['tnss_hz']))
                       for c in LAWS])
    if name == 'X':
        t = paper.TABLE_X
        return _table(('law',) + tuple(f'{m:g} kg' for m in paper.E4_MASSES),
                      [(c,) + tuple(f'{t[c][m]:.2f} mm ({pct["X"][c][m]:.2f} %)'
                                    for m in paper.E4_MASSES) for c in t])
    raise KeyError(f'no paper table {name!r}')


def measured_e1(facts):
    """Return the E1 table of seed means against the paper's Table VI."""
    m, t = facts['metrics']['E1'], paper.TABLE_VI
    return _table(('law', 'RMS error (mm)', 'TNSS (Hz)', 'paper RMS / TNSS'),
                  [(c, f"{m[c]['rms_mm']:.2f}", f"{m[c]['tnss_hz']:.1f}",
                    f"{_g(t[c]['rms_mm'])} / {_g(t[c]['tnss_hz'])}") for c in LAWS])


def measured_e7(facts):
    """Return the E7 sentence: switches and position RMS, 3 against 7 modes, and the paper's."""
    m3, m7 = facts['metrics']['E7']['MBC3'], facts['metrics']['E7']['MBC7']
    s3, s7 = m3['total_switches'], m7['total_switches']
    r3, r7 = m3['position_rms_mm'], m7['position_rms_mm']
    p3, p7 = paper.E7_SWITCHES['MBC3'], paper.E7_SWITCHES['MBC7']
    return (f'E7 (teleoperation, 20 s, seed means): 7 modes against 3 switch '
            f'{100 * (1 - s7 / s3):.0f} % less in total\n({s3:.0f} -> {s7:.0f}; paper '
            f'{p3} -> {p7}, -{100 * (1 - p7 / p3):.0f} %) with a {100 * (1 - r7 / r3):.0f} % '
            f'lower slave-master position\nRMS ({r3:.3f} -> {r7:.3f} mm; paper '
            f'-{100 * paper.E7_RMS_REDUCTION:.0f} %).\n')


def render(name, facts):
    """Return the body of block ``name``: paper.VI .. paper.X, measured.E1, measured.E7."""
    kind, _, which = name.partition('.')
    if kind == 'paper':
        return paper_table(which)
    if kind == 'measured':
        return {'E1': measured_e1, 'E7': measured_e7}[which](facts)
    raise KeyError(f'no facts block {name!r}')


def render_blocks(text, facts):
    """Return ``text`` with every facts block rendered (names it does not know: KeyError)."""
    return BLOCK.sub(lambda mo: mo.group(1) + render(mo.group('name'), facts) + mo.group(4),
                     text)


def load_facts(path):
    """Return the reproduction facts (docs/reproduction.json)."""
    with open(path, encoding='utf-8') as f:
        return json.load(f)
