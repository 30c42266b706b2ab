"""
The closed loops as data: which node kinds run in which namespace, with what role.

A :class:`Loop` is the one wiring of an experiment: the offline runner
(core/loop/experiment.py) builds a block per part and steps them by the data flow of
core/loop/graph.py; the launcher (pneumatic_pwm_ctrl/launcher) starts a node per part, in the
composition asked for, all of them or one side's (Loop.parts_on: a host per side,
the shared parts with the clock owner); the recorder records the actuator
namespaces.  Node-level
parameters of a part (law, seed, clock owner, ...) are the node's own ROS
parameters; every rule the loop needs (an SC law runs one mode per sample; the
master waits for the operator's force; the clock owner waits for its peers; the
controllers know their plant is simulated, ``simulated_plant``, for
``safety.soft_limit_recovery: auto``) is derived here, once.
"""

from dataclasses import dataclass, field
from typing import Optional, Sequence

from .graph import NODES
from ..laws.position import POSITION_LAWS, uses_pwm

PAIR_MODES = (3, 7)


@dataclass(frozen=True, eq=False)
class Part:
    """One node of a loop: its kind (executable), namespace and node-level parameters."""

    kind: str
    namespace: str
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.kind not in NODES:
            raise ValueError(f'unknown node kind {self.kind!r}: one of {", ".join(NODES)}')

    @property
    def fqn(self) -> str:
        """Return the fully qualified node name, e.g. /actuator/plant_sim."""
        return f"{self.namespace.rstrip('/')}/{self.kind}"

    @property
    def side(self) -> str:
        """Return the actuator namespace the part belongs to ('/' for shared parts)."""
        return self.namespace


@dataclass(frozen=True)
class Loop:
    """A closed loop: its parts, the scenario it runs and the seed of its noise."""

    name: str
    parts: tuple
    scenario: str
    seed: int = 0

    @property
    def plants(self) -> list:
        """Return the plant parts, the clock owner first."""
        plants = [p for p in self.parts if p.kind == 'plant_sim']
        return sorted(plants, key=lambda p: not p.params.get('clock_owner', False))

    @property
    def actuators(self) -> tuple:
        """Return the actuator namespaces (one per plant or rig clock), the owner's first."""
        rigs = [p.namespace for p in self.parts if p.kind == 'rig_clock']
        return tuple(p.namespace for p in self.plants) + tuple(rigs)

    @property
    def is_rig(self) -> bool:
        """Tell whether the loop runs the rig's drivers (core.loop.wiring.rig_position_loop)."""
        return any(p.kind == 'rig_clock' for p in self.parts)

    @property
    def sides(self) -> tuple:
        """Return the side names, one per actuator namespace, the clock owner's first."""
        return tuple(ns.strip('/') for ns in self.actuators)

    def side_of(self, part: Part) -> str:
        """
        Return the side (actuator namespace, no slash) a part runs on.

        An actuator's parts run on its side; a shared part (the coordinator, in the
        root namespace) runs on the clock owner's side, the master's in the pair: the
        side that owns the run's clock also hosts what couples the sides.
        """
        ns = part.namespace
        return ns.strip('/') if ns in self.actuators else self.sides[0]

    def parts_on(self, side: str) -> list:
        """Return the parts that run on ``side`` ('all' = every part)."""
        if side == 'all':
            return list(self.parts)
        if side not in self.sides:
            raise ValueError(f'{self.name} has no side {side!r}: use all, '
                             f'{", ".join(self.sides)}')
        return [p for p in self.parts if self.side_of(p) == side]

    def part(self, kind: str, namespace: Optional[str] = None) -> Part:
        """Return the part of ``kind`` (in ``namespace``); KeyError if there is none."""
        for p in self.parts:
            if p.kind == kind and (namespace is None or p.namespace == namespace):
                return p
        raise KeyError(f'{self.name} has no {kind} in {namespace}')

    def plant_seeds(self) -> dict:
        """Return {side: the sensor-noise seed of its plant} (the pair: master N, slave N+1)."""
        return {p.namespace.strip('/'): int(p.params.get('seed', 0)) for p in self.plants}

    def fqns(self, exclude: Sequence[str] = ()) -> list:
        """Return the fully qualified names of the parts not of a kind in ``exclude``."""
        return [p.fqn for p in self.parts if p.kind not in exclude]


def position_loop(law: str = 'MBC7', scenario: str = 'E1', seed: int = 0,
                  namespace: str = '/actuator') -> Loop:
    """
    Return the single position loop (Fig. 4): plant, reference, law, scheduler.

    ``law`` is one of core.laws.position.POSITION_LAWS; the scheduler runs one-slot periods
    for the switched laws (core.laws.position.uses_pwm).
    """
    law = law.upper()
    if law not in POSITION_LAWS:
        raise ValueError(f'unknown position law {law!r}: use {", ".join(POSITION_LAWS)}')
    parts = (
        Part('plant_sim', namespace, {'seed': seed, 'clock_owner': True}),
        Part('reference_generator', namespace),
        Part('position_controller', namespace, {'law': law, 'simulated_plant': True}),
        Part('pwm_scheduler', namespace, {'mode_per_sample': not uses_pwm(law)}),
    )
    return Loop('position_loop', parts, scenario, seed)


def rig_position_loop(law: str = 'MBC7', scenario: str = 'E1', seed: int = 0,
                      namespace: str = '/actuator', fake_rig: bool = False) -> Loop:
    """
    Return the position loop on the rig's drivers: one process, one sample clock.

    rig_clock (the sample clock: it releases the valve command, then samples the
    sensors), sensor_driver (``sample_clock`` external), valve_driver
    (``output_clock`` external), reference, law and scheduler as in
    :func:`position_loop`; the launcher starts them in one process (docs/rig.md).
    ``fake_rig``: the package's plant behind a fake IIO tree and fake valve lines
    (hardware/fake_rig.py), which also arms the valve driver by itself at its first
    plausible sample; on a rig the valve driver waits for ``activate``.  rig_clock is
    listed first: it creates the fake tree before sensor_driver opens it.
    """
    base = position_loop(law, scenario, seed, namespace)
    drivers = (
        Part('rig_clock', namespace, {'fake_rig': bool(fake_rig), 'seed': seed}),
        Part('sensor_driver', namespace, {'sample_clock': 'external'}),
        Part('valve_driver', namespace, {'output_clock': 'external', 'auto_arm': bool(fake_rig),
                                         'gpio_backend': 'external' if fake_rig else 'gpiod'}),
    )
    parts = drivers + tuple(p for p in base.parts if p.kind != 'plant_sim')
    return Loop('rig_position_loop', parts, scenario, seed)


def teleop_pair(modes: int = 7, scenario: str = 'E7', seed: int = 0) -> Loop:
    """
    Return the force-position teleoperation pair (Sec. V-C): /master, /slave, coupling.

    Master: plant (clock owner, waits for the operator's force), force law (one mode
    per sample), scheduler, operator.  Slave: plant (seed + 1), MBC law with the same
    mode count, scheduler.  The coordinator couples them from the root namespace.
    """
    if modes not in PAIR_MODES:
        raise ValueError(f'the pair runs 3 or 7 modes, not {modes!r}')
    parts = (
        Part('plant_sim', '/master', {'seed': seed, 'clock_owner': True,
                                      'wait_for_external_force': True,
                                      'lockstep_peers': '/slave'}),
        Part('force_controller', '/master', {'modes': modes, 'simulated_plant': True}),
        Part('pwm_scheduler', '/master', {'mode_per_sample': True}),
        Part('operator_sim', '/master'),
        Part('plant_sim', '/slave', {'seed': seed + 1}),
        Part('position_controller', '/slave', {'law': f'MBC{modes}',
                                               'simulated_plant': True}),
        Part('pwm_scheduler', '/slave', {'mode_per_sample': not uses_pwm(f'MBC{modes}')}),
        Part('teleop_coordinator', '/'),
    )
    return Loop('teleop_pair', parts, scenario, seed)


def loop_for(scenario, law: str = 'MBC7', seed: int = 0) -> Loop:
    """Return the loop a scenario runs: the pair for teleop scenarios (MBC3|MBC7 modes)."""
    if scenario.kind == 'teleop':
        modes = int(str(law).upper()[-1])
        if modes not in PAIR_MODES:
            raise ValueError(f'teleoperation runs 3 or 7 modes (MBC3 or MBC7), not {law!r}')
        return teleop_pair(modes, scenario.name, seed)
    return position_loop(law, scenario.name, seed)
