"""
The facts of a reproduction: every number its report states, in one JSON-safe dict.

:func:`build` turns the runs of a reproduction (a :class:`Context`) into the dict that
``pneumatic_reproduce`` writes as reproduction.json and renders through the report
template (analysis/templates/reproduction.md.j2, :mod:`.writeup`).  What it holds:

* the run context (command, date, commit, plan and its grids, workers, load);
* the verdicts C1-C16 (``comparisons``, and per ablation ``ablations`` /
  ``ablation_measured``), the rule texts and constants (analysis/comparisons.py), the
  paper's numbers (analysis/paper.py), the parameter values the prose names
  (core/params.py defaults, the ablations' overrides of analysis/ablations.py);
* the seed-mean metrics of every run the report reads (``metrics`` for the default
  rig as before, ``ablation_metrics`` per variant), keyed by :func:`run_name`;
* what the prose derives from them (ratios, changes, which frequencies, which
  variants), computed here so that the template only names and formats them.

Nothing here formats prose: numbers stay numbers (None where a metric is missing).
"""

from dataclasses import dataclass
import math
import os

import numpy as np

from . import comparisons as cmp, forceloop, paper, sctune, sensing
from .ablations import (ACCEL_DEFAULT, ACCEL_OTHER, ACCEL_TEXT, ACCEL_VARIANT,
                        DISTURBANCE_CUTOFF_HZ, DISTURBANCE_RMS_N, FORCE_VARIANTS, LOAD_REFERENCE,
                        LOAD_VARIANTS, SC_VARIANTS, SWEEP_VARIANTS, VARIANTS)
from .jobs import RAMP_SETTLE_S
from .metrics import BAND_FRACTION, HOLD_S
from .plan import MBC, POSITION_CONTROLLERS, QUICK, SINE_AMPLITUDE, TRACE_E5_FREQ
from ..core.experiments.metrics import VIBRATION_CUTOFF_HZ
from ..core.experiments.scenarios import load_scenario, SCENARIOS
from ..core.laws.model import ActuatorModel
from ..core.params import EstimatorParams, ForceParams, GROUPS, PlantParams, RigParams, SCParams
from ..core.plant.cylinder import GRAVITY, initial_pressures

#: Version of this layout (reproduction.json ``format``); 1 was the verdicts-only file.
FORMAT = 2
#: The metrics the report reads, stored for every run that has them.
REPORT_KEYS = (
    'rms_mm', 'rms_percent', 'tnss_hz', 'total_switches', 'overshoot_mm', 'max_overshoot_mm',
    'steady_rms_mm', 'steady_mean_abs_mm', 'steady_oscillation_mm', 'steady_tnss_hz',
    'steady_fraction', 'transient_overshoot_mm', 'transient_tnss_hz', 'ramp_rms_mm',
    'active_window_hz', 'switches_per_active_window', 'position_rms_mm', 'position_rms_free_mm',
    'position_rms_contact_mm', 'master_switches', 'slave_switches', 'contact_force_rms_n',
    'free_force_rms_n', 'peak_env_force_n', 'master_vibration_rms_mm', 'contact_fraction',
    'master_full_mode_fraction', 'master_median_run_samples', 'master_cycle_hz',
    'master_tau_fast_rms_n', 'master_y_fast_rms_mm')
#: The rows of the E7 table (seed means of both pairs, and their change 3 -> 7 modes).
E7_KEYS = ('position_rms_mm', 'position_rms_free_mm', 'position_rms_contact_mm',
           'total_switches', 'master_switches', 'slave_switches', 'free_force_rms_n',
           'contact_force_rms_n', 'peak_env_force_n', 'master_vibration_rms_mm',
           'contact_fraction')
#: SC at rest below this (Hz) counts as "switching almost only in the step transients".
QUIET_HZ = 5.0
#: Simulated / paper switching rates within this factor count as "near" the paper's.
NEAR_FACTOR = 3.0
#: C14's text lists the RMS at the frequencies up to this one (Hz).
LOW_FREQ_HZ = 1.0
#: A force-loop variant "matters" when it changes the master's switches by this much.
BIG_CHANGE = 0.25
CAUSE_CHANGE = 0.15
#: investigation (b): tau -> s_f gain at these frequencies (Hz), and the cycles' defaults.
GAIN_FREQS_HZ = (1.0, 10.0)
CYCLE_FALLBACK_HZ = {'load_cell': 20.0, 'pressures': 80.0}
#: investigation (b): the modes whose one-sample force step is measured.
QUANTUM_MODES = (6, 2, 3)


@dataclass
class Context:
    """Everything the facts are computed from."""

    plan: object
    results: object
    verdicts: dict
    per_seed: dict
    comparisons: list
    out: str
    sc_params: dict
    sc_source: str
    run_wall_s: float
    commit: str
    date: str
    command: str
    load: str = ''
    workers: int = 2


def run_name(exp, param=None):
    """Return the key of a run in ``metrics``: 'E1', 'E4@0.9', 'E6@0.5@1.5' (load, f)."""
    if param is None:
        return exp
    parts = param if isinstance(param, tuple) else (param,)
    return '@'.join([exp] + [repr(float(p)) for p in parts])


def finite(v):
    """Return v as a float, or None when it is missing or not finite."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def change(a, b):
    """Return the relative change from a to b in % (None if undefined)."""
    a, b = finite(a), finite(b)
    if a is None or b is None or a == 0:
        return None
    return 100.0 * (b / a - 1.0)


def json_safe(v):
    """Return v with str keys, floats rounded to 6 decimals and NaN / inf as None."""
    if isinstance(v, dict):
        return {str(k): json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return round(v, 6) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


class Means:
    """Seed means of the runs (NaN where a run or metric is missing)."""

    def __init__(self, ctx):
        self.r = ctx.results

    def m(self, exp, ctrl, metric, param=None, variant='default'):
        try:
            return self.r.mean(exp, ctrl, metric, param, variant)
        except KeyError:
            return float('nan')

    def has(self, exp, ctrl='MBC7', variant='default', param=None):
        return self.r.has(exp, ctrl, variant, param)


# --------------------------------------------------------------------------
def _metrics(ctx):
    """Return ({run: {ctrl: {key: mean}}} of the default, the same per ablation variant)."""
    default, variants = {}, {}
    for (exp, ctrl, variant, param), runs in sorted(ctx.results.data.items(), key=str):
        if exp == 'TUNE':
            continue
        means = {}
        for k in REPORT_KEYS:
            if not any(k in m for m in runs.values()):
                continue    # not a metric of this kind of run
            vals = [float(m[k]) for m in runs.values() if m.get(k) is not None]
            vals = [v for v in vals if math.isfinite(v)]
            means[k] = float(np.mean(vals)) if vals else None   # None: undefined here
        target = default if variant == 'default' else variants.setdefault(variant, {})
        target.setdefault(run_name(exp, param), {})[ctrl] = means
    return default, variants


def _seed_ranges(ctx):
    """Return {exp: {ctrl: [min, max] of the per-seed TNSS}} for E1."""
    out = {}
    for exp in ('E1',):
        for c in POSITION_CONTROLLERS:
            if ctx.results.has(exp, c):
                vals = [v for v in ctx.results.values(exp, c, 'tnss_hz') if math.isfinite(v)]
                if vals:
                    out.setdefault(exp, {})[c] = [min(vals), max(vals)]
    return out


def _context(ctx):
    plan = ctx.plan
    fallback = {v: LOAD_REFERENCE.get(v, 'default') for v in tuple(SC_VARIANTS)
                + tuple(LOAD_VARIANTS)}
    return {
        'workers': ctx.workers, 'cores': os.cpu_count(), 'load': ctx.load,
        'experiments': list(plan.experiments), 'quick_experiments': list(QUICK.experiments),
        'seeds': list(plan.seeds), 'variant_seeds': list(plan.variant_seeds),
        'sweep_seeds': list(plan.sweep_seeds), 'e4_masses': list(plan.e4_masses),
        'e5_freqs': list(plan.e5_freqs), 'e6_freqs': list(plan.e6_freqs),
        'e6_loads': list(plan.e6_loads), 'variants': list(plan.variants),
        'sweep_variants': [v for v in SWEEP_VARIANTS if v in plan.sweep_variants],
        'sc_variants': list(plan.sc_variants), 'load_variants': list(plan.load_variants),
        'force_variants': list(plan.force_variants), 'tune': plan.tune,
        'controllers': list(POSITION_CONTROLLERS), 'mbc': list(MBC),
        'trace_e5_freq': TRACE_E5_FREQ, 'sine_amplitude': SINE_AMPLITUDE,
        'fallback': fallback,
    }


def _params(ctx):
    """Return the defaults of core/params.py the prose names, and the SC values used."""
    out = {g: cls().to_dict() for g, cls in GROUPS.items()
           if g in ('rig', 'plant', 'sampling', 'estimator', 'sc', 'force', 'pwm', 'operator')}
    sc_used = dict(SCParams().to_dict(), **ctx.sc_params.get('sc', {}))
    out['sc_used'] = {k: sc_used[k] for k in ('epsilon', 'beta')}
    out['pwm_period'] = out['pwm']['period_slots'] * out['sampling']['period']
    out['duty_step'] = 1.0 / out['pwm']['period_slots']
    out['duty_round'] = out['duty_step'] / 2   # a duty is rounded to the nearest slot
    out['start_pressures'] = list(initial_pressures(RigParams(), PlantParams()))
    return out


def _scenarios():
    out = {}
    for k, s in SCENARIOS.items():
        ref = s.reference or {}
        out[k] = {'description': s.description, 'amplitude': s.amplitude,
                  'duration': s.duration, 'reference': ref,
                  'model_mass': s.params.get('model', {}).get('mass')}
        if ref.get('kind') == 'steps':
            out[k]['n_steps'] = int(round(s.duration / ref['hold']))
    return out


def _paper():
    vi, x = paper.TABLE_VI, paper.TABLE_X
    pct = [vi[c]['rms_percent'] for c in paper.CONTROLLERS]
    amp = SCENARIOS['E1'].amplitude
    ramp = [v for c in x for v in x[c].values()]
    return {
        'table_vi': vi, 'table_vii': paper.TABLE_VII, 'table_viii': paper.TABLE_VIII,
        'table_ix': paper.TABLE_IX, 'table_x': x, 'e7_switches': paper.E7_SWITCHES,
        'figure_statements': paper.FIGURE_STATEMENTS,
        'vi_percent_range': [min(pct), max(pct)],
        'vi_implied_percent': 100.0 * vi['SC3']['rms_mm'] / (1e3 * amp),
        'x_range': [min(ramp), max(ramp)],
    }


def _variants():
    text = {k: v[0] for k, v in VARIANTS.items()}
    text.update({k: v[0] for k, v in SC_VARIANTS.items()})
    text.update({k: v[0] for k, v in LOAD_VARIANTS.items()})
    force = {k: v[0] for k, v in FORCE_VARIANTS.items()}
    return {'text': text, 'force_text': force,
            'sc_epsilon': {k: v[1]['sc']['epsilon'] for k, v in SC_VARIANTS.items()},
            'force_overrides': {k: v[1] for k, v in FORCE_VARIANTS.items()},
            'duty_step': {k: 1.0 / v[1]['pwm']['period_slots'] for k, v in VARIANTS.items()
                          if 'period_slots' in v[1].get('pwm', {})},
            'load_reference': dict(LOAD_REFERENCE),
            'accel': {'variant': ACCEL_VARIANT, 'default': ACCEL_DEFAULT,
                      'other': ACCEL_OTHER, 'default_text': ACCEL_TEXT[ACCEL_DEFAULT],
                      'other_text': ACCEL_TEXT[ACCEL_OTHER]},
            'disturbance': {'rms_n': DISTURBANCE_RMS_N, 'cutoff_hz': DISTURBANCE_CUTOFF_HZ}}


def _comparisons(ctx):
    comps = {}
    for c in ctx.comparisons:
        if c.id not in ctx.verdicts['default']:
            continue
        ok, measured = ctx.verdicts['default'][c.id]
        comps[c.id] = {'scenario': c.scenario, 'statement': c.text, 'paper': c.paper,
                       'rule': c.rule, 'holds': bool(ok), 'measured': measured,
                       'seeds_holding': int(sum(ctx.per_seed.get(c.id, []))),
                       'seeds': len(ctx.per_seed.get(c.id, []))}
    ablations = {v: {cid: bool(x[0]) for cid, x in ctx.verdicts[v].items()}
                 for v in ctx.verdicts if v != 'default'}
    measured = {v: {cid: x[1] for cid, x in ctx.verdicts[v].items()}
                for v in ctx.verdicts if v != 'default'}
    return comps, ablations, measured


def _summary(ctx, comps):
    n = len(comps)
    full = [(sum(1 for x in ctx.verdicts[v].values() if x[0]), v) for v in ctx.verdicts
            if v != 'default' and len(ctx.verdicts[v]) >= n]
    order = [c.id for c in ctx.comparisons if c.id in comps]
    return {'n_hold': sum(1 for v in comps.values() if v['holds']), 'n': n, 'order': order,
            'all_ids': [c.id for c in ctx.comparisons],
            'rule_texts': {c.id: c.rule for c in ctx.comparisons},
            'failing': [c for c in order if not comps[c]['holds']],
            'full_ablations': [[v, k] for k, v in sorted(full, reverse=True)]}


# --------------------------------------------------------------------------
def _sc_eps(ctx):
    return ctx.sc_params.get('sc', {}).get('epsilon', SCParams().epsilon)


def _lower(R, exp, metric, a, b, variant='default'):
    """Return whether a < b with the comparisons' margin."""
    return bool(R.m(exp, a, metric, variant=variant) * (1.0 + cmp.MARGIN)
                <= R.m(exp, b, metric, variant=variant))


def _only_transients(R, exp):
    rest = [R.m(exp, c, 'steady_tnss_hz') for c in ('SC3', 'SC7')]
    return all(math.isfinite(x) and x < QUIET_HZ for x in rest)


def _c16_under(ctx, R, variant):
    """Return (holds, text) of C16 for a master-force-loop variant (None, None if not run)."""
    c16 = next(c for c in ctx.comparisons if c.id == 'C16')
    exp = 'E7' if variant == 'default' else 'E7F'
    if not R.has(exp, 'MBC7', variant):
        return None, None

    def get(e, ctrl, metric, param=None):
        return R.m(exp, ctrl, metric, param, variant)
    try:
        ok, text = c16.evaluate(get)
        return bool(ok), text
    except (KeyError, ZeroDivisionError):
        return None, None


def _tuning(ctx, R):
    sc = ctx.sc_params.get('sc', {})
    out = {'epsilon': sc.get('epsilon'), 'beta': sc.get('beta'), 'source': ctx.sc_source,
           'ran': bool(ctx.plan.tune and ctx.results.has('TUNE', 'MBC3', 'default', None)),
           'eps_grid': list(sctune.EPS_GRID), 'beta_grid': list(sctune.BETA_GRID),
           'seeds': list(sctune.SEEDS), 'j_max': sctune.J_MAX,
           'limit_cycle_hz': sctune.LIMIT_CYCLE_HZ, 'min_beta_ratio': sctune.MIN_BETA_RATIO,
           'rest_limits': dict(sctune.REST_LIMITS)}
    if not out['ran']:
        return out
    t = sctune.evaluate(lambda c, p, m: ctx.results.mean('TUNE', c, m, p))
    b = t['best']
    ok = [r for r in t['rows'] if r['J'] <= sctune.J_MAX] or t['rows']
    per_eps = []
    for e in sctune.EPS_GRID:
        rs = [r for r in t['rows'] if r['epsilon'] == e]
        if rs:
            bb = min(rs, key=lambda r: r['J'])
            per_eps.append({'epsilon': e, 'rms_sc3_mm': rs[0]['rms_sc3_mm'],
                            'tnss_sc3_hz': rs[0]['tnss_sc3_hz'],
                            'steady_tnss_sc3_hz': rs[0]['steady_tnss_sc3_hz'],
                            'beta': bb['beta'], 'rms_sc7_mm': bb['rms_sc7_mm'],
                            'tnss_sc7_hz': bb['tnss_sc7_hz'], 'J': bb['J']})
    out.update({
        'best': b, 'criterion': t['criterion'], 'rms_mbc_mm': t['rms_mbc_mm'],
        'n_within_2pct': t['n_within_2pct'], 'n_points': t['n_points'],
        'matches_used': sc.get('epsilon') == b['epsilon'] and sc.get('beta') == b['beta'],
        'ok_eps_range': [min(r['epsilon'] for r in ok), max(r['epsilon'] for r in ok)],
        'ok_sc3_tnss_range': [min(r['tnss_sc3_hz'] for r in ok),
                              max(r['tnss_sc3_hz'] for r in ok)],
        'n_stage1': t['n_stage1'], 'n_stage2': t['n_stage2'], 'rest_text': sctune.REST_TEXT,
        'per_eps': per_eps,
    })
    return out


def _why(ctx, R):
    """Return the numbers the explanations of the failing comparisons derive."""
    eps = _sc_eps(ctx)
    w = SCParams().omega
    out = {'eps_band_mm': 1e3 * eps / w ** 2,
           'only_transients': {e: _only_transients(R, e) for e in ('E1', 'E3')}}
    out['e1_ratio'] = {c: R.m('E1', c, 'tnss_hz') / paper.TABLE_VI[c]['tnss_hz']
                       for c in POSITION_CONTROLLERS}
    out['C5_lower'] = [[s, m, _lower(R, 'E2', 'steady_rms_mm', s, m)]
                       for s, m in (('SC3', 'MBC3'), ('SC7', 'MBC7'))]
    out['C6_lower'] = [[m, s, _lower(R, 'E2', 'steady_tnss_hz', m, s)]
                       for m, s in (('MBC3', 'SC3'), ('MBC7', 'SC7'))]
    s3e2, s3e1 = R.m('E2', 'SC3', 'steady_tnss_hz'), R.m('E1', 'SC3', 'steady_tnss_hz')
    out['C6_sc3_rest_only_e2'] = bool(s3e2 > sctune.LIMIT_CYCLE_HZ >= s3e1)
    out['C6_sc7_below_mbc7'] = bool(R.m('E2', 'SC7', 'steady_tnss_hz')
                                    < R.m('E2', 'MBC7', 'steady_tnss_hz'))
    chain = ('MBC7', 'MBC3', 'SC7', 'SC3')
    links = [[a, b, _lower(R, 'E3', 'tnss_hz', a, b)] for a, b in zip(chain, chain[1:])]
    out['C9_links'] = links
    out['C9_stage2'] = any(not ok for _, _, ok in links[1:])
    model = ActuatorModel(RigParams())
    pp = PlantParams()
    act = model.evaluate(0.0, 0.0, 0.0, *initial_pressures(RigParams(), pp))
    out['gamma2'] = act.b2 / (act.b2 + act.b4)
    fr = ctx.plan.e5_freqs
    out['C14_rms_not_below'] = [x for x in fr if R.m('E5', 'MBC7', 'rms_mm', x)
                                >= R.m('E5', 'MBC3', 'rms_mm', x)]
    out['C14_tnss_not_below'] = [x for x in fr if R.m('E5', 'MBC7', 'tnss_hz', x)
                                 >= R.m('E5', 'MBC3', 'tnss_hz', x)]
    out['C14_low_freqs'] = [x for x in fr if x <= LOW_FREQ_HZ]
    load = ctx.plan.e6_loads[-1]
    out['C15'] = {'freq': ctx.plan.e6_freqs[len(ctx.plan.e6_freqs) // 2], 'load': load,
                  'weight_n': GRAVITY * load, 'bias': GRAVITY * load / RigParams().mass,
                  'variants': [ACCEL_VARIANT] + list(LOAD_VARIANTS)}
    c16 = {k: change(R.m('E7', 'MBC3', k), R.m('E7', 'MBC7', k))
           for k in ('total_switches', 'master_switches', 'slave_switches', 'position_rms_mm')}
    hs = 'lc_hand_still'
    still = {'variant': hs, 'ran': R.has('E7F', 'MBC7', hs)}
    if still['ran']:
        h3, h7 = (R.m('E7F', c, 'slave_switches', variant=hs) for c in MBC)
        q3, q7 = (R.m('E7F', c, 'position_rms_mm', variant=hs) for c in MBC)
        still.update({'silent': R.m('E7F', 'MBC3', 'slave_switches', variant=hs) == 0,
                      'slave_change': change(h3, h7), 'rms_change': change(q3, q7),
                      'c16_holds': _c16_under(ctx, R, hs)[0]})
    c16['hand_still'] = still
    force = {}
    for v in ['pressures'] + [x for x in ctx.plan.force_variants if x.startswith('lc_')]:
        ok, text = _c16_under(ctx, R, v)
        if ok is not None:
            force[v] = {'holds': ok, 'measured': text}
    c16['force_variants'] = force
    c16['force_order'] = list(force)
    c16['holds_under_force'] = [v for v in ctx.plan.force_variants
                                if _c16_under(ctx, R, v)[0]]
    out['C16'] = c16
    return out


def _inv_a(ctx, R):
    src = EstimatorParams().acceleration_source
    other = ACCEL_OTHER if src == ACCEL_DEFAULT else ACCEL_DEFAULT
    dn, on = sensing.estimate_noise(src), sensing.estimate_noise(other)

    def tn(c, v='default'):
        return R.m('E1', c, 'tnss_hz', variant=v)
    variants = ['default'] + list(ctx.plan.variants) + list(ctx.plan.sc_variants)
    variants = [v for v in variants if R.has('E1', 'SC7', v)]
    ratio = {v: {c: tn(c, v) / paper.TABLE_VI[c]['tnss_hz'] for c in POSITION_CONTROLLERS}
             for v in variants}
    mbc_change = {v: {c: change(tn(c), tn(c, v)) for c in MBC} for v in variants}
    near = all(1 / NEAR_FACTOR <= ratio['default'][c] <= NEAR_FACTOR for c in MBC) \
        if 'default' in ratio else False
    near_v = [v for v in ctx.plan.variants if v in ratio
              and all(1 / NEAR_FACTOR <= ratio[v][c] <= NEAR_FACTOR for c in MBC)]
    return {'variants': variants, 'ratio': ratio, 'mbc_change': mbc_change, 'near': near,
            'near_variants': near_v, 'near_factor': NEAR_FACTOR, 'source': src,
            'other': other, 'source_text': ACCEL_TEXT[src], 'other_text': ACCEL_TEXT[other],
            'noise': {'default': dn, 'other': on},
            'u_noise': {'default': dn['u_hat'] / dn['b6'], 'other': on['u_hat'] / on['b6']},
            'sc_alt': [v for v in SC_VARIANTS if R.has('E1', 'SC7', v)]}


def _inv_b(ctx, R):
    quantum = {m: forceloop.force_quantum(m)[0] for m in QUANTUM_MODES}
    cp = R.m('E7F', 'MBC3', 'master_cycle_hz', variant='pressures')
    cl = R.m('E7', 'MBC3', 'master_cycle_hz')
    cycles = [cl if math.isfinite(cl) else CYCLE_FALLBACK_HZ['load_cell'],
              cp if math.isfinite(cp) else CYCLE_FALLBACK_HZ['pressures']]
    freqs = list(GAIN_FREQS_HZ) + cycles
    gains = forceloop.surface_gain(freqs)
    f = ForceParams()
    w_c = 2 * math.pi * f.filter_cutoff

    def sw(v, c='MBC3'):
        return R.m('E7' if v == 'default' else 'E7F', c, 'master_switches', variant=v)

    def ch(v, base):
        return change(sw(base), sw(v))

    def big(base, *vs, tol=BIG_CHANGE):
        """Tell whether a variant changes the master's switches by tol or more."""
        b = finite(sw(base))
        for v in vs:
            x = finite(sw(v))
            if b is None or x is None:
                continue
            if (x != b) if b == 0 else abs(x / b - 1) >= tol:
                return True
        return False
    variants = ['default'] + list(ctx.plan.force_variants)
    switches = {v: {c: sw(v, c) for c in MBC} for v in variants}
    changes = {v: {'pressures': ch(v, 'pressures'), 'default': ch(v, 'default')}
               for v in variants}
    table = []
    for v in variants:
        exp = 'E7' if v == 'default' else 'E7F'
        if R.has(exp, 'MBC7', v):
            table.append({'variant': v, 'exp': exp, 'c16': _c16_under(ctx, R, v)[0]})
    ran = R.has('E7F', 'MBC7', 'pressures')
    out = {'ran': ran, 'quantum': {f'M{k}': v for k, v in quantum.items()},
           'cycle_pressures_hz': cp, 'cycle_load_cell_hz': cl, 'gain_freqs': freqs,
           'gains': [float(g) for g in gains], 'gain_limit': (w_c / f.omega) ** 2,
           'switches': switches, 'changes': changes, 'table': table,
           'duration_s': SCENARIOS['E7'].duration,
           'hand_coupled_mass': load_scenario('E7').build('master_plant').coupled_mass,
           'full_mode_pct': 100 * R.m('E7F', 'MBC3', 'master_full_mode_fraction',
                                      variant='pressures')}
    if ran:
        out.update({
            'lag_matters_p': big('pressures', 'p_filter_5hz', 'p_filter_20hz'),
            'lag_matters_lc': big('default', 'lc_filter_5hz', 'lc_filter_20hz'),
            'matters': {k: big('pressures', f'p_{k}', tol=CAUSE_CHANGE)
                        for k in ('no_noise', 'ideal_valves', 'hand_stiff')},
        })
    return out


def _inv_c(ctx, R):
    rows = []
    plan = ctx.plan

    def pair(exp, a, b, metric='tnss_hz', param=None, variant='default', label=None):
        x, y = R.m(exp, a, metric, param, variant), R.m(exp, b, metric, param, variant)
        if math.isfinite(x) and math.isfinite(y):
            rows.append({'scenario': label or exp, 'laws': f'{a} / {b}', 'a': x, 'b': y,
                         'change': change(x, y), 'word': 'yes' if y < x else 'no'})
    for exp in ('E1', 'E2', 'E3'):
        for a, b in (('SC3', 'SC7'), ('MBC3', 'MBC7')):
            pair(exp, a, b)
            if exp == 'E2':
                pair(exp, a, b, 'steady_tnss_hz', label='E2 at rest')
    for m in plan.e4_masses:
        pair('E4', 'MBC3', 'MBC7', param=m, label=f'E4 {m:g} kg')

    def count(exp, params, label):
        n = sum(R.m(exp, 'MBC7', 'tnss_hz', p) < R.m(exp, 'MBC3', 'tnss_hz', p) for p in params)
        word = 'yes' if n == len(params) else ('mostly' if n > 0.5 * len(params) else 'no')
        rows.append({'scenario': label, 'laws': 'MBC3 / MBC7', 'a': None, 'b': None,
                     'lower_at': [int(n), len(params)], 'word': word})
    if R.has('E5', 'MBC7', param=plan.e5_freqs[0]):
        count('E5', plan.e5_freqs, 'E5')
    if R.has('E6', 'MBC7', param=(plan.e6_loads[0], plan.e6_freqs[0])):
        for load in plan.e6_loads:
            count('E6', [(load, x) for x in plan.e6_freqs], f'E6 {load:g} kg')
    for k, label in (('total_switches', 'E7 both'), ('master_switches', 'E7 master'),
                     ('slave_switches', 'E7 slave')):
        pair('E7', 'MBC3', 'MBC7', k, label=label)
        if R.has('E7F', 'MBC7', 'pressures'):
            pair('E7F', 'MBC3', 'MBC7', k, variant='pressures', label=f'{label} (pressure law)')

    def fam(laws, word):
        return [r['scenario'] for r in rows if r['laws'] == laws and r['word'] == word]
    low = [r['scenario'] for r in rows if r['laws'] == 'SC3 / SC7'
           and max(r['a'], r['b']) < QUIET_HZ]
    return {'rows': rows, 'sc_less': fam('SC3 / SC7', 'yes'), 'sc_more': fam('SC3 / SC7', 'no'),
            'mbc_less': fam('MBC3 / MBC7', 'yes'), 'mbc_mostly': fam('MBC3 / MBC7', 'mostly'),
            'mbc_more': fam('MBC3 / MBC7', 'no'), 'sc_quiet': low,
            'mbc_fewer': fam('MBC3 / MBC7', 'yes') + [f'{s} (mostly)' for s in
                                                      fam('MBC3 / MBC7', 'mostly')]}


def _inv_d(ctx):
    v = ACCEL_VARIANT
    if v not in ctx.verdicts:
        return {'ran': False}
    base, alt = ctx.verdicts['default'], ctx.verdicts[v]
    cids = [c.id for c in ctx.comparisons if c.id in base and c.id in alt]
    return {'ran': bool(cids), 'variant': v, 'cids': cids,
            'n_default': sum(bool(base[c][0]) for c in cids),
            'n_variant': sum(bool(alt[c][0]) for c in cids),
            'only_default': [c for c in cids if base[c][0] and not alt[c][0]],
            'only_variant': [c for c in cids if alt[c][0] and not base[c][0]]}


ABLATION_TABLES = (
    ('E1', 'tnss_hz', 'E1 TNSS (Hz)', 1),
    ('E1', 'rms_mm', 'E1 RMS (mm)', 2),
    ('E2', 'steady_rms_mm', 'E2 steady RMS (mm)', 2),
    ('E2', 'steady_tnss_hz', 'E2 steady TNSS (Hz)', 1),
    ('E2', 'transient_tnss_hz', 'E2 transient TNSS (Hz)', 0),
    ('E2', 'transient_overshoot_mm', 'E2 overshoot (mm)', 2),
    ('E3', 'tnss_hz', 'E3 TNSS (Hz)', 1),
)


def _ablation_section(ctx, R):
    variants = [v for v in ctx.verdicts if v != 'default']
    own = [v for v in variants if v not in LOAD_VARIANTS]
    plant = [v for v in own if v not in SC_VARIANTS]
    tables = [{'exp': exp, 'metric': metric, 'label': label, 'nd': nd,
               'variants': [v for v in ['default'] + own if R.has(exp, 'SC3', v)]}
              for exp, metric, label, nd in ABLATION_TABLES]
    return {'variants': variants, 'tables': tables,
            'e7_variants': ['default'] + [x for x in plant if R.has('E7', 'MBC7', x)],
            'load_variants': list(LOAD_VARIANTS)}


def build(ctx, figures=None):
    """Return the facts of a reproduction (JSON-safe; reproduction.json)."""
    R = Means(ctx)
    comps, ablations, measured = _comparisons(ctx)
    metrics, variant_metrics = _metrics(ctx)
    tuning = _tuning(ctx, R)
    out = {
        'format': FORMAT, 'generated_by': 'pneumatic_reproduce', 'plan': ctx.plan.name,
        'command': ctx.command, 'date': ctx.date, 'commit': ctx.commit,
        'seeds': list(ctx.plan.seeds), 'runs': sum(len(v) for v in ctx.results.data.values()),
        'run_wall_s': round(ctx.run_wall_s, 1), 'sc_params': ctx.sc_params.get('sc', {}),
        'sc_source': ctx.sc_source, 'comparisons': comps, 'ablations': ablations,
        'ablation_measured': measured, 'metrics': metrics, 'ablation_metrics': variant_metrics,
        'seed_ranges': _seed_ranges(ctx), 'context': _context(ctx), 'params': _params(ctx),
        'rules': cmp.rules(), 'paper': _paper(), 'scenarios': _scenarios(),
        'variants': _variants(), 'summary': _summary(ctx, comps),
        'split': {'band_fraction': BAND_FRACTION, 'hold_s': HOLD_S,
                  'ramp_settle_s': RAMP_SETTLE_S, 'quiet_hz': QUIET_HZ,
                  'vibration_cutoff_hz': VIBRATION_CUTOFF_HZ},
        'tuning': tuning, 'why': _why(ctx, R), 'inv_a': _inv_a(ctx, R), 'inv_b': _inv_b(ctx, R),
        'inv_c': _inv_c(ctx, R), 'inv_d': _inv_d(ctx),
        'ablation_section': _ablation_section(ctx, R),
        'e7_change': {k: change(R.m('E7', 'MBC3', k), R.m('E7', 'MBC7', k)) for k in E7_KEYS},
        'figures': dict(figures or {}),
    }
    if tuning['ran']:   # format 1's summary of the scan, kept
        out['sc_tuning'] = {k: tuning[k]
                            for k in ('best', 'criterion', 'rms_mbc_mm', 'n_within_2pct')}
    return json_safe(out)
