"""Node tests of ``estimator``: synthetic imu/* pairs from the test node -> joint_states.

Every numeric check compares the node with an in-process
:class:`crane_estimation.estimator.EstimatorCore` fed the same samples (same numbers by
construction), and with the known signals.
"""

import math
import time

from crane_msgs.msg import EstimatorState
import pytest
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from crane_common.qos import sensor_qos
from crane_estimation.estimator import EstimatorCore
from crane_estimation.estimator_parameters import estimator_defaults
from crane_estimation.sensor_driver import (IMU_PITCH_SIGN, NOT_AVAILABLE,
                                            UNMEASURED_AXIS_VARIANCE)

pytestmark = pytest.mark.ros

G = 9.81
DEG = math.pi / 180.0
DT_NS = 10_000_000


def imu(stamp_ns, rate_rad_s, force_m_s2):
    """Return an Imu as the sensor_driver publishes it (None = saturated / missing)."""
    msg = Imu()
    msg.header.stamp.sec = stamp_ns // 1_000_000_000
    msg.header.stamp.nanosec = stamp_ns % 1_000_000_000
    msg.orientation_covariance[0] = NOT_AVAILABLE
    cov = [UNMEASURED_AXIS_VARIANCE, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0,
           UNMEASURED_AXIS_VARIANCE]
    if rate_rad_s is None:
        msg.angular_velocity_covariance[0] = NOT_AVAILABLE
    else:
        msg.angular_velocity.y = IMU_PITCH_SIGN * rate_rad_s
        msg.angular_velocity_covariance = cov
    if force_m_s2 is None:
        msg.linear_acceleration_covariance[0] = NOT_AVAILABLE
    else:
        msg.linear_acceleration.x = force_m_s2
        msg.linear_acceleration_covariance = [0.02] + cov[1:]
    return msg


class EstimatorHarness:
    """Feeds imu pairs to the node and to a reference core; collects the outputs."""

    def __init__(self, ros_graph, parameters=None):
        self.graph = ros_graph
        # a generous pairing tolerance: a loaded test machine must not split the pairs
        # these tests compare exactly (test_missing_partner_... tests the flush itself)
        # and no warmup hold (test_standstill_joint_states_and_stamps tests it)
        parameters = dict({'sync_tolerance': 0.5, 'warmup': 0.0}, **(parameters or {}))
        self.process = ros_graph.start('crane_estimation', 'estimator',
                                       parameters=parameters)
        self.joints = ros_graph.collect(JointState, 'joint_states', sensor_qos())
        self.state = ros_graph.collect(EstimatorState, 'estimator/state', sensor_qos())
        self.pub_lower = ros_graph.publisher(Imu, 'imu/lower_arm', sensor_qos())
        self.pub_upper = ros_graph.publisher(Imu, 'imu/upper_arm', sensor_qos())
        ros_graph.wait_for_subscribers(self.pub_lower)
        ros_graph.wait_for_subscribers(self.pub_upper)
        ros_graph.wait_for_node('estimator')
        # Our readers seeing the node's writers does not mean its writers see our readers
        # yet (each side matches on the other's announcement): the answer to a sample sent
        # in between is lost (VOLATILE), and send() waits for it.  Let the writer side
        # match too.
        ros_graph.spin_until(lambda: self.joints.subscription.get_publisher_count() > 0
                             and self.state.subscription.get_publisher_count() > 0,
                             10.0, "the estimator's joint_states and estimator/state writers")
        ros_graph.spin_for(0.5)
        self.reference = EstimatorCore(parameters and {
            k: v for k, v in parameters.items() if k != 'preset'})
        self.stamp_ns = 50_000_000_000

    def send(self, lower, upper, wait=True):
        """Publish one sample: lower/upper = (rate [rad/s] | None, force [m/s^2] | None)."""
        self.stamp_ns += DT_NS
        n = len(self.state)
        self.pub_lower.publish(imu(self.stamp_ns, *lower))
        self.pub_upper.publish(imu(self.stamp_ns, *upper))
        expected = self.reference.step(self.stamp_ns * 1e-9, lower[0], lower[1], upper[0],
                                       upper[1])
        if wait:
            self.graph.spin_until(lambda: len(self.state) > n
                                  and _ns(self.state.last.header.stamp) == self.stamp_ns,
                                  10.0, 'estimator/state of sample %d' % self.stamp_ns)
        return expected

    def spin_joint_states_up_to(self, stamp_ns):
        """Spin a little so that joint_states up to ``stamp_ns`` have arrived."""
        self.graph.spin_for(0.1)
        return [m for m in self.joints.messages if _ns(m.header.stamp) <= stamp_ns]


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def still(theta2_deg=45.0, theta3_deg=-45.0, bias_deg_s=0.5):
    """Return ((rate, force) lower, (rate, force) upper) of a crane at rest."""
    upper_abs = (theta2_deg + theta3_deg) * DEG
    return ((bias_deg_s * DEG, G * math.sin(theta2_deg * DEG)),
            (bias_deg_s * DEG, G * math.sin(upper_abs)))


def assert_matches(state, expected):
    """Assert that the node's estimator/state equals the reference core's output."""
    fields = EstimatorCore.state_fields(expected)
    for key in ('angle', 'rate', 'gyro_bias', 'angle_variance', 'bias_variance',
                'innovation', 'accel_angle'):
        assert list(getattr(state, key)) == pytest.approx(fields[key], rel=1e-12, abs=1e-15), key
    assert list(state.sensor_ok) == fields['sensor_ok']


def test_standstill_joint_states_and_stamps(ros_graph):
    h = EstimatorHarness(ros_graph, {'warmup': 0.5})
    lower, upper = still(50.0, -30.0)
    warmup_samples = 50
    for k in range(warmup_samples + 20):
        expected = h.send(lower, upper)
        assert_matches(h.state.last, expected)
        if k == warmup_samples - 1:
            # the arm joints are withheld while the filters converge (warmup): empty
            # messages mark the samples
            h.spin_joint_states_up_to(h.stamp_ns)
            assert h.joints.messages and all(not m.name for m in h.joints.messages)
    ros_graph.spin_until(lambda: h.joints.messages and _ns(h.joints.last.header.stamp)
                         == h.stamp_ns, 5.0, 'joint_states of the last sample')
    js = h.joints.last
    assert list(js.name) == ['lower_arm_joint', 'upper_arm_joint']   # no base gyro
    # theta3 is relative: absolute upper (20 deg) minus lower (50 deg) (ERRATA 46); within
    # 0.1 deg: the 0.5 deg/s gyro bias is not fully learnt yet (P0 bias (2 deg/s)^2)
    assert js.position[0] == pytest.approx(50.0 * DEG, abs=0.1 * DEG)
    assert js.position[1] == pytest.approx(-30.0 * DEG, abs=0.1 * DEG)
    assert list(js.position) == pytest.approx(list(expected.positions), rel=1e-12)
    assert list(js.velocity) == pytest.approx(list(expected.velocities), rel=1e-12)
    assert all(math.isfinite(v) for v in list(js.position) + list(js.velocity))
    assert list(h.state.last.joints) == ['lower_arm_joint', 'upper_arm_joint']


def test_parameter_changes_take_effect_without_reset(ros_graph):
    h = EstimatorHarness(ros_graph)
    lower, upper = still()
    for _ in range(10):
        h.send(lower, upper)
    changes = {'lower_arm.tau': 0.5, 'lower_arm.rate_tau': 0.5,
               'upper_arm.measurement_variance': 1e-2,
               'lower_arm.process_noise': [1e-6, 1e-6], 'lowpass_gain': 1.0,
               'kalman_gyro_input': 'lowpass', 'sensor_timeout': 0.2}
    results = ros_graph.set_parameters('estimator', changes)
    assert all(r.successful for r in results), [r.reason for r in results]
    h.reference.apply(changes)
    moving = ((3.0 * DEG, lower[1]), (-2.0 * DEG, upper[1]))   # a gyro step
    for k in range(10):
        expected = h.send(*moving)
        assert_matches(h.state.last, expected)
    # no reset: the node equals a reference that was *not* reset, and differs from one
    # that was (the bias learnt before the change is still there)
    fresh = EstimatorCore(dict(changes))
    for k in range(10):
        fresh_out = fresh.step((h.stamp_ns - (9 - k) * DT_NS) * 1e-9, moving[0][0],
                               moving[0][1], moving[1][0], moving[1][1])
    assert abs(h.state.last.gyro_bias[0] - fresh_out.estimate.lower.bias_rad_s) > 1e-4
    # the rate_tau change is visible: after 10 samples the lower rate is far from the step
    assert h.state.last.rate[0] < 0.5 * 3.0 * DEG


@pytest.mark.parametrize('values, fragment', [
    ({'lower_arm.tau': 0.0}, '> 0'),
    ({'upper_arm.tau': -0.1}, 'tau'),
    ({'lower_arm.measurement_variance': -1.0}, 'measurement_variance'),
    ({'lower_arm.measurement_variance': float('nan')}, 'nan'),
    ({'upper_arm.process_noise': [1e-8, -1e-8]}, 'process_noise'),
    ({'upper_arm.process_noise': [1e-8, 1e-8, 1e-8]}, '2 elements'),
    ({'kalman_gyro_input': 'median'}, "one of 'raw', 'lowpass'"),
    ({'sensor_timeout': 0.0}, '> 0'),
])
def test_invalid_parameters_rejected_with_reason(ros_graph, values, fragment):
    h = EstimatorHarness(ros_graph)
    name = next(iter(values))
    before = ros_graph.get_parameters('estimator', [name])
    results = ros_graph.set_parameters('estimator', values)
    assert not results[0].successful
    assert fragment in results[0].reason.lower(), results[0].reason
    assert ros_graph.get_parameters('estimator', [name]) == before
    h.send(*still())                       # still alive and estimating
    assert h.process.alive()


def test_reset_service_reinitialises(ros_graph):
    h = EstimatorHarness(ros_graph)
    lower, upper = still(bias_deg_s=2.0)
    for _ in range(30):
        h.send(lower, upper)
    assert h.state.last.gyro_bias[0] != 0.0
    response = ros_graph.call_service(Trigger, 'estimator/reset', Trigger.Request())
    assert response.success
    h.reference.reset()
    expected = h.send(lower, upper)
    assert_matches(h.state.last, expected)
    state = h.state.last
    # re-initialised: angle = this sample's tilt, bias 0, P0 = initial_covariance
    # (propagated one step)
    assert list(state.angle) == pytest.approx([45.0 * DEG, 0.0], abs=1e-12)
    assert list(state.gyro_bias) == [0.0, 0.0]
    assert state.bias_variance[0] == pytest.approx(estimator_defaults()['initial_covariance'][1],
                                                   rel=1e-3)


def test_sensor_timeout_stops_joint_states(ros_graph):
    h = EstimatorHarness(ros_graph, {'sensor_timeout': 0.1})
    lower, upper = still()
    for _ in range(5):
        h.send(lower, upper)
    saturated_from = h.stamp_ns + DT_NS
    variances = []
    for _ in range(25):                    # lower accelerometer saturated for 250 ms
        expected = h.send((lower[0], None), upper)
        assert_matches(h.state.last, expected)
        variances.append(h.state.last.angle_variance[0])
    # predict only: the covariance grows; after 100 ms the arm is reported not ok
    assert all(b > a for a, b in zip(variances, variances[1:]))
    assert list(h.state.last.sensor_ok) == [False, True]
    got = h.spin_joint_states_up_to(h.stamp_ns)
    timeout_ns = saturated_from - DT_NS + 100_000_000
    late = [m for m in got if _ns(m.header.stamp) > timeout_ns]
    # (the sample exactly at the timeout may go either way)
    early = [m for m in got if saturated_from <= _ns(m.header.stamp) < timeout_ns - DT_NS // 2]
    assert early and all(list(m.name) == ['lower_arm_joint', 'upper_arm_joint']
                         for m in early)
    # after the timeout every sample still gets a joint_states, with no joint in it
    assert late and all(list(m.name) == [] and list(m.position) == [] for m in late), \
        'joints published after the sensor timeout (timeout at %d ns): %s' % (
            timeout_ns, [(_ns(m.header.stamp), list(m.name)) for m in late])
    # the sensor comes back: joint_states resume at once
    h.send(lower, upper)
    ros_graph.spin_until(lambda: _ns(h.joints.last.header.stamp) == h.stamp_ns, 5.0,
                         'joint_states after the sensor recovered')
    assert 'no valid accelerometer sample' in h.process.log_text()


def test_upper_timeout_keeps_lower_joint(ros_graph):
    h = EstimatorHarness(ros_graph, {'sensor_timeout': 0.05})
    lower, upper = still()
    for _ in range(3):
        h.send(lower, upper)
    for _ in range(10):
        h.send(lower, (None, upper[1]))    # upper gyro saturated
    ros_graph.spin_until(lambda: _ns(h.joints.last.header.stamp) == h.stamp_ns, 5.0,
                         'joint_states of the last sample')
    assert list(h.joints.last.name) == ['lower_arm_joint']


def test_missing_partner_flushed_after_sync_tolerance(ros_graph):
    h = EstimatorHarness(ros_graph, {'sync_tolerance': 0.2})
    lower, upper = still()
    for _ in range(3):
        h.send(lower, upper)
    h.stamp_ns += DT_NS
    n = len(h.state)
    h.pub_lower.publish(imu(h.stamp_ns, *lower))             # the upper sample never comes
    expected = h.reference.step(h.stamp_ns * 1e-9, lower[0], lower[1], None, None)
    ros_graph.spin_until(lambda: len(h.state) > n, 5.0, 'the flushed half sample')
    assert _ns(h.state.last.header.stamp) == h.stamp_ns
    assert_matches(h.state.last, expected)
    assert h.state.last.innovation[1] == 0.0              # upper: predict only


def test_bad_imu_rejected_node_alive(ros_graph):
    h = EstimatorHarness(ros_graph)
    lower, upper = still()
    h.send(lower, upper)
    bad = imu(h.stamp_ns + DT_NS, 0.0, 1.0)
    bad.angular_velocity.y = float('nan')
    h.pub_lower.publish(bad)
    h.pub_upper.publish(imu(h.stamp_ns + DT_NS, 0.0, 1.0))
    h.stamp_ns += DT_NS
    h.reference.step(h.stamp_ns * 1e-9, None, None, 0.0, 1.0)   # lower treated as missing
    expected = h.send(lower, upper)      # the next valid pair is processed normally
    assert_matches(h.state.last, expected)
    assert h.process.alive()
    assert 'rejected message on imu/lower_arm' in h.process.log_text()


def test_sample_from_the_future_is_rejected_and_does_not_blind_the_node(ros_graph):
    """A pair stamped 0.5 s ahead of the node clock (> future_stamp_tolerance, 0.1 s).

    Accepted (the old 1 s constant), it made every real, older sample late, and
    joint_states stopped until the clock passed it (input fuzzing: 0.505 s silent).
    """
    h = EstimatorHarness(ros_graph)
    lower, upper = still()
    h.send(lower, upper)
    ahead_ns = time.time_ns() + 500_000_000
    h.pub_lower.publish(imu(ahead_ns, *lower))
    h.pub_upper.publish(imu(ahead_ns, *upper))
    expected = h.send(lower, upper)      # the next real pair is processed normally
    assert_matches(h.state.last, expected)
    assert 'ahead of the node clock' in h.process.log_text()
    results = ros_graph.set_parameters('estimator', {'future_stamp_tolerance': -1.0})
    assert not results[0].successful


def test_starts_with_its_schema_defaults_in_namespace(ros_graph):
    ros_graph.start('crane_estimation', 'estimator', namespace='/crane')
    got = ros_graph.get_parameters('/crane/estimator', ['lower_arm.tau', 'sensor_timeout',
                                                        'kalman_gyro_input'])
    assert got == {'lower_arm.tau': 0.1, 'sensor_timeout': 0.1, 'kalman_gyro_input': 'raw'}
