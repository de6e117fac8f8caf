"""Seeded hostile messages of any ROS message type (test support).

:class:`MessageFuzzer` generates messages of any ROS message type from its introspection
(``SLOT_TYPES`` / ``get_fields_and_field_types``): seeded, reproducible mutations of a
valid *template* message - NaN, +-Inf, huge values, integer rails, empty and wrong-length
sequences, unknown / duplicate / empty names, out-of-order, duplicate, zero and slightly
future stamps, random enum values - and fully random messages.  :func:`leaves` and
:func:`nonfinite_fields` walk a message's fields (the latter also for
:class:`crane_bringup.testing.fuzzing.OutputChecker`).  Used by ``test_input_fuzzing.py``.
"""

import copy
import math
import random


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
