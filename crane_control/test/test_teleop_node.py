"""Tests of the teleop node over ROS (node process + test node, teleop_twist_joy style).

The test node plays the joy node (Joy at 20 Hz from a timer, like joy's
autorepeat), the estimator (joint_states) and a SoftLand action server.
"""

import math

from crane_common.qos import command_qos, latched_qos, sensor_qos
from crane_msgs.action import SoftLand
from crane_msgs.msg import JointReference
import pytest
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Bool, Float64

pytestmark = pytest.mark.ros

DEG = math.pi / 180.0
ARMS = ['lower_arm_joint', 'upper_arm_joint']
Q0 = [45.0 * DEG, -45.0 * DEG]
NODE = 'teleop'


class Rig:
    """Joy and joint_states sources plus collectors of the teleop outputs."""

    def __init__(self, graph, parameters=None):
        self.graph = graph
        graph.start('crane_control', 'teleop', parameters=parameters)
        self.joy_pub = graph.publisher(Joy, 'joy', sensor_qos())
        self.state_pub = graph.publisher(JointState, 'joint_states', sensor_qos())
        self.references = graph.collect(JointReference, 'position_controller/reference',
                                        command_qos())
        self.winch = graph.collect(Float64, 'winch/speed_reference', command_qos())
        self.estop = graph.collect(Bool, 'estop', latched_qos())
        self.axes = [0.0] * 6
        self.buttons = [0] * 8
        self.joy_on = True
        self.q = list(Q0)
        graph.wait_for_subscribers(self.joy_pub, timeout=20.0)
        graph.wait_for_subscribers(self.state_pub, timeout=20.0)
        self.timer = graph.node.create_timer(0.05, self._tick)

    def _tick(self):
        msg = JointState(name=ARMS, position=list(self.q), velocity=[0.0, 0.0])
        msg.header.stamp = self.graph.node.get_clock().now().to_msg()
        self.state_pub.publish(msg)
        if self.joy_on:
            self.joy_pub.publish(Joy(axes=list(self.axes), buttons=list(self.buttons)))

    def press(self, button, hold_s=0.15):
        self.buttons[button] = 1
        self.graph.spin_for(hold_s)
        self.buttons[button] = 0
        self.graph.spin_for(hold_s)


def stream_last(rig):
    """Return the newest position reference (not an open-loop, velocity-only one)."""
    return [m for m in rig.references.messages if m.position][-1]


def test_deadman_drives_and_release_holds(ros_graph):
    rig = Rig(ros_graph)
    ros_graph.spin_for(0.3)
    assert len(rig.references) == 0 and len(rig.winch) == 0  # not enabled: silent
    rig.axes[1] = 0.5    # lower arm up at half stick
    rig.axes[3] = -1.0   # winch: full stick negative = hauling in
    rig.buttons[4] = 1   # deadman
    ros_graph.wait_for_messages(rig.references, 40, timeout=10.0)
    # the base (axis 0) is not in joint_states: open loop, velocity only, at stick 0 (sent
    # just before each stream sample, so this depth-1 reader keeps only some of them)
    open_loop = [m for m in rig.references.messages if not m.position]
    stream = [m for m in rig.references.messages if m.position]
    assert all(list(m.name) == ['base_joint'] and list(m.velocity) == [0.0]
               and not m.acceleration for m in open_loop)
    assert all(list(m.name) == ARMS and len(m.velocity) == 2 and len(m.acceleration) == 2
               for m in stream)
    assert stream[0].position[0] == pytest.approx(Q0[0], abs=0.2 * DEG)  # starts measured
    # rate slews up at 0.5 rad/s^2 to 0.5 * 8 deg/s, and positions integrate it
    assert stream[-1].velocity[0] == pytest.approx(0.5 * 8.0 * DEG, rel=1e-9)
    assert stream[-1].position[0] > stream[0].position[0] + 0.5 * DEG
    assert stream[-1].velocity[1] == 0.0
    assert rig.winch.last.data == pytest.approx(-0.1)
    rig.buttons[4] = 0   # release
    ros_graph.spin_until(lambda: len(rig.references.last.velocity) == 0, 5.0, 'the hold')
    hold = rig.references.last
    assert list(hold.position) == pytest.approx(Q0)  # the measured position
    ros_graph.spin_until(lambda: rig.winch.last.data == 0.0, 5.0, 'winch speed 0')
    n_ref, n_winch = len(rig.references), len(rig.winch)
    ros_graph.spin_for(0.4)
    assert len(rig.references) == n_ref and len(rig.winch) == n_winch  # once only


def test_joy_timeout_holds(ros_graph):
    rig = Rig(ros_graph, {'joy_timeout': 0.3})
    rig.axes[4] = 1.0
    rig.buttons[4] = 1
    ros_graph.wait_for_messages(rig.references, 10, timeout=10.0)
    rig.joy_on = False   # the joystick is unplugged with the deadman held
    ros_graph.spin_until(lambda: len(rig.references.last.velocity) == 0, 3.0, 'the hold')
    assert list(rig.references.last.position) == pytest.approx(Q0)
    assert rig.winch.last.data == 0.0
    n = len(rig.references)
    ros_graph.spin_for(0.4)
    assert len(rig.references) == n


def test_axis_mapping_and_scales_are_parameters(ros_graph):
    rig = Rig(ros_graph, {'axis_joint.lower': 2, 'scale_joint.lower': -0.05,
                          'axis_joint.upper': -1, 'axis_winch': -1, 'enable_button': 5,
                          'max_joint_acceleration': 100.0})
    rig.axes = [1.0, 1.0, 0.6, 1.0, 1.0, 1.0]
    rig.buttons[4] = 1   # the default deadman: not this node's any more
    ros_graph.spin_for(0.3)
    assert len(rig.references) == 0
    rig.buttons[5] = 1
    ros_graph.wait_for_messages(rig.references, 10, timeout=10.0)
    # the stream (the base axis 0 at full stick also sends its open-loop rate, just before)
    last = stream_last(rig)
    assert last.velocity[0] == pytest.approx(-0.05 * 0.6)
    assert last.velocity[1] == 0.0           # upper axis disabled
    assert rig.winch.last.data == 0.0        # winch axis disabled
    # a change at run time
    assert all(r.successful for r in ros_graph.set_parameters(NODE, {'scale_joint.lower': 0.1}))
    ros_graph.spin_until(lambda: stream_last(rig).velocity[0] == pytest.approx(0.06), 5.0,
                         'the new scale')
    bad = ros_graph.set_parameters(NODE, {'axis_winch': -2})
    assert not bad[0].successful and bad[0].reason


def test_estop_button_toggles_latched_estop(ros_graph):
    rig = Rig(ros_graph)
    rig.press(0)
    ros_graph.wait_for_messages(rig.estop, 1, timeout=5.0)
    assert rig.estop.last.data is True
    # a late subscriber still sees it (latched)
    late = ros_graph.collect(Bool, 'estop', latched_qos())
    ros_graph.wait_for_messages(late, 1, timeout=5.0)
    assert late.last.data is True
    # deadman + stick while estopped: nothing is driven
    rig.buttons[4] = 1
    rig.axes[1] = 1.0
    ros_graph.spin_for(0.3)
    assert len(rig.references) == 0
    rig.buttons[4] = 0
    rig.press(0)
    ros_graph.spin_until(lambda: rig.estop.last.data is False, 5.0, 'estop released')
    assert [m.data for m in rig.estop.messages] == [True, False]


def test_bad_joy_is_rejected_and_holds(ros_graph):
    rig = Rig(ros_graph)
    rig.axes[1] = 1.0
    rig.buttons[4] = 1
    ros_graph.wait_for_messages(rig.references, 5, timeout=10.0)
    rig.axes[1] = float('nan')   # a broken stick
    ros_graph.spin_until(lambda: len(rig.references.last.velocity) == 0, 3.0, 'the hold')
    assert all(math.isfinite(v) for m in rig.references.messages for v in m.position)
    rig.axes = [0.0, 0.5]        # too short for axis 4 (upper) and 3 (winch)
    n = len(rig.references)
    ros_graph.spin_for(0.3)
    assert len(rig.references) == n
    rig.axes = [0.0] * 6         # good again: drives
    ros_graph.wait_for_messages(rig.references, n + 3, timeout=5.0)


def test_soft_land_button_sends_goal_and_cancel_button_cancels(ros_graph):
    goals, cancels, accepted = [], [], []

    def on_goal(goal):
        goals.append(goal)
        return GoalResponse.ACCEPT

    def on_cancel(handle):
        cancels.append(handle)
        return CancelResponse.ACCEPT

    server = ActionServer(ros_graph.node, SoftLand, 'winch/soft_land',
                          execute_callback=lambda handle: SoftLand.Result(),
                          goal_callback=on_goal, cancel_callback=on_cancel,
                          handle_accepted_callback=accepted.append)  # stays active
    rig = Rig(ros_graph, {'soft_land.distance': 0.8, 'soft_land.max_speed': 0.05})
    ros_graph.spin_for(0.5)   # action discovery
    rig.press(1)
    ros_graph.spin_until(lambda: len(accepted) == 1, 5.0, 'the SoftLand goal')
    assert goals[0].distance == pytest.approx(0.8)
    assert goals[0].max_speed == pytest.approx(0.05)
    assert goals[0].profile_a1 == 0.0
    rig.press(2)
    ros_graph.spin_until(lambda: len(cancels) == 1, 5.0, 'the cancel request')
    server.destroy()


class BaseRig(Rig):
    """A rig whose joint_states carry the base too (a base gyro fitted)."""

    def _tick(self):
        msg = JointState(name=['base_joint'] + ARMS, position=[0.1] + list(self.q),
                         velocity=[0.0, 0.0, 0.0])
        msg.header.stamp = self.graph.node.get_clock().now().to_msg()
        self.state_pub.publish(msg)
        if self.joy_on:
            self.joy_pub.publish(Joy(axes=list(self.axes), buttons=list(self.buttons)))


def test_base_axis_without_base_feedback_is_open_loop(ros_graph):
    """No base_joint in joint_states: the base stick rate goes out velocity-only."""
    rig = Rig(ros_graph, {'scale_joint.base': 0.2})
    # the position controller's depth (sensor QoS, 5): two messages per tick both arrive
    references = ros_graph.collect(JointReference, 'position_controller/reference',
                                   sensor_qos())
    ros_graph.spin_until(lambda: references.subscription.get_publisher_count() > 0, 10.0,
                         'the teleop writer')
    rig.axes[0] = -0.5   # base stick half left
    rig.buttons[4] = 1
    ros_graph.spin_until(lambda: sum(1 for m in references.messages if not m.position)
                         >= 10, 10.0, 'open-loop base commands')
    open_loop = [m for m in references.messages if not m.position]
    # the stick rate itself (not integrated, not slewed): the controller shapes it
    assert all(list(m.name) == ['base_joint'] and list(m.velocity) == [pytest.approx(-0.1)]
               and not m.acceleration for m in open_loop)
    assert all('base_joint' not in m.name for m in references.messages if m.position)
    rig.buttons[4] = 0   # release: rate 0 once, then the arms' hold
    ros_graph.spin_until(lambda: references.messages and not references.last.velocity, 5.0,
                         'the hold')
    assert list(references.messages[-2].name) == ['base_joint']
    assert list(references.messages[-2].velocity) == [0.0]
    n = len(references)
    ros_graph.spin_for(0.4)
    assert len(references) == n


def test_base_axis_with_base_feedback_is_in_the_stream(ros_graph):
    """base_joint in joint_states: the base is integrated into the stream like the arms."""
    rig = BaseRig(ros_graph, {'scale_joint.base': 0.2, 'max_joint_acceleration': 100.0})
    rig.axes[0] = -0.5
    rig.buttons[4] = 1
    ros_graph.wait_for_messages(rig.references, 20, timeout=10.0)
    assert all(m.position for m in rig.references.messages)      # no open-loop command
    last = rig.references.last
    assert list(last.name) == ['base_joint'] + ARMS
    assert last.velocity[0] == pytest.approx(-0.1)
    assert last.position[0] < 0.1
