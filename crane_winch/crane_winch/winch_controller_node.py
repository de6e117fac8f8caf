"""The ``winch_controller`` node: manual speed mode and the ``winch/soft_land`` action server.

A thin ROS wrapper around :class:`crane_winch.winch_control.WinchControlCore` (every
output-affecting decision is there; thesis Sec. 4.2, ERRATA 36-44).  The node

* computes on each ``io/winch`` (crane_msgs/WinchFeedback) sample and publishes
  ``io/winch_command`` stamped with that sample's stamp (lockstep contract) and
  ``winch/status``;
* takes ``winch/speed_reference`` (std_msgs/Float64, m/s, + pays out) and ``estop``
  (std_msgs/Bool, any publisher QoS: ``estop.subscribe_estop``);
* serves ``winch/soft_land`` (crane_msgs/action/SoftLand).  An accepted goal starts the
  landing at once; when the io/winch callback sees the core's landing end, the goal is
  executed by a plain callback that finishes it with the result, so the single-threaded
  executor is never blocked and nothing polls while the landing runs; a second goal
  is rejected in the goal callback (reason logged and put on winch/status.message);
* runs a watchdog timer (node clock) that brakes and aborts a landing when io/winch
  is stale, and keeps sending the brake while there is no feedback.

Parameters, topics and behaviour: README.md.
"""

import math

from crane_common.cdr_views import create_view_subscription
from crane_common.ros_diagnostics import ERROR, NodeDiagnostics, OK, WARN
from crane_common.estop import subscribe_estop
from crane_common.node_run import NodeTime, run_node
from crane_common.qos import command_publisher_qos, command_qos, publisher_qos, sensor_qos
from crane_common.ros_params import declare_parameters
from crane_common.stamps import stamp_to_seconds
from crane_common.stamps import RESTART, SourceRestartDetector
from crane_msgs.action import SoftLand
from crane_msgs.msg import WinchCommand, WinchFeedback, WinchStatus
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.time import Time
from std_msgs.msg import Float64

from crane_winch import validators
from crane_winch.settings import settings_schema
from crane_winch.winch_control import WinchControlCore


class WinchControllerNode(Node):
    """ROS node ``winch_controller`` (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('winch_controller', **kwargs)
        self.diagnostics = NodeDiagnostics(self)
        self._time = NodeTime(self)
        self._stamps = SourceRestartDetector()    # io/winch stamps going back: a restart
        self.params = declare_parameters(
            self, settings_schema(), on_change=self._on_parameters,
            check_all=validators.winch_controller)
        preset = self.params['preset']
        self.core = WinchControlCore(dict(self.params))
        self._stamps.tolerance_s = self.params['restart_tolerance']

        self._msg_command = WinchCommand()
        self._msg_status = WinchStatus()
        self._reported_mode = None
        self.pub_command = self.create_publisher(WinchCommand, 'io/winch_command',
                                                 command_publisher_qos())
        self.pub_status = self.create_publisher(WinchStatus, 'winch/status', publisher_qos())
        self.sub_feedback = create_view_subscription(
            self, WinchFeedback, 'io/winch', self._on_feedback, sensor_qos(),
            on_undecodable=self.diagnostics.reject)
        self.sub_reference = self.create_subscription(Float64, 'winch/speed_reference',
                                                      self._on_reference, command_qos())
        # every estop writer reaches it, whatever its QoS (ros2 topic pub included)
        self.sub_estop = subscribe_estop(self, self._on_estop)
        self.action_server = ActionServer(
            self, SoftLand, 'winch/soft_land', execute_callback=self._execute,
            goal_callback=self._on_goal, cancel_callback=self._on_cancel,
            handle_accepted_callback=self._on_accepted)
        self._goal_reserved = False
        self._goal_handle = None
        self._landing_result = None
        self._last_action_feedback = None
        self._last_stamp = None
        self._stale_counted = False
        self.timer = self.create_timer(1.0 / self.params['watchdog_frequency'], self._watchdog)
        self.diagnostics.set_status(OK, 'brake: start-up')
        self.get_logger().info(
            'winch_controller up: preset %s, law %s, load %.3g kg, manual %s, u_max %.3g m/s' % (
                preset, self.params['soft_landing_law'], self.params['load_mass'],
                self.params['manual.command_mode'], self.params['profile.max_speed']))

    # ------------------------------------------------------------------ helpers
    def _now(self):
        # never goes back, also when /clock does (use_sim_time): timeouts run on
        return self._time.now_s()

    def _publish_command(self, command, stamp):
        msg = self._msg_command     # reused: publish serialises it at once
        msg.header.stamp = stamp
        msg.mode = int(command.mode)
        voltage, speed = float(command.voltage), float(command.speed)
        if not (math.isfinite(voltage) and math.isfinite(speed)):   # never reached; belt
            msg.mode, voltage, speed = WinchCommand.MODE_BRAKE, 0.0, 0.0
        limit = self.params['voltage_limit']
        msg.voltage = min(max(voltage, -limit), limit)
        msg.speed = speed
        self.pub_command.publish(msg)

    def _publish_status(self, stamp):
        st = self.core.status
        if st['mode_name'] != self._reported_mode:
            self._reported_mode = st['mode_name']
            self.diagnostics.set_value('mode', st['mode_name'])
        # winch/status is for monitors and recorders: nobody subscribed (a VOLATILE
        # reader not yet matched would miss it as well) -> not built
        if not self.pub_status.get_subscription_count():
            return
        msg = self._msg_status      # reused: publish serialises it at once
        msg.header.stamp = stamp
        msg.mode = int(st['mode'])
        msg.mode_name = st['mode_name']
        for key in ('wire_on_reel', 'wire_speed', 'path_reference', 'speed_reference',
                    'path_error', 'speed_error', 'voltage'):
            setattr(msg, key, float(st[key]))
        msg.brake = bool(st['brake'])
        msg.estop = bool(self.core.estop)
        msg.message = self.core.message
        self.pub_status.publish(msg)

    def _update_health(self):
        if self.core.estop:
            self.diagnostics.set_status(WARN, 'estop: brake on')
        elif self.core.stale:
            self.diagnostics.set_status(ERROR, 'io/winch stale: brake on')
        else:
            self.diagnostics.set_status(OK, self.core.message)

    # ------------------------------------------------------------------ callbacks
    def _on_parameters(self, changed):
        try:
            self.core.apply_settings(changed)
        except ValueError as error:   # check_all validated the merge already
            self.get_logger().error('could not apply %s: %s' % (sorted(changed), error))
            return
        self.params.update(changed)
        if 'restart_tolerance' in changed:
            self._stamps.tolerance_s = changed['restart_tolerance']
        if 'watchdog_frequency' in changed:
            self.timer.cancel()
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(1.0 / changed['watchdog_frequency'], self._watchdog)

    def _on_feedback(self, msg):
        now = self._now()
        stamp_s = stamp_to_seconds(msg.header.stamp)
        if math.isfinite(stamp_s) and self._stamps.classify_s(stamp_s) == RESTART:
            self.core.restart_source()
            self.diagnostics.count('source_restarts')
            self.get_logger().warn(self._stamps.describe_restart('io/winch') + ' (%s)'
                                   % self.core.message)
        try:
            command = self.core.update(
                now, stamp_to_seconds(msg.header.stamp), msg.wire_on_reel, msg.wire_speed,
                msg.motor_current, msg.wire_tension, msg.slack_wire, msg.brake_engaged)
        except ValueError as error:
            self.diagnostics.reject('io/winch', str(error))
            command = self.core.command_for_rejected_sample(now)
        except Exception as error:  # noqa: BLE001 - never raise out of a callback
            self.get_logger().error('io/winch: %s: braking' % error)
            command = self.core.command_for_rejected_sample(-math.inf)
        self._last_stamp = msg.header.stamp
        self._publish_command(command, msg.header.stamp)
        self._publish_status(msg.header.stamp)
        self._action_feedback(msg.header.stamp)
        self._resolve_landing()
        self._update_health()

    def _on_reference(self, msg):
        reason = self.core.set_speed_reference(msg.data, self._now())
        if reason is not None:
            if not math.isfinite(msg.data) or 'ignored' in reason:
                self.diagnostics.reject('winch/speed_reference', reason)
            else:
                self.diagnostics.count('saturations')
                self.get_logger().warn('winch/speed_reference: %s' % reason,
                                       throttle_duration_sec=1.0)

    def _on_estop(self, msg):
        was = self.core.estop
        command = self.core.set_estop(msg.data, self._now())
        if msg.data and not was:
            self.get_logger().warn('estop engaged: brake on')
            stamp = self._last_stamp or self.get_clock().now().to_msg()
            self._publish_command(command, stamp)
            self._publish_status(stamp)
        elif was and not msg.data:
            self.get_logger().info('estop released: staying braked until a new command')
        self._resolve_landing()
        self._update_health()

    def _watchdog(self):
        now = self._now()
        command = self.core.watchdog(now)
        if command is not None:
            if self.core.stale and not self._stale_counted:
                self.diagnostics.count('timeouts')
                self._stale_counted = True
            stamp = Time(nanoseconds=self.get_clock().now().nanoseconds).to_msg()
            self._publish_command(command, stamp)
            if self.core.feedback is not None:
                self._publish_status(stamp)
        else:
            self._stale_counted = False
        self._resolve_landing()
        self._update_health()

    # ------------------------------------------------------------------ action
    def _on_goal(self, goal):
        if self._goal_reserved:
            reason = 'a soft landing is already running'
        else:
            reason = self.core.check_goal(goal.distance, goal.max_speed, goal.profile_a1,
                                          goal.profile_a2, goal.profile_a3, self._now())
        if reason is not None:
            self.get_logger().warn('winch/soft_land goal rejected: %s' % reason)
            self.core.message = 'soft_land goal rejected: %s' % reason
            self.diagnostics.count('rejected_goals')
            if self._last_stamp is not None:
                self._publish_status(self._last_stamp)
            return GoalResponse.REJECT
        self._goal_reserved = True
        return GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle):
        if goal_handle is self._goal_handle and self.core.landing_active:
            self.get_logger().info('winch/soft_land cancel: decelerating, then brake')
            self.core.cancel_landing()
            return CancelResponse.ACCEPT
        return CancelResponse.REJECT

    # The landing runs without a waiting coroutine: rclpy's EventsExecutor posts a task
    # that is not done straight back to its loop, so an execute callback awaiting the end
    # of the landing was re-run ~17000 times a second (a busy loop: about a third of a
    # core for as long as a landing ran, measured in lockstep).  Instead the accepted goal
    # starts the landing at once; when the io/winch callback sees it end, the goal is
    # executed with a plain callback that finishes it with the result.  (While landing, the
    # goal's status is ACCEPTED rather than EXECUTING; feedback and cancel work the same.)
    def _on_accepted(self, goal_handle):
        goal = goal_handle.request
        reason = self.core.start_landing(goal.distance, goal.max_speed, goal.profile_a1,
                                         goal.profile_a2, goal.profile_a3, self._now())
        if reason is not None:
            self._goal_reserved = False
            self.get_logger().warn('winch/soft_land goal aborted at start: %s' % reason)
            goal_handle.execute(lambda handle: self._abort_at_start(handle, reason))
            return
        self.get_logger().info('soft landing: %.3f m' % goal.distance)
        self._goal_handle = goal_handle
        self._landing_result = None
        self._last_action_feedback = None

    @staticmethod
    def _abort_at_start(goal_handle, reason):
        goal_handle.abort()
        return SoftLand.Result(success=False, message='aborted: %s' % reason)

    def _execute(self, goal_handle):
        """Finish the goal with the landing's result (runs once the landing has ended)."""
        result = self._landing_result
        if goal_handle is not self._goal_handle or result is None:   # not reached; belt
            goal_handle.abort()
            return SoftLand.Result(success=False, message='aborted: no landing result')
        self._goal_handle = None
        self._landing_result = None
        self._goal_reserved = False
        if result.state == 'canceled' and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.state == 'succeeded':
            goal_handle.succeed()
        else:
            goal_handle.abort()
        text = 'soft landing %s: %s (%.3f m in %.2f s, max path error %.2f mm)' % (
            result.state, result.message, result.distance_lowered, result.duration,
            result.max_path_error * 1e3)
        # one call site per severity: rclpy raises 'Logger severity cannot be changed
        # between calls' when one site logs with two severities (that exception, here
        # after succeed(), turned the action result into an empty default Result)
        if result.success:
            self.get_logger().info(text)
        else:
            self.get_logger().warn(text)
        return SoftLand.Result(**result.as_dict())

    def _action_feedback(self, stamp):
        handle = self._goal_handle
        if handle is None or not self.core.landing_active:
            return
        t = stamp_to_seconds(stamp)
        last = self._last_action_feedback
        if last is not None and t - last < self.params['feedback_period'] - 1e-9:
            return
        self._last_action_feedback = t
        handle.publish_feedback(SoftLand.Feedback(**{
            k: float(v) for k, v in self.core.landing_feedback().items()}))

    def _resolve_landing(self):
        if self._goal_handle is None or self._landing_result is not None:
            return
        result = self.core.pop_landing_result()
        if result is not None:
            self._landing_result = result
            self._goal_handle.execute()     # -> _execute, on the next executor turn


#: the node's executor loop (EventsExecutor by default), kept under its old name
spin_node = run_node


def main(args=None):
    """Run the winch_controller node (EventsExecutor spin_once loop, see spin_node)."""
    spin_node(lambda: WinchControllerNode(), args=args)


if __name__ == '__main__':
    main()
