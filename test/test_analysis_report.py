"""
Tests of pneumatic_bag_report: agreement with the offline runner, bad and cut bags.

One meaning per metric name (issue 13): the runner's JSON, the bag report and the
graph scripts' run summary (analysis.summary) compute the position metrics from the
MEASURED position with the same code (core.experiments.metrics), so on the bag of an offline run
they agree on every key they share, to the rounding of the nanosecond stamps.  The
runner's ``true_*`` keys (simulator's true position) have no bag counterpart.

The safe-state keys (time, % of the run, trips, first trip, control_result) agree
too, on a run with soft-limit trips (exit 3, one WARNING line).

Teleoperation keys still score the runner's true positions against the bag's measured
ones (another change rewrites them): their RMS agrees within the LVDT noise, sqrt(2)
x 1.2 sigma_y by Minkowski's inequality, sigma_y = plant.position_noise = 20 um.
"""

import contextlib
import io
import json
from pathlib import Path
import shutil

import numpy as np
from pneumatic_pwm_ctrl.analysis import report, summary
from pneumatic_pwm_ctrl.cli import experiment
from pneumatic_pwm_ctrl.core.experiments.metrics import (amplitude_from_reference, POSITION_KEYS,
                                                         RUN_KEYS, TELEOP_KEYS)
import pytest

SIGMA_Y_MM = 0.02
SIGMA_TOL = 1.2 * SIGMA_Y_MM


def _run(capsys, argv):
    """Run a main() and return (rc, stdout, stderr)."""
    rc = argv[0](argv[1:])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _sine_scenario(root):
    """Write a scenario file with a CSV sine reference (relative path) and return it."""
    t = np.arange(0.0, 3.01, 0.01)
    rows = '\n'.join(f'{a!r},{0.012 * float(np.sin(3 * np.pi * a))!r}' for a in t.tolist())
    (root / 'sine.csv').write_text('t,y\n' + rows + '\n')
    path = root / 'sine_file.yaml'
    path.write_text('/**:\n  ros__parameters:\n    scenario:\n      name: sine_file\n'
                    '      reference: {kind: file, path: sine.csv}\n      amplitude: 0.012\n')
    return str(path)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Return {name: (bag path, runner JSON)} of a few offline runs written as bags."""
    root = tmp_path_factory.mktemp('bags')
    runs = {'e1_mbc7': ('E1', 'MBC7', 6.0), 'e1_sc3': ('E1', 'SC3', 4.0),
            'e7_mbc7': ('E7', 'MBC7', 9.0), 'sine_mbc3': (_sine_scenario(root), 'MBC3', 3.0),
            'e2_sc7': ('E2', 'SC7', 3.0)}
    out = {}
    for name, (scen, ctrl, dur) in runs.items():
        path = root / name
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = experiment.main(['--scenario', scen, '--controller', ctrl, '--duration',
                                  str(dur), '--json', '--quiet', '--bag', str(path)])
        assert rc == 0
        out[name] = (path, json.loads(buf.getvalue()))
    return out


def _assert_same(a, b, where):
    """Every key of both dicts: equal (floats to 1e-12 relative)."""
    shared = sorted(set(a) & set(b))
    for k in shared:
        if isinstance(a[k], float) and isinstance(b[k], float):
            assert a[k] == pytest.approx(b[k], rel=1e-12, abs=1e-12), (where, k)
        else:
            assert a[k] == b[k], (where, k, a[k], b[k])
    return shared


@pytest.mark.parametrize('name', ['e1_mbc7', 'e1_sc3', 'sine_mbc3', 'e2_sc7'])
def test_json_and_bag_report_agree_on_every_shared_key(bags, capsys, name):
    """Same run: runner --json, report --json and the run summary; one value per name."""
    path, runner = bags[name]
    rc, out, _ = _run(capsys, [report.main, str(path), '--json'])
    assert rc == 0
    rep = json.loads(out)
    shared = _assert_same(runner, rep, 'report')
    for key in POSITION_KEYS + RUN_KEYS + ('real_time_factor', 'scenario', 'controller',
                                           'seed', 'bag'):
        assert key in shared, key
    assert not any(k.startswith('true_') for k in rep)
    assert rep['rms_mm'] is not None and rep['rms_percent'] is not None
    summ = summary.summarize(str(path))
    shared = _assert_same(runner, summ, 'summary')
    assert {'rms_mm', 'rms_percent', 'tnss_hz', 'total_switches', 'overshoot_mm',
            'max_overshoot_mm', 'simulated_s'} <= set(shared)


def test_true_position_keys_differ_from_the_measured_ones(bags):
    """The runner's true_* keys are the noise-free twins: close, but not the same number."""
    _, runner = bags['e1_mbc7']
    assert runner['true_rms_mm'] != runner['rms_mm']
    assert abs(runner['true_rms_mm'] - runner['rms_mm']) <= SIGMA_TOL
    assert runner['true_overshoot_mm'] != runner['overshoot_mm']


def test_json_agrees_with_runner_teleop(bags, capsys):
    """Teleoperation bag: the pair's keys agree with the runner."""
    path, runner = bags['e7_mbc7']
    rc, out, _ = _run(capsys, [report.main, str(path), '--json'])
    assert rc == 0
    rep = json.loads(out)
    for key in TELEOP_KEYS + RUN_KEYS:
        assert key in rep, key
    # two independent LVDTs: rms of the noise difference ~ sqrt(2) sigma_y
    assert abs(rep['position_rms_mm'] - runner['position_rms_mm']) <= np.sqrt(2) * SIGMA_TOL
    for key in ('master_switches', 'slave_switches', 'total_switches'):
        assert rep[key] == runner[key]
    for key in ('peak_env_force_n', 'tnss_hz'):
        assert rep[key] == pytest.approx(runner[key], rel=1e-9)
    # contact is decided on the measured position in a bag, on the true one offline
    assert rep['contact_force_rms_n'] == pytest.approx(runner['contact_force_rms_n'], rel=0.02)
    assert abs(rep['contact_fraction'] - runner['contact_fraction']) <= 0.01
    assert rep['kind'] == 'teleop'


def test_truncated_bag_is_reported_as_cut_short(bags, tmp_path, capsys):
    """A bag cut in the middle is read as far as it goes, and the report says so."""
    src, _ = bags['e1_sc3']
    cut = tmp_path / 'cut'
    shutil.copytree(src, cut)
    mcap = next(cut.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])
    rc, out, err = _run(capsys, [report.main, str(cut)])
    assert rc == 0
    assert 'cut short' in out and 'cut short' in err
    rc, out, _ = _run(capsys, [report.main, str(cut), '--json'])
    rep = json.loads(out)
    assert rep['truncated'] and rep['truncation']
    assert 0 < rep['samples'] < 2000
    assert rep['rms_mm'] is not None and rep['total_switches'] is not None


@pytest.mark.parametrize('kind', ['missing', 'file', 'empty_dir'])
def test_not_a_bag_gives_one_line_and_exit_2(tmp_path, capsys, kind):
    """A path that is not a bag: one line on stderr, exit status 2."""
    path = tmp_path / 'x'
    if kind == 'file':
        path.write_text('hello\n')
    elif kind == 'empty_dir':
        path.mkdir()
    rc, out, err = _run(capsys, [report.main, str(path)])
    assert rc == 2
    assert out == ''
    assert len(err.strip().splitlines()) == 1 and 'error' in err


def test_several_bags_side_by_side(bags, capsys):
    """Two bags: one table with a column each; --json gives a list."""
    a, _ = bags['e1_sc3']
    b, _ = bags['e1_mbc7']
    rc, out, _ = _run(capsys, [report.main, str(a), str(b)])
    assert rc == 0
    head = out.splitlines()[0]
    assert 'e1_sc3' in head and 'e1_mbc7' in head
    assert any(line.startswith('TNSS (Hz)') for line in out.splitlines())
    rc, out, _ = _run(capsys, [report.main, str(a), str(b), '--json'])
    reps = json.loads(out)
    assert [r['controller'] for r in reps] == ['SC3', 'MBC7']


def test_csv_and_plot_written(bags, tmp_path, capsys):
    """--csv writes one file per actuator, --plot PNGs (position and teleop split)."""
    a, _ = bags['e1_sc3']
    t, _ = bags['e7_mbc7']
    csv_dir = tmp_path / 'csv'
    png = tmp_path / 'fig.png'
    rc, _, err = _run(capsys, [report.main, str(a), str(t), '--csv', str(csv_dir),
                               '--plot', str(png)])
    assert rc == 0
    names = sorted(p.name for p in csv_dir.iterdir())
    assert names == ['e1_sc3_actuator.csv', 'e7_mbc7_master.csv', 'e7_mbc7_slave.csv']
    header = (csv_dir / 'e1_sc3_actuator.csv').read_text().splitlines()[0].split(',')
    for col in ('t_s', 'y_m', 'y_d_m', 'error_m', 'U1', 'mode', 'd7', 'ctrl_s'):
        assert col in header
    for p in (tmp_path / 'fig-position.png', tmp_path / 'fig-teleop.png'):
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    single = tmp_path / 'one.png'
    rc, _, _ = _run(capsys, [report.main, str(a), '--plot', str(single)])
    assert rc == 0 and single.stat().st_size > 10000


def test_amplitude_from_reference():
    """Steps give the median jump, a smooth reference half its range."""
    steps = np.repeat([0.0, 0.04, 0.0, 0.04], 100)
    assert amplitude_from_reference(steps) == pytest.approx(0.04)
    t = np.linspace(0, 10, 5001)
    assert amplitude_from_reference(0.02 * np.sin(2 * np.pi * t)) == pytest.approx(0.02, rel=1e-3)
    saw = (t % 4.0) / 4.0 * 0.07 - 0.035
    assert amplitude_from_reference(saw) == pytest.approx(0.07, rel=0.01)
    mixed = np.concatenate([np.zeros(100), np.full(100, 0.02), np.linspace(0.02, -0.01, 60),
                            np.full(100, 0.02)])
    assert amplitude_from_reference(mixed) == pytest.approx(0.025)   # jumps 0.02, 0.03


def test_bare_mcap_file_is_readable(bags, capsys):
    """The .mcap file alone can be given instead of the directory."""
    path, runner = bags['e1_sc3']
    mcap = next(Path(path).glob('*.mcap'))
    rc, out, _ = _run(capsys, [report.main, str(mcap), '--json'])
    assert rc == 0
    assert json.loads(out)['total_switches'] == runner['total_switches']


def test_safe_state_is_reported_alike_by_runner_report_and_summary(tmp_path, capsys):
    """A run with soft-limit trips: exit 3 and a WARNING; the bag tells the same story."""
    cyl = Path(__file__).resolve().parents[1] / 'config' / 'cylinder_25x200.yaml'
    scen = tmp_path / 'trips.yaml'
    scen.write_text('/**:\n  ros__parameters:\n    scenario:\n      name: trips\n'
                    f'      params: [{cyl}]\n      duration: 2.0\n      amplitude: 0.05\n'
                    '      reference: {kind: steps, levels: [0.098], hold: 100.0}\n'
                    '    plant: {initial_position: 0.05}\n')
    bag = tmp_path / 'trips_bag'
    rc, out, err = _run(capsys, [experiment.main, '--scenario', str(scen), '--controller',
                                 'MBC7', '--json', '--quiet', '--bag', str(bag)])
    assert rc == experiment.EXIT_SAFE_STATE == 3
    runner = json.loads(out)
    assert runner['control_result'] is False and runner['safe_state_trips'] >= 2
    assert runner['safe_state_percent'] > 1.0 and runner['first_trip_s'] > 0.0
    warn = [x for x in err.splitlines() if 'WARNING actuator: safe state' in x]
    assert len(warn) == 1 and 'soft_limit' in warn[0] and 'not a control result' in warn[0]
    rc, out, _ = _run(capsys, [report.main, str(bag), '--json'])
    assert rc == 0
    rep = json.loads(out)
    shared = _assert_same(runner, rep, 'report')
    assert {'safe_state_s', 'safe_state_percent', 'safe_state_trips', 'first_trip_s',
            'control_result'} <= set(shared)
    shared = _assert_same(runner, summary.summarize(str(bag)), 'summary')
    assert {'safe_state_s', 'safe_state_trips', 'control_result'} <= set(shared)
    rc, out, _ = _run(capsys, [report.main, str(bag)])
    assert 'safe-state trips' in out and 'not a control result' in out
