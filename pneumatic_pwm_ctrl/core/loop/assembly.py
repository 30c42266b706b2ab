"""
One assembly: the block of every node kind, built from its parameter groups.

The offline runner (core/loop/experiment.py), the nodes, the ablations and the composed
processes all build their objects here, so a node and an offline run hold the same
objects.  A block is built from ``groups`` ({group name: ParamSet}, as
Scenario.groups() or a node's declared parameters give them) and owns them:
``set_params(changes)`` takes changed groups while running and passes each to every
object derived from it (the law, its model, the soft limit, ...); nothing keeps a
second copy.  Per-sample methods follow core/loop/graph.py FLOW:

* :class:`PlantBlock`         ``sample(t) -> Measurement``; ``apply(t, t_next, valves, f)``
* :class:`ReferenceBlock`     ``step(t, sensors) -> (y_d, y_d', y_d'', y_d''')``
* :class:`ControllerBlock`    ``step(t, sensors, reference) -> duty``; ``output`` holds
  the law's ControlOutput, ``fault`` / ``reason`` the safe state's cause
* :class:`SchedulerBlock`     ``step(t, duty) -> valves U1..U4``
* :class:`OperatorBlock`      ``step(t, sensors) -> hand force (N)``
* :class:`CoordinatorBlock`   ``slave_reference(t, master, slave)``,
  ``master_force_reference(t, master, slave)`` (one link step per sample)

Variants (the ablations) pass their own plant class in ``factories``; nothing here
reads a global.
"""

from typing import Optional, Sequence

from ..experiments.references import make_reference
from ..experiments.scenarios import make_disturbance
from ..laws import registry as laws
from ..laws.controllers import make_position_controller
from ..laws.force import ForceController
from ..laws.position import uses_pwm
from ..params import RigParams
from ..plant.cylinder import PneumaticPlant
from ..plant.measurement import Measurement
from ..pwm.scheduler import make_scheduler
from ..safety.arming import Arming
from ..safety.guard import (FAULT_CODES, GuardedLaw, ReturnDrive, SAFE_OUTPUT, soft_limit_recovery,
                            SoftLimit)
from ..teleop.link import TeleopLink
from ..teleop.operator import HandImpedance, OperatorIntent


def model_rig(groups: dict) -> RigParams:
    """Return the controller side's rig: ``rig`` with the ``model`` overrides applied."""
    return groups['model'].resolve(groups['rig'])


class Block:
    """Base: owns its parameter groups; subclasses route changes in ``_apply``."""

    def __init__(self, groups):
        self.groups = groups

    def set_params(self, changes: dict) -> None:
        """Take changed groups ({name: ParamSet}) while running."""
        changes = {g: v for g, v in changes.items() if g in self.groups}
        self.groups.update(changes)
        if changes:
            self._apply(changes)

    def _apply(self, changes):
        """Pass the changed groups on to the objects derived from them."""


class PlantBlock(Block):
    """
    The simulated rig (core.plant.cylinder.PneumaticPlant), the scenario's disturbance, its arming.

    The valve side arms as on the rig (core.safety.arming.Arming): a valve command reaches the
    valves only once a sensor sample passed the plausibility rule; offline the block
    observes its own samples (``observe_arming``), a node feeds them through its
    lifecycle and hands its Arming in; ``arming=False``: no valve side of its own (the
    fake rig's plant, whose valves the valve driver arms).
    """

    def __init__(self, groups, seed=0, disturbance=None, plant_cls=PneumaticPlant,
                 arming=None, observe_arming=True):
        super().__init__(groups)
        self.plant = plant_cls(groups['rig'], groups['plant'], seed)
        self.disturbance = make_disturbance(disturbance) if disturbance else None
        if arming is None:
            arming = Arming(groups['rig'], groups['arming'], auto_arm=True)
        self.arming = arming or None
        self.observe_arming = observe_arming and self.arming is not None

    def sample(self, t: float) -> Measurement:
        """Return the sensor sample at time t."""
        meas = self.plant.measure(t)
        if self.observe_arming:
            self.arming.observe(meas)
        return meas

    def apply(self, t: float, t_next: float, valves: Sequence[int],
              f_ext: float = 0.0) -> Sequence[int]:
        """
        Command ``valves`` at t (M1 unless armed) and integrate to t_next under f_ext (N).

        Return the valves applied.
        """
        if self.disturbance is not None:
            f_ext = self.disturbance(t) + f_ext
        if self.arming is not None:
            valves = self.arming.gate(valves)
        self.plant.command(t, valves)
        self.plant.advance(t_next, f_ext)
        return valves

    def _apply(self, changes):
        self.plant.set_params(changes.get('rig'), changes.get('plant'))
        if self.arming is not None and ('rig' in changes or 'arming' in changes):
            self.arming.set_params(changes.get('rig'), changes.get('arming'))


class ReferenceBlock(Block):
    """The position reference of the ``reference`` group (core/experiments/references.py)."""

    def __init__(self, groups):
        super().__init__(groups)
        self.reference = make_reference(groups['reference'].spec_dict())

    def step(self, t: float, sensors=None) -> tuple:
        """Return (y_d, y_d', y_d'', y_d''') at time t."""
        return self.reference.sample(t)

    def _apply(self, changes):
        self.reference = make_reference(self.groups['reference'].spec_dict())


class ControllerBlock(Block):
    """
    A law behind the safety layer (core.safety.guard.GuardedLaw) with its soft limit.

    ``law`` is a position law name (MBC3/5/7/9, SC3, SC7) or ``FORCE3`` / ``FORCE7``
    (the master's force law).  The soft limits sit at +-(rig.stroke/2 - margin): they
    protect the real cylinder, whatever the model believes.  What a trip does is
    ``safety.soft_limit_recovery`` (core.safety.guard.soft_limit_recovery: ``auto`` returns
    when ``simulated``, the loop's plant is plant_sim, and holds otherwise).
    ``fault_code`` is the sample's core.safety.guard.FAULT_CODES number (0: the law ran).
    """

    def __init__(self, groups, law, simulated=False):
        super().__init__(groups)
        self.law_name = law.upper()
        self.simulated = bool(simulated)
        self.rate = groups['sampling'].rate
        self.pressure_sum = None      # MBC9 set point from a topic (Pa); None: the group's
        self.soft_limit = SoftLimit.from_params(groups['safety'], groups['rig'].stroke)
        self.guard = GuardedLaw(self.make_law, self.soft_limit)
        self._set_recovery()
        self.output = SAFE_OUTPUT
        self.fault = self.reason = ''
        self.fault_code = 0

    @property
    def recovery(self) -> str:
        """Return what a soft-limit trip does now: 'hold' or 'return'."""
        return soft_limit_recovery(self.groups['safety'], self.simulated)

    def _set_recovery(self):
        hold = self.recovery == 'hold'
        self.soft_limit.latch = hold
        self.guard.make_return = None if hold else self.make_return

    def make_return(self, t: float, y: float) -> ReturnDrive:
        """Return the ReturnDrive that starts at time t from position y (m)."""
        g = self.groups
        return ReturnDrive(t, y, self.soft_limit, g['safety'], model_rig(g), g.get('estimator'),
                           g.get('sc'), self.rate, not uses_pwm(self.law_name))

    @property
    def law(self):
        """Return the running law object (a fresh one after every safe state)."""
        return self.guard.law

    def make_law(self):
        """Return a fresh law from the current groups."""
        g = self.groups
        entry = laws.law(self.law_name)
        if entry.family == 'FORCE':
            return ForceController(entry.modes, g['force'], model_rig(g), self.rate)
        law = make_position_controller(self.law_name, self.rate, g.get('mbc'), g.get('sc'),
                                       model_rig(g), g.get('estimator'), g.get('stiffness'))
        if self.pressure_sum is not None:
            law.set_pressure_sum(self.pressure_sum)
        return law

    def set_pressure_sum(self, pressure_sum: float) -> None:
        """MBC9: hold P_P + P_N at ``pressure_sum`` (Pa), also across law restarts."""
        self.law.set_pressure_sum(pressure_sum)
        self.pressure_sum = float(pressure_sum)

    def step(self, t: float, sensors: Measurement, reference) -> Sequence[float]:
        """Return the duty 9-vector for this sample (M1 while a fault holds)."""
        out, self.fault, self.reason = self.guard.step(t, sensors, reference)
        self.fault_code = FAULT_CODES[self.fault]
        self.output = out
        return out.duty

    def _apply(self, changes):
        law, g = self.law, self.groups
        if 'rig' in changes or 'model' in changes:
            law.set_params(model=model_rig(g))
        for name in law.PARAM_GROUPS:
            if name in changes:
                law.set_params(**{name: changes[name]})
        if 'stiffness' in changes:
            self.pressure_sum = None      # the group's set point replaces the topic's
        if 'safety' in changes or 'rig' in changes:
            self.soft_limit.set_window(SoftLimit.from_params(g['safety'], g['rig'].stroke))
            self._set_recovery()


class SchedulerBlock(Block):
    """The PWM scheduler (core/pwm/scheduler.py); one-slot periods for the switched laws."""

    def __init__(self, groups, mode_per_sample=False):
        super().__init__(groups)
        slots = 1 if mode_per_sample else None
        self.scheduler = make_scheduler(groups['pwm'], groups['sampling'], model_rig(groups),
                                        slots)

    def step(self, t: float, duty: Sequence[float]) -> tuple:
        """Return the valve states U1..U4 of this slot."""
        return self.scheduler.step(t, duty)

    def _apply(self, changes):
        if 'rig' in changes or 'model' in changes:
            self.scheduler.set_params(model_rig(self.groups))


class OperatorBlock(Block):
    """The simulated hand on the master (core.teleop.operator.HandImpedance)."""

    def __init__(self, groups, duration):
        super().__init__(groups)
        op = groups['operator']
        self.hand = HandImpedance(op, OperatorIntent(op, duration))

    def step(self, t: float, sensors: Measurement) -> float:
        """Return the hand force on the master (N, along +y) at time t."""
        return self.hand.force(t, sensors.y, sensors.velocity)

    def _apply(self, changes):
        self.hand.set_params(self.groups['operator'])


class CoordinatorBlock(Block):
    """
    The force-position coupling across the master-slave link (core.teleop.link.TeleopLink).

    Both outputs of a sample come from one step of the link with both sites' inputs
    of that sample (core/loop/graph.py FLOW): the first call for a sample runs it, the
    second returns its other half.  Realtime nodes, whose two inputs do not arrive
    together, call the link's sites directly (``link.send_master`` ...).
    """

    def __init__(self, groups):
        super().__init__(groups)
        self.link = TeleopLink(groups['teleop'], groups['sampling'])
        self._t = None
        self._out = None

    def step(self, t: float, master: Measurement, slave: Measurement) -> tuple:
        """Return (slave reference, master tau_d) at t from the two sensor samples."""
        if t != self._t:
            self._out = self.link.step(t, master.y, slave.force)
            self._t = t
        return self._out

    def slave_reference(self, t: float, master: Measurement, slave: Measurement) -> tuple:
        """Return the slave's reference (y_d, y_d', y_d'', y_d''') at t."""
        return self.step(t, master, slave)[0]

    def master_force_reference(self, t: float, master: Measurement,
                               slave: Measurement) -> float:
        """Return the master's force reference tau_d (N) at t."""
        return self.step(t, master, slave)[1]


def build(part, groups: dict, scenario=None, factories: Optional[dict] = None,
          arming: Optional[Arming] = None) -> Block:
    """
    Return the block of a core.loop.wiring.Part from its groups: the one kind-to-block map.

    The offline runner and the nodes (nodes/params.py NodeParams.block) both build here.
    ``scenario`` (core.experiments.scenarios.Scenario) gives a plant its disturbance and the
    operator the run length; ``factories`` maps a kind to a replacement class
    (the plant class for 'plant_sim'); ``arming``: a plant node's own core.safety.arming
    Arming, fed by its lifecycle (offline, None: the block arms on its own samples).
    """
    factories = factories or {}
    kind, params = part.kind, part.params
    if kind == 'plant_sim':
        return PlantBlock(groups, params.get('seed', 0),
                          scenario.disturbance if scenario is not None else None,
                          factories.get('plant_sim', PneumaticPlant), arming=arming,
                          observe_arming=arming is None)
    if kind == 'reference_generator':
        return ReferenceBlock(groups)
    simulated = params.get('simulated_plant', False)
    if kind == 'position_controller':
        return ControllerBlock(groups, params.get('law', 'MBC7'), simulated)
    if kind == 'force_controller':
        return ControllerBlock(groups, laws.force_law_name(params.get('modes', 7)), simulated)
    if kind == 'pwm_scheduler':
        return SchedulerBlock(groups, params.get('mode_per_sample', False))
    if kind == 'operator_sim':
        return OperatorBlock(groups, params.get('duration') or scenario.duration)
    if kind == 'teleop_coordinator':
        return CoordinatorBlock(groups)
    raise ValueError(f'no block for node kind {kind!r}')
