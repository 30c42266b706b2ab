"""
Safe states, stamp gates, sensor plausibility and soft position limits (MODEL.md s.11).

Plain Python, no ROS: the nodes wrap these, tests drive them directly.  Time is an
argument everywhere (integer ns for stamps, float s elsewhere).

- :data:`SAFE_DUTY` is mode M1 (Table I: every valve closed, both chambers sealed),
  :data:`CLOSED_VALVES` its U1..U4.  Every watchdog and limit falls back to it.
- :class:`StampGate` accepts a stream's header stamps only fresh and in order:
  realtime against the receiver's clock (``max_age`` / ``max_lead``), lockstep on
  the sample grid and ahead of the last answered sample.
- :class:`SensorBounds` rejects finite values no rig produces (a position far off
  the stroke, a pressure above ``max_pressure``), before they reach a law's filters.
- :class:`SoftLimit` trips when the piston leaves the soft window
  ``[-l/2 + margin, l/2 - margin]``; it clears once the piston is back inside by the
  hysteresis (``return``) or only on request (``hold``, latched); after a release on
  request it re-trips only if the excursion grows.
- :class:`ReturnDrive` is the safe law of ``safety.soft_limit_recovery: return``: it
  pulls the piston back inside the window at a bounded duty, then the law resumes.
- :class:`GuardedLaw` is a law's step behind the soft limit and the output check,
  the same object in the controller nodes and in the offline runner.
- :class:`ReferenceWatchdog` watches a controller's reference stream (realtime): a
  reference older than ``safety.reference_timeout`` is replaced by a hold of the
  measured state for ``safety.reference_hold`` s, then the safe state until a fresh
  reference returns (a silent link, a master side that died).

What a trip does (``safety.soft_limit_recovery``, :func:`soft_limit_recovery`):
``hold`` latches duty M1 until ``~/clear_fault`` (on hardware a trip may be a sensor
fault, so a person decides); ``return`` runs the return drive (in simulation a trip
is a real excursion, and M1 alone leaves a piston that coasted past the window
outside it for the rest of the run); ``auto`` is ``return`` on a simulated plant and
``hold`` otherwise.
"""

import math
from typing import Optional

from .validation import check_duty
from ..laws.position import build_surface, ControlOutput
from ..params import EstimatorParams, SafetyParams, SCParams

SAFE_DUTY = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
CLOSED_VALVES = (0, 0, 0, 0)

#: The controller's safe-state causes as numbers: the ``fault`` field of
#: controller_state and of the runner's traces (0: the law runs).
#: ``reference_hold`` is the law holding the measured position (the reference went
#: silent), ``no_reference`` the duty M1 after the hold (ReferenceWatchdog).
FAULT_CODES = {'': 0, 'soft_limit': 1, 'law_output_invalid': 2, 'no_sensor_data': 3,
               'no_reference': 4, 'reference_hold': 5}
FAULT_NAMES = {code: name for name, code in FAULT_CODES.items()}


def soft_limit_recovery(safety: SafetyParams, simulated: bool) -> str:
    """Return 'hold' or 'return': safety.soft_limit_recovery, 'auto' by ``simulated``."""
    mode = safety.soft_limit_recovery
    if mode == 'auto':
        return 'return' if simulated else 'hold'
    return mode


#: Lockstep: a stamp more than this many samples past the last answered one cannot
#: be live (nothing of sample k + 2 exists before sample k was answered).
LOCKSTEP_LEAD = 2


class StampGate:
    """
    Header-stamp checks of one input stream.

    ``check(t_ns, now_ns, floor_ns)`` returns '' or the reason the stamp is
    refused; ``accept(t_ns)`` records an accepted stamp.  ``floor_ns`` is the last
    sample the receiver answered (lockstep) and defaults to the last accepted stamp.
    """

    def __init__(self, topic, dt_ns, lockstep, max_age, max_lead):
        self.topic = topic
        self.dt_ns = int(dt_ns)
        self.lockstep = lockstep
        self.max_age_ns = int(max_age * 1e9)
        self.max_lead_ns = int(max_lead * 1e9)
        self.last = None

    def check(self, t_ns: int, now_ns: Optional[int] = None,
              floor_ns: Optional[int] = None) -> str:
        """Return '' if a message stamped t_ns (int ns) may be used, else the reason."""
        floor = self.last if floor_ns is None else floor_ns
        if t_ns < 0:
            return f'{self.topic} stamp {t_ns} ns is negative'
        if self.lockstep:
            if t_ns % self.dt_ns:
                return f'{self.topic} stamp {t_ns} ns is off the sample grid'
            if floor is not None and floor >= 0:
                if t_ns <= floor:
                    return f'{self.topic} stamp {t_ns} ns is stale (answered {floor} ns)'
                if t_ns > floor + LOCKSTEP_LEAD * self.dt_ns:
                    return f'{self.topic} stamp {t_ns} ns is ahead of the lockstep chain'
            return ''
        if now_ns is not None:
            age = now_ns - t_ns
            if age > self.max_age_ns:
                return f'{self.topic} stamp is stale ({age * 1e-6:.1f} ms old)'
            if -age > self.max_lead_ns:
                return f'{self.topic} stamp is {-age * 1e-6:.1f} ms in the future'
        if floor is not None:
            if t_ns == floor:
                return f'{self.topic} stamp duplicates the previous one'
            if t_ns < floor:
                return f'{self.topic} stamp is out of order ({(floor - t_ns) * 1e-6:.1f} ms back)'
        return ''

    def accept(self, t_ns: int) -> None:
        """Record t_ns as the stream's newest accepted stamp."""
        self.last = t_ns


def protocol_sample(what: str, t_ns: int, dt_ns: int, low: int,
                    high: int) -> tuple:
    """
    Return (k, '') for a lockstep protocol stamp on the grid with low <= k <= high.

    Else (None, reason).  For /clock and lockstep_ready, whose window is set by the
    protocol (a peer is never beyond the owner's published sample + 1, never goes
    back), not by an answered sample as in :class:`StampGate`.
    """
    if t_ns % dt_ns:
        return None, f'{what} stamp {t_ns} ns is off the {dt_ns} ns sample grid'
    k = t_ns // dt_ns
    if not low <= k <= high:
        return None, f'{what} sample {k} outside [{low}, {high}]'
    return k, ''


class SensorBounds:
    """Plausibility ranges of sensor values (``safety.*`` and the model stroke l)."""

    def __init__(self, safety, stroke=2.0):
        self.y_max = stroke / 2 + safety.position_slack
        self.p_max = safety.max_pressure
        self.v_max = safety.max_speed
        self.f_max = safety.max_force

    def joint_state(self, y: float, v: float, tau: float) -> str:
        """Return '' or why position y (m), velocity v (m/s), effort tau (N) are refused."""
        if not (math.isfinite(y) and math.isfinite(v) and math.isfinite(tau)):
            return 'joint_states has a non-finite value'
        if abs(y) > self.y_max:
            return f'joint_states position {y} m is outside +-{self.y_max} m'
        if abs(v) > self.v_max:
            return f'joint_states velocity {v} m/s exceeds {self.v_max} m/s'
        if abs(tau) > self.f_max:
            return f'joint_states effort {tau} N exceeds {self.f_max} N'
        return ''

    def joint_state_msg(self, msg, topic: str = 'joint_states') -> tuple:
        """Return ((y, v, tau), '') from a JointState-shaped message, or (None, reason)."""
        if len(msg.position) != 1 or len(msg.velocity) != 1 or len(msg.effort) != 1:
            return None, f'{topic} needs one position, velocity and effort'
        y, v, tau = msg.position[0], msg.velocity[0], msg.effort[0]
        reason = self.joint_state(y, v, tau)
        if reason:
            return None, reason.replace('joint_states', topic, 1)
        return (y, v, tau), ''

    def pressure(self, name: str, p: float) -> str:
        """Return '' or why chamber pressure p (Pa, absolute) is refused."""
        if not math.isfinite(p) or p <= 0.0 or p > self.p_max:
            return f'{name} {p} Pa is not a pressure in (0, {self.p_max}] Pa'
        return ''

    def force(self, name: str, f: float) -> str:
        """Return '' or why force f (N) is refused."""
        if not math.isfinite(f) or abs(f) > self.f_max:
            return f'{name} {f} N is not a force within +-{self.f_max} N'
        return ''


class SoftLimit:
    """
    Soft position limits [low, high] (m) with hysteresis.

    ``update(y)`` returns True while the loop must stay in its safe state.  It trips
    when y leaves the window.  Unlatched (``latch=False``, the return drive) it clears
    by itself once y is back inside by ``hysteresis``; latched it holds until
    ``clear(y)``.  ``clear(y)`` releases it at once (the law may then pull the piston
    back), and it trips again if the excursion grows by ``hysteresis``.
    """

    def __init__(self, low, high, hysteresis, latch=False):
        if not low < high:
            raise ValueError(f'soft limits need low < high, got [{low}, {high}] m')
        if hysteresis < 0 or 2 * hysteresis >= high - low:
            raise ValueError(f'soft-limit hysteresis {hysteresis} m does not fit the window')
        self.low, self.high, self.hysteresis = low, high, hysteresis
        self.latch = latch
        self.tripped = False
        self.released_at = None     # excursion (m) when cleared outside the window
        self.trips = 0

    @classmethod
    def from_params(cls, safety: SafetyParams, stroke: float, latch: bool = False) -> 'SoftLimit':
        """Return the limits at +-(l/2 - safety.soft_limit_margin)."""
        half = stroke / 2 - safety.soft_limit_margin
        return cls(-half, half, safety.soft_limit_hysteresis, latch)

    def set_window(self, other: 'SoftLimit') -> None:
        """Take the window and hysteresis of SoftLimit ``other``; the trip state stays."""
        self.low, self.high, self.hysteresis = other.low, other.high, other.hysteresis

    def excursion(self, y: float) -> float:
        """Return how far (m) y lies outside the window (0 inside)."""
        return max(self.low - y, y - self.high, 0.0)

    def inside(self, y: float) -> bool:
        """Tell whether y is inside the window by the hysteresis (where a trip clears)."""
        return self.low + self.hysteresis <= y <= self.high - self.hysteresis

    def update(self, y: float) -> bool:
        """Take position y (m); return True while tripped."""
        e = self.excursion(y)
        if self.tripped:
            if not self.latch and self.inside(y):
                self.tripped = False
        elif self.released_at is not None:
            if e == 0.0:
                self.released_at = None
            elif e > self.released_at + self.hysteresis:
                self._trip()
        elif e > 0.0:
            self._trip()
        return self.tripped

    def _trip(self):
        self.tripped = True
        self.released_at = None
        self.trips += 1

    def clear(self, y: float) -> str:
        """Release a tripped limit at position y; return what was done."""
        if not self.tripped:
            return 'soft limit not tripped'
        self.tripped = False
        self.released_at = self.excursion(y)
        return f'soft limit released at y = {y:.4f} m'


class ReturnDrive:
    """
    The bounded return into the soft window after a trip (``return`` recovery).

    From the position y0 at the trip (time t0) a ramp y_r(t) runs at
    ``safety.return_speed`` toward the target, the tripped edge moved inside by twice
    the hysteresis, and stops there.  The drive is SC3's region rule (MODEL.md s.7)
    on that ramp, with a half mode at a bounded duty d_max = ``safety.return_duty``
    in place of SC3's full modes:

        s = e'' + 2 w e' + w^2 e,   e = y - y_r          (w = sc.omega, eps = sc.epsilon)
        s > eps: push -y (M3 or M5) for d_max of the period;  s < -eps: push +y (M2 or
        M4) for d_max;  else M1

    the rest of every period M1, so one valve at most is open, for at most d_max of the
    time.  The half mode is the one on the larger chamber (:meth:`mode`).  A law whose
    scheduler applies one mode per sample (SC, the force law) gets that duty as one
    mode per sample by first-order sigma-delta (the same mean duty).  A region rule,
    not the MBC's equivalent control: near an end stop the small chamber's b_i is
    large, the MBC's u falls below one PWM slot and the scheduler rounds it to M1
    (on the 200 mm cylinder the piston stayed outside).  The soft limit clears once y
    is inside by the hysteresis, before the ramp ends, and the guard then hands over
    to a fresh law.
    """

    def __init__(self, t0, y0, limit, safety, model_rig, estimator=None, sc=None,
                 sample_rate=500.0, one_mode_per_sample=False):
        self.t0, self.y0 = t0, y0
        if y0 >= limit.high:
            self.target = limit.high - 2 * limit.hysteresis
        elif y0 <= limit.low:
            self.target = limit.low + 2 * limit.hysteresis
        else:
            self.target = y0
        self.direction = 1.0 if self.target >= y0 else -1.0
        self.speed = safety.return_speed
        self.d_max = safety.return_duty
        self.gains = sc or SCParams()
        self.surface = build_surface(model_rig, estimator or EstimatorParams(), sample_rate,
                                     integral=False)
        self.one_mode = one_mode_per_sample
        self.carry = [0.0] * 9

    def ramp(self, t: float) -> tuple:
        """Return the ramp's (y_r, y_r', y_r'', y_r''') at time t (the last two are 0)."""
        travelled = self.speed * max(0.0, t - self.t0)
        if travelled < abs(self.target - self.y0):
            return (self.y0 + self.direction * travelled, self.direction * self.speed,
                    0.0, 0.0)
        return (self.target, 0.0, 0.0, 0.0)

    def step(self, t: float, meas) -> ControlOutput:
        """Return the ControlOutput of the return drive at time t."""
        p = self.gains
        s, _, _, _, act = self.surface.update(t, meas, self.ramp(t), p.omega)
        u = -self.d_max if s > p.epsilon else (self.d_max if s < -p.epsilon else 0.0)
        duty = [0.0] * 9
        duty[0] = 1.0 - abs(u)
        if u != 0.0:
            duty[self.mode(u > 0.0, meas) - 1] += abs(u)
        if self.one_mode:
            duty = self._one_mode(duty)
        return ControlOutput(tuple(duty), u, s, act.f, act.b2 + act.b4, act.b3 + act.b5, 1)

    def mode(self, push_up: bool, meas) -> int:
        """
        Return the half mode that pushes +y (``push_up``) or -y, on the larger chamber.

        +y: M2 (fill P) or M4 (vent N); -y: M3 (vent P) or M5 (fill N).  The mode on the
        chamber with the larger effective length L_q (s.3): near an end stop the small
        chamber's b_i is tens of times the large one's and pulses on it limit-cycle.
        The other chamber's mode when the larger one's pressure lies within
        GENTLE_MARGIN (P_S - P_E) of the pressure it would move air toward.
        """
        model = self.surface.model
        ps, pe = model.params.supply_pressure, model.params.exhaust_pressure
        if push_up:
            on_p, on_n = (2, meas.p_p, ps), (4, meas.p_n, pe)
        else:
            on_p, on_n = (3, meas.p_p, pe), (5, meas.p_n, ps)
        lp, ln = model.effective_lengths(meas.y)
        large, small = (on_p, on_n) if lp >= ln else (on_n, on_p)
        if abs(large[2] - large[1]) >= GENTLE_MARGIN * (ps - pe):
            return large[0]
        return small[0]

    def _one_mode(self, duty):
        """Return the one-hot duty of this sample (first-order sigma-delta over modes)."""
        c = self.carry
        for i in range(9):
            c[i] += duty[i]
        mode = max(range(9), key=lambda i: c[i])
        c[mode] -= 1.0
        out = [0.0] * 9
        out[mode] = 1.0
        return out


#: ReturnDrive: the larger chamber's half mode is used while its pressure is at least
#: this fraction of P_S - P_E from the pressure it moves air toward.
GENTLE_MARGIN = 0.1


#: The law output reported while the safe state replaces the law (M1, profile 1).
SAFE_OUTPUT = ControlOutput(SAFE_DUTY, 0.0, math.nan, math.nan, 0.0, 0.0, 1)


class GuardedLaw:
    """
    A position or force law behind the soft limit and the output check.

    ``step(t, meas, ref)`` returns ``(out, fault, reason)``: the law's ControlOutput
    and ``''`` normally; in a safe state the fault name (``soft_limit`` or
    ``law_output_invalid``), why, and the safe state's output: :data:`SAFE_OUTPUT`
    (duty M1), or after a soft-limit trip with ``make_return`` set (the ``return``
    recovery) the output of ``make_return(t, y)``'s :class:`ReturnDrive` until the
    limit clears.  After a safe-state sample, or after ``invalidate()`` (a watchdog
    saw samples missing), the next good sample starts a fresh law from
    ``make_law()``: a law that skipped samples holds stale filters and derivatives.
    """

    def __init__(self, make_law, soft_limit=None, make_return=None):
        self.make_law = make_law
        self.law = make_law()
        self.soft_limit = soft_limit
        self.make_return = make_return
        self.returning = None
        self.stale = False
        self.resets = 0

    def invalidate(self) -> None:
        """Restart the law from fresh state on the next good sample."""
        self.stale = True

    def step(self, t: float, meas, ref) -> tuple:
        """Run one sample at time t (s); see the class docstring for the result."""
        lim = self.soft_limit
        if lim is not None and lim.update(meas.y):
            self.stale = True
            reason = (f'y = {meas.y:.4f} m left the soft window [{lim.low:.4f}, '
                      f'{lim.high:.4f}] m')
            if self.make_return is None:
                self.returning = None
                return SAFE_OUTPUT, 'soft_limit', reason + ': duty M1 until clear_fault'
            if self.returning is None:
                self.returning = self.make_return(t, meas.y)
            out = self.returning.step(t, meas)
            if check_duty(out.duty):
                return SAFE_OUTPUT, 'soft_limit', reason
            return out, 'soft_limit', (f'{reason}: returning to '
                                       f'{self.returning.target:.4f} m')
        self.returning = None
        if self.stale:
            self.law = self.make_law()
            self.stale = False
            self.resets += 1
        out = self.law.step(t, meas, ref)
        reason = check_duty(out.duty)
        if reason:
            self.stale = True
            return SAFE_OUTPUT, 'law_output_invalid', reason
        return out, '', ''


class ReferenceWatchdog:
    """
    What a controller does when its reference stream goes silent (realtime).

    ``step(t, t_ref, ref, hold, *args)`` once per sample, on the sample clock (s):
    ``t_ref`` is the stamp of the newest reference, ``ref`` that reference and
    ``hold(*args)`` what the law should track instead (the position law: the measured
    position with zero derivatives), called only at a silence's first sample, so a
    fresh sample costs one comparison.  Returns (reference to use, state):

    - the reference is at most ``timeout`` s old (``safety.reference_timeout``):
      ``ref`` as it is, state '';
    - older: the hold value taken at the first stale sample, state
      ``reference_hold``, for ``hold`` s (``safety.reference_hold``);
    - after that: (None, ``no_reference``): the caller's safe state (duty M1), until
      a fresh reference arrives.

    A reference that was never received is the caller's business (the sample is
    incomplete): the watchdog starts with the first one.
    """

    def __init__(self, timeout, hold):
        self.set_params(timeout, hold)
        self.since = None           # start of the current silence (s)
        self.held = None
        self.holds = 0              # silences that reached the hold

    def set_params(self, timeout: float, hold: float) -> None:
        """Set the timeout and the hold (s); raise ValueError if not positive."""
        if not timeout > 0 or not hold >= 0:
            raise ValueError(f'reference watchdog: timeout {timeout!r} s must be > 0 and '
                             f'hold {hold!r} s >= 0')
        self.timeout, self.hold = float(timeout), float(hold)

    def step(self, t: float, t_ref: float, ref, hold, *args) -> tuple:
        """Return (reference, state) for the sample at t; see the class docstring."""
        if t - t_ref <= self.timeout:
            self.since = None
            return ref, ''
        if self.since is None:
            self.since = t
            self.held = hold(*args)
            self.holds += 1
        if t - self.since <= self.hold:
            return self.held, 'reference_hold'
        return None, 'no_reference'
