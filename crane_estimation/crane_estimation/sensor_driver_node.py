"""The ``sensor_driver`` node: io/adc SINT16 counts -> sensor_msgs/Imu per arm (thesis §5.2).

A thin wrapper of :class:`crane_estimation.sensor_driver.SensorDriverCore` (eq. 5.1,
Tables 5.1/5.2, ERRATA 45).  On every ``io/adc`` frame it publishes ``imu/lower_arm``,
``imu/upper_arm`` (and ``imu/base`` when a base gyro is wired) stamped with the frame's
stamp.  Field convention (see sensor_driver.py): ``angular_velocity.y = -pitch rate`` (the
arm frames' joint axis is y and raising is a rotation about -y), base
``angular_velocity.z = -theta1_dot``, ``linear_acceleration.x`` = specific force along
the arm; ``orientation_covariance[0] = -1``.  A saturated (ADC rail) or missing
channel is never converted: its field is 0 with ``covariance[0] = -1`` and it is
counted in /diagnostics.

Service ``sensor_driver/calibrate`` (std_srvs/Trigger): takes the mean gyro voltages
of the last ``calibration.samples`` frames, if they show a standstill, as the new
``<slot>.offset_v`` parameters (so ``ros2 param dump`` saves them).
"""


from crane_common.cdr_views import create_view_subscription
from crane_common.ros_diagnostics import NodeDiagnostics, OK, WARN
from crane_common.node_run import run_node
from crane_common.qos import publisher_qos, sensor_qos
from crane_common.ros_params import declare_parameters
from crane_common.stamps import (DUPLICATE, OUT_OF_ORDER, RESTART,
                                 SourceRestartDetector)
from crane_description.parameters import load_parameters
from crane_msgs.msg import AdcFrame
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from crane_estimation import validators
from crane_estimation.sensor_driver import (calibration_defaults,
                                            driver_schema, IMU_PITCH_SIGN, IMU_SLEW_SIGN,
                                            MODEL_PARAMETERS, NOT_AVAILABLE,
                                            OK as READING_OK, SensorDriverCore, SLOT_KIND,
                                            UNMEASURED_AXIS_VARIANCE)


def _variances(measured_index, variance):
    cov = [0.0] * 9
    for i in (0, 4, 8):
        cov[i] = UNMEASURED_AXIS_VARIANCE
    cov[measured_index] = variance
    return cov


def _not_available():
    cov = [0.0] * 9
    cov[0] = NOT_AVAILABLE
    return cov


class SensorDriverNode(Node):
    """ROS node ``sensor_driver`` (see module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('sensor_driver', **kwargs)
        self.diagnostics = NodeDiagnostics(self)
        # the model first: the calibration defaults are its crane.yaml sensors
        schema = driver_schema()
        model = declare_parameters(self, schema.select(MODEL_PARAMETERS))
        self.crane = load_parameters(model['crane_parameters'] or model['preset'])
        sensors = self.crane['sensors']
        settings = schema.select(MODEL_PARAMETERS, keep=False).with_defaults(
            calibration_defaults(sensors))
        self.params = declare_parameters(self, settings, on_change=self._on_change,
                                         check_all=validators.sensor_driver)
        self.core = SensorDriverCore.from_parameters(sensors, self.params.as_dict())
        self._not_available = _not_available()
        self._imu_messages = {}       # arm -> the reused Imu message
        self._imu_covariances = {}    # arm -> [gyro, accel] covariance lists it holds
        self._update_covariances()
        qos = sensor_qos()
        self._imu_publishers = {
            'lower_arm': self.create_publisher(Imu, 'imu/lower_arm', publisher_qos()),
            'upper_arm': self.create_publisher(Imu, 'imu/upper_arm', publisher_qos()),
        }
        self.pub_base = None
        self._ensure_base_publisher()
        self.sub_adc = create_view_subscription(self, AdcFrame, 'io/adc', self._on_adc, qos,
                                                on_undecodable=self.diagnostics.reject)
        self.srv_calibrate = self.create_service(Trigger, 'sensor_driver/calibrate',
                                                 self._on_calibrate)
        self._stamps = SourceRestartDetector(self.params['restart_tolerance'])
        self.frames = 0
        self.diagnostics.set_status(OK, 'waiting for io/adc')
        self.get_logger().info('sensor_driver up: wired %s' % ', '.join(
            '%s=%s' % (slot, channel) for slot, channel in self.core.channel_of.items()))

    # ------------------------------------------------------------------ parameters
    def _update_covariances(self):
        core = self.core
        self._cov = {}
        for slot in core.conversions:
            variance = core.noise_variance(slot)
            if slot == 'base_gyro':
                self._cov[slot] = _variances(8, variance)
            elif SLOT_KIND[slot] == 'gyro':
                self._cov[slot] = _variances(4, variance)
            else:
                self._cov[slot] = _variances(0, variance)

    def _ensure_base_publisher(self):
        if self.core.has_base_gyro and self.pub_base is None:
            self.pub_base = self.create_publisher(Imu, 'imu/base', publisher_qos())

    def _on_change(self, changed):
        try:
            self.core.apply(changed)
        except ValueError as error:  # cannot happen after check_all; keep the node alive
            self.get_logger().error('parameter change not applied: %s' % error)
            return
        if 'restart_tolerance' in changed:
            self._stamps.tolerance_s = changed['restart_tolerance']
        self._update_covariances()
        self._ensure_base_publisher()

    # ------------------------------------------------------------------ input
    def _on_adc(self, msg):
        stamp = msg.header.stamp
        stamp_ns = stamp.sec * 1000000000 + stamp.nanosec
        stamps = self._stamps
        last_ns = stamps.last_ns
        kind = stamps.classify(stamp_ns)
        if kind in (DUPLICATE, OUT_OF_ORDER):
            self.diagnostics.count('out_of_order_samples')
            self.diagnostics.reject('io/adc', 'stamp %d ns not after the previous %d ns'
                                    % (stamp_ns, last_ns))
            return
        if kind == RESTART:
            # the source started again (a replay, a restarted driver): new time base
            self.core.reset()
            self.diagnostics.count('source_restarts')
            self.get_logger().warn(stamps.describe_restart('io/adc'))
        try:
            readings, ignored = self.core.process(list(msg.channels), list(msg.counts))
        except ValueError as error:
            # a frame that cannot be decoded does not count as the newest sample
            stamps.last_ns = last_ns if kind != RESTART else None
            self.diagnostics.reject('io/adc', str(error))
            self.diagnostics.set_status(WARN, 'rejecting io/adc: %s' % error)
            return
        self.frames += 1
        if ignored:
            self.diagnostics.count('ignored_channels', len(ignored))
        problems = []
        for slot, reading in readings.items():
            if reading.status != READING_OK:
                self.diagnostics.count(reading.status + '_' + slot)
                if reading.status == 'saturated':
                    self.diagnostics.count('saturations')
                problems.append('%s %s' % (slot, reading.status))
        if self.pub_base is not None and 'base_gyro' in readings:
            self.pub_base.publish(self._imu(stamp, 'base', readings['base_gyro'], None))
        for arm, publisher in self._imu_publishers.items():
            publisher.publish(self._imu(stamp, arm, readings.get(arm + '_gyro'),
                                        readings.get(arm + '_accel')))
        if problems:
            self.diagnostics.set_status(WARN, 'not available: %s' % ', '.join(problems))
        else:
            self.diagnostics.set_status(OK, 'converting io/adc')
        self.diagnostics.set_value('frames', self.frames)

    def _imu(self, stamp, arm, gyro, accel):
        # One message per arm, reused (publish serialises it at once): only the stamp,
        # the two measured fields and - when they change - the covariances are set.
        msg = self._imu_messages.get(arm)
        if msg is None:
            msg = self._imu_messages[arm] = Imu()
            msg.orientation_covariance[0] = NOT_AVAILABLE
            self._imu_covariances[arm] = [None, None]
        covariances = self._imu_covariances[arm]
        msg.header.stamp = stamp
        msg.header.frame_id = self.params['frame_id.' + arm]
        if gyro is not None and gyro.status == READING_OK:
            rate = gyro.value
            cov = self._cov['base_gyro' if arm == 'base' else arm + '_gyro']
        else:
            rate = 0.0
            cov = self._not_available
        if arm == 'base':
            msg.angular_velocity.z = IMU_SLEW_SIGN * rate
        else:
            msg.angular_velocity.y = IMU_PITCH_SIGN * rate
        if cov is not covariances[0]:
            msg.angular_velocity_covariance = covariances[0] = cov
        if accel is not None and accel.status == READING_OK:
            msg.linear_acceleration.x = accel.value
            cov = self._cov[arm + '_accel']
        else:
            msg.linear_acceleration.x = 0.0
            cov = self._not_available
        if cov is not covariances[1]:
            msg.linear_acceleration_covariance = covariances[1] = cov
        return msg

    # ------------------------------------------------------------------ calibration
    def _on_calibrate(self, request, response):
        try:
            offsets = self.core.calibrate()
        except ValueError as error:
            response.success = False
            response.message = 'calibration refused: %s' % error
            self.get_logger().warn(response.message)
            return response
        results = self.set_parameters([Parameter(name, value=float(value))
                                       for name, value in offsets.items()])
        failed = [r.reason for r in results if not r.successful]
        if failed:
            response.success = False
            response.message = 'calibration offsets rejected: %s' % '; '.join(failed)
        else:
            response.success = True
            response.message = 'zero-rate offsets set: %s (ros2 param dump saves them)' % (
                ', '.join('%s=%.5f V' % item for item in sorted(offsets.items())))
        self.get_logger().info(response.message)
        return response


#: the node's executor loop (EventsExecutor by default), kept under its old name
spin_node = run_node


def main(args=None):
    """Run the sensor_driver node."""
    spin_node(lambda: SensorDriverNode(), args=args)


if __name__ == '__main__':
    main()
