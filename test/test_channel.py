"""
core/teleop/channel.py and core/teleop/link.py: the properties of the master-slave link.

The delay is exact, the order is kept, the loss fraction is right, every run is
reproducible per seed; without delay the link is the single-site coupling.
"""

from hypothesis import given, settings, strategies as st
import numpy as np
from pneumatic_pwm_ctrl.core.params import SamplingParams, TeleopParams
from pneumatic_pwm_ctrl.core.teleop.channel import Channel, channels, samples
from pneumatic_pwm_ctrl.core.teleop.link import TeleopLink
from pneumatic_pwm_ctrl.core.teleop.operator import Coordinator
import pytest


def _stream(ch, n, start=0):
    """Send value k at every sample k of [start, start + n); return what is received."""
    out = []
    for k in range(start, start + n):
        ch.send(k, k)
        out.append(ch.receive(k))
    return out


@given(st.integers(0, 60), st.integers(1, 300), st.integers(0, 10 ** 6))
def test_delay_is_exact(delay, n, start):
    got = _stream(Channel(delay), n, start)
    for i, v in enumerate(got):
        # Before the first arrival the receiver holds the first message (the link at rest).
        assert v == (start + i - delay if i >= delay else start)


@given(st.integers(0, 30), st.integers(0, 30), st.floats(0.0, 0.8), st.integers(0, 2 ** 31 - 1),
       st.integers(1, 400))
def test_order_is_kept_and_nothing_arrives_early(delay, jitter, drop, seed, n):
    ch = Channel(delay, jitter, drop, seed)
    got = _stream(ch, n)
    assert all(b >= a for a, b in zip(got, got[1:])), 'a received value went back in time'
    for k, v in enumerate(got):
        assert v <= max(0, k - delay), f'sample {k}: value {v} arrived before its delay'
    if drop == 0.0:
        for k, v in enumerate(got):
            assert v >= k - delay - jitter or k < delay + jitter, 'a message waited > jitter'


@settings(deadline=None, max_examples=20)
@given(st.floats(0.01, 0.6), st.integers(0, 2 ** 31 - 1))
def test_drop_fraction_is_right(drop, seed):
    n = 20000
    ch = Channel(3, 0, drop, seed)
    got = _stream(ch, n)
    sigma = np.sqrt(drop * (1 - drop) / n)
    assert abs(ch.dropped / n - drop) < 5 * sigma, (ch.dropped / n, drop)
    # A dropped message is never seen: the held value repeats instead.
    seen = set(got)
    assert n - 3 - len(seen) <= ch.dropped + 1


@given(st.integers(0, 20), st.integers(0, 20), st.floats(0.0, 0.5), st.integers(0, 1000))
def test_deterministic_per_seed(delay, jitter, drop, seed):
    a = _stream(Channel(delay, jitter, drop, seed), 300)
    b = _stream(Channel(delay, jitter, drop, seed), 300)
    assert a == b


def test_seeds_differ_and_directions_are_independent():
    a = _stream(Channel(5, 4, 0.3, 1), 500)
    b = _stream(Channel(5, 4, 0.3, 2), 500)
    assert a != b
    m2s, s2m = channels(TeleopParams(delay=0.01, jitter=0.008, drop=0.3, channel_seed=7), 0.002)
    assert (m2s.delay, m2s.jitter) == (5, 4)
    assert _stream(m2s, 500) != _stream(s2m, 500)


def test_bad_channel_is_one_clear_error():
    with pytest.raises(ValueError, match='delay'):
        Channel(-1)
    with pytest.raises(ValueError, match='drop'):
        Channel(1, 0, 1.0)
    with pytest.raises(ValueError, match='integer'):
        Channel(1.5)


def test_samples_rounds_to_the_grid():
    assert samples(0.0, 0.002) == 0
    assert samples(0.1, 0.002) == 50
    assert samples(0.0011, 0.002) == 1
    assert samples(0.0009, 0.002) == 0


@given(st.lists(st.tuples(st.floats(-0.05, 0.05), st.floats(-50, 50)), min_size=2,
                max_size=200))
def test_link_without_delay_is_the_single_site_coupling(inputs):
    """No delay, no loss, no TDPA: the link's outputs are the coordinator's, exactly."""
    sampling = SamplingParams()
    link = TeleopLink(TeleopParams(), sampling)
    ref = Coordinator(sampling.rate, TeleopParams().derivative_cutoff)
    for k, (y_m, f_env) in enumerate(inputs):
        t = k * sampling.period
        r, tau = link.step(t, y_m, f_env)
        assert r == ref.slave_reference(t, y_m)
        assert tau == f_env


@given(st.integers(1, 40), st.lists(st.floats(-0.05, 0.05), min_size=2, max_size=120))
def test_link_delays_both_directions(d, ys):
    sampling = SamplingParams()
    link = TeleopLink(TeleopParams(delay=d * sampling.period), sampling)
    forces = [10.0 * y for y in ys]
    for k, (y, f) in enumerate(zip(ys, forces)):
        r, tau = link.step(k * sampling.period, y, f)
        assert r[0] == ys[max(0, k - d)]
        assert tau == forces[max(0, k - d)]
