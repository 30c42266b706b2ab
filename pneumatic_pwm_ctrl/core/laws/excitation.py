"""
The identification excitation: a law that makes the plant's parameters show (issue 16).

``EXCITE`` is a position law like the others (``step(t, meas, ref) -> ControlOutput``,
one mode per sample, so it runs with one-slot PWM periods like SC3/SC7 and its
commands go through the scheduler and the soft limits like any law's).  It ignores
the reference.  A seeded schedule (the same every run) visits piston positions
across the stroke, so the chamber volumes, and with them C / V, cover a wide range
(that separates the conductances from the dead volumes), and at each runs:

* charge and discharge: vent both chambers (M8), fill both from exhaust to supply
  (M9), vent and fill again: the flow curves of every valve from choked to laminar
  (the critical ratio b), the piston nearly balanced;
* pulse trains in every mode that moves air (M2-M9): widths of 1-5 slots with
  gaps of M1 or of the opposite mode of a chamber, at seeded phases: the open time
  of a pulse is its width minus the delay difference, so the widths expose it;
* slow ramps (5-80 mm/s, both ways) tracked by an internal MBC7: the force balance
  at known speeds gives dry and viscous friction.

Between events an internal MBC7 (eqs. 11-18, through its own 5-slot PWM, emitted
slot by slot) holds the piston at the next position.  Supervisor: an event is cut
short, and the hold takes the piston back towards the centre, when the piston
leaves ``EVENT_WINDOW`` of its start or the inner window ``stroke/2 - INNER_MARGIN``
(well inside core.safety.guard's soft limits at stroke/2 - 4 mm); no event keeps a drive
mode on for more than ``MAX_EVENT`` s.
"""

from typing import Optional

import numpy as np

from .position import ControlOutput, MBCController, one_hot
from ..params import EstimatorParams, MBCParams, RigParams
from ..pwm.modes import MODE_VALVES
from ..pwm.scheduler import PwmScheduler

#: Hold positions as fractions of the half stroke (mid stroke and both sides).
POSITIONS = (0.0, -0.5, 0.5, -0.25, 0.25, -0.6, 0.6)
HOLD = 0.3                 # s settling before each event
EVENT_WINDOW = 0.015       # m: an event stops when the piston moved this far
INNER_MARGIN = 0.012       # m inside the end stops: events stop beyond it
MAX_EVENT = 0.12           # s: the longest event without the hold's feedback
RAMP_SPEEDS = (0.005, 0.01, 0.02, 0.04, 0.08)   # m/s
RAMP_LENGTH = 0.02         # m
#: Pulse trains: (pulse mode, gap mode); M1 gaps seal the chamber between pulses.
PULSE_PAIRS = ((2, 1), (3, 1), (4, 1), (5, 1), (8, 1), (9, 1), (2, 3), (5, 4),
               (6, 1), (7, 1), (9, 8))


class IdentificationExcitation:
    """
    Law-like excitation for grey-box identification (see the module docstring).

    ``model`` (the controllers' rig), ``estimator`` and ``mbc`` configure the internal
    hold/ramp MBC7;
    ``seed`` picks the pulse widths, gaps and phases (fixed: every run the same).
    """

    def __init__(self, model: Optional[RigParams] = None,
                 estimator: Optional[EstimatorParams] = None,
                 mbc: Optional[MBCParams] = None, sample_rate=500.0, seed=0):
        self.model = (model or RigParams()).validate()
        self.dt = 1.0 / sample_rate
        self.hold_law = MBCController(7, mbc, self.model, estimator, sample_rate)
        #: The hold law's surface (model and estimator), so a node's live model update
        #: (``law.surface.model = ...``) reaches it as it reaches the other laws.
        self.surface = self.hold_law.surface
        self.pwm = PwmScheduler(5)
        self.rng = np.random.default_rng(seed)
        self.half = self.model.stroke / 2
        self.inner = self.half - INNER_MARGIN
        self.events = self._schedule()
        self.segment = None      # (kind, data, t_start)
        self.mode = 1
        self.aborts = 0

    # ------------------------------------------------------------------ schedule
    def _schedule(self):
        """Yield events forever: per position a charge cycle, pulse trains, a ramp."""
        cycle = 0
        while True:
            for i, frac in enumerate(POSITIONS):
                y0 = frac * self.half
                yield ('hold', y0, HOLD)
                yield ('modes', [(8, 15), (9, 20), (8, 15), (9, 20)])
                yield ('hold', y0, HOLD)
                for _ in range(5):
                    pulse, gap = PULSE_PAIRS[int(self.rng.integers(len(PULSE_PAIRS)))]
                    yield ('modes', self._train(pulse, gap))
                    yield ('hold', y0, HOLD)
                speed = RAMP_SPEEDS[(i + cycle) % len(RAMP_SPEEDS)]
                sign = 1.0 if frac <= 0.0 else -1.0
                yield ('ramp', y0, y0 + sign * RAMP_LENGTH, speed)
                yield ('ramp', y0 + sign * RAMP_LENGTH, y0, speed)
            cycle += 1

    def _train(self, pulse, gap):
        """Return a pulse train: 3-6 pulses of 1-5 slots, gaps of 1-6 slots, a seeded lead-in."""
        n_max = int(MAX_EVENT / self.dt)
        full_drive = pulse in (6, 7)
        steps = [(1, int(self.rng.integers(0, 4)))]           # phase: 0-3 slots of M1
        for _ in range(int(self.rng.integers(3, 7))):
            width = int(self.rng.integers(1, 3 if full_drive else 6))
            steps.append((pulse, width))
            steps.append((gap, int(self.rng.integers(1, 7))))
        out, total = [], 0
        for mode, n in steps:
            n = min(n, n_max - total)
            if n > 0:
                out.append((mode, n))
                total += n
        return out

    # ---------------------------------------------------------------------- step
    def _next(self, t, y):
        """Start the next event at time t (piston at y)."""
        ev = next(self.events)
        if ev[0] == 'modes':
            seq = [m for mode, n in ev[1] for m in [mode] * n]
            self.segment = ('modes', (seq, y), t)
        elif ev[0] == 'hold':
            self.segment = ('hold', ev[1:], t)
            self._start_hold()
        else:
            self.segment = ('ramp', ev[1:], t)
            self._start_hold()

    def _start_hold(self):
        """Hand the valves to the internal MBC7 from fresh integral and PWM period."""
        self.hold_law.surface.integral = 0.0
        self.pwm.mode = self.mode
        self.pwm.valves = MODE_VALVES[self.mode - 1]
        self.pwm.reset_period()

    def _abort(self, t):
        """Cut the running event short: hold towards the centre (supervisor)."""
        self.aborts += 1
        target = float(np.clip(self._hold_target(t), -self.half / 2, self.half / 2))
        self.segment = ('hold', (target, 2 * HOLD), t)
        self._start_hold()

    def _hold_target(self, t):
        kind, data, _ = self.segment
        return data[0] if kind == 'hold' else 0.0

    def _reference(self, t):
        """(y_d, y_d', y_d'', y_d''') of the hold or ramp in force at time t."""
        kind, data, t0 = self.segment
        if kind == 'hold':
            return (data[0], 0.0, 0.0, 0.0)
        y_a, y_b, speed = data
        length = abs(y_b - y_a)
        s = min(speed * (t - t0), length)
        sign = 1.0 if y_b >= y_a else -1.0
        return (y_a + sign * s, sign * speed if s < length else 0.0, 0.0, 0.0)

    def _done(self, t):
        kind, data, t0 = self.segment
        if kind == 'hold':
            return t - t0 >= data[1] - 1e-9
        if kind == 'ramp':
            return t - t0 >= abs(data[1] - data[0]) / data[2] + HOLD / 2
        return t - t0 >= len(data[0]) * self.dt - 1e-9

    def step(self, t, meas, ref=None):
        """One sample: the mode to apply now (one-hot duty); the reference is unused."""
        if self.segment is None or self._done(t):
            self._next(t, meas.y)
        kind, data, t0 = self.segment
        if kind == 'modes' and (abs(meas.y - data[1]) > EVENT_WINDOW
                                or abs(meas.y) > self.inner):
            self._abort(t)
            kind, data, t0 = self.segment
        out = self.hold_law.step(t, meas, self._reference(t) if kind != 'modes'
                                 else (meas.y, 0.0, 0.0, 0.0))
        if kind == 'modes':
            k = min(int(round((t - t0) / self.dt)), len(data[0]) - 1)
            mode = data[0][k]
        else:
            if abs(meas.y) > self.inner and kind == 'ramp':
                self._abort(t)
            self.pwm.step(t, out.duty)
            mode = self.pwm.mode
        self.mode = mode
        return ControlOutput(one_hot(mode), out.u, out.s, out.f, out.b6, out.b7,
                             out.profile)
