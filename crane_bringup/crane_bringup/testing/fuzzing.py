"""Generic input and parameter fuzzing for ROS nodes: generators and output checkers.

Used by ``crane_bringup/test/test_input_fuzzing.py``, ``test_parameter_fuzzing.py``
and ``test_diagnostics.py``; nothing here is specific to one node.

* :class:`MessageFuzzer` generates messages of any ROS message type from its
  introspection (``SLOT_TYPES`` / ``get_fields_and_field_types``): seeded,
  reproducible mutations of a valid *template* message - NaN, +-Inf, huge values,
  integer rails, empty and wrong-length sequences, unknown / duplicate / empty
  names, out-of-order, duplicate, zero and slightly future stamps, random enum
  values - and fully random messages.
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

import copy
import math
import random
import re
import time

#: Topics that are infrastructure, not node inputs / outputs.
INFRASTRUCTURE_TOPICS = ('/parameter_events', '/rosout', '/clock', '/diagnostics')

#: Hard limits of the actuator commands (crane_msgs docs, DESIGN.md).
MAX_ACTUATOR_CURRENT_A = 7.0
MAX_WINCH_VOLTAGE_V = 24.0
WINCH_COMMAND_MODES = (0, 1, 2)
WINCH_STATUS_MODES = (0, 1, 2)

#: Mutation kinds of :class:`MessageFuzzer` (``valid`` = the template with a fresh stamp).
KINDS = ('valid', 'nan', 'inf', 'huge', 'rail', 'empty', 'wrong_length', 'unknown_names',
         'duplicate_names', 'stamp_backwards', 'stamp_duplicate', 'stamp_zero',
         'stamp_future', 'random')

HUGE = (1e300, -1e300, 1e9, -1e9, 1.7e308, 5e-324)
NASTY_STRINGS = ('', ' ', 'no_such_joint', 'base_joint ', 'BASE_JOINT', '\u00e9\u00e8',
                 'x' * 300, '../../etc', 'lower_arm_joint/lower_stop/extra', '/', 'NaN')

_INT_RANGES = {
    'int8': (-2 ** 7, 2 ** 7 - 1), 'uint8': (0, 2 ** 8 - 1), 'int16': (-2 ** 15, 2 ** 15 - 1),
    'uint16': (0, 2 ** 16 - 1), 'int32': (-2 ** 31, 2 ** 31 - 1), 'uint32': (0, 2 ** 32 - 1),
    'int64': (-2 ** 63, 2 ** 63 - 1), 'uint64': (0, 2 ** 64 - 1), 'octet': (0, 255),
    'char': (0, 255)}
_FLOAT_TYPES = ('float', 'double', 'long double')


# ----------------------------------------------------------------------------- introspection
def _slot_kind(slot):
    """Classify a rosidl slot type: ('float'|'int'|'bool'|'string'|'msg', base, container).

    ``container`` is None (scalar), ``('array', n)`` or ``('sequence', max_or_None)``.
    """
    from rosidl_parser import definition as d
    container = None
    if isinstance(slot, d.Array):
        container = ('array', slot.size)
        slot = slot.value_type
    elif isinstance(slot, d.AbstractSequence):
        container = ('sequence', getattr(slot, 'maximum_size', None))
        slot = slot.value_type
    if isinstance(slot, d.BasicType):
        name = slot.typename
        if name in _FLOAT_TYPES:
            return 'float', name, container
        if name == 'boolean':
            return 'bool', name, container
        return 'int', name, container
    if isinstance(slot, d.AbstractGenericString):
        return 'string', None, container
    if isinstance(slot, d.NamespacedType):
        return 'msg', slot, container
    raise TypeError('unsupported slot type %r' % (slot,))


def _msg_class(namespaced):
    import importlib
    module = importlib.import_module('.'.join(namespaced.namespaces))
    return getattr(module, namespaced.name)


def fields(msg_type):
    """Return [(field name, kind, base, container)] of a message type (see ``_slot_kind``)."""
    names = list(msg_type.get_fields_and_field_types())
    return [(name,) + _slot_kind(slot) for name, slot in zip(names, msg_type.SLOT_TYPES)]


def is_stamp_type(msg_type):
    """Return True for builtin_interfaces/Time."""
    return msg_type.__name__ == 'Time' and msg_type.__module__.startswith('builtin_interfaces')


def leaves(msg, path=''):
    """Yield (path, value) of every basic value in ``msg`` (recursing into nested messages)."""
    for name, kind, base, container in fields(type(msg)):
        value = getattr(msg, name)
        here = path + '.' + name if path else name
        if kind == 'msg':
            if container is None:
                yield from leaves(value, here)
            else:
                for i, item in enumerate(value):
                    yield from leaves(item, '%s[%d]' % (here, i))
        elif container is None:
            yield here, value
        else:
            for i, item in enumerate(value):
                yield '%s[%d]' % (here, i), item


def nonfinite_fields(msg, allow=()):
    """Return the paths of NaN / Inf floating-point values in ``msg`` (except ``allow``)."""
    bad = []
    for path, value in leaves(msg):
        if isinstance(value, float) and not math.isfinite(value):
            field = path.split('[')[0].split('.')[-1]
            if field not in allow and path not in allow:
                bad.append('%s=%r' % (path, value))
    return bad


# ----------------------------------------------------------------------------- generator
class MessageFuzzer:
    """Seeded generator of hostile messages of one type (see module docstring).

    :param msg_type: the ROS message class.
    :param seed: RNG seed; the same seed gives the same message sequence.
    :param template: a valid message (e.g. one observed on the topic); default: the
        type's default message with plausible sequences from ``names``.
    :param names: known names for string sequences (joint / channel names), used for
        the default template and mixed into the random messages.
    :param clock_ns: callable returning "now" [ns] for fresh stamps (default: a
        counter advancing 10 ms per message from 1 s).
    :param kinds: the mutation kinds to draw from (default :data:`KINDS`).
    """

    def __init__(self, msg_type, seed=0, template=None, names=(), clock_ns=None, kinds=KINDS):
        self.msg_type = msg_type
        self.rng = random.Random(seed)
        self.names = list(names)
        self.kinds = tuple(kinds)
        self._counter_ns = 1000000000
        self._clock_ns = clock_ns
        self._last_stamp_ns = None
        self.template = template if template is not None else self.default_template()
        self.kind_counts = {}

    # -- templates --------------------------------------------------------------
    def default_template(self):
        """Return a plausible valid message: sequences of strings = ``names``, others alike."""
        msg = self.msg_type()
        length = len(self.names)
        for name, kind, base, container in fields(self.msg_type):
            if container is None or container[0] != 'sequence':
                continue
            if kind == 'string':
                setattr(msg, name, list(self.names))
            elif kind == 'float':
                setattr(msg, name, [0.0] * length)
            elif kind == 'int':
                setattr(msg, name, [0] * length)
            elif kind == 'bool':
                setattr(msg, name, [False] * length)
        return msg

    # -- stamps -----------------------------------------------------------------
    def _now_ns(self):
        if self._clock_ns is not None:
            return int(self._clock_ns())
        self._counter_ns += 10000000
        return self._counter_ns

    def _set_stamp(self, msg, stamp_ns):
        stamp_ns = max(0, int(stamp_ns))
        for stamp in self._stamps(msg):
            stamp.sec = stamp_ns // 1000000000
            stamp.nanosec = stamp_ns % 1000000000

    def _stamps(self, msg):
        found = []
        for name, kind, base, container in fields(type(msg)):
            if kind != 'msg' or container is not None:
                continue
            value = getattr(msg, name)
            if is_stamp_type(type(value)):
                found.append(value)
            else:
                found.extend(self._stamps(value))
        return found

    # -- values -----------------------------------------------------------------
    def _random_float(self):
        r = self.rng.random()
        if r < 0.15:
            return float('nan')
        if r < 0.25:
            return self.rng.choice((float('inf'), float('-inf')))
        if r < 0.4:
            return self.rng.choice(HUGE)
        if r < 0.5:
            return 0.0
        return self.rng.uniform(-10.0, 10.0) * 10.0 ** self.rng.randint(-3, 3)

    def _random_int(self, base):
        low, high = _INT_RANGES.get(base, (-2 ** 31, 2 ** 31 - 1))
        r = self.rng.random()
        if r < 0.3:
            return self.rng.choice((low, high))
        if r < 0.5:
            return max(low, min(high, self.rng.randint(-3, 3)))
        return self.rng.randint(low, high)

    def _random_string(self):
        if self.names and self.rng.random() < 0.6:
            return self.rng.choice(self.names)
        return self.rng.choice(NASTY_STRINGS)

    def _random_value(self, kind, base):
        if kind == 'float':
            value = self._random_float()
            if base == 'float' and math.isfinite(value) and abs(value) > 3.0e38:
                value = math.copysign(float('inf'), value)
            return value
        if kind == 'int':
            return self._random_int(base)
        if kind == 'bool':
            return self.rng.random() < 0.5
        if kind == 'string':
            return self._random_string()
        return None

    def random_message(self, msg_type=None, depth=0):
        """Return a fully random message of ``msg_type`` (default the fuzzed type)."""
        msg_type = msg_type or self.msg_type
        msg = msg_type()
        length = self.rng.choice((0, 1, 2, 3, 3, 4, 5, 8, len(self.names)))
        for name, kind, base, container in fields(msg_type):
            if kind == 'msg':
                cls = _msg_class(base)
                if is_stamp_type(cls):
                    continue
                if container is None:
                    setattr(msg, name, self.random_message(cls, depth + 1))
                elif container[0] == 'sequence' and depth < 2:
                    setattr(msg, name, [self.random_message(cls, depth + 1)
                                        for _ in range(self.rng.randint(0, 2))])
                continue
            if container is None:
                setattr(msg, name, self._random_value(kind, base))
            elif container[0] == 'array':
                setattr(msg, name, [self._random_value(kind, base) for _ in range(container[1])])
            else:
                n = length if self.rng.random() < 0.7 else self.rng.randint(0, 8)
                if container[1] is not None:
                    n = min(n, container[1])
                setattr(msg, name, [self._random_value(kind, base) for _ in range(n)])
        return msg

    # -- mutations --------------------------------------------------------------
    def _numeric_slots(self, msg, kinds=('float',)):
        """Return [(owner, field, index or None, kind, base)] of numeric values in ``msg``."""
        slots = []
        for name, kind, base, container in fields(type(msg)):
            value = getattr(msg, name)
            if kind == 'msg':
                items = [value] if container is None else list(value)
                for item in items:
                    if not is_stamp_type(type(item)):
                        slots.extend(self._numeric_slots(item, kinds))
            elif kind in kinds:
                if container is None:
                    slots.append((msg, name, None, kind, base))
                else:
                    slots.extend((msg, name, i, kind, base) for i in range(len(value)))
        return slots

    def _sequences(self, msg):
        found = []
        for name, kind, base, container in fields(type(msg)):
            value = getattr(msg, name)
            if container is not None and container[0] == 'sequence':
                found.append((msg, name, kind, base))
            elif kind == 'msg' and container is None and not is_stamp_type(type(value)):
                found.extend(self._sequences(value))
        return found

    def _string_slots(self, msg):
        slots = []
        for name, kind, base, container in fields(type(msg)):
            value = getattr(msg, name)
            if kind == 'string':
                if container is None:
                    slots.append((msg, name, None))
                else:
                    slots.extend((msg, name, i) for i in range(len(value)))
            elif kind == 'msg' and container is None and not is_stamp_type(type(value)):
                slots.extend(self._string_slots(value))
        return slots

    @staticmethod
    def _put(owner, name, index, value):
        if index is None:
            setattr(owner, name, value)
        else:
            values = list(getattr(owner, name))
            values[index] = value
            setattr(owner, name, values)

    def _poison_floats(self, msg, choices):
        slots = self._numeric_slots(msg)
        if not slots:
            return False
        for owner, name, index, _, base in self.rng.sample(slots, self.rng.randint(
                1, min(3, len(slots)))):
            value = self.rng.choice(choices)
            if base == 'float' and math.isfinite(value) and abs(value) > 3.0e38:
                value = math.copysign(float('inf'), value)
            self._put(owner, name, index, value)
        return True

    def mutate(self, kind, msg=None):
        """Return a copy of the template (or ``msg``) mutated by ``kind``; None if n/a."""
        msg = copy.deepcopy(self.template if msg is None else msg)
        now = self._now_ns()
        stamp = now
        if kind == 'valid':
            pass
        elif kind == 'nan':
            if not self._poison_floats(msg, (float('nan'),)):
                return None
        elif kind == 'inf':
            if not self._poison_floats(msg, (float('inf'), float('-inf'))):
                return None
        elif kind == 'huge':
            if not self._poison_floats(msg, HUGE):
                return None
        elif kind == 'rail':
            slots = self._numeric_slots(msg, kinds=('int',))
            if not slots:
                return None
            for owner, name, index, _, base in self.rng.sample(slots, self.rng.randint(
                    1, min(3, len(slots)))):
                self._put(owner, name, index, self.rng.choice(_INT_RANGES.get(base, (0, 1))))
        elif kind == 'empty':
            sequences = self._sequences(msg)
            if not sequences:
                return None
            for owner, name, _, _ in sequences:
                if self.rng.random() < 0.7:
                    setattr(owner, name, [])
        elif kind == 'wrong_length':
            sequences = self._sequences(msg)
            if not sequences:
                return None
            owner, name, seq_kind, base = self.rng.choice(sequences)
            values = list(getattr(owner, name))
            if values and self.rng.random() < 0.5:
                del values[self.rng.randrange(len(values))]
            else:
                for _ in range(self.rng.randint(1, 3)):
                    values.append(self._random_value(seq_kind, base) if seq_kind != 'msg'
                                  else _msg_class(base)())
            setattr(owner, name, values)
        elif kind in ('unknown_names', 'duplicate_names'):
            slots = self._string_slots(msg)
            if not slots:
                return None
            owner, name, index = self.rng.choice(slots)
            if kind == 'unknown_names':
                self._put(owner, name, index, self.rng.choice(NASTY_STRINGS))
            else:
                values = list(getattr(owner, name)) if index is not None else None
                if not values or len(values) < 2:
                    return None
                i, j = self.rng.sample(range(len(values)), 2)
                values[j] = values[i]
                setattr(owner, name, values)
        elif kind == 'stamp_backwards':
            stamp = now - self.rng.randint(1000000, 1000000000)
        elif kind == 'stamp_duplicate':
            stamp = self._last_stamp_ns if self._last_stamp_ns is not None else now
        elif kind == 'stamp_zero':
            stamp = 0
        elif kind == 'stamp_future':
            stamp = now + self.rng.randint(1000000, 30000000)
        elif kind == 'random':
            msg = self.random_message()
        else:
            raise ValueError('unknown mutation kind %r' % (kind,))
        if kind.startswith('stamp') and not self._stamps(msg):
            return None
        self._set_stamp(msg, stamp)
        if kind not in ('stamp_backwards', 'stamp_zero'):
            self._last_stamp_ns = stamp
        return msg

    def next(self):
        """Return (kind, message): one hostile message (kinds drawn uniformly, seeded)."""
        while True:
            kind = self.rng.choice(self.kinds)
            msg = self.mutate(kind)
            if msg is not None:
                self.kind_counts[kind] = self.kind_counts.get(kind, 0) + 1
                return kind, msg

    def generate(self, count):
        """Return ``count`` (kind, message) pairs."""
        return [self.next() for _ in range(count)]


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
    bool; for strings the quoted choices of the description, e.g. ``'lab' | 'thesis'``),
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
            # enumerations name their choices in quotes: "'lab' | 'thesis'"
            quoted = re.findall(r"'([^'\s]+)'", descriptor.description)
            return [q for q in quoted if q != base] + [base + '_fuzz',
                                                       'fuzz_%d' % rng.randint(0, 999)]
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
    """Return {node name: NodeEntry} of the lab nodes that can be started.

    Nodes listed in ``nodes.yaml`` are taken from there; a lab node not (yet) listed
    but installed gets an entry with ``config/<name>.yaml`` when that file exists.
    """
    import os
    from crane_bringup.graph import load_graph, NodeEntry
    graph = graph or load_graph()
    entries = {node.name: node for node in graph.nodes
               if executable_exists(node.package, node.executable)}
    for name, package in LAB_NODES:
        if name in entries or not executable_exists(package, name):
            continue
        config = name + '.yaml'
        if not os.path.isfile(os.path.join(graph.config_dir, config)):
            config = None
        entries[name] = NodeEntry({'name': name, 'package': package, 'executable': name,
                                   'config': config, 'model': True,
                                   'simulation_only': name == 'plant'}, graph.config_dir)
    return entries


def start_entry(ros_graph, entry, namespace='/crane', preset='lab', parameters=None,
                remaps=None):
    """Start a graph node in ``ros_graph`` (a RosTestGraph) as bringup would; return it."""
    values = entry.parameter_overrides(preset, False)
    values.update(parameters or {})
    return ros_graph.start(entry.package, entry.executable, name=entry.name,
                           namespace=namespace, params_files=entry.parameter_files(preset),
                           parameters=values, remaps=remaps)
