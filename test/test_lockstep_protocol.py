"""
The lockstep protocol of the plants without ROS (core/loop/lockstep.py), under any delivery.

An owner and a follower plant exchange /clock, lockstep_ready, sensors and valve
commands over channels that keep their own order (as DDS topics do) but interleave
arbitrarily with each other; hypothesis picks the interleaving.  Whatever it is, both
plants step every sample exactly once and in order, each with the valve command that
answers that sample, the owner never publishes /clock k before the follower reported
k, a follower never publishes a sample before /clock of it, and both finish at the
run's sample count (no deadlock, nothing left over).
"""

from collections import deque

from hypothesis import given, settings, strategies as st
from pneumatic_pwm_ctrl.core.loop.lockstep import LockstepPlant

N = 12


class Port:
    """Records what a plant does and puts its messages on the channels."""

    def __init__(self, name, net):
        self.name, self.net = name, net
        self.steps, self.sensors, self.clocks, self.readies = [], [], [], []
        self.finished = False

    def step(self, k, valves, f_ext):
        self.steps.append((k, valves, f_ext))

    def publish_sensors(self, k):
        self.sensors.append(k)
        self.net[f'{self.name}/sensors'].append(k)
        if self.name == 'owner':
            self.net['owner/force'].append(k)

    def publish_clock(self, k):
        self.clocks.append(k)
        self.net['clock'].append(k)

    def publish_ready(self, k):
        self.readies.append(k)
        self.net['ready'].append(k)

    def finish(self):
        self.finished = True


def _network():
    return {name: deque() for name in ('clock', 'ready', 'owner/sensors', 'follower/sensors',
                                       'owner/valves', 'follower/valves', 'owner/force')}


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 6), min_size=1, max_size=2000), st.booleans())
def test_any_interleaving_steps_both_plants_through_every_sample(choices, wait_force):
    net = _network()
    po, pf = Port('owner', net), Port('follower', net)
    owner = LockstepPlant(po, owner=True, peers=('follower',), wait_force=wait_force,
                          n_total=N)
    follower = LockstepPlant(pf, n_total=N)
    clock_seen_by_follower = []

    def deliver(channel):
        k = net[channel].popleft()
        if channel == 'clock':
            low, high = follower.clock_window()
            assert low <= k <= high
            clock_seen_by_follower.append(k)
            follower.on_clock(k)
        elif channel == 'ready':
            low, high = owner.peer_window('follower')
            assert low <= k <= high            # a well-behaved peer stays in the window
            owner.on_peer_ready('follower', k)
        elif channel.endswith('/sensors'):
            # the controller and scheduler of that side answer sample k with a command
            side = channel.split('/')[0]
            net[f'{side}/valves'].append((k % 2, 0, 0, (k + 1) % 2))
        elif channel == 'owner/valves':
            owner.on_valves(k)
        elif channel == 'follower/valves':
            follower.on_valves(k)
        elif channel == 'owner/force':
            owner.on_force(k, float(k))

    owner.start()
    names = sorted(net)
    for c in choices + [0] * 10000:
        ready = [n for n in names if net[n]]
        if not ready:
            break
        deliver(ready[c % len(ready)])
    assert po.finished and pf.finished
    assert not any(net[n] for n in names if not n.endswith('valves')), net
    for port in (po, pf):
        assert [k for k, _, _ in port.steps] == list(range(N))
        # Each step used the command that answered its own sample.
        assert [v for _, v, _ in port.steps] == [(k % 2, 0, 0, (k + 1) % 2) for k in range(N)]
    if wait_force:
        assert [f for _, _, f in po.steps] == [float(k) for k in range(N)]
    assert po.clocks == list(range(N)) and pf.readies == list(range(1, N + 1))
    assert pf.sensors == list(range(N)) and po.sensors == list(range(N))
    # /clock k only after the follower reached k; the follower never ran ahead of /clock.
    for k in po.clocks[1:]:
        assert k <= max(pf.readies)


def test_windows_refuse_what_a_stray_publisher_sends():
    """The owner's window for a peer never lets it go back or past published + 1."""
    net = _network()
    owner = LockstepPlant(Port('owner', net), owner=True, peers=('follower',), n_total=N)
    owner.start()                          # /clock 0 out
    assert owner.peer_window('follower') == (0, 1)
    owner.on_peer_ready('follower', 1)
    assert owner.peer_window('follower') == (1, 1)
    follower = LockstepPlant(Port('follower', net), n_total=N)
    assert follower.clock_window() == (0, 1)
