"""
Batch simulation: a population of plants driven by one recorded valve-command sequence.

The physics is core/plant/cylinder.py's, not a copy: the full path calls its compiled
``integrate`` (RK4 of ``derivatives``) member by member, the pressure path calls
``pressure_rates`` (the chamber half of ``derivatives``) with the piston moved along
a recorded position.  What is new here is only the bookkeeping PneumaticPlant does
in Python, moved into one compiled loop over members and samples: commands at the
sample instants t_k = k dt, per-edge delays (a later command whose effect lands
earlier supersedes pending edges of its valve), the conductance ramp as the same
staircase of openings, integration split at every edge and sample.  So a member
equals PneumaticPlant fed the same commands, to floating point (test/test_batch.py).
Sensor noise is not added (states are true values).

A member m runs parameter set ``index[m]`` from sample ``start[m]`` for
``length[m]`` samples, starting from ``x0[m]``; before its start the commands of the
preceding samples are replayed through the delays (no integration), so a member
that starts mid-record has the valve states and pending edges of the rig there.
Members are independent: parameter sets times segments of a record form one batch.
"""

import math

import numpy as np

from .._jit import compile_kernels, kernel
from ..plant.cylinder import as_tuple, integrate, param_vector, pressure_rates

#: Pending edges kept per valve (a ramp adds one per integration step it spans); more
#: are refused (delays or ramps far above the sample period).
QUEUE = 256


def parameter_arrays(sets):
    """
    Return (vectors K x NPARAM, delays K x 3, steps K) of (RigParams, PlantParams) pairs.

    delays: [opening delay, closing delay, conductance ramp] (s) per set.
    """
    vecs = np.array([param_vector(rig, plant) for rig, plant in sets])
    delays = np.array([[rig.opening_delay, rig.closing_delay, plant.conductance_ramp]
                       for rig, plant in sets])
    steps = np.array([plant.integration_step for _, plant in sets])
    return vecs, delays, steps


def replay_window(delays, dt):
    """Return how many samples of command history fix the valve state at a start."""
    d = np.asarray(delays, float)
    return int(math.ceil(float(np.max(d[:, :2].max(axis=1) + d[:, 2])) / dt)) + 2


@kernel
def _push(qt, qs, qh, qn, eff, i, te, end, ramp, h):
    """
    Queue valve i's move to opening ``end`` from te on (PneumaticPlant.command/_ramp).

    Pending edges of i at or after te are dropped; with a ramp the opening moves from
    where it stands (the last pending edge, else the effective opening) as the plant's
    staircase of steps no longer than h.
    """
    n = qn[i]
    while n > qh[i] and qt[i, n - 1] >= te:
        n -= 1
    if n == qh[i]:
        qh[i] = 0
        n = 0
        start = eff[i]
    else:
        start = qs[i, n - 1]
    span = ramp * abs(end - start) if ramp > 0.0 else 0.0
    n_steps = max(1, math.ceil(span / h - 1e-9)) if span > 0.0 else 0
    if n + n_steps + 1 > qt.shape[1]:
        raise ValueError('too many pending valve edges (delays or ramp >> sample period)')
    if n_steps:
        w = span / n_steps
        for j in range(n_steps):
            qt[i, n] = te + j * w
            qs[i, n] = start + (end - start) * (j + 0.5) / n_steps
            n += 1
    qt[i, n] = te + span
    qs[i, n] = end
    qn[i] = n + 1


@kernel
def _command(cmd, t, od, cd, ramp, h, commanded, eff, qt, qs, qh, qn):
    """Command valve states cmd (0/1) at time t through the delays od (rise), cd (fall)."""
    for i in range(4):
        state = 1 if cmd[i] else 0
        if state != commanded[i]:
            commanded[i] = state
            _push(qt, qs, qh, qn, eff, i, t + (od if state else cd), float(state), ramp, h)


@kernel
def _next_edge(qt, qh, qn):
    """Return the earliest pending edge time (inf if none)."""
    best = np.inf
    for i in range(4):
        if qh[i] < qn[i] and qt[i, qh[i]] < best:
            best = qt[i, qh[i]]
    return best


@kernel
def _apply_due(t, eff, qt, qs, qh, qn):
    """Apply every pending edge with time <= t to the effective openings eff."""
    for i in range(4):
        while qh[i] < qn[i] and qt[i, qh[i]] <= t:
            eff[i] = qs[i, qh[i]]
            qh[i] += 1
        if qh[i] == qn[i]:
            qh[i] = 0
            qn[i] = 0


@kernel
def _warm_start(commands, start, window, dt, od, cd, ramp, h, commanded, eff, qt, qs, qh,
                qn):
    """Valve state at sample ``start``: replay the commands of the window before it."""
    first = start - window
    if first > 0:
        for i in range(4):
            commanded[i] = 1 if commands[first - 1, i] else 0
            eff[i] = float(commanded[i])
    else:
        first = 0
    for j in range(first, start):
        _command(commands[j], j * dt, od, cd, ramp, h, commanded, eff, qt, qs, qh, qn)
        _apply_due((j + 1) * dt, eff, qt, qs, qh, qn)


@kernel
def _valve_state():
    """Return empty edge queues (times, openings, heads, counts), commanded and effective."""
    return (np.zeros((4, QUEUE)), np.zeros((4, QUEUE)), np.zeros(4, np.int64),
            np.zeros(4, np.int64), np.zeros(4, np.int64), np.zeros(4))


@kernel
def _simulate_full(vecs, delays, steps, index, start, length, x0, commands, f_ext, dt,
                   window, out):
    qt, qs, qh, qn, commanded, eff = _valve_state()
    x = np.zeros(6)
    for m in range(index.shape[0]):
        k_par = index[m]
        p = vecs[k_par]
        od, cd, ramp, h = delays[k_par, 0], delays[k_par, 1], delays[k_par, 2], steps[k_par]
        qh[:] = 0
        qn[:] = 0
        commanded[:] = 0
        eff[:] = 0.0
        _warm_start(commands, start[m], window, dt, od, cd, ramp, h, commanded, eff, qt, qs,
                    qh, qn)
        x[:] = x0[m]
        t = start[m] * dt
        for j in range(length[m]):
            k = start[m] + j
            out[m, j, 0] = x[0]
            out[m, j, 1] = x[1]
            out[m, j, 2] = x[2]
            out[m, j, 3] = x[3]
            _command(commands[k], k * dt, od, cd, ramp, h, commanded, eff, qt, qs, qh, qn)
            t_end = (k + 1) * dt
            while t < t_end:
                te = _next_edge(qt, qh, qn)
                t_next = max(te, t) if te < t_end else t_end
                span = t_next - t
                if span > 1e-12:
                    integrate(x, eff, p, f_ext[k], span,
                              max(1, math.ceil(span / h - 1e-9)))
                t = t_next
                _apply_due(t, eff, qt, qs, qh, qn)
            t = t_end


@kernel
def _integrate_pressures(x, u, p, y0, v, duration, n_steps):
    """Advance chamber pressures x = [P_P, P_N] by RK4 with the piston at y0 + v t."""
    h = duration / n_steps
    h2 = 0.5 * h
    h6 = h / 6.0
    pp, pn = x[0], x[1]
    y = y0
    for _ in range(n_steps):
        c1, d1, _, _ = pressure_rates(y, v, pp, pn, u, p)
        c2, d2, _, _ = pressure_rates(y + h2 * v, v, pp + h2 * c1, pn + h2 * d1, u, p)
        c3, d3, _, _ = pressure_rates(y + h2 * v, v, pp + h2 * c2, pn + h2 * d2, u, p)
        c4, d4, _, _ = pressure_rates(y + h * v, v, pp + h * c3, pn + h * d3, u, p)
        pp += h6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
        pn += h6 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
        y += h * v
        if pp < 1.0:
            pp = 1.0
        if pn < 1.0:
            pn = 1.0
    x[0], x[1] = pp, pn


@kernel
def _simulate_pressures(vecs, delays, steps, index, start, length, p0, y_path, commands,
                        dt, window, out):
    qt, qs, qh, qn, commanded, eff = _valve_state()
    x = np.zeros(2)
    last = y_path.shape[0] - 1
    for m in range(index.shape[0]):
        k_par = index[m]
        p = vecs[k_par]
        pt = as_tuple(p)
        od, cd, ramp, h = delays[k_par, 0], delays[k_par, 1], delays[k_par, 2], steps[k_par]
        qh[:] = 0
        qn[:] = 0
        commanded[:] = 0
        eff[:] = 0.0
        _warm_start(commands, start[m], window, dt, od, cd, ramp, h, commanded, eff, qt, qs,
                    qh, qn)
        x[0], x[1] = p0[m, 0], p0[m, 1]
        t = start[m] * dt
        for j in range(length[m]):
            k = start[m] + j
            out[m, j, 0] = x[0]
            out[m, j, 1] = x[1]
            _command(commands[k], k * dt, od, cd, ramp, h, commanded, eff, qt, qs, qh, qn)
            t_end = (k + 1) * dt
            y_k = y_path[k]
            v = (y_path[min(k + 1, last)] - y_k) / dt
            while t < t_end:
                te = _next_edge(qt, qh, qn)
                t_next = max(te, t) if te < t_end else t_end
                span = t_next - t
                if span > 1e-12:
                    u = (eff[0], eff[1], eff[2], eff[3])
                    _integrate_pressures(x, u, pt, y_k + v * (t - k * dt), v, span,
                                         max(1, math.ceil(span / h - 1e-9)))
                t = t_next
                _apply_due(t, eff, qt, qs, qh, qn)
            t = t_end


def _members(n_sets, n_samples, index, start, length):
    """Normalise the member description (default: every set over the whole record)."""
    if index is None:
        index = np.arange(n_sets)
    index = np.ascontiguousarray(index, dtype=np.int64)
    m = len(index)
    start = np.zeros(m, np.int64) if start is None else np.broadcast_to(
        np.asarray(start, dtype=np.int64), (m,)).copy()
    if length is None:
        length = n_samples - start
    length = np.broadcast_to(np.asarray(length, dtype=np.int64), (m,)).copy()
    if index.min(initial=0) < 0 or index.max(initial=0) >= n_sets:
        raise ValueError('member index outside the parameter sets')
    if np.any(start < 0) or np.any(start + length > n_samples) or np.any(length < 0):
        raise ValueError('member segment outside the record')
    return index, start, length


def simulate_full(vecs, delays, steps, commands, dt, x0, f_ext=None, index=None,
                  start=None, length=None):
    """
    Simulate the whole plant for every member; return states (M, L, 4): y, y', P_P, P_N.

    ``vecs, delays, steps`` from :func:`parameter_arrays`; ``commands`` (N, 4) the
    valve command at each sample t_k = k dt; ``x0`` (M, 6) or (6,) the state at each
    member's start; ``f_ext`` (N,) the external force per sample (default 0).  Row j
    of a member is its state at t_{start+j}, before that sample's command.
    """
    compile_kernels()
    commands = np.ascontiguousarray(commands, dtype=np.uint8)
    n = len(commands)
    index, start, length = _members(len(vecs), n, index, start, length)
    x0 = np.ascontiguousarray(np.broadcast_to(np.asarray(x0, dtype=float),
                                              (len(index), 6)))
    f_ext = np.zeros(n) if f_ext is None else np.ascontiguousarray(f_ext, dtype=float)
    out = np.zeros((len(index), int(length.max(initial=0)), 4))
    _simulate_full(np.ascontiguousarray(vecs, dtype=float), np.asarray(delays, float),
                   np.asarray(steps, float), index, start, length, x0, commands, f_ext,
                   float(dt), replay_window(delays, dt), out)
    return out


def simulate_pressures(vecs, delays, steps, commands, dt, y_path, p0, index=None,
                       start=None, length=None):
    """
    Simulate the chamber pressures with the piston moved along ``y_path`` (N,) in m.

    The position is linear between samples (the velocity is the sample difference),
    so the chamber volumes follow the recorded piston.  Returns (M, L, 2): P_P, P_N
    at each member sample, before that sample's command; ``p0`` (M, 2) or (2,).
    """
    compile_kernels()
    commands = np.ascontiguousarray(commands, dtype=np.uint8)
    n = len(commands)
    index, start, length = _members(len(vecs), n, index, start, length)
    p0 = np.ascontiguousarray(np.broadcast_to(np.asarray(p0, dtype=float),
                                              (len(index), 2)))
    out = np.zeros((len(index), int(length.max(initial=0)), 2))
    _simulate_pressures(np.ascontiguousarray(vecs, dtype=float), np.asarray(delays, float),
                        np.asarray(steps, float), index, start, length, p0,
                        np.ascontiguousarray(y_path, dtype=float), commands, float(dt),
                        replay_window(delays, dt), out)
    return out
