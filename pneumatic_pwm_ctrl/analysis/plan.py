"""
What the reproduction runs: the experiment grid, the seeds, the ablations.

Keys of the results are ``(experiment, controller, variant, param, seed)``:
``param`` is None (E1-E3, E7), the real mass (E4), the frequency (E5) or
(load kg, frequency) (E6); ``variant`` names an ablation (``default`` = the rig).
``E7F`` holds the master-force-loop variants of E7 and ``TUNE`` the SC threshold scan.
"""

from dataclasses import dataclass

from . import sctune
from .ablations import FORCE_VARIANTS, LOAD_VARIANTS, SC_VARIANTS, SWEEP_VARIANTS, VARIANTS
from .jobs import make_job
from ..core.laws.registry import law, PAPER_POSITION_LAWS

POSITION_CONTROLLERS = PAPER_POSITION_LAWS
MBC = ('MBC3', 'MBC7')
E5_FREQS = (0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0)
E6_FREQS = (0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5)
E6_LOADS = (0.5, 1.0)
E4_MASSES = (0.9, 1.4, 1.9)
SINE_AMPLITUDE = 0.02
TRACE_E5_FREQ = 1.5


@dataclass
class Plan:
    """One reproduction: experiments, seeds, grids, ablations, tuning."""

    name: str
    experiments: tuple
    seeds: tuple = (0, 1, 2)
    e5_freqs: tuple = E5_FREQS
    e6_freqs: tuple = E6_FREQS
    e6_loads: tuple = E6_LOADS
    e4_masses: tuple = E4_MASSES
    variants: tuple = ()
    variant_experiments: tuple = ('E1', 'E2', 'E3', 'E7')
    variant_seeds: tuple = (0, 1)
    sweep_variants: tuple = ()
    sweep_experiments: tuple = ('E4', 'E5', 'E6')
    sweep_seeds: tuple = (0,)
    force_variants: tuple = ()
    sc_variants: tuple = ()
    load_variants: tuple = ()
    tune: bool = False


FULL = Plan('full', ('E1', 'E2', 'E3', 'E4', 'E5', 'E6', 'E7'),
            variants=tuple(v for v in VARIANTS if v != 'default'),
            sweep_variants=SWEEP_VARIANTS,
            force_variants=tuple(v for v in FORCE_VARIANTS if v != 'default'),
            sc_variants=tuple(SC_VARIANTS), load_variants=tuple(LOAD_VARIANTS), tune=True)
QUICK = Plan('quick', ('E1', 'E3', 'E7'))
#: Every experiment, ablation and the scan on one seed and thinned E5/E6 grids: renders
#: every section of the full report at a fraction of its cost (a check of the report,
#: not a reproduction: its verdicts are those of one seed).  Its E6 frequencies are E5's
#: (the unloaded reference) and include the E5 trace's.
SMOKE = Plan('smoke', FULL.experiments, seeds=(0,), e5_freqs=E5_FREQS[::3],
             e6_freqs=E6_FREQS[::3], variants=FULL.variants, variant_seeds=(0,),
             sweep_variants=FULL.sweep_variants, force_variants=FULL.force_variants,
             sc_variants=FULL.sc_variants, load_variants=FULL.load_variants, tune=True)
PLANS = {p.name: p for p in (FULL, QUICK, SMOKE)}


def _sine(f):
    return {'kind': 'sine', 'amplitude': SINE_AMPLITUDE, 'frequency': float(f)}


def _merge(a, b):
    out = {g: dict(v) for g, v in (a or {}).items()}
    for g, v in (b or {}).items():
        out.setdefault(g, {}).update(v)
    return out


def experiment_jobs(exp, variant, overrides, pv, seeds, plan, sc_overrides, trace,
                    controllers=POSITION_CONTROLLERS):
    """Return the jobs of one experiment under one variant (``pv``: its plant variant)."""
    out = []
    for s in seeds:
        tr = trace and s == seeds[0]
        if exp in ('E1', 'E2', 'E3'):
            for c in controllers:
                ov = _merge(overrides, sc_overrides if law(c).family == 'SC' else None)
                out.append(make_job((exp, c, variant, None, s), exp, c, s, ov, None, pv, tr))
        elif exp == 'E4':
            for c in MBC:
                for m in plan.e4_masses:
                    ov = _merge(overrides, {'rig': {'mass': m}})
                    out.append(make_job((exp, c, variant, m, s), exp, c, s, ov, None, pv, tr))
        elif exp == 'E5':
            for c in MBC:
                for f in plan.e5_freqs:
                    out.append(make_job((exp, c, variant, f, s), 'E5', c, s, overrides,
                                        _sine(f), pv, tr and f == TRACE_E5_FREQ))
        elif exp == 'E6':
            for c in MBC:
                for load in plan.e6_loads:
                    ov = _merge(overrides, {'plant': {'load_mass': load}})
                    for f in plan.e6_freqs:
                        out.append(make_job((exp, c, variant, (load, f), s), 'E6', c, s, ov,
                                            _sine(f), pv, False))
        elif exp == 'E7':
            for c in MBC:
                out.append(make_job((exp, c, variant, None, s), 'E7', c, s, overrides, None,
                                    pv, tr))
        else:
            raise ValueError(f'unknown experiment {exp}')
    return out


def build_jobs(plan, sc_overrides=None):
    """Return every Job of a plan."""
    jobs = []
    for exp in plan.experiments:
        jobs += experiment_jobs(exp, 'default', {}, '', plan.seeds, plan, sc_overrides, True)
    for v in plan.variants:
        _, ov, pv = VARIANTS[v]
        for exp in plan.variant_experiments:
            jobs += experiment_jobs(exp, v, ov, pv, plan.variant_seeds, plan, sc_overrides,
                                    False)
    for v in plan.sweep_variants:
        _, ov, pv = VARIANTS[v]
        for exp in plan.sweep_experiments:
            jobs += experiment_jobs(exp, v, ov, pv, plan.sweep_seeds, plan, sc_overrides,
                                    False)
    for v in plan.sc_variants:
        _, sc_ov = SC_VARIANTS[v]
        for exp in ('E1', 'E2', 'E3'):
            jobs += experiment_jobs(exp, v, {}, '', plan.variant_seeds, plan, sc_ov, False,
                                    ('SC3', 'SC7'))
    for v in plan.load_variants:
        _, ov, pv = LOAD_VARIANTS[v]
        jobs += experiment_jobs('E6', v, ov, pv, plan.sweep_seeds, plan, sc_overrides, False)
    for v in plan.force_variants:
        _, ov, pv = FORCE_VARIANTS[v]
        for s in plan.variant_seeds:
            for c in MBC:
                jobs.append(make_job(('E7F', c, v, None, s), 'E7', c, s, ov, None, pv,
                                     s == plan.seeds[0] and v == 'pressures'))
    if plan.tune:
        jobs += sctune.jobs(make_job, plan.seeds)
    return jobs


def cost(job):
    """Return a rough relative run time of a job (for ordering the pool's work)."""
    base = {'E1': 12, 'E2': 50, 'E3': 12, 'E4': 20, 'E5': 10, 'E6': 10, 'E7': 45}
    return base.get(job.scenario, 10)
