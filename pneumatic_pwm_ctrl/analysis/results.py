"""
Results of a reproduction: per-seed metrics by key, seed means, and the job pool.

The pool runs :func:`pneumatic_pwm_ctrl.analysis.jobs.run_job` through the package's
one executor interface (core/loop/executors.py: local worker processes, ``fork`` where
available so the compiled plant kernel is loaded once per worker, or a Dask cluster),
longest jobs first, and reports progress on stderr.
"""

from collections import defaultdict
import math
import os
import sys
import time

import numpy as np

from .jobs import run_job
from .plan import cost
from ..core.loop.executors import make_executor


class Results:
    """Metrics by (experiment, controller, variant, param) and seed; traces by key."""

    def __init__(self):
        self.data = defaultdict(dict)
        self.views = {}
        self.wall = 0.0
        #: variant -> variant whose runs stand in for the ones it does not have
        self.fallback = {}

    def add(self, out):
        """Store one run_job output."""
        exp, ctrl, variant, param, seed = out['key']
        self.data[(exp, ctrl, variant, param)][seed] = out['metrics']
        self.wall += out['wall_s']
        if 'view' in out:
            self.views[out['key']] = out['view']

    def has(self, exp, ctrl, variant='default', param=None):
        """Tell whether a run exists."""
        return self._key(exp, ctrl, variant, param) in self.data

    def _key(self, exp, ctrl, variant, param):
        if exp == 'E6' and param is not None and param[0] == 0.0:
            exp, param = 'E5', param[1]   # no load on the pulley = E5
        key = (exp, ctrl, variant, param)
        if key not in self.data and variant in self.fallback:
            key = (exp, ctrl, self.fallback[variant], param)
        return key

    def values(self, exp, ctrl, metric, param=None, variant='default'):
        """Return the per-seed values of a metric (seed order), NaN where missing."""
        runs = self.data.get(self._key(exp, ctrl, variant, param), {})
        out = []
        for s in sorted(runs):
            v = runs[s].get(metric)
            out.append(float('nan') if v is None else float(v))
        return out

    def seeds(self, exp, ctrl, param=None, variant='default'):
        """Return the seeds of a run key."""
        return sorted(self.data.get(self._key(exp, ctrl, variant, param), {}))

    def mean(self, exp, ctrl, metric, param=None, variant='default', seed=None):
        """Return the seed mean of a metric (or one seed's value)."""
        runs = self.data.get(self._key(exp, ctrl, variant, param))
        if not runs:
            raise KeyError((exp, ctrl, variant, param))
        if seed is not None:
            v = runs[seed].get(metric)
            return float('nan') if v is None else float(v)
        vals = [runs[s].get(metric) for s in runs]
        vals = [float(v) for v in vals if v is not None and math.isfinite(float(v))]
        return float(np.mean(vals)) if vals else float('nan')

    def getter(self, variant='default', seed=None):
        """Return get(exp, ctrl, metric, param=None) for the comparisons."""
        def get(exp, ctrl, metric, param=None):
            return self.mean(exp, ctrl, metric, param, variant, seed)
        return get


def _log(msg):
    print(f'[reproduce] {msg}', file=sys.stderr, flush=True)


def _run_one(job, _shared):
    return run_job(job)


def run_jobs(jobs, workers=None, quiet=False, executor=None):
    """Run jobs on ``executor`` (default: a local pool of ``workers`` processes)."""
    workers = workers or min(2, os.cpu_count() or 1)
    ex = executor or make_executor(workers)
    results = Results()
    order = sorted(jobs, key=cost, reverse=True)
    t0 = time.perf_counter()
    last = t0
    if not quiet:
        _log(f'{len(order)} runs on {ex.workers} worker(s)')
    try:
        done = 0
        for i, out in ex.as_completed(_run_one, order):
            results.add(out)
            done += 1
            last = _progress(done, len(order), t0, last, quiet, order[i])
    finally:
        if executor is None:
            ex.close()
    return results, time.perf_counter() - t0


def _progress(done, total, t0, last, quiet, job):
    now = time.perf_counter()
    if quiet or (now - last < 2.0 and done != total):
        return last
    el = now - t0
    eta = el / done * (total - done)
    k = job.key
    _log(f'{done}/{total} runs ({100 * done / total:4.1f} %), {el:6.1f} s elapsed, '
         f'~{eta:5.0f} s left; last: {k[0]} {k[1]} {k[2]} param={k[3]} seed {k[4]}')
    return now
