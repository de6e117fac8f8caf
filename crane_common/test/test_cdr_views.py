"""The CDR view decoders against rclpy's own serialization (crane_common.cdr_views).

Every decoder reads what ``rclpy.serialization.serialize_message`` writes for random
messages (random frame ids and names move every later field through each alignment),
field by field, bit for bit (NaN and -0.0 included); bytes it cannot read raise
``ValueError`` (``struct.error`` for short data), never anything else; and the
subscription helper hands a node the same fields over DDS as a plain subscription.
"""

import math
import struct

from builtin_interfaces.msg import Time
from crane_bringup.testing import DomainLease
from crane_common import cdr_views
from crane_msgs.msg import (ActuatorCurrents, AdcFrame, DigitalInputs, JointReference,
                            WinchCommand, WinchFeedback)
from hypothesis import given, settings, strategies as st
import pytest
import rclpy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

DOUBLES = st.floats(allow_nan=True, allow_infinity=True, width=64)
TEXT = st.text(alphabet=st.characters(codec='utf-8', exclude_characters='\x00'),
               max_size=12)
SEC = st.integers(-2 ** 31, 2 ** 31 - 1)
NANOSEC = st.integers(0, 2 ** 32 - 1)


def _header(draw, msg):
    msg.header.stamp = Time(sec=draw(SEC), nanosec=draw(NANOSEC))
    msg.header.frame_id = draw(TEXT)


@st.composite
def imus(draw):
    msg = Imu()
    _header(draw, msg)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (
        draw(st.lists(DOUBLES, min_size=4, max_size=4)))
    for vector in (msg.angular_velocity, msg.linear_acceleration):
        vector.x, vector.y, vector.z = draw(st.lists(DOUBLES, min_size=3, max_size=3))
    for name in ('orientation_covariance', 'angular_velocity_covariance',
                 'linear_acceleration_covariance'):
        setattr(msg, name, draw(st.lists(DOUBLES, min_size=9, max_size=9)))
    return msg


def names_then_doubles(message_type, names_field, sequence_fields):
    """Return a strategy of ``message_type``: random header, names and double sequences."""
    @st.composite
    def messages(draw):
        msg = message_type()
        _header(draw, msg)
        setattr(msg, names_field, draw(st.lists(TEXT, max_size=5)))
        for name in sequence_fields:
            setattr(msg, name, draw(st.lists(DOUBLES, max_size=5)))
        return msg
    return messages()


@st.composite
def clocks(draw):
    return Clock(clock=Time(sec=draw(SEC), nanosec=draw(NANOSEC)))


@st.composite
def adc_frames(draw):
    msg = AdcFrame()
    _header(draw, msg)
    msg.channels = draw(st.lists(TEXT, max_size=8))
    msg.counts = draw(st.lists(st.integers(-2 ** 15, 2 ** 15 - 1), max_size=8))
    return msg


@st.composite
def digital_inputs(draw):
    msg = DigitalInputs()
    _header(draw, msg)
    msg.channels = draw(st.lists(TEXT, max_size=8))
    msg.state = draw(st.lists(st.booleans(), max_size=8))
    return msg


@st.composite
def winch_feedbacks(draw):
    msg = WinchFeedback()
    _header(draw, msg)
    for name in ('wire_on_reel', 'wire_speed', 'motor_current', 'motor_voltage',
                 'wire_tension'):
        setattr(msg, name, draw(DOUBLES))
    msg.slack_wire = draw(st.booleans())
    msg.brake_engaged = draw(st.booleans())
    return msg


@st.composite
def winch_commands(draw):
    msg = WinchCommand()
    _header(draw, msg)
    msg.mode = draw(st.integers(0, 255))
    msg.voltage = draw(DOUBLES)
    msg.speed = draw(DOUBLES)
    return msg


STRATEGIES = {
    'sensor_msgs/msg/Imu': imus(),
    'sensor_msgs/msg/JointState': names_then_doubles(
        JointState, 'name', ('position', 'velocity', 'effort')),
    'crane_msgs/msg/JointReference': names_then_doubles(
        JointReference, 'name', ('position', 'velocity', 'acceleration')),
    'rosgraph_msgs/msg/Clock': clocks(),
    'crane_msgs/msg/AdcFrame': adc_frames(),
    'crane_msgs/msg/DigitalInputs': digital_inputs(),
    'crane_msgs/msg/ActuatorCurrents': names_then_doubles(
        ActuatorCurrents, 'joints', ('current',)),
    'crane_msgs/msg/WinchFeedback': winch_feedbacks(),
    'crane_msgs/msg/WinchCommand': winch_commands(),
}


def _same(a, b):
    """Bitwise equality of floats (NaN == NaN, -0.0 != 0.0), plain equality otherwise."""
    if isinstance(a, float) or isinstance(b, float):
        return struct.pack('<d', a) == struct.pack('<d', b)
    return a == b


def assert_view_equals(view, msg, path='msg'):
    """Assert every field of the ROS message ``msg`` equals the view's, recursively."""
    for field in msg.get_fields_and_field_types():
        expected, actual = getattr(msg, field), getattr(view, field)
        where = '%s.%s' % (path, field)
        if hasattr(expected, 'get_fields_and_field_types'):
            if isinstance(expected, Time):
                assert isinstance(actual, Time), where
            assert_view_equals(actual, expected, where)
        elif isinstance(expected, (str, bool, int, float)):
            assert type(actual) is type(expected), where
            assert _same(actual, expected), '%s: %r != %r' % (where, actual, expected)
        else:  # sequences and fixed arrays (list, array.array, numpy)
            expected, actual = list(expected), list(actual)
            assert len(actual) == len(expected), where
            for i, (a, e) in enumerate(zip(actual, expected)):
                e = e.item() if hasattr(e, 'item') else e
                assert _same(a, e), '%s[%d]: %r != %r' % (where, i, a, e)


def test_every_decoder_has_a_strategy_and_a_message_type():
    assert set(cdr_views.DECODERS) == set(STRATEGIES)
    for message in (Imu, JointState, JointReference, Clock, AdcFrame, DigitalInputs,
                    ActuatorCurrents, WinchFeedback, WinchCommand):
        assert cdr_views.decoder_for(message) is cdr_views.DECODERS[
            cdr_views.type_name(message)]
    assert cdr_views.decoder_for(Float64) is None


@pytest.mark.parametrize('name', sorted(STRATEGIES))
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_views_equal_the_messages_rclpy_serialized(name, data):
    msg = data.draw(STRATEGIES[name])
    serialized = serialize_message(msg)
    assert serialized[:4] == b'\x00\x01\x00\x00'  # CDR_LE: the fast path is exercised
    assert_view_equals(cdr_views.DECODERS[name](serialized), msg)


@pytest.mark.parametrize('name', sorted(STRATEGIES))
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_truncated_or_corrupt_bytes_raise_value_errors_only(name, data):
    msg = data.draw(STRATEGIES[name])
    serialized = bytearray(serialize_message(msg))
    decoder = cdr_views.DECODERS[name]
    # rmw's buffer can end in a few bytes past the data (seen: 8), so the shortest
    # prefix that decodes is found from the end: every shorter one must raise a
    # ValueError (or struct.error), anything else fails here, and the view of the
    # shortest one is the whole message (the decoder read nothing past it)
    shortest = len(serialized)
    for cut in range(len(serialized), -1, -1):
        try:
            decoder(bytes(serialized[:cut]))
        except (ValueError, struct.error):
            break
        shortest = cut
    assert shortest > 4
    assert_view_equals(decoder(bytes(serialized[:shortest])), msg)
    for cut in range(shortest):
        with pytest.raises((ValueError, struct.error)):
            decoder(bytes(serialized[:cut]))
    # a length or count field overwritten with garbage: decoded or a ValueError
    position = data.draw(st.integers(4, len(serialized) - 4))
    serialized[position:position + 4] = struct.pack('<I', data.draw(
        st.integers(0, 2 ** 32 - 1)))
    try:
        decoder(bytes(serialized))
    except (ValueError, struct.error):
        pass


def test_big_endian_cdr_is_read_and_other_encapsulations_are_refused():
    # crane_msgs/WinchCommand by hand, CDR_BE: stamp, frame_id 'a', mode (data offset
    # 14), one byte of padding, 2 doubles at data offset 16
    big = (b'\x00\x00\x00\x00' + struct.pack('>iII', 7, 8, 2) + b'a\x00'
           + b'\x02' + b'\x00' + struct.pack('>dd', 1.5, -2.25))
    view = cdr_views.decode_winch_command(big)
    assert (view.header.stamp.sec, view.header.stamp.nanosec) == (7, 8)
    assert view.header.frame_id == 'a'
    assert (view.mode, view.voltage, view.speed) == (2, 1.5, -2.25)
    little = serialize_message(WinchCommand(mode=2, voltage=1.5, speed=-2.25))
    xcdr2 = b'\x00\x07' + little[2:]
    with pytest.raises(cdr_views.UnsupportedEncoding):
        cdr_views.decode_winch_command(xcdr2)


class _FakeNode:
    """Records the subscription create_view_subscription asks for."""

    def create_subscription(self, msg_type, topic, callback, qos, raw=False):
        self.args = (msg_type, topic, callback, qos, raw)
        return 'subscription'


def test_the_helper_decodes_falls_back_and_drops_what_it_cannot_read():
    node, received, dropped = _FakeNode(), [], []
    cdr_views.create_view_subscription(node, WinchFeedback, 'io/winch', received.append,
                                       5, on_undecodable=lambda *a: dropped.append(a))
    msg_type, topic, on_serialized, qos, raw = node.args
    assert (msg_type, topic, qos, raw) == (WinchFeedback, 'io/winch', 5, True)
    msg = WinchFeedback(wire_on_reel=1.25, slack_wire=True)
    msg.header.frame_id = 'reel'
    little = serialize_message(msg)
    on_serialized(little)
    assert_view_equals(received[-1], msg)
    assert not isinstance(received[-1], WinchFeedback)
    # XCDR2 (PLAIN_CDR2, little endian; what another DDS vendor may send): rclpy reads it
    xcdr2 = (b'\x00\x07\x00\x00' + struct.pack('<iII', 7, 8, 3) + b'ab\x00' + b'\x02'
             + struct.pack('<dd', 1.5, -2.25))
    cdr_views.create_view_subscription(node, WinchCommand, 'io/winch_command',
                                       received.append, 1,
                                       on_undecodable=lambda *a: dropped.append(a))
    on_command = node.args[2]
    on_command(xcdr2)
    assert isinstance(received[-1], WinchCommand)
    assert (received[-1].mode, received[-1].voltage, received[-1].speed) == (2, 1.5, -2.25)
    assert not dropped
    # an encapsulation nobody reads, and bytes cut short: dropped and reported
    on_command(b'\x00\x42' + xcdr2[2:])
    on_serialized(little[:10])
    assert len(received) == 2
    assert [topic for topic, _ in dropped] == ['io/winch_command', 'io/winch']
    assert all('undecodable message' in reason for _, reason in dropped)
    # no decoder: a plain subscription
    cdr_views.create_view_subscription(node, Float64, 'x', received.append, 1)
    assert node.args == (Float64, 'x', received.append, 1, False)


def test_a_node_gets_the_same_fields_over_dds_as_from_a_plain_subscription():
    lease = DomainLease()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    try:
        node = rclpy.create_node('cdr_views_test', context=context,
                                 start_parameter_services=False)
        views, plain = [], []
        cdr_views.create_view_subscription(node, JointState, 'js', views.append, 10)
        node.create_subscription(JointState, 'js', plain.append, 10)
        publisher = node.create_publisher(JointState, 'js', 10)
        sent = JointState(name=['lower_arm_joint', 'upper_arm_joint'],
                          position=[0.25, -math.inf], velocity=[math.nan, 1e-300])
        sent.header.stamp = Time(sec=12, nanosec=345)
        sent.header.frame_id = 'base_link'
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        for _ in range(200):
            if views and plain:
                break
            publisher.publish(sent)
            executor.spin_once(timeout_sec=0.05)
        assert views and plain, 'no message over DDS in 10 s'
        assert_view_equals(views[0], plain[0])
        assert_view_equals(views[0], sent)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        lease.release()
