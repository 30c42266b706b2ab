"""
What a soft-limit trip does on the 200 mm cylinder of issue 13 (core.safety.guard, MODEL.md s.11).

config/cylinder_25x200.yaml (25 mm bore, 200 mm stroke, 2 kg, 6 bar gauge supply):
the soft window is +-96 mm.  ``return`` (the simulated stack's ``auto``): from
anywhere between the soft limit and the end stop, at rest with any chamber pressures,
the bounded return drive brings the piston back inside the window and the law
resumes (a hypothesis property, every position law), never opening more than one
valve for more than ``safety.return_duty`` of the time; the issue's reference 2 mm
inside the soft limit, which left MBC3/MBC7 latched for 4807-5866 of 6000 samples
(RMS 111-135 mm), now returns after every trip.  ``hold`` (hardware): duty M1 from
the trip on, wherever the piston goes, until ``clear_fault`` releases it; then the
law brings the piston back.
"""

import math
from pathlib import Path

from hypothesis import assume, given, settings, strategies as st
import numpy as np
from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
from pneumatic_pwm_ctrl.core.loop import assembly
from pneumatic_pwm_ctrl.core.loop.experiment import run_position
from pneumatic_pwm_ctrl.core.safety.arming import supply_threshold
from pneumatic_pwm_ctrl.core.safety.guard import FAULT_CODES, SAFE_DUTY
import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / 'config' / 'steps_25x200.yaml'
#: Longest time in the safe state of any generated start (s).  Measured worst 1.31 s
#: (SC3 from +98 mm, pinned at the stop by P 6.3 bar against N 2.3 bar): the drive
#: first has to vent the large chamber at 40 % duty.
RETURN_WITHIN = 2.0


def _scenario(level, duration, **plant):
    sc = load_scenario(str(SCENARIO)).with_overrides({'plant': plant} if plant else {})
    sc.reference = {'kind': 'steps', 'levels': [level], 'hold': 100.0}
    sc.duration = duration
    return sc


def _segments(on):
    """Return [(start, end)] index ranges where ``on`` is True."""
    idx = np.flatnonzero(on)
    if not len(idx):
        return []
    parts = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    return [(int(p[0]), int(p[-1]) + 1) for p in parts]


def _check_bounded_drive(d, seg, d_max, one_mode):
    """Only M1 and one half mode M2..M5 during a safe-state segment, at most d_max."""
    duty = d['duty'][seg[0]:seg[1]]
    assert np.all(duty[:, 5:] == 0.0), 'a full or 9-mode drive in the safe state'
    drive = 1.0 - duty[:, 0]
    if one_mode:          # one mode per sample: the share of drive samples is bounded
        assert drive.mean() <= d_max + 1.0 / len(drive) + 1e-12
    else:
        assert drive.max() <= d_max + 1e-12
    assert np.all(np.count_nonzero(duty[:, 1:5], axis=1) <= 1)


@settings(max_examples=25, deadline=None)
@given(side=st.sampled_from([-1.0, 1.0]), depth=st.floats(0.0001, 0.0039),
       p_p=st.floats(1.2e5, 6.8e5), p_n=st.floats(1.2e5, 6.8e5),
       level=st.floats(-0.05, 0.05), law=st.sampled_from(['MBC3', 'MBC7', 'SC3', 'SC7']),
       seed=st.integers(0, 1000))
def test_return_drive_brings_the_piston_back_and_the_law_resumes(
        side, depth, p_p, p_n, level, law, seed):
    """From between the soft limit and the end stop: back inside, then the law holds it."""
    y0 = side * (0.1 - depth)
    sc = _scenario(level, RETURN_WITHIN + 0.5, initial_position=y0, initial_pressure_p=p_p,
                   initial_pressure_n=p_n)
    safety = sc.build('safety')
    # below the supply threshold the valves never arm: test_no_supply_in_the_chambers_never_arms
    assume(max(p_p, p_n) >= supply_threshold(sc.build('rig'), sc.build('arming')))
    d = run_position(sc, law, seed).actuators['actuator'].data
    fault = d['fault']
    assert fault[0] == FAULT_CODES['soft_limit']
    segs = _segments(fault != 0)
    assert len(segs) == 1, f'tripped again after the return: {segs}'
    start, end = segs[0]
    assert end * 0.002 <= RETURN_WITHIN, f'still returning after {end * 0.002} s'
    _check_bounded_drive(d, segs[0], safety.return_duty, law.startswith('SC'))
    half = 0.1 - safety.soft_limit_margin - safety.soft_limit_hysteresis
    assert abs(d['y'][end]) <= half, 'the law took over outside the clear line'
    assert np.all(fault[end:] == 0)
    assert abs(d['y_true'][-1] - level) < 0.005, 'the law did not resume tracking'


@pytest.mark.parametrize('law', ['MBC3', 'MBC7'])
def test_issue_reference_near_the_soft_limit_returns_after_every_trip(law):
    """Levels 2 mm inside the soft limit: each trip returns; far less time held than M1."""
    sc = load_scenario(str(SCENARIO))
    sc.reference = {'kind': 'steps', 'levels': [0.094, -0.094], 'hold': 2.0}
    sc.amplitude = 0.188
    sc = sc.with_overrides({'plant': {'initial_position': -0.094}})
    ret = run_position(sc, law, 0)
    held = run_position(sc.with_overrides({'safety': {'soft_limit_recovery': 'hold'}}), law, 0)
    d, m = ret.actuators['actuator'].data, ret.metrics
    segs = _segments(d['fault'] != 0)
    assert segs and m['safe_state_trips'] == len(segs)
    for seg in segs:
        _check_bounded_drive(d, seg, sc.build('safety').return_duty, False)
        if seg[1] < len(d['fault']):
            assert abs(d['y'][seg[1]]) <= 0.094, 'handed over outside the clear line'
    assert np.abs(d['y_true']).max() < 0.1 - 1e-4, 'the piston reached an end stop'
    hm = held.metrics
    assert hm['safe_state_trips'] == 1 and hm['safe_state_percent'] > 50.0
    assert m['safe_state_percent'] < hm['safe_state_percent'] / 5
    assert m['rms_mm'] < hm['rms_mm'] / 2
    assert m['control_result'] is False and hm['control_result'] is False


def test_hold_keeps_m1_until_clear_fault_then_the_law_returns():
    """Hardware (hold): latched in M1 wherever the piston goes; clear_fault hands back."""
    sc = _scenario(0.0, 1.0, initial_position=0.098, initial_pressure_p=4e5,
                   initial_pressure_n=4e5)
    groups = sc.groups('/actuator')
    plant = assembly.PlantBlock(groups, seed=0)
    ctrl = assembly.ControllerBlock(groups, 'MBC7', simulated=False)
    sched = assembly.SchedulerBlock(groups)
    assert ctrl.recovery == 'hold'
    dt, ref = groups['sampling'].period, (0.0, 0.0, 0.0, 0.0)
    faults, duties, ys = [], [], []
    k = 0

    def step(n):
        nonlocal k
        for _ in range(n):
            t = k * dt
            meas = plant.sample(t)
            duty = ctrl.step(t, meas, ref)
            plant.apply(t, t + dt, sched.step(t, duty))
            faults.append(ctrl.fault_code)
            duties.append(tuple(duty))
            ys.append(meas.y)
            k += 1
    step(500)                                         # 1 s: nobody clears the fault
    assert set(faults) == {FAULT_CODES['soft_limit']}
    assert all(d == SAFE_DUTY for d in duties)
    assert ctrl.soft_limit.trips == 1
    message = ctrl.soft_limit.clear(ys[-1])           # what ~/clear_fault does
    assert 'released' in message
    step(750)
    assert set(faults[500:]) == {0}, 'tripped again after the release'
    assert abs(ys[-1]) < 0.005 and math.isfinite(ys[-1])


def test_recovery_follows_the_stack_and_can_be_set():
    """auto: return on a simulated plant, hold otherwise; an explicit value wins."""
    groups = load_scenario(str(SCENARIO)).groups('/actuator')
    assert assembly.ControllerBlock(groups, 'MBC7', simulated=True).recovery == 'return'
    assert assembly.ControllerBlock(groups, 'SC7', simulated=False).recovery == 'hold'
    block = assembly.ControllerBlock(groups, 'MBC7', simulated=True)
    block.set_params({'safety': groups['safety'].with_changes(soft_limit_recovery='hold')})
    assert block.recovery == 'hold' and block.soft_limit.latch
    assert block.guard.make_return is None


def test_no_supply_in_the_chambers_never_arms():
    """Both chambers below the arming rule's supply threshold: every command is held at M1."""
    from pneumatic_pwm_ctrl.core.loop.experiment import LoopRunner
    from pneumatic_pwm_ctrl.core.loop.wiring import position_loop
    sc = _scenario(0.0, 1.0, initial_position=-0.098, initial_pressure_p=1.2e5,
                   initial_pressure_n=1.3e5)
    assert 1.3e5 < supply_threshold(sc.build('rig'), sc.build('arming'))
    runner = LoopRunner(position_loop('MBC3'), sc)
    _, traces, _ = runner.run(1.0)
    plant = next(b for b in runner.blocks.values() if isinstance(b, assembly.PlantBlock))
    commanded = traces['/actuator'].data['valves']
    assert np.any(commanded != 0), 'the return drive must have asked for valves'
    assert plant.arming.state == 'waiting'
    held = np.count_nonzero(np.any(commanded != 0, axis=1))
    assert plant.arming.counters['held_commands'] == held
    assert plant.plant.effective_valves == (0, 0, 0, 0)
