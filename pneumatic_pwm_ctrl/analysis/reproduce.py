"""
pneumatic_reproduce: run the paper's experiments E1-E7 and write the comparison report.

    pneumatic_reproduce [--quick] [--out DIR] [--check FILE] [--jobs N]
                        [--sc-params FILE] [--quiet]
    pneumatic_reproduce --render FILE [--out DIR]

Runs E1-E3 for SC3, SC7, MBC3 and MBC7; E4 for MBC3/MBC7 at real mass 0.9/1.4/1.9 kg
(model 1.4 kg); E5 (sine 20 mm, 0.1-3 Hz) and E6 (0.5 and 1 kg on the pulley,
0.1-1.5 Hz) for MBC3/MBC7; E7 (the teleoperation pair, 3 and 7 modes); each with three
sensor-noise seeds, plus the ablations that explain the comparisons that do not hold
and the SC threshold scan.  Runs go to a process pool (``--jobs``, default 2), with
progress on stderr.  Writes DIR/reproduction.md (each of the paper's Tables VI-X and
the E5-E7 figure statements beside the measured values, C1-C16 judged by the rules of
analysis/comparisons.py), DIR/reproduction.json (the facts: every number the report
states, analysis/facts.py) and DIR/figures/*.png; the report's prose is the template
analysis/templates/reproduction.md.j2.  ``--render FILE`` only re-renders
reproduction.md from a reproduction.json (into DIR, default the file's directory):
for a change of the prose, no runs.

``--quick`` runs E1, E3 and E7 only (CI), without ablations or the scan; its default
``--out`` is runs/reproduce_quick.  ``--check FILE`` compares the verdicts with a
committed reproduction.json and exits 1 if a comparison that held there does not
hold now (comparisons this run did not evaluate are skipped).

SC thresholds: ``--sc-params`` (ROS-parameter YAML with an ``sc`` group), else
config/sc_thresholds.yaml of the working directory or of the installed package's
share directory, else the core defaults.

Exit status: 0 done (and the check passed), 1 the check failed, 2 bad arguments.
"""

import argparse
import datetime
import json
import os
import pickle
import subprocess
import sys
import time

from . import comparisons as cmp
from .ablations import LOAD_REFERENCE, LOAD_VARIANTS, SC_VARIANTS
from .plan import build_jobs, PLANS
from .results import run_jobs
from ..core.experiments.scenarios import read_param_yaml
from ..core.params import ParameterError, SCParams

PROG = 'pneumatic_reproduce'
SC_FILE = os.path.join('config', 'sc_thresholds.yaml')


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports an error as one line and exit status 2."""

    def error(self, message):
        """Print 'prog: error: message' and exit 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def build_parser():
    """Return the command-line parser."""
    p = OneLineParser(prog=PROG, description=__doc__.split('\n')[1])
    p.add_argument('--quick', action='store_true', help='E1, E3 and E7 only (CI)')
    p.add_argument('--out', help='output directory (default docs, or runs/reproduce_quick)')
    p.add_argument('--check', metavar='FILE',
                   help='committed reproduction.json: fail if a comparison stops holding')
    p.add_argument('--jobs', type=int, default=None, help='worker processes (default 2)')
    p.add_argument('--dask', metavar='ADDRESS',
                   help='run the jobs on a Dask cluster (scheduler address) instead')
    p.add_argument('--sc-params', metavar='FILE', help='SC thresholds (ROS-parameter YAML)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.add_argument('--render', metavar='FILE',
                   help='only re-render reproduction.md from this reproduction.json')
    p.add_argument('--plan', choices=sorted(PLANS), help=argparse.SUPPRESS)
    p.add_argument('--save-results', metavar='PKL', help=argparse.SUPPRESS)
    p.add_argument('--load-results', metavar='PKL', help=argparse.SUPPRESS)
    return p


def find_sc_params(path=None):
    """Return ({'sc': overrides} for the SC runs, source text)."""
    candidates = [path] if path else [
        SC_FILE, os.path.join(sys.prefix, 'share', 'pneumatic_pwm_ctrl', SC_FILE)]
    for c in candidates:
        if c and os.path.isfile(c):
            raw = read_param_yaml(c)
            sc = raw.get('sc', {})
            SCParams.from_dict(sc)   # validate
            return {'sc': dict(sc)}, c
        if path:
            raise ParameterError(f'--sc-params {path}: no such file')
    return {}, 'core defaults (core/params.py SCParams)'


def _shown_args(argv):
    """Return argv without the hidden development options (and their values)."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ('--save-results', '--load-results'):
            skip = True
            continue
        if a.startswith(('--save-results=', '--load-results=')):
            continue
        out.append(a)
    return out


def _children_cpu():
    """Return the CPU seconds (user + system) of the finished worker processes."""
    try:
        import resource
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
        return ru.ru_utime + ru.ru_stime
    except (ImportError, OSError):
        return float('nan')


def _load():
    """Return the 1-minute load average of the machine as text ('' if unknown)."""
    try:
        return f'{os.getloadavg()[0]:.1f}'
    except (AttributeError, OSError):
        return ''


def git_commit():
    """Return the short commit of the working directory, or ''."""
    try:
        out = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                             text=True, timeout=10, check=False)
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'],
                               capture_output=True, text=True, timeout=10, check=False)
        if out.returncode == 0:
            return out.stdout.strip() + (' (with local changes)' if dirty.stdout.strip()
                                         else '')
    except (OSError, subprocess.SubprocessError):
        pass
    return ''


def comparison_list(plan):
    """Return the Comparison objects for a plan's grids."""
    return cmp.build(plan.e4_masses, plan.e5_freqs, plan.e6_freqs, (0.0,) + plan.e6_loads)


def evaluate(results, plan, variants=('default',)):
    """
    Return {variant: {cid: (holds, measured)}} for the comparisons that can be run.

    SC threshold variants judge only E1-E3 (C1-C10) and load variants only E6 (C15):
    their other runs are the default's and would repeat its verdicts.
    """
    only = {v: {'E1', 'E2', 'E3'} for v in SC_VARIANTS}
    only.update({v: {'E6'} for v in LOAD_VARIANTS})
    out = {}
    for v in variants:
        get = results.getter(v)
        out[v] = {}
        for c in comparison_list(plan):
            if v in only and c.scenario not in only[v]:
                continue
            try:
                out[v][c.id] = c.evaluate(get)
            except (KeyError, ZeroDivisionError, ValueError):
                continue
    return out


def per_seed(results, plan):
    """Return {cid: [holds per seed]} for the default variant."""
    out = {}
    for c in comparison_list(plan):
        flags = []
        for s in plan.seeds:
            try:
                flags.append(bool(c.evaluate(results.getter('default', s))[0]))
            except (KeyError, ZeroDivisionError, ValueError):
                flags = None
                break
        if flags is not None:
            out[c.id] = flags
    return out


def check(current, expected_path):
    """Return (ok, lines): every comparison that held in the expectation still holds."""
    with open(expected_path) as fh:
        expected = json.load(fh)
    lines, ok = [], True
    for cid, exp in expected.get('comparisons', {}).items():
        cur = current['comparisons'].get(cid)
        if cur is None:
            lines.append(f'{cid}: not evaluated in this run (skipped)')
            continue
        if exp.get('holds') and not cur['holds']:
            ok = False
            lines.append(f'{cid}: REGRESSION - held in {expected_path}, does not hold now: '
                         f'{cur["measured"]}')
        elif exp.get('holds'):
            lines.append(f'{cid}: held and still holds')
        elif cur['holds']:
            lines.append(f'{cid}: did not hold in {expected_path}, holds now')
        else:
            lines.append(f'{cid}: does not hold (as in {expected_path})')
    exp_sc = expected.get('sc_params')
    if exp_sc is not None and exp_sc != current.get('sc_params'):
        lines.append(f'note: SC thresholds differ from the expectation ({exp_sc} vs '
                     f'{current.get("sc_params")})')
    return ok, lines


def render_only(path, out=None):
    """Re-render reproduction.md from a reproduction.json; return the exit status."""
    from . import facts as reproduction_facts, writeup
    try:
        with open(path) as fh:
            data = json.load(fh)
        if data.get('format') != reproduction_facts.FORMAT:
            raise ValueError(f'--render {path}: format {data.get("format")} is not '
                             f'{reproduction_facts.FORMAT}: rerun pneumatic_reproduce')
        out = out or os.path.dirname(path) or '.'
        text = writeup.render(data, writeup.beyond_paper_text(out))
        with open(os.path.join(out, 'reproduction.md'), 'w') as fh:
            fh.write(text)
    except (OSError, ValueError) as exc:
        print(f'{PROG}: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    print(f'[reproduce] wrote {os.path.join(out, "reproduction.md")}', file=sys.stderr)
    return 0


def main(argv=None):
    """Entry point of pneumatic_reproduce."""
    args = build_parser().parse_args(argv)
    if args.render:
        return render_only(args.render, args.out)
    plan = PLANS[args.plan or ('quick' if args.quick else 'full')]
    default_out = os.path.join('runs', f'reproduce_{plan.name}')
    out = args.out or ('docs' if plan.name == 'full' else default_out)
    try:
        sc_overrides, sc_source = find_sc_params(args.sc_params)
        if args.check and not os.path.isfile(args.check):
            raise ParameterError(f'--check {args.check}: no such file')
        if args.jobs is not None and args.jobs < 1:
            raise ParameterError('--jobs must be >= 1')
        os.makedirs(os.path.join(out, 'figures'), exist_ok=True)
    except (ParameterError, OSError, ValueError) as exc:
        print(f'{PROG}: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    load0 = _load()
    if args.load_results:
        with open(args.load_results, 'rb') as fh:
            results, wall, load = pickle.load(fh)
    else:
        jobs = build_jobs(plan, sc_overrides)
        executor = None
        if args.dask:
            from ..core.loop.executors import make_executor
            try:
                executor = make_executor(dask=args.dask)
            except (RuntimeError, OSError, ValueError) as exc:
                print(f'{PROG}: error: --dask {args.dask}: {exc}', file=sys.stderr)
                return 2
        try:
            results, wall = run_jobs(jobs, args.jobs, args.quiet, executor)
        finally:
            if executor is not None:
                executor.close()
        load = f'{load0} at the start, {_load()} at the end; {_children_cpu():.0f} s CPU'
        if args.save_results:
            with open(args.save_results, 'wb') as fh:
                pickle.dump((results, wall, load), fh)
    for v in tuple(SC_VARIANTS) + tuple(LOAD_VARIANTS):
        results.fallback[v] = LOAD_REFERENCE.get(v, 'default')
    from . import writeup
    from .facts import Context
    variants = ('default',) + plan.variants + plan.sc_variants + plan.load_variants
    verdicts = evaluate(results, plan, variants)
    seeds = per_seed(results, plan)
    ctx = Context(
        plan=plan, results=results, verdicts=verdicts, per_seed=seeds,
        comparisons=comparison_list(plan), out=out, sc_params=sc_overrides,
        sc_source=sc_source, run_wall_s=wall, commit=git_commit(),
        date=datetime.datetime.now().strftime('%Y-%m-%d %H:%M'),
        load=load, workers=args.jobs or min(2, os.cpu_count() or 1),
        command=' '.join(['pneumatic_reproduce'] + _shown_args(
            argv if argv is not None else sys.argv[1:])))
    summary = writeup.write_all(ctx)
    if not args.quiet:
        print(f'[reproduce] wrote {os.path.join(out, "reproduction.md")} and '
              f'{os.path.join(out, "reproduction.json")} in '
              f'{time.perf_counter() - t0:.0f} s (runs {wall:.0f} s)', file=sys.stderr)
    held = [c for c in summary['summary']['order'] if summary['comparisons'][c]['holds']]
    print(f'{len(held)} of {len(summary["comparisons"])} comparisons hold: '
          f'{", ".join(held) or "none"}')
    if args.check:
        ok, lines = check(summary, args.check)
        for line in lines:
            print(f'check: {line}')
        if not ok:
            print(f'{PROG}: check failed against {args.check}', file=sys.stderr)
            return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
