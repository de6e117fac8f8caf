"""The estop reaches every commanding node from any publisher (issue 24, item 1).

The test node is a plain rclpy participant, as ``ros2 topic pub`` is: it publishes
``estop`` (std_msgs/Bool) with its own QoS (VOLATILE RELIABLE, the CLI's; BEST_EFFORT;
TRANSIENT_LOCAL, the project's latched one), plays the estimator for the
position_controller (joint_states) and the plant for the winch_controller (io/winch),
and measures from the publish to the first safe message it receives: zero
io/actuator_currents, io/winch_command in brake mode.
"""

import math
import re
import time

from builtin_interfaces.msg import Time
from crane_common.qos import command_qos, latched_qos, sensor_qos
from crane_msgs.msg import ActuatorCurrents, ControllerStatus, WinchCommand, WinchFeedback
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

DEG = math.pi / 180.0
ARMS = ['lower_arm_joint', 'upper_arm_joint']
Q0 = (45.0 * DEG, -45.0 * DEG)
#: publish -> first safe message (issue 24: currents 0 and the brake on within 100 ms)
DEADLINE_S = 0.1
#: no stale hold, stall or park while a test runs: the only zero currents are the estop's
POSITION_PARAMETERS = {'state_timeout': 30.0, 'stall_timeout': 0.0, 'park_timeout': 0.0}
WINCH_PARAMETERS = {'feedback_timeout': 30.0, 'manual.reference_timeout': 30.0}

PUBLISHER_QOS = {
    'volatile_reliable': QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                                    reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.VOLATILE),
    'best_effort': QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE),
    'transient_local': latched_qos(),
}


def _ns(stamp):
    return stamp.sec * 1000000000 + stamp.nanosec


class Estimator:
    """joint_states for the position_controller; its answers, matched by stamp."""

    def __init__(self, graph):
        self.graph = graph
        self.pub = graph.publisher(JointState, 'joint_states', sensor_qos())
        self.currents = graph.collect(ActuatorCurrents, 'io/actuator_currents', command_qos())
        self.status = graph.collect(ControllerStatus, 'position_controller/status',
                                    sensor_qos())
        self.t = 100.0

    def wait_ready(self):
        self.graph.wait_for_subscribers(self.pub, timeout=20.0)
        self.graph.spin_until(lambda: self.currents.subscription.get_publisher_count() > 0,
                              20.0, 'the io/actuator_currents publisher')
        self.graph.spin_until(lambda: self.status.subscription.get_publisher_count() > 0,
                              20.0, 'the position_controller/status publisher')

    def send(self):
        """Publish one sample at the next stamp; return (currents, status) answering it."""
        for _ in range(10):      # the first samples can go before the matches are complete
            self.t += 0.01
            stamp_ns = int(round(self.t * 1e9))
            msg = JointState(name=list(ARMS), position=list(Q0), velocity=[0.0, 0.0])
            msg.header.stamp = Time(sec=stamp_ns // 1000000000, nanosec=stamp_ns % 1000000000)
            self.pub.publish(msg)
            try:
                self.graph.spin_until(
                    lambda: any(_ns(m.header.stamp) == stamp_ns
                                for m in self.status.messages[-5:]), 1.0, 'the answer')
            except AssertionError:
                continue
            current = next((m for m in reversed(self.currents.messages)
                            if _ns(m.header.stamp) == stamp_ns), None)
            status = next(m for m in reversed(self.status.messages)
                          if _ns(m.header.stamp) == stamp_ns)
            if current is not None:
                return current, status
        raise AssertionError('no answer to joint_states\n' + self.graph.logs())

    def control_until_current(self):
        """Send samples until the controller commands a non-zero lower-arm current."""
        answers = []

        def controlling():
            current, status = self.send()
            answers.append(current)
            return not status.holding and abs(current.current[1]) > 0.05
        self.graph.spin_until(controlling, 10.0, 'a non-zero lower-arm current')
        return answers[-1]


class Plant:
    """io/winch for the winch_controller; its io/winch_command."""

    def __init__(self, graph):
        self.graph = graph
        self.pub = graph.publisher(WinchFeedback, 'io/winch', sensor_qos())
        self.ref = graph.publisher(Float64, 'winch/speed_reference', command_qos())
        self.commands = graph.collect(WinchCommand, 'io/winch_command', command_qos())
        self.k = 0

    def wait_ready(self):
        self.graph.wait_for_subscribers(self.pub, timeout=20.0)
        self.graph.wait_for_subscribers(self.ref, timeout=20.0)
        self.graph.spin_until(lambda: self.commands.subscription.get_publisher_count() > 0,
                              20.0, 'the io/winch_command publisher')

    def sample(self):
        """Publish one io/winch message (paying out at 0.05 m/s); return the answering command."""
        for _ in range(10):
            self.k += 1
            stamp = Time(sec=200 + self.k // 100, nanosec=(self.k % 100) * 10000000)
            msg = WinchFeedback(wire_on_reel=90.0, wire_speed=0.05, motor_current=1.0,
                                motor_voltage=0.0, wire_tension=float('nan'),
                                slack_wire=False, brake_engaged=False)
            msg.header.stamp = stamp
            self.pub.publish(msg)
            found = []

            def answered():
                found.extend(c for c in self.commands.messages[-5:] if c.header.stamp == stamp)
                return bool(found)
            try:
                self.graph.spin_until(answered, 1.0, 'the winch command')
            except AssertionError:
                continue
            return found[0]
        raise AssertionError('no answer to io/winch\n' + self.graph.logs())

    def drive(self, speed=0.05):
        """Send the speed reference and samples until the command is a voltage."""
        self.ref.publish(Float64(data=speed))
        commands = []

        def driving():
            commands.append(self.sample())
            return commands[-1].mode == WinchCommand.MODE_VOLTAGE
        self.graph.spin_until(driving, 10.0, 'the winch in manual mode')
        return commands[-1]


def start_lab(graph):
    graph.start('crane_control', 'position_controller', parameters=POSITION_PARAMETERS)
    graph.start('crane_winch', 'winch_controller', parameters=WINCH_PARAMETERS)
    estimator, plant = Estimator(graph), Plant(graph)
    estimator.wait_ready()
    plant.wait_ready()
    return estimator, plant


def wait_matched(graph, publisher, count):
    graph.spin_until(lambda: publisher.get_subscription_count() >= count, 20.0,
                     'the estop publisher matched by %d reader(s)' % count)


def first_after(collector, t0, predicate, graph, timeout=2.0):
    """Spin until a message after monotonic ``t0`` satisfies ``predicate``; return its delay."""
    def found():
        pairs = zip(collector.arrival, collector.messages)
        return any(t >= t0 and predicate(m) for t, m in pairs)
    graph.spin_until(found, timeout, 'a safe message on %s' % collector.topic)
    return next(t - t0 for t, m in zip(collector.arrival, collector.messages)
                if t >= t0 and predicate(m))


def zero_currents(msg):
    return list(msg.current) == [0.0, 0.0, 0.0]


def braking(msg):
    return msg.mode == WinchCommand.MODE_BRAKE


@pytest.mark.parametrize('qos_name', sorted(PUBLISHER_QOS))
def test_estop_from_any_publisher_stops_both_nodes_within_100_ms(ros_graph, qos_name):
    estimator, plant = start_lab(ros_graph)
    before = estimator.control_until_current()
    assert abs(before.current[1]) > 0.05
    assert plant.drive().mode == WinchCommand.MODE_VOLTAGE
    estop = ros_graph.publisher(Bool, 'estop', PUBLISHER_QOS[qos_name])
    # what `ros2 topic pub --once` waits for: a matching subscription (both nodes); then
    # time for the nodes' side of the match (a BEST_EFFORT sample sent before it is lost)
    wait_matched(ros_graph, estop, 2)
    ros_graph.spin_for(0.5)
    t_publish = time.monotonic()
    estop.publish(Bool(data=True))
    delay_currents = first_after(estimator.currents, t_publish, zero_currents, ros_graph)
    delay_brake = first_after(plant.commands, t_publish, braking, ros_graph)
    print('%s: publish -> zero currents %.1f ms, -> brake %.1f ms'
          % (qos_name, delay_currents * 1e3, delay_brake * 1e3))
    assert delay_currents <= DEADLINE_S
    assert delay_brake <= DEADLINE_S
    # held while engaged: every sample gets zero currents, the winch brakes
    for _ in range(3):
        current, status = estimator.send()
        assert zero_currents(current) and status.holding and status.hold_reason == 'estop'
        assert braking(plant.sample())
    # released only by an explicit false
    estop.publish(Bool(data=False))
    resumed = estimator.control_until_current()
    assert abs(resumed.current[1]) > 0.05
    assert braking(plant.sample())           # the winch stays braked until a new command
    assert plant.drive().mode == WinchCommand.MODE_VOLTAGE


def test_nodes_started_after_a_latched_estop_hold_from_their_first_output(ros_graph):
    estop = ros_graph.publisher(Bool, 'estop', latched_qos())
    estop.publish(Bool(data=True))
    estimator, plant = start_lab(ros_graph)
    # the latched value reaches the nodes when their readers match the writer (three
    # readers each: one per estop subscription of the two nodes)
    wait_matched(ros_graph, estop, 6)
    ros_graph.spin_for(0.3)
    assert not estimator.currents.messages and not estimator.status.messages
    current, status = estimator.send()
    assert zero_currents(current) and status.holding and status.hold_reason == 'estop'
    # the winch brakes from its first command, and refuses a speed reference
    assert all(braking(c) for c in plant.commands.messages)
    plant.ref.publish(Float64(data=0.05))
    for _ in range(5):
        assert braking(plant.sample())
    # released by an explicit false (here from a VOLATILE publisher, as the CLI's)
    release = ros_graph.publisher(Bool, 'estop', PUBLISHER_QOS['volatile_reliable'])
    wait_matched(ros_graph, release, 2)
    release.publish(Bool(data=False))
    assert abs(estimator.control_until_current().current[1]) > 0.05
    assert plant.drive().mode == WinchCommand.MODE_VOLTAGE


def _late_latched_then_live(graph, late_value, live_value):
    """Publish a latched ``late_value`` before its writer matched, then a live ``live_value``.

    The live (VOLATILE) writer is matched already, so ``live_value`` arrives at once.  The
    latched writer is in a new participant (another plain rclpy process would be the
    same), which the node must discover first: its sample, published before the live one,
    reaches the node's TRANSIENT_LOCAL reader only after that discovery, after the newer
    live sample.
    """
    live = graph.publisher(Bool, 'estop', PUBLISHER_QOS['volatile_reliable'])
    wait_matched(graph, live, 1)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=graph.domain_id)
    try:
        node = rclpy.create_node('late_estop_writer', context=context)
        latched = node.create_publisher(Bool, 'estop', latched_qos())
        latched.publish(Bool(data=late_value))
        live.publish(Bool(data=live_value))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while latched.get_subscription_count() < 3 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            graph.spin_for(0.01)
        assert latched.get_subscription_count() >= 3, 'the latched writer never matched'
        end = time.monotonic() + 0.5        # the history delivered and handled
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
            graph.spin_for(0.01)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def _dropped_log(graph, value):
    return re.search(r'estop: dropped a %s published [0-9.]+ s before the newest' % value,
                     graph.logs(tail_chars=20000))


def test_a_late_true_older_than_a_release_does_not_engage(ros_graph):
    graph = ros_graph
    graph.start('crane_control', 'position_controller', parameters=POSITION_PARAMETERS)
    estimator = Estimator(graph)
    estimator.wait_ready()
    estimator.control_until_current()
    _late_latched_then_live(graph, late_value=True, live_value=False)
    current, status = estimator.send()
    assert not status.holding and abs(current.current[1]) > 0.05, status.hold_reason
    assert _dropped_log(graph, 'true'), graph.logs()      # it did arrive, and was dropped


def test_a_late_false_older_than_an_engagement_does_not_release(ros_graph):
    graph = ros_graph
    graph.start('crane_control', 'position_controller', parameters=POSITION_PARAMETERS)
    estimator = Estimator(graph)
    estimator.wait_ready()
    estimator.control_until_current()
    _late_latched_then_live(graph, late_value=False, live_value=True)
    for _ in range(5):
        current, status = estimator.send()
        assert zero_currents(current) and status.hold_reason == 'estop', status.hold_reason
    assert _dropped_log(graph, 'false'), graph.logs()     # it did arrive, and was dropped
