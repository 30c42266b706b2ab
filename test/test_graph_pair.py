"""
The teleoperation pair as a ROS graph, lockstep, 3 modes (10 s) and 7 modes (20 s).

scripts/teleop_pair.sh runs both plants, the force and position controllers, two
schedulers, the coordinator, the simulated operator and the recorder (7 modes in the
default composition, 3 modes all in one process, the recorder included).  Checked:

* the bag equals core.loop.experiment.run_teleop (seed 0: master seed 0, slave seed 1)
  sample for sample (positions, duty cycles, valve states, hand force);
* the slave tracks the master: RMS(y_s - y_m) < 2 mm (measured 0.9 / 0.6 mm for 3 / 7
  modes);
* 7 modes (the main job): the slave reaches the wall and in contact the hand force
  follows the environment force: both low-passed at 2 Hz, RMS(F_hand + F_env) < 2 N
  and correlation(F_hand, -F_env) > 0.8;
* 3 modes: the slave stays off the wall (with the bands sized by the force step, the
  3-mode master's dead band of about 3.6 N is more than the literature hand pulls
  with: docs/teleop_master.md, docs/e7_wall_reach.md);
* the switch counts of the graph equal the offline runner's for 3 and for 7 modes
  (whether 7 modes switch less is the paper's comparison C16: the reproduction judges
  it, docs/reproduction.md).
"""

from pathlib import Path

from harness import GraphRun
import numpy as np
from pneumatic_pwm_ctrl.bag import reader
from pneumatic_pwm_ctrl.core.experiments.metrics import rms, total_switches
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop.experiment import run_teleop
import pytest
from scipy.signal import butter, filtfilt

REPO = Path(__file__).resolve().parents[1]
#: Simulated s per mode count: 7 modes (the main job) the whole 20 s of E7 for the force
#: claims in contact (a 10 s pattern reaches the wall too briefly: correlation 0.24 vs
#: 0.85 offline), 3 modes half of it (its master does not reach the wall anyway).
DURATION = {3: 10.0, 7: 20.0}
#: 7 modes in the scripts' default (the main job), 3 modes with loop and recorder in
#: one process (the fastest composition must equal the offline runner too).
COMPOSITION = {3: 'all', 7: 'actuator'}
WALL = 0.0145


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    out = {}
    for modes in (3, 7):
        bag = tmp_path_factory.mktemp(f'pair{modes}') / 'bag'
        args = ['--modes', str(modes), '--duration', str(DURATION[modes]), '--bag', str(bag),
                '--composition', COMPOSITION[modes]]
        with GraphRun(REPO, 'teleop_pair.sh', args) as run:
            rc = run.wait(timeout=600)
        assert rc == 0, f'teleop_pair.sh exited {rc}\n{run.stdout}\n{run.stderr}'
        scenario = load_scenario('E7')
        scenario.duration = DURATION[modes]
        offline = run_teleop(scenario, f'MBC{modes}', 0)
        out[modes] = (reader.read_bag(bag), offline, run)
    return out


def _signals(bag, ns):
    _, y = reader.joint_position(bag, ns)
    _, duty = reader.duty_cycles(bag, ns)
    _, valves = reader.valve_states(bag, ns)
    _, force = reader.load_cell(bag, ns)
    return y, duty, valves, force


@pytest.mark.slow
@pytest.mark.parametrize('modes', [3, 7])
def test_pair_equals_offline(runs, modes):
    bag, offline, _ = runs[modes]
    assert not bag.truncated, bag.message
    for ns in ('master', 'slave'):
        ref = offline.actuators[ns].data
        y, duty, valves, force = _signals(bag, '/' + ns)
        assert len(y) == len(duty) == len(valves) == int(round(DURATION[modes] / 0.002))
        np.testing.assert_allclose(y, ref['y'], rtol=1e-9, atol=0)
        np.testing.assert_allclose(force, ref['force'], rtol=1e-9, atol=0)
        np.testing.assert_allclose(duty, ref['duty'], rtol=1e-9, atol=0)
        np.testing.assert_array_equal(valves, ref['valves'])
    _, hand = reader.series(bag, '/master/external_force', lambda m: m.wrench.force.x)
    np.testing.assert_allclose(hand, offline.actuators['master'].data['hand_force'],
                               rtol=1e-9, atol=0)


@pytest.mark.slow
@pytest.mark.parametrize('modes', [3, 7])
def test_the_slave_tracks_the_master(runs, modes):
    bag, _, _ = runs[modes]
    ym, _, _, _ = _signals(bag, '/master')
    ys, _, _, _ = _signals(bag, '/slave')
    assert rms(ys - ym) < 2e-3, f'slave-master RMS {rms(ys - ym) * 1e3:.2f} mm'


@pytest.mark.slow
def test_the_seven_mode_slave_reaches_the_wall_and_the_hand_feels_it(runs):
    bag, _, _ = runs[7]
    _, _, _, f_hand = _signals(bag, '/master')
    ys, _, _, f_env = _signals(bag, '/slave')
    contact = ys > WALL
    assert contact.mean() > 0.02, 'the slave never reached the wall'
    b, a = butter(2, 2.0, fs=500.0)
    fh, fe = filtfilt(b, a, f_hand), filtfilt(b, a, f_env)
    err = rms((fh + fe)[contact])
    corr = np.corrcoef(fh[contact], -fe[contact])[0, 1]
    assert err < 2.0, f'hand vs environment force RMS {err:.2f} N in contact'
    assert corr > 0.8, f'hand vs environment force correlation {corr:.2f}'


@pytest.mark.slow
def test_the_three_mode_slave_stays_off_the_wall_as_documented(runs):
    """docs/e7_wall_reach.md: the 3-mode master stalls short of it under the default push."""
    bag, _, _ = runs[3]
    ys, _, _, f_env = _signals(bag, '/slave')
    assert (ys > WALL).mean() == 0.0 and np.max(np.abs(f_env)) < 1.0


@pytest.mark.slow
def test_the_graph_switch_counts_equal_the_offline_runners(runs):
    graph = {m: sum(total_switches(_signals(runs[m][0], ns)[2]) for ns in ('/master', '/slave'))
             for m in (3, 7)}
    offline = {m: runs[m][1].metrics['total_switches'] for m in (3, 7)}
    assert graph == offline
