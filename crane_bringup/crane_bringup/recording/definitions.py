"""Message definitions, type hashes and QoS profiles in rosbag2's MCAP form.

The complete ``ros2msg`` definition of a type (:func:`message_definition`, rosbag2's
``LocalMessageDefinitionSource``), its RIHS01 hash (:func:`type_description_hash`), exact
CDR serialization (:func:`serialize_message_exact`), header stamps of raw CDR
(:func:`header_stamp_ns`) and the ``offered_qos_profiles`` YAML form (:func:`qos_to_dict`).
"""

import importlib
import json
import os
import re
import struct


#: rosbag2's delimiter line between the definitions of a complete message definition.
DEFINITION_SEPARATOR = '=' * 80
#: Primitive .msg field types (rosbag2's PRIMITIVE_TYPES).
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
# rosbag2's MSG_FIELD_TYPE_REGEX: the type token at the start of a field / constant line.
_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
#: rosbag2's spelling of an infinite QoS duration.
_INFINITE_NS = 9223372036854775807


# -- message definitions -------------------------------------------------------------------
def split_type_name(type_name):
    """Return ``(package, interface_kind, name)`` of ``pkg/msg/Type`` or ``pkg/Type``."""
    parts = type_name.split('/')
    if len(parts) == 2 and all(parts):
        return parts[0], 'msg', parts[1]
    if len(parts) == 3 and all(parts):
        return parts[0], parts[1], parts[2]
    raise ValueError('message type name %r is not pkg/msg/Type or pkg/Type' % (type_name,))


def canonical_type_name(type_name):
    """Return ``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``."""
    return '/'.join(split_type_name(type_name))


def _share_directory(package):
    """Return ``share/<package>`` from the ament index (AMENT_PREFIX_PATH)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory(package)
    except ImportError:
        pass
    except Exception as error:  # PackageNotFoundError, ValueError
        raise LookupError('package %r is not in the ament index (AMENT_PREFIX_PATH): %s'
                          % (package, error)) from None
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = os.path.join(prefix, 'share', package)
        if prefix and os.path.isdir(path):
            return path
    raise LookupError('package %r is not in the ament index (AMENT_PREFIX_PATH)' % package)


def _interface_file(type_name, extension):
    package, kind, name = split_type_name(type_name)
    path = os.path.join(_share_directory(package), kind, name + extension)
    if not os.path.isfile(path):
        raise LookupError('no %s file for %s (looked for %s)' % (extension, type_name, path))
    return path


def _msg_dependencies(text, package):
    """Return the sorted set of non-primitive field types of a .msg text (rosbag2's rule)."""
    dependencies = set()
    for match in _FIELD_TYPE_RE.finditer(text):
        token = match.group(1)
        if token in PRIMITIVE_TYPES:
            continue
        dependencies.add(token if '/' in token else '%s/%s' % (package, token))
    return sorted(dependencies)


def message_definition(type_name):
    """Return the complete ``ros2msg`` definition of ``type_name`` as rosbag2 writes it.

    The root type's ``.msg`` text, then for each dependency (depth first, each once) a
    newline, 80 ``=``, ``MSG: pkg/Type`` and that type's text.  Read from
    ``share/<pkg>/msg/<Type>.msg`` in the ament index.
    """
    seen = set()
    texts = {}

    def text_of(name):
        if name not in texts:
            with open(_interface_file(name, '.msg'), encoding='utf-8') as stream:
                texts[name] = stream.read()
        return texts[name]

    def append(name, depth):
        if depth <= 0:
            raise ValueError('message definition of %s nests too deeply' % type_name)
        text = text_of(name)
        result = text
        for dependency in _msg_dependencies(text, split_type_name(name)[0]):
            if dependency not in seen:
                seen.add(dependency)
                result += '\n%s\nMSG: %s\n' % (DEFINITION_SEPARATOR, dependency)
                result += append(dependency, depth - 1)
        return result

    return append(type_name, 50)


def type_description_hash(type_name):
    """Return the RIHS01 type hash of ``type_name`` from its ``.json`` type description.

    rosidl installs ``share/<pkg>/msg/<Type>.json`` next to the ``.msg``; its
    ``type_hashes`` entry for the type is what rosbag2 stores as
    ``type_description_hash``.  Returns '' if the file is missing.
    """
    name = canonical_type_name(type_name)
    try:
        with open(_interface_file(name, '.json'), encoding='utf-8') as stream:
            description = json.load(stream)
    except (LookupError, OSError, ValueError):
        return ''
    for entry in description.get('type_hashes', ()):
        if entry.get('type_name') == name:
            return entry.get('hash_string', '')
    return ''


def import_message_type(type_name):
    """Return the Python class of a ROS message type (``pkg/msg/Type``)."""
    package, kind, name = split_type_name(type_name)
    try:
        module = importlib.import_module('%s.%s' % (package, kind))
        return getattr(module, name)
    except (ImportError, AttributeError) as error:
        raise LookupError('cannot import message type %s: %s' % (type_name, error)) from None


def serialize_message_exact(msg):
    """Return the CDR bytes of a ROS message, exactly as a subscriber receives them.

    ``rclpy.serialization.serialize_message`` (rmw_fastrtps) returns a buffer of the
    *estimated* size, with a few uninitialised trailing bytes that strict readers such
    as rosbags reject ("CDR message size mismatch").  The exact size is the shortest
    prefix that deserializes (found by bisection; a prefix that is too short fails).
    Use this when writing a recording from messages made in-process.
    """
    from rclpy.serialization import deserialize_message, serialize_message
    data = serialize_message(msg)
    msg_class = type(msg)

    def decodes(length):
        try:
            deserialize_message(data[:length], msg_class)
            return True
        except Exception:
            return False

    # Invariant: the 4-byte encapsulation header alone never decodes; the whole buffer does.
    low, high = 4, len(data)
    while high - low > 1:
        middle = (low + high) // 2
        if decodes(middle):
            high = middle
        else:
            low = middle
    return data[:high]


def header_first(msg_class):
    """Return True if the message type's first field is a ``std_msgs/Header``."""
    fields = msg_class.get_fields_and_field_types()
    first = next(iter(fields.values()), None)
    return first in ('std_msgs/Header', 'std_msgs/msg/Header')


def header_stamp_ns(data):
    """Return ``header.stamp`` [ns] read from the CDR bytes of a Header-first message.

    CDR: 4-byte encapsulation header (byte 1: 1 = little endian), then ``int32 sec``,
    ``uint32 nanosec``.  Returns None if the bytes are too short.
    """
    if len(data) < 12:
        return None
    sec, nanosec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    return sec * 1000000000 + nanosec


# -- QoS in rosbag2's YAML form --------------------------------------------------------------
def _duration_dict(duration):
    nanoseconds = getattr(duration, 'nanoseconds', None)
    if nanoseconds is None or nanoseconds < 0 or nanoseconds >= _INFINITE_NS:
        nanoseconds = _INFINITE_NS
    sec, nsec = divmod(int(nanoseconds), 1000000000)
    return {'sec': sec, 'nsec': nsec}


def qos_to_dict(qos):
    """Return an rclpy QoSProfile as a rosbag2 (metadata version 9) QoS dict."""
    def policy_name(value):
        return getattr(value, 'name', str(value)).lower()

    return {
        'history': policy_name(qos.history),
        'depth': int(qos.depth),
        'reliability': policy_name(qos.reliability),
        'durability': policy_name(qos.durability),
        'deadline': _duration_dict(qos.deadline),
        'lifespan': _duration_dict(qos.lifespan),
        'liveliness': policy_name(qos.liveliness),
        'liveliness_lease_duration': _duration_dict(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }
