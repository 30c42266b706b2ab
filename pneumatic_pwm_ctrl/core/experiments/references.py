"""
Reference trajectories y_d(t) with their first three derivatives.

Every reference is an object with ``sample(t) -> (y_d, y_d', y_d'', y_d''')`` in
m, m/s, m/s^2, m/s^3 (centred frame), built from a plain dict so that scenario YAML,
the offline runner and the reference_generator node share one definition.
:func:`check_reference_spec` validates such a dict and returns it normalised;
every problem is a :class:`ReferenceSpecError` whose message starts with the key.

A file reference (``kind: file``) is a CSV table of (t, y) rows.  y_d', y_d'' and
y_d''' come from an interpolation fitted to each continuous segment of the table:

- ``quintic``: the interpolating C4 spline; y_d''' is continuous, so the MBC's
  feed-forward (eq. (14)) sees no step at the rows: right for a smooth trajectory.
  A spline can ring between closely spaced rows (a staircase of 0.5 ms ramps
  makes a quintic reach metres between millimetre rows).
- ``pchip``: the shape-preserving piecewise cubic Hermite interpolant (Fritsch &
  Carlson 1980, scipy's PchipInterpolator): between two rows it stays between
  their values (flat at a local extremum), so no table makes it ring; y_d' is
  continuous, y_d'' and y_d''' step at the rows.
- ``auto`` (the default): the quintic where it stays within OVERSHOOT_BOUND of the
  rows' range, else the pchip (the table says which, and why: ``fallback``).
- ``cubic`` (C2 spline) and ``linear`` (the slope, y_d'' = y_d''' = 0, for tables of
  breakpoints).

A table whose interpolation still leaves the rows' range by more than
:data:`OVERSHOOT_BOUND` (a quintic or cubic asked for by name) is refused, naming
the rows and the fix.  Two rows with the same time are a jump (a step): the jump
itself adds nothing to the derivatives (as ``steps`` and the sawtooth's return),
each side is its own segment.  Before the first and after the last row the reference holds the
end value with zero derivatives.

Every reference knows its ``extent()`` (lowest and highest y_d over all time), so a
caller that knows the stroke can refuse one the cylinder cannot follow
(core.params.check_groups).
"""

import bisect
import csv
import math
import os
from typing import Callable, Optional

import numpy as np

#: keys of each kind: (required, optional)
KINDS = {
    'steps': (('levels', 'hold'), ()),
    'sine': (('amplitude', 'frequency'), ('offset',)),
    'sawtooth': (('low', 'high', 'period'), ()),
    'file': (('path',), ('interpolation',)),
}
#: the fitted interpolations of a file reference: their degree (pchip: cubic Hermite)
DEGREES = {'pchip': 3, 'quintic': 5, 'cubic': 3, 'linear': 1}
#: every ``interpolation`` a file reference may name: auto picks quintic or pchip
INTERPOLATIONS = ('auto',) + tuple(DEGREES)
#: the interpolation of a file reference that names none
DEFAULT_INTERPOLATION = 'auto'
#: (fraction of the rows' range, floor in m): an interpolated table may leave the
#: rows' range [min y, max y] by at most max(fraction * range, floor); further is
#: ringing, refused.  5 %: a sine sampled at 8 rows per period peaks between rows
#: 1 - cos(pi / 8) = 7.6 % of its amplitude (3.8 % of its range) above its highest row.
OVERSHOOT_BOUND = (0.05, 1e-4)
#: points per piece at which the overshoot and the extent are evaluated
_CHECK_POINTS = 16
#: (lo, hi, lo is open, unit) of every numeric key (positions within the largest stroke)
RANGES = {
    'hold': (1e-3, 1e6, False, 's'), 'amplitude': (0.0, 1.0, False, 'm'),
    'frequency': (0.0, 100.0, True, 'Hz'), 'offset': (-1.0, 1.0, False, 'm'),
    'low': (-1.0, 1.0, False, 'm'), 'high': (-1.0, 1.0, False, 'm'),
    'period': (1e-3, 1e6, False, 's'), 'level': (-1.0, 1.0, False, 'm'),
}


class ReferenceSpecError(ValueError):
    """A reference spec or its table is invalid; the message starts with the key."""

    def __init__(self, key, problem):
        self.key = key
        super().__init__(f'{key}: {problem}')


def _number(value, key):
    """Return ``value`` as a finite float in RANGES[key] or raise ReferenceSpecError."""
    lo, hi, lo_open, unit = RANGES['level' if key.startswith('levels') else key]
    if isinstance(value, str):
        try:        # YAML 1.1 reads 2e-06 (no dot) as a string
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ReferenceSpecError(key, f'must be a number ({unit}), got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ReferenceSpecError(key, f'{value!r} is not finite')
    if value < lo or value > hi or (lo_open and value == lo):
        raise ReferenceSpecError(
            key, f'{value!r} {unit} is outside {"(" if lo_open else "["}{lo:g}, {hi:g}]')
    return value


def check_reference_spec(spec, base_dir: Optional[str] = None) -> dict:
    """
    Return the validated, normalised reference dict (numbers as floats).

    A relative ``path`` of a file reference is resolved against ``base_dir`` (the
    directory of the scenario file that names it) and returned absolute; the table
    itself is read and checked by :func:`make_reference`.
    """
    if not isinstance(spec, dict):
        raise ReferenceSpecError('kind', f'a reference is a mapping with a kind, got {spec!r}')
    kind = spec.get('kind')
    if not isinstance(kind, str) or kind not in KINDS:
        raise ReferenceSpecError('kind', f'unknown reference kind {kind!r}: use '
                                 f'{", ".join(KINDS)}')
    required, optional = KINDS[kind]
    unknown = sorted(set(spec) - {'kind'} - set(required) - set(optional), key=str)
    if unknown:
        raise ReferenceSpecError(unknown[0], f'not a key of a {kind} reference; known: '
                                 f'{", ".join(required + optional)}')
    for key in required:
        if key not in spec:
            raise ReferenceSpecError(key, f'missing: a {kind} reference needs '
                                     f'{", ".join(required)}')
    out: dict = {'kind': kind}
    for key in required + optional:
        if key not in spec:
            continue
        v = spec[key]
        if key == 'levels':
            if not isinstance(v, (list, tuple)) or not v:
                raise ReferenceSpecError(key, f'must be a non-empty list of positions (m), '
                                         f'got {v!r}')
            out[key] = [_number(x, f'levels[{i}]') for i, x in enumerate(v)]
        elif key == 'path':
            if not isinstance(v, str) or not v.strip():
                raise ReferenceSpecError(key, f'must be a file name, got {v!r}')
            path = os.path.expanduser(v)
            if base_dir is not None and not os.path.isabs(path):
                path = os.path.join(base_dir, path)
            out[key] = os.path.abspath(path) if base_dir is not None else path
        elif key == 'interpolation':
            if not isinstance(v, str) or v not in INTERPOLATIONS:
                raise ReferenceSpecError(key, f'{v!r}: use {", ".join(INTERPOLATIONS)}')
            out[key] = v
        else:
            out[key] = _number(v, key)
    return out


class Steps:
    """Piecewise-constant levels (m), each held ``hold`` s, cycling; derivatives 0."""

    def __init__(self, levels, hold):
        if not levels:
            raise ValueError('steps: levels must not be empty')
        if hold <= 0:
            raise ValueError('steps: hold must be > 0 s')
        self.levels = [float(v) for v in levels]
        self.hold = float(hold)

    def sample(self, t: float) -> tuple:
        """Return the reference at time t."""
        i = int(math.floor(t / self.hold + 1e-9)) % len(self.levels)
        return (self.levels[i], 0.0, 0.0, 0.0)

    def extent(self) -> tuple:
        """Return (lowest, highest) y_d (m)."""
        return min(self.levels), max(self.levels)

    def step_times(self, duration: float) -> list:
        """Return the times at which the level changes, up to duration."""
        n = int(duration / self.hold + 1e-9)
        return [k * self.hold for k in range(1, n + 1) if k * self.hold < duration]


class Sine:
    """y_d = offset + amplitude sin(2 pi f t) (eq. (31))."""

    def __init__(self, amplitude, frequency, offset=0.0):
        self.a, self.w, self.c = float(amplitude), 2 * math.pi * float(frequency), float(offset)

    def sample(self, t: float) -> tuple:
        """Return the reference at time t."""
        s, c = math.sin(self.w * t), math.cos(self.w * t)
        a, w = self.a, self.w
        return (self.c + a * s, a * w * c, -a * w * w * s, -a * w ** 3 * c)

    def extent(self) -> tuple:
        """Return (lowest, highest) y_d (m)."""
        return self.c - abs(self.a), self.c + abs(self.a)


class Sawtooth:
    """Ramp from ``low`` to ``high`` over ``period`` then jump back (Fig. 8)."""

    def __init__(self, low, high, period):
        if period <= 0:
            raise ValueError('sawtooth: period must be > 0 s')
        self.low, self.high, self.period = float(low), float(high), float(period)

    def sample(self, t: float) -> tuple:
        """Return the reference at time t."""
        phase = (t / self.period) % 1.0
        slope = (self.high - self.low) / self.period
        return (self.low + (self.high - self.low) * phase, slope, 0.0, 0.0)

    def extent(self) -> tuple:
        """Return (lowest, highest) y_d (m)."""
        return min(self.low, self.high), max(self.low, self.high)


def check_times(times, values, label: Optional[Callable] = None) -> None:
    """
    Raise ValueError unless the rows form a table (see :class:`Table`).

    Times must be finite and non-decreasing, equal only in pairs (a jump), and span
    an interval; values finite.  ``label(i)`` names row i in the message.
    """
    label = label or (lambda i: f'row {i + 1}')
    if not times:
        raise ValueError('the table has no rows')
    for i, (t, y) in enumerate(zip(times, values)):
        if not (math.isfinite(t) and math.isfinite(y)):
            raise ValueError(f'{label(i)}: t = {t!r}, y = {y!r} is not finite')
        if i and t < times[i - 1]:
            raise ValueError(f'{label(i)}: time {t!r} s is before the previous row '
                             f'({times[i - 1]!r} s); times must not decrease')
        if i > 1 and t == times[i - 1] == times[i - 2]:
            raise ValueError(f'{label(i)}: three rows at t = {t!r} s; a jump is two rows '
                             f'with the same time')
    if not times[-1] > times[0]:
        raise ValueError('the table needs rows at two different times at least')


def _segment_pieces(x, y, interpolation):
    """
    Fit one continuous segment; return (left ends, (m, 6) coefficients c5..c0).

    pchip: scipy's PchipInterpolator; the splines: an interpolating B-spline of degree
    min(degree, n - 1) (not-a-knot ends).  Both as piecewise polynomials in the local
    variable t - left, padded to degree 5.
    """
    from scipy.interpolate import make_interp_spline, PchipInterpolator, PPoly
    x, y = np.asarray(x), np.asarray(y)
    if interpolation == 'pchip':
        pp = PchipInterpolator(x, y)
    else:
        pp = PPoly.from_spline(make_interp_spline(x, y, k=min(DEGREES[interpolation],
                                                              len(x) - 1)))
    k = pp.c.shape[0] - 1
    a, b = pp.x[:-1], pp.x[1:]
    keep = (b > a) & (a >= x[0]) & (b <= x[-1])
    coef = np.zeros((int(keep.sum()), 6))
    coef[:, 5 - k:] = pp.c[:, keep].T
    return a[keep], b[keep], coef


def _piece_values(lefts, rights, coefs):
    """Return (times, values): each piece evaluated at _CHECK_POINTS points, ends included."""
    u = np.linspace(0.0, 1.0, _CHECK_POINTS)
    x = (rights - lefts)[:, None] * u
    v = np.zeros_like(x)
    for j in range(6):
        v = v * x + coefs[:, j:j + 1]
    return lefts[:, None] + x, v


class Table:
    """
    y_d from (t, y) rows: an interpolation per continuous segment (module doc).

    ``interpolation`` is one of INTERPOLATIONS: ``auto`` (the default: quintic, or
    pchip where the quintic would ring), ``pchip`` (shape-preserving), ``quintic``,
    ``cubic`` or ``linear`` (the slope, y_d'' = y_d''' = 0).  Rows with
    equal times are a jump, at most two per time.  An interpolation that leaves the
    rows' range by more than OVERSHOOT_BOUND raises ValueError naming the rows.
    """

    def __init__(self, times, values, interpolation=DEFAULT_INTERPOLATION, label=None):
        times, values = [float(t) for t in times], [float(y) for y in values]
        label = label or (lambda i: f'row {i + 1}')
        check_times(times, values, label)
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f'interpolation {interpolation!r}: use '
                             f'{", ".join(INTERPOLATIONS)}')
        self.t0, self.y0 = times[0], values[0]
        self.t_end, self.y_end = times[-1], values[-1]
        #: what was asked for, and what interpolates (auto: quintic or pchip)
        self.requested = interpolation
        self.fallback = None        # auto fell back to pchip: the quintic's refusal
        if interpolation == 'auto':
            try:
                self._fit(times, values, 'quintic', label)
            except ValueError as exc:
                self.fallback = str(exc).split('; use interpolation')[0]
                self._fit(times, values, 'pchip', label)
        else:
            self._fit(times, values, interpolation, label)

    def _fit(self, times, values, interpolation, label):
        """Fit every continuous segment with one interpolation; check the overshoot."""
        self.interpolation = interpolation
        lefts, rights, coefs = [], [], []
        start = 0
        for i in range(1, len(times) + 1):
            if i == len(times) or times[i] == times[i - 1]:
                if i - start >= 2:
                    a, b, c = _segment_pieces(times[start:i], values[start:i],
                                              interpolation)
                    lefts.append(a)
                    rights.append(b)
                    coefs.append(c)
                start = i
        left, right = np.concatenate(lefts), np.concatenate(rights)
        self._left = left.tolist()
        self._coef = np.vstack(coefs)
        t, v = _piece_values(left, right, self._coef)
        self._extent = (min(min(values), float(v.min())), max(max(values), float(v.max())))
        self._check_overshoot(times, values, t, v, label)

    def _check_overshoot(self, times, values, t, v, label):
        """Raise ValueError if the interpolation leaves the rows' range too far."""
        lo, hi = min(values), max(values)
        fraction, floor = OVERSHOOT_BOUND
        bound = max(fraction * (hi - lo), floor)
        excess = np.maximum(v - hi, lo - v)
        worst = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if excess[worst] <= bound:
            return
        t_worst, y_worst = float(t[worst]), float(v[worst])
        i = min(max(bisect.bisect_right(times, t_worst) - 1, 0), len(times) - 2)
        raise ValueError(
            f'{label(i)} to {label(i + 1)} (t = {times[i]:g} to {times[i + 1]:g} s): '
            f'the {self.interpolation} interpolation reaches y = {y_worst:.4g} m at '
            f"t = {t_worst:.6g} s, outside the rows' range [{lo:g}, {hi:g}] m by more "
            f'than {bound * 1e3:.3g} mm (a spline rings between closely spaced rows); '
            f'use interpolation: auto (the default), pchip (shape-preserving) or linear')

    def note(self) -> str:
        """Return one line: the interpolation used and, for auto's fallback, why."""
        if self.fallback is None:
            return f'interpolation {self.requested}: {self.interpolation}'
        return (f'interpolation auto: pchip, the quintic would ring ({self.fallback})')

    def extent(self) -> tuple:
        """Return (lowest, highest) y_d (m) of the interpolation, the rows included."""
        return self._extent

    @classmethod
    def from_csv(cls, path: str, interpolation: str = DEFAULT_INTERPOLATION) -> 'Table':
        """Read 't,y' rows (seconds, metres); one header line, '#' comments allowed."""
        times, values, lines = read_table_csv(path)
        return cls(times, values, interpolation, lambda i: f'{path} line {lines[i]}')

    def sample(self, t: float) -> tuple:
        """Return the reference at time t (held at the ends)."""
        if t < self.t0:
            return (self.y0, 0.0, 0.0, 0.0)
        if t >= self.t_end:
            return (self.y_end, 0.0, 0.0, 0.0)
        i = bisect.bisect_right(self._left, t) - 1
        x = t - self._left[i]
        c = self._coef[i].tolist()
        p, p1, p2, p3 = c[0], 0.0, 0.0, 0.0
        for cj in c[1:]:          # Horner with the first three derivatives
            p3 = p3 * x + p2
            p2 = p2 * x + p1
            p1 = p1 * x + p
            p = p * x + cj
        return (p, p1, 2.0 * p2, 6.0 * p3)


def read_table_csv(path: str) -> tuple:
    """
    Return (times, values, line numbers) of a 't,y' CSV file.

    Blank lines and lines starting with '#' are skipped; the first other line may be
    a header.  Every other line must hold exactly two numbers (trailing empty cells
    are ignored); anything else raises ValueError naming the file and line.
    """
    times, values, lines = [], [], []
    seen_content = False
    try:
        with open(path, newline='') as fh:
            for lineno, row in enumerate(csv.reader(fh), start=1):
                cells = [c.strip() for c in row]
                while cells and not cells[-1]:
                    cells.pop()
                if not cells or cells[0].startswith('#'):
                    continue
                first, seen_content = not seen_content, True
                try:
                    nums = [float(c) for c in cells]
                except ValueError:
                    if first:
                        continue        # the header line
                    raise ValueError(f'{path} line {lineno}: {row!r} is not two numbers '
                                     f't, y') from None
                if len(nums) != 2:
                    raise ValueError(f'{path} line {lineno}: {len(nums)} cell(s), expected '
                                     f'2 (t [s], y [m])')
                times.append(nums[0])
                values.append(nums[1])
                lines.append(lineno)
    except FileNotFoundError:
        raise ValueError(f'{path}: no such file') from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f'{path}: cannot read a CSV table ({exc.__class__.__name__})') \
            from None
    if not times:
        raise ValueError(f'{path}: no data rows (expected lines "t,y" in s, m)')
    return times, values, lines


def make_reference(spec, base_dir: Optional[str] = None):
    """
    Build a reference from a dict: {'kind': 'steps'|'sine'|'sawtooth'|'file', ...}.

    The spec is checked first (:func:`check_reference_spec`); every problem, the
    table's included, raises ReferenceSpecError naming the key.
    """
    s = check_reference_spec(spec, base_dir)
    kind = s['kind']
    if kind == 'steps':
        return Steps(s['levels'], s['hold'])
    if kind == 'sine':
        return Sine(s['amplitude'], s['frequency'], s.get('offset', 0.0))
    if kind == 'sawtooth':
        return Sawtooth(s['low'], s['high'], s['period'])
    try:
        return Table.from_csv(s['path'], s.get('interpolation', DEFAULT_INTERPOLATION))
    except ValueError as exc:
        raise ReferenceSpecError('path', str(exc)) from None
