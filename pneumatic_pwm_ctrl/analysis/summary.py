"""
Metrics of a recorded graph run: ``python -m pneumatic_pwm_ctrl.analysis.summary BAG``.

Reads the bag with pneumatic_pwm_ctrl.bag.reader and computes the offline
runner's numbers (core.experiments.metrics: position_metrics, teleop_metrics) from the
measured signals: for a position loop (/actuator) RMS error (% of the amplitude
the bag report uses: scenario.amplitude, the named scenario's, else the
reference's), TNSS, switches and overshoot, with the runner's meaning; for the
teleoperation pair (/master, /slave) position RMS, force RMS in contact,
switches master / slave / total and TNSS.  Per actuator the safe state, from
controller_state's ``fault`` field (core.experiments.metrics.safe_state_metrics: time, % of the
run, trips, first trip; the pair's prefixed master_ / slave_) and ``control_result``;
a bag without that field gives None.  No rclpy needed.
"""

import argparse
import json
import math
import sys

import numpy as np

from .runview import flat_parameters, run_seeds, scenario_amplitude
from ..bag import reader
from ..core.experiments.metrics import (control_result, position_metrics, safe_state_causes,
                                        SAFE_STATE_KEYS, SAFE_STATE_LIMIT_PERCENT,
                                        safe_state_metrics, teleop_metrics)
from ..core.params import PlantParams


#: The topics the summary reads (a 10-minute realtime bag is mostly other traffic).
SUMMARY_TOPICS = {f'{ns}/{name}' for ns in ('/actuator', '/master', '/slave')
                  for name in ('joint_states', 'pressure_p', 'pressure_n', 'load_cell',
                               'valve_command', 'duty_cycle', 'reference',
                               'controller_state')}


def _safe_state(bag, ns, dt, prefix='', causes=None):
    """
    Return the safe-state keys of one actuator from its controller_state messages.

    ``causes`` (a dict, optional) receives ``{prefix: {name: s}}``
    (core.experiments.metrics.safe_state_causes) for the warning line; they are no metrics.
    """
    try:
        _, values, labels = reader.controller_state(bag, ns)
    except reader.BagError:
        labels = []
    if 'fault' not in labels or not len(values):
        return {f'{prefix}{k}': None for k in SAFE_STATE_KEYS}
    fault = values[:, labels.index('fault')]
    if causes is not None:
        causes[prefix] = safe_state_causes(fault, dt)
    return safe_state_metrics(fault, dt, prefix)


def _actuator(bag, ns):
    """Return per-sample arrays of one actuator, cut to the common length."""
    _, y = reader.joint_position(bag, ns)
    _, v = reader.joint_velocity(bag, ns)
    _, pr = reader.pressures(bag, ns)
    _, f = reader.load_cell(bag, ns)
    _, valves = reader.valve_states(bag, ns)
    _, duty = reader.duty_cycles(bag, ns)
    n = min(len(y), len(valves), len(duty), len(f), len(pr))
    return n, {'y': y[:n], 'v': v[:n], 'force': f[:n],
               'p_p': pr[:n, 0], 'p_n': pr[:n, 1], 'valves': valves[:n], 'duty': duty[:n]}


def _plant_param(bag, ns, name, default):
    for node, values in bag.parameters.items():
        if node.startswith(ns + '/') and node.endswith('plant_sim') and name in values:
            return values[name]
    return default


def summarize(path, figure=None, causes=None):
    """
    Return a metrics dict for the bag at ``path``.

    ``figure``: for a teleoperation pair, also write a figure of the run in the style
    of the paper's Fig. 15 there (analysis.plots.teleop_run_figure; key ``figure``).
    ``causes``: a dict that receives each actuator's safe-state causes (_safe_state).

    Only the graph's own messages are summarised: what the recorder set aside (from
    outside the graph, bag.reader.set_aside) is counted in ``set_aside_messages``,
    malformed messages in ``malformed_left_out`` (``set_aside``: per topic, with the
    publishers' names).  A bag that cannot be read raises
    reader.BagError; a readable one always gives a dict: without samples, or with
    series no metric can be computed from, ``kind`` is None and ``note`` says why.
    """
    bag = reader.read_bag(path, topics=SUMMARY_TOPICS)
    dt = 0.002
    for values in bag.parameters.values():
        period = values.get('sampling.period')
        if isinstance(period, float) and math.isfinite(period) and period > 0:
            dt = period
            break
    seed, seeds = run_seeds(bag.parameters)
    out = {'bag': str(path), 'truncated': bag.truncated, 'seed': seed, 'seeds': seeds}
    aside = reader.set_aside(bag)
    if aside:
        out['set_aside_messages'] = sum(int(v.get('messages', 0)) for v in aside.values())
        out['set_aside'] = aside
    try:
        with np.errstate(all='ignore'):
            _metrics(bag, path, dt, figure, causes, out)
    except (reader.BagError, ValueError, IndexError, TypeError, KeyError,
            ZeroDivisionError) as exc:
        out.update(kind=None, samples=0, simulated_s=0.0,
                   note=f'no metrics: {exc}' if isinstance(exc, reader.BagError)
                   else f'no metrics: the series cannot be summarised '
                        f'({type(exc).__name__}: {exc})')
    return _note_skipped(out, bag)


def _metrics(bag, path, dt, figure, causes, out):
    """Add the metrics of the bag's pair or single actuator to ``out``."""
    if '/master/joint_states' in bag.topics and '/slave/joint_states' in bag.topics:
        nm, m = _actuator(bag, '/master')
        ns_, s = _actuator(bag, '/slave')
        n = min(nm, ns_)
        m = {k: v[:n] for k, v in m.items()}
        s = {k: v[:n] for k, v in s.items()}
        wall = float(_plant_param(bag, '/slave', 'plant.wall_position',
                                  PlantParams().wall_position))
        t = np.arange(n) * dt
        out.update(kind='teleop', samples=n, simulated_s=n * dt)
        out.update(teleop_metrics(t, m, s, wall))
        out.update(_safe_state(bag, '/master', dt, 'master_', causes))
        out.update(_safe_state(bag, '/slave', dt, 'slave_', causes))
        out['control_result'] = control_result(out)
        if figure and n > 1:
            from .plots import teleop_run_figure
            out['figure'] = teleop_run_figure(
                [{'label': f'{path} (measured positions)', 't': t, 'master': m, 'slave': s,
                  'wall_position': wall}], str(figure))
        return
    ns = '/actuator'
    n, a = _actuator(bag, ns)
    _, ref = reader.reference(bag, ns)
    n = min(n, len(ref))
    t = np.arange(n) * dt
    ry = ref[:n, 0]
    amp = scenario_amplitude(flat_parameters(bag.parameters), ry)[0]
    out.update(kind='position', samples=n, simulated_s=n * dt)
    out.update(position_metrics(t, a['y'][:n], ry, a['valves'][:n], amp) if n > 1 else {})
    out.update(_safe_state(bag, ns, dt, '', causes))
    out['control_result'] = control_result(out)


def _note_skipped(out, bag):
    """Add how many malformed messages the series left out (a fuzzed or faulty run)."""
    if bag.skipped:
        out['malformed_left_out'] = sum(bag.skipped.values())
    return out


def warm_up():
    """Import what a summary needs (scipy.signal, matplotlib): about a second."""
    from . import plots  # noqa: F401
    from ..core.experiments import metrics
    metrics.highpass(np.zeros(64), 0.002)


def _bag_from_stdin():
    """
    Warm up, then read the bag path from the first line of stdin ('' or EOF: none).

    pneumatic_graph starts the summary this way when the run starts, so the imports
    overlap the run; a Ctrl-C to the run's process group is the launcher's to handle
    until the path comes.
    """
    import signal
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up()
    line = sys.stdin.readline().strip()
    signal.signal(signal.SIGINT, old)
    return line or None


def main(argv=None):
    """Print the metrics of a bag (text, or one JSON object with --json)."""
    p = argparse.ArgumentParser(prog='pneumatic_pwm_ctrl.analysis.summary',
                                description=__doc__.strip().splitlines()[0])
    p.add_argument('bag', nargs='?', help='bag directory')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--figure', metavar='PNG', help="a pair's Fig. 15 style figure (default "
                   'BAG.fig15.png next to the bag; "" for none)')
    p.add_argument('--bag-from-stdin', action='store_true',
                   help='import first, then read the bag path from stdin (pneumatic_graph)')
    args = p.parse_args(argv)
    if args.bag_from_stdin:
        args.bag = _bag_from_stdin()
        if args.bag is None:
            return 0
    elif args.bag is None:
        p.error('the bag directory is required')
    figure = f'{args.bag.rstrip("/")}.fig15.png' if args.figure is None else args.figure
    found = {}
    try:
        out = summarize(args.bag, figure, found)
    except reader.BagError as exc:
        print(f'summary: error: {exc}', file=sys.stderr)
        return 2
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in out.items()}

    def causes(prefix):
        return ', '.join(f'{k} {v:.3f} s' for k, v in found.get(prefix, {}).items())

    for prefix in ('', 'master_', 'slave_'):
        if out.get(f'{prefix}safe_state_trips'):
            print(f'summary: WARNING {prefix.rstrip("_") or "actuator"}: safe state '
                  f'{out[f"{prefix}safe_state_s"]:.3f} s '
                  f'({out[f"{prefix}safe_state_percent"]:.2f} % of the run), '
                  f'{out[f"{prefix}safe_state_trips"]} trip(s), first at '
                  f'{out[f"{prefix}first_trip_s"]:.3f} s; causes: {causes(prefix)}',
                  file=sys.stderr)
    if out.get('set_aside_messages'):
        named = '; '.join(f"{t}: {v.get('messages', 0)} from "
                          f"{', '.join(v.get('publishers') or ['unknown publishers'])}"
                          for t, v in sorted(out['set_aside'].items()))
        print(f'summary: {out["set_aside_messages"]} message(s) from outside the graph set '
              f'aside, not in these metrics ({named})', file=sys.stderr)
    if out.get('note'):
        print(f'summary: {out["note"]}', file=sys.stderr)
    if out.get('control_result') is False:
        print(f'summary: WARNING not a control result: over {SAFE_STATE_LIMIT_PERCENT:g} % of '
              f'the run in a safe state', file=sys.stderr)
    if args.json:
        print(json.dumps(clean))
        return 0
    print(f'run metrics ({out.get("kind")}, {out.get("samples")} samples, '
          f'{out.get("simulated_s", 0):.2f} s) from {args.bag}')
    for k, v in clean.items():
        if k in ('bag', 'kind', 'samples', 'simulated_s'):
            continue
        print(f'  {k:22s} {v:.4g}' if isinstance(v, float) else f'  {k:22s} {v}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
