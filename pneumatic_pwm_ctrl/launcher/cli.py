"""
pneumatic_graph: run a loop of the package as a ROS 2 graph, record it, summarise it.

    pneumatic_graph loop [--scenario E1] [--controller MBC7] [options]
    pneumatic_graph loop --rig --clock realtime --params rig.yaml [options]
    pneumatic_graph loop --rig --fake-rig [options]
    pneumatic_graph pair [--modes 7] [options]
    pneumatic_graph pair --side master --peer SLAVE_HOST [options]   # on the master host
    pneumatic_graph pair --side slave --peer MASTER_HOST [options]   # on the slave host

(scripts/position_loop.sh and scripts/teleop_pair.sh run these.)  The loop is the
one wiring of core/loop/wiring.py; every node gets its node-level parameters from one
params file the launcher writes next to the bag (BAG.logs/run_params.yaml, keyed by
fully qualified node names; ``--params FILE`` files come after it and win), the
nodes' logs go to BAG.logs/LABEL.log, and the run's metrics are printed at the end.
Every node is stopped on every path: normal end, Ctrl-C, SIGTERM, a node failing.
Split across hosts (``--side``, the same options otherwise on both), each host starts
its side's nodes (core.loop.wiring.Loop.parts_on); the master side also runs the
coordinator and the recorder (plan.recorder_side) and prints the summary; DDS runs
over UDP to the ``--peer`` addresses (docs/teleop_delay.md, "Two hosts").
``--rig`` runs the loop on the rig's drivers (core.loop.wiring.rig_position_loop: rig_clock,
sensor_driver, valve_driver, reference, law, scheduler) in one process with one
sample clock, realtime (docs/rig.md); ``--fake-rig`` puts the package's plant behind a
fake IIO tree (BAG.logs/fake_iio) and fake valve lines, in lockstep or realtime.
Exit status: 0 done, 1 a node failed, 2 bad arguments, 130 stopped by a signal.
"""

import argparse
import math
import os
import signal
import sys
import time

from . import plan
from .supervise import Supervisor
from ..core.laws.position import POSITION_LAWS
from ..core.loop.wiring import PAIR_MODES, position_loop, rig_position_loop, teleop_pair

CLOCKS = ('lockstep', 'realtime')


def _repo():
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def build_parser():
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='pneumatic_graph', description=__doc__.split('\n')[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest='loop', required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument('--clock', choices=CLOCKS, default='lockstep',
                        help='lockstep (sample by sample on /clock, equals the offline '
                             'runner) or realtime (wall clock, 500 Hz)')
    common.add_argument('--duration', type=float,
                        help='simulated s in lockstep, wall s in realtime (default: the '
                             "scenario's)")
    common.add_argument('--bag', help='bag directory to create (default runs/KIND_DATE)')
    common.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID of the run')
    common.add_argument('--params', action='append', default=[], metavar='FILE',
                        help="ROS params file(s) after the run's own (later wins)")
    common.add_argument('--seed', type=int, default=0, help='sensor-noise seed (the pair: '
                        'master N, slave N + 1)')
    common.add_argument('--composition', choices=plan.COMPOSITIONS,
                        help='processes: one per node, one per actuator, the whole loop in '
                             'one (the recorder in its own in these three), or all: loop '
                             'and recorder in one, every message handed over in memory (a '
                             'SIGKILL loses at most the last 0.2 s of the bag; simulated '
                             'runs on one host only). Default: all for a simulated run, '
                             'actuator with --side, single on real valves (--rig)')
    common.add_argument('--respawn', action='store_true',
                        help='start a process that exits during the run (not a plant, not '
                             'the recorder) again, at most 5 times')
    common.add_argument('--rt-priority', default='auto', metavar='N|auto|off',
                        help="SCHED_FIFO priority (1-99) of each loop process's loop thread "
                             '(the sample clock, laws and hand-over; nothing else of the '
                             "process); 'auto' (default): 50 with --clock realtime when the "
                             'OS allows it (root or CAP_SYS_NICE; else the run goes on at '
                             'normal priority, logged), none in lockstep')
    common.add_argument('--cpus', metavar='LIST', help='CPU affinity of the loop processes')
    common.add_argument('--mlock', action='store_true', help="lock the loop processes' memory")
    common.add_argument('--cpu-dma-latency', default='auto', metavar='US|off',
                        help='hold /dev/cpu_dma_latency at US microseconds while the loop '
                             'processes run (keeps the CPUs out of deep idle states, as '
                             "cyclictest does); 'auto' (default): 0 with --clock realtime, "
                             'off in lockstep')
    common.add_argument('--gc', choices=('default', 'freeze', 'off'), default='freeze',
                        help="the loop processes' garbage collector after set-up: freeze "
                             '(gc.freeze, the default), off, or default (left alone)')
    common.add_argument('--from-source', action='store_true',
                        help="run this checkout's modules instead of the installed "
                             'executables')
    common.add_argument('--side', default='all',
                        help="'all' (default) or one side of the loop (the pair: master or "
                             'slave) to run on this host; the master side also runs the '
                             'coordinator and the recorder. Start the same command with '
                             'each side on its host')
    common.add_argument('--peer', action='append', default=[], metavar='HOST',
                        help="the other host's address (repeatable): DDS discovery by "
                             'ROS_STATIC_PEERS with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, '
                             'and FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (no shared memory), unless '
                             'already set in the environment')
    common.add_argument('--quiet', action='store_true',
                        help='no progress line (it is shown only on a terminal anyway)')
    common.add_argument('--print', action='store_true', dest='dry_run',
                        help='print the params file and the command lines, start nothing')
    loop = sub.add_parser('loop', parents=[common], help='the single position loop')
    loop.add_argument('--scenario', default='E1', help='E1..E6 or a scenario YAML file')
    loop.add_argument('--controller', default='MBC7', type=str.upper, choices=POSITION_LAWS)
    loop.add_argument('--rig', action='store_true',
                      help="the rig's drivers (sensor_driver, valve_driver) instead of "
                           'plant_sim, composed in one process with one sample clock '
                           '(docs/rig.md); needs --clock realtime unless --fake-rig')
    loop.add_argument('--fake-rig', action='store_true',
                      help='with --rig: the simulated plant behind a fake IIO tree and fake '
                           'valve lines (any machine; lockstep or realtime)')
    pair = sub.add_parser('pair', parents=[common], help='the teleoperation pair (E7)')
    pair.add_argument('--modes', type=int, default=7, choices=PAIR_MODES)
    pair.add_argument('--scenario', default='E7', help='E7 or a teleop scenario YAML file')
    return p


def _loop(args):
    scenario = args.scenario
    if os.path.isfile(scenario):
        scenario = os.path.abspath(scenario)
    if args.loop == 'pair':
        return teleop_pair(args.modes, scenario, args.seed)
    if args.rig:
        return rig_position_loop(args.controller, scenario, args.seed,
                                 fake_rig=args.fake_rig)
    return position_loop(args.controller, scenario, args.seed)


def network_env(env, peers):
    """
    Return ``env`` with DDS set up for a run split across hosts (``peers``: addresses).

    Discovery goes to the listed peers only (ROS_STATIC_PEERS, with
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: nothing else on the network is found),
    and Fast DDS uses UDPv4 only (FASTDDS_BUILTIN_TRANSPORTS): shared memory cannot
    cross hosts, and two network namespaces of one host share /dev/shm, where it would
    bypass the network.  Values already in ``env`` win.
    """
    env = dict(env)
    if peers:
        env.setdefault('ROS_STATIC_PEERS', ';'.join(peers))
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        env.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
    return env


#: The loop thread's SCHED_FIFO priority of a realtime run unless asked (--rt-priority).
REALTIME_PRIORITY = 50


def _rt_priority(args):
    """Return the SCHED_FIFO priority of the loop threads (None: normal scheduling)."""
    value = args.rt_priority
    if value == 'auto':
        return REALTIME_PRIORITY if args.clock == 'realtime' else None
    if value == 'off':
        return None
    return int(value)


def _process_options(args):
    out = []
    priority = _rt_priority(args)
    if priority:
        out += ['--rt-priority', str(priority)]
    if args.cpus:
        out += ['--cpus', args.cpus]
    if args.mlock:
        out.append('--mlock')
    if args.gc != 'freeze':
        out += ['--gc', args.gc]
    dma = args.cpu_dma_latency
    if dma == 'auto':
        dma = '0' if args.clock == 'realtime' else 'off'
    if dma != 'off':
        out += ['--cpu-dma-latency', dma]
    return out


def _check(args):
    from ..core.experiments.scenarios import load_scenario, read_param_yaml
    from ..core.params import ParameterError
    if args.rt_priority not in ('auto', 'off') and not (
            args.rt_priority.isdigit() and 1 <= int(args.rt_priority) <= 99):
        raise ParameterError(f'--rt-priority must be auto, off or 1..99, got '
                             f'{args.rt_priority!r}')
    if args.cpu_dma_latency not in ('auto', 'off') and not (
            args.cpu_dma_latency.isdigit() and int(args.cpu_dma_latency) <= 10 ** 6):
        raise ParameterError(f'--cpu-dma-latency must be auto, off or 0..1000000 us, got '
                             f'{args.cpu_dma_latency!r}')
    if args.duration is not None and not (args.duration >= 0 and math.isfinite(args.duration)):
        raise ParameterError(f'--duration must be >= 0 s, got {args.duration}')
    sc = load_scenario(args.scenario)
    if (sc.kind == 'teleop') != (args.loop == 'pair'):
        raise ParameterError(f'{args.scenario} is a {sc.kind} scenario: use '
                             f'pneumatic_graph {"pair" if sc.kind == "teleop" else "loop"}')
    if sc.kind == 'teleop':
        from ..core.teleop.operator import OperatorIntent
        OperatorIntent(sc.build('operator'), args.duration or sc.duration)
    if args.loop == 'loop' and args.fake_rig and not args.rig:
        raise ParameterError('--fake-rig goes with --rig')
    if args.loop == 'loop' and args.rig:
        if args.clock == 'lockstep' and not args.fake_rig:
            raise ParameterError('--rig on real hardware runs --clock realtime (lockstep '
                                 'only with --fake-rig)')
        if args.composition == 'node':
            raise ParameterError('--rig runs the rig stack in one process (one sample '
                                 'clock): --composition node is not possible')
    for path in args.params:
        if not os.path.isfile(path):
            raise ParameterError(f'--params {path}: no such file')
        read_param_yaml(path)


class RunPlan:
    """What a run starts, decided once for pneumatic_graph and the launch files."""

    def __init__(self, args, loop, bag, logdir, records, params_file, params_text, procs,
                 env, duration):
        self.args, self.loop, self.bag, self.logdir = args, loop, bag, logdir
        self.duration = duration        # s (0: the scenario's)
        self.records, self.params_file, self.params_text = records, params_file, params_text
        self.procs, self.env = procs, env

    def write_files(self):
        """Create the bag's parent and log directories and write the run's params file."""
        os.makedirs(os.path.dirname(self.bag), exist_ok=True)
        os.makedirs(self.logdir, exist_ok=True)
        if self.loop.is_rig and self.args.fake_rig:
            os.makedirs(os.path.join(self.logdir, 'fake_iio'), exist_ok=True)
        with open(self.params_file, 'w') as f:
            f.write(self.params_text)


def plan_run(argv, environ=None):
    """
    Return the RunPlan of ``pneumatic_graph`` arguments (a list); raise ValueError.

    The one place that turns the options into processes, their parameters and their
    environment: ``main`` runs the plan under the Supervisor, the launch files
    (launch/*.launch.py, launcher/launch_files.py) as ExecuteProcess actions.
    """
    args = build_parser().parse_args(argv)
    try:
        _check(args)
        loop = _loop(args)
        loop.parts_on(args.side)
        if args.composition is None:
            args.composition = plan.default_composition(loop, args.side)
    except OSError as exc:
        raise ValueError(str(exc)) from None
    bag = args.bag or os.path.join('runs', f"{'teleop' if args.loop == 'pair' else 'position'}"
                                           f"_{time.strftime('%Y%m%d_%H%M%S')}")
    bag = os.path.abspath(bag)
    records = args.side in ('all', plan.recorder_side(loop))
    if records and os.path.exists(bag) and not args.dry_run:
        raise ValueError(f'{bag} exists')
    logdir = f'{bag}.logs' if records else f'{bag}.{args.side}.logs'
    duration = args.duration if args.duration is not None else (
        20.0 if args.loop == 'pair' else 0.0)
    params = plan.run_parameters(loop, args.clock, duration, bag,
                                 fake_iio_root=os.path.join(logdir, 'fake_iio'))
    params_file = os.path.join(logdir, 'run_params.yaml')
    try:
        procs = plan.processes(loop, args.composition,
                               [params_file] + [os.path.abspath(f) for f in args.params],
                               bag, _repo(), args.from_source, _process_options(args),
                               args.side)
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    env = network_env(dict(os.environ if environ is None else environ), args.peer)
    if args.domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(args.domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if args.from_source:
        env['PYTHONPATH'] = os.pathsep.join(filter(None, [_repo(), env.get('PYTHONPATH')]))
    return RunPlan(args, loop, bag, logdir, records, params_file, plan.params_yaml(params),
                   procs, env, duration)


def main(argv=None):
    """Entry point of pneumatic_graph."""
    prog = 'pneumatic_graph'
    try:
        run = plan_run(sys.argv[1:] if argv is None else argv)
    except ValueError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        return 2
    args, loop, bag, logdir, records = run.args, run.loop, run.bag, run.logdir, run.records
    procs, env, params_file, duration = run.procs, run.env, run.params_file, run.duration
    if args.dry_run:
        print(f'# {params_file}\n{run.params_text}')
        for p in procs:
            print(' '.join(p.argv))
        return 0
    run.write_files()
    what = (f'E7 pair, {args.modes} modes' if args.loop == 'pair'
            else f'{args.scenario} {args.controller}')
    if loop.is_rig:
        what += ', fake rig' if args.fake_rig else ', rig drivers'
    where = '' if args.side == 'all' else (
        f', side {args.side}, peers {env.get("ROS_STATIC_PEERS", "(none)")}, transports '
        f'{env.get("FASTDDS_BUILTIN_TRANSPORTS", "DEFAULT")}')
    store = (f'bag {bag}' if records else
             f'no bag here (the {plan.recorder_side(loop)} side records), logs {logdir}')
    print(f'[{args.loop}] {what}, {args.clock}, composition {args.composition}, {store}'
          f'{where}, ROS_DOMAIN_ID={env.get("ROS_DOMAIN_ID", "0")}', file=sys.stderr,
          flush=True)
    sup = Supervisor(procs, logdir, env, args.respawn,
                     plant_grace=5.0 if args.clock == 'lockstep' else 15.0)
    summarizer = _start_summary(env) if records else None
    monitor = None if args.quiet else _start_monitor(env, duration or _scenario_duration(loop),
                                                     args.clock)
    stopped = []

    def _on_signal(signum, frame):
        stopped.append(signum)
        raise KeyboardInterrupt
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    code = 1
    try:
        sup.start_all()
        code = sup.watch()
    except KeyboardInterrupt:
        for s, h in old.items():
            signal.signal(s, signal.SIG_IGN)
        sup.log('stopping every node')
        sup.stop()
        code = 130
    finally:
        _stop_monitor(monitor)
        for s, h in old.items():
            signal.signal(s, h)
    if not records:
        sup.log(f'side {args.side} done (status {code}); the summary comes from the '
                f'{plan.recorder_side(loop)} side, which records the bag')
        return code
    return _summary(bag, code, summarizer)


def _scenario_duration(loop):
    from ..core.experiments.scenarios import load_scenario
    try:
        return load_scenario(loop.scenario).duration
    except (ValueError, OSError):
        return 0.0


def _start_monitor(env, duration, clock):
    """
    Start the progress line (launcher/monitor.py) when stderr is a terminal; else None.

    It reads the plants' /diagnostics: simulated time, real-time factor, the loop's
    health, once a second.
    """
    import subprocess
    if not sys.stderr.isatty():
        return None
    try:
        return subprocess.Popen([sys.executable, '-m', 'pneumatic_pwm_ctrl.launcher.monitor',
                                 '--duration', str(duration), '--clock', clock],
                                stdin=subprocess.PIPE, env=env)
    except OSError:
        return None


def _stop_monitor(monitor):
    if monitor is None:
        return
    try:
        monitor.stdin.close()
        monitor.wait(timeout=3.0)
    except Exception:  # noqa: B902 - the line is cosmetic; never block the run's end
        monitor.kill()


def _start_summary(env):
    """
    Start the run's summary process now: it imports while the run runs (about 1 s).

    It waits for the bag path on its stdin (analysis/summary.py --bag-from-stdin);
    None when it cannot be started (the summary then runs in this process).
    """
    import subprocess
    try:
        return subprocess.Popen([sys.executable, '-m', 'pneumatic_pwm_ctrl.analysis.summary',
                                 '--bag-from-stdin'], stdin=subprocess.PIPE, env=env,
                                text=True)
    except OSError:
        return None


def _summary(bag, code, summarizer=None):
    """Print the run's metrics from its bag; return the run's exit code."""
    have_bag = os.path.isfile(os.path.join(bag, 'metadata.yaml'))
    if summarizer is not None:
        try:
            summarizer.communicate(f'{bag if have_bag else ""}\n', timeout=600)
        except Exception as exc:  # noqa: B902 - a summary failure must not hide the run's code
            summarizer.kill()
            print(f'[graph] no summary of the bag {bag}: {exc}', file=sys.stderr)
    if not have_bag:
        print(f'[graph] no bag at {bag} (see the logs in {bag}.logs)', file=sys.stderr)
        return code or 1
    if summarizer is None:
        from ..analysis import summary
        try:
            summary.main([bag])
        except Exception as exc:  # noqa: B902 - a summary failure must not hide the code
            print(f'[graph] no summary of the bag {bag}: {exc}', file=sys.stderr)
    return code


if __name__ == '__main__':
    sys.exit(main())
