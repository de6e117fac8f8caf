"""Generic input and parameter fuzzing for ROS nodes: output checkers, discovery, values.

Used by ``crane_bringup/test/test_input_fuzzing.py``, ``test_parameter_fuzzing.py``
and ``test_diagnostics.py``; nothing here is specific to one node.  The message
generator is :class:`crane_bringup.testing.message_fuzzer.MessageFuzzer`.

* :class:`OutputChecker` checks what a node publishes: every floating-point field
  finite, actuator commands within their limits (``io/actuator_currents`` +-7 A,
  ``io/winch_command`` +-24 V, modes valid).
* :class:`DiagnosticsMonitor` keeps the newest ``/diagnostics`` status per node
  and parses its counters.
* :func:`discover_inputs` / :func:`discover_outputs` list the topics a running node
  subscribes / publishes (``get_*_names_and_types_by_node``);
  :func:`matching_qos` builds a publisher QoS that matches a topic's subscriptions.
* :func:`invalid_parameter_values` / :func:`valid_parameter_values` derive values
  from a parameter's ``ParameterDescriptor`` (type, ranges).
"""

import math
import re
import time

from crane_bringup.testing.message_fuzzer import nonfinite_fields


#: Topics that are infrastructure, not node inputs / outputs.
INFRASTRUCTURE_TOPICS = ('/parameter_events', '/rosout', '/clock', '/diagnostics')

#: Hard limits of the actuator commands (crane_msgs docs, DESIGN.md).
MAX_ACTUATOR_CURRENT_A = 7.0
MAX_WINCH_VOLTAGE_V = 24.0
WINCH_COMMAND_MODES = (0, 1, 2)
WINCH_STATUS_MODES = (0, 1, 2)


# ----------------------------------------------------------------------------- checkers
class OutputChecker:
    """Checks every output message of nodes under test; collects violations.

    Rules by message type: every float finite (except fields in ``allow_nonfinite``),
    ``ActuatorCurrents`` within +-``max_current_a``, ``WinchCommand`` voltage within
    +-``max_voltage_v`` and mode valid, ``WinchStatus`` mode valid.
    """

    def __init__(self, allow_nonfinite=('wire_tension',), max_current_a=MAX_ACTUATOR_CURRENT_A,
                 max_voltage_v=MAX_WINCH_VOLTAGE_V):
        self.allow_nonfinite = tuple(allow_nonfinite)
        self.max_current_a = max_current_a
        self.max_voltage_v = max_voltage_v
        self.violations = []
        self.checked = 0

    def problems(self, msg):
        """Return a list of what is wrong with one output message."""
        problems = ['non-finite ' + p for p in nonfinite_fields(msg, self.allow_nonfinite)]
        name = type(msg).__name__
        if name == 'ActuatorCurrents':
            for joint, current in zip(msg.joints, msg.current):
                if math.isfinite(current) and abs(current) > self.max_current_a + 1e-9:
                    problems.append('current %s = %.6g A beyond +-%g A' % (
                        joint, current, self.max_current_a))
            if len(msg.joints) != len(msg.current):
                problems.append('%d joints but %d currents' % (
                    len(msg.joints), len(msg.current)))
        elif name == 'WinchCommand':
            if msg.mode not in WINCH_COMMAND_MODES:
                problems.append('winch command mode %d invalid' % msg.mode)
            if math.isfinite(msg.voltage) and abs(msg.voltage) > self.max_voltage_v + 1e-9:
                problems.append('winch voltage %.6g V beyond +-%g V' % (
                    msg.voltage, self.max_voltage_v))
        elif name == 'WinchStatus':
            if msg.mode not in WINCH_STATUS_MODES:
                problems.append('winch status mode %d invalid' % msg.mode)
        return problems

    def check(self, topic, msg):
        """Check one message received on ``topic``; remember violations."""
        self.checked += 1
        for problem in self.problems(msg):
            if len(self.violations) < 200:
                self.violations.append('%s: %s' % (topic, problem))

    def callback(self, topic):
        """Return a subscription callback checking messages of ``topic``."""
        return lambda msg: self.check(topic, msg)


class RateMeter:
    """Publish times of the messages of one topic, for rate checks.

    It is a two-argument subscription callback, so rclpy passes ``(msg, info)``: the time
    of a message is its *source timestamp* (when the node under test published it, system
    clock, mapped onto ``clock``), not when this process got round to its callback (a
    test process that publishes 1500 fuzzed messages per second takes its callbacks in
    bursts).  Messages the test process never received (a reliable KEEP_LAST writer
    overwrites what a slow reader has not acknowledged) still look like a gap: keep the
    test process's load low.  Without a source timestamp in ``info`` (None or 0), the
    arrival time is used; :meth:`max_arrival_gap` gives the gap as received here.
    """

    def __init__(self, clock):
        self.clock = clock
        self.times = []
        self.arrivals = []
        # source timestamps are system-clock ns; map them onto ``clock``
        self._offset = clock() - time.time()

    def __call__(self, msg, info):
        """Record one message (its publish time if ``info`` has it, else its arrival)."""
        arrival = self.clock()
        self.arrivals.append(arrival)
        source_ns = info.get('source_timestamp') if info else None
        self.times.append(source_ns * 1e-9 + self._offset if source_ns else arrival)

    def rate(self, start, end):
        """Return messages per second published in [start, end]."""
        count = sum(1 for t in self.times if start <= t <= end)
        return count / max(1e-9, end - start)

    def max_gap(self, start, end, times=None):
        """Return the longest interval without a message within [start, end] [s]."""
        times = self.times if times is None else times
        times = [start] + sorted(t for t in times if start <= t <= end) + [end]
        return max(b - a for a, b in zip(times, times[1:]))

    def max_arrival_gap(self, start, end):
        """Return the longest interval without an arrival in this process [s]."""
        return self.max_gap(start, end, self.arrivals)


def subscribers_matched(node, publisher):
    """Return True when ``publisher`` reaches every subscription of its topic in the graph.

    ...and at least one of them belongs to another node: a subscription of ``node`` itself
    on the topic (e.g. a test that also listens to what it fuzzes) matches at once and
    must not make a publisher look ready before the node under test has matched it.
    """
    infos = node.get_subscriptions_info_by_topic(publisher.topic_name)
    own = sum(1 for info in infos if info.node_name == node.get_name()
              and info.node_namespace == node.get_namespace())
    return len(infos) > own and publisher.get_subscription_count() >= len(infos)


def diagnostic_counters(status):
    """Return the integer key/values of a DiagnosticStatus (the counters) as a dict."""
    counters = {}
    for item in status.values:
        try:
            counters[item.key] = int(item.value)
        except ValueError:
            continue
    return counters


def rejected_total(counters):
    """Return the sum of the ``rejected_*`` counters."""
    return sum(v for k, v in counters.items() if k.startswith('rejected_'))


def rejection_key(topic, namespace='/'):
    """Return the NodeDiagnostics counter name for a topic (relative to ``namespace``)."""
    prefix = namespace.rstrip('/') + '/'
    relative = topic[len(prefix):] if topic.startswith(prefix) else topic.lstrip('/')
    return 'rejected_' + relative.replace('/', '_')


class DiagnosticsMonitor:
    """Newest /diagnostics status per status name, and when each name was first seen."""

    def __init__(self, clock):
        self.clock = clock
        self.latest = {}
        self.first_seen = {}
        self.received = 0

    def __call__(self, array):
        """Store the statuses of one DiagnosticArray."""
        self.received += 1
        for status in array.status:
            self.latest[status.name] = status
            self.first_seen.setdefault(status.name, self.clock())

    def counters(self, name):
        """Return the counters of status ``name`` ({} if none seen)."""
        status = self.latest.get(name)
        return diagnostic_counters(status) if status is not None else {}


# ----------------------------------------------------------------------------- graph
def _by_node(query, name, namespace):
    from rclpy._rclpy_pybind11 import NodeNameNonExistentError
    try:
        pairs = query(name, namespace)
    except NodeNameNonExistentError:      # not discovered (yet)
        return {}
    return {topic: types for topic, types in pairs if topic not in INFRASTRUCTURE_TOPICS}


def discover_inputs(node, name, namespace):
    """Return {topic: [types]} node ``namespace/name`` subscribes to ({} if not discovered)."""
    return _by_node(node.get_subscriber_names_and_types_by_node, name, namespace)


def discover_outputs(node, name, namespace):
    """Return {topic: [types]} node ``namespace/name`` publishes ({} if not discovered)."""
    return _by_node(node.get_publisher_names_and_types_by_node, name, namespace)


def message_class(type_name):
    """Return the message class of ``'pkg/msg/Type'``."""
    import importlib
    package, kind, name = type_name.split('/')
    module = importlib.import_module('%s.%s' % (package, kind))
    if kind == 'action' and '_' in name:          # e.g. SoftLand_FeedbackMessage
        action, _, part = name.partition('_')
        return getattr(getattr(module, action).Impl, part)
    return getattr(module, name)


class StreamClock:
    """A "now" [ns] that follows the stamps of a live stream (for fuzzed stamps).

    ``clock_ns()`` = newest stamp seen + wall time since it arrived, so fuzzed stamps
    sit in the graph's own time line (the plant's stamps drift from the wall clock
    when it runs late); before the first message it is the wall clock.
    """

    def __init__(self):
        import time
        self._time = time
        self._stamp_ns = None
        self._arrival_ns = None

    def __call__(self, msg):
        """Take the stamp of one message of the stream."""
        stamp = msg.header.stamp
        self._stamp_ns = stamp.sec * 1000000000 + stamp.nanosec
        self._arrival_ns = self._time.monotonic_ns()

    def clock_ns(self):
        """Return the stream's current time [ns]."""
        if self._stamp_ns is None:
            return self._time.time_ns()
        return self._stamp_ns + self._time.monotonic_ns() - self._arrival_ns


def matching_qos(node, topic, depth=50):
    """Return a RELIABLE publisher QoS that every subscription of ``topic`` accepts.

    The durability is TRANSIENT_LOCAL if any subscription asks for it (``estop``).
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    durability = DurabilityPolicy.VOLATILE
    for info in node.get_subscriptions_info_by_topic(topic):
        if info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
            durability = DurabilityPolicy.TRANSIENT_LOCAL
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


# ----------------------------------------------------------------------------- parameters
def descriptor_ranges(descriptor):
    """Return (low, high) of a descriptor's numeric range, or None."""
    if descriptor.floating_point_range:
        r = descriptor.floating_point_range[0]
        return r.from_value, r.to_value
    if descriptor.integer_range:
        r = descriptor.integer_range[0]
        return r.from_value, r.to_value
    return None


def _is_list(value):
    return isinstance(value, (list, tuple))


def _element_type(value):
    if _is_list(value):
        return type(value[0]) if len(value) else float
    return type(value)


def invalid_parameter_values(descriptor, value):
    """Return [(label, invalid value)] for a parameter with ``descriptor`` and ``value``.

    Wrong types always; NaN / +-Inf for doubles (and double arrays); just outside the
    descriptor's range for numbers with a range (each end, also as an array element).
    """
    cases = []
    kind = _element_type(value)
    is_list = _is_list(value)
    # wrong types
    if kind is bool:
        cases += [('string for bool', 'yes'), ('double for bool', 1.0)]
    elif kind is int:
        cases += [('string for int', 'three'), ('double for int', 1.5)]
    elif kind is float:
        cases += [('string for double', 'fast'), ('bool for double', True)]
    elif kind is str:
        cases += [('double for string', 1.0), ('bool for string', False)]
    if is_list:
        cases.append(('scalar for array', value[0] if len(value) else 1.0))
    elif kind is not str:
        cases.append(('array for scalar', [value, value]))
    if kind is float:
        specials = (('NaN', float('nan')), ('+Inf', float('inf')), ('-Inf', float('-inf')))
        for label, special in specials:
            if is_list and len(value):
                bad = list(value)
                bad[len(bad) // 2] = special
                cases.append((label + ' element', bad))
            elif not is_list:
                cases.append((label, special))
    bounds = descriptor_ranges(descriptor)
    if bounds is not None and kind in (int, float):
        low, high = bounds
        delta = 1 if kind is int else max(1e-6 * max(abs(low), abs(high)), 1e-9) + \
            0.01 * (high - low)
        for label, outside in (('below range', low - delta), ('above range', high + delta)):
            outside = kind(outside)
            if is_list and len(value):
                bad = list(value)
                bad[0] = outside
                cases.append((label + ' element', bad))
            elif not is_list:
                cases.append((label, outside))
    return cases


def valid_parameter_values(descriptor, value, rng, count=4):
    """Return up to ``count`` values of the same type within the descriptor, != ``value``.

    Candidates, in this order: "round" ones first (the value halved, doubled, scaled
    by 1.1 and negated, the range midpoint and ends, clipped to the range; the other
    bool; for strings the choices of the descriptor's constraints, ``one of lab, thesis``,
    and the quoted examples of its description),
    then random points of the range drawn with ``rng`` (a seeded random.Random).
    Lists: the whole list scaled, constant lists (-1, 1, mid-range), then elementwise
    random choices.
    """
    kind = _element_type(value)
    is_list = _is_list(value)
    bounds = descriptor_ranges(descriptor)

    def clip(x):
        if bounds is not None:
            x = min(max(x, bounds[0]), bounds[1])
        return kind(round(x)) if kind is int else kind(x)

    def scalars(base):
        if kind is bool:
            return [not base]
        if kind is str:
            # a schema's one_of<> choices are in the constraints ("one of lab, thesis"),
            # examples in the description are quoted ("e.g. 'io/adc:2'")
            match = re.search(r'one of ([^;]+)', descriptor.additional_constraints)
            choices = [c.strip() for c in match.group(1).split(',')] if match else []
            choices += re.findall(r"'([^'\s]+)'", descriptor.description)
            fuzz = [base + '_fuzz', 'fuzz_%d' % rng.randint(0, 999)]
            return [c for c in choices if c != base] + fuzz
        out = [clip(base * f) for f in (0.5, 2.0, 1.1, -1.0)] + [clip(base + 1)]
        if bounds is not None:
            low, high = bounds
            out += [clip(0.5 * (low + high)), clip(low), clip(high)]
            out += [clip(rng.uniform(low, high)) for _ in range(2)]
        return out

    if is_list:
        if not len(value):
            return []
        candidates = [[clip(v * f) if kind in (int, float) else v for v in value]
                      for f in (0.5, 2.0, 1.1, 0.9)]
        if kind in (int, float):
            constants = (-1, 1) if bounds is None else (-1, 1, 0.5 * sum(bounds))
            candidates += [[clip(c)] * len(value) for c in constants]
        per_element = [scalars(v) for v in value]
        candidates += [[rng.choice(options) for options in per_element]
                       for _ in range(3 * count)]
    else:
        candidates = scalars(value)
    unique = []
    for candidate in candidates:
        if candidate != value and candidate not in unique:
            unique.append(list(candidate) if is_list else candidate)
    return unique[:count]


def values_equal(a, b, rel=1e-12):
    """Compare two parameter values (lists elementwise, floats with tolerance)."""
    if _is_list(a) or _is_list(b):
        if not (_is_list(a) and _is_list(b)) or len(a) != len(b):
            return False
        return all(values_equal(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return True
        return a == b or abs(a - b) <= rel * max(abs(a), abs(b))
    return type(a) is type(b) and a == b


# ----------------------------------------------------------------------------- lab nodes
#: Every node of the lab and its package (DESIGN.md), in data-flow order.
LAB_NODES = (('plant', 'crane_sim'), ('sensor_driver', 'crane_estimation'),
             ('estimator', 'crane_estimation'), ('position_controller', 'crane_control'),
             ('teleop', 'crane_control'), ('winch_controller', 'crane_winch'))


def executable_exists(package, executable):
    """Return True if ``<prefix>/lib/<package>/<executable>`` is installed."""
    import os
    try:
        from ament_index_python.packages import get_package_prefix
        path = os.path.join(get_package_prefix(package), 'lib', package, executable)
    except Exception:  # noqa: BLE001 - package not installed
        return False
    return os.access(path, os.X_OK)


def lab_entries(graph=None):
    """Return {node name: NodeEntry} of the lab nodes (``nodes.yaml``) that are installed."""
    from crane_bringup.graph import load_graph
    graph = graph or load_graph()
    return {node.name: node for node in graph.nodes
            if executable_exists(node.package, node.executable)}


def start_entry(ros_graph, entry, namespace='/crane', preset='lab', parameters=None,
                remaps=None):
    """Start a graph node in ``ros_graph`` (a RosTestGraph) as bringup would; return it."""
    values = entry.parameter_overrides(preset, False)
    values.update(parameters or {})
    return ros_graph.start(entry.package, entry.executable, name=entry.name,
                           namespace=namespace, params_files=entry.parameter_files(preset),
                           parameters=values, remaps=remaps)
