"""
core/teleop/passivity.py: with the controller on, the observed energy never goes below zero.

Over random efforts, flows and channels (delay, jitter, loss) the two ports of the
delayed link, each budgeted by the other side's input energy received through the
channel, keep W = E_in_remote - E_out >= 0 at every sample, so the link's net
energy stays >= 0 (passive); the PC never makes an output larger than it was (no
force spikes); with the controller off the same observer sees the delayed link
generate energy.  Also through core.teleop.link.TeleopLink with ``passivity: tdpa``.
"""

from hypothesis import given, settings, strategies as st
from pneumatic_pwm_ctrl.core.params import SamplingParams, TeleopParams
from pneumatic_pwm_ctrl.core.teleop.channel import Channel
from pneumatic_pwm_ctrl.core.teleop.link import TeleopLink
from pneumatic_pwm_ctrl.core.teleop.passivity import PassivityPort
import pytest

T = 0.002
EPS = 1e-12

values = st.floats(-100.0, 100.0, allow_nan=False)
channel = st.tuples(st.integers(0, 30), st.integers(0, 10), st.floats(0.0, 0.5),
                    st.integers(0, 2 ** 31 - 1))


def _two_port(samples, ch_ms, ch_sm, active=True):
    """Run both ports over samples [(e_m, f_m, e_s, f_s)]; yield (k, master, slave, outs)."""
    m2s, s2m = Channel(*ch_ms), Channel(*ch_sm)
    pm = PassivityPort(T, 'impedance', active)
    ps = PassivityPort(T, 'admittance', active)
    for k, (e_m, f_m, e_s, f_s) in enumerate(samples):
        m2s.send(k, pm.e_in)
        s2m.send(k, ps.e_in)
        out_m = pm.step(e_m, f_m, s2m.receive(k))
        out_s = ps.step(e_s, f_s, m2s.receive(k))
        yield k, pm, ps, (e_m, f_m, e_s, f_s), out_m, out_s


@settings(max_examples=300)
@given(st.lists(st.tuples(values, values, values, values), min_size=1, max_size=300),
       channel, channel)
def test_observed_energy_never_below_zero(samples, ch_ms, ch_sm):
    for k, pm, ps, _, _, _ in _two_port(samples, ch_ms, ch_sm):
        scale = EPS * (1.0 + pm.e_in + pm.e_out + ps.e_in + ps.e_out)
        assert pm.observed >= -scale, (k, pm.observed)
        assert ps.observed >= -scale, (k, ps.observed)
        assert pm.e_in + ps.e_in - pm.e_out - ps.e_out >= -scale, 'the link generated energy'


@given(st.lists(st.tuples(values, values, values, values), min_size=1, max_size=200),
       channel, channel)
def test_controller_never_enlarges_an_output(samples, ch_ms, ch_sm):
    for _, _, _, (e_m, f_m, e_s, f_s), (e_m2, f_m2), (e_s2, f_s2) in \
            _two_port(samples, ch_ms, ch_sm):
        assert f_m2 == f_m and e_s2 == e_s, 'the PC changed the wrong variable'
        # The modified force (flow) lies between 0 and the unmodified one.
        assert min(0.0, e_m) - 1e-9 <= e_m2 <= max(0.0, e_m) + 1e-9
        assert min(0.0, f_s) - 1e-9 <= f_s2 <= max(0.0, f_s) + 1e-9


def test_without_the_controller_the_delayed_link_generates_energy():
    """Same observer, PC off: a delayed sinusoidal exchange goes below zero."""
    import math
    d = 25
    hist = []
    worst = 0.0
    m2s, s2m = Channel(d), Channel(d)
    pm = PassivityPort(T, 'impedance', active=False)
    ps = PassivityPort(T, 'admittance', active=False)
    for k in range(2000):
        v = 0.05 * math.sin(2 * math.pi * 2.0 * k * T)      # master velocity
        hist.append(v)
        v_sd = hist[max(0, k - d)]                          # delayed to the slave
        f_e = -2000.0 * v_sd * 0.05                          # a stiff, damped contact
        m2s.send(k, pm.e_in)
        s2m.send(k, (f_e, ps.e_in))
        f_back, budget_m = s2m.receive(k)
        pm.step(-f_back, v, budget_m)
        ps.step(f_e, v_sd, m2s.receive(k))
        worst = min(worst, pm.e_in + ps.e_in - pm.e_out - ps.e_out)
    assert worst < -1e-3, f'the delayed link stayed passive ({worst} J): the test cannot fail'


@settings(deadline=None, max_examples=60)
@given(st.lists(st.tuples(st.floats(-0.04, 0.04), st.floats(-40.0, 5.0)), min_size=2,
                max_size=400),
       st.floats(0.0, 0.2), st.floats(0.0, 0.02), st.floats(0.0, 0.5), st.integers(0, 1000),
       st.floats(0.0, 2.0))
def test_link_with_tdpa_stays_passive(inputs, delay, jitter, drop, seed, tau_c):
    sampling = SamplingParams()
    link = TeleopLink(TeleopParams(delay=delay, jitter=jitter, drop=drop, channel_seed=seed,
                                   passivity='tdpa', drift_time_constant=tau_c), sampling)
    for k, (y_m, f_env) in enumerate(inputs):
        link.step(k * sampling.period, y_m, f_env)
        e = link.energies()
        scale = EPS * (1.0 + e['master_in'] + e['master_out'] + e['slave_in'] + e['slave_out'])
        assert link.master_port.observed >= -scale
        assert link.slave_port.observed >= -scale
        assert e['network'] >= -scale


def test_bad_port_kind_is_one_clear_error():
    with pytest.raises(ValueError, match='impedance'):
        PassivityPort(T, 'series')
