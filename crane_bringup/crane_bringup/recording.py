"""Record ROS 2 topics into MCAP files that rosbag2, PlotJuggler and Foxglove read.

There is no rosbag2 / ``ros2 bag`` in the PyPI build of ROS 2 Jazzy, so the lab records
with the ``mcap`` library directly, following rosbag2's MCAP conventions
(rosbag2_storage_mcap, docs/message_definition_encoding.md of ros2/rosbag2):

* profile ``ros2``; one schema per message type, named ``pkg/msg/Type``, encoding
  ``ros2msg``, data = the *complete* message definition: the type's ``.msg`` text, then for
  every nested type (depth first, each once) a line of 80 ``=``, a line
  ``MSG: pkg/Type`` and that type's ``.msg`` text, exactly as rosbag2's
  ``LocalMessageDefinitionSource`` builds it from ``share/<pkg>/msg/<Type>.msg``;
* one channel per topic, message encoding ``cdr``, channel metadata
  ``offered_qos_profiles`` (YAML, rosbag2 format version 9) and ``topic_type_hash``;
* messages are the raw CDR bytes of a ``raw=True`` subscription (no deserialization on
  the recording path); ``log_time`` = receive time on the node clock (ROS time: sim time
  from ``/clock`` when ``use_sim_time`` is set), ``publish_time`` = the message's
  ``header.stamp`` when the type starts with a ``std_msgs/Header``, else the receive time.

Output layout (chosen by the path):

* ``name.mcap``: one MCAP file;
* anything else: a rosbag2 folder ``name/`` holding ``name_0.mcap`` and a rosbag2
  ``metadata.yaml`` (version 9, storage ``mcap``), the layout of ``ros2 bag record -s mcap``
  (meant for ``ros2 bag info/play`` on a ROS install; checked here with rosbags, which
  also verifies the stored type hashes against the definitions).

Reading: :func:`read_messages` (deserialized messages), :func:`read_raw` (bytes, for
replay), :func:`series` / :func:`multi_series` (numeric time series of a field,
e.g. ``series(path, '/crane/sim/joint_states', 'position[1]')``).  They accept a file or a
folder.  Only :class:`Recorder` needs rclpy; the writer and the readers work without it
(the readers then decode with mcap_ros2's schema-driven decoder).
"""

import argparse
import datetime
import glob
import heapq
import itertools
import importlib
import json
import os
import re
import struct
import sys
import time
from collections import namedtuple

import yaml

from crane_bringup import arguments

#: rosbag2's delimiter line between the definitions of a complete message definition.
DEFINITION_SEPARATOR = '=' * 80
#: Primitive .msg field types (rosbag2's PRIMITIVE_TYPES).
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
# rosbag2's MSG_FIELD_TYPE_REGEX: the type token at the start of a field / constant line.
_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
#: Topics a discovering recorder leaves out (rosbag2 leaves them out too unless asked).
DEFAULT_EXCLUDE = (r'^/rosout$', r'^/parameter_events$', r'/_action/', r'/_')
#: Keep-last depth of the recorder's subscriptions [messages] (bursts in lockstep runs).
RECORDER_QUEUE_DEPTH = 1000
#: rosbag2's spelling of an infinite QoS duration.
_INFINITE_NS = 9223372036854775807

RawMessage = namedtuple('RawMessage', 'topic type_name log_time_ns publish_time_ns data')
RawMessage.__doc__ = """One recorded message as stored: CDR bytes and its two times [ns]."""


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


# -- writer ----------------------------------------------------------------------------------
class RecordingWriter:
    """Write raw CDR messages into an MCAP file (or rosbag2 folder) the rosbag2 way.

    ROS-free (needs only ``mcap`` and the ``.msg`` files in the ament index).

    :param path: ``*.mcap`` for one file, else a rosbag2 folder (must not exist).
    :param compression: MCAP chunk compression, ``'zstd'``, ``'lz4'`` or ``'none'``.
    """

    def __init__(self, path, compression='zstd', chunk_size=1024 * 1024):
        from mcap.writer import CompressionType, Writer
        path = os.fspath(path)
        if not path:
            raise ValueError('recording path is empty')
        if os.path.exists(path):
            raise ValueError('recording %s exists already; not overwriting' % path)
        try:
            compression_type = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                                'none': CompressionType.NONE}[compression]
        except KeyError:
            raise ValueError('compression must be zstd, lz4 or none, not %r'
                             % (compression,)) from None
        self.path = path
        if path.endswith('.mcap'):
            self.folder = None
            self.mcap_path = path
            parent = os.path.dirname(os.path.abspath(path))
            os.makedirs(parent, exist_ok=True)
        else:
            self.folder = path
            os.makedirs(path)
            name = os.path.basename(os.path.normpath(path))
            self.mcap_path = os.path.join(path, name + '_0.mcap')
        self._stream = open(self.mcap_path, 'wb')
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=compression_type)
        self._writer.start(profile='ros2', library='crane_bringup.recording (mcap %s)'
                           % _mcap_version())
        self._schemas = {}
        self._topics = {}   # topic -> dict(channel, type, hash, qos, count)
        self.message_count = 0
        self.start_ns = None
        self.end_ns = None
        self.closed = False

    def add_topic(self, topic, type_name, offered_qos_profiles=(), definition=None):
        """Register ``topic`` of ``type_name`` (``pkg/msg/Type``); return its channel id.

        :param offered_qos_profiles: rosbag2 QoS dicts (:func:`qos_to_dict`) of the
            publishers, stored as channel metadata (``ros2 bag play`` reuses them).
        :param definition: complete ros2msg text; default :func:`message_definition`.
        """
        if topic in self._topics:
            entry = self._topics[topic]
            if entry['type'] != canonical_type_name(type_name):
                raise ValueError('topic %s is recorded as %s, cannot add it as %s'
                                 % (topic, entry['type'], type_name))
            return entry['channel']
        type_name = canonical_type_name(type_name)
        type_hash = type_description_hash(type_name)
        if type_name not in self._schemas:
            text = definition if definition is not None else message_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg', data=text.encode('utf-8'))
        qos = [dict(q) for q in offered_qos_profiles]
        metadata = {'offered_qos_profiles': yaml.safe_dump(qos, sort_keys=False)
                    if qos else ''}
        if type_hash:
            metadata['topic_type_hash'] = type_hash
        channel = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata=metadata)
        self._topics[topic] = {'channel': channel, 'type': type_name, 'hash': type_hash,
                               'qos': qos, 'count': 0}
        return channel

    @property
    def topics(self):
        """Return ``{topic: (type_name, message_count)}`` of what was registered."""
        return {topic: (entry['type'], entry['count']) for topic, entry in self._topics.items()}

    def write(self, topic, data, log_time_ns, publish_time_ns=None):
        """Append one message (CDR bytes) of a registered topic."""
        if self.closed:
            raise ValueError('recording %s is closed' % self.path)
        entry = self._topics.get(topic)
        if entry is None:
            raise ValueError('topic %s was not added to the recording' % topic)
        log_time_ns = int(log_time_ns)
        if log_time_ns < 0:
            raise ValueError('log time of a message on %s is negative (%d ns)'
                             % (topic, log_time_ns))
        publish_time_ns = log_time_ns if publish_time_ns is None else max(0, int(publish_time_ns))
        entry['count'] += 1
        self._writer.add_message(channel_id=entry['channel'], log_time=log_time_ns,
                                 data=bytes(data), publish_time=publish_time_ns,
                                 sequence=entry['count'])
        self.message_count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns

    def bagfile_information(self):
        """Return the rosbag2 ``rosbag2_bagfile_information`` dict (metadata version 9)."""
        start = self.start_ns or 0
        duration = (self.end_ns - self.start_ns) if self.message_count else 0
        name = os.path.basename(self.mcap_path)
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self.message_count,
            'topics_with_message_count': [{
                'topic_metadata': {
                    'name': topic,
                    'type': entry['type'],
                    'serialization_format': 'cdr',
                    'offered_qos_profiles': entry['qos'],
                    'type_description_hash': entry['hash'],
                },
                'message_count': entry['count'],
            } for topic, entry in self._topics.items()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': self.message_count}],
            'custom_data': {},
            'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
        }

    def close(self):
        """Finish the MCAP file (summary, index) and write metadata.yaml for a folder."""
        if self.closed:
            return
        self.closed = True
        info = self.bagfile_information()
        self._writer.add_metadata('rosbag2', {
            'serialized_metadata': yaml.safe_dump(info, sort_keys=False)})
        self._writer.finish()
        self._stream.close()
        if self.folder is not None:
            tmp = os.path.join(self.folder, 'metadata.yaml.tmp')
            with open(tmp, 'w', encoding='utf-8') as stream:
                yaml.safe_dump({'rosbag2_bagfile_information': info}, stream, sort_keys=False)
            os.replace(tmp, os.path.join(self.folder, 'metadata.yaml'))

    def __enter__(self):
        """Use as a context manager (closes on exit)."""
        return self

    def __exit__(self, *exc):
        """Close the recording."""
        self.close()


def _mcap_version():
    try:
        from importlib.metadata import version
        return version('mcap')
    except Exception:
        return '?'


# -- recorder (rclpy) ------------------------------------------------------------------------
class Recorder:
    """Subscribe (raw CDR) to topics of the ROS graph and write them to an MCAP recording.

    :param path: output, see :class:`RecordingWriter` (``.mcap`` file or rosbag2 folder).
    :param topics: topic names to record; None = discover every topic (under
        ``namespace``) periodically and subscribe to new ones as they appear.
    :param node: rclpy node to subscribe on (the caller spins it); None = create node
        ``crane_recorder`` in ``context`` (spin it with :meth:`spin` or your executor).
    :param namespace: discovery only takes topics under this namespace (e.g. ``/crane``).
    :param exclude: regular expressions of topics discovery leaves out.
    :param use_sim_time: record ``log_time`` in sim time (``/clock``).  Sets the
        ``use_sim_time`` parameter of the node.
    :param discovery_period_s: how often to look for new topics (steady clock) [s].
    :param sample_clock_topics: topics (resolved names) whose header stamps are sample
        times: no ``log_time`` is earlier than the newest stamp seen on them.  For a
        lockstep run whose plant sends ``/clock`` with every N-th sample only
        (``lockstep_clock_period``), the node clock lags the samples by up to N-1
        periods; with the plant's sample topics here, a message gets the time of the
        newest sample out, as with a ``/clock`` per sample.

    Units: all times in ns.  Subscriptions take the publishers' reliability (RELIABLE if
    every publisher is, else BEST_EFFORT) and durability (TRANSIENT_LOCAL if every
    publisher is), depth :data:`RECORDER_QUEUE_DEPTH`; publishers that appear later with
    another QoS are not re-matched.  A topic is subscribed once a publisher exists.
    """

    def __init__(self, path, topics=None, node=None, context=None, namespace=None,
                 exclude=DEFAULT_EXCLUDE, use_sim_time=False, discovery_period_s=0.5,
                 compression='zstd', logger=None, sample_clock_topics=()):
        from rclpy.clock import Clock, ClockType
        from rclpy.parameter import Parameter
        if discovery_period_s <= 0:
            raise ValueError('discovery_period_s must be > 0, got %r' % (discovery_period_s,))
        self._own_node = node is None
        if node is None:
            import rclpy
            node = rclpy.create_node(
                'crane_recorder', context=context, parameter_overrides=[
                    Parameter('use_sim_time', value=bool(use_sim_time))])
        elif use_sim_time:
            node.set_parameters([Parameter('use_sim_time', value=True)])
        self.node = node
        self.use_sim_time = bool(use_sim_time)
        self._sample_clock_topics = frozenset(sample_clock_topics)
        self._sample_clock_ns = 0
        self._log = logger or (lambda text: node.get_logger().info(text))
        self.namespace = None
        if namespace:
            self.namespace = '/' + namespace.strip('/')
        self._exclude = [re.compile(pattern) for pattern in (exclude or ())]
        self.requested = None if topics is None else [self._resolve(t) for t in topics]
        self.writer = RecordingWriter(path, compression=compression)
        self._subscriptions = {}
        self._header_first = {}
        #: topic -> newest header stamp recorded [ns] (topics with a std_msgs/Header)
        self.last_stamp_ns = {}
        self._skipped = set()
        self.discover()
        self._timer = node.create_timer(discovery_period_s, self.discover,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _resolve(self, topic):
        if not topic:
            raise ValueError('empty topic name')
        try:
            return self.node.resolve_topic_name(topic)
        except Exception:
            return topic if topic.startswith('/') else '/' + topic

    @property
    def path(self):
        """Return where the recording goes: the .mcap file or the rosbag2 folder."""
        return self.writer.path

    @property
    def subscribed_topics(self):
        """Return the topics being recorded, sorted."""
        return sorted(self._subscriptions)

    @property
    def counts(self):
        """Return ``{topic: messages written}``."""
        return {topic: count for topic, (_, count) in self.writer.topics.items()}

    def _wanted(self, topic):
        if self.requested is not None:
            return topic in self.requested
        if self.namespace and not (topic == self.namespace
                                   or topic.startswith(self.namespace + '/')):
            return False
        return not any(pattern.search(topic) for pattern in self._exclude)

    def discover(self):
        """Subscribe to every wanted topic that has a publisher and is not recorded yet."""
        if self.writer.closed:
            return
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self._subscriptions or topic in self._skipped or not self._wanted(topic):
                continue
            if len(types) != 1:
                self._skip(topic, 'has several types %s' % types)
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            try:
                self._subscribe(topic, types[0], infos)
            except (LookupError, ValueError) as error:
                self._skip(topic, str(error))

    def _skip(self, topic, reason):
        self._skipped.add(topic)
        self.node.get_logger().warn('recorder: not recording %s: %s' % (topic, reason))

    def _subscribe(self, topic, type_name, infos):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        msg_class = import_message_type(type_name)
        offered = [info.qos_profile for info in infos]
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        qos = QoSProfile(
            depth=RECORDER_QUEUE_DEPTH, history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        self.writer.add_topic(topic, type_name, [qos_to_dict(q) for q in offered])
        self._header_first[topic] = header_first(msg_class)
        clock = self.node.get_clock()

        def on_message(data, topic=topic, has_header=self._header_first[topic], clock=clock):
            self._on_message(topic, data, clock.now().nanoseconds, has_header)

        self._subscriptions[topic] = self.node.create_subscription(
            msg_class, topic, on_message, qos, raw=True)
        self._log('recorder: recording %s [%s]' % (topic, type_name))

    def _on_message(self, topic, data, receive_ns, has_header):
        if self.writer.closed:
            return
        stamp_ns = header_stamp_ns(data) if has_header else None
        if stamp_ns is not None and stamp_ns < 0:
            stamp_ns = None
        if stamp_ns is not None and stamp_ns > self.last_stamp_ns.get(topic, -1):
            self.last_stamp_ns[topic] = stamp_ns
            if topic in self._sample_clock_topics and stamp_ns > self._sample_clock_ns:
                self._sample_clock_ns = stamp_ns
        if receive_ns < self._sample_clock_ns:
            receive_ns = self._sample_clock_ns
        if receive_ns <= 0:
            # Sim time before the first /clock: fall back to the stamp (else 0).
            receive_ns = stamp_ns if stamp_ns is not None else 0
        self.writer.write(topic, data, receive_ns,
                          stamp_ns if stamp_ns is not None else receive_ns)

    def spin(self, duration_s=None, executor=None):
        """Spin the node until ``duration_s`` (wall clock) passes or the context shuts down."""
        from rclpy.executors import SingleThreadedExecutor
        own = executor is None
        if own:
            executor = SingleThreadedExecutor(context=self.node.context)
            executor.add_node(self.node)
        deadline = None if duration_s is None else time.monotonic() + duration_s
        try:
            while self.node.context.ok() and (deadline is None or time.monotonic() < deadline):
                executor.spin_once(timeout_sec=0.05)
        finally:
            if own:
                executor.remove_node(self.node)
                executor.shutdown()

    def close(self):
        """Stop recording: drop the subscriptions, finish the file (idempotent)."""
        if self.writer.closed:
            return
        try:
            self.node.destroy_timer(self._timer)
            for subscription in self._subscriptions.values():
                self.node.destroy_subscription(subscription)
        except Exception:  # the context may be shut down already
            pass
        self.writer.close()
        if self._own_node:
            try:
                self.node.destroy_node()
            except Exception:
                pass

    def __enter__(self):
        """Use as a context manager (closes on exit)."""
        return self

    def __exit__(self, *exc):
        """Close the recording."""
        self.close()


# -- reading ---------------------------------------------------------------------------------
def mcap_files(path):
    """Return the MCAP files of a recording (a ``.mcap`` file or a rosbag2 folder)."""
    path = os.fspath(path)
    if os.path.isfile(path):
        return [path]
    if not os.path.isdir(path):
        raise FileNotFoundError('recording %s does not exist' % path)
    metadata = os.path.join(path, 'metadata.yaml')
    if os.path.isfile(metadata):
        with open(metadata, encoding='utf-8') as stream:
            info = (yaml.safe_load(stream) or {}).get('rosbag2_bagfile_information', {})
        files = [os.path.join(path, os.path.basename(name))
                 for name in info.get('relative_file_paths', ())]
        files = [name for name in files if name.endswith('.mcap')]
        if files:
            return files
    files = sorted(glob.glob(os.path.join(path, '*.mcap')))
    if not files:
        raise FileNotFoundError('no .mcap file in %s' % path)
    return files


class RecordingError(ValueError):
    """A recording with nothing readable (cut off inside its MCAP header, or no MCAP)."""


#: MCAP record opcodes the cut-off scan needs (MCAP specification, "Records").
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_MCAP_MAGIC = b'\x89MCAP0\r\n'
#: The files a cut-off warning was printed for: (path, size, mtime) (one warning each).
_WARNED = set()


def _complete(file_path):
    """Return True if ``file_path`` ends with a readable MCAP footer and summary."""
    from mcap.reader import make_reader
    try:
        with open(file_path, 'rb') as stream:
            reader = make_reader(stream)
            reader.get_summary()
        return True
    except Exception:  # noqa: BLE001 - any failure to read the end: a cut-off file
        return False


def _split_records(data, start=0):
    """Yield ``(opcode, body, end offset)`` of the whole records in ``data`` from ``start``.

    Stops before a record that ``data`` holds only in part.
    """
    offset = start
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, offset)
        end = offset + 9 + length
        if end > len(data):
            return
        yield opcode, data[offset + 9:end], end
        offset = end


def _partial_chunk_records(body):
    """Return the whole records at the start of a Chunk record cut off in ``body``.

    The chunk's compressed data are decompressed as a stream (zstd and lz4 frames give
    every byte they can from a prefix), then split into records: the messages written
    before the cut are read, the one the cut went through is not.
    """
    try:
        compression_length, = struct.unpack_from('<I', body, 28)
        name_end = 32 + compression_length
        compression = body[32:name_end].decode('utf-8')
        data = body[name_end + 8:]
        if compression == 'zstd':
            import zstandard
            data = zstandard.ZstdDecompressor().decompressobj().decompress(data)
        elif compression == 'lz4':
            import lz4.frame
            data = lz4.frame.LZ4FrameDecompressor().decompress(data)
        elif compression:
            return []
    except Exception:  # noqa: BLE001 - too little of the chunk to decode anything
        return []
    return [(opcode, record) for opcode, record, _ in _split_records(data)]


def _scan_cut_off(file_path, topics):
    """Yield ``(schema, channel, message)`` of a cut-off MCAP file in file order.

    Reads record by record from the start (a cut-off file has no summary to seek by) up
    to the last whole message, also from a chunk the cut went through; then prints one
    warning naming the file, the messages read, the last log time and the bytes lost.
    :raises RecordingError: the file is cut off inside its magic or header record.
    """
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import breakup_chunk
    import io

    with open(file_path, 'rb') as stream:
        data = stream.read()
    records = _split_records(data, len(_MCAP_MAGIC))
    header = next(records, None)
    if not data.startswith(_MCAP_MAGIC) or header is None or header[0] != _OP_HEADER:
        raise RecordingError(
            '%s is cut off inside its MCAP header (%d bytes): nothing readable; record '
            'it again' % (file_path, len(data)))
    schemas, channels = {}, {}
    counts = {'read': 0, 'last_ns': None}

    def take(record):
        """Note a schema / channel; return a message's (schema, channel, message) or None."""
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message) and record.channel_id in channels:
            channel = channels[record.channel_id]
            counts['read'] += 1
            counts['last_ns'] = record.log_time
            if topics is None or channel.topic in topics:
                return schemas.get(channel.schema_id), channel, record
        return None

    def parse(opcode, body):
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == _OP_SCHEMA:
            return [Schema.read(stream)]
        if opcode == _OP_CHANNEL:
            return [Channel.read(stream)]
        if opcode == _OP_MESSAGE:
            return [Message.read(stream, len(body))]
        if opcode == _OP_CHUNK:
            return breakup_chunk(Chunk.read(stream), validate_crc=True)
        return []

    good_end, ended = header[2], False
    for opcode, body, end in records:
        if opcode == _OP_FOOTER:
            ended = True
            break
        try:
            inner = parse(opcode, body)
        except Exception:  # noqa: BLE001 - a damaged record: the scan ends before it
            ended = True
            break
        for record in inner:
            item = take(record)
            if item is not None:
                yield item
        good_end = end
    if not ended and good_end < len(data) and data[good_end] == _OP_CHUNK:
        # the chunk the cut went through: its messages written before the cut
        for opcode, body in _partial_chunk_records(data[good_end + 9:]):
            try:
                inner = parse(opcode, body)
            except Exception:  # noqa: BLE001 - the last, cut-off record
                break
            for record in inner:
                item = take(record)
                if item is not None:
                    yield item
    key = (os.path.abspath(file_path), len(data), os.path.getmtime(file_path))
    if key not in _WARNED:
        _WARNED.add(key)
        print('crane: warning: recording %s is cut off (truncated or still being written): '
              'read %d whole message(s)%s; lost: what was recorded after that (the file '
              'ends inside a record, at byte %d)' % (
                  file_path, counts['read'], '' if counts['last_ns'] is None else
                  ' up to log time %.9f s' % (counts['last_ns'] * 1e-9), len(data)),
              file=sys.stderr, flush=True)


def _iter_file(file_path, topics, time_order=True):
    if not _complete(file_path):
        messages = _scan_cut_off(file_path, topics)
        if time_order:
            messages = sorted(messages, key=lambda item: item[2].log_time)
        for schema, channel, message in messages:
            yield message.log_time, message.publish_time, channel.topic, schema, message.data
        return
    from mcap.reader import make_reader
    with open(file_path, 'rb') as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(topics=topics,
                                                             log_time_order=time_order):
            yield message.log_time, message.publish_time, channel.topic, schema, message.data


def _iter_records(path, topics, time_order=True):
    topics = None if topics is None else list(topics)
    iterators = [_iter_file(name, topics, time_order) for name in mcap_files(path)]
    if len(iterators) == 1:
        return iterators[0]
    if not time_order:
        return itertools.chain(*iterators)
    return heapq.merge(*iterators, key=lambda record: record[0])


def read_raw(path, topics=None, time_order=True):
    """Yield :data:`RawMessage` (topic, type, log/publish time [ns], CDR bytes) in log time.

    ``time_order=False``: in file order.  A cut-off file (truncated, or still being
    written) is read up to its last whole message, with a warning on stderr.
    """
    for log_ns, publish_ns, topic, schema, data in _iter_records(path, topics, time_order):
        yield RawMessage(topic, schema.name if schema else '', log_ns, publish_ns, data)


class _Decoders:
    """Deserialize CDR: rclpy message classes if importable, else mcap_ros2 dynamic types."""

    def __init__(self, mode):
        if mode not in ('auto', 'ros', 'dynamic'):
            raise ValueError("decode must be 'auto', 'ros' or 'dynamic', not %r" % (mode,))
        self.mode = mode
        self._cache = {}
        self._dynamic = None

    def __call__(self, schema, data):
        key = (schema.id, schema.name) if schema is not None else None
        decoder = self._cache.get(key)
        if decoder is None:
            decoder = self._cache[key] = self._make(schema)
        return decoder(data)

    def _make(self, schema):
        if schema is None:
            raise ValueError('message without a schema cannot be decoded')
        if self.mode in ('auto', 'ros'):
            try:
                from rclpy.serialization import deserialize_message
                msg_class = import_message_type(schema.name)
                return lambda data: deserialize_message(data, msg_class)
            except (ImportError, LookupError):
                if self.mode == 'ros':
                    raise
        if self._dynamic is None:
            from mcap_ros2.decoder import DecoderFactory
            self._dynamic = DecoderFactory()
        decoder = self._dynamic.decoder_for('cdr', schema)
        if decoder is None:
            raise ValueError('cannot decode %s (schema encoding %r)'
                             % (schema.name, schema.encoding))
        return decoder


def read_messages(path, topics=None, decode='auto', time_order=True):
    """Yield ``(topic, type_name, log_time_ns, message)`` of a recording in log time order.

    :param topics: topic names to read (None = all).
    :param time_order: False = in file order (no merge by log time: about 25 % faster on
        long recordings; for readers that key the messages by stamp themselves).
    :param decode: ``'ros'`` = rclpy message objects (``rclpy.serialization``),
        ``'dynamic'`` = mcap_ros2 objects built from the stored schema (no ROS needed),
        ``'auto'`` = ros where the type is importable, else dynamic.
    """
    decoders = _Decoders(decode)
    for log_ns, _publish_ns, topic, schema, data in _iter_records(path, topics, time_order):
        yield topic, schema.name if schema else '', log_ns, decoders(schema, data)


def recording_info(path):
    """Return ``{'start_ns', 'end_ns', 'message_count', 'topics': {topic: (type, count)}}``."""
    from mcap.reader import make_reader
    info = {'start_ns': None, 'end_ns': None, 'message_count': 0, 'topics': {}}
    for file_path in mcap_files(path):
        if not _complete(file_path):    # cut off: count what can be read
            for schema, channel, message in _scan_cut_off(file_path, None):
                start, end = info['start_ns'], info['end_ns']
                info['start_ns'] = message.log_time if start is None else min(
                    start, message.log_time)
                info['end_ns'] = message.log_time if end is None else max(end, message.log_time)
                info['message_count'] += 1
                old_type, old_count = info['topics'].get(channel.topic, (None, 0))
                schema_name = schema.name if schema is not None else old_type
                info['topics'][channel.topic] = (schema_name, old_count + 1)
            continue
        with open(file_path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        if summary is None or summary.statistics is None:
            raise ValueError('%s has no MCAP summary (recording not closed?)' % file_path)
        stats = summary.statistics
        if stats.message_count:
            start, end = stats.message_start_time, stats.message_end_time
            info['start_ns'] = start if info['start_ns'] is None else min(info['start_ns'], start)
            info['end_ns'] = end if info['end_ns'] is None else max(info['end_ns'], end)
        info['message_count'] += stats.message_count
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            old_type, old_count = info['topics'].get(channel.topic, (None, 0))
            count = stats.channel_message_counts.get(channel_id, 0)
            info['topics'][channel.topic] = (schema.name if schema else old_type,
                                             old_count + count)
    return info


# -- field paths and time series -------------------------------------------------------------
_TOKEN_RE = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)((?:\[[^\[\]]+\])*)')
#: Sibling name arrays used to resolve ``position[lower_arm_joint]``-style indices.
NAME_FIELDS = ('name', 'names', 'joints', 'joint_names', 'channels')


def parse_field_path(field):
    """Parse ``a.b[1].c[name]`` into ``[('a', []), ('b', [1]), ('c', ['name'])]``.

    An index is an integer (negative counts from the end) or a name, looked up in the
    sibling name array (``name``, ``names``, ``joints``, ``joint_names``, ``channels``).
    """
    if not isinstance(field, str) or not field.strip():
        raise ValueError('empty field path')
    tokens = []
    for part in field.strip().split('.'):
        match = _TOKEN_RE.fullmatch(part)
        if match is None:
            raise ValueError('bad field path %r at %r (expected name or name[index])'
                             % (field, part))
        indices = []
        for raw in re.findall(r'\[([^\[\]]+)\]', match.group(2)):
            raw = raw.strip()
            indices.append(int(raw) if re.fullmatch(r'-?\d+', raw) else raw)
        tokens.append((match.group(1), indices))
    return tokens


class FieldError(ValueError):
    """A field path does not exist in a message type."""


def _field_names(msg):
    if hasattr(msg, 'get_fields_and_field_types'):
        return list(msg.get_fields_and_field_types())
    if hasattr(msg, '__slots__'):
        return [name.lstrip('_') for name in msg.__slots__]
    return sorted(k for k in vars(msg) if not k.startswith('_'))


def resolve_field(msg, tokens, field=''):
    """Return the value at the parsed field path ``tokens`` in ``msg``.

    Raises :class:`FieldError` if a field does not exist (a property of the type) and
    IndexError / KeyError if an index or name is missing in this message.
    """
    value = msg
    for name, indices in tokens:
        parent = value
        if name.startswith('_') or not hasattr(parent, name):
            raise FieldError('field %r of %r not found in %s (fields: %s)' % (
                name, field, type(parent).__name__, ', '.join(_field_names(parent))))
        value = getattr(parent, name)
        for index in indices:
            if isinstance(index, str):
                names = next((list(getattr(parent, n)) for n in NAME_FIELDS
                              if n != name and hasattr(parent, n)), None)
                if names is None:
                    raise FieldError('index [%s] of %r: %s has no name array (%s)' % (
                        index, field, type(parent).__name__, ', '.join(NAME_FIELDS)))
                if index not in names:
                    raise KeyError(index)
                index = names.index(index)
            value = value[index]
    return value


def _to_float(value, field):
    if hasattr(value, 'sec') and hasattr(value, 'nanosec'):
        return value.sec + value.nanosec * 1e-9
    try:
        return float(value)
    except (TypeError, ValueError):
        raise FieldError('field %r is not a number (it is %s); add a field or an index'
                         % (field, type(value).__name__)) from None


def multi_series(path, specs, time_source='log', origin_ns=None, decode='auto'):
    """Return ``[(t_s, values), ...]`` for several ``(topic, field)`` specs, one file pass.

    :param time_source: ``'log'`` = receive time, ``'stamp'`` = header stamp (MCAP
        publish_time).
    :param origin_ns: time origin [ns]; None = start of the recording (first message).
    Units: t in seconds from the origin; values as stored (a Time field in seconds).
    Messages where an index / name is missing give NaN.
    """
    import numpy as np
    if time_source not in ('log', 'stamp'):
        raise ValueError("time_source must be 'log' or 'stamp', not %r" % (time_source,))
    parsed = [(topic, field, parse_field_path(field)) for topic, field in specs]
    if not parsed:
        raise ValueError('no (topic, field) given')
    info = recording_info(path)
    for topic, field, _ in parsed:
        if topic not in info['topics']:
            raise ValueError('topic %s is not in %s (topics: %s)' % (
                topic, path, ', '.join(sorted(info['topics']))))
    if origin_ns is None:
        origin_ns = info['start_ns'] or 0
    by_topic = {}
    for number, (topic, field, tokens) in enumerate(parsed):
        by_topic.setdefault(topic, []).append((number, field, tokens))
    times = [[] for _ in parsed]
    values = [[] for _ in parsed]
    decoders = _Decoders(decode)
    for log_ns, publish_ns, topic, schema, data in _iter_records(path, list(by_topic)):
        msg = decoders(schema, data)
        t_s = ((log_ns if time_source == 'log' else publish_ns) - origin_ns) * 1e-9
        for number, field, tokens in by_topic[topic]:
            try:
                value = _to_float(resolve_field(msg, tokens, field), field)
            except (IndexError, KeyError):
                value = float('nan')
            times[number].append(t_s)
            values[number].append(value)
    return [(np.asarray(t, dtype=float), np.asarray(v, dtype=float))
            for t, v in zip(times, values)]


def series(path, topic, field, time_source='log', origin_ns=None, decode='auto'):
    """Return ``(t_s, values)`` numpy arrays of one field of one topic of a recording.

    ``field`` is a path with indices, e.g. ``position[1]``, ``position[lower_arm_joint]``
    (looked up in ``name``), ``header.stamp``, ``wire_on_reel``,
    ``angular_velocity.z``.  See :func:`multi_series` for the time options.
    """
    return multi_series(path, [(topic, field)], time_source, origin_ns, decode)[0]


# -- command line ----------------------------------------------------------------------------
def default_output_path():
    """Return ``crane_YYYYmmdd_HHMMSS`` (a rosbag2 folder name in the current directory)."""
    return datetime.datetime.now().strftime('crane_%Y%m%d_%H%M%S')


def add_arguments(parser):
    """Add the ``crane record`` arguments to an argparse (sub)parser."""
    parser.add_argument('topics', nargs='*',
                        help='topics to record (default: every topic, discovered as it appears)')
    parser.add_argument('-o', '--output',
                        help='output: NAME.mcap = one MCAP file, else a rosbag2 folder '
                             '(default crane_<date>_<time>)')
    parser.add_argument('--namespace', help='discover only topics under this namespace, '
                        'e.g. /crane')
    parser.add_argument('--exclude', action='append', default=None, metavar='REGEX',
                        help='leave out discovered topics matching REGEX (repeatable; '
                             'default: /rosout, /parameter_events, hidden topics)')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='log times from /clock (the lab in lockstep)')
    parser.add_argument('--duration', type=arguments.positive_float,
                        help='stop after this many seconds (wall clock); default: until '
                             'Ctrl-C')
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd',
                        help='MCAP chunk compression (default zstd)')
    parser.set_defaults(func=run)


def run(args):
    """Run ``crane record``: record until Ctrl-C / SIGTERM / --duration, then print counts."""
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException
    if args.duration is not None and not args.duration > 0:
        print('crane record: --duration must be > 0', file=sys.stderr)
        return 2
    output = args.output or default_output_path()
    from crane_bringup.domains import use_lab_transport
    use_lab_transport()  # the lab's Fast DDS settings (UDP only), as the nodes
    rclpy.init(args=[])  # our argv is not for rcl (it would read FROM:=TO as a remap)
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    recorder = None
    try:
        recorder = Recorder(output, topics=args.topics or None, namespace=args.namespace,
                            exclude=DEFAULT_EXCLUDE if args.exclude is None else args.exclude,
                            use_sim_time=args.use_sim_time, compression=args.compression,
                            logger=lambda text: print('[crane record] ' + text, flush=True))
        print('[crane record] writing %s (Ctrl-C stops)' % output, flush=True)
        from rclpy.clock import Clock, ClockType
        reported = [-1]

        def progress():
            if recorder.writer.message_count != reported[0]:
                reported[0] = recorder.writer.message_count
                print('[crane record] recorded %d messages on %d topics' % (
                    reported[0], len(recorder.subscribed_topics)), flush=True)

        recorder.node.create_timer(1.0, progress, clock=Clock(clock_type=ClockType.STEADY_TIME))
        recorder.spin(args.duration)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:
        print('crane record: %s' % error, file=sys.stderr)
        return 2
    finally:
        if recorder is not None:
            recorder.close()
            for topic, count in sorted(recorder.counts.items()):
                print('[crane record] %6d  %s' % (count, topic), flush=True)
            print('[crane record] %d messages in %s' % (recorder.writer.message_count,
                                                        recorder.path), flush=True)
            if not recorder.subscribed_topics:
                print('[crane record] no topic matched: is the lab running, in this '
                      'ROS_DOMAIN_ID (%s) and with the lab\'s Fast DDS profile?  '
                      '(`crane up` in a shell with the same env.sh)'
                      % os.environ.get('ROS_DOMAIN_ID', '0'), flush=True)
        rclpy.try_shutdown()
    return 0


def main(argv=None):
    """``python -m crane_bringup.recording``: same as ``crane record``."""
    parser = argparse.ArgumentParser(prog='crane record', description=__doc__.split('\n')[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
