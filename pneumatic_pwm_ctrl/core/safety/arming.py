"""
Arming and emergency stop of the valve side, without ROS (docs/rig.md).

Every valve-side node (plant_sim, valve_driver) holds one :class:`Arming` and passes
each valve command through :meth:`Arming.gate`: the command goes out only while the
state is ``armed``; in every other state the valves get mode M1 (Table I: 0000,
both chambers sealed, core.safety.guard.CLOSED_VALVES).

States and events (the lifecycle node maps ``armed`` to *active*, the rest to
*inactive*):

* ``inactive``: start-up (``auto_arm`` false), after ``disarm`` and after a clear.
* ``waiting``: ``wait()`` (start-up with ``auto_arm`` true): arms by itself at the
  first sample :func:`arm_check` passes (``observe``).
* ``armed``: reached only from a sample that passed :func:`arm_check`, through
  ``arm(meas)`` (an activate request) or ``observe`` while waiting.
* ``estopped``: ``emergency_stop()`` from any state; latched: arm, wait, observe
  and disarm leave it, only ``clear()`` ends it, and it ends in ``inactive``, so
  the valves stay closed until someone arms again on purpose.

The plausibility rule (:func:`arm_check`) gates arming only: while armed, sensor
faults are the watchdogs' business (a chamber exhausted to P_E in normal operation
would fail the supply rule).
"""

import math
from typing import Optional, Sequence

from .guard import CLOSED_VALVES
from ..params import ArmingParams, RigParams

INACTIVE, WAITING, ARMED, ESTOPPED = 'inactive', 'waiting', 'armed', 'estopped'
STATES = (INACTIVE, WAITING, ARMED, ESTOPPED)


def supply_threshold(rig: RigParams, arming: ArmingParams) -> float:
    """Return the pressure (Pa abs) the higher chamber must reach: P_E + f (P_S - P_E)."""
    return rig.exhaust_pressure + arming.supply_fraction * (
        rig.supply_pressure - rig.exhaust_pressure)


def arm_check(meas, rig: RigParams, arming: ArmingParams) -> str:
    """
    Return '' if sensor sample ``meas`` (core Measurement) allows arming, else why not.

    Plausible: finite values; the position inside the stroke, |y| <= l/2 - margin;
    supply present, max(P_P, P_N) >= P_E + f (P_S - P_E) (``arming.supply_fraction``);
    no chamber above P_S (1 + ``arming.supply_margin``).
    """
    if meas is None:
        return 'no sensor sample yet'
    y, p_p, p_n = meas.y, meas.p_p, meas.p_n
    if not all(math.isfinite(v) for v in (y, p_p, p_n)):
        return 'a sensor value is not finite'
    half = rig.stroke / 2 - arming.position_margin
    if abs(y) > half:
        return f'position {y:.4f} m outside the stroke +-{half:.4f} m'
    high = max(p_p, p_n)
    need = supply_threshold(rig, arming)
    if high < need:
        return (f'no supply pressure: chambers read {p_p:.0f} / {p_n:.0f} Pa, the higher '
                f'must reach {need:.0f} Pa (charge them from the supply)')
    ceiling = rig.supply_pressure * (1.0 + arming.supply_margin)
    if high > ceiling:
        return (f'chamber pressure {high:.0f} Pa above the supply {rig.supply_pressure:.0f} '
                f'Pa (+{arming.supply_margin:.0%}): check the regulator and the sensors')
    return ''


class Arming:
    """
    The arming state machine of one valve side (see the module docstring).

    ``rig`` (RigParams) and ``arming`` (ArmingParams) set the plausibility rule;
    ``set_params`` takes new ones.  Every method that changes the state returns ''
    or the reason it refused; ``reason`` keeps the last refusal or the e-stop cause.
    Counters: ``held`` (commands replaced by M1), ``estops``, ``arms``.
    """

    def __init__(self, rig, arming, auto_arm=False):
        self.rig, self.arming = rig, arming
        self.state = WAITING if auto_arm else INACTIVE
        self.reason = ''
        self.counters = {'held_commands': 0, 'estops': 0, 'arms': 0}

    def set_params(self, rig: Optional[RigParams] = None,
                   arming: Optional[ArmingParams] = None) -> None:
        """Take a new rig or arming group (the rule of the next arming)."""
        self.rig = rig or self.rig
        self.arming = arming or self.arming

    @property
    def armed(self) -> bool:
        """Tell whether valve commands pass."""
        return self.state == ARMED

    @property
    def estopped(self) -> bool:
        """Tell whether an emergency stop is latched."""
        return self.state == ESTOPPED

    def check(self, meas) -> str:
        """Return '' if ``meas`` allows arming (arm_check with this side's rule)."""
        return arm_check(meas, self.rig, self.arming)

    def arm(self, meas) -> str:
        """Arm now if ``meas`` passes the rule; '' if armed (or already), else why not."""
        if self.state == ESTOPPED:
            return self._refuse(f'emergency stop latched ({self.reason}): clear it first')
        if self.state == ARMED:
            return ''
        why = self.check(meas)
        if why:
            return self._refuse(why)
        self.state = ARMED
        self.reason = ''
        self.counters['arms'] += 1
        return ''

    def wait(self) -> str:
        """Arm by itself at the next plausible sample; refused while e-stopped."""
        if self.state == ESTOPPED:
            return self._refuse(f'emergency stop latched ({self.reason}): clear it first')
        if self.state == INACTIVE:
            self.state = WAITING
        return ''

    def observe(self, meas) -> bool:
        """Take a sensor sample; return True if it armed a waiting side."""
        if self.state != WAITING:
            return False
        if self.check(meas):
            return False
        self.state = ARMED
        self.counters['arms'] += 1
        return True

    def disarm(self) -> str:
        """Back to inactive (valves closed); an e-stop stays latched."""
        if self.state != ESTOPPED:
            self.state = INACTIVE
        return ''

    def emergency_stop(self, cause: str = 'emergency stop') -> bool:
        """Latch the emergency stop (M1) from any state; True if it was new."""
        new = self.state != ESTOPPED
        if new:
            self.counters['estops'] += 1
            self.reason = cause
        self.state = ESTOPPED
        return new

    def clear(self) -> str:
        """Release a latched emergency stop into inactive; '' or why there was none."""
        if self.state != ESTOPPED:
            return self._refuse('no emergency stop latched')
        self.state = INACTIVE
        self.reason = ''
        return ''

    def gate(self, valves: Sequence[int]) -> Sequence[int]:
        """Return the valves to apply: ``valves`` while armed, else M1 (0000)."""
        if self.state == ARMED:
            return valves
        if tuple(valves) != CLOSED_VALVES:
            self.counters['held_commands'] += 1
        return CLOSED_VALVES

    def _refuse(self, why):
        if self.state != ESTOPPED:
            self.reason = why
        return why
