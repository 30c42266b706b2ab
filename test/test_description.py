"""The actuator's URDF (core/plant/description.py) against the rig it is made from."""

from hypothesis import given, settings, strategies as st
from pneumatic_pwm_ctrl.bag.messages import JOINT_NAME
from pneumatic_pwm_ctrl.core.params import RigParams
from pneumatic_pwm_ctrl.core.plant import description
import pytest
from urdf_parser_py.urdf import URDF


def _parse(rig, ns):
    return URDF.from_xml_string(description.urdf(rig, ns))


def test_the_default_rig_is_one_prismatic_joint_named_as_joint_states():
    rig = RigParams()
    robot = _parse(rig, '/actuator')
    assert [j.name for j in robot.joints] == [JOINT_NAME]
    joint = robot.joint_map[JOINT_NAME]
    assert joint.type == 'prismatic'
    assert (joint.parent, joint.child) == ('actuator_cylinder', 'actuator_rod')
    assert robot.get_root() == 'actuator_cylinder'
    assert joint.axis == [1.0, 0.0, 0.0]
    assert joint.limit.lower == pytest.approx(-rig.stroke / 2)
    assert joint.limit.upper == pytest.approx(rig.stroke / 2)
    # the largest force the supply can make on the larger area
    assert joint.limit.effort == pytest.approx(
        (rig.supply_pressure - rig.exhaust_pressure) * max(rig.area_p, rig.area_n), rel=1e-5)


@settings(max_examples=60, deadline=None)
@given(stroke=st.floats(1e-3, 2.0), area_p=st.floats(1e-6, 1e-2), ratio=st.floats(0.2, 1.0),
       ns=st.sampled_from(['/actuator', '/master', '/slave', '/a/b']))
def test_any_rig_gives_its_own_limits_and_bore(stroke, area_p, ratio, ns):
    rig = RigParams(stroke=stroke, area_p=area_p, area_n=area_p * ratio)
    robot = _parse(rig, ns)
    joint = robot.joint_map[JOINT_NAME]
    assert joint.limit.lower == pytest.approx(-stroke / 2, rel=1e-5)
    assert joint.limit.upper == pytest.approx(stroke / 2, rel=1e-5)
    prefix = description.prefix_of(ns)
    assert {link.name for link in robot.links} == {f'{prefix}cylinder', f'{prefix}rod'}
    geo = description.geometry(rig)
    assert geo['bore'] == pytest.approx((4 * area_p / 3.141592653589793) ** 0.5)
    assert 0 < geo['rod'] < geo['bore']
    body = robot.link_map[f'{prefix}cylinder'].visuals[0].geometry
    assert body.length == pytest.approx(stroke + 2 * description.END_CAP, rel=1e-5)
