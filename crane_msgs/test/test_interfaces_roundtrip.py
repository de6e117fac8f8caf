"""Every custom interface crosses a process boundary intact (issue 2 acceptance)."""

import os
import sys

import crane_msgs.action
import crane_msgs.msg
import pytest
from rclpy.action import ActionClient

PEER = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'interface_peer.py')
MESSAGE_TYPES = ['AdcFrame', 'DigitalInputs', 'WinchFeedback', 'ActuatorCurrents',
                 'WinchCommand', 'EstimatorState', 'JointReference', 'ControllerStatus',
                 'WinchStatus']


def _value(field_type, seed):
    """Return a non-default value of a rosidl field type string."""
    if field_type.startswith('sequence<'):
        inner = field_type[len('sequence<'):-1]
        return [_value(inner, seed + k) for k in range(3)]
    if field_type == 'string':
        return 'value_%d' % seed
    if field_type == 'boolean':
        return seed % 2 == 0
    if field_type in ('float64', 'double', 'float32', 'float'):
        return 0.125 * seed - 3.5
    if field_type == 'int16':
        return -32768 + 1000 * seed
    if field_type in ('uint8', 'octet'):
        return (7 * seed) % 3
    if field_type == 'std_msgs/Header':
        from std_msgs.msg import Header
        header = Header()
        header.stamp.sec = 1000 + seed
        header.stamp.nanosec = 123456 + seed
        header.frame_id = 'frame_%d' % seed
        return header
    raise AssertionError('no test value for field type %s' % field_type)


def filled(msg_type):
    """Return a message of ``msg_type`` with every field set to a non-default value."""
    msg = msg_type()
    for index, (field, field_type) in enumerate(msg_type.get_fields_and_field_types().items()):
        setattr(msg, field, _value(field_type, index + 1))
    return msg


@pytest.mark.ros
def test_every_message_type_round_trips(ros_graph):
    peer = ros_graph.start_process([sys.executable, PEER], label='interface_peer')
    assert peer.alive()
    for name in MESSAGE_TYPES:
        msg_type = getattr(crane_msgs.msg, name)
        sent = filled(msg_type)
        assert sent != msg_type(), 'the filler must change every message from its default'
        collector = ros_graph.collect(msg_type, 'roundtrip/out/' + name)
        pub = ros_graph.publisher(msg_type, 'roundtrip/in/' + name)
        ros_graph.wait_for_subscribers(pub, timeout=20.0)
        ros_graph.spin_until(lambda: collector.subscription.get_publisher_count() > 0, 20.0,
                             'peer publisher of %s' % name)
        pub.publish(sent)
        received = ros_graph.wait_for_messages(collector, 1, timeout=10.0,
                                               what='echo of %s' % name)
        for field in msg_type.get_fields_and_field_types():
            assert getattr(received, field) == getattr(sent, field), (name, field)
        assert received == sent


@pytest.mark.ros
def test_soft_land_goal_to_action_server_in_other_process(ros_graph):
    ros_graph.start_process([sys.executable, PEER], label='interface_peer')
    client = ActionClient(ros_graph.node, crane_msgs.action.SoftLand, 'soft_land')
    ros_graph.spin_until(client.server_is_ready, 20.0, 'SoftLand action server')
    goal = crane_msgs.action.SoftLand.Goal(distance=2.5, max_speed=0.1)
    feedback = []
    goal_future = client.send_goal_async(goal, feedback_callback=feedback.append)
    handle = ros_graph.spin_until_future(goal_future, 10.0, 'goal acceptance')
    assert handle.accepted
    result = ros_graph.spin_until_future(handle.get_result_async(), 10.0, 'result').result
    assert result.success
    assert result.distance_lowered == pytest.approx(2.5)
    assert result.touchdown_speed == pytest.approx(0.01)
    assert result.message == 'peer landed 2.500 m'
    ros_graph.spin_until(lambda: feedback, 5.0, 'feedback')
    assert feedback[0].feedback.path_parameter == pytest.approx(1.25)
    client.destroy()
