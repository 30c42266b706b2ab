"""
What an identification needs from a bag: sensors and valve commands on one sample grid.

Only measured signals are taken: the LVDT position (joint_states position[0], not the
simulator's velocity), the two chamber pressures, the load cell and the valve
commands.  The parameters a bag stores are never read: the fit starts from the
package defaults.  Sensor samples are placed on the grid by their header stamps,
valve commands by their log time (the n-th command of a lockstep bag is sample n;
in a realtime bag the command's latency then adds to the identified delays).
"""

from dataclasses import dataclass

import numpy as np

from ..bag import reader
from ..bag.messages import stamp_ns
from ..core.pwm.modes import mode_of

NEEDED = ('joint_states', 'pressure_p', 'pressure_n', 'valve_command')


class IdentError(ValueError):
    """A bag cannot be identified from (one line naming the problem)."""


@dataclass
class Record:
    """One recorded run on the sample grid t_k = t0 + k dt."""

    path: str
    dt: float
    y: np.ndarray            # m, LVDT
    p_p: np.ndarray          # Pa abs
    p_n: np.ndarray
    force: np.ndarray        # N, load cell (0 where the bag has none)
    commands: np.ndarray     # (N, 4) uint8 U1..U4 commanded at t_k
    has_load_cell: bool = True

    @property
    def n(self):
        """Return the number of samples."""
        return len(self.y)

    @property
    def t(self):
        """Return the sample times (s) from the first sample."""
        return np.arange(self.n) * self.dt

    def cut(self, k0, k1):
        """Return samples k0..k1-1 as a new Record."""
        return Record(self.path, self.dt, self.y[k0:k1], self.p_p[k0:k1], self.p_n[k0:k1],
                      self.force[k0:k1], self.commands[k0:k1], self.has_load_cell)


def _stamped(bag, topic, value):
    """Return (header stamps ns, values) of a stamped topic, malformed messages left out."""
    ts = bag.topics[topic]
    t, v = [], []
    for m in ts.messages:
        try:
            t.append(stamp_ns(m.header.stamp))
            v.append(float(value(m)))
        except (AttributeError, IndexError, TypeError, ValueError):
            continue
    return np.array(t, dtype=np.int64), np.array(v)


def _on_grid(t_ns, values, t0, dt_ns, n):
    """Place stamped values on the grid (nearest sample), holding the last one in gaps."""
    k = np.rint((t_ns - t0) / dt_ns).astype(np.int64)
    keep = (k >= 0) & (k < n)
    out = np.full(n, np.nan)
    out[k[keep]] = values[keep]
    valid = ~np.isnan(out)
    if not valid.any():
        return out
    idx = np.where(valid, np.arange(n), 0)
    np.maximum.accumulate(idx, out=idx)
    out = out[idx]
    out[:np.argmax(valid)] = out[np.argmax(valid)]
    return out


def load_record(path, ns='/actuator'):
    """Read an identification Record from a bag; IdentError names what is missing."""
    ns = '/' + ns.strip('/')
    topics = [f'{ns}/{name}' for name in NEEDED + ('load_cell',)]
    try:
        bag = reader.read_bag(path, topics=topics)
    except reader.BagError as exc:
        raise IdentError(str(exc)) from None
    missing = [t for t in topics[:len(NEEDED)] if t not in bag.topics or not bag.topics[t]]
    if missing:
        raise IdentError(f'{path}: lacks {", ".join(missing)} (an identification bag needs '
                         f'{", ".join(f"{ns}/{n}" for n in NEEDED)})')
    t_y, y = _stamped(bag, f'{ns}/joint_states', lambda m: m.position[0])
    if len(t_y) < 100:
        raise IdentError(f'{path}: only {len(t_y)} joint_states samples')
    dt_ns = int(np.median(np.diff(t_y)))
    if dt_ns <= 0:
        raise IdentError(f'{path}: joint_states stamps do not advance')
    t0 = int(t_y[0])
    n = int(np.rint((t_y[-1] - t0) / dt_ns)) + 1
    y = _on_grid(t_y, y, t0, dt_ns, n)
    t_p, pp = _stamped(bag, f'{ns}/pressure_p', lambda m: m.fluid_pressure)
    t_n, pn = _stamped(bag, f'{ns}/pressure_n', lambda m: m.fluid_pressure)
    pp = _on_grid(t_p, pp, t0, dt_ns, n)
    pn = _on_grid(t_n, pn, t0, dt_ns, n)
    has_lc = f'{ns}/load_cell' in bag.topics and len(bag.topics[f'{ns}/load_cell'])
    if has_lc:
        t_f, f = _stamped(bag, f'{ns}/load_cell', lambda m: m.wrench.force.x)
        force = _on_grid(t_f, f, t0, dt_ns, n)
    else:
        force = np.zeros(n)
    t_v, valves = reader.valve_states(bag, ns)
    ok = np.array([mode_of(v) > 0 for v in valves], dtype=bool)
    t_v, valves = t_v[ok], valves[ok]
    if not len(t_v):
        raise IdentError(f'{path}: {ns}/valve_command holds no valid command')
    k = np.rint((t_v - t0) / dt_ns).astype(np.int64)
    commands = np.zeros((n, 4), np.uint8)
    idx = np.searchsorted(k, np.arange(n), side='right') - 1
    commands[idx >= 0] = valves[idx[idx >= 0]]
    if np.isnan(pp).any() or np.isnan(pn).any() or np.isnan(y).any():
        raise IdentError(f'{path}: a sensor topic has no sample at all')
    return Record(str(path), dt_ns * 1e-9, y, pp, pn, force, commands, bool(has_lc))
