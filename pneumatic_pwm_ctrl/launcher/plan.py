"""
From a loop (core/loop/wiring.py) to processes: parameters, compositions, command lines.

No rclpy and no subprocess here: :func:`run_parameters` gives the node-level
parameters of every node of a run (those of its core.loop.wiring.Part plus what the run
derives: the clock owner waits for every other node and the recorder, the plants
stop after the duration, the recorder records the actuator namespaces), written as
one ROS params file keyed by fully qualified node names; :func:`processes` groups the
parts into processes by the composition:

* ``node``: one process per node (``ros2 run pneumatic_pwm_ctrl KIND``);
* ``actuator``: one process per actuator namespace (its plant, law, scheduler and
  what belongs to that side), shared parts (the coordinator) with the clock owner's
  side (core.loop.wiring.Loop.side_of);
* ``single``: every node of the loop in one process;
* ``all``: the loop and the bag recorder in one process: the fastest lockstep runs
  (no message leaves the process), for simulated experiments only.

In ``node``, ``actuator`` and ``single`` the bag recorder runs in a process of its own,
so a crash of a composed process still leaves a complete bag (and the valve side's
watchdog closes the valves); with ``all`` a SIGKILL of the one process leaves the bag
only up to the recorder's last flush, so the launcher refuses ``all`` with real
valves.  A run split across hosts starts one side per host (``side``): the
parameters are those of the whole loop on every host, so the sides agree on the
clock owner, its peers and the recorder they wait for.
"""

from dataclasses import dataclass
import os
import shutil

COMPOSITIONS = ('node', 'actuator', 'single', 'all')
RECORDER = '/bag_recorder'
CONTAINER = 'node_container'


@dataclass
class Process:
    """One process of a run: a label, the node FQNs it hosts, its command line."""

    label: str
    fqns: tuple
    argv: list
    has_plant: bool = False
    is_recorder: bool = False


def run_parameters(loop, clock, duration, bag, startup_delay=1.0, idle_exit=3.0,
                   fake_iio_root=None):
    """
    Return {fqn: {name: value}} of the node-level parameters of a run, and '/**'.

    ``duration`` (s) is simulated in lockstep and wall time in realtime; 0 = the
    scenario's.  Every node runs the loop's scenario in ``clock`` mode.  A rig loop's
    rig_clock starts the run as a clock owner does; with a fake rig the fake IIO
    tree goes to ``fake_iio_root`` (``sensors.sysfs_root`` of every node).
    """
    lockstep = clock == 'lockstep'
    out = {'/**': {'clock_mode': clock, 'use_sim_time': lockstep,
                   'scenario': loop.scenario}}
    others = [p.fqn for p in loop.parts]
    for part in loop.parts:
        params = dict(part.params)
        if part.kind == 'rig_clock':
            params['duration'] = float(duration)
            params['wait_for_recorder'] = RECORDER if bag else ''
            waits = [f for f in others if f != part.fqn] + ([RECORDER] if bag else [])
            params['wait_for_nodes'] = ','.join(waits)
            params['startup_delay'] = float(startup_delay)
            if part.params.get('fake_rig'):
                if not fake_iio_root:
                    raise ValueError('a fake rig needs a folder for its IIO tree')
                out['/**']['sensors.sysfs_root'] = fake_iio_root
        consumed = {'plant_sim': 'valve_command', 'valve_driver': 'valve_command',
                    'pwm_scheduler': 'duty_cycle'}.get(part.kind)
        if consumed:
            params['command_source'] = command_source(loop, part, consumed)
        if part.kind == 'plant_sim':
            params['duration'] = float(duration)
            params['wait_for_recorder'] = RECORDER if bag else ''
            if params.get('clock_owner') or not lockstep:
                waits = [f for f in others if f != part.fqn] + ([RECORDER] if bag else [])
                params['wait_for_nodes'] = ','.join(waits)
                params['startup_delay'] = float(startup_delay)
        if part.kind == 'operator_sim' and duration:
            params['duration'] = float(duration)
        out[part.fqn] = params
    if bag:
        out[RECORDER] = {'bag_path': bag, 'namespaces': ','.join(loop.actuators),
                         'idle_exit': float(idle_exit), 'wait_for_nodes': ','.join(others)}
    return out


def command_source(loop, part, topic):
    """Return the FQN of the part that produces ``topic`` in ``part``'s namespace ('')."""
    from ..core.loop.graph import FLOW, signal
    want = signal(part.namespace, topic)
    for other in loop.parts:
        if any(signal(other.namespace, out) == want for out, _, _ in FLOW.get(other.kind, ())):
            return other.fqn
    return ''


def params_yaml(params):
    """Return the ROS params-file text of {fqn: {name: value}}."""
    import yaml
    doc = {fqn: {'ros__parameters': values} for fqn, values in params.items() if values}
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)


def real_valves(loop):
    """Tell whether the loop drives real valves (the rig's valve driver, no fake rig)."""
    return (any(p.kind == 'valve_driver' for p in loop.parts)
            and not any(p.params.get('fake_rig') for p in loop.parts))


def default_composition(loop, side='all'):
    """
    Return the composition a run gets unless asked: the fastest one it allows.

    ``all`` (every message of the run handed over in memory, nodes/sample_path) for a
    simulated loop on one host; ``actuator`` for one side of a split run (a host per
    side); ``single`` on real valves, where the recorder keeps a process of its own.
    """
    if side != 'all':
        return 'actuator'
    return 'single' if real_valves(loop) else 'all'


def groups_of(loop, composition):
    """Return [(label, [parts])] for a composition."""
    if composition not in COMPOSITIONS:
        raise ValueError(f'composition {composition!r}: use one of {", ".join(COMPOSITIONS)}')
    if composition == 'node':
        return [(_label(p), [p]) for p in loop.parts]
    if composition in ('single', 'all'):
        return [(loop.name, list(loop.parts))]
    out = {side: [] for side in loop.sides}
    for p in loop.parts:
        out[loop.side_of(p)].append(p)
    return list(out.items())


def recorder_side(loop):
    """
    Return the side that hosts the bag recorder: the clock owner's (the master's).

    One recorder records every actuator namespace: the run's summary needs both sides
    in one bag; in lockstep every stamp is on the run's clock, so it does not matter
    which host receives a message; in realtime one receiving clock stamps both sides
    (no clock synchronisation between hosts needed); and the recorder's ready
    handshake gates sample 0 of the clock owner, on the same host.
    """
    return loop.sides[0]


def _label(part):
    ns = part.namespace.strip('/')
    return f'{ns}_{part.kind}' if ns and ns != 'actuator' else part.kind


def executable(name, repo=None, from_source=False):
    """
    Return the argv prefix that starts executable ``name`` of this package.

    ``ros2 run`` when a ros2 CLI is on PATH, else the venv's lib/pneumatic_pwm_ctrl/NAME
    (where ros2 run would look), else ``python -m`` of this checkout (from_source).
    """
    if from_source:
        module = 'container' if name == CONTAINER else name
        return ['python', '-m', f'pneumatic_pwm_ctrl.nodes.{module}']
    if shutil.which('ros2'):
        return ['ros2', 'run', 'pneumatic_pwm_ctrl', name]
    for prefix in (os.environ.get('VIRTUAL_ENV'), os.path.join(repo or '', '.venv')):
        if prefix:
            path = os.path.join(prefix, 'lib', 'pneumatic_pwm_ctrl', name)
            if os.access(path, os.X_OK):
                return [path]
    found = shutil.which(name)
    if found:
        return [found]
    raise FileNotFoundError(f'cannot find the executable {name} (run scripts/setup_env.sh)')


def processes(loop, composition, params_files, bag, repo=None, from_source=False,
              process_options=(), side='all'):
    """
    Return the Processes of a run, the recorder first.

    ``params_files``: the run's params file, then the user's (later wins).
    ``process_options``: realtime options (--rt-priority ...) for the loop's processes.
    ``side``: 'all', or one side of the loop (Loop.parts_on): only that side's
    processes, the recorder with the clock owner's side (:func:`recorder_side`).
    """
    ros_params = ['--ros-args']
    for f in params_files:
        ros_params += ['--params-file', f]
    mine = {p.fqn for p in loop.parts_on(side)}
    if composition == 'all':
        if real_valves(loop):
            raise ValueError("composition 'all' is for simulated runs: on real valves the "
                             'recorder keeps a process of its own (use single)')
        if side != 'all':
            raise ValueError("composition 'all' runs the whole loop and the recorder on one "
                             'host: use single with --side')
        fqns = ((RECORDER,) if bag else ()) + tuple(p.fqn for p in loop.parts)
        argv = (executable(CONTAINER, repo, from_source) + list(fqns)
                + list(process_options) + ros_params)
        return [Process(loop.name, fqns, argv, has_plant=True, is_recorder=bool(bag))]
    out = []
    if bag and side in ('all', recorder_side(loop)):
        out.append(Process('bag_recorder', (RECORDER,),
                           executable('bag_recorder', repo, from_source)
                           + ros_params + ['-r', '__ns:=/'], is_recorder=True))
    for label, parts in groups_of(loop, composition):
        parts = [p for p in parts if p.fqn in mine]
        if not parts:
            continue
        fqns = tuple(p.fqn for p in parts)
        has_plant = any(p.kind in ('plant_sim', 'rig_clock') for p in parts)
        if len(parts) == 1:
            p = parts[0]
            argv = (executable(p.kind, repo, from_source) + list(process_options)
                    + ros_params + ['-r', f'__ns:={p.namespace}'])
        else:
            argv = (executable(CONTAINER, repo, from_source) + list(fqns)
                    + list(process_options) + ros_params)
        out.append(Process(label, fqns, argv, has_plant))
    return out
