"""
The launch files' one body: pneumatic_graph's plan as ROS 2 launch actions.

launch/*.launch.py (installed to share/pneumatic_pwm_ctrl/launch/) each name a loop
(:data:`LAUNCH_FILES`) and call :func:`generate_launch_description`.  Their launch
arguments are the scripts' options (:data:`OPTIONS`), their defaults the defaults of
pneumatic_graph's own parser (read from it, not restated).  At launch time the
arguments become a pneumatic_graph command line and launcher.cli.plan_run decides
the run as it does for the scripts: the same processes (argv), the same parameters
file (BAG.logs/run_params.yaml) and the same environment.  Each process is one
``ExecuteProcess`` with its output in BAG.logs/LABEL.log as the scripts write it.

The end follows launcher/supervise.py: when the recorder exits (it closes the bag
after the plants ended) or, on a side without the recorder, when its plant
processes ended, the launch shuts down; any process that exits with a non-zero
status shuts it down too.  SIGINT to ``ros2 launch`` reaches every node, and the
recorder closes its bag on it (complete, as with the scripts).  The run summary is
not printed here: ``pneumatic_bag_report BAG`` gives it.

Only this module imports ``launch`` (not on PyPI: it comes with a ROS install);
nothing else of the package needs it.
"""

import os

#: launch file -> (pneumatic_graph subcommand, fixed options)
LAUNCH_FILES = {
    'position_loop.launch.py': ('loop', []),
    'teleop_pair.launch.py': ('pair', []),
    'rig.launch.py': ('loop', ['--rig']),
    'pair_side.launch.py': ('pair', []),
}

#: launch argument -> (pneumatic_graph option, the subcommands it belongs to)
OPTIONS = {
    'clock': ('--clock', ('loop', 'pair')),
    'duration': ('--duration', ('loop', 'pair')),
    'bag': ('--bag', ('loop', 'pair')),
    'params': ('--params', ('loop', 'pair')),
    'composition': ('--composition', ('loop', 'pair')),
    'seed': ('--seed', ('loop', 'pair')),
    'domain_id': ('--domain-id', ('loop', 'pair')),
    'side': ('--side', ('loop', 'pair')),
    'peer': ('--peer', ('loop', 'pair')),
    'scenario': ('--scenario', ('loop', 'pair')),
    'controller': ('--controller', ('loop',)),
    'modes': ('--modes', ('pair',)),
    'fake_rig': ('--fake-rig', ('loop',)),
}


def _parser_defaults(loop):
    """Return {launch argument: (default text, help)} from pneumatic_graph's parser."""
    from .cli import build_parser
    sub = next(a for a in build_parser()._subparsers._group_actions)    # noqa: SLF001
    parser = sub.choices[loop]
    by_flag = {flag: action for action in parser._actions for flag in action.option_strings}
    out = {}
    for name, (flag, loops) in OPTIONS.items():
        if loop not in loops or flag not in by_flag:
            continue
        action = by_flag[flag]
        default = action.default
        if isinstance(default, list):
            default = ','.join(default)
        elif isinstance(default, bool):
            default = 'true' if default else 'false'
        out[name] = ('' if default is None else str(default), action.help or '')
    return out


def graph_argv(launch_file, values):
    """
    Return the pneumatic_graph argv of a launch file and its launch arguments.

    ``values``: {launch argument: text}; '' leaves pneumatic_graph's default (the
    default of an argument that defaults to nothing), 'true'/'false' for switches,
    comma-separated lists for ``params`` and ``peer``.
    """
    loop, fixed = LAUNCH_FILES[launch_file]
    argv = [loop] + list(fixed)
    defaults = _parser_defaults(loop)
    if launch_file == 'pair_side.launch.py' and values.get('side') not in ('master', 'slave'):
        raise ValueError('pair_side.launch.py: give side:=master or side:=slave (and '
                         "peer:=HOST, the other side's address)")
    for name, text in values.items():
        if name not in defaults:
            raise ValueError(f'{launch_file}: unknown launch argument {name!r}')
        flag = OPTIONS[name][0]
        text = str(text).strip()
        if name == 'fake_rig':
            if text.lower() in ('true', '1', 'yes'):
                argv.append(flag)
            continue
        if text == '' or text == defaults[name][0]:
            continue
        if name in ('params', 'peer'):
            for item in filter(None, (t.strip() for t in text.split(','))):
                argv += [flag, item]
            continue
        argv += [flag, text]
    return argv


def generate_launch_description(launch_file):
    """Return the LaunchDescription of ``launch_file`` (a key of LAUNCH_FILES)."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    loop, _ = LAUNCH_FILES[launch_file]
    declared = [DeclareLaunchArgument(name, default_value=default, description=help_text)
                for name, (default, help_text) in _parser_defaults(loop).items()]

    def _actions(context):
        from launch.substitutions import LaunchConfiguration
        values = {a.name: LaunchConfiguration(a.name).perform(context) for a in declared}
        return actions_of(launch_file, values)

    return LaunchDescription(declared + [OpaqueFunction(function=_actions)])


def actions_of(launch_file, values, environ=None):
    """Return the launch actions of one run (its files written): see the module doc."""
    from launch.actions import EmitEvent, ExecuteProcess, RegisterEventHandler
    from launch.event_handlers import OnProcessExit
    from launch.events import Shutdown
    from .cli import plan_run
    run = plan_run(graph_argv(launch_file, values), environ)
    run.write_files()
    processes, plants = [], set()
    recorders = {proc.label for proc in run.procs if proc.is_recorder}
    for proc in run.procs:
        log = os.path.join(run.logdir, f'{proc.label}.log')
        shell = f'exec "$@" >> {_quote(log)} 2>&1'
        processes.append(ExecuteProcess(
            cmd=['/bin/sh', '-c', shell, proc.label] + list(proc.argv), name=proc.label,
            env=dict(run.env), output='log', sigterm_timeout='10', sigkill_timeout='5'))
        if proc.has_plant:
            plants.add(proc.label)
    ends = recorders or plants           # the run is over once these exited
    left = set(ends)

    def _on_exit(event, context, label):
        if event.returncode:
            return [EmitEvent(event=Shutdown(
                reason=f'{label} exited with status {event.returncode}'))]
        if label not in ends and label not in plants:
            return [EmitEvent(event=Shutdown(reason=f'{label} exited early'))]
        left.discard(label)
        return [] if left else [EmitEvent(event=Shutdown(reason='the run ended'))]

    handlers = [RegisterEventHandler(OnProcessExit(
        target_action=action,
        on_exit=lambda event, context, label=proc.label: _on_exit(event, context, label)))
        for action, proc in zip(processes, run.procs)]
    return processes + handlers


def _quote(path):
    return "'" + path.replace("'", "'\\''") + "'"
