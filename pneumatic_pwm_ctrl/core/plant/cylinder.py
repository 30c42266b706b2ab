"""
The simulated actuator: valves, flows, chambers and piston (MODEL.md section 2).

State ``x = [y, y', P_P, P_N, m_P, m_N]``: position (m, centred frame), velocity,
chamber pressures (Pa abs) and the net air mass that has entered each chamber since
the start (kg, for the mass-balance check).

    V_P = A_P (l/2 + y) + V0P            V_N = A_N (l/2 - y) + V0N
    Q_P = U1 Q(P_S, P_P) - U2 Q(P_P, P_E)    Q_N = U3 Q(P_S, P_N) - U4 Q(P_N, P_E)
    P_P' = k r T Q_P / V_P - k P_P A_P y' / V_P
    P_N' = k r T Q_N / V_N + k P_N A_N y' / V_N
    tau  = A_P P_P - A_N P_N - (A_P - A_N) P_atm
    (M + m_load + m_c) y'' = tau - b_v y' - F_fric(y') + tau_Ext + m_load g + F_wall(y, y')

m_c (``coupled_mass``) moves with the piston beyond the load cell (a hand gripping the
master's handle), so the load cell reads tau_Ext + F_wall - m_c y'': the force the
piston side receives, as Table XI's tau_h on the master.

Valve states are piecewise constant between edges; a rising command takes effect
``opening_delay`` later and a falling one ``closing_delay`` later, so a pulse
shorter than ``opening_delay - closing_delay`` never opens the valve.  Each interval
between edges is integrated with fixed-step RK4 (step <= ``integration_step``).
End stops are hard: the position is clamped and the velocity into the stop zeroed.
"""

import math
from typing import Optional, Sequence

import numpy as np

from .flow import mass_flow
from .measurement import Measurement  # noqa: F401 (re-export)
from .._jit import compile_kernels, kernel
from ..params import PlantParams, RigParams
from ..safety.validation import check_valves

GRAVITY = 9.81
NOISE_BLOCK = 256    # sensor-noise rows drawn per RNG call

# Index layout of the parameter vector handed to the compiled kernel.
(_L2, _AP, _AN, _V0P, _V0N, _PS, _PE, _PATM, _K, _RT, _T, _BV, _M, _MLOAD,
 _C1, _C2, _C3, _C4, _BCR, _RLAM, _FC, _FS, _VS, _VEPS,
 _WALL, _YW, _KE, _BE, _MC, _NPARAM) = range(30)
assert _NPARAM == 29, 'as_tuple() lists the parameter vector element by element'


def initial_pressures(rig: RigParams, p: PlantParams) -> tuple:
    """Return (P_P, P_N) at t = 0: plant.initial_pressure_*, negative = (P_S + P_E) / 2."""
    mid = 0.5 * (rig.supply_pressure + rig.exhaust_pressure)
    return tuple(v if v >= 0.0 else mid for v in (p.initial_pressure_p, p.initial_pressure_n))


def param_vector(r: RigParams, p: PlantParams, v=None) -> np.ndarray:
    """Pack the rig and the plant's own parameters into the kernel's float vector."""
    v = np.zeros(_NPARAM) if v is None else v
    v[_L2] = r.stroke / 2
    v[_AP], v[_AN] = r.area_p, r.area_n
    v[_V0P], v[_V0N] = r.dead_volume_p, r.dead_volume_n
    v[_PS], v[_PE], v[_PATM] = r.supply_pressure, r.exhaust_pressure, r.atmospheric_pressure
    v[_K], v[_RT], v[_T] = r.polytropic, r.gas_constant * r.temperature, r.temperature
    v[_BV], v[_M], v[_MLOAD] = r.viscous, r.mass, p.load_mass
    v[_C1], v[_C2], v[_C3], v[_C4] = r.conductances
    v[_BCR], v[_RLAM] = r.critical_ratio, r.laminar_ratio
    v[_FC], v[_FS] = p.coulomb_friction, p.static_friction
    v[_VS], v[_VEPS] = p.stribeck_velocity, p.friction_smoothing
    v[_WALL], v[_YW] = float(p.wall_enabled), p.wall_position
    v[_KE], v[_BE] = p.wall_stiffness, p.wall_damping
    v[_MC] = p.coupled_mass
    return v


@kernel
def wall_force(y, v, p):
    """Unilateral soft wall at y_w: F = -(k_e (y - y_w) + b_e y'), never pulling."""
    if p[_WALL] == 0.0 or y <= p[_YW]:
        return 0.0
    f = -(p[_KE] * (y - p[_YW]) + p[_BE] * v)
    return f if f < 0.0 else 0.0


@kernel
def friction_force(v, p):
    """Smooth Stribeck dry friction: (F_c + (F_s - F_c) exp(-(v/v_s)^2)) tanh(v/v_eps)."""
    if p[_FS] == 0.0 and p[_FC] == 0.0:
        return 0.0
    r = v / p[_VS]
    level = p[_FC]
    if r * r < 40.0:            # exp(-40) ~ 4e-18: beyond it the Stribeck term is 0
        level += (p[_FS] - p[_FC]) * math.exp(-r * r)
    z = v / p[_VEPS]
    if z > 20.0:                # tanh(20) = 1 - 8e-18
        return level
    if z < -20.0:
        return -level
    return level * math.tanh(z)


@kernel
def chamber_flows(pp, pn, u, p):
    """Net mass flows (Q_P, Q_N) into the chambers for valve openings u in [0, 1] (kg/s)."""
    qp = 0.0
    qn = 0.0
    if u[0] != 0.0:
        qp += u[0] * mass_flow(p[_PS], pp, p[_C1], p[_BCR], p[_RLAM], p[_T])
    if u[1] != 0.0:
        qp -= u[1] * mass_flow(pp, p[_PE], p[_C2], p[_BCR], p[_RLAM], p[_T])
    if u[2] != 0.0:
        qn += u[2] * mass_flow(p[_PS], pn, p[_C3], p[_BCR], p[_RLAM], p[_T])
    if u[3] != 0.0:
        qn -= u[3] * mass_flow(pn, p[_PE], p[_C4], p[_BCR], p[_RLAM], p[_T])
    return qp, qn


@kernel
def pressure_rates(y, v, pp, pn, u, p):
    """Chamber pressure rates and mass flows (MODEL.md s.2): (P_P', P_N', Q_P, Q_N)."""
    vp = p[_AP] * (p[_L2] + y) + p[_V0P]
    vn = p[_AN] * (p[_L2] - y) + p[_V0N]
    qp, qn = chamber_flows(pp, pn, u, p)
    k = p[_K]
    dpp = (k * p[_RT] * qp - k * pp * p[_AP] * v) / vp
    dpn = (k * p[_RT] * qn + k * pn * p[_AN] * v) / vn
    return dpp, dpn, qp, qn


@kernel
def piston_acceleration(y, v, pp, pn, p, f_ext):
    """Piston acceleration y'' from the force balance of MODEL.md s.2, end stops applied."""
    tau = p[_AP] * pp - p[_AN] * pn - (p[_AP] - p[_AN]) * p[_PATM]
    force = (tau - p[_BV] * v - friction_force(v, p) + f_ext
             + p[_MLOAD] * GRAVITY + wall_force(y, v, p))
    acc = force / (p[_M] + p[_MLOAD] + p[_MC])
    if y >= p[_L2] and v >= 0.0 and acc > 0.0:
        acc = 0.0
    elif y <= -p[_L2] and v <= 0.0 and acc < 0.0:
        acc = 0.0
    return acc


@kernel
def derivatives(y, v, pp, pn, u, p, f_ext):
    """Right-hand side of the plant ODE (MODEL.md s.2): (y', y'', P_P', P_N', Q_P, Q_N)."""
    dpp, dpn, qp, qn = pressure_rates(y, v, pp, pn, u, p)
    return v, piston_acceleration(y, v, pp, pn, p, f_ext), dpp, dpn, qp, qn


@kernel
def as_tuple(p):
    """Return the parameter vector p as a tuple (passed by value into the kernels)."""
    # Written out: numba builds fixed-size tuples only from literal indices (_NPARAM = 29).
    return (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9],
            p[10], p[11], p[12], p[13], p[14], p[15], p[16], p[17], p[18], p[19],
            p[20], p[21], p[22], p[23], p[24], p[25], p[26], p[27], p[28])


@kernel
def integrate(x, u, p, f_ext, duration, n_steps):
    """Advance x in place by ``duration`` with n_steps RK4 steps at constant valves."""
    h = duration / n_steps
    h2 = 0.5 * h
    h6 = h / 6.0
    y, v, pp, pn, mp, mn = x[0], x[1], x[2], x[3], x[4], x[5]
    # Scalars in tuples: handing arrays to the inner kernels costs a reference count
    # update per call (about 16 ns each), more than the arithmetic.
    u = (u[0], u[1], u[2], u[3])
    p = as_tuple(p)
    for _ in range(n_steps):
        a1, b1, c1, d1, e1, f1 = derivatives(y, v, pp, pn, u, p, f_ext)
        a2, b2, c2, d2, e2, f2 = derivatives(y + h2 * a1, v + h2 * b1, pp + h2 * c1,
                                             pn + h2 * d1, u, p, f_ext)
        a3, b3, c3, d3, e3, f3 = derivatives(y + h2 * a2, v + h2 * b2, pp + h2 * c2,
                                             pn + h2 * d2, u, p, f_ext)
        a4, b4, c4, d4, e4, f4 = derivatives(y + h * a3, v + h * b3, pp + h * c3,
                                             pn + h * d3, u, p, f_ext)
        y += h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        v += h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        pp += h6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
        pn += h6 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
        mp += h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
        mn += h6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4)
        if y > p[_L2]:
            y = p[_L2]
            if v > 0.0:
                v = 0.0
        elif y < -p[_L2]:
            y = -p[_L2]
            if v < 0.0:
                v = 0.0
        if pp < 1.0:
            pp = 1.0
        if pn < 1.0:
            pn = 1.0
    x[0], x[1], x[2], x[3], x[4], x[5] = y, v, pp, pn, mp, mn


class PneumaticPlant:
    """
    One simulated cylinder with four delayed on/off valves and its sensors.

    Time is always an argument: ``command(t, valves)`` records what the valve driver
    was told at time t, ``advance(t_end, f_ext)`` integrates up to t_end, and
    ``measure(t)`` reads the sensors (seeded noise, drawn in a fixed order).
    """

    def __init__(self, rig: Optional[RigParams] = None, params: Optional[PlantParams] = None,
                 seed: int = 0):
        compile_kernels()
        self.rig = (rig or RigParams()).validate()
        self.params = (params or PlantParams()).validate()
        p = self.params
        if abs(p.initial_position) > self.rig.stroke / 2:
            raise ValueError(f'plant.initial_position {p.initial_position} m lies outside '
                             f'+-rig.stroke/2 = +-{self.rig.stroke / 2} m')
        self._p = param_vector(self.rig, p)
        self.t = 0.0
        self.x = np.array([p.initial_position, 0.0, *initial_pressures(self.rig, p), 0.0, 0.0])
        self._commanded = [0, 0, 0, 0]
        self._effective = np.zeros(4)
        self._edges: list = []    # pending (t_effective, seq, valve index, opening), sorted
        self._seq = 0             # edge order among equal times: the order they were made
        self._f_ext = 0.0
        self.valve_switches = 0   # effective (delayed) valve transitions so far
        self.open_time = [0.0, 0.0, 0.0, 0.0]   # full-open-equivalent s each valve was open
        self._rng = np.random.default_rng(seed)
        self._noise_block: list = []    # pre-drawn standard normal rows, one per measure()

    @classmethod
    def with_values(cls, seed: int = 0, **values) -> 'PneumaticPlant':
        """Return a plant of the defaults with ``values`` (rig or plant field names) set."""
        rig_names = {name for name, *_ in RigParams.describe()}
        rig = RigParams.from_dict({k: v for k, v in values.items() if k in rig_names})
        plant = PlantParams.from_dict({k: v for k, v in values.items() if k not in rig_names})
        return cls(rig, plant, seed)

    def set_params(self, rig: Optional[RigParams] = None,
                   params: Optional[PlantParams] = None) -> None:
        """
        Take new rig and/or plant parameters while running; the state stays as it is.

        Before the first integration step the state is still the initial one, which
        follows the parameters (initial pressures derived from P_S and P_E).
        """
        if rig is not None:
            self.rig = rig.validate()
        if params is not None:
            self.params = params.validate()
        param_vector(self.rig, self.params, self._p)
        if self.t == 0.0:
            self.x[2:4] = initial_pressures(self.rig, self.params)

    @property
    def effective_valves(self) -> tuple:
        """Valve states U1..U4 as the air sees them (after the delays; 1 while open at all)."""
        return tuple(1 if u > 0.0 else 0 for u in self._effective)

    @property
    def valve_openings(self) -> tuple:
        """Conductance fractions U1..U4 in [0, 1] (fractional during a conductance ramp)."""
        return tuple(float(u) for u in self._effective)

    def command(self, t: float, valves: Sequence[int]) -> None:
        """
        Command valve states U1..U4 (0/1) from time t on (per-edge delays apply).

        Raises ValueError for anything but one of the nine modes of Table I (the
        interlock under every node's own check: supply and exhaust of a chamber are
        never open together, not even in simulation).
        """
        reason = check_valves(valves)
        if reason:
            raise ValueError(reason)
        r = self.rig
        for i in range(4):
            state = 1 if valves[i] else 0
            if state == self._commanded[i]:
                continue
            self._commanded[i] = state
            te = t + (r.opening_delay if state else r.closing_delay)
            # A later command whose effect lands earlier supersedes pending edges.
            self._edges = [e for e in self._edges if not (e[2] == i and e[0] >= te)]
            self._edges.extend(self._ramp(te, i, float(state)))
        self._edges.sort()

    def _ramp(self, te, i, end):
        """
        Return the edges taking valve i's opening to ``end`` from te on.

        Without a conductance ramp one edge at te.  With ramp r (s for 0 -> 1) the
        opening moves linearly from where it stands at te (the last pending edge, else
        the effective opening) over r |end - start| s, as a staircase of steps no
        longer than the integration step, each at the ramp's mean over it (so the
        staircase passes exactly the air of the linear ramp at a given pressure).
        """
        seq = self._seq
        ramp = self.params.conductance_ramp
        if ramp <= 0.0:
            self._seq += 1
            return [(te, seq, i, end)]
        start = next((e[3] for e in reversed(self._edges) if e[2] == i),
                     float(self._effective[i]))
        span = ramp * abs(end - start)
        steps = []
        if span > 0.0:
            n = max(1, math.ceil(span / self.params.integration_step - 1e-9))
            w = span / n
            steps = [(te + j * w, start + (end - start) * (j + 0.5) / n) for j in range(n)]
        steps.append((te + span, end))
        self._seq += len(steps)
        return [(t, seq + j, i, level) for j, (t, level) in enumerate(steps)]

    def advance(self, t_end: float, f_ext: float = 0.0) -> None:
        """Integrate from self.t to t_end with external force f_ext (N, along +y)."""
        self._f_ext = f_ext
        h = self.params.integration_step
        while self.t < t_end:
            if self._edges and self._edges[0][0] < t_end:
                t_next = max(self._edges[0][0], self.t)
            else:
                t_next = t_end
            span = t_next - self.t
            if span > 1e-12:
                integrate(self.x, self._effective, self._p, f_ext, span,
                          max(1, math.ceil(span / h - 1e-9)))
                eff = self._effective
                for i in range(4):
                    if eff[i]:
                        self.open_time[i] += span * eff[i]
            self.t = t_next
            while self._edges and self._edges[0][0] <= self.t:
                _, _, i, state = self._edges.pop(0)
                was = self._effective[i]
                if was != state:
                    self._effective[i] = state
                    if (was > 0.0) != (state > 0.0):
                        self.valve_switches += 1   # closed <-> open, not ramp steps
        self.t = t_end

    def external_force(self) -> float:
        """
        Load-cell force (N, along +y): the applied external force plus the wall's.

        With a coupled mass m_c beyond the load cell (plant.coupled_mass), minus its
        inertial force m_c y'' at the current state.
        """
        f = self._f_ext + wall_force(self.x[0], self.x[1], self._p)
        if self._p[_MC] > 0.0:
            x = self.x
            acc = derivatives(x[0], x[1], x[2], x[3], self._effective, self._p,
                              self._f_ext)[1]
            f -= self._p[_MC] * acc
        return f

    def measure(self, t: Optional[float] = None) -> Measurement:
        """Sensor readings at the current time (LVDT, pressures, load cell) with noise."""
        if not self._noise_block:
            # Draw in blocks (same stream as one row at a time, far fewer calls); scaled
            # here, so a change of a noise parameter acts from the next sample on.
            self._noise_block = self._rng.standard_normal((NOISE_BLOCK, 4)).tolist()[::-1]
        n = self._noise_block.pop()
        p, r = self.params, self.rig
        y, v, pp, pn = self.x[:4].tolist()
        pp += n[1] * p.pressure_noise
        pn += n[2] * p.pressure_noise
        tau = r.area_p * pp - r.area_n * pn - (r.area_p - r.area_n) * r.atmospheric_pressure
        return Measurement(self.t if t is None else t, y + n[0] * p.position_noise, pp, pn,
                           float(self.external_force()) + n[3] * p.force_noise, tau, v)

    def chamber_volumes(self) -> tuple:
        """Return the current chamber volumes (V_P, V_N) in m^3."""
        r = self.rig
        y = self.x[0]
        return (r.area_p * (r.stroke / 2 + y) + r.dead_volume_p,
                r.area_n * (r.stroke / 2 - y) + r.dead_volume_n)


_warm: list = []


def warm_up() -> None:
    """Compile the kernels and run each once (~0.5 s the first time), not on sample 0."""
    if compile_kernels() and not _warm:
        _warm.append(True)
        from . import flow
        flow.valve_flows(3e5, 1e5, 2e5, 2e5, 5e-9, 5e-9, 5e-9, 5e-9, 0.35, 0.999, 296.0)
        plant = PneumaticPlant()
        plant.command(0.0, (1, 0, 0, 1))
        plant.advance(0.004, 0.0)
        # The kernels a sample's measurement calls (the load cell: wall force and, with
        # a coupled mass, the acceleration), each loaded now and not in sample 0.
        plant.measure()
        x = plant.x
        derivatives(x[0], x[1], x[2], x[3], plant._effective, plant._p, 0.0)
