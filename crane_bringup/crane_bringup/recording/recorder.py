"""The recorder node: raw CDR subscriptions of the ROS graph written to a recording."""

import re
import time

from crane_bringup.recording.definitions import (header_first, header_stamp_ns,
                                                 import_message_type, qos_to_dict)
from crane_bringup.recording.writer import RecordingWriter


#: Topics a discovering recorder leaves out (rosbag2 leaves them out too unless asked).
DEFAULT_EXCLUDE = (r'^/rosout$', r'^/parameter_events$', r'/_action/', r'/_')
#: Keep-last depth of the recorder's subscriptions [messages] (bursts in lockstep runs).
RECORDER_QUEUE_DEPTH = 1000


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
