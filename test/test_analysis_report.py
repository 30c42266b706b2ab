"""
Tests of pneumatic_bag_report: agreement with the offline runner, bad and cut bags.

The offline runner scores the TRUE position; a bag stores the MEASURED one (LVDT noise
sigma_y = plant.position_noise = 20 um).  Minkowski's inequality bounds the difference
of the two RMS errors by rms(noise) ~ sigma_y, so the RMS agrees to SIGMA_TOL = 1.2
sigma_y (a sample RMS of 3000-6000 noise draws is within 3 % of sigma_y); in practice
the difference is sigma_y^2 / (2 RMS), ~1e-4 mm.  Switch counts, TNSS and the durations
come from the same valve and time series and agree exactly; an overshoot is a maximum
and moves by a few sigma_y (tolerance 5 sigma_y).
"""

import json
from pathlib import Path
import shutil

import numpy as np
from pneumatic_pwm_ctrl.analysis import report
from pneumatic_pwm_ctrl.analysis.runview import amplitude_from_reference
from pneumatic_pwm_ctrl.cli import experiment
import pytest

SIGMA_Y_MM = 0.02
SIGMA_TOL = 1.2 * SIGMA_Y_MM
OVERSHOOT_TOL = 5 * SIGMA_Y_MM


def _run(capsys, argv):
    """Run a main() and return (rc, stdout, stderr)."""
    rc = argv[0](argv[1:])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Return {name: (bag path, runner JSON)} of a few offline runs written as bags."""
    root = tmp_path_factory.mktemp('bags')
    runs = {'e1_mbc7': ('E1', 'MBC7', 6.0), 'e1_sc3': ('E1', 'SC3', 4.0),
            'e7_mbc7': ('E7', 'MBC7', 9.0)}
    out = {}
    for name, (scen, ctrl, dur) in runs.items():
        path = root / name
        import contextlib
        import io
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = experiment.main(['--scenario', scen, '--controller', ctrl, '--duration',
                                  str(dur), '--json', '--quiet', '--bag', str(path)])
        assert rc == 0
        out[name] = (path, json.loads(buf.getvalue()))
    return out


def test_json_agrees_with_runner_position(bags, capsys):
    """Same run: runner --json vs report --json, within the stated noise tolerance."""
    path, runner = bags['e1_mbc7']
    rc, out, _ = _run(capsys, [report.main, str(path), '--json'])
    assert rc == 0
    rep = json.loads(out)
    for key in experiment.JSON_KEYS:
        assert key in rep
    assert abs(rep['rms_mm'] - runner['rms_mm']) <= SIGMA_TOL
    assert abs(rep['rms_percent'] - runner['rms_percent']) <= 100 * SIGMA_TOL / 40.0
    assert rep['total_switches'] == runner['total_switches']
    assert rep['tnss_hz'] == pytest.approx(runner['tnss_hz'], rel=1e-9)
    assert rep['simulated_s'] == pytest.approx(runner['simulated_s'], rel=1e-9)
    assert abs(rep['overshoot_mm'] - runner['overshoot_mm']) <= OVERSHOOT_TOL
    assert rep['wall_s'] is None
    assert rep['scenario'] == 'E1' and rep['controller'] == 'MBC7'
    assert rep['amplitude_mm'] == pytest.approx(40.0) and not rep['truncated']
    assert rep['steady_tnss_hz'] is not None and rep['transient_tnss_hz'] is not None


def test_json_agrees_with_runner_teleop(bags, capsys):
    """Teleoperation bag: the pair's keys agree with the runner."""
    path, runner = bags['e7_mbc7']
    rc, out, _ = _run(capsys, [report.main, str(path), '--json'])
    assert rc == 0
    rep = json.loads(out)
    for key in experiment.JSON_KEYS + experiment.TELEOP_KEYS:
        assert key in rep, key
    # two independent LVDTs: rms of the noise difference ~ sqrt(2) sigma_y
    assert abs(rep['position_rms_mm'] - runner['position_rms_mm']) <= np.sqrt(2) * SIGMA_TOL
    for key in ('master_switches', 'slave_switches', 'total_switches'):
        assert rep[key] == runner[key]
    for key in ('force_rms_n', 'peak_env_force_n', 'tnss_hz'):
        assert rep[key] == pytest.approx(runner[key], rel=1e-9)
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


def test_bare_mcap_file_is_readable(bags, capsys):
    """The .mcap file alone can be given instead of the directory."""
    path, runner = bags['e1_sc3']
    mcap = next(Path(path).glob('*.mcap'))
    rc, out, _ = _run(capsys, [report.main, str(mcap), '--json'])
    assert rc == 0
    assert json.loads(out)['total_switches'] == runner['total_switches']
