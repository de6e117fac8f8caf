"""The ``teleop`` node: drive the crane lab with a joystick (sensor_msgs/Joy).

A thin ROS wrapper around :class:`crane_control.teleop_control.TeleopCore`
(teleop_twist_joy conventions: an enable / deadman button, ``axis_*`` indices and
``scale_*`` factors as parameters, ``-1`` disables a mapping).  While the deadman
is held, a timer at ``frequency`` (node clock) integrates the stick rates into a
position + velocity + acceleration stream on ``position_controller/reference``
and publishes the winch speed on ``winch/speed_reference``; a joint without feedback
(the base without its gyro) gets its stick rate as a velocity-only (open-loop)
reference on the same topic.  Releasing the
deadman, a Joy timeout, a rejected Joy message or an estop hold the measured
position (one position-only reference) and send winch speed 0 once.  Buttons
toggle the latched ``estop`` and send / cancel a SoftLand goal
(``winch/soft_land``).

Parameters and topics: crane_control/README.md.
"""

import math

from crane_common.cdr_views import create_view_subscription
from crane_common.ros_diagnostics import NodeDiagnostics, OK, WARN
from crane_common.parameter_schema import package_schema
from crane_common.node_run import run_node
from crane_common.qos import command_publisher_qos, latched_qos, sensor_qos
from crane_common.ros_params import declare_parameters
from crane_common.node_run import NodeTime
from crane_common.estop import subscribe_estop
from crane_control import validators
from crane_control.joint_state import parse_joint_state
from crane_control.teleop_control import TeleopCore
from crane_control.teleop_mapping import JointRateIntegrator
from crane_description.parameters import load_parameters
from crane_msgs.action import SoftLand
from crane_msgs.msg import JointReference
from rclpy.action import ActionClient
from rclpy.node import Node
from sensor_msgs.msg import Joy, JointState
from std_msgs.msg import Bool, Float64

DEG = math.pi / 180.0
JOINT_KEYS = ('base', 'lower', 'upper')


class TeleopNode(Node):
    """ROS node ``teleop`` (see module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('teleop', **kwargs)
        self.diagnostics = NodeDiagnostics(self)
        self._time = NodeTime(self)
        self.params = declare_parameters(self, package_schema('crane_control', 'teleop'),
                                         on_change=self._on_change,
                                         check_all=validators.teleop)
        p = self.params
        crane = load_parameters(p['crane_parameters'] or p['preset'])['crane']
        self.lower_limits = [v * DEG for v in crane['joint_lower_limits_deg']]
        self.upper_limits = [v * DEG for v in crane['joint_upper_limits_deg']]
        self.core = TeleopCore(validators.teleop_mapping(p), self._integrator(), p['joy_timeout'])
        self._goal_handle = None
        self._goal_pending = False

        self.pub_reference = self.create_publisher(JointReference,
                                                   'position_controller/reference',
                                                   command_publisher_qos())
        self.pub_winch = self.create_publisher(Float64, 'winch/speed_reference',
                                               command_publisher_qos())
        self.pub_estop = self.create_publisher(Bool, 'estop', latched_qos())
        self.create_subscription(Joy, 'joy', self._on_joy, sensor_qos())
        create_view_subscription(self, JointState, 'joint_states', self._on_joint_states,
                                 sensor_qos(), on_undecodable=self.diagnostics.reject)
        # every estop writer, whatever its QoS: the toggle follows them all
        self.estop_subscription = subscribe_estop(self, self._on_estop)
        self.soft_land = ActionClient(self, SoftLand, 'winch/soft_land')
        self._timer = self.create_timer(1.0 / p['frequency'], self._on_timer)
        self.diagnostics.set_status(OK, 'idle')
        self.get_logger().info('teleop up: enable button %d, axes %s, winch axis %d'
                               % (p['enable_button'], [p['axis_joint.%s' % k]
                                                       for k in JOINT_KEYS], p['axis_winch']))

    def _integrator(self):
        return JointRateIntegrator(self.lower_limits, self.upper_limits,
                                   self.params['limit_margin'],
                                   self.params['max_joint_acceleration'])

    def _on_change(self, changed):
        p = self.params
        try:
            estop = self.core.mapping.estop_active
            self.core.mapping = validators.teleop_mapping(p)
            self.core.mapping.set_estop(estop)
            if 'limit_margin' in changed or 'max_joint_acceleration' in changed:
                self.core.integrator = self._integrator()
                self.core.active = False  # re-activation restarts from the measured pose
            if 'joy_timeout' in changed:
                self.core.joy_timeout_s = p['joy_timeout']
            if 'frequency' in changed:
                self.destroy_timer(self._timer)
                self._timer = self.create_timer(1.0 / p['frequency'], self._on_timer)
        except ValueError as error:  # validated before; never raise out of a callback
            self.get_logger().error('could not apply %s: %s' % (sorted(changed), error))

    def _now_s(self):
        # never goes back, also when /clock does (use_sim_time): the Joy timeout runs on
        return self._time.now_s()

    # ------------------------------------------------------------------ inputs
    def _on_joy(self, msg):
        events = self.core.on_joy(self._now_s(), msg.axes, msg.buttons)
        if events.rejected:
            self.diagnostics.reject('joy', events.reason)
            return
        if events.estop_toggled:
            self.pub_estop.publish(Bool(data=bool(events.estop_active)))
            self.get_logger().warn('estop %s by joystick'
                                   % ('ENGAGED' if events.estop_active else 'released'))
        if events.soft_land_pressed:
            self._send_soft_land()
        if events.cancel_pressed:
            self._cancel_soft_land()

    def _on_joint_states(self, msg):
        if not msg.name:
            # the estimator's sample without a valid joint (its warm-up; a sensor failure
            # it warns about itself): nothing to hold, not a bad message (no rejection)
            self.get_logger().info('joint_states carries no joint (the estimator has no valid '
                                   'estimate yet): waiting', throttle_duration_sec=5.0)
            return
        positions = list(msg.position)
        velocities = list(msg.velocity) or [0.0] * len(positions)
        try:
            q, _, present = parse_joint_state(msg.name, positions, velocities)
            self.core.set_measured(q, present)
        except ValueError as error:
            self.diagnostics.reject('joint_states', str(error))

    def _on_estop(self, msg):
        self.core.set_estop(bool(msg.data))

    # ------------------------------------------------------------------ soft landing
    def _send_soft_land(self):
        if self._goal_pending or self._goal_handle is not None:
            self.get_logger().warn('soft landing already active: ignoring the button')
            return
        if not self.soft_land.server_is_ready():
            self.get_logger().warn('no soft-landing action server on winch/soft_land',
                                   throttle_duration_sec=1.0)
            self.diagnostics.count('soft_land_unavailable')
            return
        p = self.params
        goal = SoftLand.Goal(distance=p['soft_land.distance'],
                             max_speed=p['soft_land.max_speed'],
                             profile_a1=p['soft_land.profile_a1'],
                             profile_a2=p['soft_land.profile_a2'],
                             profile_a3=p['soft_land.profile_a3'])
        self._goal_pending = True
        future = self.soft_land.send_goal_async(goal)
        future.add_done_callback(self._on_goal_response)
        self.get_logger().info('soft landing requested: %.3g m' % goal.distance)

    def _on_goal_response(self, future):
        self._goal_pending = False
        try:
            handle = future.result()
        except Exception as error:  # noqa: BLE001 - never raise out of a callback
            self.get_logger().error('soft-landing goal failed: %s' % error)
            return
        if not handle.accepted:
            self.get_logger().warn('soft-landing goal rejected by the winch controller')
            return
        self._goal_handle = handle
        handle.get_result_async().add_done_callback(self._on_result)

    def _on_result(self, future):
        self._goal_handle = None
        try:
            result = future.result().result
            self.get_logger().info('soft landing finished: %s' % result.message)
        except Exception as error:  # noqa: BLE001
            self.get_logger().warn('soft landing ended without result: %s' % error)

    def _cancel_soft_land(self):
        if self._goal_handle is None:
            self.get_logger().info('cancel pressed: no soft landing active')
            return
        self._goal_handle.cancel_goal_async()
        self.get_logger().info('soft landing cancel requested')

    # ------------------------------------------------------------------ output
    def _on_timer(self):
        out = self.core.tick(self._now_s())
        if out.open_loop is not None:
            # joints without feedback (the base without its gyro): velocity only, open
            # loop; sent before the position reference of the same tick
            msg = JointReference(name=list(out.open_loop.names),
                                 velocity=[float(v) for v in out.open_loop.velocity])
            msg.header.stamp = self.get_clock().now().to_msg()
            self.pub_reference.publish(msg)
        if out.reference is not None:
            ref = out.reference
            msg = JointReference(name=list(ref.names), position=[float(v) for v in ref.position],
                                 velocity=[float(v) for v in ref.velocity],
                                 acceleration=[float(v) for v in ref.acceleration])
            msg.header.stamp = self.get_clock().now().to_msg()
            self.pub_reference.publish(msg)
        if out.winch_speed_m_s is not None:
            self.pub_winch.publish(Float64(data=float(out.winch_speed_m_s)))
        if out.reason:
            level = WARN if out.reason in ('joy timeout', 'no joint_states') else OK
            self.diagnostics.set_status(level, 'holding: %s' % out.reason)
        else:
            self.diagnostics.set_status(OK, 'driving')


def main(args=None):
    """Run the teleop node."""
    run_node(lambda: TeleopNode(), args=args)


if __name__ == '__main__':
    main()
