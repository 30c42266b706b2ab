"""
pneumatic_bag_report: the paper's metrics of recorded or offline-run bags.

    pneumatic_bag_report BAG [BAG...] [--json] [--csv DIR] [--plot FILE.png]
                         [--t-range T0 T1]

Prints one table, the bags side by side: RMS error (mm and % of the amplitude),
TNSS, total switches, overshoot, the steady-state/transient split of Tables VII-VIII
and, for a teleoperation bag (/master and /slave), the position and force tracking
errors.  ``--json`` prints, for one bag, one object with the keys of
``pneumatic_experiment --json`` (a list of them for several bags); ``--csv DIR``
writes the time series; ``--plot`` draws Fig. 5 (position) or Fig. 15 (teleoperation)
style figures, one column per bag.

The safe-state rows (time, % of the run, trips, first trip; per actuator) come from
controller_state's ``fault`` field; a run over 1 % in a safe state is flagged as not a
control result (``control_result`` false, as ``pneumatic_experiment`` exits 3).

Everything is computed from the bag alone.  The amplitude for the RMS % comes from
the stored parameters (``scenario.amplitude``, else the named scenario E1..E6, else
the scenario file named if it is still there), else from the reference (median step,
or half the range of a smooth one).  The position in a bag is the MEASURED one, and
so is the position the runner's metrics of the same name score (core.experiments.metrics: one
name, one meaning); the runner's ``true_*`` keys of the simulator's true position have
no bag counterpart.  A bag cut short is reported as far as it goes and says so.

Exit status: 0 reported, 2 a path is not a bag or bad arguments (one line each).
"""

import argparse
import csv
import json
import math
import os
import sys

import numpy as np

from .metrics import clean, POSITION_KEYS, RUNNER_KEYS, SPLIT_KEYS, TELEOP_KEYS, view_metrics
from .runview import from_bag
from ..bag.reader import BagError
from ..core.experiments.metrics import SAFE_STATE_LIMIT_PERCENT

PROG = 'pneumatic_bag_report'

#: (key, label, format) rows of the printed table.
POSITION_ROWS = (
    ('rms_mm', 'RMS error (mm)', '.3f'),
    ('rms_percent', 'RMS error (% of amplitude)', '.2f'),
    ('tnss_hz', 'TNSS (Hz)', '.1f'),
    ('total_switches', 'total switches', 'd'),
    ('overshoot_mm', 'mean overshoot (mm)', '.3f'),
    ('max_overshoot_mm', 'max overshoot (mm)', '.3f'),
    ('steady_rms_mm', 'steady RMS (mm)', '.3f'),
    ('steady_mean_abs_mm', 'steady mean |e| (mm)', '.3f'),
    ('steady_oscillation_mm', 'steady oscillation (mm)', '.3f'),
    ('steady_tnss_hz', 'steady TNSS (Hz)', '.1f'),
    ('transient_overshoot_mm', 'transient overshoot (mm)', '.3f'),
    ('transient_tnss_hz', 'transient TNSS (Hz)', '.1f'),
    ('safe_state_s', 'safe state (s)', '.3f'),
    ('safe_state_percent', 'safe state (% of the run)', '.2f'),
    ('safe_state_trips', 'safe-state trips', 'd'),
    ('first_trip_s', 'first trip (s)', '.3f'),
)
TELEOP_ROWS = (
    ('position_rms_mm', 'position RMS y_s - y_m (mm)', '.3f'),
    ('rms_percent', 'position RMS (% of master RMS)', '.2f'),
    ('force_rms_n', 'force RMS F_h + F_env (N)', '.3f'),
    ('contact_force_rms_n', 'force RMS in contact (N)', '.3f'),
    ('peak_env_force_n', 'peak contact force (N)', '.2f'),
    ('contact_fraction', 'time in contact (fraction)', '.3f'),
    ('master_switches', 'master switches', 'd'),
    ('slave_switches', 'slave switches', 'd'),
    ('total_switches', 'total switches', 'd'),
    ('tnss_hz', 'TNSS both (Hz)', '.1f'),
    ('overshoot_mm', 'max y_s - y_m (mm)', '.3f'),
) + tuple((f'{side}_{key}', f'{side} {label}', fmt) for side in ('master', 'slave')
          for key, label, fmt in (('safe_state_s', 'safe state (s)', '.3f'),
                                  ('safe_state_percent', 'safe state (%)', '.2f'),
                                  ('safe_state_trips', 'safe-state trips', 'd'),
                                  ('first_trip_s', 'first trip (s)', '.3f')))
COMMON_ROWS = (
    ('simulated_s', 'duration (s)', '.3f'),
    ('wall_s', 'wall time of the run (s)', '.2f'),
)


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports an error as one line and exit status 2."""

    def error(self, message):
        """Print 'prog: error: message' and exit 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def build_parser():
    """Return the command-line parser."""
    p = OneLineParser(prog=PROG, description=__doc__.split('\n')[1])
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag directory or .mcap file')
    p.add_argument('--json', action='store_true', help='print JSON instead of the table')
    p.add_argument('--csv', metavar='DIR', help='write the time series as CSV files into DIR')
    p.add_argument('--plot', metavar='FILE.png', help='write a paper-style figure')
    p.add_argument('--t-range', nargs=2, type=float, metavar=('T0', 'T1'),
                   help='time window of the plot (s)')
    return p


def report_dict(view):
    """Return the JSON object of one bag: the runner's keys plus the report's extras."""
    m = view_metrics(view, true=False)
    keys = RUNNER_KEYS + (TELEOP_KEYS if view.kind == 'teleop' else POSITION_KEYS)
    out = {k: clean(m.get(k)) for k in keys}
    for k in ('max_overshoot_mm', 'master_rms_mm') + SPLIT_KEYS:
        if k in m:
            out[k] = clean(m[k])
    if 'settle_rule' in m:
        out['settle_rule'] = m['settle_rule']
    sim, wall = out.get('simulated_s'), out.get('wall_s')
    out.update(
        scenario=view.scenario or None, controller=view.controller or None,
        seed=clean(view.seed), seeds=dict(view.seeds) or None,
        interrupted=view.interrupted, bag=view.source,
        real_time_factor=clean(sim / wall) if sim and wall else None,
        kind=view.kind, truncated=view.truncated,
        truncation=view.message if view.truncated else None,
        amplitude_mm=clean(view.amplitude * 1e3) if view.kind == 'position' else None,
        amplitude_source=view.amplitude_source if view.kind == 'position' else None,
        samples=view.main.n)
    return out


def _fmt(v, fmt):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '-'
    if fmt == 'd':
        return str(int(v))
    return format(v, fmt)


def table(views, reports):
    """Return the side-by-side table of several bags as text."""
    kinds = {v.kind for v in views}
    rows = []
    if 'position' in kinds:
        rows += POSITION_ROWS
    if 'teleop' in kinds:
        rows += tuple(r for r in TELEOP_ROWS if r[0] not in {x[0] for x in rows})
    rows += COMMON_ROWS
    head = [('bag', [os.path.basename(os.path.normpath(v.source)) for v in views]),
            ('scenario / controller', [f'{r["scenario"] or "?"} / {r["controller"] or "?"}'
                                       for r in reports]),
            ('kind', [r['kind'] for r in reports]),
            ('samples', [str(r['samples']) for r in reports])]
    if 'position' in kinds:
        head.append(('amplitude (mm, source)',
                     [f'{_fmt(r["amplitude_mm"], ".1f")} ({r["amplitude_source"]})'
                      if r['kind'] == 'position' else '-' for r in reports]))
    body = [(label, [_fmt(r.get(k), fmt) for r in reports]) for k, label, fmt in rows]
    allrows = head + body
    w0 = max(len(label) for label, _ in allrows)
    widths = [max(len(vals[j]) for _, vals in allrows) for j in range(len(views))]
    lines = []
    for i, (label, vals) in enumerate(allrows):
        lines.append('  '.join([label.ljust(w0)] + [v.rjust(w) for v, w in zip(vals, widths)]))
        if i == len(head) - 1:
            lines.append('-' * len(lines[-1]))
    notes = []
    for v in views:
        name = os.path.basename(os.path.normpath(v.source))
        if v.truncated:
            notes.append(f'NOTE {name}: the bag was cut short; reported as far as it goes '
                         f'({v.main.n} samples, {v.main.n * v.main.dt if v.main.n > 1 else 0:.3f}'
                         f' s): {v.message}')
        if v.interrupted:
            notes.append(f'NOTE {name}: the run was interrupted before its end')
    for v, r in zip(views, reports):
        if r.get('control_result') is False:
            notes.append(f'NOTE {os.path.basename(os.path.normpath(v.source))}: not a control '
                         f'result: over {SAFE_STATE_LIMIT_PERCENT:g} % of the run in a safe '
                         f'state (the safety layer, not the law, set the duty)')
    if any(v.kind == 'position' for v in views):
        notes.append('position = joint_states (measured, with LVDT noise); steady state: '
                     '|e| <= 10 % of the step for the rest of the step, >= 0.2 s')
    return '\n'.join(lines + notes)


def write_csv(view, directory):
    """Write one CSV per actuator of view into directory; return the paths."""
    os.makedirs(directory, exist_ok=True)
    base = os.path.basename(os.path.normpath(view.source)).replace('.mcap', '')
    paths = []
    for name, act in view.actuators.items():
        cols = [('t_s', act.t), ('y_m', act.y)]
        if act.ref is not None:
            ref_names = (('force_ref_n',) if name == 'master'
                         else ('y_d_m', 'yd_d_mps', 'ydd_d_mps2', 'yddd_d_mps3'))
            cols += [(n, act.ref[:, i]) for i, n in enumerate(ref_names)]
            if name != 'master':
                cols.append(('error_m', act.y - act.ref[:, 0]))
        valves = act.valves_sampled()
        if valves is not None:
            cols += [(f'U{i + 1}', valves[:, i]) for i in range(4)]
            from .plots import active_modes
            cols.append(('mode', active_modes(valves)))
        if act.duty is not None:
            cols += [(f'd{i + 1}', act.duty[:, i]) for i in range(9)]
        if act.state is not None:
            labels = act.state_labels or tuple(f'state{i}' for i in range(act.state.shape[1]))
            cols += [(f'ctrl_{lab}', act.state[:, i]) for i, lab in enumerate(labels)]
        for key, label in (('force', 'load_cell_n'), ('tau', 'tau_n'),
                           ('hand_force', 'hand_force_n'), ('p_p', 'p_p_pa'),
                           ('p_n', 'p_n_pa')):
            v = getattr(act, key)
            if v is not None:
                cols.append((label, v))
        path = os.path.join(directory, f'{base}_{name}.csv')
        with open(path, 'w', newline='') as fh:
            w = csv.writer(fh)
            w.writerow([c[0] for c in cols])
            data = np.column_stack([np.asarray(c[1], dtype=float) for c in cols])
            for row in data:
                w.writerow([repr(float(x)) if not float(x).is_integer() else int(x)
                            for x in row])
        paths.append(path)
    return paths


def write_plots(views, path, t_range=None):
    """Write the figure(s); mixed kinds go to FILE-position.png and FILE-teleop.png."""
    from . import plots
    out = []
    groups = {k: [v for v in views if v.kind == k] for k in ('position', 'teleop')}
    groups = {k: g for k, g in groups.items() if g}
    root, ext = os.path.splitext(path)
    for kind, group in groups.items():
        target = path if len(groups) == 1 else f'{root}-{kind}{ext or ".png"}'
        d = os.path.dirname(target)
        if d:
            os.makedirs(d, exist_ok=True)
        if kind == 'position':
            plots.position_figure(group, target, t_range)
        else:
            plots.teleop_figure(group, target, t_range)
        out.append(target)
    return out


def main(argv=None):
    """Entry point of pneumatic_bag_report."""
    args = build_parser().parse_args(argv)
    views, errors = [], []
    for path in args.bags:
        try:
            views.append(from_bag(path))
        except (BagError, OSError, ValueError) as exc:
            msg = ' '.join(str(exc).split())
            errors.append(f'{PROG}: error: {msg}')
    if errors:
        for e in errors:
            print(e, file=sys.stderr)
        return 2
    reports = [report_dict(v) for v in views]
    if args.json:
        print(json.dumps(reports[0] if len(reports) == 1 else reports))
    else:
        print(table(views, reports))
    try:
        if args.csv:
            for v in views:
                for p in write_csv(v, args.csv):
                    print(f'wrote {p}', file=sys.stderr)
        if args.plot:
            for p in write_plots(views, args.plot, args.t_range):
                print(f'wrote {p}', file=sys.stderr)
    except OSError as exc:
        print(f'{PROG}: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    for v in views:
        if v.truncated:
            print(f'{PROG}: {v.source}: bag cut short, reported as far as it goes',
                  file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
