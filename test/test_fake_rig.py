"""
hardware/fake_rig.py without ROS: the fake tree read back equals the rounded plant.

A FakeRig writes its plant's measurement into a fake IIO tree; sensor_driver's front
end (IIOReader + SensorFrontEnd) reads it.  The values it gets are, bit for bit, what
adc_rounded_plant gives offline for the same seed (16- and 12-bit ADCs), each within
half a code step of the plant's own measurement; the valve lines map back to U1..U4
through active_low.
"""

from pneumatic_pwm_ctrl.core.params import (ArmingParams, GROUPS, PlantParams, RigParams,
                                            SamplingParams, SensorParams)
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
from pneumatic_pwm_ctrl.hardware.fake_rig import adc_rounded_plant, FakeRig
from pneumatic_pwm_ctrl.hardware.sensors import open_reader, SensorFrontEnd
import pytest


def _groups(root):
    sensors = SensorParams().with_changes(sysfs_root=str(root))
    return {'rig': RigParams(), 'plant': PlantParams(), 'sampling': SamplingParams(),
            'sensors': sensors, 'arming': ArmingParams(), 'model': GROUPS['model']()}


@pytest.mark.parametrize('adc', ['ADC16', 'ADC12'])
def test_tree_read_back_equals_the_rounded_plant(tmp_path, adc):
    g = _groups(tmp_path)
    rig = FakeRig(g, str(tmp_path), seed=5, adc=adc)
    front = SensorFrontEnd(g['sensors'], RigParams(), 500.0, open_reader(g['sensors']))
    offline = adc_rounded_plant(g['sensors'], RigParams(), adc)(RigParams(), PlantParams(), 5)
    plain = PneumaticPlant(RigParams(), PlantParams(), 5)
    steps = rig.code_steps()
    try:
        for k in range(50):
            t = k * 0.002
            valves = (1, 0, 0, 1) if k < 25 else (0, 1, 1, 0)
            m = rig.write_sample(t)
            assert front.sample(k * 2_000_000), front.faults()
            want = offline.measure(t)
            p = plain.measure(t)
            got = (front.y, front.p_p, front.p_n, front.force, front.tau)
            assert got == (want.y, want.p_p, want.p_n, want.force, want.tau)
            for value, true, name in zip(got, (m.y, m.p_p, m.p_n, m.force),
                                         ('position', 'pressure_p', 'pressure_n',
                                          'load_cell')):
                assert abs(value - true) <= steps[name] / 2 * (1 + 1e-9)
            assert (p.y, p.p_p) == (m.y, m.p_p)       # the fake rig's plant is the plain one
            rig.set_levels(dict(zip(rig.lines, valves)))
            rig.advance(t, t + 0.002)
            for plant in (offline, plain):
                plant.command(t, valves)
                plant.advance(t + 0.002)
    finally:
        front.reader.close()
        rig.close()


def test_lines_map_back_through_active_low(tmp_path):
    rig = FakeRig(_groups(tmp_path), str(tmp_path), lines=(5, 6, 7, 8), active_low=True)
    rig.set_levels({5: 0, 6: 1, 7: 1, 8: 0})
    assert rig.valves == (1, 0, 0, 1)
    rig.close()
