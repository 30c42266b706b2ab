"""
Node parameters generated from the core ParamSets, live changes and input validation.

In-process rclpy nodes (own domain id, localhost discovery, never spun): the
descriptors carry units, ranges and read_only from the field metadata; a set
request is validated with ParamSet.from_dict and rejected with the reason; gains
change without resetting the law's state; malformed inputs are counted and never
forwarded.
"""

import math

from pneumatic_pwm_ctrl.core.loop import graph as spec


def _param(name, value):
    from rclpy.parameter import Parameter
    return Parameter(name, value=value)


def test_descriptors_from_metadata(ros):
    from pneumatic_pwm_ctrl.nodes.plant_sim import PlantSim
    node = PlantSim()
    try:
        d = node.describe_parameter('rig.mass')
        assert '[kg]' in d.description and 'Table V' in d.description
        assert d.read_only                                        # not live
        rng = d.floating_point_range[0]
        assert (rng.from_value, rng.to_value) == (1e-3, 100.0)
        d = node.describe_parameter('plant.wall_stiffness')
        assert not d.read_only and '[N/m]' in d.description
        d = node.describe_parameter('sampling.period')
        assert d.read_only and d.floating_point_range[0].from_value == 1e-4
        names = sorted(node._parameters)
        assert names == spec.node_param_names('plant_sim')
    finally:
        node.destroy_node()


def test_live_gain_change_keeps_state_and_rejects_bad_values(ros):
    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    node = PositionController()
    try:
        law = node.law
        law.surface.integral = 1.25e-3
        res = node.set_parameters([_param('mbc.omega', 80.0)])[0]
        assert res.successful, res.reason
        assert law.params.omega == 80.0 and node.block.groups['mbc'].omega == 80.0
        assert law.surface.integral == 1.25e-3 and node.law is law
        res = node.set_parameters([_param('mbc.omega', 5000.0)])[0]
        assert not res.successful
        res = node.set_parameters([_param('sc.epsilon', 100.0)])[0]
        assert not res.successful and 'sc.epsilon' in res.reason
        res = node.set_parameters([_param('mbc.profile_rule', 'bogus')])[0]
        assert not res.successful and 'profile_rule' in res.reason
        res = node.set_parameters([_param('sampling.period', 0.001)])[0]
        assert not res.successful                                 # read-only
        res = node.set_parameters([_param('use_sim_time', True)])[0]
        assert not res.successful and 'clock_mode' in res.reason  # fixed while running
        assert node.get_parameter('mbc.omega').value == 80.0
    finally:
        node.destroy_node()


def test_inputs_rejected_and_not_forwarded(ros):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from pneumatic_pwm_ctrl.nodes.position_controller import PositionController
    from pneumatic_pwm_ctrl.nodes.pwm_scheduler import PwmSchedulerNode
    sched = PwmSchedulerNode()
    ctrl = PositionController()
    try:
        sent = []
        sched.pub.publish = sent.append
        for bad in ([0.5] * 9, [1.0] + [0.0] * 7, [math.nan] + [0.0] * 8,
                    [1.5, -0.5] + [0.0] * 7):
            sched._on_duty(Float64MultiArray(data=bad))
        assert sent == [] and sched.counters['rejected'] == 4
        sched._on_duty(Float64MultiArray(data=[0.4, 0, 0, 0, 0, 0.6, 0, 0, 0]))
        assert len(sent) == 1
        ctrl.inputs._on_js(JointState(position=[math.inf], velocity=[0.0], effort=[0.0]))
        ctrl.inputs._on_js(JointState(position=[0.0, 1.0], velocity=[0.0], effort=[0.0]))
        assert ctrl.counters['rejected'] == 2 and ctrl.inputs.stamps[0] == -1
    finally:
        sched.destroy_node()
        ctrl.destroy_node()


def test_reference_group_passes_a_file_reference_through(tmp_path):
    """A scenario's file reference reaches the reference group as it is (path, interpolation)."""
    from pneumatic_pwm_ctrl.core.experiments.references import make_reference
    from pneumatic_pwm_ctrl.core.experiments.scenarios import load_scenario
    (tmp_path / 'r.csv').write_text('t,y\n0,0\n1,0\n1,0.01\n2,0.01\n')
    (tmp_path / 's.yaml').write_text(
        '/**:\n  ros__parameters:\n    scenario:\n'
        '      reference: {kind: file, path: r.csv, interpolation: linear}\n')
    ref = load_scenario(str(tmp_path / 's.yaml')).build('reference')
    assert ref.spec_dict() == {'kind': 'file', 'path': str(tmp_path / 'r.csv'),
                               'interpolation': 'linear'}
    assert make_reference(ref.spec_dict()).sample(1.5) == (0.01, 0.0, 0.0, 0.0)
