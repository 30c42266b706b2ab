"""
Input checks shared by every node and tool: what may reach a law or a valve (MODEL.md s.11).

Each check returns '' for a valid input, else a one-line reason naming the problem;
nothing here raises or logs (the caller counts and rate-limits).  A duty vector must
have 9 finite entries in [0, 1] summing to 1 (MODEL.md s.4); a valve command 4
entries in {0, 1} that form one of the nine modes of Table I (never supply and
exhaust of one chamber together).  :class:`Watchdog` tells when an input stream has
gone quiet for longer than its timeout (time is an argument).
"""

import math
from typing import Optional, Sequence

from ..pwm.modes import is_forbidden


def finite(*values: float) -> bool:
    """Tell whether every value is a finite float."""
    for v in values:
        if not math.isfinite(v):
            return False
    return True


def check_duty(data: Sequence[float]) -> str:
    """Return '' if ``data`` is a valid duty 9-vector, else the reason."""
    if len(data) != 9:
        return f'duty_cycle needs 9 values, got {len(data)}'
    total = 0.0
    for d in data:
        if not math.isfinite(d):
            return 'duty_cycle has a non-finite value'
        if d < 0.0 or d > 1.0:
            return f'duty_cycle value {d} is outside [0, 1]'
        total += d
    if abs(total - 1.0) > 1e-9:
        return f'duty_cycle sums to {total!r}, not 1'
    return ''


def check_valves(data: Sequence[int]) -> str:
    """Return '' if ``data`` is a valid, allowed U1..U4 command, else the reason."""
    if len(data) != 4:
        return f'valve_command needs 4 values, got {len(data)}'
    for u in data:
        if u not in (0, 1):
            return f'valve_command value {u} is not 0 or 1'
    if is_forbidden(data):
        return f'valve_command {list(data)} opens supply and exhaust of one chamber'
    return ''


class Watchdog:
    """Expire when no input arrived for longer than ``timeout`` seconds."""

    def __init__(self, timeout: float):
        if not timeout > 0:
            raise ValueError(f'watchdog timeout must be > 0 s, got {timeout}')
        self.timeout = timeout
        self.last: Optional[float] = None

    def feed(self, t):
        """Record an input at time t (s)."""
        self.last = t

    def expired(self, t):
        """Tell whether the stream is silent at time t (never fed counts as silent)."""
        return self.last is None or t - self.last > self.timeout
