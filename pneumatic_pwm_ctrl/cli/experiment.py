"""
pneumatic_experiment: run one scenario offline (no ROS) and print its metrics.

    pneumatic_experiment --scenario E1 --controller MBC7 [--params FILE] [--seed N]
                         [--duration S] [--json] [--bag DIR]

Every argument, the scenario file, its reference (CSV table included) and every
--params file are checked before the run starts (core.experiments.scenarios.Scenario.validate).

A run that spends time in a safe state (the controller's safety layer, not the law,
set the duty: a soft-limit trip, an invalid law output) says so: the metrics carry
``safe_state_s``, ``safe_state_percent``, ``safe_state_trips`` and ``first_trip_s``
(the pair: ``master_*`` and ``slave_*``), stderr has one WARNING line per actuator
that was in one, and ``control_result`` is false when any actuator spent more than
core.experiments.metrics.SAFE_STATE_LIMIT_PERCENT (1 %) of the run's samples in a safe state:
its tracking metrics then score the safety layer, not the law.

Exit status: 0 done, 2 bad arguments or files (one line on stderr naming the file, the
key and the problem), 3 done but not a control result (more than 1 % of the run in a
safe state; everything is still printed and written), 130 stopped by SIGINT/SIGTERM
(the part simulated so far is still reported and written).
"""

import argparse
import json
import math
import os
import signal
import sys
import time

from ..core.experiments.metrics import report_keys, SAFE_STATE_LIMIT_PERCENT
from ..core.experiments.scenarios import load_scenario, read_param_yaml, SCENARIOS, split_groups
from ..core.laws.position import POSITION_LAWS
from ..core.loop.experiment import run
from ..core.params import ParameterError
from ..core.safety.guard import FAULT_NAMES

CONTROLLERS = POSITION_LAWS
#: Exit status of a run that is not a control result (core.experiments.metrics.control_result).
EXIT_SAFE_STATE = 3


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports an error as one line and exit status 2."""

    def error(self, message):
        """Print 'prog: error: message' and exit 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def build_parser():
    """Return the command-line parser."""
    p = OneLineParser(prog='pneumatic_experiment', description=__doc__.split('\n')[1])
    p.add_argument('--scenario', default='E1',
                   help=f'named scenario ({", ".join(SCENARIOS)}) or a scenario YAML file')
    p.add_argument('--controller', default='MBC7', type=str.upper, choices=CONTROLLERS,
                   help='position law (MBC9: 7 modes + M8/M9 holding the pressure sum; '
                        'EXCITE: the identification excitation, config/identification.yaml); '
                        'for E7 the mode count (3 or 7) of the pair')
    p.add_argument('--params', action='append', default=[], metavar='FILE',
                   help='ROS-parameter YAML with group overrides (repeatable, later wins)')
    p.add_argument('--seed', type=int, default=0, help='sensor-noise seed (default 0)')
    p.add_argument('--duration', type=float, help='override the scenario duration (s)')
    p.add_argument('--json', action='store_true', help='print one JSON object on stdout')
    p.add_argument('--bag', metavar='DIR', help='write the run as a rosbag2 MCAP bag')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    return p


def _progress_printer(label, quiet):
    start = time.perf_counter()
    state = {'last': start}

    def progress(fraction, sim_t):
        now = time.perf_counter()
        if quiet or now - state['last'] < 1.0:
            return
        state['last'] = now
        rtf = sim_t / max(now - start, 1e-9)
        print(f'[{label}] {100 * fraction:5.1f} %  {sim_t:7.2f} s simulated  '
              f'{rtf:6.1f}x real time', file=sys.stderr, flush=True)
    return progress


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt


def _checked_scenario(args):
    """Return the scenario with --params and --duration applied, everything validated."""
    scenario = load_scenario(args.scenario)
    for path in args.params:
        scen, groups = split_groups(read_param_yaml(path), path)
        if scen:
            raise ParameterError(f'{path}: a --params file holds parameter groups only; '
                                 f'put scenario keys in a --scenario file')
        scenario = scenario.with_overrides(groups).validate(path)
    if args.seed < 0:
        raise ParameterError(f'--seed must be >= 0, got {args.seed}')
    if args.duration is not None:
        dt = scenario.build('sampling').period
        if not (math.isfinite(args.duration) and args.duration >= 2 * dt):
            raise ParameterError(f'--duration must be finite and at least two samples '
                                 f'({2 * dt:g} s), got {args.duration}')
        scenario.duration = args.duration
        scenario.validate('--duration')
    if scenario.kind == 'teleop' and args.controller not in ('MBC3', 'MBC7'):
        raise ParameterError(f'{scenario.name} is a teleoperation scenario: '
                             f'--controller MBC3 or MBC7')
    if args.bag:
        if os.path.exists(args.bag):
            raise ParameterError(f'--bag {args.bag}: already exists, choose a new directory')
        parent = os.path.dirname(os.path.abspath(args.bag))
        if not os.path.isdir(parent) or not os.access(parent, os.W_OK):
            raise ParameterError(f'--bag {args.bag}: {parent} is not a writable directory')
    return scenario


def main(argv=None):
    """Entry point of pneumatic_experiment."""
    args = build_parser().parse_args(argv)
    prog = 'pneumatic_experiment'
    try:
        scenario = _checked_scenario(args)
    except (ParameterError, ValueError, OSError) as exc:
        print(f'{prog}: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2

    label = f'{scenario.name} {args.controller}'
    old_term = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    try:
        result = run(scenario, args.controller, args.seed,
                     _progress_printer(label, args.quiet))
    finally:
        signal.signal(signal.SIGTERM, old_term)
    if result.interrupted:
        print(f'[{label}] stopped at {result.metrics.get("simulated_s", 0):.2f} s simulated; '
              f'keeping what ran', file=sys.stderr)
    for line in safe_state_warnings(result):
        print(f'[{label}] {line}', file=sys.stderr)
    if args.bag:
        from ..bag.from_run import write_run_bag
        write_run_bag(args.bag, result,
                      {'scenario.amplitude': scenario.amplitude} if scenario.amplitude else {})

    keys = report_keys(scenario.kind, true=True)
    out = {k: _clean(result.metrics.get(k)) for k in keys}
    out.update(scenario=scenario.name, controller=result.controller, seed=args.seed,
               interrupted=result.interrupted, bag=args.bag,
               real_time_factor=_clean(result.metrics.get('simulated_s', 0)
                                       / max(result.wall_s, 1e-9)))
    if args.json:
        print(json.dumps(out))
    else:
        print(f'{scenario.name} ({scenario.description})')
        print(f'controller {result.controller}, seed {args.seed}')
        width = max(len(k) for k in keys + ('real_time_factor',))
        for k in keys + ('real_time_factor',):
            v = out[k]
            print(f'  {k:{width}s} {v:.4g}' if isinstance(v, float) else f'  {k:{width}s} {v}')
        if args.bag:
            print(f'  {"bag":{width}s} {args.bag}')
    if result.interrupted:
        return 130
    return EXIT_SAFE_STATE if result.metrics.get('control_result') is False else 0


def safe_state_warnings(result):
    """Return one WARNING line per actuator of ``result`` that spent time in a safe state."""
    m = result.metrics
    lines = []
    for name, trace in result.actuators.items():
        prefix = '' if name == 'actuator' else f'{name}_'
        if not m.get(f'{prefix}safe_state_trips'):
            continue
        share = m[f'{prefix}safe_state_percent']
        causes = ', '.join(FAULT_NAMES[int(c)] for c in sorted(set(trace.data['fault'])) if c)
        verdict = (f'not a control result (over {SAFE_STATE_LIMIT_PERCENT:g} % of the run in '
                   f'a safe state)' if share > SAFE_STATE_LIMIT_PERCENT else
                   f'within the {SAFE_STATE_LIMIT_PERCENT:g} % a control result allows')
        lines.append(f'WARNING {name}: safe state {m[f"{prefix}safe_state_s"]:.3f} s '
                     f'({share:.2f} % of the run), {m[f"{prefix}safe_state_trips"]} trip(s), '
                     f'first at {m[f"{prefix}first_trip_s"]:.3f} s ({causes}): {verdict}')
    return lines


if __name__ == '__main__':
    sys.exit(main())
