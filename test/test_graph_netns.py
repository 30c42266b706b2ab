"""
The pair split across two network stacks: a lockstep E7 pair equals the offline runner.

Two Linux network namespaces joined by a veth pair (harness.NetnsPair) stand for
the two hosts: ``teleop_pair.sh --side master`` (plant, force law, scheduler,
operator, coordinator, recorder) runs in one, ``--side slave`` (plant, MBC,
scheduler) in the other, each with ``--peer`` the other's address: DDS discovery by
ROS_STATIC_PEERS (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: only the peer is found)
and FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (the namespaces share /dev/shm, where Fast
DDS's shared memory would bypass the network).  Checked, for a 10 s lockstep E7
pair (7 modes, seed 0):

* the bag (recorded on the master side, both namespaces) equals
  core.loop.experiment.run of the same scenario and seed value for value: positions,
  load cells, duty cycles, valve states of both sides and the hand force;
* the traffic crossed the veth: both ends' byte counters grew by more than the
  samples that must cross (slave/reference and slave/load_cell each sample);
* the same with the link's delay, jitter, loss and TDPA on (teleop.delay 50 ms,
  jitter 10 ms, drop 10 %, passivity tdpa) against the offline run with the same.

Skipped with the reason where the machine cannot make network namespaces (not
root, no ip).  The namespaces and every process in them are removed in all cases.
"""

import dataclasses
from pathlib import Path

from harness import GraphRun, NetnsPair, pick_domain_id
import numpy as np
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run
import pytest

REPO = Path(__file__).resolve().parents[1]
DURATION = 10.0
N = int(round(DURATION / 0.002))
LINK = {'delay': 0.05, 'jitter': 0.01, 'drop': 0.1, 'channel_seed': 3, 'passivity': 'tdpa'}
#: Bytes that must cross per sample at least: slave/reference one way, slave/load_cell
#: back (CDR payloads of about 100 and 80 bytes, without any RTPS or UDP header).
MIN_BYTES_PER_SAMPLE = 150


@pytest.fixture(scope='module')
def net():
    why = NetnsPair.unavailable()
    if why:
        pytest.skip(why)
    try:
        pair = NetnsPair().__enter__()
    except Exception as exc:  # noqa: B902 - any failure to set up means: not here
        pytest.skip(f'cannot make two network namespaces joined by a veth pair: {exc}')
    try:
        yield pair
    finally:
        pair.__exit__()


def _split_run(net, tmp_path, link=None):
    """Run the two sides, master in net.a and slave in net.b; return (bag, counters)."""
    bag = tmp_path / 'bag'
    args = ['--modes', '7', '--duration', str(DURATION), '--bag', str(bag)]
    if link:
        params = tmp_path / 'link.yaml'
        params.write_text('/teleop_coordinator:\n  ros__parameters:\n' + ''.join(
            f'    teleop.{k}: {v}\n' for k, v in link.items()))
        args += ['--params', str(params)]
    domain = pick_domain_id()
    before = {ns: net.counters(ns) for ns in (net.a, net.b)}
    with GraphRun(REPO, 'teleop_pair.sh', args + ['--side', 'slave', '--peer', net.addr_a],
                  domain, prefix=net.exec_prefix(net.b)) as slave, \
            GraphRun(REPO, 'teleop_pair.sh',
                     args + ['--side', 'master', '--peer', net.addr_b],
                     domain, prefix=net.exec_prefix(net.a)) as master:
        rc_m = master.wait(timeout=600)
        rc_s = slave.wait(timeout=120)
    after = {ns: net.counters(ns) for ns in (net.a, net.b)}
    assert rc_m == 0, f'master side exited {rc_m}\n{master.stdout}\n{master.stderr}'
    assert rc_s == 0, f'slave side exited {rc_s}\n{slave.stdout}\n{slave.stderr}'
    assert 'transports UDPv4' in master.stderr and 'transports UDPv4' in slave.stderr
    delta = {ns: {k: after[ns][k] - before[ns][k] for k in after[ns]} for ns in after}
    return reader.read_bag(bag), delta


def _offline(link=None):
    sc = dataclasses.replace(load_scenario('E7'), duration=DURATION)
    if link:
        sc = sc.with_overrides({'teleop': link})
    return run(sc, 'MBC7', 0)


def _assert_equal(bag, offline):
    assert not bag.truncated, bag.message
    for ns in ('master', 'slave'):
        ref = offline.actuators[ns].data
        _, y = reader.joint_position(bag, '/' + ns)
        _, force = reader.load_cell(bag, '/' + ns)
        _, duty = reader.duty_cycles(bag, '/' + ns)
        _, valves = reader.valve_states(bag, '/' + ns)
        assert len(y) == len(duty) == len(valves) == N, (ns, len(y), len(duty), len(valves))
        np.testing.assert_array_equal(y, ref['y'])
        np.testing.assert_array_equal(force, ref['force'])
        np.testing.assert_array_equal(duty, ref['duty'])
        np.testing.assert_array_equal(valves, ref['valves'])
    _, hand = reader.series(bag, '/master/external_force', lambda m: m.wrench.force.x)
    np.testing.assert_array_equal(hand, offline.actuators['master'].data['hand_force'])


def _assert_crossed(net, delta):
    need = N * MIN_BYTES_PER_SAMPLE
    a, b = delta[net.a], delta[net.b]
    assert a['tx_bytes'] > need and b['rx_bytes'] > need, (need, delta)
    assert b['tx_bytes'] > need and a['rx_bytes'] > need, (need, delta)
    # A veth pair: what one end sends the other receives.
    assert abs(a['tx_bytes'] - b['rx_bytes']) <= 0.01 * a['tx_bytes'], delta


@pytest.mark.slow
def test_split_lockstep_pair_equals_offline(net, tmp_path):
    bag, delta = _split_run(net, tmp_path)
    _assert_crossed(net, delta)
    _assert_equal(bag, _offline())


@pytest.mark.slow
def test_split_lockstep_pair_with_delay_and_tdpa_equals_offline(net, tmp_path):
    bag, delta = _split_run(net, tmp_path, LINK)
    _assert_crossed(net, delta)
    _assert_equal(bag, _offline(LINK))
