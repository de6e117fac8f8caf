"""Base gyro over ROS: io/adc with a base gyro -> sensor_driver -> imu/base -> estimator.

Both nodes run as processes, the driver with ``channels.base_gyro: gyro_base``; the
test node plays the plant: it publishes ``io/adc`` frames (10 ms stamps) whose
``gyro_base`` count encodes a known slew rate (Table 5.1: V = offset + 25 mV/(deg/s) *
rate, eq. 5.1 inverse), with both arms at rest, and waits for the ``joint_states`` of
each frame before it sends the next (no sample is lost or paired late).  Priming frames
at zero rate until ``base_joint`` comes through (the driver's ``base_gyro.offset_v`` is
the voltage of the zero-rate count, as the standstill calibration sets it, so they read
exactly 0 and leave the base at ``base.initial_angle``), then +12 deg/s for 1.5 s, then
-5 deg/s for 1.5 s.

Bounds (derived, not fitted):

* ADC quantisation: one count is 20/65535 V = 0.0122 deg/s of gyro, and the driver's
  conversion is exact apart from it, so the published rate is within half a count,
  ``Q = 0.0061 deg/s``, of the true rate (after the low-pass: its residue of the rate
  step, ``(1 - dt/tau)^n |step|``, 0.9^150 * 17 deg/s = 2.4e-6 deg/s at the end of
  the second phase, is added to the bound).
* The estimator integrates the raw rate (``kalman_gyro_input: raw``) with dt = the
  stamp difference (10 ms), so over a phase of duration T the angle changes by exactly
  ``rate_measured * T`` (to rounding, 1e-12 rad) and by ``rate_true * T`` within
  ``Q * T`` (0.009 deg over 1.5 s).
"""

import math

from crane_msgs.msg import AdcFrame
import pytest
from sensor_msgs.msg import Imu, JointState

from crane_common.qos import sensor_qos
from crane_estimation import adc
from crane_estimation.sensor_driver import (IMU_SLEW_SIGN, NOT_AVAILABLE,
                                            UNMEASURED_AXIS_VARIANCE)

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

DEG = math.pi / 180.0
CHANNELS = ['gyro_base', 'gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm',
            'accel_upper_arm']
DT_NS = 10_000_000
PHASES = ((12.0, 150), (-5.0, 150))       # base rate [deg/s], number of 10 ms frames
INITIAL_ANGLE = 0.3                       # base.initial_angle [rad]
TAU_S = 0.1                               # base.tau (default)
HALF_COUNT_DEG_S = 0.5 * adc.VOLTS_PER_COUNT / 0.025    # Q, Table 5.1 sensitivity
GYRO_NOISE_RAD_S = 0.35 * DEG             # crane.yaml sensors.noise gyro_base
#: base_gyro.offset_v: the voltage of the count nearest 2.5 V (Table 5.1), as a standstill
#: calibration would set it, so that zero rate reads exactly 0
ZERO_RATE_V = adc.counts_to_volts(adc.volts_to_counts(2.5))


def frame_counts(base_rate_deg_s):
    """Return the counts of CHANNELS: the base slewing at ``base_rate_deg_s``, arms at rest.

    Lower arm at 45 deg, upper arm absolute 0 deg (accelerometers 0.707 g and 0 g), arm
    gyros at their zero-rate output.
    """
    volts = [ZERO_RATE_V + 0.025 * base_rate_deg_s, 2.5, 2.5,
             1.5 + 0.5 * math.sin(45.0 * DEG), 1.5]
    return [adc.volts_to_counts(v) for v in volts]


def measured_rate_rad_s(count):
    """Return the base rate the driver converts ``count`` to (eq. 5.1, Table 5.1) [rad/s]."""
    return (adc.counts_to_volts(count) - ZERO_RATE_V) / 0.025 * DEG


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_base_gyro_imu_base_and_integrated_base_joint(ros_graph):
    graph = ros_graph
    driver = graph.start('crane_estimation', 'sensor_driver',
                         parameters={'channels.base_gyro': 'gyro_base',
                                     'base_gyro.offset_v': ZERO_RATE_V})
    estimator = graph.start('crane_estimation', 'estimator', parameters={
        'base.initial_angle': INITIAL_ANGLE, 'sync_tolerance': 0.5})
    imu_base = graph.collect(Imu, 'imu/base', sensor_qos())
    joints = graph.collect(JointState, 'joint_states', sensor_qos())
    pub = graph.publisher(AdcFrame, 'io/adc', sensor_qos())
    graph.wait_for_node('sensor_driver', 30.0)
    graph.wait_for_node('estimator', 30.0)
    graph.wait_for_subscribers(pub)
    # the driver's imu/base writer matched by the test node and by the estimator
    graph.spin_until(lambda: imu_base.subscription.get_publisher_count() > 0
                     and graph.node.count_subscribers('imu/base') >= 2
                     and graph.node.count_subscribers('imu/upper_arm') >= 1
                     and joints.subscription.get_publisher_count() > 0, 30.0,
                     'the driver and the estimator to be connected')

    stamp_ns = [5_000_000_000]
    sent = {}                              # stamp -> base gyro count

    def send(rate_deg_s, timeout):
        stamp_ns[0] += DT_NS
        counts = frame_counts(rate_deg_s)
        msg = AdcFrame(channels=list(CHANNELS), counts=counts)
        msg.header.stamp.sec = stamp_ns[0] // 1_000_000_000
        msg.header.stamp.nanosec = stamp_ns[0] % 1_000_000_000
        sent[stamp_ns[0]] = counts[0]
        pub.publish(msg)
        stamp = stamp_ns[0]
        graph.spin_until(lambda: joints.messages and _ns(joints.last.header.stamp) == stamp
                         and imu_base.messages and _ns(imu_base.last.header.stamp) == stamp,
                         timeout, 'joint_states and imu/base of frame %d' % stamp)

    # DDS discovery is not symmetric in time: until one frame went through the whole
    # chain with the base in it, a frame unanswered within 1 s is followed by the next.
    # These priming frames read exactly 0 deg/s (offset_v = their count's voltage), so
    # however many of them the estimator integrated, the base is at INITIAL_ANGLE after.
    for attempt in range(20):
        try:
            send(0.0, 1.0)
        except AssertionError:
            print('frame %d: no answer within 1 s' % stamp_ns[0])
            continue
        if 'base_joint' in joints.last.name:
            break
    else:
        raise AssertionError('no joint_states with base_joint after 20 frames\n%s'
                             % graph.logs())
    primed_ns = stamp_ns[0]
    for rate_deg_s, frames in PHASES:
        for _ in range(frames):
            send(rate_deg_s, 10.0)
    assert driver.alive() and estimator.alive()
    print('%d priming frame(s)' % ((primed_ns - min(sent)) // DT_NS + 1))
    after_start = sorted(s for s in sent if s >= primed_ns)

    # --- imu/base as the driver publishes it (one per frame, stamped with the frame)
    base_msgs = {_ns(m.header.stamp): m for m in imu_base.messages}
    assert set(after_start) <= set(base_msgs), 'frames without imu/base'
    for stamp, msg in base_msgs.items():
        assert msg.header.frame_id == 'base_imu'
        assert msg.orientation_covariance[0] == NOT_AVAILABLE
        assert msg.linear_acceleration_covariance[0] == NOT_AVAILABLE
        assert msg.linear_acceleration.x == 0.0
        cov = msg.angular_velocity_covariance
        assert cov[8] == pytest.approx(GYRO_NOISE_RAD_S ** 2, rel=1e-9)
        assert cov[0] == UNMEASURED_AXIS_VARIANCE and cov[4] == UNMEASURED_AXIS_VARIANCE
        assert msg.angular_velocity.x == 0.0 and msg.angular_velocity.y == 0.0
        # angular_velocity.z = -theta1_dot (ERRATA 6): the conversion of the count
        rate = IMU_SLEW_SIGN * msg.angular_velocity.z
        assert rate == pytest.approx(measured_rate_rad_s(sent[stamp]), abs=1e-12)
    assert measured_rate_rad_s(frame_counts(0.0)[0]) == 0.0
    for rate_deg_s, _ in PHASES:
        count = frame_counts(rate_deg_s)[0]
        error = measured_rate_rad_s(count) / DEG - rate_deg_s
        print('base %+.1f deg/s: count %d reads %+.5f deg/s (error %+.5f, Q %.5f)' % (
            rate_deg_s, count, measured_rate_rad_s(count) / DEG, error, HALF_COUNT_DEG_S))
        assert abs(error) <= HALF_COUNT_DEG_S

    # --- base_joint in joint_states: every frame from the priming end on, in order
    by_stamp = {_ns(m.header.stamp): m for m in joints.messages}
    assert sorted(s for s in by_stamp if s >= primed_ns) == after_start
    base = {}
    for stamp in after_start:
        msg = by_stamp[stamp]
        assert 'base_joint' in msg.name, 'base_joint missing at %d' % stamp
        i = list(msg.name).index('base_joint')
        base[stamp] = (msg.position[i], msg.velocity[i])
    # the arms are estimated alongside (after the warm-up)
    assert list(by_stamp[after_start[-1]].name) == ['base_joint', 'lower_arm_joint',
                                                    'upper_arm_joint']
    assert base[primed_ns] == (INITIAL_ANGLE, 0.0)
    phase_end = primed_ns
    previous_rate = 0.0
    for rate_deg_s, frames in PHASES:
        phase_start, phase_end = phase_end, phase_end + frames * DT_NS
        duration_s = frames * DT_NS * 1e-9
        measured = measured_rate_rad_s(frame_counts(rate_deg_s)[0])
        change = base[phase_end][0] - base[phase_start][0]
        error_deg = change / DEG - rate_deg_s * duration_s
        bound_deg = HALF_COUNT_DEG_S * duration_s
        print('base %+.1f deg/s for %.2f s: angle change %+.5f deg (true %+.5f, error '
              '%+.6f, bound %.6f deg)' % (rate_deg_s, duration_s, change / DEG,
                                          rate_deg_s * duration_s, error_deg, bound_deg))
        # integrated: the converted rate times the stamp differences
        assert change == pytest.approx(measured * duration_s, abs=1e-12)
        assert abs(error_deg) <= bound_deg + 1e-12
        # published rate at the end of the phase: low-pass (tau 0.1 s) of the raw rate
        residue = abs(rate_deg_s - previous_rate) * (1.0 - 0.01 / TAU_S) ** frames
        rate_error = base[phase_end][1] / DEG - rate_deg_s
        print('  published rate at its end %+.5f deg/s (error %+.6f, bound %.6f)' % (
            base[phase_end][1] / DEG, rate_error, HALF_COUNT_DEG_S + residue))
        assert abs(rate_error) <= HALF_COUNT_DEG_S + residue + 1e-12
        previous_rate = rate_deg_s
    assert phase_end == after_start[-1]
    # the whole run: initial angle + integral of the true rate, within Q times its time
    true_end = INITIAL_ANGLE + sum(r * DEG * n * DT_NS * 1e-9 for r, n in PHASES)
    integration_s = sum(n for _, n in PHASES) * DT_NS * 1e-9
    total_error_deg = (base[phase_end][0] - true_end) / DEG
    print('base angle at the end %.5f deg (true %.5f, error %+.6f, bound %.6f deg)' % (
        base[phase_end][0] / DEG, true_end / DEG, total_error_deg,
        HALF_COUNT_DEG_S * integration_s))
    assert abs(total_error_deg) <= HALF_COUNT_DEG_S * integration_s + 1e-12
