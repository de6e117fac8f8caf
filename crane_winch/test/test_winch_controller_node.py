"""Tests of the winch_controller node against a fake plant (the test publishes io/winch).

The node process runs in a private domain (ros_graph fixture); the test node plays the
plant: it publishes WinchFeedback samples and checks io/winch_command, winch/status and
the winch/soft_land action.
"""

import math

from builtin_interfaces.msg import Time
from crane_common.qos import command_qos, latched_qos, sensor_qos
from crane_msgs.action import SoftLand
from crane_msgs.msg import WinchCommand, WinchFeedback, WinchStatus
import pytest
from rclpy.action import ActionClient
from std_msgs.msg import Bool, Float64

pytestmark = pytest.mark.ros

NODE = 'winch_controller'
STATUS_SUCCEEDED, STATUS_CANCELED, STATUS_ABORTED = 4, 5, 6


class FakePlant:
    """Publishes io/winch samples with consecutive 10 ms stamps; collects the commands."""

    def __init__(self, graph, parameters=None):
        self.graph = graph
        self.commands = graph.collect(WinchCommand, 'io/winch_command', command_qos())
        self.status = graph.collect(WinchStatus, 'winch/status', sensor_qos())
        self.pub = graph.publisher(WinchFeedback, 'io/winch', sensor_qos())
        self.ref = graph.publisher(Float64, 'winch/speed_reference', command_qos())
        self.estop = graph.publisher(Bool, 'estop', latched_qos())
        self.process = graph.start('crane_winch', 'winch_controller', parameters=parameters)
        graph.wait_for_node(NODE)
        graph.wait_for_subscribers(self.pub)
        # and the other direction: the node's command writer must have matched our reader,
        # or the answer to the first sample is lost (seen once in CI on a loaded host)
        graph.spin_until(lambda: self.commands.subscription.get_publisher_count() > 0,
                         20.0, 'the io/winch_command publisher')
        # winch/status is built only while a reader is matched: a goal rejected before the
        # node's status writer matched our reader left status.last None (seen once, 2 workers)
        graph.spin_until(lambda: self.status.subscription.get_publisher_count() > 0,
                         20.0, 'the winch/status publisher')
        graph.spin_for(0.2)
        self.k = 0

    def sample(self, wire_on_reel=90.0, wire_speed=0.0, current=0.0, slack=False,
               brake=True, wait=True):
        """Publish one sample; wait for the command carrying its stamp and return it."""
        self.k += 1
        stamp = Time(sec=100 + self.k // 100, nanosec=(self.k % 100) * 10000000)
        msg = WinchFeedback(wire_on_reel=wire_on_reel, wire_speed=wire_speed,
                            motor_current=current, motor_voltage=0.0,
                            wire_tension=float('nan'), slack_wire=slack, brake_engaged=brake)
        msg.header.stamp = stamp
        self.pub.publish(msg)
        if not wait:
            return None
        found = []

        def answered():
            for command in reversed(self.commands.messages):
                if command.header.stamp == stamp:
                    found.append(command)
                    return True
            return False

        self.graph.spin_until(answered, 5.0, 'the command stamped like sample %d' % self.k)
        command = found[0]
        assert math.isfinite(command.voltage) and math.isfinite(command.speed)
        assert abs(command.voltage) <= 24.0
        return command

    def publish_reference(self, value):
        self.ref.publish(Float64(data=value))
        self.graph.spin_for(0.05)


def action_client(graph):
    client = ActionClient(graph.node, SoftLand, 'winch/soft_land')
    graph.spin_until(client.server_is_ready, 10.0, 'the winch/soft_land server')
    return client


def send_goal(graph, client, **fields):
    handle = graph.spin_until_future(client.send_goal_async(SoftLand.Goal(**fields)), 10.0,
                                     'the goal response')
    return handle


def test_brake_at_start_stamps_propagate_manual_mode_and_stop(ros_graph):
    plant = FakePlant(ros_graph)
    command = plant.sample()
    assert command.mode == WinchCommand.MODE_BRAKE
    ros_graph.wait_for_messages(plant.status)
    assert plant.status.last.mode_name == 'brake' and plant.status.last.brake
    plant.publish_reference(0.05)
    command = plant.sample(brake=False)
    assert command.mode == WinchCommand.MODE_VOLTAGE and command.voltage < 0.0   # pay out
    ros_graph.spin_until(lambda: plant.status.last.mode_name == 'manual', 5.0, 'manual status')
    assert plant.status.last.speed_reference == pytest.approx(0.05)
    # reference 0 and the wire stopped: brake at the next sample
    plant.publish_reference(0.0)
    assert plant.sample(brake=False).mode == WinchCommand.MODE_BRAKE
    # bad speed references: rejected, the node stays alive, no NaN command
    plant.publish_reference(0.05)
    plant.sample(brake=False)
    plant.publish_reference(float('nan'))
    plant.publish_reference(float('inf'))
    command = plant.sample(brake=False)
    assert command.mode == WinchCommand.MODE_BRAKE
    assert plant.process.alive()


def test_bad_feedback_rejected_and_stale_feedback_brakes(ros_graph):
    plant = FakePlant(ros_graph, parameters={'feedback_timeout': 0.2})
    plant.sample()
    plant.publish_reference(0.05)
    assert plant.sample(brake=False).mode == WinchCommand.MODE_VOLTAGE
    for bad in (dict(wire_on_reel=float('nan')), dict(wire_speed=float('inf')),
                dict(current=float('nan'))):
        command = plant.sample(brake=False, **bad)   # answered, finite (checked in sample)
        assert command.mode in (WinchCommand.MODE_VOLTAGE, WinchCommand.MODE_BRAKE)
    assert plant.process.alive()
    # no feedback for > feedback_timeout: the watchdog brakes (node clock)
    plant.commands.clear()
    ros_graph.spin_until(lambda: plant.status.last.message.startswith('brake: io/winch stale'),
                         5.0, 'the stale-feedback brake')
    ros_graph.wait_for_messages(plant.commands, 2)
    assert all(c.mode == WinchCommand.MODE_BRAKE for c in plant.commands.messages[-2:])


def test_invalid_parameters_rejected_with_reasons(ros_graph):
    FakePlant(ros_graph)
    cases = [('gains.p1', -1.0), ('gains.a3', 10.0),
             ('profile.f', 1.5), ('profile.f', 1.0), ('profile.f', 0.0), ('profile.f', -0.5),
             ('soft_landing_law', 'magic'), ('touchdown.fraction', 0.9),
             ('voltage_limit', 48.0), ('profile.max_speed', float('nan')),
             ('manual.command_mode', 'torque')]
    for name, value in cases:
        result, = ros_graph.set_parameters(NODE, {name: value})
        assert not result.successful, (name, value)
        assert name.split('.')[-1] in result.reason or 'touchdown' in result.reason, \
            result.reason
    current = ros_graph.get_parameters(NODE, sorted({name for name, _ in cases}))
    assert current['gains.p1'] == 0.01 and current['soft_landing_law'] == 'derived'
    assert current['profile.f'] == 0.8                           # 0 < f < 1, old value kept
    result, = ros_graph.set_parameters(NODE, {'gains.a1': -20.0})
    assert result.successful
    assert ros_graph.get_parameters(NODE, ['gains.a1'])['gains.a1'] == -20.0
    result, = ros_graph.set_parameters(NODE, {'preset': 'thesis'})
    assert not result.successful                                 # read-only


def test_bad_goals_rejected_with_reason(ros_graph):
    plant = FakePlant(ros_graph)
    plant.sample()
    client = action_client(ros_graph)
    for goal, reason in ((dict(distance=-1.0), 'distance must be > 0'),
                         (dict(distance=95.0), 'beyond the wire'),
                         (dict(distance=float('nan')), 'distance must be finite'),
                         (dict(distance=1.0, max_speed=float('nan')), 'max_speed')):
        handle = send_goal(ros_graph, client, **goal)
        assert not handle.accepted
        ros_graph.spin_until(lambda: plant.status.last is not None
                             and reason in plant.status.last.message, 5.0,
                             'the reason %r on winch/status' % reason)
        assert plant.status.last.message.startswith('soft_land goal rejected')
    plant.sample()
    assert plant.status.last.mode_name == 'brake'


def test_landing_second_goal_rejected_and_estop_aborts_within_one_period(ros_graph):
    plant = FakePlant(ros_graph, parameters={'load_mass': 16.0, 'feedback_timeout': 30.0})
    plant.sample()
    client = action_client(ros_graph)
    feedback = []
    handle = ros_graph.spin_until_future(
        client.send_goal_async(SoftLand.Goal(distance=1.0),
                               feedback_callback=lambda m: feedback.append(m.feedback)),
        10.0, 'goal response')
    assert handle.accepted
    ros_graph.spin_until(lambda: plant.sample(brake=False, current=1.0).mode
                         == WinchCommand.MODE_VOLTAGE, 5.0, 'the landing to start')
    ros_graph.spin_for(0.05)
    assert plant.status.last.mode_name == 'soft_landing'
    for _ in range(12):
        command = plant.sample(brake=False, current=1.0)
        assert command.mode == WinchCommand.MODE_VOLTAGE
    ros_graph.spin_until(lambda: len(feedback) >= 2, 5.0, 'action feedback')
    assert feedback[-1].wire_on_reel == 90.0 and feedback[-1].speed_reference > 0.0
    second = send_goal(ros_graph, client, distance=0.5)
    assert not second.accepted
    ros_graph.spin_until(lambda: 'already running' in plant.status.last.message, 5.0,
                         'the rejection reason on winch/status')
    result_future = handle.get_result_async()
    plant.commands.clear()
    plant.estop.publish(Bool(data=True))
    # the brake goes out at once (before the next sample), the action aborts with the reason
    ros_graph.spin_until(lambda: any(c.mode == WinchCommand.MODE_BRAKE
                                     for c in plant.commands.messages), 2.0, 'the brake')
    assert plant.sample(brake=False).mode == WinchCommand.MODE_BRAKE
    response = ros_graph.spin_until_future(result_future, 5.0, 'the result')
    assert response.status == STATUS_ABORTED
    assert not response.result.success and 'estop' in response.result.message
    # winch/status is another topic: its estop sample may arrive after the result
    # (a clean-clone CI run had the previous status, the goal rejection, as last)
    ros_graph.spin_until(lambda: plant.status.last.estop, 2.0, 'estop on winch/status')
    # while the estop holds, goals and references are refused
    assert not send_goal(ros_graph, client, distance=0.5).accepted
    plant.publish_reference(0.05)
    assert plant.sample(brake=False).mode == WinchCommand.MODE_BRAKE
    plant.estop.publish(Bool(data=False))
    ros_graph.spin_for(0.1)
    assert plant.sample().mode == WinchCommand.MODE_BRAKE        # stays braked after release


def test_cancel_decelerates_and_brakes(ros_graph):
    plant = FakePlant(ros_graph, parameters={'load_mass': 16.0, 'feedback_timeout': 30.0})
    plant.sample()
    client = action_client(ros_graph)
    handle = send_goal(ros_graph, client, distance=1.0, max_speed=0.05)
    assert handle.accepted
    ros_graph.spin_until(lambda: plant.sample(brake=False, current=1.0).mode
                         == WinchCommand.MODE_VOLTAGE, 5.0, 'the landing to start')
    ros_graph.spin_for(0.05)
    assert plant.status.last.mode_name == 'soft_landing'
    for _ in range(5):
        plant.sample(brake=False, current=1.0, wire_speed=0.04)
    result_future = handle.get_result_async()
    ros_graph.spin_until_future(handle.cancel_goal_async(), 5.0, 'cancel response')
    modes = []
    for _ in range(50):
        command = plant.sample(brake=False, current=1.0, wire_speed=0.0)
        modes.append(command.mode)
        if result_future.done():
            break
    response = ros_graph.spin_until_future(result_future, 5.0, 'the result')
    assert response.status == STATUS_CANCELED
    assert 'canceled' in response.result.message and not response.result.success
    assert modes[-1] == WinchCommand.MODE_BRAKE
    # the server takes a new goal afterwards
    assert send_goal(ros_graph, client, distance=0.5).accepted
