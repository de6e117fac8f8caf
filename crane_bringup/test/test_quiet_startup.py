"""A normal start of the lab logs no WARN or ERROR (issue 24, item 5).

The estimator's warm-up ("lower_arm_joint not valid ...: initialising") was a WARN, and
the teleop counted the estimator's empty warm-up samples as rejected messages ("rejected
message on joint_states: missing joint(s)", a WARN): a user's first ``crane up`` showed
three warnings for nothing wrong.  The warm-up is INFO now and an empty sample is no
rejection.  Checked on ``crane up`` (one process per node, and composed) over its first
seconds, before it is stopped.
"""

import os
import re
import signal
import subprocess
import sys
import threading
import time

from crane_bringup.domains import DomainLease, ros_environment
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

#: A ROS log line of level WARN or worse (rcutils' default format: ``[WARN] [stamp] ...``).
LOUD = re.compile(r'\[(WARN|ERROR|FATAL)\]')
#: How long the lab runs before it is stopped [s]: past every node's start and warm-up.
RUN_S = 8.0


@pytest.mark.parametrize('composed', [False, True], ids=['processes', 'composed'])
def test_a_normal_start_logs_no_warning(composed):
    lease = DomainLease()
    argv = [sys.executable, '-m', 'crane_bringup.cli', 'up', '--duration', '120']
    if composed:
        argv.append('--composed')
    process = subprocess.Popen(argv, env=ros_environment(lease.domain_id),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)
    lines = []

    def read():
        for line in process.stdout:
            lines.append(line.rstrip('\n'))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        time.sleep(RUN_S)
        start_up = list(lines)               # what the lab printed before it is stopped
        assert process.poll() is None, '\n'.join(lines)
        process.send_signal(signal.SIGINT)
        process.wait(60)
        reader.join(10)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        lease.release()
    text = '\n'.join(start_up)
    # the lab ran: the estimator's warm-up ended and the nodes reported up
    assert any('valid again' in line for line in start_up), text
    assert any('[teleop]' in line or 'teleop' in line for line in start_up), text
    loud = [line for line in start_up if LOUD.search(line) or 'WARNING' in line]
    assert loud == [], 'warnings in a normal start:\n%s\n\nthe whole output:\n%s' % (
        '\n'.join(loud), text)


def test_an_empty_joint_states_sample_is_no_rejection(ros_graph):
    """The estimator's empty warm-up sample is not counted; a sample missing a joint is."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    from crane_bringup.testing.fuzzing import diagnostic_counters
    from crane_common.qos import publisher_qos
    teleop = ros_graph.start('crane_control', 'teleop', namespace='/crane')
    diagnostics = ros_graph.collect(DiagnosticArray, '/diagnostics')
    publisher = ros_graph.publisher(JointState, '/crane/joint_states', publisher_qos())
    ros_graph.wait_for_subscribers(publisher, timeout=30.0)

    def counters():
        for array in reversed(diagnostics.messages):
            for status in array.status:
                if status.name == '/crane/teleop':
                    return diagnostic_counters(status)
        return None

    for _ in range(5):
        publisher.publish(JointState())                     # no valid joint yet
        ros_graph.spin_for(0.05)
    diagnostics.clear()
    ros_graph.spin_until(lambda: counters() is not None, 10.0, "the teleop's diagnostics")
    assert counters().get('rejected_joint_states', 0) == 0, counters()
    publisher.publish(JointState(name=['base_joint'], position=[0.0], velocity=[0.0]))
    ros_graph.spin_until(lambda: (counters() or {}).get('rejected_joint_states') == 1, 10.0,
                         'the sample without the arms counted as rejected')
    log = teleop.log_text().splitlines()
    assert any('rejected message on joint_states' in line for line in log), log
    waiting = [line for line in log if 'carries no joint' in line]
    assert waiting and all(line.startswith('[INFO]') for line in waiting), log


def _imu(stamp_ns, rate_rad_s, force_m_s2):
    """Return an imu/* sample as the sensor_driver publishes it (None: not available)."""
    from sensor_msgs.msg import Imu

    from crane_estimation.sensor_driver import (IMU_PITCH_SIGN, NOT_AVAILABLE,
                                                UNMEASURED_AXIS_VARIANCE)
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.orientation_covariance[0] = NOT_AVAILABLE
    cov = [UNMEASURED_AXIS_VARIANCE, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0,
           UNMEASURED_AXIS_VARIANCE]
    msg.angular_velocity.y = IMU_PITCH_SIGN * rate_rad_s
    msg.angular_velocity_covariance = cov
    if force_m_s2 is None:
        msg.linear_acceleration_covariance[0] = NOT_AVAILABLE
    else:
        msg.linear_acceleration.x = force_m_s2
        msg.linear_acceleration_covariance = [0.02] + cov[1:]
    return msg


def test_a_joint_invalid_after_the_warm_up_is_a_warning_and_the_estimator_runs_on(ros_graph):
    """The warm-up's INFO and a later sensor timeout's WARN come from one node, which lives.

    Regression: both lines came from one logging call site, and rclpy refuses a second
    severity at a call site ("Logger severity cannot be changed between calls"): the
    estimator died the first time a joint went invalid after its warm-up.
    """
    from sensor_msgs.msg import Imu, JointState

    from crane_common.qos import sensor_qos
    estimator = ros_graph.start('crane_estimation', 'estimator', parameters={
        'warmup': 0.2, 'sensor_timeout': 0.1, 'sync_tolerance': 0.5})
    joints = ros_graph.collect(JointState, 'joint_states', sensor_qos())
    lower = ros_graph.publisher(Imu, 'imu/lower_arm', sensor_qos())
    upper = ros_graph.publisher(Imu, 'imu/upper_arm', sensor_qos())
    ros_graph.wait_for_subscribers(lower, timeout=30.0)
    ros_graph.wait_for_subscribers(upper, timeout=30.0)
    stamp_ns = [50_000_000_000]

    def send(count, lower_force=6.9):
        for _ in range(count):
            stamp_ns[0] += 10_000_000
            lower.publish(_imu(stamp_ns[0], 0.0, lower_force))
            upper.publish(_imu(stamp_ns[0], 0.0, 0.0))
            ros_graph.spin_for(0.005)

    send(40)                                   # 0.4 s: past the 0.2 s warm-up
    ros_graph.spin_until(lambda: joints.last is not None and len(joints.last.name) == 2,
                         10.0, 'both arm joints after the warm-up')
    send(30, lower_force=None)                 # lower accelerometer gone for 0.3 s
    send(5)
    ros_graph.spin_until(lambda: 'lower_arm_joint valid again' in estimator.log_text(), 10.0,
                         'the lower arm valid again')
    assert estimator.alive(), estimator.log_text()
    log = estimator.log_text().splitlines()
    warm = [line for line in log if 'not valid' in line and 'initialising' in line]
    failed = [line for line in log if 'not valid' in line and 'initialising' not in line]
    assert warm and all(line.startswith('[INFO]') for line in warm), log
    assert failed and all(line.startswith('[WARN]') for line in failed), log
    assert 'Traceback' not in estimator.log_text()
