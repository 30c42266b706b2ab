"""
valve_driver: the logic below the GPIO calls everywhere, the real GPIO path where possible.

ValveLogic (line mapping, active-low polarity, interlock, watchdog) runs with a fake
line setter and a fake clock.  The executable must refuse to start with one line
and exit status 1 where gpiod or /dev/gpiochip* is missing; the kernel's gpio-sim
test runs only on a machine that has it.
"""

import glob
import os
import subprocess
import sys

from pneumatic_pwm_ctrl.nodes.valve_driver import gpio_unavailable, ValveLogic
import pytest


class Recorder:
    def __init__(self):
        self.calls = []

    def __call__(self, levels):
        self.calls.append(dict(levels))


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _logic(active_low=False, timeout=0.05):
    out, clock = Recorder(), FakeClock()
    return ValveLogic([17, 27, 22, 23], active_low, timeout, out, clock), out, clock


def test_starts_closed_and_maps_lines():
    logic, out, _ = _logic()
    assert out.calls == [{17: 0, 27: 0, 22: 0, 23: 0}]
    assert logic.command([1, 0, 0, 1]) == ''
    assert out.calls[-1] == {17: 1, 27: 0, 22: 0, 23: 1}
    assert logic.counters['switches'] == 2


def test_active_low_inverts_levels():
    logic, out, _ = _logic(active_low=True)
    assert out.calls[0] == {17: 1, 27: 1, 22: 1, 23: 1}   # closed = high
    logic.command([0, 1, 1, 0])
    assert out.calls[-1] == {17: 1, 27: 0, 22: 0, 23: 1}


@pytest.mark.parametrize('bad', [[1, 1, 0, 0], [0, 0, 1, 1], [1, 1, 1, 1], [0, 0, 0],
                                 [0, 0, 0, 0, 0], [2, 0, 0, 0]])
def test_refuses_forbidden_and_malformed(bad):
    logic, out, _ = _logic()
    logic.command([0, 1, 1, 0])
    n = len(out.calls)
    assert logic.command(bad) != ''
    assert len(out.calls) == n and logic.state == (0, 1, 1, 0)
    assert logic.counters['rejected'] == 1


def test_watchdog_closes_every_valve():
    logic, out, clock = _logic(timeout=0.05)
    assert not logic.check_watchdog()          # no command yet: nothing to time out
    logic.command([1, 0, 0, 1])
    clock.t += 0.04
    assert not logic.check_watchdog()
    clock.t += 0.02
    assert logic.check_watchdog()
    assert logic.state == (0, 0, 0, 0) and out.calls[-1] == {17: 0, 27: 0, 22: 0, 23: 0}
    assert not logic.check_watchdog()          # trips once
    assert logic.counters['watchdog_trips'] == 1
    logic.command([0, 1, 1, 0])                # commands resume the valves
    assert logic.state == (0, 1, 1, 0)


def test_bad_line_configuration():
    with pytest.raises(ValueError):
        ValveLogic([1, 2, 3], False, 0.05, Recorder())
    with pytest.raises(ValueError):
        ValveLogic([1, 1, 2, 3], False, 0.05, Recorder())


@pytest.mark.skipif(not gpio_unavailable(), reason='this machine has usable GPIO')
def test_refuses_to_start_without_gpio():
    proc = subprocess.run([sys.executable, '-m', 'pneumatic_pwm_ctrl.nodes.valve_driver'],
                          capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('valve_driver: '), proc.stderr
    assert 'gpio' in lines[0].lower()


def _gpio_sim_reason():
    if not os.path.isdir('/sys/kernel/config/gpio-sim'):
        return 'no gpio-sim (configfs /sys/kernel/config/gpio-sim) on this machine'
    if os.geteuid() != 0:
        return 'gpio-sim needs root'
    try:
        import gpiod  # noqa: F401
    except ImportError:
        return 'gpiod Python bindings not installed'
    return ''


@pytest.mark.skipif(bool(_gpio_sim_reason()), reason=_gpio_sim_reason() or 'n/a')
def test_gpio_sim_lines_follow_commands(tmp_path):
    """Drive a gpio-sim chip and read the line values back through sysfs."""
    from pneumatic_pwm_ctrl.nodes.valve_driver import GpiodLines
    base = f'/sys/kernel/config/gpio-sim/pneumatic{os.getpid()}'
    os.makedirs(f'{base}/bank0')
    try:
        with open(f'{base}/bank0/num_lines', 'w') as fh:
            fh.write('4')
        with open(f'{base}/live', 'w') as fh:
            fh.write('1')
        with open(f'{base}/bank0/chip_name') as fh:
            chip = '/dev/' + fh.read().strip()
        dev = glob.glob(f'/sys/devices/platform/{open(f"{base}/dev_name").read().strip()}'
                        f'/{os.path.basename(chip)}/sim_gpio*')
        gpio = GpiodLines(chip, [0, 1, 2, 3], 'pneumatic-test')
        logic = ValveLogic([0, 1, 2, 3], True, 0.05, gpio.set_levels)
        logic.command([1, 0, 0, 1])

        def value(i):
            path = [d for d in dev if d.endswith(f'sim_gpio{i}')][0]
            with open(f'{path}/value') as fh:
                return int(fh.read())
        assert [value(i) for i in range(4)] == [0, 1, 1, 0]   # active-low
        gpio.release()
    finally:
        with open(f'{base}/live', 'w') as fh:
            fh.write('0')
        os.rmdir(f'{base}/bank0')
        os.rmdir(base)


# --- arming (core.safety.arming.Arming inside ValveLogic), with the fake line setter ----------

def _armed_logic(auto_arm=False):
    from pneumatic_pwm_ctrl.core.params import ArmingParams, RigParams
    from pneumatic_pwm_ctrl.core.safety.arming import Arming
    out, clock = Recorder(), FakeClock()
    arming = Arming(RigParams(), ArmingParams(), auto_arm)
    return ValveLogic([17, 27, 22, 23], False, 0.05, out, clock, arming), arming, out


def _sample(y=0.0, p=2e5):
    from pneumatic_pwm_ctrl.core.plant.measurement import Measurement
    return Measurement(0.0, y, p, p, 0.0, 0.0, 0.0)


CLOSED_LEVELS = {17: 0, 27: 0, 22: 0, 23: 0}


def test_unarmed_driver_keeps_every_line_closed():
    logic, arming, out = _armed_logic()
    assert logic.command([1, 0, 0, 1]) == ''          # valid, counted, not passed
    assert out.calls == [CLOSED_LEVELS, CLOSED_LEVELS] and logic.state == (0, 0, 0, 0)
    assert arming.counters['held_commands'] == 1
    assert 'no supply' in arming.arm(_sample(p=1.1e5))  # chambers vented: refused
    assert arming.arm(_sample(y=0.06)) != ''          # outside the stroke: refused
    assert logic.command([1, 0, 0, 1]) == '' and out.calls[-1] == CLOSED_LEVELS
    assert arming.arm(_sample()) == ''
    logic.command([1, 0, 0, 1])
    assert out.calls[-1] == {17: 1, 27: 0, 22: 0, 23: 1}


def test_estop_closes_the_lines_until_cleared_and_rearmed():
    logic, arming, out = _armed_logic()
    arming.arm(_sample())
    logic.command([0, 1, 1, 0])
    arming.emergency_stop('test')
    logic.close_all()
    assert out.calls[-1] == CLOSED_LEVELS
    for valves in ([1, 0, 0, 1], [0, 1, 1, 0], [1, 0, 0, 0]):
        assert logic.command(valves) == ''
        assert out.calls[-1] == CLOSED_LEVELS
    assert arming.arm(_sample()) != ''                # latched
    assert arming.clear() == ''
    logic.command([1, 0, 0, 1])
    assert out.calls[-1] == CLOSED_LEVELS             # cleared into inactive
    assert arming.arm(_sample()) == ''
    logic.command([1, 0, 0, 1])
    assert out.calls[-1] == {17: 1, 27: 0, 22: 0, 23: 1}


def test_held_command_goes_out_only_at_release():
    logic, arming, out = _armed_logic(auto_arm=True)
    assert arming.observe(_sample())
    n = len(out.calls)
    assert logic.hold([1, 0, 0, 1]) == '' and len(out.calls) == n
    logic.release()
    assert out.calls[-1] == {17: 1, 27: 0, 22: 0, 23: 1}
    assert logic.hold([1, 1, 0, 0]) != ''             # forbidden: the held one stays
    logic.release()
    assert out.calls[-1] == {17: 1, 27: 0, 22: 0, 23: 1}
