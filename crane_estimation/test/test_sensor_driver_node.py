"""Node tests of ``sensor_driver``: synthetic io/adc frames from the test node -> imu/*."""

import math

from crane_msgs.msg import AdcFrame
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from crane_common.qos import sensor_qos
from crane_estimation import adc
from crane_estimation.sensor_driver import IMU_PITCH_SIGN

pytestmark = pytest.mark.ros

CHANNELS = ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm', 'accel_upper_arm']
G_N = 9.80665
LSB_V = adc.VOLTS_PER_COUNT
GYRO_LSB_RAD_S = math.radians(LSB_V / 0.025)      # 1 count of a gyro [rad/s]
ACCEL_LSB_M_S2 = LSB_V / 0.5 * G_N                 # 1 count of an accelerometer [m/s^2]


def counts_for(lower_rate_deg_s, upper_rate_deg_s, lower_g, upper_g, gyro_offset_v=2.5):
    """Return the counts of the four lab channels for known physical values (Tables 5.1/5.2)."""
    volts = [gyro_offset_v + 0.025 * lower_rate_deg_s, gyro_offset_v + 0.025 * upper_rate_deg_s,
             1.5 + 0.5 * lower_g, 1.5 + 0.5 * upper_g]
    return [adc.volts_to_counts(v) for v in volts]


class DriverHarness:
    """Publishes io/adc frames and waits for the imu/* answers of each."""

    def __init__(self, ros_graph, parameters=None):
        self.graph = ros_graph
        self.process = ros_graph.start('crane_estimation', 'sensor_driver',
                                       parameters=parameters or {})
        self.lower = ros_graph.collect(Imu, 'imu/lower_arm', sensor_qos())
        self.upper = ros_graph.collect(Imu, 'imu/upper_arm', sensor_qos())
        self.diagnostics = ros_graph.collect(DiagnosticArray, '/diagnostics', 10)
        self.pub = ros_graph.publisher(AdcFrame, 'io/adc', sensor_qos())
        ros_graph.wait_for_subscribers(self.pub)
        ros_graph.wait_for_node('sensor_driver')
        # both directions matched from this side (the answers come on imu/*)
        ros_graph.spin_until(lambda: self.lower.subscription.get_publisher_count() > 0
                             and self.upper.subscription.get_publisher_count() > 0, 20.0,
                             'the imu publishers of the driver')
        self.stamp_ns = 1_000_000_000
        self._answered = False

    def frame(self, counts, channels=CHANNELS, stamp_ns=None):
        """Return an AdcFrame (next 10 ms stamp unless given)."""
        if stamp_ns is None:
            self.stamp_ns += 10_000_000
            stamp_ns = self.stamp_ns
        msg = AdcFrame(channels=list(channels), counts=list(counts))
        msg.header.stamp.sec = stamp_ns // 1_000_000_000
        msg.header.stamp.nanosec = stamp_ns % 1_000_000_000
        return msg

    def send(self, counts, channels=CHANNELS):
        """Publish one valid frame, wait for both Imu answers, return (lower, upper)."""
        n = len(self.upper)
        msg = self.frame(counts, channels)
        self.pub.publish(msg)
        # The first frame can go before the driver's side of the match is complete (DDS
        # discovery is not symmetric in time): until one frame is answered, a frame
        # without an answer in 1 s is sent again with the next stamp.
        for attempt in range(1 if self._answered else 10):
            try:
                self.graph.spin_until(lambda: len(self.upper) > n and len(self.lower) > n,
                                      10.0 if self._answered else 1.0,
                                      'imu answers of frame %d' % self.stamp_ns)
                break
            except AssertionError:
                if self._answered or attempt == 9:
                    raise
                msg = self.frame(counts, channels)
                self.pub.publish(msg)
        self._answered = True
        assert self.upper.last.header.stamp == msg.header.stamp
        return self.lower.last, self.upper.last

    def counter(self, key):
        """Return the newest value of diagnostics counter ``key`` (None if not reported)."""
        for array in reversed(self.diagnostics.messages):
            for status in array.status:
                if status.name.endswith('sensor_driver'):
                    for kv in status.values:
                        if kv.key == key:
                            return int(kv.value)
        return None


def _no_nan(msg):
    values = [msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z,
              msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z]
    values += list(msg.angular_velocity_covariance) + list(msg.linear_acceleration_covariance)
    return all(math.isfinite(v) for v in values)


def test_known_counts_convert_within_one_lsb(ros_graph):
    h = DriverHarness(ros_graph)
    lower, upper = h.send(counts_for(8.0, -3.0, math.sin(math.radians(45.0)), -0.25))
    # absolute pitch rates: angular_velocity.y = -rate (raising is a rotation about -y)
    assert IMU_PITCH_SIGN == -1.0
    assert abs(lower.angular_velocity.y - (-math.radians(8.0))) <= GYRO_LSB_RAD_S
    assert abs(upper.angular_velocity.y - math.radians(3.0)) <= GYRO_LSB_RAD_S
    assert abs(lower.linear_acceleration.x - math.sin(math.radians(45.0)) * G_N) \
        <= ACCEL_LSB_M_S2
    assert abs(upper.linear_acceleration.x - (-0.25 * G_N)) <= ACCEL_LSB_M_S2
    for msg, frame in ((lower, 'lower_arm_imu'), (upper, 'upper_arm_imu')):
        assert msg.header.frame_id == frame
        assert msg.orientation_covariance[0] == -1.0
        assert msg.angular_velocity.x == 0.0 and msg.angular_velocity.z == 0.0
        # covariance of the measured axes from the noise stds of crane.yaml
        gyro_cov = msg.angular_velocity_covariance
        assert gyro_cov[4] == pytest.approx(math.radians(0.35) ** 2)
        assert gyro_cov[0] > 1.0 and gyro_cov[8] > 1.0       # unmeasured axes
        assert msg.linear_acceleration_covariance[0] == pytest.approx(
            (0.016 if frame.startswith('lower') else 0.037) ** 2 * G_N ** 2)
        assert _no_nan(msg)


def test_rails_are_flagged_not_converted(ros_graph):
    h = DriverHarness(ros_graph)
    counts = counts_for(1.0, 1.0, 0.5, 0.5)
    counts[0] = 32767          # lower gyro at +10 V
    counts[3] = -32768         # upper accelerometer at -10 V
    lower, upper = h.send(counts)
    assert lower.angular_velocity_covariance[0] == -1.0 and lower.angular_velocity.y == 0.0
    assert upper.linear_acceleration_covariance[0] == -1.0
    assert upper.linear_acceleration.x == 0.0
    # the healthy channels of the same frame are converted
    assert lower.linear_acceleration_covariance[0] != -1.0
    assert lower.linear_acceleration.x == pytest.approx(0.5 * G_N, abs=ACCEL_LSB_M_S2)
    assert upper.angular_velocity_covariance[0] != -1.0
    assert _no_nan(lower) and _no_nan(upper)
    counts[3] = -32767         # -10 V rounding to -32767 is a rail as well
    _, upper = h.send(counts)
    assert upper.linear_acceleration_covariance[0] == -1.0
    ros_graph.spin_until(lambda: (h.counter('saturations') or 0) >= 3, 5.0,
                         'diagnostics counting 3 saturations')


@pytest.mark.parametrize('channels, counts, what', [
    (CHANNELS[:3], [0, 0, 0, 0], 'length mismatch'),
    (CHANNELS + ['gyro_mystery'], [0, 0, 0, 0, 0], 'unknown channel'),
    (['gyro_lower_arm', 'gyro_lower_arm', 'accel_lower_arm', 'accel_upper_arm'],
     [0, 0, 0, 0], 'duplicate channel'),
])
def test_malformed_frames_rejected_node_alive(ros_graph, channels, counts, what):
    h = DriverHarness(ros_graph)
    before = len(h.upper)
    h.pub.publish(h.frame(counts, channels))
    lower, upper = h.send(counts_for(0.0, 0.0, 0.0, 0.0))     # later, valid frame
    assert len(h.upper) == before + 1, 'the %s frame produced output' % what
    assert h.process.alive()
    ros_graph.spin_until(lambda: (h.counter('rejected_io_adc') or 0) >= 1, 5.0,
                         'the rejection counted in diagnostics')


def test_stamp_going_backwards_rejected(ros_graph):
    h = DriverHarness(ros_graph)
    h.send(counts_for(0.0, 0.0, 0.0, 0.0))
    before = len(h.upper)
    h.pub.publish(h.frame(counts_for(0.0, 0.0, 0.0, 0.0), stamp_ns=h.stamp_ns - 5_000_000))
    h.send(counts_for(0.0, 0.0, 0.0, 0.0))
    assert len(h.upper) == before + 1


def test_unknown_channels_ignored_when_not_strict(ros_graph):
    h = DriverHarness(ros_graph, {'strict_channels': False})
    lower, _ = h.send(counts_for(2.0, 0.0, 0.0, 0.0) + [1234], CHANNELS + ['pot_winch'])
    assert abs(lower.angular_velocity.y + math.radians(2.0)) <= GYRO_LSB_RAD_S


def test_parameter_changes_and_rejections(ros_graph):
    h = DriverHarness(ros_graph)
    counts = counts_for(4.0, 0.0, 0.0, 0.0)
    lower, _ = h.send(counts)
    assert abs(lower.angular_velocity.y + math.radians(4.0)) <= GYRO_LSB_RAD_S
    # a recalibrated offset and a reversed mounting take effect on the next frame
    results = ros_graph.set_parameters('sensor_driver', {
        'lower_arm_gyro.offset_v': 2.6, 'lower_arm_gyro.axis_sign': -1.0})
    assert all(r.successful for r in results), [r.reason for r in results]
    lower, _ = h.send(counts)
    volts = adc.counts_to_volts(counts[0])
    expected_rate = -math.radians((volts - 2.6) / 0.025)
    assert lower.angular_velocity.y == pytest.approx(IMU_PITCH_SIGN * expected_rate, abs=1e-12)
    for values, fragment in (
            ({'lower_arm_gyro.axis_sign': 0.5}, 'axis_sign'),
            ({'upper_arm_accel.sensitivity_v_per_g': float('nan')}, 'nan'),
            ({'lower_arm_gyro.offset_v': 20.0}, 'offset_v'),
            ({'channels.upper_arm_gyro': 'gyro_lower_arm'}, 'mapped to both'),
            ({'lower_arm_gyro.noise_std_rad_s': -1.0}, 'noise_std_rad_s')):
        results = ros_graph.set_parameters('sensor_driver', values)
        assert not results[0].successful, values
        assert fragment in results[0].reason, results[0].reason
    got = ros_graph.get_parameters('sensor_driver', ['lower_arm_gyro.offset_v',
                                                     'lower_arm_gyro.axis_sign'])
    assert got == {'lower_arm_gyro.offset_v': 2.6, 'lower_arm_gyro.axis_sign': -1.0}


def test_calibration_service(ros_graph):
    h = DriverHarness(ros_graph, {'calibration.samples': 50})
    response = ros_graph.call_service(Trigger, 'sensor_driver/calibrate', Trigger.Request())
    assert not response.success and 'only 0 of 50 samples' in response.message
    still = counts_for(0.4, -0.2, 0.7, -0.3)          # zero-rate outputs off the data sheet
    for k in range(60):
        jitter = (k % 3) - 1                           # +-1 count of noise
        h.send([still[0] + jitter, still[1] - jitter, still[2], still[3]])
    response = ros_graph.call_service(Trigger, 'sensor_driver/calibrate', Trigger.Request())
    assert response.success, response.message
    offsets = ros_graph.get_parameters('sensor_driver', ['lower_arm_gyro.offset_v',
                                                         'upper_arm_gyro.offset_v'])
    assert offsets['lower_arm_gyro.offset_v'] == pytest.approx(
        adc.counts_to_volts(still[0]), abs=LSB_V)
    assert offsets['upper_arm_gyro.offset_v'] == pytest.approx(
        adc.counts_to_volts(still[1]), abs=LSB_V)
    lower, upper = h.send(still)
    assert abs(lower.angular_velocity.y) <= GYRO_LSB_RAD_S
    assert abs(upper.angular_velocity.y) <= GYRO_LSB_RAD_S
    # a moving crane (accelerometer drifting) is refused with the reason
    for k in range(60):
        h.send(counts_for(0.4, -0.2, 0.5 + 0.005 * k, -0.3))
    response = ros_graph.call_service(Trigger, 'sensor_driver/calibrate', Trigger.Request())
    assert not response.success and 'drift' in response.message, response.message


def test_starts_with_its_schema_defaults_in_namespace(ros_graph):
    ros_graph.start('crane_estimation', 'sensor_driver', namespace='/crane')
    got = ros_graph.get_parameters('/crane/sensor_driver', [
        'channels.lower_arm_gyro', 'lower_arm_gyro.offset_v', 'calibration.samples'])
    assert got == {'channels.lower_arm_gyro': 'gyro_lower_arm',
                   'lower_arm_gyro.offset_v': 2.5, 'calibration.samples': 200}
