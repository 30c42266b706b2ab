"""The progress line: quiet off a terminal, and what the graph monitor makes of /diagnostics."""

import io

from pneumatic_pwm_ctrl.launcher.monitor import RunView
from pneumatic_pwm_ctrl.progress import Progress


class Tty(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


def test_off_a_terminal_or_quiet_nothing_is_written():
    for stream, quiet in ((io.StringIO(), False), (Tty(), True)):
        with Progress('job', total=10, quiet=quiet, stream=stream) as bar:
            for i in range(10):
                bar.update(i + 1, text=f'step {i}', force=True)
        assert stream.getvalue() == ''


def test_on_a_terminal_the_label_the_text_and_the_end_are_shown():
    stream = Tty()
    with Progress('identify', total=4, stream=stream) as bar:
        bar.update(2, text='flow fit', force=True)
        bar.update(4, text='done now', force=True)
    out = stream.getvalue()
    assert 'identify' in out and 'done now' in out


def _status(sim, samples=0, skipped=0, missed=0, p99=0, trips=0):
    return {'sim_time': f'{sim:.3f}', 'samples': str(samples), 'skipped_ticks': str(skipped),
            'missed_samples': str(missed), 'latency_p99_us': str(p99),
            'watchdog_trips': str(trips)}


def test_the_monitor_line_sums_the_plants_and_follows_the_slowest():
    view = RunView(20.0, realtime=True)
    assert view.line().startswith('starting')
    view.take('/master/plant_sim', _status(1.0, 500, 2, 3, 400), 10.0)
    view.take('/slave/plant_sim', _status(0.9, 450, 0, 5, 900, trips=1), 10.0)
    view.take('/slave/position_controller', {'watchdog_trips': '2', 'samples': '450'}, 10.0)
    view.take('/master/plant_sim', _status(3.0, 1500, 2, 3, 400), 11.0)
    view.take('/slave/plant_sim', _status(2.9, 1450, 0, 5, 900, trips=1), 11.0)
    assert view.sim_time() == 2.9
    assert abs(view.rtf() - 2.0) < 1e-9        # 0.9 -> 2.9 s simulated in 1 s
    line = view.line()
    # (2 + 0 skipped + 3 + 5 missed) of (1500 + 1450 samples + 2 skipped) periods
    assert f'unserved {100 * 10 / 2952:5.2f} %' in line
    assert 'p99   900 us' in line and 'trips 3' in line and 't    2.90 / 20 s' in line
