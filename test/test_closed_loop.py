"""Closed loops offline: E1 steps and rest for every controller, the pair, the JIT path."""

import json
import os
import subprocess
import sys

import numpy as np
from pneumatic_pwm_ctrl.analysis.sctune import REST_LIMITS
from pneumatic_pwm_ctrl.core.experiments.metrics import rest_metrics
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.laws.registry import PAPER_POSITION_LAWS
from pneumatic_pwm_ctrl.core.loop.experiment import run
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


#: Limits at rest, of the order of the paper's Table VII (E2 steady state, its largest
#: values: RMS 0.8 mm, MBC3; oscillation p-p 5.3 mm, MBC7): mean RMS over the steps <= 2x,
#: any step's RMS <= 3x, any step's p-p <= 1.5x; drift away from the level <= 1 mm.  The
#: SC tuning's stage 2 uses the same limits (analysis/sctune.py REST_LIMITS).
REST_RMS_MEAN_MM = REST_LIMITS['rest_rms_mean_mm']
REST_RMS_STEP_MM = REST_LIMITS['rest_rms_mm']
REST_PTP_MM = REST_LIMITS['rest_ptp_mm']
REST_DRIFT_MM = REST_LIMITS['rest_drift_mm']
LAWS = list(PAPER_POSITION_LAWS)


@pytest.fixture(scope='module')
def e1_runs():
    """E1 with the four controllers the paper compares (seed 0)."""
    sc = load_scenario('E1')
    return {c: run(sc, c, 0) for c in LAWS}


@pytest.fixture(scope='module')
def long_hold_runs():
    """E1's levels held 6 s each (two steps in 12 s, seed 0): the rest over 3 s."""
    sc = load_scenario('E1')
    sc.reference = dict(sc.reference, hold=6.0)
    return {c: run(sc, c, 0) for c in LAWS}


@pytest.mark.parametrize('controller', LAWS)
def test_e1_every_step_reaches_the_level_and_rests_bounded(e1_runs, controller):
    """
    Every 4 cm step reaches the new level, and the error at rest stays bounded.

    Reached: |e| comes inside 10 % of the step (the Tables VII-VIII band).  At rest (the
    last 1 s of each 2 s step, core.experiments.metrics.rest_metrics) the error RMS and p-p stay
    within the limits above (a limit cycle at rest is allowed: the paper's SC3 has one
    at 148 Hz), and it does not drift away from the level.
    """
    r = e1_runs[controller]
    d = r.actuators['actuator'].data
    assert np.all(np.isfinite(d['y_true']))
    rest = rest_metrics(r.t, d['y_true'], d['ref'][:, 0], d['valves'])
    assert rest['steps'] == 6 and rest['reached'] == 6, rest['rows']
    assert rest['rest_rms_mean_mm'] <= REST_RMS_MEAN_MM, rest
    assert rest['rest_rms_mm'] <= REST_RMS_STEP_MM, rest['rows']
    assert rest['rest_ptp_mm'] <= REST_PTP_MM, rest['rows']
    assert rest['rest_drift_mm'] <= REST_DRIFT_MM, rest['rows']


@pytest.mark.parametrize('controller', LAWS)
def test_long_rest_does_not_drift(long_hold_runs, controller):
    """Held 6 s, the error over the last 3 s stays bounded and does not drift away."""
    r = long_hold_runs[controller]
    d = r.actuators['actuator'].data
    rest = rest_metrics(r.t, d['y_true'], d['ref'][:, 0], d['valves'], window=3.0)
    assert rest['steps'] == 2 and rest['reached'] == 2, rest['rows']
    assert rest['rest_rms_mm'] <= REST_RMS_STEP_MM, rest['rows']
    assert rest['rest_ptp_mm'] <= REST_PTP_MM, rest['rows']
    assert rest['rest_drift_mm'] <= 0.5, rest['rows']


def test_e1_rms_errors_are_step_dominated(e1_runs):
    """RMS of 4 cm steps every 2 s lies between 3 and 10 mm for all four laws."""
    for c, r in e1_runs.items():
        assert 3.0 < r.metrics['rms_mm'] < 10.0, (c, r.metrics)


def test_offline_runs_are_deterministic():
    """The same scenario and seed give bit-identical traces; another seed differs."""
    sc = load_scenario('E1')
    sc.duration = 1.0
    a, b, c = run(sc, 'MBC7', 5), run(sc, 'MBC7', 5), run(sc, 'MBC7', 6)
    da, db, dc = (x.actuators['actuator'].data for x in (a, b, c))
    assert np.array_equal(da['y'], db['y']) and np.array_equal(da['duty'], db['duty'])
    assert not np.array_equal(da['y'], dc['y'])


def test_teleoperation_slave_follows_master():
    """
    E7 (20 s): the slave follows the master and the hand feels the wall.

    Stated bounds: slave-master correlation > 0.8 and position RMS error < 5 mm on a
    master motion of about 8 mm RMS; in contact the mean hand force balances the mean
    wall force within 2.5 N.
    """
    r = run(load_scenario('E7'), 'MBC7', 0)
    m, s = r.actuators['master'].data, r.actuators['slave'].data
    assert np.all(np.isfinite(m['y_true'])) and np.all(np.isfinite(s['y_true']))
    assert np.corrcoef(m['y_true'], s['y_true'])[0, 1] > 0.8
    assert r.metrics['position_rms_mm'] < 5.0
    contact = s['y_true'] > 0.0145
    assert contact.mean() > 0.03                  # the operator pushed into the wall
    assert r.metrics['peak_env_force_n'] > 2.0
    assert abs(np.mean(m['force'][contact] + s['force'][contact])) < 2.5


def test_pure_python_path_matches_numba():
    """
    PNEUMATIC_NO_JIT=1 (no numba) reproduces the compiled run bit for bit (issue 23).

    The plant, the estimator, the surface, the MBC step, the duty maps and the profile
    rule are kernels (core/_jit.py): the same functions run compiled and as Python.
    """
    code = """if True:
        import json
        from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
        from pneumatic_pwm_ctrl.core.loop.experiment import run
        out = {}
        for sc, law in (('E1', 'MBC7'), ('E1', 'MBC5'), ('E1', 'SC7'), ('E1', 'MBC9'),
                        ('E7', 'MBC7')):
            s = load_scenario(sc)
            s.duration = 0.3 if sc != 'E7' else 9.0     # the operator needs 9 s
            for a, tr in run(s, law, 0).actuators.items():
                out.update({f'{sc}/{law}/{a}/{k}': v.tobytes().hex()
                            for k, v in tr.data.items()})
        print(json.dumps(out))
    """
    outs = []
    for flag in ('0', '1'):
        env = dict(os.environ, PNEUMATIC_NO_JIT=flag, PYTHONPATH=REPO)
        res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                             env=env, timeout=300, check=True)
        outs.append(json.loads(res.stdout))
    assert len(outs[0]) > 50 and outs[0].keys() == outs[1].keys()
    differ = [k for k in outs[0] if outs[0][k] != outs[1][k]]
    assert not differ, differ
