"""
Write the reproduction: figures, reproduction.json (the facts) and reproduction.md.

The numbers are the facts of :mod:`.facts` (every one computed from the runs of this
reproduction, seed means unless a seed is named); the prose is the template
analysis/templates/reproduction.md.j2 (jinja2), which names facts and formats them
and computes nothing.  :func:`render` turns a facts dict (or a reproduction.json read
back) into the markdown: ``pneumatic_reproduce --render FILE`` re-renders a report
after a change of the prose without re-running anything.

Template globals: ``m(exp, ctrl, metric, param=None, variant='default')`` (a run's seed
mean, None where the metric is undefined) and ``has(exp, ctrl, variant, param)``;
tests ``ran(variant, exp, ctrl, param)`` and ``holds(variant, cid)``; the filters of
:data:`FILTERS`.  A name the facts do not have is an error (StrictUndefined, and m()
raises for a run the facts do not hold), never an empty cell.
"""

import json
import os
import re

from . import facts as reproduction_facts
from . import paper, plots, sctune
from .plan import MBC, POSITION_CONTROLLERS, SINE_AMPLITUDE, TRACE_E5_FREQ
from ..core.experiments.scenarios import SCENARIOS
from ..core.params import ForceParams

TEMPLATE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'templates')
TEMPLATE = 'reproduction.md.j2'
#: Time windows of the E2 and E5 trace figures (s).
E2_FIGURE_S = 10.0
E5_FIGURE_S = 4.0


# --------------------------------------------------------------------------
# figures
def figures(ctx):
    """Write the PNGs; return {name: relative path}."""
    r, plan = ctx.results, ctx.plan
    figdir = os.path.join(ctx.out, 'figures')
    os.makedirs(figdir, exist_ok=True)
    seed = plan.seeds[0]
    made = {}

    def view(exp, ctrl, param=None, variant='default'):
        return r.views.get((exp, ctrl, variant, param, seed))

    def path(name):
        made[name] = f'figures/{name}.png'
        return os.path.join(figdir, f'{name}.png')

    e1, e2, e3 = (SCENARIOS[k] for k in ('E1', 'E2', 'E3'))
    specs = [('E1', 'e1_steps_fig5', None,
              f'E1: {100 * e1.amplitude:g} cm steps (Fig. 5 style), seed {seed}'),
             ('E2', 'e2_steps_fig6', (0.0, E2_FIGURE_S), f'E2: first {E2_FIGURE_S:g} s of the '
              f'{e2.duration / e2.reference["hold"]:.0f} steps of {100 * e2.amplitude:g} cm '
              '(Fig. 6 style)'),
             ('E3', 'e3_large_steps_fig7', None,
              f'E3: {100 * e3.amplitude:g} cm steps (Fig. 7 style)')]
    for exp, name, t_range, title in specs:
        views = [view(exp, c) for c in POSITION_CONTROLLERS]
        if all(v is not None for v in views):
            plots.position_figure(views, path(name), t_range, list(POSITION_CONTROLLERS),
                                  title)
    e4 = [view('E4', 'MBC7', m) for m in plan.e4_masses]
    if all(v is not None for v in e4):
        plots.position_figure(e4, path('e4_sawtooth_fig8'), None,
                              [f'MBC7, real mass {m:g} kg' for m in plan.e4_masses],
                              f'E4: sawtooth, model mass '
                              f'{SCENARIOS["E4"].params["model"]["mass"]:g} kg (Fig. 8 style)')
    e5 = [view('E5', c, TRACE_E5_FREQ) for c in MBC]
    if all(v is not None for v in e5):
        plots.position_figure(e5, path('e5_sine_1p5hz_fig9'), (0.0, E5_FIGURE_S), list(MBC),
                              f'E5: sine {SINE_AMPLITUDE * 1e3:g} mm at {TRACE_E5_FREQ} Hz '
                              f'(Fig. 9 style, first {E5_FIGURE_S:g} s)')
    R = reproduction_facts.Means(ctx)
    if R.has('E5', 'MBC7', param=plan.e5_freqs[0]):
        curves = [(c, plan.e5_freqs, [R.m('E5', c, 'rms_mm', fr) for fr in plan.e5_freqs],
                   [R.m('E5', c, 'tnss_hz', fr) for fr in plan.e5_freqs],
                   {'color': col}) for c, col in zip(MBC, ('tab:red', 'tab:blue'))]
        plots.sweep_figure(curves, path('e5_sweep_fig10'),
                           f'E5: sine {SINE_AMPLITUDE * 1e3:g} mm, no load (Fig. 10 style), '
                           'mean of '
                           f'{len(plan.seeds)} seeds')
    if R.has('E6', 'MBC7', param=(plan.e6_loads[0], plan.e6_freqs[0])):
        for load, fig in zip(plan.e6_loads, ('fig11', 'fig12')):
            curves = []
            for c, col in zip(MBC, ('tab:red', 'tab:blue')):
                curves.append((f'{c}, {load:g} kg', plan.e6_freqs,
                               [R.m('E6', c, 'rms_mm', (load, fr)) for fr in plan.e6_freqs],
                               [R.m('E6', c, 'tnss_hz', (load, fr)) for fr in plan.e6_freqs],
                               {'color': col}))
                curves.append((f'{c}, no load', plan.e6_freqs,
                               [R.m('E5', c, 'rms_mm', fr) for fr in plan.e6_freqs],
                               [R.m('E5', c, 'tnss_hz', fr) for fr in plan.e6_freqs],
                               {'color': col, 'ls': ':', 'alpha': 0.6}))
            plots.sweep_figure(curves, path(f'e6_sweep_{load:g}kg_{fig}'.replace('.', 'p')),
                               f'E6: sine {SINE_AMPLITUDE * 1e3:g} mm with {load:g} kg on the '
                               'pulley '
                               f'({fig.replace("fig", "Fig. ")} style)')
    e7 = [view('E7', c) for c in MBC]
    if all(v is not None for v in e7):
        plots.teleop_figure(e7, path('e7_teleop_fig15'), None,
                            ['(a) 3 modes (master 3-mode, slave MBC3)',
                             '(b) 7 modes (master 7-mode, slave MBC7)'],
                            f'E7: force-position teleoperation (Fig. 15 style), seed {seed}, '
                            f'master law: {ForceParams().force_source} (core default)')
        plots.teleop_figure(e7, path('e7_teleop_zoom'), (1.0, 1.5),
                            ['3 modes, 1.0-1.5 s', '7 modes, 1.0-1.5 s'],
                            f'E7 zoom, {ForceParams().force_source} force law (default): the '
                            'master-hand oscillation')
    ep = [r.views.get(('E7F', c, 'pressures', None, seed)) for c in MBC]
    if all(v is not None for v in ep):
        plots.teleop_figure(ep, path('e7_teleop_pressures'), None,
                            ['3 modes, force from the pressures', '7 modes, force from the '
                             'pressures'], 'E7 with force.force_source: pressures')
        plots.teleop_figure(ep, path('e7_teleop_pressures_zoom'), (1.0, 1.1),
                            ['3 modes, 1.0-1.1 s', '7 modes, 1.0-1.1 s'],
                            'E7 zoom, pressure force law')
    variants = [v for v in ('default',) + plan.variants if R.has('E1', 'MBC7', v)]
    if len(variants) > 1:
        series = {c: [R.m('E1', c, 'tnss_hz', variant=v) for v in variants]
                  for c in POSITION_CONTROLLERS}
        plots.bar_figure(variants, series, path('ablation_e1_tnss'), 'E1 TNSS (Hz)',
                         'E1 switching under the ablations (paper: ' + ', '.join(
                             f'{c} {paper.TABLE_VI[c]["tnss_hz"]:g}'
                             for c in POSITION_CONTROLLERS) + ' Hz)', log=True)
    fv = ['default'] + [v for v in plan.force_variants if R.has('E7F', 'MBC7', v)]
    if len(fv) > 1:
        def sw(c, v):
            return R.m('E7' if v == 'default' else 'E7F', c, 'master_switches', variant=v)
        series = {f'master, {c[-1]} modes': [sw(c, v) for v in fv] for c in MBC}
        plots.bar_figure(fv, series, path('ablation_e7_master_switches'),
                         f'master switches in {SCENARIOS["E7"].duration:g} s',
                         'E7 master force loop under the variants (paper total of both '
                         f'actuators: {paper.E7_SWITCHES["MBC3"]} / {paper.E7_SWITCHES["MBC7"]})')
    if plan.tune and r.has('TUNE', 'MBC3', 'default', None):
        tune = sctune_result(ctx)
        plots.tuning_figure(tune, path('sc_tuning'))
    return made


def sctune_result(ctx):
    """Return the SC tuning evaluation of this reproduction's scan."""
    r = ctx.results
    return sctune.evaluate(lambda c, p, m: r.mean('TUNE', c, m, p))


def beyond_paper_text(out):
    """
    Return the beyond-the-paper section body: ``beyond_paper.md`` of the output directory.

    That file is written by ``bench/beyond_paper.py`` (delay-aware PWM, error-carrying
    quantisation, 9-mode stiffness against plain MBC7); its title goes and its headings
    move one level down.  None when the file is absent (e.g. --quick into a scratch
    directory).
    """
    path = os.path.join(out, 'beyond_paper.md')
    if not os.path.isfile(path):
        return None
    with open(path) as fh:
        body = fh.read().splitlines()
    lines = [('#' + line if line.startswith('##') else line) for line in body
             if not line.startswith('# ')]
    return '\n'.join(lines).strip()


# --------------------------------------------------------------------------
# rendering
def _missing(v):
    return v is None or (isinstance(v, float) and v != v)


def _f(v, nd=2):
    """Format a number with nd decimals ('-' when missing)."""
    return '-' if _missing(v) else f'{v:.{nd}f}'


def _g(v, missing='-'):
    """Format a number in the shortest form (:g)."""
    return missing if _missing(v) else f'{v:g}'


def _scaled(k):
    def fmt(v):
        return '-' if _missing(v) else f'{v * k:g}'
    return fmt


def _pct(v, nd=None):
    """Format a fraction in % (:g, or nd decimals)."""
    if _missing(v):
        return '-'
    return f'{100 * v:g}' if nd is None else f'{100 * v:.{nd}f}'


def _chg(v):
    """Format a relative change in % as '+12 %' ('-' when undefined)."""
    return '-' if _missing(v) else f'{v:+.0f} %'


def _rng(pair, nd=1):
    """Format [lo, hi] as 'lo-hi'."""
    if not pair:
        return '-'
    return f'{_f(pair[0], nd)}-{_f(pair[-1], nd)}'


def _gjoin(vals, sep=', ', nd=None):
    return sep.join(_g(v) if nd is None else _f(v, nd) for v in vals)


def _para(text):
    """Join a paragraph onto one line (ending it: a line break follows)."""
    return ' '.join(str(text).split()) + '\n'


FILTERS = {
    'f': _f, 'g': _g, 'pct': _pct, 'chg': _chg, 'rng': _rng, 'gjoin': _gjoin, 'para': _para,
    'ms': _scaled(1e3), 'mm': _scaled(1e3), 'um': _scaled(1e6), 'cm': _scaled(1e2),
    'bar': _scaled(1e-5), 'key': lambda v: str(float(v)),
    'verdict': lambda ok: '**holds**' if ok else '**does not hold**',
}


class FactsLookup:
    """Seed means by run from a facts dict, with the fallbacks of the results."""

    def __init__(self, facts):
        self.facts = facts
        #: (variant, run, ctrl) -> the metrics read of it: what the report states
        self.used = {}

    def _find(self, exp, ctrl, variant, param):
        """Return ((variant, run name, ctrl), metrics) of a run, or (None, None)."""
        if exp == 'E6' and param is not None and float(param[0]) == 0.0:
            exp, param = 'E5', param[1]   # no load on the pulley = E5
        name = reproduction_facts.run_name(exp, tuple(param) if isinstance(param, list)
                                           else param)
        runs = (self.facts['metrics'] if variant == 'default'
                else self.facts['ablation_metrics'].get(variant, {}))
        if ctrl in runs.get(name, {}):
            key = (variant, name, ctrl)
            self.used.setdefault(key, set())
            return key, runs[name][ctrl]
        fallback = self.facts['context']['fallback'].get(variant)
        if fallback and fallback != variant:
            return self._find(exp, ctrl, fallback, param)
        return None, None

    def has(self, exp, ctrl='MBC7', variant='default', param=None):
        """Tell whether the facts hold a run."""
        return self._find(exp, ctrl, variant, param)[0] is not None

    def m(self, exp, ctrl, metric, param=None, variant='default'):
        """Return a run's seed mean (None if undefined); KeyError if the facts lack it."""
        key, run = self._find(exp, ctrl, variant, param)
        if run is None:
            raise KeyError(f'reproduction facts: no run {exp} {ctrl} {variant} param={param}')
        if metric not in run:
            raise KeyError(f'reproduction facts: run {exp} {ctrl} {variant} param={param} '
                           f'has no {metric}')
        self.used[key].add(metric)
        return run[metric]

    def pruned(self):
        """Return the facts with ``ablation_metrics`` cut to what a render read."""
        out = dict(self.facts)
        cut = {}
        for (variant, name, ctrl), metrics in self.used.items():
            if variant != 'default':
                run = self.facts['ablation_metrics'][variant][name][ctrl]
                cut.setdefault(variant, {}).setdefault(name, {})[ctrl] = {
                    k: run[k] for k in sorted(metrics)}
        out['ablation_metrics'] = cut
        return out


def environment():
    """Return the jinja2 environment of the report templates."""
    import jinja2
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATE_DIR),
                             undefined=jinja2.StrictUndefined, trim_blocks=True,
                             lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)
    env.filters.update(FILTERS)
    return env


def render(facts, beyond_paper=None, lookup=None):
    """Return the report markdown of a facts dict (as written to reproduction.json)."""
    facts = json.loads(json.dumps(facts, sort_keys=True))   # what reproduction.json holds
    look = lookup or FactsLookup(facts)
    look.facts = facts
    env = environment()
    env.globals.update(m=look.m, has=look.has)
    env.tests['ran'] = lambda v, exp, ctrl, param=None: look.has(exp, ctrl, v, param)
    env.tests['holds'] = lambda v, cid: bool(facts['ablations'].get(v, {}).get(cid))
    text = env.get_template(TEMPLATE).render(beyond_paper=beyond_paper, **facts)
    text = re.sub(r'[ \t]+\n', '\n', text)
    text = re.sub(r'\n(?=#+ )', '\n\n', text)          # a blank line before each heading
    return re.sub(r'\n{3,}', '\n\n', text).strip() + '\n'


def write_json(path, facts):
    """Write a facts dict as reproduction.json."""
    with open(path, 'w') as fh:
        json.dump(facts, fh, indent=1, sort_keys=True)
        fh.write('\n')


def write_all(ctx):
    """Write figures, reproduction.json and reproduction.md; return the facts."""
    figs = figures(ctx)
    facts = reproduction_facts.build(ctx, figs)
    extra = beyond_paper_text(ctx.out)
    look = FactsLookup(facts)
    render(facts, extra, look)
    facts = look.pruned()          # the ablation runs' metrics the report states
    text = render(facts, extra)    # the report is the rendering of what the JSON holds
    write_json(os.path.join(ctx.out, 'reproduction.json'), facts)
    with open(os.path.join(ctx.out, 'reproduction.md'), 'w') as fh:
        fh.write(text)
    return facts
