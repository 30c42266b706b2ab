"""
The offline runner: any core.loop.wiring.Loop stepped sample by sample, no ROS.

The loop is the one wiring of the experiment (core/loop/wiring.py); every part becomes the
block core/loop/assembly.py builds for its node kind, with the groups the scenario gives
its namespace, and the blocks run in the order of the data flow of core/loop/graph.py
FLOW, which is the order the ROS graph follows in lockstep: at t_k = k T_s the plants
publish their sensor sample, then each block runs once its inputs of sample k exist
(reference, coordinator, operator, laws, schedulers), then each plant takes its
valve command (and external force) and integrates to t_{k+1}.  Every law runs behind
the same core.safety.guard.GuardedLaw as in the controller nodes.  Runs stop cleanly on
KeyboardInterrupt and keep what was simulated (``interrupted`` is then True).
"""

from dataclasses import dataclass, field
import time
from typing import Callable, Optional, Sequence

import numpy as np

from . import assembly
from .graph import FLOW, PLANT_INPUTS, resolve, signal
from .wiring import loop_for
from ..experiments.metrics import (control_result, position_metrics, safe_state_metrics,
                                   teleop_metrics, teleop_truth_metrics)
from ..experiments.scenarios import GROUPS as SCENARIO_GROUPS
from ..topics import LAW_STATE_FIELDS

#: The scalar columns of a trace, in the order ActuatorTrace.record writes them: sensors,
#: truth, the law's outputs (core/topics.py LAW_STATE_FIELDS, controller_state without
#: ``fault``) and the external force.
ACTUATOR_FIELDS = (('y', 'y_true', 'v_true', 'p_p', 'p_n', 'force', 'tau')
                   + LAW_STATE_FIELDS + ('external_force',))


@dataclass
class ActuatorTrace:
    """
    Per-sample arrays of one actuator; duty (N, 9), valves (N, 4), ref (N, 4).

    ``fault`` is the controller's safe-state cause of each sample as a
    core.safety.guard.FAULT_CODES number (0: the law ran; controller_state's ``fault``).
    The arrays are column views of two preallocated tables (floats; valves and fault
    as uint8), so a sample is recorded with two row writes.
    """

    n: int
    data: dict = field(default_factory=dict)

    def __post_init__(self):
        width = len(ACTUATOR_FIELDS)
        self._floats = np.zeros((self.n, width + 4 + 9))
        self._bytes = np.zeros((self.n, 5), dtype=np.uint8)
        for i, k in enumerate(ACTUATOR_FIELDS):
            self.data[k] = self._floats[:, i]
        self.data['ref'] = self._floats[:, width:width + 4]
        self.data['duty'] = self._floats[:, width + 4:]
        self.data['valves'] = self._bytes[:, :4]
        self.data['fault'] = self._bytes[:, 4]

    def record(self, k: int, meas, x: np.ndarray, ref, out, valves: Sequence[int],
               f_ext: float, fault: int = 0) -> None:
        """Store sample k (``fault``: the controller's FAULT_CODES number)."""
        r = ref if isinstance(ref, tuple) else (ref, 0.0, 0.0, 0.0)
        # ACTUATOR_FIELDS' order: sensors, truth, the law's outputs, the external force.
        self._floats[k] = (meas.y, x[0], x[1], meas.p_p, meas.p_n, meas.force, meas.tau,
                           *out[1:], f_ext, *r, *out.duty)
        self._bytes[k] = (*valves, fault)

    def truncate(self, n: int) -> None:
        """Keep the first n samples."""
        self.n = n
        for k, v in self.data.items():
            self.data[k] = v[:n]


@dataclass
class RunResult:
    """A finished (or interrupted) run: time, traces by actuator name, metrics."""

    scenario: str
    controller: str
    seed: int
    t: np.ndarray
    actuators: dict
    metrics: dict
    params: dict
    interrupted: bool = False
    wall_s: float = 0.0
    plant_seeds: dict = field(default_factory=dict)   # {actuator: its plant's noise seed}


class LoopRunner:
    """
    The blocks of a loop wired by the data flow, ready to step.

    ``blocks`` maps each part to its block; ``groups`` each part to its groups.
    ``factories`` replaces block classes (the ablations' plant variants).
    """

    def __init__(self, loop, scenario, factories=None):
        self.loop = loop
        self.scenario = scenario
        self.groups = {p: scenario.groups(p.namespace) for p in loop.parts}
        self.blocks = {p: assembly.build(p, self.groups[p], scenario, factories)
                       for p in loop.parts}
        self.dt = self.groups[loop.parts[0]]['sampling'].period
        self.plants = [(p, self.blocks[p]) for p in loop.plants]
        self._compile()

    def _compile(self):
        """Order the flow entries so that every input exists before it is read."""
        index = {}

        def slot(name):
            return index.setdefault(name, len(index))

        ready = {slot(signal(p.namespace, 'joint_states')) for p, _ in self.plants}
        todo = []
        for part in self.loop.parts:
            for out, ins, method in FLOW[part.kind]:
                todo.append((getattr(self.blocks[part], method),
                             [slot(signal(part.namespace, i)) for i in ins],
                             slot(signal(part.namespace, out))))
        steps = []
        while todo:
            runnable = [e for e in todo if all(i in ready for i in e[1])]
            if not runnable:
                names = {v: k for k, v in index.items()}
                missing = sorted({names[i] for e in todo for i in e[1] if i not in ready})
                raise ValueError(f'{self.loop.name}: no producer of {", ".join(missing)}')
            for e in runnable:
                todo.remove(e)
                ready.add(e[2])
                steps.append(e)
        self.steps = steps
        self.n_signals = len(index)
        self.sensor_slot = {p: index[signal(p.namespace, 'joint_states')]
                            for p, _ in self.plants}
        self.plant_inputs = {p: [index.get(resolve(p.namespace, n)) for n in PLANT_INPUTS]
                             for p, _ in self.plants}
        self.index = index

    def slot(self, namespace: str, topic: str) -> Optional[int]:
        """Return the value slot of a topic (None if nothing produces it)."""
        return self.index.get(signal(namespace, topic))

    def run(self, duration, progress=None):
        """Run ``duration`` s; return (n samples done, traces by actuator, interrupted)."""
        dt = self.dt
        n = int(round(duration / dt))
        actuators = self.loop.actuators
        traces = {ns: ActuatorTrace(n) for ns in actuators}
        controllers = {p.namespace: self.blocks[p] for p in self.loop.parts
                       if p.kind in ('position_controller', 'force_controller')}
        ref_slot = {ns: self.slot(ns, 'reference') if self.slot(ns, 'reference') is not None
                    else self.slot(ns, 'force_reference') for ns in actuators}
        plants = [(block, self.sensor_slot[p], *self.plant_inputs[p], traces[p.namespace],
                   ref_slot[p.namespace], controllers[p.namespace])
                  for p, block in self.plants]
        for p, _ in self.plants:
            if self.plant_inputs[p][1] is not None:    # an operator pushes on this plant
                traces[p.namespace].data['hand_force'] = traces[p.namespace].data[
                    'external_force']
        steps = self.steps
        vals = [None] * self.n_signals
        every = max(1, int(round(1.0 / dt)))
        k = 0
        try:
            for k in range(n):
                t = k * dt
                for block, s_slot, *_ in plants:
                    vals[s_slot] = block.sample(t)
                for fn, ins, out in steps:
                    vals[out] = fn(t, *[vals[i] for i in ins])
                t_next = (k + 1) * dt
                for block, s_slot, v_in, f_in, trace, r_slot, ctrl in plants:
                    f_ext = vals[f_in] if f_in is not None else 0.0
                    valves = vals[v_in]
                    trace.record(k, vals[s_slot], block.plant.x, vals[r_slot], ctrl.output,
                                 valves, f_ext, ctrl.fault_code)
                    block.apply(t, t_next, valves, f_ext)
                if progress and (k + 1) % every == 0:
                    progress((k + 1) / n, t_next)
            k = n
            interrupted = False
        except KeyboardInterrupt:
            interrupted = True
            for trace in traces.values():
                trace.truncate(k)
        return k, traces, interrupted


def run_loop(loop, scenario, progress: Optional[Callable] = None,
             factories: Optional[dict] = None) -> RunResult:
    """Run ``loop`` on ``scenario`` for its duration; return a RunResult."""
    runner = LoopRunner(loop, scenario, factories)
    t0 = time.perf_counter()
    n, traces, interrupted = runner.run(scenario.duration, progress)
    wall = time.perf_counter() - t0
    dt = runner.dt
    t = np.arange(n) * dt
    actuators = {ns.strip('/'): tr for ns, tr in traces.items()}
    if loop.name == 'teleop_pair':
        slave = runner.groups[loop.part('plant_sim', '/slave')]['plant']
        m, s = actuators['master'].data, actuators['slave'].data
        metrics = teleop_metrics(t, m, s, slave.wall_position) if n > 1 else {}
        if n > 1:
            metrics.update(teleop_truth_metrics(t, m, s, slave.wall_position))
        for name in ('master', 'slave'):
            metrics.update(safe_state_metrics(actuators[name].data['fault'], dt, f'{name}_'))
        controller = f"MBC{loop.part('force_controller').params['modes']}"
    else:
        d = actuators['actuator'].data
        metrics = position_metrics(t, d['y'], d['ref'][:, 0], d['valves'], scenario.amplitude,
                                   y_true=d['y_true']) if n > 1 else {}
        metrics.update(safe_state_metrics(d['fault'], dt))
        controller = loop.part('position_controller').params['law']
    metrics.update(simulated_s=n * dt, wall_s=wall, control_result=control_result(metrics))
    params = {g: scenario.build(g).to_dict() for g in SCENARIO_GROUPS}
    return RunResult(scenario.name, controller, loop.seed, t, actuators, metrics, params,
                     interrupted, wall, loop.plant_seeds())


def run(scenario, controller: str = 'MBC7', seed: int = 0,
        progress: Optional[Callable] = None, factories: Optional[dict] = None) -> RunResult:
    """Run a scenario's loop (core.loop.wiring.loop_for) with ``controller`` and ``seed``."""
    return run_loop(loop_for(scenario, controller, seed), scenario, progress, factories)


def run_position(scenario, controller: str = 'MBC7', seed: int = 0,
                 progress: Optional[Callable] = None,
                 factories: Optional[dict] = None) -> RunResult:
    """Run the single position loop of a position scenario."""
    return run(scenario, controller, seed, progress, factories)


def run_teleop(scenario, controller: str = 'MBC7', seed: int = 0,
               progress: Optional[Callable] = None,
               factories: Optional[dict] = None) -> RunResult:
    """Run the teleoperation pair (E7); ``controller`` MBC3 | MBC7 sets the mode count."""
    return run(scenario, controller, seed, progress, factories)
