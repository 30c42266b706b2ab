"""
The ROS face of core.safety.arming for the valve-side lifecycle nodes (plant_sim, valve_driver).

A node that is an ``rclpy.lifecycle.LifecycleNode`` (and a NodeBase) mixes in
:class:`ArmingNode` and calls ``setup_arming(arming, latest, close_valves)``:

* lifecycle: the node configures itself at start (unconfigured -> inactive, every
  valve closed); ``activate`` (``ros2 lifecycle set NODE activate``, the
  lifecycle_msgs/ChangeState service ``~/change_state``) arms it when the latest
  sensor sample passes core.safety.arming.arm_check, and fails otherwise (the reason in the
  log and on /diagnostics); ``deactivate`` disarms.  With ``auto_arm`` the node
  arms by itself at its first plausible sample (:meth:`ArmingNode.observe_sample`)
  and goes active.
* emergency stop: the std_srvs/Trigger service ``~/emergency_stop`` or ``true`` on
  the shared topic ``/emergency_stop`` (std_msgs/Bool) latches M1 (fault
  ``emergency_stop``, ERROR) and deactivates the node; only the Trigger service
  ``~/clear_emergency_stop`` releases it, into inactive: the valves stay closed
  until the node is activated again.
"""

from lifecycle_msgs.msg import State

from ..core.safety.arming import ARMED

#: The shared emergency-stop topic (std_msgs/Bool, true = stop).
ESTOP_TOPIC = '/emergency_stop'


class ArmingNode:
    """Mixin for LifecycleNode + NodeBase nodes holding a core.safety.arming.Arming."""

    def setup_arming(self, arming, latest, close_valves):
        """
        Create the e-stop endpoints and configure the node (inactive, valves closed).

        ``latest()`` returns the newest sensor sample (core Measurement) or None;
        ``close_valves()`` puts the valves into M1 at once.
        """
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool
        from std_srvs.srv import Trigger
        self.arming = arming
        self._latest_sample = latest
        self._close_valves = close_valves
        self.create_service(Trigger, '~/emergency_stop', self._on_estop_service)
        self.create_service(Trigger, '~/clear_emergency_stop', self._on_clear_service)
        self.create_subscription(Bool, ESTOP_TOPIC, self._on_estop_topic,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.trigger_configure()

    # --- lifecycle callbacks ---------------------------------------------------------
    def on_configure(self, state):
        """Unconfigured -> inactive: every valve closed."""
        from rclpy.lifecycle import TransitionCallbackReturn
        self._close_valves()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Arm if the latest sensor sample is plausible; fail (stay inactive) otherwise."""
        from rclpy.lifecycle import TransitionCallbackReturn
        reason = self.arming.arm(self._latest_sample())
        if reason:
            self.get_logger().warning(f'activate refused: {reason}')
            self.publish_diagnostics()
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info('armed: valve commands pass')
        self.publish_diagnostics()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state):
        """Disarm: every valve closed (an emergency stop stays latched)."""
        from rclpy.lifecycle import TransitionCallbackReturn
        self.arming.disarm()
        self._close_valves()
        self.get_logger().info(f'disarmed ({self.arming.state}): every valve closed')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Close every valve."""
        from rclpy.lifecycle import TransitionCallbackReturn
        self._close_valves()
        return TransitionCallbackReturn.SUCCESS

    def lifecycle_state(self):
        """Return the lifecycle state label ('inactive', 'active', ...)."""
        return self._state_machine.current_state[1]

    # --- events ------------------------------------------------------------------------
    def observe_sample(self, meas):
        """Feed a sensor sample to a waiting side; go active if it armed."""
        if self.arming.observe(meas):
            self.get_logger().info('sensors plausible: arming')
            if self._state_machine.current_state[0] == State.PRIMARY_STATE_INACTIVE:
                self.trigger_activate()

    def emergency_stop(self, cause):
        """Latch the emergency stop: M1 now, fault ``emergency_stop``, lifecycle inactive."""
        was_armed = self.arming.state == ARMED
        self.arming.emergency_stop(cause)
        self._close_valves()
        self.set_fault('emergency_stop', f'{cause}: every valve closed (M1) until '
                       f'~/clear_emergency_stop')
        if was_armed or self._state_machine.current_state[0] == State.PRIMARY_STATE_ACTIVE:
            self.trigger_deactivate()

    def _on_estop_service(self, request, response):
        self.emergency_stop('emergency stop (service)')
        response.success = True
        response.message = 'emergency stop latched: every valve closed'
        return response

    def _on_estop_topic(self, msg):
        if msg.data:
            self.emergency_stop(f'emergency stop ({ESTOP_TOPIC})')

    def _on_clear_service(self, request, response):
        reason = self.arming.clear()
        response.success = not reason
        if reason:
            response.message = reason
        else:
            response.message = 'emergency stop cleared: inactive, activate to arm again'
            self.clear_fault('emergency_stop')
            self.get_logger().info(response.message)
        return response

    def arming_values(self):
        """Return the /diagnostics keys of the arming state."""
        out = {'arming': self.arming.state, 'lifecycle': self.lifecycle_state()}
        out.update(self.arming.counters)
        if self.arming.reason:
            out['arming_reason'] = self.arming.reason
        return out
