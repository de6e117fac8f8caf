"""Decoding of the lab's hot serialized messages into light views (node plumbing).

Why.  rclpy hands a subscription callback a message object that it builds from the C
message: every nested message is a Python object made by its generated ``__init__``
(which also makes its default members: three ``numpy.zeros(9)`` for an ``Imu``), and
every field goes through a property setter.  In a node process woken at 100 Hz that is
the larger part of the cost of a received message: a reader that takes the serialized
bytes (``raw=True``) and decodes them with :func:`decode_imu` costs a fraction of the CPU
of a reader of ``Imu`` objects (``bench/bench_wakeup.py`` measures node callbacks).

What.  :func:`decoder_for` returns, for the message types the lab's nodes receive on
every control period, a function that turns the serialized bytes (CDR, as rmw_fastrtps
puts them on the wire) into a view: an object with the message's field names, nested
the same way (``msg.header.stamp.sec``, ``msg.angular_velocity.y``).  ``header.stamp``
is a real ``builtin_interfaces/Time``, so a node may put it into a message it
publishes; sequences and fixed arrays are tuples (read-only), strings ``str``.
:func:`create_view_subscription` subscribes with ``raw=True`` and decodes; a type
without a decoder gets a plain subscription.

Encoding.  Plain CDR (XCDR1, encapsulation ``CDR_LE`` 0x0001 or ``CDR_BE`` 0x0000):
primitives aligned to their size relative to the first byte after the 4-byte
encapsulation header, a string is a uint32 length (with the terminating NUL) and its
bytes, a sequence a uint32 count and its elements.  Bytes in any other encapsulation
(XCDR2 from another DDS vendor) raise :class:`UnsupportedEncoding`, and the
subscription falls back to rclpy's own ``deserialize_message``.  Every decoder is
checked field by field against rclpy's serialization of random messages
(test/test_cdr_views.py).
"""

import struct
from types import SimpleNamespace

from builtin_interfaces.msg import Time

__all__ = ['UnsupportedEncoding', 'decoder_for', 'create_view_subscription',
           'DECODERS']

#: first two bytes of the encapsulation header -> struct byte-order character
_BYTE_ORDER = {b'\x00\x01': '<', b'\x00\x00': '>'}
#: the serialized data starts after the 4-byte encapsulation header
_ORIGIN = 4

_U32 = {'<': struct.Struct('<I'), '>': struct.Struct('>I')}
_STAMP = {'<': struct.Struct('<iI'), '>': struct.Struct('>iI')}


class UnsupportedEncoding(ValueError):
    """The bytes are not plain CDR (XCDR1) of a known byte order."""


def _byte_order(data):
    order = _BYTE_ORDER.get(bytes(data[:2]))
    if order is None:
        raise UnsupportedEncoding('encapsulation %r is not plain CDR (XCDR1)'
                                  % bytes(data[:4]))
    return order


def _align(offset, size):
    """Return ``offset`` moved up to a multiple of ``size`` from the data origin."""
    return offset + (-(offset - _ORIGIN) % size)


def _string(data, offset, order):
    """Return (str, next offset) of the CDR string at ``offset`` (aligned here)."""
    offset = _align(offset, 4)
    (length,) = _U32[order].unpack_from(data, offset)
    offset += 4
    end = offset + length
    if end > len(data):
        raise ValueError('string of %d bytes runs past the end of the data' % length)
    # the length counts the terminating NUL
    text = bytes(data[offset:end - 1]).decode('utf-8') if length > 1 else ''
    return text, end


def _strings(data, offset, order):
    """Return (list of str, next offset) of a CDR ``string[]``."""
    offset = _align(offset, 4)
    (count,) = _U32[order].unpack_from(data, offset)
    offset += 4
    if count > len(data) - offset:  # every element takes at least 4 bytes
        raise ValueError('string sequence of %d elements runs past the end' % count)
    names = []
    for _ in range(count):
        text, offset = _string(data, offset, order)
        names.append(text)
    return names, offset


def _sequence(data, offset, order, code, size):
    """Return (tuple, next offset) of a CDR sequence of ``struct`` type ``code``."""
    offset = _align(offset, 4)
    (count,) = _U32[order].unpack_from(data, offset)
    offset = _align(offset + 4, size) if count else offset + 4
    end = offset + count * size
    if end > len(data):
        raise ValueError('sequence of %d elements runs past the end of the data' % count)
    return struct.unpack_from('%s%d%s' % (order, count, code), data, offset), end


def _doubles(data, offset, order, count):
    """Return (tuple, next offset) of ``count`` float64 (a fixed array or members)."""
    offset = _align(offset, 8)
    return struct.unpack_from('%s%dd' % (order, count), data, offset), offset + 8 * count


def _header(data, order):
    """Return (header view, next offset) of the std_msgs/Header every type starts with."""
    sec, nanosec = _STAMP[order].unpack_from(data, _ORIGIN)
    frame_id, end = _string(data, _ORIGIN + 8, order)
    return SimpleNamespace(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id), end


def _vector3(values):
    return SimpleNamespace(x=values[0], y=values[1], z=values[2])


def decode_imu(data):
    """Return a view of a serialized ``sensor_msgs/Imu``."""
    order = _byte_order(data)
    header, offset = _header(data, order)
    values, _ = _doubles(data, offset, order, 37)
    return SimpleNamespace(
        header=header,
        orientation=SimpleNamespace(x=values[0], y=values[1], z=values[2], w=values[3]),
        orientation_covariance=values[4:13],
        angular_velocity=_vector3(values[13:16]),
        angular_velocity_covariance=values[16:25],
        linear_acceleration=_vector3(values[25:28]),
        linear_acceleration_covariance=values[28:37])


_FLOAT64 = ('d', 8)


def _names_then_sequences(data, names_field, sequences):
    """Return a view of a Header, a ``string[]`` and sequences, in that order.

    :param sequences: ``(field, (struct code, element size))`` per sequence.
    """
    order = _byte_order(data)
    header, offset = _header(data, order)
    fields = {}
    fields[names_field], offset = _strings(data, offset, order)
    for field, (code, size) in sequences:
        fields[field], offset = _sequence(data, offset, order, code, size)
    return SimpleNamespace(header=header, **fields)


def decode_joint_state(data):
    """Return a view of a serialized ``sensor_msgs/JointState``."""
    return _names_then_sequences(data, 'name', (
        ('position', _FLOAT64), ('velocity', _FLOAT64), ('effort', _FLOAT64)))


def decode_joint_reference(data):
    """Return a view of a serialized ``crane_msgs/JointReference``."""
    return _names_then_sequences(data, 'name', (
        ('position', _FLOAT64), ('velocity', _FLOAT64), ('acceleration', _FLOAT64)))


def decode_clock(data):
    """Return a view of a serialized ``rosgraph_msgs/Clock``."""
    order = _byte_order(data)
    sec, nanosec = _STAMP[order].unpack_from(data, _ORIGIN)
    return SimpleNamespace(clock=Time(sec=sec, nanosec=nanosec))


def decode_adc_frame(data):
    """Return a view of a serialized ``crane_msgs/AdcFrame``."""
    return _names_then_sequences(data, 'channels', (('counts', ('h', 2)),))


def decode_digital_inputs(data):
    """Return a view of a serialized ``crane_msgs/DigitalInputs``."""
    return _names_then_sequences(data, 'channels', (('state', ('?', 1)),))


def decode_actuator_currents(data):
    """Return a view of a serialized ``crane_msgs/ActuatorCurrents``."""
    return _names_then_sequences(data, 'joints', (('current', _FLOAT64),))


def decode_winch_feedback(data):
    """Return a view of a serialized ``crane_msgs/WinchFeedback``."""
    order = _byte_order(data)
    header, offset = _header(data, order)
    values, offset = _doubles(data, offset, order, 5)
    slack_wire, brake_engaged = struct.unpack_from(order + '??', data, offset)
    return SimpleNamespace(header=header, wire_on_reel=values[0], wire_speed=values[1],
                           motor_current=values[2], motor_voltage=values[3],
                           wire_tension=values[4], slack_wire=slack_wire,
                           brake_engaged=brake_engaged)


def decode_winch_command(data):
    """Return a view of a serialized ``crane_msgs/WinchCommand``."""
    order = _byte_order(data)
    header, offset = _header(data, order)
    (mode,) = struct.unpack_from(order + 'B', data, offset)
    (voltage, speed), _ = _doubles(data, offset + 1, order, 2)
    return SimpleNamespace(header=header, mode=mode, voltage=voltage, speed=speed)


#: decoder per ROS type name (``package/msg/Name``)
DECODERS = {
    'sensor_msgs/msg/Imu': decode_imu,
    'sensor_msgs/msg/JointState': decode_joint_state,
    'crane_msgs/msg/JointReference': decode_joint_reference,
    'rosgraph_msgs/msg/Clock': decode_clock,
    'crane_msgs/msg/AdcFrame': decode_adc_frame,
    'crane_msgs/msg/DigitalInputs': decode_digital_inputs,
    'crane_msgs/msg/ActuatorCurrents': decode_actuator_currents,
    'crane_msgs/msg/WinchFeedback': decode_winch_feedback,
    'crane_msgs/msg/WinchCommand': decode_winch_command,
}


def type_name(msg_type):
    """Return ``package/msg/Name`` of a generated message class."""
    package = msg_type.__module__.split('.')[0]
    return '%s/msg/%s' % (package, msg_type.__name__)


def decoder_for(msg_type):
    """Return the view decoder of ``msg_type`` (a message class), or None."""
    return DECODERS.get(type_name(msg_type))


def create_view_subscription(node, msg_type, topic, callback, qos, on_undecodable=None):
    """Subscribe ``callback`` to ``topic`` with views of its messages (or plain messages).

    With a decoder (:func:`decoder_for`) the subscription takes the serialized bytes
    and hands ``callback`` the view; bytes in another encapsulation are deserialized by
    rclpy instead (same fields, a real message).  Bytes that neither can read are
    dropped, and ``on_undecodable(topic, reason)`` is called (the node's throttled
    rejection log); the callback never sees them.  Without a decoder it is
    ``node.create_subscription``.
    """
    decoder = decoder_for(msg_type)
    if decoder is None:
        return node.create_subscription(msg_type, topic, callback, qos)
    from rclpy.serialization import deserialize_message

    def drop(error):
        if on_undecodable is not None:
            on_undecodable(topic, 'undecodable message: %s' % error)

    def on_serialized(data):
        try:
            view = decoder(data)
        except UnsupportedEncoding:
            try:
                view = deserialize_message(data, msg_type)
            except Exception as error:  # noqa: BLE001 - malformed bytes: dropped
                return drop(error)
        except (struct.error, ValueError) as error:
            return drop(error)
        callback(view)

    return node.create_subscription(msg_type, topic, on_serialized, qos, raw=True)
