"""
The numbers the prose docs quote, rendered from the facts (issue 24: prose from facts).

A document marks each block of numbers it quotes with ``<!-- facts: NAME -->`` and
``<!-- /facts -->``; :func:`render_blocks` rewrites what lies between from
analysis/paper.py (the paper's tables, copied once), docs/reproduction.json (what
the package measured, seed means), a bench's JSON in docs/ and the core's defaults
(the figures the default rig gives), so no number is typed twice.
``scripts/gen_doc_facts.py`` writes them, its ``--check`` (a test) fails on a stale one.
"""

import json
from pathlib import Path
import re

from . import paper

LAWS = paper.CONTROLLERS
DOCS_DIR = Path(__file__).resolve().parents[2] / 'docs'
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


def fill_time(rig, p_end, p_start=1e5, step=1e-6):
    """Return the time (s) supply fills a fixed mid-stroke chamber P from p_start to p_end."""
    from ..core.plant import flow
    volume = rig.area_p * rig.stroke / 2 + rig.dead_volume_p
    gain = rig.polytropic * rig.gas_constant * rig.temperature / volume
    p, t = p_start, 0.0
    while p < p_end:
        p += step * gain * flow.mass_flow(rig.supply_pressure, p, rig.conductance_1,
                                          rig.critical_ratio, rig.laminar_ratio,
                                          rig.temperature)
        t += step
    return t


def model_figures():
    """Return MODEL.md's paragraph of the figures the default rig gives (s.2, s.3, s.13)."""
    from ..core.laws.model import ActuatorModel
    from ..core.laws.stiffness import pneumatic_stiffness
    from ..core.params import RigParams
    r = RigParams()
    model = ActuatorModel(r)
    lp, _ = model.effective_lengths(0.0)
    act = model.evaluate(0.0, 0.0, 0.0, 2e5, 2e5)
    k_pn = pneumatic_stiffness(model, 0.0, 2e5, 2e5)
    force = max(r.area_p, r.area_n) * (r.supply_pressure - r.exhaust_pressure)
    return (f'Figures these defaults give (computed with `core.laws.model` and '
            f'`core.plant.flow`;\nrendered by analysis/docfacts.py): largest force '
            f'`A (P_S - P_E) = {force:.1f} N`; at mid-stroke\n`L_P = L_N = {lp * 1e3:.1f} mm` '
            f'({r.stroke / 2 * 1e3:.0f} mm of stroke plus '
            f'{(lp - r.stroke / 2) * 1e3:.1f} mm of dead volume); at 2 bar / 2 bar\n'
            f'`b2 = b5 = {act.b2:.0f}`, `b3 = b4 = {act.b3:.0f}`, '
            f'`b6 = b7 = {act.b2 + act.b4:.0f} m/s^3`; the pneumatic spring\n'
            f'`K_pn = {k_pn:.0f} N/m` (s.13), a natural frequency `sqrt(K_pn / M) = '
            f'{(k_pn / r.mass) ** 0.5:.1f} rad/s`;\nfilling a fixed mid-stroke chamber from 1 '
            f'to 2 bar takes {fill_time(r, 2e5) * 1e3:.1f} ms, to 2.85 bar '
            f'{fill_time(r, 2.85e5) * 1e3:.1f} ms\n(one to one and a half PWM periods).\n')


def law_step(path):
    """Return the README's sentence of docs/law_step.json (bench/law_step.py, before/after)."""
    with open(path, encoding='utf-8') as f:
        runs = json.load(f)

    def span(side, law, key):
        vals = sorted(v['laws'][law][key] for k, v in runs.items() if k.startswith(side))
        low, high = f'{vals[0]:.1f}', f'{vals[-1]:.1f}'
        return low if low == high else f'{low}-{high}'

    def p99_range(laws):
        vals = sorted(v['laws'][law]['p99_us'] for k, v in runs.items()
                      if k.startswith('after') for law in laws)
        return f'{vals[0]:.1f}-{vals[-1]:.1f}'

    def rtf(side):
        vals = sorted(v['offline_E1_MBC7_rtf_median'] for k, v in runs.items()
                      if k.startswith(side))
        return f'{vals[0]:.0f}' if round(vals[0]) == round(vals[-1]) else \
            f'{vals[0]:.0f}-{vals[-1]:.0f}'

    n = sum(1 for k in runs if k.startswith('after'))
    return (f'({n} alternated runs each, before and after): MBC7 median\n'
            f'{span("before", "MBC7", "median_us")} -> {span("after", "MBC7", "median_us")} us, '
            f'p99 {span("before", "MBC7", "p99_us")} -> {span("after", "MBC7", "p99_us")} us; '
            f'MBC3/5 and SC3/SC7 p99 now\n{p99_range(("MBC3", "MBC5", "SC3", "SC7"))} us, '
            f'the force law {span("after", "FORCE7", "p99_us")} us, MBC9 '
            f'{span("after", "MBC9", "p99_us")} us (its stiffness map is\nstill Python); '
            f'offline E1 MBC7 {rtf("before")}x -> {rtf("after")}x real time in the same runs.\n')


def render(name, facts):
    """Return the body of block ``name``: paper.*, measured.E1, measured.E7, model.figures."""
    kind, _, which = name.partition('.')
    if kind == 'paper':
        return paper_table(which)
    if name == 'model.figures':
        return model_figures()
    if name == 'bench.law_step':
        return law_step(DOCS_DIR / 'law_step.json')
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
