"""
The rig stack closed through a fake IIO tree: ``position_loop.sh --rig --fake-rig``.

One process hosts rig_clock, sensor_driver, valve_driver, reference, law and
scheduler (core.loop.wiring.rig_position_loop); the package's plant writes the ADC codes of
its measurement into a fake sysfs tree (16-bit ADS8688-like) and reads the valve
lines the valve driver sets; sensor_driver samples the tree on rig_clock's one
sample clock and publishes.  In lockstep:

* the run equals, value for value, the offline runner with the plant measured
  through the same ADC arithmetic (hardware.fake_rig.adc_rounded_plant): positions,
  duty cycles, valve states and references;
* against the plain simulated loop (same scenario and seed) the rounding itself moves
  the RMS error by at most q/2 = 0.94 um (q = 6 mm/V x 0.3125 mV, one LVDT code;
  |rms(a) - rms(b)| <= rms(a - b) <= q/2), but the loop answers the rounded signals:
  y'' by differentiation (the default estimator) turns 0.54 um rms of rounding into
  0.33 m/s^2 of y'' noise, and a switching loop decorrelates from any such
  perturbation, so the metrics differ as much as between two noise seeds.  Over 16
  seeds of 4 s E1 MBC7 (offline, adc_rounded_plant against the plain plant) the RMS
  moved by at most 3.2 % (the plain loop's seed-to-seed spread: 3.2 %) and TNSS by
  at most 24 % (seed-to-seed: 48 %).  Tolerances here: RMS within 5 %, TNSS within
  30 %.

The valve driver arms itself at its first plausible sample (t = 0), so the run is
not shortened.  A realtime run checks that the same stack runs on its wall clock.
"""

from pathlib import Path

from harness import GraphRun
import numpy as np
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.core.experiments.metrics import position_metrics
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run_position
from pneumatic_pwm_ctrl.core.params import RigParams, SensorParams
from pneumatic_pwm_ctrl.hardware.fake_iio import ADC16
from pneumatic_pwm_ctrl.hardware.fake_rig import adc_rounded_plant

REPO = Path(__file__).resolve().parents[1]
DURATION = 4.0   # simulated s: two E1 steps
#: One LVDT code step (m): |position_gain| x one code of the 16-bit ADC.
Q_Y = abs(SensorParams().position_gain) * ADC16['scale_mv'] * 1e-3


def _run(tmp_path, clock, duration, seed=0):
    bag = tmp_path / f'bag_{clock}'
    args = ['--rig', '--fake-rig', '--clock', clock, '--scenario', 'E1', '--controller',
            'MBC7', '--duration', str(duration), '--seed', str(seed), '--bag', str(bag)]
    with GraphRun(REPO, 'position_loop.sh', args) as run:
        rc = run.wait(timeout=400)
    assert rc == 0, f'position_loop.sh exited {rc}\n{run.stdout}\n{run.stderr}'
    data = reader.read_bag(bag)
    assert not data.truncated, data.message
    return data, run


def test_lockstep_fake_rig_matches_the_simulated_loop(tmp_path):
    seed = 2
    data, run = _run(tmp_path, 'lockstep', DURATION, seed)
    n = int(round(DURATION / 0.002))
    t, y = reader.joint_position(data, '/actuator')
    _, duty = reader.duty_cycles(data, '/actuator')
    _, valves = reader.valve_states(data, '/actuator')
    _, r = reader.reference(data, '/actuator')
    assert len(y) == len(duty) == len(valves) == len(r) == n
    np.testing.assert_array_equal(np.asarray(t), np.arange(n) * 2_000_000)   # t_k stamps
    # value for value: the offline runner with the plant measured through the same ADC
    sc = load_scenario('E1')
    sc.duration = DURATION
    rounded = run_position(sc, 'MBC7', seed, factories={
        'plant_sim': adc_rounded_plant(SensorParams(), RigParams())}).actuators['actuator']
    ref = rounded.data
    np.testing.assert_allclose(y, ref['y'], rtol=1e-9, atol=0)
    np.testing.assert_allclose(duty, ref['duty'], rtol=1e-9, atol=0)
    np.testing.assert_array_equal(valves, ref['valves'])
    np.testing.assert_allclose(r, ref['ref'], rtol=1e-9, atol=0)
    # against the plain simulated loop: the tolerances of the module docstring
    sc = load_scenario('E1')
    sc.duration = DURATION
    plain = run_position(sc, 'MBC7', seed)
    p0 = plain.actuators['actuator'].data
    assert abs(y[0] - p0['y'][0]) <= Q_Y / 2 * (1 + 1e-9)          # before the loop acts
    got = position_metrics(np.arange(n) * 0.002, y, r[:, 0], valves, sc.amplitude)
    want = plain.metrics
    assert abs(got['rms_mm'] - want['rms_mm']) <= 0.05 * want['rms_mm'], (
        got['rms_mm'], want['rms_mm'])
    assert abs(got['tnss_hz'] - want['tnss_hz']) <= 0.30 * want['tnss_hz'], (
        got['tnss_hz'], want['tnss_hz'])
    assert 'run metrics' in run.stdout
    params = data.parameters
    assert params['/actuator/valve_driver']['output_clock'] == 'external'
    assert params['/actuator/sensor_driver']['sample_clock'] == 'external'


def test_realtime_fake_rig_runs_on_its_wall_clock(tmp_path):
    data, run = _run(tmp_path, 'realtime', 4.0)
    _, y = reader.joint_position(data, '/actuator')
    _, valves = reader.valve_states(data, '/actuator')
    # The loop closed: sensor samples went out and commands came back (no timing assert).
    assert len(y) > 100 and len(valves) > 100
    assert np.all(np.abs(y) < 0.05)
    assert 'run metrics' in run.stdout
