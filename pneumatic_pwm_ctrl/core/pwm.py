"""
Duty-cycle vector -> valve states per slot (MODEL.md section 5).

The scheduler latches D at each PWM period start, quantises it to whole slots with
the largest-remainder rule (the slot counts always sum to the period), orders the
modes so the period starts with the mode the previous one ended with when it can
(Sec. IV end), and emits U1..U4 each slot.  A switch is one valve changing state;
TNSS = switches of all four valves / elapsed time.  With one slot per period the
scheduler degenerates to "apply this mode now" (the switched controllers).
"""

import math

from .modes import MODE_VALVES, switches_between


def quantise(duty, n_slots):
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


def order_modes(counts, last_mode, last_valves):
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


class PwmScheduler:
    """
    Slot-by-slot PWM of a duty 9-vector over ``period_slots`` slots.

    ``step(t, duty)`` is called once per slot (sample); the duty is latched only at
    a period start.  Counters: ``switches`` (valve transitions commanded so far) and
    ``periods``.
    """

    def __init__(self, period_slots=5, reorder=True):
        if period_slots < 1:
            raise ValueError('period_slots must be >= 1')
        self.period_slots = period_slots
        self.reorder = reorder
        self.valves = (0, 0, 0, 0)
        self.mode = 1
        self.switches = 0
        self.periods = 0
        self._slot = 0
        self._sequence = [1] * period_slots

    def plan(self, duty):
        """Return the mode of every slot of a period for duty D (changes no state)."""
        counts = quantise(duty, self.period_slots)
        if self.reorder:
            modes = order_modes(counts, self.mode, self.valves)
        else:
            modes = [i + 1 for i, c in enumerate(counts) if c > 0]
        seq = []
        for m in modes:
            seq.extend([m] * counts[m - 1])
        return seq

    def step(self, t, duty):
        """Valve states U1..U4 for the slot starting at time t."""
        if self._slot == 0:
            self._sequence = self.plan(duty)
            self.periods += 1
        mode = self._sequence[self._slot]
        self._slot = (self._slot + 1) % self.period_slots
        valves = MODE_VALVES[mode - 1]
        self.switches += switches_between(self.valves, valves)
        self.valves, self.mode = valves, mode
        return valves

    def reset_period(self):
        """Start a new period at the next step (e.g. after a safe-state stop)."""
        self._slot = 0
