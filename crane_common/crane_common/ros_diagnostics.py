"""Node health on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray), the ROS convention.

Every crane lab node owns one :class:`NodeDiagnostics`.  It counts rejected
inputs, timeouts and saturations, keeps the node's current level/message, logs
rejected input with a throttled warning, and publishes one DiagnosticStatus
(name ``<node fqn>``, hardware_id ``crane_lab``) at ``period`` seconds of the
node clock and on every level change.
"""

import collections
import time

OK, WARN, ERROR, STALE = 0, 1, 2, 3


class NodeDiagnostics:
    """Counters and status of one node, published on ``/diagnostics``."""

    def __init__(self, node, period=1.0):
        from diagnostic_msgs.msg import DiagnosticArray
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.counters = collections.OrderedDict()
        self.values = collections.OrderedDict()
        self.level = OK
        self.message = 'starting'
        #: optional ``before_publish()`` that sets values just before each publication
        #: (figures that change every sample need not be formatted every sample)
        self.before_publish = None
        self._throttle = {}
        self._timer = node.create_timer(period, self.publish)

    def count(self, key, increment=1):
        """Add ``increment`` to counter ``key`` and return the new count."""
        self.counters[key] = self.counters.get(key, 0) + increment
        return self.counters[key]

    def warn_throttled(self, key, text, throttle_s=1.0):
        """Log ``text`` as a warning at most once per ``throttle_s`` per ``key``.

        The throttle is checked here, before the logger: rclpy's logger inspects the
        caller's frame on every call, even a throttled one (~0.5-1 ms), which a stream
        of bad input would pay per message.  ``text`` may be a callable returning the
        text (built only when it is logged).  Returns True if it was logged.
        """
        now = time.monotonic()
        last = self._throttle.get(key)
        if last is not None and now - last < throttle_s:
            return False
        self._throttle[key] = now
        self._node.get_logger().warn(text() if callable(text) else text)
        return True

    def reject(self, topic, reason, throttle_s=1.0):
        """Count and log (throttled per topic) one rejected input message; return the count."""
        total = self.count('rejected_' + topic.replace('/', '_'))
        self.warn_throttled(topic, lambda: 'rejected message on %s: %s (%d rejected so far)'
                            % (topic, reason, total), throttle_s)
        return total

    def set_value(self, key, value):
        """Report a named value (shown as a key/value pair)."""
        self.values[key] = value

    def set_status(self, level, message):
        """Set the node's level (OK/WARN/ERROR/STALE) and message; publish on change."""
        changed = (level, message) != (self.level, self.message)
        self.level = level
        self.message = message
        if changed:
            self.publish()

    def publish(self):
        """Publish the node's DiagnosticStatus now."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        if self.before_publish is not None:
            self.before_publish()
        status = DiagnosticStatus()
        status.level = bytes([self.level])
        status.name = self._node.get_fully_qualified_name()
        status.message = self.message
        status.hardware_id = 'crane_lab'
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
        status.values += [KeyValue(key=k, value=str(v)) for k, v in self.values.items()]
        array = DiagnosticArray()
        array.header.stamp = self._node.get_clock().now().to_msg()
        array.status = [status]
        try:
            self._publisher.publish(array)
        except Exception:  # noqa: BLE001 - shutting down: the context is gone
            pass
