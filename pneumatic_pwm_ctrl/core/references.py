"""
Reference trajectories y_d(t) with their first three derivatives.

Every reference is an object with ``sample(t) -> (y_d, y_d', y_d'', y_d''')`` in
m, m/s, m/s^2, m/s^3 (centred frame), built from a plain dict so that scenario YAML,
the offline runner and the reference_generator node share one definition.
"""

import bisect
import csv
import math


class Steps:
    """Piecewise-constant levels (m), each held ``hold`` s, cycling; derivatives 0."""

    def __init__(self, levels, hold):
        if not levels:
            raise ValueError('steps: levels must not be empty')
        if hold <= 0:
            raise ValueError('steps: hold must be > 0 s')
        self.levels = [float(v) for v in levels]
        self.hold = float(hold)

    def sample(self, t):
        """Return the reference at time t."""
        i = int(math.floor(t / self.hold + 1e-9)) % len(self.levels)
        return (self.levels[i], 0.0, 0.0, 0.0)

    def step_times(self, duration):
        """Return the times at which the level changes, up to duration."""
        n = int(duration / self.hold + 1e-9)
        return [k * self.hold for k in range(1, n + 1) if k * self.hold < duration]


class Sine:
    """y_d = offset + amplitude sin(2 pi f t) (eq. (31))."""

    def __init__(self, amplitude, frequency, offset=0.0):
        self.a, self.w, self.c = float(amplitude), 2 * math.pi * float(frequency), float(offset)

    def sample(self, t):
        """Return the reference at time t."""
        s, c = math.sin(self.w * t), math.cos(self.w * t)
        a, w = self.a, self.w
        return (self.c + a * s, a * w * c, -a * w * w * s, -a * w ** 3 * c)


class Sawtooth:
    """Ramp from ``low`` to ``high`` over ``period`` then jump back (Fig. 8)."""

    def __init__(self, low, high, period):
        if period <= 0:
            raise ValueError('sawtooth: period must be > 0 s')
        self.low, self.high, self.period = float(low), float(high), float(period)

    def sample(self, t):
        """Return the reference at time t."""
        phase = (t / self.period) % 1.0
        slope = (self.high - self.low) / self.period
        return (self.low + (self.high - self.low) * phase, slope, 0.0, 0.0)


class Table:
    """Linear interpolation of (t, y_d) samples from a CSV file; derivatives by slope."""

    def __init__(self, times, values):
        if len(times) < 2 or any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError('table: need >= 2 samples with increasing times')
        self.t, self.y = list(times), list(values)

    @classmethod
    def from_csv(cls, path):
        """Read 't,y' rows (seconds, metres); a header line is skipped."""
        times, values = [], []
        with open(path, newline='') as fh:
            for row in csv.reader(fh):
                if not row or row[0].strip().startswith('#'):
                    continue
                try:
                    times.append(float(row[0]))
                    values.append(float(row[1]))
                except ValueError:
                    if times:
                        raise ValueError(f'{path}: bad row {row!r}')
        return cls(times, values)

    def sample(self, t):
        """Return the reference at time t (held at the ends)."""
        if t <= self.t[0]:
            return (self.y[0], 0.0, 0.0, 0.0)
        if t >= self.t[-1]:
            return (self.y[-1], 0.0, 0.0, 0.0)
        i = bisect.bisect_right(self.t, t) - 1
        slope = (self.y[i + 1] - self.y[i]) / (self.t[i + 1] - self.t[i])
        return (self.y[i] + slope * (t - self.t[i]), slope, 0.0, 0.0)


def make_reference(spec):
    """Build a reference from a dict: {'kind': 'steps'|'sine'|'sawtooth'|'file', ...}."""
    spec = dict(spec)
    kind = spec.pop('kind', None)
    try:
        if kind == 'steps':
            return Steps(spec['levels'], spec['hold'])
        if kind == 'sine':
            return Sine(spec['amplitude'], spec['frequency'], spec.get('offset', 0.0))
        if kind == 'sawtooth':
            return Sawtooth(spec['low'], spec['high'], spec['period'])
        if kind == 'file':
            return Table.from_csv(spec['path'])
    except KeyError as exc:
        raise ValueError(f'reference kind {kind!r} needs the key {exc.args[0]!r}') from None
    raise ValueError(f'unknown reference kind {kind!r}: use steps, sine, sawtooth or file')
