"""The position controller and joints without feedback, over ROS with synthetic input.

The test node plays the estimator: ``joint_states`` with the two arms only (the lab's
base gyro was defective, Sec. 5.1.3) or with the base too, each sample answered on
``io/actuator_currents`` before the next.  Checked (crane_control README, "Joints
without feedback"):

* a position reference for ``base_joint`` is rejected with a warning and counted on
  /diagnostics (``references_without_feedback``, ``rejected_position_controller_reference``);
  the arm joints of the same message apply;
* a target for the base sent before the first joint_states is judged at the first one;
* a velocity-only reference drives the base open loop (a current of the rate's sign);
  velocity-only for a joint with feedback is rejected;
* with the base in joint_states the base gets 0 A until a reference names it.
"""

import math

from crane_common.qos import command_qos, sensor_qos
from crane_msgs.msg import ActuatorCurrents, ControllerStatus, JointReference
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.time import Time
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.ros

DEG = math.pi / 180.0
ARMS = ['lower_arm_joint', 'upper_arm_joint']
ALL = ['base_joint'] + ARMS
Q_ARMS = [45.0 * DEG, -45.0 * DEG]


def _ns(stamp):
    return stamp.sec * 1000000000 + stamp.nanosec


class Estimator:
    """joint_states with increasing stamps; each waits for its answer."""

    def __init__(self, graph, parameters=None):
        self.graph = graph
        graph.start('crane_control', 'position_controller',
                    parameters=dict({'park_timeout': 0.0, 'stall_timeout': 0.0},
                                    **(parameters or {})))
        self.pub = graph.publisher(JointState, 'joint_states', sensor_qos())
        self.ref = graph.publisher(JointReference, 'position_controller/reference',
                                   command_qos())
        self.currents = graph.collect(ActuatorCurrents, 'io/actuator_currents',
                                      command_qos())
        self.status = graph.collect(ControllerStatus, 'position_controller/status',
                                    sensor_qos())
        self.counters = {}
        graph.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.t = 100.0
        graph.wait_for_subscribers(self.pub, timeout=20.0)
        graph.wait_for_subscribers(self.ref, timeout=20.0)
        graph.spin_until(lambda: self.currents.subscription.get_publisher_count() > 0
                         and self.status.subscription.get_publisher_count() > 0, 20.0,
                         'the controller writers')

    def _on_diag(self, array):
        for status in array.status:
            if status.name.endswith('position_controller'):
                for value in status.values:
                    self.counters[value.key] = value.value

    def send(self, base=None):
        """One sample (arms at Q_ARMS, the base at ``base`` if given); return the answer."""
        names = ARMS if base is None else ALL
        position = Q_ARMS if base is None else [base] + Q_ARMS
        for _ in range(10):
            self.t += 0.01
            stamp_ns = int(round(self.t * 1e9))
            msg = JointState(name=list(names), position=list(position),
                             velocity=[0.0] * len(names))
            msg.header.stamp = Time(nanoseconds=stamp_ns).to_msg()
            self.pub.publish(msg)
            try:
                self.graph.spin_until(
                    lambda: any(_ns(m.header.stamp) == stamp_ns for m in
                                self.status.messages[-5:]), 1.0, 'status %.2f' % self.t)
            except AssertionError:
                continue             # the first samples may go before the match
            current = next(m for m in reversed(self.currents.messages)
                           if _ns(m.header.stamp) == stamp_ns)
            status = next(m for m in reversed(self.status.messages)
                          if _ns(m.header.stamp) == stamp_ns)
            return current, status
        raise AssertionError('no answer to joint_states\n%s' % self.graph.logs())

    def reference(self, names, position=(), velocity=()):
        self.ref.publish(JointReference(name=list(names), position=list(position),
                                        velocity=list(velocity)))
        self.graph.spin_for(0.1)

    def wait_counter(self, key, at_least):
        self.graph.spin_until(lambda: int(self.counters.get(key, 0)) >= at_least, 5.0,
                              '%s >= %d on /diagnostics' % (key, at_least))


def test_base_reference_without_feedback_is_rejected_and_counted(ros_graph):
    est = Estimator(ros_graph)
    est.send()
    est.reference(['base_joint'], [20.0 * DEG])
    answers = [est.send() for _ in range(30)]
    assert all(c.current[0] == 0.0 and s.reference[0] == 0.0 for c, s in answers)
    est.wait_counter('references_without_feedback', 1)
    est.wait_counter('rejected_position_controller_reference', 1)
    assert 'no feedback for base_joint' in ros_graph.logs(20000)
    # the arm of the same message applies, the base is refused again
    est.reference(['base_joint', 'lower_arm_joint'], [20.0 * DEG, Q_ARMS[0] + 5.0 * DEG])
    answers = [est.send() for _ in range(30)]
    assert answers[-1][1].reference[1] > Q_ARMS[0] + 0.5 * DEG
    assert all(s.reference[0] == 0.0 for _, s in answers)
    est.wait_counter('references_without_feedback', 2)
    # naming the base at its held reference, at rest, is no motion: not counted
    est.reference(['base_joint', 'lower_arm_joint'], [0.0, Q_ARMS[0]])
    est.send()
    ros_graph.spin_for(1.5)          # /diagnostics at 1 Hz
    assert int(est.counters['references_without_feedback']) == 2


def test_base_target_before_the_first_joint_states_is_judged_at_the_first(ros_graph):
    est = Estimator(ros_graph)
    est.reference(['base_joint'], [20.0 * DEG])
    answers = [est.send() for _ in range(20)]
    assert all(c.current[0] == 0.0 and s.reference[0] == 0.0 for c, s in answers)
    est.wait_counter('references_without_feedback', 1)


def test_velocity_only_reference_drives_the_base_open_loop(ros_graph):
    est = Estimator(ros_graph, {'state_timeout': 5.0})   # the test pauses the samples
    est.send()
    est.reference(['base_joint'], velocity=[-0.05])
    currents = [est.send()[0].current[0] for _ in range(10)]
    # accelerating at the 0.5 rad/s^2 limit: a current against +theta1 (model sign)
    assert all(c < -0.01 for c in currents[1:]), currents
    # a joint with feedback takes no open-loop command
    est.reference(['lower_arm_joint'], velocity=[0.05])
    est.send()
    est.wait_counter('rejected_position_controller_reference', 1)
    assert 'has feedback' in ros_graph.logs(20000)
    # no new request: braked to rest after stream_timeout (0.5 s), then 0 A
    answers = [est.send() for _ in range(120)]
    assert answers[-1][0].current[0] == 0.0
    assert any(c.current[0] > 0.01 for c, _ in answers)       # the braking


def test_measured_base_is_engaged_by_its_first_reference(ros_graph):
    est = Estimator(ros_graph)
    answers = [est.send(base=0.2) for _ in range(10)]
    # measured but never asked to move: 0 A, the reference at the measured angle
    assert all(c.current[0] == 0.0 for c, _ in answers)
    assert answers[-1][1].reference[0] == pytest.approx(0.2)
    answers = [est.send(base=0.1) for _ in range(5)]   # it moved (pushed): followed
    assert answers[-1][1].reference[0] == pytest.approx(0.1)
    est.reference(['base_joint'], [0.3])
    answers = [est.send(base=0.1) for _ in range(20)]
    assert answers[-1][1].reference[0] > 0.1
    assert answers[-1][0].current[0] > 0.01       # closed loop towards the target
