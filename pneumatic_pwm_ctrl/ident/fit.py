"""
Grey-box identification of the plant's parameters from recorded runs (issue 16).

Stages (docs/identification.md):

1. Supply and exhaust pressure: the plateaus a chamber reaches when held open to
   supply or exhaust (closed form).
2. Flow start (closed form): over a sample interval in which a chamber's valves were
   settled, mass balance gives the flow  Q = (V dP/dt + k P A y') / (k r T)  with
   V = A (l/2 +- y) + V0.  Q is linear in the chamber's two conductances and its dead
   volume for a given critical ratio b, so a grid over b with linear least squares
   gives C_1..C_4, b, V0P, V0N.
3. Delays (global start): a grid of opening / closing delays through the batch
   pressure path, from the stage 2 flows.
4. Pressure output error: scipy.optimize.least_squares on the simulated chamber
   pressures (core/loop/batch.py pressure path, the piston moved along the recorded
   position, segments restarted from the measured pressures) over C_1..C_4, b, the
   two delays and the dead volumes; the finite-difference Jacobian is one population
   on the executor.
5. Mechanics (closed form): the force balance M y'' = tau + F_ext - b_v y' - F_fric(y')
   on Savitzky-Golay derivatives of the position, linear in M, b_v, F_c and F_s - F_c,
   on samples of steady sliding.
6. Dry friction by position output error: the whole plant (core/loop/batch.py full path)
   over slow segments restarted from the measured state, least squares on F_c,
   F_s - F_c and b_v (stiction shows in sticking and breakaway, not in sliding).

Uncertainties: from the Jacobian (stage 4) and the regression (stage 5), inflated by
the residuals' integrated autocorrelation time; pairs correlated beyond 0.95 are
reported as not separable.
"""

from collections import namedtuple
from dataclasses import replace
import math
import sys
import time

import numpy as np

from ..core._jit import compile_kernels, kernel
from ..core.loop.batch import parameter_arrays, simulate_pressures
from ..core.loop.executors import SerialExecutor
from ..core.params import PlantParams, RigParams
from ..core.plant.flow import mass_flow

RIG_FIELDS = frozenset(name for name, *_ in RigParams.describe())


class Params(namedtuple('Params', 'rig plant')):
    """A simulated rig: RigParams and PlantParams; attributes read from either."""

    __slots__ = ()

    def __getattr__(self, name):
        """Return the field ``name`` of the rig or, failing that, of the plant."""
        rig, plant = tuple.__getitem__(self, 0), tuple.__getitem__(self, 1)
        return getattr(rig if name in RIG_FIELDS else plant, name)

    def with_values(self, **values):
        """Return a copy with fields set, each in the group that holds it."""
        rig = {k: v for k, v in values.items() if k in RIG_FIELDS}
        plant = {k: v for k, v in values.items() if k not in RIG_FIELDS}
        return Params(replace(self.rig, **rig) if rig else self.rig,
                      replace(self.plant, **plant) if plant else self.plant)


FLOW_NAMES = ('conductance_1', 'conductance_2', 'conductance_3', 'conductance_4',
              'critical_ratio', 'opening_delay', 'closing_delay', 'dead_volume_p',
              'dead_volume_n', 'supply_pressure', 'exhaust_pressure')
LOG_NAMES = {'conductance_1', 'conductance_2', 'conductance_3', 'conductance_4',
             'dead_volume_p', 'dead_volume_n'}
#: Finite-difference steps (log scale for the log parameters, s for the delays).
FD_STEP = {'critical_ratio': 1e-3, 'opening_delay': 2e-5, 'closing_delay': 2e-5,
           'supply_pressure': 50.0, 'exhaust_pressure': 50.0, 'conductance_ramp': 2e-5}
LOG_FD = 2e-3
BOUNDS = {'critical_ratio': (0.05, 0.9), 'opening_delay': (0.0, 6e-3),
          'closing_delay': (0.0, 4e-3), 'supply_pressure': (1e4, 2e6),
          'exhaust_pressure': (1e3, 2e6), 'conductance_ramp': (0.0, 3e-3)}
SEGMENT = 250            # samples per restarted pressure segment (0.5 s at 500 Hz)
PRESSURE_SCALE = 1e3     # Pa per residual unit


def log(msg, quiet=False):
    """Progress on stderr."""
    if not quiet:
        print(f'[identify] {msg}', file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- stage 1
def supply_exhaust(records, base, settle=10):
    """Return (P_S, P_E) from the pressures at the end of long holds open to each (start)."""
    sup, exh = [], []
    for r in records:
        for col_in, col_out, p in ((0, 1, r.p_p), (2, 3, r.p_n)):
            for col, acc in ((col_in, sup), (col_out, exh)):
                open_ = r.commands[:, col].astype(bool)
                run = 0
                for k in range(r.n):
                    run = run + 1 if open_[k] else 0
                    if run >= settle and (k + 1 == r.n or not open_[k + 1]):
                        acc.append(np.median(p[k - 2:k + 1]))
    # A hold may end before the chamber settles: the plateaus nearest the rail count.
    ps = float(np.percentile(sup, 90)) if len(sup) >= 3 else base.supply_pressure
    pe = float(np.percentile(exh, 10)) if len(exh) >= 3 else base.exhaust_pressure
    return ps, pe


# --------------------------------------------------------------------------- stage 2
@kernel
def _unit_flows(p_up, p_down, b, r_lam, temp):
    out = np.empty(p_up.shape[0])
    for i in range(p_up.shape[0]):
        out[i] = mass_flow(p_up[i], p_down[i], 1.0, b, r_lam, temp)
    return out


def _settled(cmd, k, cols, history=3):
    """Mask of samples k whose chamber valves were unchanged over the last samples."""
    ok = np.ones(len(k), dtype=bool)
    for h in range(1, history + 1):
        for c in cols:
            ok &= cmd[k - h, c] == cmd[k, c]
    return ok


def flow_start(records, base, quiet=False):
    """Return {name: value} of C_1..C_4, b, V0P, V0N from the mass balance (stage 2)."""
    compile_kernels()
    grid = np.arange(0.10, 0.651, 0.01)
    chambers = []
    for side, cols, area, sign in (('p', (0, 1), base.area_p, 1.0),
                                   ('n', (2, 3), base.area_n, -1.0)):
        rows = {'alpha': [], 'beta': [], 'up_in': [], 'dn_in': [], 'up_out': [],
                'dn_out': [], 'kind': []}
        for r in records:
            p = r.p_p if side == 'p' else r.p_n
            k = np.arange(3, r.n - 1)
            ok = _settled(r.commands, k, cols)
            k = k[ok]
            cin, cout = r.commands[k, cols[0]], r.commands[k, cols[1]]
            dp = (p[k + 1] - p[k]) / r.dt
            pm = 0.5 * (p[k + 1] + p[k])
            ym = 0.5 * (r.y[k + 1] + r.y[k])
            v = (r.y[k + 1] - r.y[k]) / r.dt
            kk = base.polytropic
            rt = base.gas_constant * base.temperature
            swept = area * (base.stroke / 2 + sign * ym)
            alpha = (swept * dp + kk * pm * area * sign * v) / (kk * rt)
            beta = dp / (kk * rt)
            moving = np.abs(v) > 0.02
            kind = np.where(cin == 1, 1, np.where(cout == 1, 2, 0))
            use = (kind > 0) | moving
            # Far from the supply / exhaust plateau only: near them dP/dt is noise.
            use &= (kind != 1) | (pm < base.supply_pressure - 8e3)
            use &= (kind != 2) | (pm > base.exhaust_pressure + 8e3)
            rows['alpha'].append(alpha[use])
            rows['beta'].append(beta[use])
            rows['kind'].append(kind[use])
            rows['up_in'].append(np.full(use.sum(), base.supply_pressure))
            rows['dn_in'].append(pm[use])
            rows['up_out'].append(pm[use])
            rows['dn_out'].append(np.full(use.sum(), base.exhaust_pressure))
        chambers.append({key: np.concatenate(v) for key, v in rows.items()})
    best = None
    for b in grid:
        total, sol = 0.0, []
        for ch in chambers:
            g_in = _unit_flows(ch['up_in'], ch['dn_in'], b, base.laminar_ratio,
                               base.temperature)
            g_out = _unit_flows(ch['up_out'], ch['dn_out'], b, base.laminar_ratio,
                                base.temperature)
            a = np.column_stack([np.where(ch['kind'] == 1, g_in, 0.0),
                                 np.where(ch['kind'] == 2, -g_out, 0.0), -ch['beta']])
            x, *_ = np.linalg.lstsq(a, ch['alpha'], rcond=None)
            total += float(np.sum((a @ x - ch['alpha']) ** 2))
            sol.append(x)
        if best is None or total < best[0]:
            best = (total, b, sol)
    _, b, ((c1, c2, v0p), (c3, c4, v0n)) = best
    clip_c = lambda c: float(np.clip(c, 1e-10, 1e-7))   # noqa: E731
    clip_v = lambda v: float(np.clip(v, 1e-8, 1e-4))    # noqa: E731
    out = {'conductance_1': clip_c(c1), 'conductance_2': clip_c(c2),
           'conductance_3': clip_c(c3), 'conductance_4': clip_c(c4),
           'critical_ratio': float(b), 'dead_volume_p': clip_v(v0p),
           'dead_volume_n': clip_v(v0n)}
    log('mass-balance start: ' + ', '.join(f'{k} {v:.4g}' for k, v in out.items()), quiet)
    return out


# --------------------------------------------------------------------------- stages 3-4
class PressureProblem:
    """The pressure output-error problem of some records: theta -> residuals (kPa)."""

    def __init__(self, records, base, segment=SEGMENT, names=FLOW_NAMES):
        from scipy.signal import savgol_filter
        self.base = base
        self.names = tuple(names)
        cmds, ys, p_meas, starts, lengths = [], [], [], [], []
        offset = 0
        for r in records:
            cmds.append(r.commands)
            ys.append(savgol_filter(r.y, 7, 2))
            p_meas.append(np.column_stack([r.p_p, r.p_n]))
            for s in range(0, r.n - 10, segment):
                starts.append(offset + s)
                lengths.append(min(segment, r.n - s))
            offset += r.n
        self.dt = records[0].dt
        # Records are joined; a segment never crosses a join (they start at each record).
        self.data = {'commands': np.concatenate(cmds), 'y': np.concatenate(ys),
                     'p': np.concatenate(p_meas), 'start': np.array(starts),
                     'length': np.array(lengths), 'dt': self.dt}
        self.n_res = int(sum(x - 1 for x in lengths)) * 2

    def params(self, theta):
        """Return the PlantParams of a parameter vector theta (``names`` order)."""
        values = {}
        for name, v in zip(self.names, theta):
            values[name] = float(math.exp(v)) if name in LOG_NAMES else float(v)
        return self.base.with_values(**values)

    def to_theta(self, params):
        """Return the vector theta of PlantParams."""
        return np.array([math.log(getattr(params, n)) if n in LOG_NAMES else getattr(params, n)
                         for n in self.names])

    def steps(self):
        """Return the finite-difference step per theta component."""
        return np.array([LOG_FD if n in LOG_NAMES else FD_STEP[n] for n in self.names])

    def bounds(self):
        """Return (lower, upper) of theta."""
        lo, hi = [], []
        for n in self.names:
            if n in LOG_NAMES:
                a, b = ((1e-10, 1e-7) if n.startswith('conductance') else (1e-8, 1e-4))
                lo.append(math.log(a))
                hi.append(math.log(b))
            else:
                lo.append(BOUNDS[n][0])
                hi.append(BOUNDS[n][1])
        return np.array(lo), np.array(hi)


def pressure_residuals(thetas_params, data):
    """Executor job: residual vectors (kPa) of a list of PlantParams on the shared data."""
    vecs, delays, steps = parameter_arrays(thetas_params)
    n_seg = len(data['start'])
    n_set = len(thetas_params)
    index = np.repeat(np.arange(n_set), n_seg)
    start = np.tile(data['start'], n_set)
    length = np.tile(data['length'], n_set)
    p0 = data['p'][start]
    sim = simulate_pressures(vecs, delays, steps, data['commands'], data['dt'], data['y'],
                             p0, index, start, length)
    out = []
    for s in range(n_set):
        parts = []
        for j in range(n_seg):
            m = s * n_seg + j
            k0, n = data['start'][j], data['length'][j]
            parts.append((sim[m, 1:n] - data['p'][k0 + 1:k0 + n]).ravel())
        out.append(np.concatenate(parts) / PRESSURE_SCALE)
    return out


def evaluate(problem, executor, param_list, residuals=None):
    """
    Return the residual vectors of a population, split over the executor's workers.

    ``residuals``: the residual function (default pressure_residuals).
    """
    n_jobs = max(1, min(len(param_list), executor.workers))
    chunks = [param_list[i::n_jobs] for i in range(n_jobs)]
    results = executor.run(residuals or pressure_residuals, chunks, problem.data)
    out = [None] * len(param_list)
    for i, res in enumerate(results):
        for j, r in enumerate(res):
            out[i + j * n_jobs] = r
    return out


def delay_start(problem, params, executor, quiet=False):
    """Return params with the best (opening, closing) delay of a grid (stage 3)."""
    grid = [(to, tc) for to in np.arange(0.3e-3, 3.01e-3, 0.2e-3)
            for tc in (0.1e-3, 0.3e-3, 0.6e-3)]
    cands = [params.with_values(opening_delay=float(to), closing_delay=float(tc))
             for to, tc in grid]
    res = evaluate(problem, executor, cands)
    cost = [float(np.sum(r ** 2)) for r in res]
    best = cands[int(np.argmin(cost))]
    log(f'delay grid ({len(grid)} sets): opening {best.opening_delay * 1e3:.2f} ms, '
        f'closing {best.closing_delay * 1e3:.2f} ms', quiet)
    return best


def autocorrelation_time(r, max_lag=200):
    """Return the integrated autocorrelation time of residuals r (>= 1)."""
    r = np.asarray(r) - np.mean(r)
    var = float(np.dot(r, r))
    if var == 0.0:
        return 1.0
    tau = 1.0
    for lag in range(1, min(max_lag, len(r) // 4)):
        rho = float(np.dot(r[:-lag], r[lag:])) / var
        if rho < 0.05:
            break
        tau += 2.0 * rho
    return tau


def fit_pressures(problem, params, executor, quiet=False, max_iter=30):
    """Least-squares fit of the flow parameters (stage 4); return (params, info)."""
    from scipy.optimize import least_squares
    h = problem.steps()
    lo, hi = problem.bounds()
    cache = {}
    n_eval = [0]

    def population(theta):
        key = theta.tobytes()
        if key in cache:
            return cache[key]
        cands = [problem.params(theta)]
        cands += [problem.params(theta + h[j] * e) for j, e in enumerate(np.eye(len(theta)))]
        res = evaluate(problem, executor, cands)
        n_eval[0] += len(cands)
        cache.clear()
        cache[key] = res
        return res

    def fun(theta):
        return population(theta)[0]

    def jac(theta):
        res = population(theta)
        return np.column_stack([(res[j + 1] - res[0]) / h[j] for j in range(len(theta))])

    t0 = time.perf_counter()
    theta0 = np.clip(problem.to_theta(params), lo + 1e-9, hi - 1e-9)

    def progress(theta):
        r = fun(theta)
        log(f'pressure fit: rms {math.sqrt(np.mean(r ** 2)):.3f} kPa after {n_eval[0]} '
            f'simulations ({time.perf_counter() - t0:.0f} s)', quiet)

    progress(theta0)
    sol = least_squares(fun, theta0, jac=jac, bounds=(lo, hi), x_scale=h * 50,
                        max_nfev=max_iter, xtol=1e-6, ftol=1e-8, method='trf')
    progress(sol.x)
    r = sol.fun
    jmat = jac(sol.x)
    dof = max(1, len(r) - len(sol.x))
    s2 = float(np.dot(r, r)) / dof
    tau = autocorrelation_time(r)
    try:
        cov = np.linalg.inv(jmat.T @ jmat) * s2 * tau
    except np.linalg.LinAlgError:
        cov = np.full((len(sol.x), len(sol.x)), np.inf)
    info = {'theta': sol.x, 'cov': cov, 'rms_kpa': math.sqrt(float(np.mean(r ** 2))),
            'tau': tau, 'simulations': n_eval[0], 'wall_s': time.perf_counter() - t0,
            'nfev': sol.nfev}
    return problem.params(sol.x), info


def flow_uncertainty(problem, params, info):
    """Return {name: (value, 1-sigma)} and the strongly correlated pairs of stage 4."""
    cov = info['cov']
    names = problem.names
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    out = {}
    for i, name in enumerate(names):
        v = getattr(params, name)
        out[name] = (v, v * sd[i] if name in LOG_NAMES else sd[i])
    # The delay difference: var(a - b) = var a + var b - 2 cov ab.
    io, ic = names.index('opening_delay'), names.index('closing_delay')
    var_d = cov[io, io] + cov[ic, ic] - 2 * cov[io, ic]
    out['delay_difference'] = (params.opening_delay - params.closing_delay,
                               math.sqrt(max(var_d, 0.0)))
    corr = cov / np.outer(sd, sd)
    pairs = [(names[i], names[j], float(corr[i, j]))
             for i in range(len(names)) for j in range(i + 1, len(names))
             if np.isfinite(corr[i, j]) and abs(corr[i, j]) > 0.95]
    return out, pairs


# --------------------------------------------------------------------------- stage 5
def fit_mechanics(records, base, window=21, v_min=0.004, quiet=False, fit_mass=False):
    """
    Return ({name: (value, 1-sigma)}, info) of viscous, Coulomb and static friction.

    The moving mass is base.mass (weigh it) unless ``fit_mass``: then it is a fourth
    unknown (its estimate carries a few % bias from the smoothing on pulse transients).

    Linear least squares of the force balance on Savitzky-Golay smoothed signals
    (the same smoothing on every term), on samples sliding one way over the whole
    window (dry friction is undetermined while the piston sticks).
    """
    from numpy.lib.stride_tricks import sliding_window_view
    from scipy.signal import savgol_filter
    rows, rhs, groups = [], [], []
    for r in records:
        dt = r.dt
        # One smoothing F for every term, then differences: F commutes with them, and
        # the second difference averages y'' over two samples with weights (1, 2, 1)/4,
        # which is what the force gets too.  (Savitzky-Golay derivative filters do not
        # match the smoothing filter's response: that biased the mass by 10 %.)
        ys = savgol_filter(r.y, window, 3)
        y = ys
        v = np.gradient(ys, dt)
        a = np.zeros_like(ys)
        a[1:-1] = (ys[2:] - 2.0 * ys[1:-1] + ys[:-2]) / dt ** 2
        tau = (base.area_p * r.p_p - base.area_n * r.p_n
               - (base.area_p - base.area_n) * base.atmospheric_pressure)
        force = np.convolve(savgol_filter(tau + r.force, window, 3), [0.25, 0.5, 0.25],
                            mode='same')
        half = window // 2
        win = sliding_window_view(v, window)
        vmin = np.full(len(v), -np.inf)
        vmax = np.full(len(v), np.inf)
        vmin[half:len(v) - half] = win.min(axis=1)
        vmax[half:len(v) - half] = win.max(axis=1)
        steady = (vmin > v_min) | (vmax < -v_min)
        steady &= np.abs(y) < base.stroke / 2 - 0.003
        sgn = np.sign(v)
        strib = np.exp(-(v / base.stribeck_velocity) ** 2) * sgn
        a_s = a[steady]
        rows.append(np.column_stack([a_s, v[steady], sgn[steady], strib[steady]]))
        rhs.append(force[steady])
        groups.append(np.flatnonzero(steady))
    x_mat = np.concatenate(rows)
    b_vec = np.concatenate(rhs)
    if len(b_vec) < 50:
        raise ValueError(f'only {len(b_vec)} samples of steady sliding: no friction estimate')
    if not fit_mass:
        b_vec = b_vec - base.mass * x_mat[:, 0]
        x_mat = np.column_stack([np.zeros(len(b_vec)), x_mat[:, 1:]])
        x_mat[:, 0] = 0.0
    cols = slice(0, 4) if fit_mass else slice(1, 4)
    coef = np.zeros(4)
    cov = np.zeros((4, 4))
    sol, *_ = np.linalg.lstsq(x_mat[:, cols], b_vec, rcond=None)
    coef[cols] = sol
    if not fit_mass:
        coef[0] = base.mass
    res = b_vec - x_mat @ coef if fit_mass else b_vec - x_mat[:, 1:] @ coef[1:]
    dof = max(1, len(b_vec) - 4)
    s2 = float(res @ res) / dof
    tau_ac = autocorrelation_time(res)
    xs = x_mat[:, cols]
    cov[cols, cols] = np.linalg.inv(xs.T @ xs) * s2 * tau_ac
    sd = np.sqrt(np.diag(cov))
    mass, visc, fc, dfs = coef
    names = {'viscous': (visc, sd[1]), 'coulomb_friction': (fc, sd[2]),
             'static_friction': (fc + dfs, math.sqrt(max(cov[2, 2] + cov[3, 3]
                                                         + 2 * cov[2, 3], 0.0)))}
    if fit_mass:
        names['mass'] = (mass, sd[0])
    info = {'samples': int(len(b_vec)), 'rms_n': math.sqrt(float(np.mean(res ** 2))),
            'tau': tau_ac}
    log(f'force balance on {len(b_vec)} sliding samples: M {mass:.3f} kg, b_v {visc:.1f} '
        f'N s/m, F_c {fc:.3f} N, F_s {fc + dfs:.3f} N (residual {info["rms_n"]:.3f} N)',
        quiet)
    return names, info


# --------------------------------------------------------------------------- stage 6
FRICTION_NAMES = ('coulomb_friction', 'stiction_excess', 'viscous')
FRICTION_FD = np.array([2e-3, 2e-3, 0.05])
POSITION_SCALE = 1e-5    # m per residual unit (the LVDT noise is 2e-5 m)


class FrictionProblem:
    """
    Dry friction by position output error of the whole plant (core/loop/batch.py full path).

    Segments of ``segment`` samples in which the piston moves slowly (|y'| below
    ``v_max`` throughout: holds and ramps, where it sticks and breaks away) start from
    the measured state (position, smoothed velocity, pressures) and are simulated with
    the identified flows; the residual is the position.  Unknowns F_c, F_s - F_c, b_v.
    """

    def __init__(self, records, plant, segment=100, v_max=0.1):
        from scipy.signal import savgol_filter
        self.plant = plant
        cmds, ys, fs, x0s, starts = [], [], [], [], []
        offset = 0
        for r in records:
            ysm = savgol_filter(r.y, 7, 2)
            v = savgol_filter(r.y, 21, 3, deriv=1, delta=r.dt)
            for s0 in range(10, r.n - segment - 1, segment):
                if np.abs(v[s0:s0 + segment]).max() < v_max:
                    starts.append(offset + s0)
                    x0s.append([ysm[s0], v[s0], r.p_p[s0], r.p_n[s0], 0.0, 0.0])
            cmds.append(r.commands)
            ys.append(r.y)
            fs.append(r.force)
            offset += r.n
        self.data = {'commands': np.concatenate(cmds), 'y': np.concatenate(ys),
                     'force': np.concatenate(fs), 'x0': np.array(x0s),
                     'start': np.array(starts, dtype=np.int64), 'segment': segment,
                     'dt': records[0].dt}

    def params(self, theta):
        """Return the PlantParams of theta = (F_c, F_s - F_c, b_v)."""
        fc, dfs, bv = (float(x) for x in theta)
        return self.plant.with_values(coulomb_friction=fc, static_friction=fc + dfs,
                                      viscous=bv)


def position_residuals(param_list, data):
    """Executor job: position residual vectors (POSITION_SCALE units) of PlantParams."""
    from ..core.loop.batch import simulate_full
    vecs, delays, steps = parameter_arrays(param_list)
    n_seg, n_set, seg = len(data['start']), len(param_list), data['segment']
    index = np.repeat(np.arange(n_set), n_seg)
    start = np.tile(data['start'], n_set)
    x0 = np.tile(data['x0'], (n_set, 1))
    sim = simulate_full(vecs, delays, steps, data['commands'], data['dt'], x0, data['force'],
                        index, start, seg)
    meas = data['y'][data['start'][:, None] + np.arange(seg)[None, :]]
    return [((sim[s * n_seg:(s + 1) * n_seg, 1:, 0] - meas[:, 1:]) / POSITION_SCALE).ravel()
            for s in range(n_set)]


def fit_friction(problem, start, executor, quiet=False, max_iter=20):
    """Least-squares fit of F_c, F_s, b_v on the position (stage 6); return (params, info)."""
    from scipy.optimize import least_squares
    if len(problem.data['start']) < 5:
        raise ValueError('too few slow segments for the friction fit')
    h = FRICTION_FD
    cache = {}
    t0 = time.perf_counter()

    def population(theta):
        key = theta.tobytes()
        if key not in cache:
            cands = [problem.params(theta)]
            cands += [problem.params(theta + h[j] * e) for j, e in enumerate(np.eye(3))]
            cache.clear()
            cache[key] = evaluate(problem, executor, cands, position_residuals)
        return cache[key]

    def fun(theta):
        return population(theta)[0]

    def jac(theta):
        res = population(theta)
        return np.column_stack([(res[j + 1] - res[0]) / h[j] for j in range(3)])

    theta0 = np.array([start.coulomb_friction, start.static_friction - start.coulomb_friction,
                       start.viscous])
    r0 = fun(theta0)
    sol = least_squares(fun, theta0, jac=jac, bounds=([0.0, 0.0, 0.0], [1e3, 1e3, 1e4]),
                        x_scale=h * 50, max_nfev=max_iter, method='trf')
    r = sol.fun
    jmat = jac(sol.x)
    s2 = float(r @ r) / max(1, len(r) - 3)
    try:
        cov = np.linalg.inv(jmat.T @ jmat) * s2 * autocorrelation_time(r)
    except np.linalg.LinAlgError:
        cov = np.full((3, 3), np.inf)
    fc, dfs, bv = sol.x
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    est = {'coulomb_friction': (fc, sd[0]),
           'static_friction': (fc + dfs, math.sqrt(max(cov[0, 0] + cov[1, 1]
                                                       + 2 * cov[0, 1], 0.0))),
           'viscous': (bv, sd[2])}
    info = {'segments': len(problem.data['start']),
            'rms_mm': math.sqrt(float(np.mean(r ** 2))) * POSITION_SCALE * 1e3,
            'start_rms_mm': math.sqrt(float(np.mean(r0 ** 2))) * POSITION_SCALE * 1e3,
            'wall_s': time.perf_counter() - t0}
    log(f'position fit on {info["segments"]} slow segments: F_c {fc:.3f} N, F_s '
        f'{fc + dfs:.3f} N, b_v {bv:.1f} N s/m (position RMS {info["start_rms_mm"]:.3f} -> '
        f'{info["rms_mm"]:.3f} mm, {info["wall_s"]:.0f} s)', quiet)
    return problem.params(sol.x), est, info


# --------------------------------------------------------------------------- driver
def identify(records, executor=None, base=None, quiet=False, fit_mass=False, max_iter=30,
             fit_ramp=False):
    """
    Identify the rig from records; return (Params (rig, plant), report dict).

    ``base`` ((RigParams, PlantParams); default: the package defaults, never a bag's
    parameters) holds what is not identified (geometry, k, T, ...).  ``fit_ramp`` adds
    the conductance ramp to the pressure fit (started at 0.5 ms, the delays then lose
    half of it each).
    """
    t0 = time.perf_counter()
    executor = executor or SerialExecutor()
    base = Params(*(base or (RigParams(), PlantParams()))).with_values(
        conductance_ramp=0.0, position_noise=0.0, pressure_noise=0.0, force_noise=0.0)
    n = sum(r.n for r in records)
    log(f'{len(records)} record(s), {n} samples ({n * records[0].dt:.1f} s), '
        f'{executor.workers} worker(s)', quiet)
    ps, pe = supply_exhaust(records, base)
    base = base.with_values(supply_pressure=ps, exhaust_pressure=pe)
    log(f'supply {ps / 1e5:.4f} bar, exhaust {pe / 1e5:.4f} bar (plateaus)', quiet)
    start = base.with_values(**flow_start(records, base, quiet))
    problem = PressureProblem(records, base)
    start = delay_start(problem, start, executor, quiet)
    flow, info = fit_pressures(problem, start, executor, quiet, max_iter)
    if fit_ramp:
        problem = PressureProblem(records, base, names=FLOW_NAMES + ('conductance_ramp',))
        ramp0 = 5e-4
        start = flow.with_values(conductance_ramp=ramp0,
                                 opening_delay=max(flow.opening_delay - ramp0 / 2, 0.0),
                                 closing_delay=max(flow.closing_delay - ramp0 / 2, 0.0))
        flow, info = fit_pressures(problem, start, executor, quiet, max_iter)
    estimates, pairs = flow_uncertainty(problem, flow, info)
    mech, mech_info = fit_mechanics(records, base, quiet=quiet, fit_mass=fit_mass)
    values = {k: float(v[0]) for k, v in mech.items()}
    values['viscous'] = max(values['viscous'], 0.0)
    values['coulomb_friction'] = max(values['coulomb_friction'], 0.0)
    values['static_friction'] = max(values['static_friction'], values['coulomb_friction'])
    plant = flow.with_values(**values)
    # Stiction shows where the piston sticks and breaks away, not in steady sliding:
    # refine the dry friction on the position of slow segments (start F_s = 1.2 F_c).
    friction_info = None
    try:
        fproblem = FrictionProblem(records, plant.with_values(
            static_friction=max(plant.static_friction, 1.2 * plant.coulomb_friction)))
        plant, fest, friction_info = fit_friction(fproblem, fproblem.plant, executor, quiet)
        mech.update(fest)
    except ValueError as exc:
        log(f'position fit skipped: {exc}', quiet)
    # The simulated sensors keep the package's noise figures (the fit ran without).
    noise = {k: getattr(PlantParams(), k) for k in ('position_noise', 'pressure_noise',
                                                    'force_noise')}
    plant = Params(plant.rig.validate(), replace(plant.plant, **noise).validate())
    estimates.update(mech)
    report = {'estimates': estimates, 'correlated': pairs, 'pressure_fit': info,
              'mechanics': mech_info, 'friction': friction_info,
              'wall_s': time.perf_counter() - t0}
    log(f'done in {report["wall_s"]:.1f} s', quiet)
    return plant, report
