"""
The master-slave link of the pair: two sites, a channel each way, optional TDPA.

The coordinator (Sec. V-C, MODEL.md s.9) couples the master's position to the
slave's reference and the slave's environment force to the master's force
reference.  With the two actuators in different places the coupling has a site at
each end and a network between them; :class:`TeleopLink` models that on the run's
clock, the same in the offline runner and in the teleop_coordinator node:

* master site, sample k: sends (y_m(k), E_in^M) to the slave; receives the latest
  (F_e, E_in^S) that arrived and makes tau_d(k) = F_e (core.teleop.operator.Coordinator);
* slave site, sample k: sends (F_e(k), E_in^S) to the master; receives the latest
  (y_m, E_in^M) and makes the slave's reference (y_m, y_m', y_m'') with the
  coordinator's filtered derivatives;
* the channels (core/teleop/channel.py): ``teleop.delay``, ``jitter``, ``drop``, ``channel_seed``;
* ``teleop.passivity: tdpa``: the time-domain passivity observer and controller
  (core/teleop/passivity.py) on both ports of the position-force two-port (Artigas et al.
  2011): the master port (impedance type, power -tau_d v_m into the network) damps
  the force reference, the slave port (admittance type, power F_e v_sd) slows the
  slave's reference velocity; each may put out only the other side's input energy
  received.  What the slave PC takes out of the reference velocity accumulates as
  a position drift delta (y_sd = y_m(k - D) + delta); with ``drift_time_constant``
  tau_c > 0 the slave site asks for v_c = -delta / tau_c on top, which its PC lets
  through only within the energy budget (in free motion F_e ~ 0, so it costs nothing
  and the drift returns; after the TDPA position drift compensation of Artigas,
  Ryu & Preusche, IROS 2010, and Coelho et al. 2019, arXiv 1909.01603).

Messages sent at sample k carry the input energy booked up to k - 1, so the sites
never wait for each other within a sample: a site first sends, then receives.
Until the first message arrives each site holds the other's first message (the
channel's rule: the link was at rest before the run).  With no delay, no loss and
no TDPA the link reproduces the single-site coordinator value for value.
"""

from typing import Optional

from .channel import channels, samples
from .operator import Coordinator
from .passivity import PassivityPort
from ..laws.signals import Butterworth2, Differentiator


class TeleopLink:
    """The coupling of the pair across a network (see the module docstring)."""

    def __init__(self, teleop, sampling):
        self.dt = sampling.period
        self.delay = samples(teleop.delay, self.dt)
        self.m2s, self.s2m = channels(teleop, self.dt)
        self.coordinator = Coordinator(sampling.rate, teleop.derivative_cutoff)
        self.tdpa = teleop.passivity == 'tdpa'
        # Observed in every run (the plain scheme's energy is reported), acting with tdpa.
        self.master_port = PassivityPort(self.dt, 'impedance', self.tdpa)
        self.slave_port = PassivityPort(self.dt, 'admittance', self.tdpa)
        self._vm_filter = Butterworth2(teleop.derivative_cutoff, sampling.rate)
        self._vm_diff = Differentiator()
        # A return faster than one sample is one sample.
        self.drift_rate = (1.0 / max(teleop.drift_time_constant, self.dt)
                           if self.tdpa and teleop.drift_time_constant > 0 else 0.0)
        self.drift = 0.0
        self.v_m = 0.0
        self.f_env = 0.0

    def sample_index(self, t: float) -> int:
        """Return the sample index of time t (s) on the run's clock."""
        return samples(t, self.dt)

    # --- master site -----------------------------------------------------------
    def send_master(self, t: float, y_m: float) -> None:
        """Master site at t: observe the master velocity, send (y_m, E_in^M)."""
        self.v_m = self._vm_diff(t, self._vm_filter(y_m))
        self.m2s.send(self.sample_index(t), (y_m, self.master_port.e_in))

    def master_force_reference(self, t: float) -> float:
        """Return the master's force reference tau_d (N) at t (after the master PC)."""
        f_env, budget = self.s2m.receive(self.sample_index(t)) or (0.0, 0.0)
        effort, _ = self.master_port.step(-f_env, self.v_m, budget)
        return -effort

    # --- slave site ------------------------------------------------------------
    def send_slave(self, t: float, f_env: float) -> None:
        """Slave site at t: send (F_e, E_in^S)."""
        self.f_env = f_env
        self.s2m.send(self.sample_index(t), (f_env, self.slave_port.e_in))

    def slave_reference(self, t: float) -> Optional[tuple]:
        """
        Return the slave's (y_d, y_d', y_d'', y_d''') at t (after the slave PC).

        None while the master site has sent nothing (realtime, before its first sample).
        """
        packet = self.m2s.receive(self.sample_index(t))
        if packet is None:
            return None
        y_m, budget = packet
        y, v, a, j = self.coordinator.slave_reference(t, y_m)
        if not self.tdpa:
            self.slave_port.step(self.f_env, v, budget)       # observe only
            return (y, v, a, j)
        _, v_out = self.slave_port.step(self.f_env, v - self.drift * self.drift_rate, budget)
        self.drift += (v_out - v) * self.dt
        return (y + self.drift, v_out, a, j)

    # --- both sites, one sample (offline and lockstep) -------------------------
    def step(self, t: float, y_m: float, f_env: float) -> tuple:
        """Run both sites for sample t; return (slave reference, master tau_d)."""
        self.send_master(t, y_m)
        self.send_slave(t, f_env)
        return self.slave_reference(t), self.master_force_reference(t)

    def energies(self) -> dict:
        """Return the energies of the two ports (J) and the drift (m), for the bench."""
        m, s = self.master_port, self.slave_port
        return {'master_in': m.e_in, 'master_out': m.e_out, 'slave_in': s.e_in,
                'slave_out': s.e_out, 'dissipated': m.dissipated + s.dissipated,
                'network': m.e_in + s.e_in - m.e_out - s.e_out, 'drift': self.drift}
