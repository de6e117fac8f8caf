"""The ``estop`` subscription every node makes: any writer's QoS, newest sample wins.

rclpy is imported inside the functions, so importing this module costs nothing until a
node uses it.
"""

from crane_common.qos import estop_subscription_qos


class EstopSampleOrder:
    """The rule of :func:`subscribe_estop` that passes each estop sample on once, in order.

    A sample is passed on only if its writer's source timestamp (integer ns, rclpy's
    ``MessageInfo['source_timestamp']``) is later than that of every sample passed on
    before: "the most recently published estop wins" (DDS's BY_SOURCE_TIMESTAMP
    destination order).  Equal stamps are copies of one sample that came over another
    subscription (the writer stamps a sample once, every reader gets that stamp), an
    older stamp is a sample overtaken by a newer one (a late copy of ``true`` after a
    ``false``, a late ``false`` after a newer ``true``): both are dropped, so a stale
    copy never undoes a newer value.  A sample without a source timestamp (0: an RMW
    that does not give one) is passed on as it comes.

    Writers on different machines need synchronised clocks (chrony / NTP, as every
    multi-machine ROS setup): a sample stamped earlier than the newest one passed on is
    dropped, so a writer whose clock is behind by ``d`` is not heard for ``d`` after
    another writer's sample (each such drop is counted in :attr:`stale` and logged).
    """

    def __init__(self):
        """Start with nothing passed on."""
        self.newest_ns = None     # source stamp of the newest sample passed on [ns]
        self.passed = 0           # samples passed on
        self.copies = 0           # dropped: the same stamp as one passed on
        self.stale = 0            # dropped: older than the newest passed on

    def take(self, source_ns):
        """Return ``'new'`` (pass it on), ``'copy'`` or ``'stale'`` for a sample stamp [ns]."""
        source_ns = int(source_ns)
        if source_ns <= 0:
            self.passed += 1
            return 'new'
        if self.newest_ns is not None and source_ns <= self.newest_ns:
            if source_ns == self.newest_ns:
                self.copies += 1
                return 'copy'
            self.stale += 1
            return 'stale'
        self.newest_ns = source_ns
        self.passed += 1
        return 'new'


class _WithMessageInfo:
    """A subscription callback that gets ``(msg, info)`` from both of rclpy's executors.

    rclpy hands the MessageInfo (a dict) to a callback whose signature takes two
    arguments.  The SingleThreadedExecutor then calls ``callback(msg, info)``, the
    EventsExecutor of rclpy 7.1.6 ``callback((msg, info))`` (one tuple: a plain
    two-argument function raised ``SystemError: null argument to internal routine``
    there).  The signature says two arguments, the call takes either form.
    """

    def __init__(self, function):
        import inspect
        self._function = function
        positional = inspect.Parameter.POSITIONAL_ONLY
        self.__signature__ = inspect.Signature([inspect.Parameter('msg', positional),
                                                inspect.Parameter('info', positional)])

    def __call__(self, *args):
        if len(args) == 1:
            args = tuple(args[0])
        return self._function(*args)


class EstopSubscription:
    """The subscriptions of :func:`subscribe_estop` and their :class:`EstopSampleOrder`."""

    def __init__(self, node, callback, topic='estop'):
        """Create one subscription per profile of :func:`estop_subscription_qos`."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        from std_msgs.msg import Bool
        self._node = node
        self._callback = callback
        self.order = EstopSampleOrder()
        on_sample = _WithMessageInfo(self._on_sample)
        # each writer is incompatible with some of the three readers by design: no WARN
        # "offering incompatible QoS" for that (rclpy's default incompatible_qos handler)
        self.subscriptions = [
            node.create_subscription(
                Bool, topic, on_sample, qos,
                event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._ignore))
            for qos in estop_subscription_qos()]

    @staticmethod
    def _ignore(_event):
        return None

    def _on_sample(self, msg, info):
        verdict = self.order.take(info.get('source_timestamp', 0) if info else 0)
        if verdict == 'new':
            self._callback(msg)
        elif verdict == 'stale':
            self._node.get_logger().warn(
                'estop: dropped a %s published %.6f s before the newest estop sample '
                '(delivered late; from another machine: its clock may be behind, '
                'synchronise the clocks)'
                % ('true' if msg.data else 'false',
                   (self.order.newest_ns - info['source_timestamp']) * 1e-9),
                throttle_duration_sec=5.0)

    def publisher_count(self):
        """Return the number of writers matched, summed over the subscriptions."""
        return sum(sub.get_publisher_count() for sub in self.subscriptions)


def subscribe_estop(node, callback, topic='estop'):
    """Subscribe ``node`` to ``estop`` (std_msgs/Bool) so that every writer reaches it.

    Every estop writer matches, whatever its QoS: RELIABLE or BEST_EFFORT, VOLATILE or
    TRANSIENT_LOCAL (:func:`estop_subscription_qos`: three subscriptions, depth 1); a
    latched (TRANSIENT_LOCAL) value published before the node started reaches it at
    start.  A sample matched by more than one subscription arrives once per
    subscription; ``callback(msg)`` gets each sample once, and never one older than a
    sample it already got (:class:`EstopSampleOrder`: the newest source timestamp wins).
    Returns the :class:`EstopSubscription` (keep it; ``.order`` has the counts).
    """
    return EstopSubscription(node, callback, topic)
