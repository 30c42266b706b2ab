"""
pneumatic_identify: estimate a rig's plant parameters from identification bags.

    pneumatic_identify BAG [BAG...] --out rig.yaml [--plot FIG.png] [--validate BAG]
                       [--ns /actuator] [--jobs N | --dask ADDRESS] [--params FILE]
                       [--mass KG] [--fit-mass] [--fit-ramp] [--json] [--quiet]

Record a bag with ``pneumatic_experiment --scenario config/identification.yaml
--controller EXCITE --bag DIR`` (or the same law on the ROS graph / real valves).
The fit reads the LVDT, pressures, load cell and valve commands, starts from the
package defaults (never from the parameters a bag stores) and writes a parameter
file for ``--params``.  Exit status: 0 done, 2 bad arguments or a bag that lacks
what the fit needs (one line on stderr), 1 the fit failed.
"""

import json
import math
import os
import sys
import time

from .experiment import OneLineParser
from ..core.experiments.scenarios import read_param_yaml, split_groups
from ..core.params import ParameterError, PlantParams, RigParams

PROG = 'pneumatic_identify'


def build_parser():
    """Return the command-line parser."""
    p = OneLineParser(prog=PROG, description=__doc__.split('\n')[1])
    p.add_argument('bags', nargs='+', metavar='BAG', help='identification bag(s)')
    p.add_argument('--out', required=True, metavar='FILE', help='parameter file to write')
    p.add_argument('--plot', metavar='PNG',
                   help='figure of measured vs simulated (default: OUT with .png)')
    p.add_argument('--validate', metavar='BAG',
                   help="replay this bag's valve commands on the identified simulator")
    p.add_argument('--ns', default='/actuator', help='actuator namespace (default /actuator)')
    p.add_argument('--jobs', type=int, default=None, help='worker processes (default 2)')
    p.add_argument('--dask', metavar='ADDRESS', help='evaluate on a Dask cluster')
    p.add_argument('--params', action='append', default=[], metavar='FILE',
                   help='rig / plant groups of what is not identified (stroke, areas, '
                        'mass, ...) and start values; repeatable, later wins')
    p.add_argument('--mass', type=float, help='moving mass M in kg (default: rig.mass)')
    p.add_argument('--fit-mass', action='store_true', help='estimate M too')
    p.add_argument('--fit-ramp', action='store_true',
                   help='estimate plant.conductance_ramp too (seen only in pulses shorter '
                        'than the ramp: docs/identification.md)')
    p.add_argument('--json', action='store_true', help='print the estimates as JSON')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    return p


def _clean(v):
    return v if isinstance(v, (int, float)) and math.isfinite(v) else None


def main(argv=None):
    """Entry point of pneumatic_identify."""
    args = build_parser().parse_args(argv)
    from ..ident.data import IdentError, load_record
    try:
        if args.jobs is not None and args.jobs < 1:
            raise ParameterError(f'--jobs must be >= 1, got {args.jobs}')
        groups = {'rig': {}, 'plant': {}}
        for path in args.params:
            scen, more = split_groups(read_param_yaml(path), path)
            bad = sorted(set(more) - set(groups)) + (['scenario'] if scen else [])
            if bad:
                raise ParameterError(f'{path}: pneumatic_identify takes the rig and plant '
                                     f'groups only, not {", ".join(bad)}')
            for g, vals in more.items():
                groups[g].update(vals)
        if args.mass is not None:
            groups['rig']['mass'] = args.mass
        base = (RigParams.from_dict(groups['rig']), PlantParams.from_dict(groups['plant']))
        out_dir = os.path.dirname(os.path.abspath(args.out))
        if not os.path.isdir(out_dir):
            raise ParameterError(f'--out {args.out}: directory {out_dir} does not exist')
        records = []
        for path in args.bags:
            if not args.quiet:
                print(f'[identify] reading {path}', file=sys.stderr, flush=True)
            records.append(load_record(path, args.ns))
        if len({round(r.dt, 9) for r in records}) > 1:
            raise IdentError('the bags have different sample periods')
        validation = load_record(args.validate, args.ns) if args.validate else None
    except (IdentError, ParameterError, ValueError, OSError) as exc:
        print(f'{PROG}: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2

    from ..core.loop.executors import make_executor
    from ..ident.fit import identify
    from ..ident.output import caveats, parameter_file, table
    from ..ident.replay import figure, replay
    try:
        executor = make_executor(args.jobs, args.dask)
    except (RuntimeError, OSError, ValueError) as exc:
        print(f'{PROG}: error: --dask {args.dask}: {exc}', file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        with executor:
            plant, report = identify(records, executor, base, args.quiet, args.fit_mass,
                                     fit_ramp=args.fit_ramp)
    except (ValueError, ParameterError, RuntimeError) as exc:
        print(f'{PROG}: error: fit failed: {" ".join(str(exc).split())}', file=sys.stderr)
        return 1
    command = f'{PROG} ' + ' '.join(argv if argv is not None else sys.argv[1:])
    with open(args.out, 'w') as fh:
        fh.write(parameter_file(plant, report, args.bags, command))
    fit_replay = replay(plant, records[0])
    plot = args.plot or os.path.splitext(args.out)[0] + '.png'
    figure(fit_replay, records[0], plot, window=(0.0, min(records[0].t[-1], 12.0)),
           title=os.path.basename(str(args.bags[0])))
    summary = {'out': args.out, 'plot': plot, 'wall_s': time.perf_counter() - t0,
               'estimates': {k: {'value': _clean(v), 'sigma': _clean(s)}
                             for k, (v, s) in report['estimates'].items()},
               'pressure_rms_pa': fit_replay['pressure_rms_pa'],
               'position_rms_m': fit_replay['position_rms_m'],
               'caveats': caveats(plant, report)}
    if validation is not None:
        val = replay(plant, validation)
        summary['validation'] = {k: val[k] for k in ('pressure_rms_pa', 'full_pressure_rms_pa',
                                                     'position_rms_m')}
        vplot = os.path.splitext(plot)[0] + '_validation.png'
        figure(val, validation, vplot, title=os.path.basename(str(args.validate)))
        summary['validation']['plot'] = vplot
    if args.json:
        print(json.dumps(summary))
    else:
        print(table(plant, report))
        for line in caveats(plant, report):
            print(f'note: {line}')
        print(f'fit: pressures {fit_replay["pressure_rms_pa"] / 1e3:.2f} kPa RMS, position '
              f'{fit_replay["position_rms_m"] * 1e3:.2f} mm RMS (1 s restarts)')
        if validation is not None:
            v = summary['validation']
            print(f'validation {args.validate}: pressures {v["pressure_rms_pa"] / 1e3:.2f} kPa '
                  f'RMS (whole plant {v["full_pressure_rms_pa"] / 1e3:.2f} kPa), position '
                  f'{v["position_rms_m"] * 1e3:.2f} mm RMS')
        print(f'wrote {args.out} and {plot} ({summary["wall_s"]:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
