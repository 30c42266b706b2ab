"""
Force-position teleoperation pieces (paper Sec. V-C, MODEL.md s.9).

* :class:`OperatorIntent` - the hand's intended master position: three back-and-forth
  cycles of about 10 mm RMS in free space, then a push of about 2 s past the slave's
  wall, the block repeated three times over the run (Sec. V-C).
* :class:`HandImpedance` - the operator's hand: F_h = k_h (x_i - y_m) + b_h (x_i' - y_m'),
  the force on the master piston along +y; the hand's mass m_h grips the handle and
  moves with the master beyond its load cell (the master's ``plant.coupled_mass``).
* :class:`Coordinator` - slave reference = master position (with filtered derivatives);
  master force reference tau_d = the force the environment exerts on the slave, so that
  at quasi-static equilibrium (tau_m + F_h = 0) the hand feels F_h = -F_env: the
  paper's e_f = -tau_h - tau_e with its sign convention.
"""

import math

from ..laws.signals import Butterworth2, Differentiator
from ..params import OperatorParams


class OperatorIntent:
    """Intended master position x_i(t) (m) and its velocity, period = duration/repeats."""

    def __init__(self, params: OperatorParams, duration):
        self.p = params.validate()
        self.block = duration / self.p.repeats
        self.free = self.block - self.p.push_duration - 0.5
        if self.free <= 0:
            raise ValueError(
                f'a {duration:g} s run is too short for operator.repeats = {self.p.repeats} '
                f'blocks of operator.push_duration = {self.p.push_duration:g} s + 0.5 s rest '
                f'+ free motion: use >= {self.p.repeats * (self.p.push_duration + 1.0):g} s')

    def sample(self, t: float) -> tuple:
        """Return (x_i, x_i') at time t."""
        p = self.p
        tb = t % self.block
        if tb < self.free:
            # Three full cycles that start and end at zero velocity-continuous zero.
            w = 2 * math.pi * 3 / self.free
            win = math.sin(math.pi * tb / self.free) ** 2
            dwin = math.pi / self.free * math.sin(2 * math.pi * tb / self.free)
            x = p.amplitude * math.sin(w * tb)
            return x * win, p.amplitude * w * math.cos(w * tb) * win + x * dwin
        tp = tb - self.free
        if tp < p.push_duration:
            # Raised-cosine push from 0 to push_depth and back.
            ph = 2 * math.pi * tp / p.push_duration
            return (0.5 * p.push_depth * (1 - math.cos(ph)),
                    0.5 * p.push_depth * math.sin(ph) * 2 * math.pi / p.push_duration)
        return 0.0, 0.0


class HandImpedance:
    """The operator's hand as a spring-damper toward the intent (force along +y, N)."""

    def __init__(self, params: OperatorParams, intent: OperatorIntent):
        self.p = params.validate()
        self.intent = intent

    def set_params(self, params: OperatorParams):
        """Take new hand and intent parameters (the intent's timing stays)."""
        self.p = params.validate()
        self.intent.p = self.p

    def force(self, t: float, y_m: float, v_m: float) -> float:
        """Hand force on the master at time t for master position y_m and velocity v_m."""
        xi, vi = self.intent.sample(t)
        return self.p.stiffness * (xi - y_m) + self.p.damping * (vi - v_m)


class Coordinator:
    """Master position -> slave reference; slave contact force -> master tau_d."""

    def __init__(self, sample_rate=500.0, derivative_cutoff=20.0):
        self._f = Butterworth2(derivative_cutoff, sample_rate)
        self._d1 = Differentiator()
        self._d2 = Differentiator()

    def slave_reference(self, t: float, y_m: float) -> tuple:
        """(y_d, y_d', y_d'', y_d''') for the slave from the measured master position."""
        v = self._d1(t, self._f(y_m))
        a = self._d2(t, v)
        return (y_m, v, a, 0.0)

    @staticmethod
    def master_force_reference(f_env_slave: float) -> float:
        """tau_d for the master: the force the environment exerts on the slave (N)."""
        return f_env_slave
