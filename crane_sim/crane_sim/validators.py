"""Custom validators of the plant's parameter schema (``crane_sim::validators::*``)."""


#: The sample topics (relative; /clock absolute), in the order of the plant's writers.
SAMPLE_TOPICS = ('io/adc', 'io/digital', 'io/winch', 'sim/joint_states', '/clock')


def parse_expected_readers(value):
    """Return ``{topic: count}`` of a lockstep_expected_readers value (ValueError if bad)."""
    out = {}
    for entry in value:
        if not entry:
            continue
        topic, sep, count = entry.rpartition(':')
        if not sep or topic not in SAMPLE_TOPICS:
            raise ValueError("entry %r is not 'topic:count' with topic one of %s"
                             % (entry, ', '.join(SAMPLE_TOPICS)))
        try:
            number = int(count)
        except ValueError:
            raise ValueError('entry %r: count %r is not an integer' % (entry, count)) from None
        if not 0 <= number <= 1000:
            raise ValueError('entry %r: count must be in [0, 1000]' % (entry,))
        out[topic] = number
    return out


def expected_readers(value):
    """Return why ``lockstep_expected_readers`` entries are no ``topic:count`` list, or None."""
    try:
        parse_expected_readers(value)
    except ValueError as error:
        return str(error)
    return None


expected_readers.describe = lambda: "topic:count entries, [''] = none"
