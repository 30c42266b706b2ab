"""Closed forms of the rest, vibration and teleoperation metrics, and the Fig. 15 figure."""

import numpy as np
from pneumatic_pwm_ctrl.analysis.plots import switch_rate, teleop_run_figure
from pneumatic_pwm_ctrl.core.experiments.metrics import highpass_rms, rest_metrics, teleop_metrics
import pytest

DT = 0.002
T = np.arange(0, 20.0, DT)


@pytest.mark.parametrize('freq,gain', [(10.0, 1.0), (20.0, 1.0), (50.0, 1.0)])
def test_vibration_of_a_sine_above_the_cutoff_is_its_rms(freq, gain):
    """A sine of amplitude A above 5 Hz: highpass_rms = A / sqrt(2) (|H|^2 >= 0.996)."""
    a = 1.3e-3
    assert highpass_rms(a * np.sin(2 * np.pi * freq * T), DT) == pytest.approx(
        gain * a / np.sqrt(2), rel=0.005)


@pytest.mark.parametrize('freq', [0.75, 1.0, 2.0])
def test_vibration_of_a_slow_sine_is_nearly_zero(freq):
    """The operator's motion (0.75-2 Hz, 10 mm) leaves under 1 % of its RMS above 5 Hz."""
    a = 0.014
    assert highpass_rms(a * np.sin(2 * np.pi * freq * T), DT) < 0.01 * a / np.sqrt(2)


def test_vibration_separates_a_fast_ripple_from_slow_motion():
    """10 mm at 0.75 Hz plus 0.2 mm at 22 Hz: the metric returns the ripple's RMS."""
    x = 0.01 * np.sin(2 * np.pi * 0.75 * T) + 2e-4 * np.sin(2 * np.pi * 22 * T)
    assert highpass_rms(x, DT) == pytest.approx(2e-4 / np.sqrt(2), rel=0.02)


def test_rest_metrics_of_a_known_rest():
    """
    Steps with a sine of amplitude A at rest: RMS A/sqrt(2), p-p 2A, no drift.

    The run starts on its first level, so that segment is no step: 3 steps of 4.
    """
    t = np.arange(0, 8.0, DT)
    ref = np.where((t // 2) % 2 == 0, 0.02, -0.02)
    a = 5e-4
    y = ref + a * np.sin(2 * np.pi * 40 * t)
    out = rest_metrics(t, y, ref, window=1.0)
    assert out['steps'] == 3 and out['reached'] == 3
    assert out['rest_rms_mm'] == pytest.approx(1e3 * a / np.sqrt(2), rel=1e-3)
    assert out['rest_ptp_mm'] == pytest.approx(2e3 * a, rel=1e-2)
    assert abs(out['rest_drift_mm']) < 1e-6


def test_rest_metrics_drift_and_not_reached():
    """An error growing 1 mm/s drifts 0.5 mm over a 1 s window; steps never reached count."""
    t = np.arange(0, 4.0, DT)
    ref = np.where(t < 2.0, 0.02, -0.02)
    y = ref + 1e-3 * (t % 2.0)
    out = rest_metrics(t, y, ref, window=1.0)
    assert out['rest_drift_mm'] == pytest.approx(0.5, rel=1e-2)
    short = rest_metrics(t, np.where(t < 2.0, 0.01, 0.0), ref)
    assert short['steps'] == 2 and short['reached'] == 0


def _pair(n=5000):
    t = np.arange(n) * DT
    ym = 0.016 * np.sin(2 * np.pi * 0.5 * t)
    ys = ym - 1e-3
    wall = 0.0145
    f_env = np.where(ys > wall, -2000.0 * (ys - wall), 0.0)
    f_h = -f_env + 0.5                     # 0.5 N transparency error everywhere
    vm = np.zeros((n, 4), dtype=np.uint8)
    vm[1::2, 0] = 1                        # valve 1 of the master toggles every sample
    vs = np.zeros((n, 4), dtype=np.uint8)
    vs[n // 2:, 2] = 1                     # slave valve 3 opens once
    return t, {'y': ym, 'force': f_h, 'valves': vm}, \
        {'y': ys, 'force': f_env, 'valves': vs}, wall


def test_teleop_metrics_closed_forms():
    """Known pair: 1 mm offset, 0.5 N force error, contact share, switch counts."""
    t, m, s, wall = _pair()
    out = teleop_metrics(t, m, s, wall)
    contact = s['y'] > wall
    assert out['position_rms_mm'] == pytest.approx(1.0)
    assert out['position_rms_free_mm'] == pytest.approx(1.0)
    assert out['position_rms_contact_mm'] == pytest.approx(1.0)
    assert out['contact_force_rms_n'] == pytest.approx(0.5)
    assert out['free_force_rms_n'] == pytest.approx(0.5)
    assert out['peak_env_force_n'] == pytest.approx(-s['force'].min())
    assert out['contact_fraction'] == pytest.approx(contact.mean())
    assert out['master_switches'] == len(t) - 1 and out['slave_switches'] == 1
    assert out['total_switches'] == len(t)
    assert out['tnss_hz'] == pytest.approx(len(t) / (len(t) * DT))
    assert out['master_vibration_rms_mm'] < 0.02     # a 0.5 Hz motion: nothing above 5 Hz
    assert 'rms_percent' not in out


def test_the_measured_position_makes_the_metrics_and_the_truth_makes_true_keys():
    """One name, one meaning: ``y`` (what a bag holds) always; the truth as ``true_*``."""
    from pneumatic_pwm_ctrl.core.experiments.metrics import (TELEOP_POSITION_KEYS,
                                                             teleop_truth_metrics)
    t, m, s, wall = _pair()
    noisy = {k: dict(v, y_true=v['y'], y=v['y'] + 2e-3) for k, v in (('m', m), ('s', s))}
    out = teleop_metrics(t, noisy['m'], noisy['s'], wall)
    assert out == teleop_metrics(t, dict(m, y=m['y'] + 2e-3), dict(s, y=s['y'] + 2e-3), wall)
    truth = teleop_truth_metrics(t, noisy['m'], noisy['s'], wall)
    assert sorted(truth) == sorted(f'true_{k}' for k in TELEOP_POSITION_KEYS)
    plain = teleop_metrics(t, m, s, wall)
    assert all(truth[f'true_{k}'] == plain[k] for k in TELEOP_POSITION_KEYS)
    # the +2 mm on both sides moves the contact share, so the contact RMS differ
    assert out['contact_fraction'] != truth['true_contact_fraction']


def test_switch_rate_of_a_valve_toggling_every_sample():
    """One valve toggling every 2 ms: 500 switches per second away from the ends."""
    _, m, _, _ = _pair()
    rate = switch_rate(np.arange(5000) * DT, m['valves'], 0.5)
    assert rate[1000:4000] == pytest.approx(500.0, rel=1e-9)


def test_teleop_run_figure_writes_a_png(tmp_path):
    """The Fig. 15 figure of arrays is a PNG at the returned path."""
    t, m, s, wall = _pair()
    path = teleop_run_figure([{'label': 'synthetic', 't': t, 'master': m, 'slave': s,
                               'wall_position': wall}], str(tmp_path / 'f15.png'))
    with open(path, 'rb') as fh:
        assert fh.read(8) == b'\x89PNG\r\n\x1a\n'
