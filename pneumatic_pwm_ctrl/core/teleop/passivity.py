"""
Time-domain passivity (TDPA): an observer and controller per port of the delayed link.

The link between master and slave (core/teleop/link.py) is a two-port: at the master port
it takes the master's velocity v_m and returns the force reference tau_d, at the
slave port it takes the environment force F_e and returns the slave's reference
velocity v_sd.  Delay, jitter and loss (core/teleop/channel.py) make it generate energy,
which is what destabilises a stiff contact.  The time-domain passivity approach keeps
it passive whatever the channel does:

* passivity observer (PO, Hannaford & Ryu 2002: E_obs(n) = T sum_k f(k) v(k)) of
  the power into the network at each port, split into input and output energy
  (Ryu, Kwon & Hannaford 2004, two-port PO):

      P(k) = e(k) f(k)     E_in(k) = E_in(k-1) + T max(P, 0)
                           E_out(k) = E_out(k-1) + T max(-P, 0)

* the distributed form for a delayed channel (the Time Delay Power Network of Ryu,
  Artigas & Preusche 2010; Artigas et al. 2011 for the position-force
  architecture): each side sends its input energy along with its data, and a port
  may put out no more energy than the other side's input energy it has received,
  E_out(k) <= E_in_remote(k - D).  Observed energy W(k) = E_in_remote(k - D) -
  E_out(k);
* passivity controller (PC): when this sample's output would make W < 0, it
  dissipates exactly the deficit, dP = -W / T, by modifying the port's output:
  the effort at an impedance-type port (the master's force, e' = e + dP / f,
  a variable damper alpha = dP / f^2), the flow at an admittance-type port (the
  slave's velocity, f' = f + dP / e, beta = dP / e^2).

Because W(k-1) >= 0 and the received E_in is non-decreasing, dP never exceeds this
sample's output power: the modified output lies between 0 and the unmodified one
(no force spikes, at most a zeroed force or a stopped reference), and W(k) >= 0 at
every sample (test/test_passivity.py, over random inputs and channels).

References: B. Hannaford, J.-H. Ryu, Time-domain passivity control of haptic
interfaces, IEEE T-RA 18(1), 2002; J.-H. Ryu, D.-S. Kwon, B. Hannaford, Stable
teleoperation with time-domain passivity control, IEEE T-RA 20(2), 2004; J.-H. Ryu,
J. Artigas, C. Preusche, A passive bilateral control scheme for a teleoperator
with time-varying communication delay, Mechatronics 20(7), 2010; J. Artigas,
J.-H. Ryu, C. Preusche, G. Hirzinger, Network representation and passivity of
delayed teleoperation systems, IEEE/RSJ IROS 2011.
"""

PORT_TYPES = ('impedance', 'admittance')


class PassivityPort:
    """
    PO and PC of one port: ``step(effort, flow, budget) -> (effort', flow')``.

    ``kind`` 'impedance': the PC changes the effort (the network outputs a force);
    'admittance': it changes the flow (the network outputs a velocity).  Power into
    the network is effort * flow.  ``budget`` is the other side's input energy
    received (J), non-decreasing.  ``active=False`` observes only (the plain scheme).
    """

    def __init__(self, period, kind, active=True):
        if kind not in PORT_TYPES:
            raise ValueError(f'port kind {kind!r}: use one of {", ".join(PORT_TYPES)}')
        self.dt = float(period)
        self.kind = kind
        self.active = active
        self.e_in = self.e_out = self.dissipated = 0.0
        self.budget = 0.0

    @property
    def observed(self) -> float:
        """Return the observed energy W = budget - E_out (J); >= 0 with the PC on."""
        return self.budget - self.e_out

    def step(self, effort: float, flow: float, budget: float) -> tuple:
        """Return the port's (effort, flow) after the PC, and book this sample's energy."""
        self.budget = budget
        power = effort * flow
        if self.active and power < 0.0:
            w = budget - self.e_out + power * self.dt
            if w < 0.0:
                dp = min(-w / self.dt, -power)
                if self.kind == 'impedance':
                    effort += dp / flow
                else:
                    flow += dp / effort
                self.dissipated += dp * self.dt
                if dp < -power:
                    # The output is exactly what the budget allows: book that, not the
                    # rounded product of the modified effort and flow (W = 0, not -1e-16).
                    self.e_out = max(self.e_out, budget)
                    return effort, flow
                power = 0.0
        if power > 0.0:
            self.e_in += power * self.dt
        else:
            self.e_out -= power * self.dt
        return effort, flow
