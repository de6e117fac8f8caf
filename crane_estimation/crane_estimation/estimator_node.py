"""The ``estimator`` node: imu/* -> joint_states and estimator/state (thesis §5.2.3-5.2.4, §6.1).

A thin wrapper of :class:`crane_estimation.estimator.EstimatorCore` (low-pass eq. 5.5,
tilt eq. 5.2, Kalman eqs. 5.6-5.15 per arm on filterpy; ERRATA 46-48).  Event-driven: the
``imu/lower_arm`` and ``imu/upper_arm`` samples of one stamp (and ``imu/base`` when a
base gyro reports) are processed together as soon as all have arrived; a part later
than ``sync_tolerance`` (node clock) counts as missing.  A field with
``covariance[0] == -1`` is a missing/saturated measurement (the Kalman filter then
predicts only).

Outputs, stamped with the sample stamp: ``joint_states`` with the *valid* joints only
(a joint whose sensors had no valid sample within ``sensor_timeout``, or that is still in
its ``warmup``, is left out, so a controller holds; with no valid joint the message is
empty - it still marks the sample, so a lockstep controller can answer it), and
``estimator/state`` (crane_msgs/EstimatorState) for every sample.  Service
``estimator/reset`` (std_srvs/Trigger) re-initialises the filters.
"""

from array import array
import math

from builtin_interfaces.msg import Time
from crane_common.cdr_views import create_view_subscription
from crane_common.ros_diagnostics import ERROR, NodeDiagnostics, OK, WARN
from crane_common.node_run import NodeTime
from crane_common.qos import publisher_qos, sensor_qos
from crane_common.ros_params import declare_parameters
from crane_description.parameters import load_parameters
from crane_msgs.msg import EstimatorState
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from crane_estimation.estimator import EstimatorCore
from crane_estimation.estimator_parameters import estimator_schema, MODEL_PARAMETERS
from crane_estimation.sensor_driver import IMU_PITCH_SIGN, IMU_SLEW_SIGN, NOT_AVAILABLE
from crane_estimation.sensor_driver_node import spin_node

WATCHDOG_PERIOD_S = 0.05
"""Watchdog period [s] (node clock): flushes late pairs, detects stale input (20 Hz)."""


def _finite(*values):
    return all(math.isfinite(v) for v in values)


class EstimatorNode(Node):
    """ROS node ``estimator`` (see module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('estimator', **kwargs)
        self.diagnostics = NodeDiagnostics(self)
        self._time = NodeTime(self)
        self.params = declare_parameters(self, estimator_schema(), on_change=self._on_change)
        model = self.params
        self.crane = load_parameters(model['crane_parameters'] or model['preset'])
        values = {k: v for k, v in self.params.items() if k not in MODEL_PARAMETERS}
        self.core = EstimatorCore.from_parameters(self.crane, values)
        qos = sensor_qos()
        self.pub_joints = self.create_publisher(JointState, 'joint_states', publisher_qos())
        self.pub_state = self.create_publisher(EstimatorState, 'estimator/state',
                                               publisher_qos())
        self.subs = [
            create_view_subscription(self, Imu, 'imu/' + part,
                                     lambda msg, part=part: self._on_imu(part, msg), qos,
                                     on_undecodable=self.diagnostics.reject)
            for part in ('lower_arm', 'upper_arm', 'base')]
        self.srv_reset = self.create_service(Trigger, 'estimator/reset', self._on_reset)
        self.watchdog = self.create_timer(WATCHDOG_PERIOD_S, self._on_watchdog)
        self._last_arrival_s = None
        self._stale = False
        self._invalid = {}
        self.samples = 0
        self._last_output = None
        self._msg_joints = JointState()
        self._joint_names = []
        self.diagnostics.before_publish = self._diagnostic_values
        self.diagnostics.set_status(OK, 'waiting for imu/lower_arm and imu/upper_arm')
        self.get_logger().info('estimator up: preset %s, warm-up %g s' % (
            model['preset'], self.params['warmup']))

    def _now_s(self):
        # timeouts and the pairing run on a node time that a /clock jumping back
        # (use_sim_time, its publisher restarted) does not send back
        return self._time.now_s()

    # ------------------------------------------------------------------ parameters
    def _on_change(self, changed):
        changed = {k: v for k, v in changed.items() if k not in MODEL_PARAMETERS}
        try:
            self.core.apply(changed)
        except ValueError as error:  # validated by the specs already; never raise
            self.get_logger().error('parameter change not applied: %s' % error)

    def _on_reset(self, request, response):
        self.core.reset()
        self._invalid = {}
        response.success = True
        response.message = 'estimator filters re-initialised'
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ input
    def _on_imu(self, part, msg):
        topic = 'imu/' + part
        stamp_ns = msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec
        gyro_cov = msg.angular_velocity_covariance
        accel_cov = msg.linear_acceleration_covariance
        if part == 'base':
            gyro_ok = gyro_cov[0] != NOT_AVAILABLE
            raw = msg.angular_velocity.z
            if not _finite(raw, gyro_cov[8]):
                self.diagnostics.reject(topic, 'angular_velocity.z not finite: %r' % raw)
                return
            gyro = IMU_SLEW_SIGN * raw if gyro_ok else None
            accel = None
        else:
            raw_gyro, raw_accel = msg.angular_velocity.y, msg.linear_acceleration.x
            if not _finite(raw_gyro, raw_accel, gyro_cov[0], accel_cov[0]):
                self.diagnostics.reject(topic, 'non-finite angular_velocity.y %r / '
                                        'linear_acceleration.x %r or covariance' % (
                                            raw_gyro, raw_accel))
                return
            gyro = IMU_PITCH_SIGN * raw_gyro if gyro_cov[0] != NOT_AVAILABLE else None
            accel = raw_accel if accel_cov[0] != NOT_AVAILABLE else None
        now = self._now_s()
        clock = self.get_clock().now().nanoseconds * 1e-9
        if stamp_ns * 1e-9 > clock + self.params['future_stamp_tolerance']:
            # one sample from the future would make every real (older) sample "late"
            self.diagnostics.reject(topic, 'stamp %.3f s is %.3f s ahead of the node clock'
                                    % (stamp_ns * 1e-9, stamp_ns * 1e-9 - clock))
            return
        self._last_arrival_s = now
        counters = self.core.counters
        late_before = counters['late_samples']
        frequent_before = counters['too_frequent_samples']
        restarts_before = counters['source_restarts']
        try:
            outputs = self.core.add(part, stamp_ns, gyro, accel, now)
        except ValueError as error:
            self.diagnostics.reject(topic, str(error))
            return
        if counters['source_restarts'] != restarts_before:
            last_ns, new_ns = self.core.last_restart
            self._invalid = {}
            self.diagnostics.count('source_restarts')
            self.get_logger().warn(
                '%s: stamps went back by %.3f s (> %.3g s) to %.3f s: the source restarted; '
                'filters re-initialised (warm-up %g s), carrying on from the new samples'
                % (topic, (last_ns - new_ns) * 1e-9, self.core.restart_tolerance_s,
                   new_ns * 1e-9, self.params['warmup']))
        if counters['late_samples'] != late_before:
            self.diagnostics.reject(topic, 'stamp %.6f s not after the last processed '
                                    'sample' % (stamp_ns * 1e-9))
        elif counters['too_frequent_samples'] != frequent_before:
            self.diagnostics.reject(topic, 'stamp %.6f s closer than min_sample_interval '
                                    '%.3g s to the stream\'s newest sample'
                                    % (stamp_ns * 1e-9, self.params['min_sample_interval']))
        self._publish(outputs)

    def _on_watchdog(self):
        now = self._now_s()
        self._publish(self.core.poll(now))
        timeout = self.params['sensor_timeout']
        if self._last_arrival_s is None:
            return
        age = now - self._last_arrival_s
        if age > timeout and not self._stale:
            self._stale = True
            self.diagnostics.count('timeouts')
            message = 'no imu samples for %.3f s (> sensor_timeout %.3g s): joint_states ' \
                      'stopped' % (age, timeout)
            self.get_logger().warn(message)
            self.diagnostics.set_status(ERROR, message)

    # ------------------------------------------------------------------ output
    def _publish(self, outputs):
        for output in outputs:
            self.samples += 1
            self._stale = False
            stamp = _stamp(output.stamp_ns)
            # published for every sample, empty when no joint is valid (the sample still
            # happened: a controller answers it with its hold command).  The message is
            # reused (publish serialises it at once), float arrays go in as array.array
            # (no per-element check in the setters), names only when they change.
            joints = self._msg_joints
            names = output.names
            if names != self._joint_names:
                self._joint_names = list(names)
                joints.name = self._joint_names
            joints.position = array('d', output.positions)
            joints.velocity = array('d', output.velocities)
            joints.header.stamp = stamp
            self.pub_joints.publish(joints)
            # estimator/state is diagnostics: built only while someone subscribes
            if self.pub_state.get_subscription_count():
                state = EstimatorState(**EstimatorCore.state_fields(output))
                state.header.stamp = stamp
                self.pub_state.publish(state)
            self._report(output)

    def _report(self, output):
        invalid = output.invalid
        if invalid != self._invalid:
            for joint, reason in sorted(invalid.items()):
                if self._invalid.get(joint) is None:
                    # the warm-up (EstimatorCore: 'initialising: ...') is the normal start: INFO
                    # one call site per severity: rclpy refuses a second severity at a
                    # call site ("Logger severity cannot be changed between calls")
                    text = '%s not valid, left out of joint_states: %s' % (joint, reason)
                    if _warming_up(reason):
                        self.get_logger().info(text)
                    else:
                        self.get_logger().warn(text)
            for joint in sorted(set(self._invalid) - set(invalid)):
                self.get_logger().info('%s valid again' % joint)
            failed = [joint for joint, reason in invalid.items()
                      if not _warming_up(reason) and joint not in self._invalid]
            if failed:
                self.diagnostics.count('timeouts')
            self._invalid = dict(invalid)
        if invalid:
            self.diagnostics.set_status(WARN, '; '.join(
                '%s invalid (%s)' % item for item in sorted(invalid.items())))
        else:
            self.diagnostics.set_status(OK, 'estimating %s' % ', '.join(output.names))
        self._last_output = output

    def _diagnostic_values(self):
        """Set the figures of /diagnostics (called just before each publication)."""
        self.diagnostics.set_value('samples', self.samples)
        output = self._last_output
        if output is not None:
            est = output.estimate
            self.diagnostics.set_value('lower_arm_gyro_bias_deg_s',
                                       '%.4f' % math.degrees(est.lower.bias_rad_s))
            self.diagnostics.set_value('upper_arm_gyro_bias_deg_s',
                                       '%.4f' % math.degrees(est.upper.bias_rad_s))
        for key, value in self.core.counters.items():
            self.diagnostics.set_value(key, value)


def _stamp(stamp_ns):
    return Time(sec=stamp_ns // 1000000000, nanosec=stamp_ns % 1000000000)


def _warming_up(reason):
    """Return True if ``reason`` (EstimatorCore's) is the warm-up after start / reset."""
    return reason.startswith('initialising:')


def main(args=None):
    """Run the estimator node."""
    spin_node(lambda: EstimatorNode(), args=args)


if __name__ == '__main__':
    main()
