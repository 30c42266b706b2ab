"""
One offline run of the reproduction as a picklable job, and the worker that runs it.

A :class:`Job` names a scenario (E1..E7), a controller, a seed, parameter-group
overrides, an optional reference override (E5/E6 frequency), a plant variant (a name
of analysis.ablations.PLANT_VARIANTS, the class the runner builds instead of the
default plant: ``core.loop.experiment.run(..., factories=...)``) and whether the
per-sample traces are wanted back (for the figures).  :func:`run_job` runs it with
the core runner and returns plain metrics (analysis.metrics: position
metrics of the measured position plus their ``true_*`` twins, as the runner scores),
plus diagnostics of the master force loop for teleoperation runs.
"""

from dataclasses import dataclass, field
import json
import time

import numpy as np

from .ablations import PLANT_VARIANTS
from .metrics import view_metrics
from .plots import active_modes
from .runview import from_result
from ..core.experiments import metrics as cm
from ..core.experiments.scenarios import load_scenario
from ..core.loop import experiment as core_experiment


@dataclass(frozen=True)
class Job:
    """What to run; ``key`` identifies the result."""

    key: tuple
    scenario: str
    controller: str
    seed: int = 0
    overrides: str = '{}'          # JSON of {group: {name: value}}
    reference: str = ''            # JSON of a make_reference() spec, '' = the scenario's
    plant_variant: str = ''      # a key of PLANT_VARIANTS, '' = the default plant
    trace: bool = False
    extra: dict = field(default_factory=dict, compare=False, hash=False)


def make_job(key, scenario, controller, seed=0, overrides=None, reference=None,
             plant_variant='', trace=False):
    """Build a Job with its overrides and reference serialised (hashable, picklable)."""
    return Job(tuple(key), scenario, controller, int(seed),
               json.dumps(overrides or {}, sort_keys=True),
               json.dumps(reference, sort_keys=True) if reference else '', plant_variant,
               trace)


def build_scenario(job):
    """Return the core Scenario of a job."""
    sc = load_scenario(job.scenario).with_overrides(json.loads(job.overrides))
    if job.reference:
        sc.reference = json.loads(job.reference)
    for ns in (None, '/master', '/slave'):
        sc.groups(ns)
    return sc


#: E4's ramp RMS leaves out this long (s) after each return jump and after the start.
RAMP_SETTLE_S = 0.5


def e4_ramp_rms_mm(view, settle=RAMP_SETTLE_S):
    """RMS error (mm) on the sawtooth ramps, leaving out ``settle`` s after each return."""
    act = view.main
    y, yd, t = act.position(), act.ref[:, 0], act.t
    jumps = np.flatnonzero(np.abs(np.diff(yd)) > 1e-3) + 1
    keep = np.ones(len(t), dtype=bool)
    for j in jumps:
        keep &= ~((t >= t[j]) & (t < t[j] + settle))
    keep &= t >= settle   # the start is a step from rest too
    return cm.rms((y - yd)[keep]) * 1e3


def pulse_metrics(act, slots=5):
    """
    Describe the valve activity per 10 ms window (a PWM period of MBC).

    ``active_window_hz``: windows per second in which a valve is open at all;
    ``switches_per_active_window``: valve switches per such window.  7 modes may
    switch more often than 3 with fewer switches each (one valve per half mode).
    """
    v = np.asarray(act.valves, dtype=np.int16)
    n = (len(v) // slots) * slots
    if n == 0:
        return {}
    sw = np.concatenate([[0], np.abs(np.diff(v, axis=0)).sum(axis=1)])[:n]
    opened = v[:n].any(axis=1).reshape(-1, slots).any(axis=1)
    per = sw.reshape(-1, slots).sum(axis=1)
    dur = n * act.dt
    active = int(opened.sum())
    return {'active_window_hz': active / dur,
            'switches_per_active_window': float(per[opened].mean()) if active else 0.0}


def master_diagnostics(view):
    """Describe the master force loop: modes, run lengths and the fast tau oscillation."""
    m = view.actuators['master']
    modes = active_modes(m.valves)
    change = np.flatnonzero(np.diff(modes)) + 1
    runs = np.diff(np.concatenate([[0], change, [len(modes)]]))
    dt = m.dt
    tau = np.asarray(m.tau, dtype=float)
    k = max(1, int(round(0.05 / dt)))
    smooth = np.convolve(tau, np.ones(k) / k, mode='same')
    fast = tau - smooth
    spec = np.abs(np.fft.rfft(fast - fast.mean()))
    freqs = np.fft.rfftfreq(len(fast), dt)
    band = freqs > 20.0
    peak = float(freqs[band][np.argmax(spec[band])]) if band.any() else float('nan')
    s = m.state[:, 1] if m.state is not None else np.zeros(m.n)
    y = np.asarray(m.position(), dtype=float)
    y_fast = y - np.convolve(y, np.ones(k) / k, mode='same')
    return {
        'master_full_mode_fraction': float(np.isin(modes, (6, 7)).mean()),
        'master_half_mode_fraction': float(np.isin(modes, (2, 3, 4, 5)).mean()),
        'master_m1_fraction': float((modes == 1).mean()),
        'master_median_run_samples': float(np.median(runs)) if len(runs) else float('nan'),
        'master_cycle_hz': peak,
        'master_tau_fast_rms_n': cm.rms(fast),
        'master_s_rms': cm.rms(s),
        'master_y_fast_rms_mm': cm.rms(y_fast[k:-k]) * 1e3 if len(y) > 2 * k else float('nan'),
        'slave_tnss_hz': (cm.total_switches(view.actuators['slave'].valves)
                          / (m.n * dt)),
    }


def run_job(job):
    """Run a job; return {'key', 'metrics', 'wall_s', 'view' (if trace)}."""
    t0 = time.perf_counter()
    sc = build_scenario(job)
    factories = ({'plant_sim': PLANT_VARIANTS[job.plant_variant]} if job.plant_variant
                 else None)
    result = core_experiment.run(sc, job.controller, job.seed, factories=factories)
    view = from_result(result, sc)
    metrics = view_metrics(view, true=True)
    if sc.kind == 'teleop':
        metrics.update(master_diagnostics(view))
    else:
        metrics.update(pulse_metrics(view.main))
        if job.scenario == 'E4':
            metrics['ramp_rms_mm'] = e4_ramp_rms_mm(view)
    metrics = {k: v for k, v in metrics.items() if not isinstance(v, str)}
    out = {'key': job.key, 'metrics': metrics, 'wall_s': time.perf_counter() - t0}
    if job.trace:
        out['view'] = view
    return out
