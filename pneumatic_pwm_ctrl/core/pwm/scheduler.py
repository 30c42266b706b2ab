"""
Duty-cycle vector -> valve states per slot (MODEL.md section 5).

The scheduler latches D at each PWM period start, quantises it to whole slots with
the largest-remainder rule (the slot counts always sum to the period), orders the
modes so the period starts with the mode the previous one ended with when it can
(Sec. IV end), and emits U1..U4 each slot.  A switch is one valve changing state;
TNSS = switches of all four valves / elapsed time.  With one slot per period the
scheduler degenerates to "apply this mode now" (the switched controllers).

Two options beyond the paper (both off by default, issue "beyond the paper"):

* error-carrying quantisation: the slot count of each period's pulse mode is chosen
  against ``d N + carry`` and the rounding error is carried into the next period
  (first-order sigma-delta), so the duty averaged over periods matches the command
  and the carry stays within one slot;
* delay-aware PWM: a pulse that starts with a rising valve edge is open
  ``w - (t_open - t_close)`` for a command of width w (MODEL.md s.2), and not at all
  when w <= t_open - t_close.  The scheduler picks the slot count whose *delivered*
  open time is closest to the command (so it lengthens pulses by the delay
  difference, and drops those too short to open a valve); a pulse that continues
  the previous period's last mode has no rising edge and loses nothing.
"""

import math
from typing import Optional, Sequence

from .modes import MODE_VALVES, switches_between
from ..params import PwmParams, RigParams, SamplingParams


def quantise(duty: Sequence[float], n_slots: int) -> list:
    """Slot counts per mode: largest-remainder rounding of duty * n_slots, sum exact."""
    scaled = [max(d, 0.0) * n_slots for d in duty]
    counts = [int(math.floor(s)) for s in scaled]
    short = n_slots - sum(counts)
    if short > 0:
        order = sorted(range(len(duty)), key=lambda i: (-(scaled[i] - counts[i]), i))
        for i in order[:short]:
            counts[i] += 1
    elif short < 0:   # only if the duties summed above 1: trim the largest
        for _ in range(-short):
            counts[max(range(len(counts)), key=lambda i: counts[i])] -= 1
    return counts


def order_modes(counts: Sequence[int], last_mode: int, last_valves: Sequence[int]) -> list:
    """
    Order the modes of a period for the fewest switches.

    Start with ``last_mode`` if present, then take the remaining modes greedily by
    fewest valve switches from the previous one.
    """
    modes = [i + 1 for i, c in enumerate(counts) if c > 0]
    ordered = []
    prev_mode, prev_valves = last_mode, last_valves
    while modes:
        if prev_mode in modes:
            nxt = prev_mode
        else:
            nxt = min(modes, key=lambda m: (switches_between(prev_valves, MODE_VALVES[m - 1]), m))
        modes.remove(nxt)
        ordered.append(nxt)
        prev_mode, prev_valves = nxt, MODE_VALVES[nxt - 1]
    return ordered


def make_scheduler(pwm: PwmParams, sampling: SamplingParams, model_rig: RigParams,
                   slots: Optional[int] = None) -> 'PwmScheduler':
    """
    Build the scheduler of PwmParams ``pwm`` (``slots`` overrides period_slots).

    The slot is ``sampling.period``; the valve delays the delay compensation assumes
    are the controller side's rig description ``model_rig`` (the rig with the model
    overrides: what the controller believes, identified on the rig).
    """
    return PwmScheduler(pwm.period_slots if slots is None else slots, True, pwm.carry_error,
                        pwm.delay_compensation, sampling.period, model_rig.opening_delay,
                        model_rig.closing_delay)


class PwmScheduler:
    """
    Slot-by-slot PWM of a duty 9-vector over ``period_slots`` slots.

    ``step(t, duty)`` is called once per slot (sample); the duty is latched only at
    a period start.  Counters: ``switches`` (valve transitions commanded so far) and
    ``periods``.
    """

    def __init__(self, period_slots=5, reorder=True, carry=False, delay_compensation=False,
                 slot=0.002, opening_delay=1.3e-3, closing_delay=0.2e-3):
        if period_slots < 1:
            raise ValueError('period_slots must be >= 1')
        self.period_slots = period_slots
        self.reorder = reorder
        self.carry_error = carry
        self.compensate = delay_compensation
        self.slot = slot
        self.set_delays(opening_delay, closing_delay)
        self.carry = [0.0] * 9    # carried slot error per mode (pulse mode of a pair)
        self.valves = (0, 0, 0, 0)
        self.mode = 1
        self.switches = 0
        self.periods = 0
        self._slot = 0
        self._sequence = [1] * period_slots

    def set_delays(self, opening_delay: float, closing_delay: float) -> None:
        """Take the valves' opening and closing delays (s) the compensation assumes."""
        self.loss_slots = max(0.0, (opening_delay - closing_delay) / self.slot)

    def set_params(self, model_rig: Optional[RigParams] = None) -> None:
        """Take the controller side's rig description (its valve delays); state stays."""
        if model_rig is not None:
            self.set_delays(model_rig.opening_delay, model_rig.closing_delay)

    def plan(self, duty: Sequence[float]) -> list:
        """Return the mode of every slot of a period for duty D (changes no state)."""
        counts, _ = self._counts(duty)
        return self._sequence_of(counts)

    def _counts(self, duty):
        """Slot counts for duty D and the carry they leave (options applied)."""
        n = self.period_slots
        present = [i for i in range(9) if duty[i] > 1e-12]
        if n == 1 or not (self.carry_error or self.compensate) or len(present) != 2:
            return quantise(duty, n), [0.0] * 9
        a, b = present
        va, vb = MODE_VALVES[a], MODE_VALVES[b]
        if all(x <= y for x, y in zip(va, vb)):
            base, pulse = a, b
        elif all(y <= x for x, y in zip(va, vb)):
            base, pulse = b, a
        else:       # no pulse structure (never produced by the Table II-IV maps)
            return quantise(duty, n), [0.0] * 9
        loss = self.loss_slots if self.compensate and self.mode != pulse + 1 else 0.0
        target = duty[pulse] * n + (self.carry[pulse] if self.carry_error else 0.0)
        best, best_err = 0, abs(target)
        for k in range(1, n + 1):
            err = abs(target - max(0.0, k - loss))
            if err < best_err - 1e-12:
                best, best_err = k, err
        counts = [0] * 9
        counts[pulse], counts[base] = best, n - best
        carry = [0.0] * 9
        if self.carry_error:
            carry[pulse] = target - max(0.0, best - loss)
        return counts, carry

    def _sequence_of(self, counts):
        """Slot sequence of a period from slot counts (ordered when reorder is on)."""
        if self.reorder:
            modes = order_modes(counts, self.mode, self.valves)
        else:
            modes = [i + 1 for i, c in enumerate(counts) if c > 0]
        seq = []
        for m in modes:
            seq.extend([m] * counts[m - 1])
        return seq

    def step(self, t: float, duty: Sequence[float]) -> tuple:
        """Valve states U1..U4 for the slot starting at time t."""
        if self._slot == 0:
            counts, self.carry = self._counts(duty)
            self._sequence = self._sequence_of(counts)
            self.periods += 1
        mode = self._sequence[self._slot]
        self._slot = (self._slot + 1) % self.period_slots
        valves = MODE_VALVES[mode - 1]
        self.switches += switches_between(self.valves, valves)
        self.valves, self.mode = valves, mode
        return valves

    def reset_period(self) -> None:
        """Start a new period at the next step (e.g. after a safe-state stop)."""
        self._slot = 0
