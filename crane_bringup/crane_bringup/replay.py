"""Replay recorded ``io/*`` topics in place of the plant: ``crane replay FILE``.

The recorded CDR bytes are re-published unchanged (``Publisher.publish`` of rclpy takes
``bytes`` and hands them to ``publish_raw``), on publishers of the recorded type with the
project's sensor QoS (RELIABLE, KEEP_LAST 5: ``crane_common.qos.sensor_qos``),
at the recorded timing: message ``k`` goes out ``(log_time_k - log_time_0) / rate``
seconds (steady clock) after the first one.  With ``clock=True`` a ``/clock``
(rosgraph_msgs/Clock) carrying the message's recorded header stamp (MCAP publish_time)
goes out just before each message whose stamp is newer than the last clock, so nodes
with ``use_sim_time`` follow the recording's time.

Default topics: every recorded topic named ``io/adc``, ``io/digital`` or ``io/winch``
(any namespace, e.g. ``/crane/io/adc``).  Other names: exact or a ``/``-suffix of the
recorded name.  Nothing that the recording does not hold on those topics is published
(commands, ``/clock`` of the recording, ``sim/*``).  ``namespace`` (``--namespace NS``)
publishes them under another lab's namespace: ``/crane/io/adc`` as ``NS/io/adc``.
"""

import argparse
import sys
import threading
import time

from crane_bringup import arguments

#: Topics replayed by default: the lab's hardware boundary from the plant (DESIGN.md).
DEFAULT_TOPICS = ('io/adc', 'io/digital', 'io/winch')


def select_topics(recorded, wanted=DEFAULT_TOPICS):
    """Return the recorded topic names matching ``wanted`` (exact name or ``/``-suffix).

    :raises ValueError: if nothing matches.
    """
    chosen = []
    for name in wanted:
        if not name:
            raise ValueError('empty topic name in the replay list')
        suffix = '/' + name.lstrip('/')
        matches = [name] if name in recorded else sorted(
            topic for topic in recorded if topic.endswith(suffix))
        chosen.extend(topic for topic in matches if topic not in chosen)
    if not chosen:
        raise ValueError('none of %s is in the recording (topics: %s)' % (
            ', '.join(wanted), ', '.join(sorted(recorded))))
    return chosen


def namespace_remap(chosen, wanted, namespace):
    """Return ``{recorded topic: namespace/name}`` for the ``chosen`` topics (None: {}).

    ``name`` is the entry of ``wanted`` a topic was chosen by (:func:`select_topics`),
    relative: ``/crane/io/adc`` chosen by ``io/adc`` goes to ``/crane_b/io/adc``.
    """
    if namespace is None:
        return {}
    from crane_bringup.graph import check_namespace
    namespace = check_namespace(namespace)
    remap = {}
    for topic in chosen:
        for name in wanted:
            relative = name.strip('/')
            if topic == name or topic.endswith('/' + relative):
                remap[topic] = namespace + '/' + relative
                break
    return remap


def _sensor_qos():
    try:
        from crane_common.qos import sensor_qos
        return sensor_qos()
    except ImportError:  # the same profile, when crane_common is not installed
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        return QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE)


class Replayer:
    """Publishers for the replayed topics of one recording, and the timed playback.

    :param path: recording (``.mcap`` file or rosbag2 folder).
    :param topics: topic names (see :func:`select_topics`); default :data:`DEFAULT_TOPICS`.
    :param node: rclpy node to publish from; None = create ``crane_replay`` in ``context``.
    :param rate: playback speed factor (2 = twice as fast), > 0.
    :param clock: also publish ``/clock`` from the recorded header stamps.
    :param remap: ``{recorded topic: published topic}`` (wins over ``namespace``).
    :param namespace: publish each topic as ``namespace/<the name it was chosen by>``
        (e.g. ``/crane_b/io/adc``); None = under its recorded name.
    """

    def __init__(self, path, topics=None, node=None, context=None, rate=1.0, clock=False,
                 remap=None, namespace=None):
        import math

        from crane_bringup.recording import import_message_type, recording_info
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise ValueError('rate must be a finite number > 0, got %r' % (rate,))
        self.path = path
        self.rate = float(rate)
        info = recording_info(path)
        recorded = info['topics']
        wanted = DEFAULT_TOPICS if topics is None else topics
        self.topics = select_topics(recorded, wanted)
        self._own_node = node is None
        if node is None:
            import rclpy
            node = rclpy.create_node('crane_replay', context=context)
        self.node = node
        remap = dict(namespace_remap(self.topics, wanted, namespace), **(remap or {}))
        qos = _sensor_qos()
        self.publishers = {}
        for topic in self.topics:
            msg_class = import_message_type(recorded[topic][0])
            self.publishers[topic] = node.create_publisher(msg_class, remap.get(topic, topic),
                                                           qos)
        self.clock_publisher = None
        if clock:
            from rosgraph_msgs.msg import Clock
            self.clock_publisher = node.create_publisher(Clock, '/clock', qos)
        self.counts = {topic: 0 for topic in self.topics}

    def wait_for_subscribers(self, timeout_s, count=1):
        """Wait (steady clock) until every publisher has ``count`` subscribers; return True.

        Messages published before a subscriber matched are lost (VOLATILE QoS), so wait
        for the consumers before :meth:`play`; with ``clock``, for a ``/clock`` reader too
        (without it the first clock ticks went out before a use_sim_time node's reader
        matched: a test saw the clock start one period late).  Returns False on timeout.
        """
        deadline = time.monotonic() + timeout_s
        publishers = list(self.publishers.values())
        if self.clock_publisher is not None:
            publishers.append(self.clock_publisher)
        while True:
            if all(pub.get_subscription_count() >= count for pub in publishers):
                return True
            if time.monotonic() >= deadline or not self.node.context.ok():
                return False
            time.sleep(0.01)

    def play(self, stop_event=None, start_s=0.0, end_s=None):
        """Publish the recorded messages at the recorded timing; return ``{topic: count}``.

        :param stop_event: a ``threading.Event`` that ends playback early.
        :param start_s, end_s: play only this window [s from the first replayed message].
        """
        from builtin_interfaces.msg import Time

        from crane_bringup.recording import read_raw
        stop_event = stop_event or threading.Event()
        first_ns = None
        wall_start = None
        last_clock_ns = None
        for record in read_raw(self.path, self.topics):
            if first_ns is None:
                first_ns = record.log_time_ns
            offset_s = (record.log_time_ns - first_ns) * 1e-9
            if offset_s < start_s:
                continue
            if end_s is not None and offset_s > end_s:
                break
            if wall_start is None:
                wall_start = time.monotonic() - (offset_s - start_s) / self.rate
            target = wall_start + (offset_s - start_s) / self.rate
            while True:
                if stop_event.is_set() or not self.node.context.ok():
                    return dict(self.counts)
                delay = target - time.monotonic()
                if delay <= 0:
                    break
                stop_event.wait(min(delay, 0.05))
            if self.clock_publisher is not None and (
                    last_clock_ns is None or record.publish_time_ns > last_clock_ns):
                from rosgraph_msgs.msg import Clock
                last_clock_ns = record.publish_time_ns
                sec, nanosec = divmod(last_clock_ns, 1000000000)
                self.clock_publisher.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
            self.publishers[record.topic].publish(bytes(record.data))
            self.counts[record.topic] += 1
        return dict(self.counts)

    def wait_for_acknowledgements(self, timeout_s=2.0):
        """Wait until the subscribers acknowledged everything published; return True.

        Call before :meth:`close` / process exit: a RELIABLE sample still in flight when
        its writer is destroyed is lost (seen here: the last message of a replay).
        """
        from rclpy.duration import Duration
        deadline = time.monotonic() + timeout_s
        publishers = list(self.publishers.values())
        if self.clock_publisher is not None:
            publishers.append(self.clock_publisher)
        acknowledged = True
        for publisher in publishers:
            remaining = max(0.0, deadline - time.monotonic())
            try:
                acknowledged &= publisher.wait_for_all_acked(Duration(seconds=remaining))
            except Exception:  # context shut down
                return False
        return acknowledged

    def close(self):
        """Destroy the publishers (and the node if this object created it)."""
        try:
            for publisher in self.publishers.values():
                self.node.destroy_publisher(publisher)
            if self.clock_publisher is not None:
                self.node.destroy_publisher(self.clock_publisher)
            if self._own_node:
                self.node.destroy_node()
        except Exception:  # the context may be shut down already
            pass


def replay(path, topics=None, rate=1.0, clock=False, node=None, context=None, remap=None,
           wait_for_subscribers_s=2.0, stop_event=None, start_s=0.0, end_s=None,
           namespace=None):
    """Replay a recording (see :class:`Replayer`); return ``{topic: messages published}``.

    Waits up to ``wait_for_subscribers_s`` for a subscriber on every replayed topic first
    (plays anyway after the wait).  Runs in the calling thread; the node need not spin.
    """
    replayer = Replayer(path, topics=topics, node=node, context=context, rate=rate,
                        clock=clock, remap=remap, namespace=namespace)
    try:
        if wait_for_subscribers_s > 0:
            replayer.wait_for_subscribers(wait_for_subscribers_s)
        counts = replayer.play(stop_event=stop_event, start_s=start_s, end_s=end_s)
        replayer.wait_for_acknowledgements()
        return counts
    finally:
        replayer.close()


# -- command line ----------------------------------------------------------------------------
def _parse_remap(items):
    remap = {}
    for item in items or ():
        source, sep, target = item.partition(':=')
        if not sep or not source or not target:
            raise ValueError('bad remap %r: expected FROM:=TO' % item)
        remap[source] = target
    return remap


def add_arguments(parser):
    """Add the ``crane replay`` arguments to an argparse (sub)parser."""
    parser.add_argument('recording', help='a .mcap file or rosbag2 folder')
    parser.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                        help='topics to replay (exact or /-suffix); default: %s'
                             % ' '.join(DEFAULT_TOPICS))
    parser.add_argument('--rate', type=arguments.positive_float, default=1.0,
                        help='speed factor (2 = twice real time); default 1')
    parser.add_argument('--clock', action='store_true',
                        help='also publish /clock from the recorded header stamps '
                             '(for nodes with use_sim_time)')
    parser.add_argument('-r', '--remap', action='append', metavar='FROM:=TO',
                        help='publish recorded topic FROM on TO (repeatable)')
    parser.add_argument('--namespace', type=arguments.namespace, default=None,
                        metavar='NS', help='publish the topics under this lab namespace '
                        '(/crane/io/adc as NS/io/adc); default: their recorded names')
    parser.add_argument('--wait-for-subscribers', type=arguments.non_negative_float,
                        default=3.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic '
                             'before playing (default 3)')
    parser.add_argument('--start', type=float, default=0.0, metavar='S',
                        help='skip the first S seconds')
    parser.add_argument('--end', type=float, default=None, metavar='S',
                        help='stop S seconds after the first message')
    parser.set_defaults(func=run)


def run(args):
    """Run ``crane replay`` until the recording ends or Ctrl-C / SIGTERM."""
    import signal

    import rclpy
    stop = threading.Event()
    from crane_bringup.domains import use_lab_transport
    use_lab_transport()  # the lab's Fast DDS settings (UDP only), as the nodes
    rclpy.init(args=[])  # our argv is not for rcl (it would read FROM:=TO as a remap)
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    replayer = None
    try:
        replayer = Replayer(args.recording, topics=args.topics, rate=args.rate,
                            clock=args.clock, remap=_parse_remap(args.remap),
                            namespace=args.namespace)
        print('[crane replay] %s: %s at %gx%s' % (
            args.recording, ', '.join(replayer.topics), args.rate,
            ', with /clock' if args.clock else ''), flush=True)
        if args.wait_for_subscribers > 0 and not replayer.wait_for_subscribers(
                args.wait_for_subscribers):
            print('[crane replay] not every topic has a subscriber; playing anyway',
                  flush=True)
        counts = replayer.play(stop_event=stop, start_s=args.start, end_s=args.end)
        if not replayer.wait_for_acknowledgements():
            print('[crane replay] not every message was acknowledged by the subscribers',
                  flush=True)
    except (ValueError, LookupError, FileNotFoundError) as error:
        print('crane replay: %s' % error, file=sys.stderr)
        return 2
    finally:
        if replayer is not None:
            replayer.close()
        rclpy.try_shutdown()
    for topic, count in sorted(counts.items()):
        print('[crane replay] %6d  %s' % (count, topic), flush=True)
    return 0


def main(argv=None):
    """``python -m crane_bringup.replay``: same as ``crane replay``."""
    parser = argparse.ArgumentParser(prog='crane replay', description=__doc__.split('\n')[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
