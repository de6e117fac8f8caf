"""Numeric time series of message fields in a recording (``position[lower_arm_joint]``)."""

import re

from crane_bringup.recording.reader import iter_records, MessageDecoders, recording_info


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
    decoders = MessageDecoders(decode)
    for log_ns, publish_ns, topic, schema, data in iter_records(path, list(by_topic)):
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
