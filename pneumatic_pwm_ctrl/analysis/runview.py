"""
One run as plain per-sample arrays, built from a bag or from an offline RunResult.

The bag report, the plots and the reproduction read runs through :class:`RunView`, so
a bag written by the offline runner, a bag recorded from the node graph and a
RunResult in memory are analysed by the same code.

Per actuator (namespace ``actuator``, or ``master`` and ``slave``) the arrays are
on the timeline of that actuator's ``joint_states`` (one row per sample):

    t        s, from the first sample of the bag
    y        measured position (m, centred frame), joint_states.position
    y_true   simulator's true position (RunResult only; a bag stores the measurement)
    ref      (N, 4) reference y_d, y_d', y_d'', y_d''' (master: force reference in col 0)
    valves   (N, 4) valve states U1..U4
    duty     (N, 9) duty cycles d_1..d_9
    state    (N, k) controller_state u, s, f, b6, b7, profile (, fault)
    fault    the controller's safe-state cause per sample (core.safety.guard.FAULT_CODES,
             0 = the law ran), controller_state's ``fault``; None if the bag has none
    force    load cell (N), tau actuator force from the pressures (N)

Topics at other rates are aligned by zero-order hold on the bag time (the last
message at or before each sample).  Switches are counted on the valve_command
series itself, so resampling never adds or drops one.
"""

from dataclasses import dataclass, field
import os

import numpy as np

from ..bag import reader
from ..core.experiments.metrics import amplitude_from_reference
from ..core.experiments.scenarios import load_scenario, SCENARIOS
from ..core.params import PlantParams
from ..core.topics import CONTROLLER_STATE_LABELS

NAMESPACES = ('actuator', 'master', 'slave')
#: controller_state's fields (core/topics.py), from a RunResult.
STATE_LABELS = CONTROLLER_STATE_LABELS


@dataclass
class ActuatorView:
    """Arrays of one actuator (see the module docstring); missing topics are None."""

    name: str
    t: np.ndarray
    y: np.ndarray
    y_true: np.ndarray = None
    ref: np.ndarray = None
    valves: np.ndarray = None
    valve_t: np.ndarray = None       # valve_command times (s), for switch counting
    duty: np.ndarray = None
    state: np.ndarray = None
    state_labels: tuple = ()
    fault: np.ndarray = None
    force: np.ndarray = None
    tau: np.ndarray = None
    hand_force: np.ndarray = None
    p_p: np.ndarray = None
    p_n: np.ndarray = None

    @property
    def n(self):
        """Return the number of samples."""
        return len(self.t)

    @property
    def dt(self):
        """Return the sample period (s): median spacing of the samples."""
        if len(self.t) < 2:
            return float('nan')
        return float(np.median(np.diff(self.t)))

    def position(self, true=True):
        """Return y_true if known and ``true``, else the measured y."""
        if true and self.y_true is not None:
            return self.y_true
        return self.y

    def valves_sampled(self):
        """Return the valve states on the sample timeline (zero-order hold), or None."""
        if self.valves is None:
            return None
        if self.valve_t is None or (len(self.valve_t) == self.n
                                    and np.allclose(self.valve_t, self.t)):
            return self.valves
        return _hold(self.valve_t, self.valves, self.t, 0)


@dataclass
class RunView:
    """A run: kind ('position' or 'teleop'), actuators by name, parameters, provenance."""

    source: str
    kind: str
    actuators: dict
    parameters: dict = field(default_factory=dict)
    scenario: str = ''
    controller: str = ''
    seed: object = None
    seeds: dict = field(default_factory=dict)    # {actuator: its plant's noise seed}
    truncated: bool = False
    message: str = ''
    interrupted: bool = False
    wall_s: float = None
    amplitude: float = float('nan')
    amplitude_source: str = ''
    wall_position: float = PlantParams().wall_position

    @property
    def main(self):
        """Return the actuator whose position is tracked (actuator or slave)."""
        return self.actuators.get('actuator') or self.actuators.get('slave') \
            or next(iter(self.actuators.values()))


# --------------------------------------------------------------------------
# helpers
def _hold(t_src, values, t_dst, fill):
    """Zero-order hold of values (rows at t_src) onto t_dst; ``fill`` before the first."""
    values = np.asarray(values)
    if len(t_src) == 0:
        shape = (len(t_dst),) + values.shape[1:]
        return np.full(shape, fill, dtype=values.dtype if values.size else float)
    idx = np.searchsorted(t_src, t_dst + 1e-12, side='right') - 1
    out = values[np.clip(idx, 0, None)].copy()
    out[idx < 0] = fill
    return out


def flat_parameters(parameters):
    """Merge a bag's {node: {name: value}} parameters into one flat dict (first wins)."""
    flat = {}
    for node, values in (parameters or {}).items():
        if not isinstance(values, dict):
            continue
        for k, v in values.items():
            flat.setdefault(k, v)
            flat.setdefault(f'{node}.{k}', v)
    return flat


def run_seeds(parameters):
    """
    Return (the run's seed, {actuator: its plant's sensor-noise seed}) of a bag.

    A graph bag holds each plant_sim's ``seed`` (the pair: master N, slave N + 1); the
    run's seed is the clock owner's (the master's, the loop's only plant).  An offline
    bag holds the run's ``seed`` and each plant's as ``plant_seed.<actuator>``.
    """
    plants, run, owner = {}, None, None
    for node, values in (parameters or {}).items():
        if not isinstance(values, dict):
            continue
        if node.endswith('/plant_sim') and 'seed' in values:
            side = node.rsplit('/', 2)[-2] or node
            plants[side] = values['seed']
            if values.get('clock_owner'):
                owner = values['seed']
        if 'seed' in values and not node.endswith('/plant_sim') and run is None \
                and not node.endswith('/rig_clock'):
            run = values['seed']
        for k, v in values.items():
            if k.startswith('plant_seed.'):
                plants[k.split('.', 1)[1]] = v
    if owner is not None:
        run = owner
    elif run is None and plants:
        run = plants.get('master', plants.get('actuator', next(iter(plants.values()))))
    return run, plants


def scenario_amplitude(flat, ref_y):
    """
    Return (amplitude m, where it came from) for the RMS %.

    In order: a stored ``scenario.amplitude``, the named scenario's, the scenario file's
    (a graph bag stores its path; read if it is still there and valid), the reference's.
    """
    for key in ('scenario.amplitude', 'amplitude'):
        v = flat.get(key)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0:
            return float(v), f'parameter {key}'
    name = flat.get('scenario')
    if isinstance(name, str) and name in SCENARIOS and SCENARIOS[name].kind == 'position':
        return SCENARIOS[name].amplitude, f'scenario {name}'
    if isinstance(name, str) and name.endswith(('.yaml', '.yml')) and os.path.isfile(name):
        try:
            sc = load_scenario(name)
        except ValueError:
            sc = None
        if sc is not None and sc.kind == 'position' and sc.amplitude:
            return sc.amplitude, f'scenario file {name}'
    if ref_y is not None and len(ref_y) > 1:
        return amplitude_from_reference(ref_y), 'reference'
    return float('nan'), 'unknown'


# --------------------------------------------------------------------------
# from a bag
def _opt(fn, bag, ns):
    """Return fn(bag, ns) or None when the topic is missing or malformed."""
    try:
        return fn(bag, ns)
    except reader.BagError:
        return None


def _actuator_from_bag(bag, ns, t0):
    t_ns, y = reader.joint_position(bag, ns)
    t = (t_ns - t0) * 1e-9
    act = ActuatorView(ns, t, y)
    eff = _opt(reader.joint_effort, bag, ns)
    if eff is not None:
        act.tau = _hold((eff[0] - t0) * 1e-9, eff[1], t, np.nan)
    ref = _opt(reader.reference, bag, ns)
    if ref is not None:
        act.ref = _hold((ref[0] - t0) * 1e-9, ref[1], t, np.nan)
    else:
        fref = _opt(lambda b, n: reader.series(
            b, reader.topic_name(n, 'force_reference'), lambda m: m.wrench.force.x),
            bag, ns)
        if fref is not None:
            col = _hold((fref[0] - t0) * 1e-9, fref[1], t, np.nan)
            act.ref = np.column_stack([col, np.zeros((len(t), 3))])
    val = _opt(reader.valve_states, bag, ns)
    if val is not None:
        act.valve_t = (val[0] - t0) * 1e-9
        act.valves = val[1]
    duty = _opt(reader.duty_cycles, bag, ns)
    if duty is not None:
        act.duty = _hold((duty[0] - t0) * 1e-9, duty[1], t, np.nan)
    st = _opt(reader.controller_state, bag, ns)
    if st is not None:
        act.state = _hold((st[0] - t0) * 1e-9, st[1], t, np.nan)
        act.state_labels = tuple(st[2])
        if 'fault' in act.state_labels:
            # counted per message like the valve switches: one controller_state per sample
            act.fault = st[1][:, act.state_labels.index('fault')].astype(np.uint8)
    lc = _opt(reader.load_cell, bag, ns)
    if lc is not None:
        act.force = _hold((lc[0] - t0) * 1e-9, lc[1], t, np.nan)
    ext = _opt(lambda b, n: reader.series(
        b, reader.topic_name(n, 'external_force'), lambda m: m.wrench.force.x), bag, ns)
    if ext is not None:
        act.hand_force = _hold((ext[0] - t0) * 1e-9, ext[1], t, np.nan)
    pr = _opt(reader.pressures, bag, ns)
    if pr is not None:
        both = _hold((pr[0] - t0) * 1e-9, pr[1], t, np.nan)
        act.p_p, act.p_n = both[:, 0], both[:, 1]
    return act


def from_bag(path):
    """
    Read a bag into a RunView.

    Raises reader.BagError if ``path`` is not a bag or holds no joint_states of any
    actuator; a bag cut short is read as far as it goes (``truncated``).
    """
    bag = reader.read_bag(path)
    names = [ns for ns in NAMESPACES if f'/{ns}/joint_states' in bag.topics]
    if not names:
        found = sorted({t.split('/')[1] for t in bag.topics if t.count('/') >= 2})
        if bag.truncated and not bag.topics:
            raise reader.BagError(f'{path}: bag holds no messages ({bag.message})')
        raise reader.BagError(f'{path}: no <ns>/joint_states for ns in '
                              f'{", ".join(NAMESPACES)} (namespaces found: {found})')
    t0 = min(int(bag.topics[f'/{ns}/joint_states'].t_ns[0]) for ns in names
             if len(bag.topics[f'/{ns}/joint_states']))
    acts = {ns: _actuator_from_bag(bag, ns, t0) for ns in names}
    if 'master' in acts and 'slave' in acts:
        kind = 'teleop'
        # the two series of a cut bag may end at different samples: keep the common part
        n = min(acts['master'].n, acts['slave'].n)
        for a in acts.values():
            _cut(a, n)
    else:
        kind = 'position'
    flat = flat_parameters(bag.parameters)
    # offline bags store 'controller'; a recorded graph the position law as 'law'
    controller = flat.get('controller', flat.get('/actuator/position_controller.law',
                                                 flat.get('/slave/position_controller.law', '')))
    seed, seeds = run_seeds(bag.parameters)
    view = RunView(str(path), kind, acts, flat, scenario=str(flat.get('scenario', '')),
                   controller=str(controller), seed=seed,
                   truncated=bag.truncated, message=bag.message,
                   interrupted=bool(flat.get('interrupted', False)))
    view.seeds = seeds
    if isinstance(flat.get('wall_s'), (int, float)):
        view.wall_s = float(flat['wall_s'])
    wp = flat.get('slave_plant.wall_position', flat.get('/slave/plant_sim.plant.wall_position'))
    if isinstance(wp, (int, float)):
        view.wall_position = float(wp)
    main = view.main
    view.amplitude, view.amplitude_source = scenario_amplitude(
        flat, None if main.ref is None else main.ref[:, 0])
    return view


def _cut(act, n):
    """Keep the first n samples of every per-sample array of act."""
    if act.n == n:
        return
    t_end = act.t[n - 1] if n else -np.inf
    for name in ('t', 'y', 'y_true', 'ref', 'duty', 'state', 'fault', 'force', 'tau',
                 'hand_force', 'p_p', 'p_n'):
        v = getattr(act, name)
        if v is not None:
            setattr(act, name, v[:n])
    if act.valve_t is not None:
        keep = act.valve_t <= t_end + 1e-12
        act.valve_t, act.valves = act.valve_t[keep], act.valves[keep]


# --------------------------------------------------------------------------
# from an offline run
def from_result(result, scenario=None):
    """Build a RunView from a core.loop.experiment.RunResult (keeps the true position)."""
    acts = {}
    for name, trace in result.actuators.items():
        d = trace.data
        acts[name] = ActuatorView(
            name, np.asarray(result.t), d['y'], y_true=d['y_true'], ref=d['ref'],
            valves=d['valves'], valve_t=np.asarray(result.t), duty=d['duty'],
            state=np.column_stack([d[k] for k in STATE_LABELS]),
            state_labels=STATE_LABELS, fault=d['fault'], force=d['force'],
            tau=d['tau'], hand_force=d.get('hand_force'), p_p=d['p_p'], p_n=d['p_n'])
    kind = 'teleop' if 'master' in acts else 'position'
    flat = {f'{g}.{k}': v for g, vals in result.params.items() for k, v in vals.items()}
    view = RunView(f'run {result.scenario} {result.controller}', kind, acts, flat,
                   result.scenario, result.controller, result.seed,
                   seeds=dict(result.plant_seeds),
                   interrupted=result.interrupted, wall_s=result.wall_s)
    if 'slave_plant.wall_position' in flat:
        view.wall_position = float(flat['slave_plant.wall_position'])
    if scenario is not None and scenario.kind == 'position':
        view.amplitude, view.amplitude_source = scenario.amplitude, f'scenario {scenario.name}'
    else:
        flat['scenario'] = result.scenario
        view.amplitude, view.amplitude_source = scenario_amplitude(
            flat, None if view.main.ref is None else view.main.ref[:, 0])
    return view
