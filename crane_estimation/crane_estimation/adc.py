"""SINT16 counts <-> volts of the lab PLC's analogue I/O (thesis §5.2.1, eq. 5.1).

The Bachmann GIO212 reads and writes +-10 V with a 16-bit signed integer.  Eq. 5.1,
taken as printed (ERRATA 45, both presets)::

    V = V_range / 65535 * SINT16,        V_range = 20 V

so +32767 reads +9.99985 V and -32768 reads -10.00015 V (the scale is slightly
asymmetric, as printed).  The inverse (volts -> counts) rounds to the nearest count
and clips to the int16 range.

Rail detection: a channel whose count is at either end of the scale is "at the rail"
(a shorted/open input or a sensor far outside its range); its value is not a
measurement.  The rails are taken symmetric, |count| >= 32767 (|V| >= 9.99985 V), so
that an input clipped at exactly -10 V, which rounds to -32767 or -32768 depending on
the rounding rule, is flagged like one clipped at +10 V.

Units: volts [V], counts [-].  Pure Python on floats/ints (hot path, 100 Hz per channel).
"""

import math
import operator

COUNT_MIN = -32768
COUNT_MAX = 32767
VOLTAGE_RANGE_V = 20.0
"""Full range of the analogue channels, +-10 V (§5.2.1)."""

COUNTS_SPAN = 65535
"""Divisor of eq. 5.1: the number of int16 steps (32767 - (-32768))."""

VOLTS_PER_COUNT = VOLTAGE_RANGE_V / COUNTS_SPAN
"""Eq. 5.1 scale, 3.0518e-4 V per count."""

RAIL_COUNT = COUNT_MAX
"""|count| >= RAIL_COUNT is a rail reading (see module docstring)."""


def _check_count(count):
    if type(count) is int and COUNT_MIN <= count <= COUNT_MAX:
        return count            # the usual case, checked at once
    if isinstance(count, bool):
        raise ValueError('ADC count must be an integer, got %r' % (count,))
    try:
        value = operator.index(count)
    except TypeError:
        raise ValueError('ADC count must be an integer, got %r' % (count,)) from None
    if value < COUNT_MIN or value > COUNT_MAX:
        raise ValueError('ADC count %d outside the int16 range [%d, %d]'
                         % (value, COUNT_MIN, COUNT_MAX))
    return value


def counts_to_volts(count, volts_per_count=VOLTS_PER_COUNT):
    """Convert one SINT16 count to volts, eq. 5.1 as printed (ERRATA 45).

    :param count: int16 count in [-32768, 32767] (numpy integers accepted).
    :param volts_per_count: scale [V/count], default 20/65535.
    :returns: voltage [V].
    :raises ValueError: non-integer or out-of-range count.
    """
    return volts_per_count * _check_count(count)


def volts_to_counts(volts, volts_per_count=VOLTS_PER_COUNT):
    """Convert a voltage to the SINT16 count that produces it (inverse of eq. 5.1).

    Rounds to the nearest count (halves away from zero) and clips to the int16 range,
    so any voltage beyond +-10 V lands on the rails.

    :param volts: voltage [V], finite.
    :returns: int count in [-32768, 32767].
    :raises ValueError: NaN or infinite voltage.
    """
    volts = float(volts)
    if not math.isfinite(volts):
        raise ValueError('voltage must be finite, got %r' % volts)
    scaled = volts / volts_per_count
    # halves away from zero: int() truncates, which is floor for the non-negative argument
    count = int(scaled + 0.5) if scaled >= 0.0 else -int(-scaled + 0.5)
    if count > COUNT_MAX:
        return COUNT_MAX
    if count < COUNT_MIN:
        return COUNT_MIN
    return count


def is_at_rail(count):
    """Return True if the count is at an ADC rail (|count| >= 32767).

    :param count: int16 count.
    :raises ValueError: non-integer or out-of-range count.
    """
    value = _check_count(count)
    return value >= RAIL_COUNT or value <= -RAIL_COUNT


def decode_frame(channels, counts, volts_per_count=VOLTS_PER_COUNT):
    """Decode one ADC frame into per-channel volts and rail flags.

    :param channels: sequence of channel names (str).
    :param counts: sequence of int16 counts, same length.
    :returns: dict name -> (volts [V], at_rail bool).
    :raises ValueError: length mismatch, duplicate names, bad counts.
    """
    if len(channels) != len(counts):
        raise ValueError('ADC frame has %d channel names but %d counts'
                         % (len(channels), len(counts)))
    decoded = {}
    for name, count in zip(channels, counts):
        if name in decoded:
            raise ValueError('duplicate ADC channel name %r' % (name,))
        value = _check_count(count)
        decoded[name] = (volts_per_count * value, value >= RAIL_COUNT or value <= -RAIL_COUNT)
    return decoded
