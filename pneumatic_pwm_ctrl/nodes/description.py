"""
Publish an actuator's robot description (core/plant/description.py) as robot_state_publisher does.

``<ns>/robot_description`` (std_msgs/String, transient local, depth 1): a subscriber
that comes later (RViz, Foxglove, robot_state_publisher, the recorder) still gets it.
Published when the node starts and again whenever a ``rig.*`` parameter changes.
"""


def latched_qos():
    """Return the QoS robot_state_publisher gives /robot_description."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class DescriptionPublisher:
    """The node's ``robot_description`` publisher (see the module docstring)."""

    def __init__(self, node, rig):
        from std_msgs.msg import String
        self.node = node
        self.msg = String()
        self.pub = node.sample_publisher(String, 'robot_description', latched_qos(),
                                         latched=True)
        self.publish(rig)

    def publish(self, rig):
        """Publish the description of ``rig`` (core.params.RigParams)."""
        from ..core.plant.description import urdf
        self.msg.data = urdf(rig, self.node.get_namespace())
        self.pub.publish(self.msg)
