"""The master force loop (issue 14): force step per sample, band rule, hand mass, E7."""

from hypothesis import given, settings, strategies as st
import numpy as np
from pneumatic_pwm_ctrl.analysis.forceloop import force_quantum
from pneumatic_pwm_ctrl.analysis.plots import active_modes
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.laws.force import (force_steps, ForceController, pulse_open_time,
                                                surface_step_gain)
from pneumatic_pwm_ctrl.core.laws.mapping import PRESSURISING, VENTING
from pneumatic_pwm_ctrl.core.laws.model import ActuatorModel
from pneumatic_pwm_ctrl.core.loop.experiment import run
from pneumatic_pwm_ctrl.core.params import ForceParams
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
import pytest

IDEAL = {'position_noise': 0.0, 'pressure_noise': 0.0, 'force_noise': 0.0,
         'coulomb_friction': 0.0, 'static_friction': 0.0, 'viscous': 0.0,
         'opening_delay': 0.0, 'closing_delay': 0.0, 'integration_step': 1e-6}


@pytest.mark.parametrize('mode', [2, 3, 4, 5, 6, 7])
def test_force_step_per_sample_matches_a_simulated_pulse(mode):
    """M b_i T_open from the model ((B3), 0.9 ms open) = the plant's one-sample pulse, 5 %."""
    t_open = pulse_open_time(0.002, 1.3e-3, 0.2e-3)
    assert t_open == pytest.approx(0.9e-3)
    model = force_steps(ActuatorModel(), 0.0, 2e5, 2e5, t_open)[mode]
    simulated = abs(force_quantum(mode)[0])
    assert model == pytest.approx(simulated, rel=0.05)


def test_force_steps_are_b_times_mass_times_open_time():
    """dtau_6 = M (b2 + b4) T and dtau_7 = M (b3 + b5) T exactly (closed form of (B3))."""
    m = ActuatorModel()
    act = m.evaluate(0.01, 0.0, 0.0, 2.4e5, 1.7e5)
    st_ = force_steps(m, 0.01, 2.4e5, 1.7e5, 1e-3)
    assert st_[6] == pytest.approx(0.9 * (act.b2 + act.b4) * 1e-3)
    assert st_[7] == pytest.approx(0.9 * (act.b3 + act.b5) * 1e-3)
    assert st_[6] == pytest.approx(st_[2] + st_[4]) and st_[7] == pytest.approx(st_[3] + st_[5])


def test_surface_step_gain_tends_to_the_continuous_step_peak():
    """At a high sample rate the discrete (B1) chain's step peak is that of B(s)(s/w+1)^2."""
    from scipy import signal
    p = ForceParams()
    wc = 2 * np.pi * p.filter_cutoff
    num = np.polymul([1 / p.omega ** 2, 2 * p.xi / p.omega, 1.0], [wc ** 2])
    _, y = signal.step((num, [1.0, np.sqrt(2) * wc, wc ** 2]), T=np.linspace(0, 0.4, 40001))
    assert surface_step_gain(p, 50000.0) == pytest.approx(y.max(), rel=5e-3)
    assert surface_step_gain(p, 500.0) > 1.0     # the lead of the derivative terms


@settings(max_examples=60, deadline=None)
@given(st.floats(1.1e5, 2.9e5), st.floats(1.1e5, 2.9e5), st.floats(-0.045, 0.045),
       st.sampled_from([3, 7]), st.sampled_from([PRESSURISING, VENTING]))
def test_force_step_bands_let_the_smallest_action_land_inside(pp, pn, y, n_modes, profile):
    """
    band_rule force_step: from just outside eps one inner pulse lands inside the M1 band.

    2 eps >= g dtau_inner, beta + eps >= g dtau_full, and the paper's values are floors.
    """
    fc = ForceController(n_modes, ForceParams(band_rule='force_step'))
    eps, beta = fc.bands(y, pp, pn, profile)
    st_ = force_steps(fc.model, y, pp, pn, fc.open_time)
    full = max(st_[6], st_[7])
    inner = full if n_modes == 3 else (max(st_[2], st_[5]) if profile == PRESSURISING
                                       else max(st_[3], st_[4]))
    assert 2 * eps >= fc.gain * inner - 1e-9
    assert beta + eps >= fc.gain * full - 1e-9
    assert eps >= 0.5 and beta >= 1.7 and beta >= eps


def test_fixed_band_rule_keeps_the_papers_values():
    """band_rule fixed: eps 0.5 N, beta 1.7 N whatever the state."""
    fc = ForceController(7, ForceParams(band_rule='fixed'))
    assert fc.bands(0.0, 2e5, 2e5, PRESSURISING) == (0.5, 1.7)


def test_hand_mass_adds_inertia_and_the_load_cell_reads_its_reaction():
    """
    A coupled mass m_c beyond the load cell: a = F / (M + m_c), load cell F M / (M + m_c).

    Sealed chambers at equal pressure, no friction: right after a force step F the
    pneumatic spring has not built up yet.
    """
    f, m, mc, t = 10.0, 0.9, 0.55, 1e-4
    pl = PneumaticPlant.with_values(**IDEAL, coupled_mass=mc)
    pl.advance(t, f)
    assert pl.x[0] == pytest.approx(0.5 * f / (m + mc) * t * t, rel=1e-3)
    assert pl.measure(t).force == pytest.approx(f * m / (m + mc), rel=1e-3)
    bare = PneumaticPlant.with_values(**IDEAL)
    bare.advance(t, f)
    assert bare.measure(t).force == f


def test_the_master_of_e7_carries_the_hand_mass_and_the_slave_does_not():
    """E7: the hand grips the master handle (plant.coupled_mass), not the slave's."""
    sc = load_scenario('E7')
    assert sc.groups('/master')['plant'].coupled_mass > 0.0
    assert sc.groups('/slave')['plant'].coupled_mass == 0.0


@pytest.fixture(scope='module')
def e7_runs():
    """E7 seed 0, 3 and 7 modes, the default law and the paper's bands."""
    out = {}
    for rule in ('force_step', 'fixed'):
        sc = load_scenario('E7').with_overrides({'force': {'band_rule': rule}})
        for c in ('MBC3', 'MBC7'):
            out[rule, c] = run(sc, c, 0)
    return out


@pytest.mark.parametrize('controller', ['MBC3', 'MBC7'])
def test_master_does_not_dither_in_free_motion(e7_runs, controller):
    """
    With bands sized by the force step the free master rests in M1 between pulses.

    The paper's bands keep the relay in M6/M7 or a half mode on most free-motion samples
    (a limit cycle: measured 89-95 %); the default rule on under 5 % of them, and its
    master switches at least 10x less.
    """
    def active(r):
        m, s = r.actuators['master'].data, r.actuators['slave'].data
        free = s['y_true'] <= 0.0145
        return float((active_modes(m['valves'])[free] != 1).mean())

    new, paper = e7_runs['force_step', controller], e7_runs['fixed', controller]
    assert active(paper) > 0.5
    assert active(new) < 0.05
    assert new.metrics['master_switches'] * 10 < paper.metrics['master_switches']
    assert (new.metrics['master_vibration_free_rms_mm']
            < paper.metrics['master_vibration_free_rms_mm'])
