"""Sample stamps and clocks that go back in time: out of order, or a source that restarted.

ROS-free.  Every node that needs its input stamps to increase (sensor_driver on io/adc,
estimator on imu/*, position_controller on joint_states and io/winch, winch_controller
on io/winch) classifies each stamp with one :class:`SourceRestartDetector`:

``IN_ORDER``
    after the last accepted stamp: used.
``DUPLICATE``
    equal to the last accepted stamp: rejected and counted (the winch controller,
    whose core takes a repeated stamp as a zero-length period, passes it on).
``OUT_OF_ORDER``
    before the last accepted stamp by at most ``tolerance_s``: a sample overtaken by
    a newer one (a few periods at most in a working lab); rejected and counted, the
    stream goes on with the next newer sample.
``RESTART``
    before the last accepted stamp by more than ``tolerance_s``: the source started
    again with its clock from an earlier time (a recording replayed a second time, a
    hardware driver or simulator restarted from zero).  The sample is used as the
    first one of the new source; the node logs it once and resets what depends on
    the old time base (filters, integrators, rate estimates, queued references, stamp
    bookkeeping), as ROS tools treat a backwards time jump.

Without the restart rule one replayed recording killed the lab for good: every sample of
the second replay was older than the last one of the first, and all were rejected.

Tolerance (:data:`DEFAULT_RESTART_TOLERANCE_S` = 1 s): 100 periods of the lab's 100 Hz
PLC cycle, far more than any reordering of a working stream (a sample overtaken by a
few newer ones) and less than any real restart; a source that restarts less than 1 s
behind its last stamp is dead for at most that 1 s (its samples are out of order until
they pass the old last stamp).  ``tolerance_s = 0`` takes every step back as a restart.

:class:`MonotonicTime` is the same rule for the node clock: under ``use_sim_time`` the
clock (``/clock``) jumps back when its publisher starts again.  Timeouts measured on the
node clock (``now - last_arrival > timeout``) would then be negative and never expire
until the clock caught up again: the node time this class returns continues from where
it was (the jump is absorbed into an offset), so every age and timeout runs on.
"""

import math

IN_ORDER = 'in_order'
DUPLICATE = 'duplicate'
OUT_OF_ORDER = 'out_of_order'
RESTART = 'restart'

KINDS = (IN_ORDER, DUPLICATE, OUT_OF_ORDER, RESTART)

#: A stamp further back than this before the last accepted one starts a new source [s].
DEFAULT_RESTART_TOLERANCE_S = 1.0

NANOSECONDS = 1000000000


def _tolerance(tolerance_s):
    value = float(tolerance_s)
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError('restart tolerance must be finite and >= 0 s, got %r' % (tolerance_s,))
    return value


def classify_stamp(stamp_ns, last_ns, tolerance_ns):
    """Return the kind of ``stamp_ns`` after the last accepted ``last_ns`` (None: none) [ns].

    The rule of :class:`SourceRestartDetector` as a function, for a core that keeps its
    own last stamp: a restart is a step back by more than ``tolerance_ns``.
    """
    if last_ns is None or stamp_ns > last_ns:
        return IN_ORDER
    if stamp_ns == last_ns:
        return DUPLICATE
    if last_ns - stamp_ns <= tolerance_ns:
        return OUT_OF_ORDER
    return RESTART


class SourceRestartDetector:
    """Classify the stamps of one stream: in order, duplicate, out of order or restart.

    :param tolerance_s: a stamp more than this before the last accepted one is a
        restart of the source [s], >= 0 (:data:`DEFAULT_RESTART_TOLERANCE_S`).

    Stamps are integers in nanoseconds (:meth:`classify`) or floats in seconds
    (:meth:`classify_s`).  Counters: ``restarts``, ``out_of_order``, ``duplicates``.
    """

    def __init__(self, tolerance_s=DEFAULT_RESTART_TOLERANCE_S):
        self._tolerance_ns = 0
        self.tolerance_s = tolerance_s
        self.last_ns = None             # last accepted stamp [ns] (None: none yet)
        self.restarts = 0
        self.out_of_order = 0
        self.duplicates = 0
        self.last_jump_ns = 0           # how far back the last restart went [ns]

    @property
    def tolerance_s(self):
        """Return the restart tolerance [s]."""
        return self._tolerance_ns / NANOSECONDS

    @tolerance_s.setter
    def tolerance_s(self, value):
        self._tolerance_ns = int(round(_tolerance(value) * NANOSECONDS))

    def classify(self, stamp_ns):
        """Classify ``stamp_ns`` [ns] against the last accepted stamp and return the kind.

        ``IN_ORDER`` and ``RESTART`` make it the last accepted stamp; ``DUPLICATE`` and
        ``OUT_OF_ORDER`` leave the state as it was (and count).
        """
        stamp_ns = int(stamp_ns)
        last = self.last_ns
        kind = classify_stamp(stamp_ns, last, self._tolerance_ns)
        if kind == IN_ORDER:
            self.last_ns = stamp_ns
        elif kind == DUPLICATE:
            self.duplicates += 1
        elif kind == OUT_OF_ORDER:
            self.out_of_order += 1
        else:
            self.restarts += 1
            self.last_jump_ns = last - stamp_ns
            self.last_ns = stamp_ns
        return kind

    def classify_s(self, stamp_s):
        """Classify a stamp given in seconds (see :meth:`classify`)."""
        return self.classify(int(round(float(stamp_s) * NANOSECONDS)))

    def reset(self):
        """Forget the last stamp (the next one is in order); the counters stay."""
        self.last_ns = None

    def describe_restart(self, stream):
        """Return the one log line of the last restart on ``stream`` (a topic name)."""
        return ('%s: stamps went back by %.3f s (> restart tolerance %.3g s) to %.3f s: the '
                'source restarted; state reset, carrying on from the new samples'
                % (stream, self.last_jump_ns / NANOSECONDS, self.tolerance_s,
                   self.last_ns / NANOSECONDS))


class MonotonicTime:
    """Node time that never goes back: the clock plus the sum of its backward jumps.

    :param tolerance_s: a step back of the clock by more than this is a jump of the
        clock's source [s] (counted in ``jumps``) and absorbed into the offset; over a
        smaller one the node time stands still until the clock passes it again.  Either
        way :meth:`now_s` never decreases.

    A node that registers a clock jump callback (rclpy ``Clock.create_jump_callback``)
    hands the jump to :meth:`jumped` as it happens; without one, :meth:`now_s` finds the
    jump itself on the next reading.
    """

    def __init__(self, tolerance_s=0.0):
        self.tolerance_s = _tolerance(tolerance_s)
        self.offset_s = 0.0             # added to the clock [s]
        self._last_raw_s = None
        self._last_s = None
        self.jumps = 0
        self.last_jump_s = 0.0          # how far back the last jump went [s] (> 0)

    def jumped(self, delta_s):
        """Take a clock jump of ``delta_s`` [s] (negative = back); return True if absorbed.

        Call it after the clock was set (rclpy's post-jump callback gives the delta).
        """
        delta_s = float(delta_s)
        if not (math.isfinite(delta_s) and delta_s < 0.0):
            return False
        self.offset_s -= delta_s
        if self._last_raw_s is not None:
            self._last_raw_s += delta_s
        if -delta_s > self.tolerance_s:
            self.jumps += 1
            self.last_jump_s = -delta_s
        return True

    def now_s(self, raw_s):
        """Return the node time [s] for the clock reading ``raw_s`` [s]."""
        raw_s = float(raw_s)
        last_raw = self._last_raw_s
        if last_raw is not None and raw_s < last_raw - self.tolerance_s:
            self.jumped(raw_s - last_raw)
        self._last_raw_s = raw_s
        value = raw_s + self.offset_s
        if self._last_s is not None and value < self._last_s:
            value = self._last_s         # a step back within the tolerance
        self._last_s = value
        return value


def stamp_to_seconds(stamp):
    """Return a builtin_interfaces/Time as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_ns_to_seconds(stamp_ns):
    """Return :func:`stamp_to_seconds` of the Time of ``stamp_ns`` (integer ns), same float.

    For code that runs a node's core without messages (the in-process lab): the core then
    gets the very sample time the node computes from the stamp.
    """
    sec, nanosec = divmod(stamp_ns, 1000000000)
    return sec + nanosec * 1e-9


def all_finite(values):
    """Return True if every element of ``values`` is a finite number."""
    return all(math.isfinite(v) for v in values)


def stamp_to_ns(stamp):
    """Return a builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1000000000 + stamp.nanosec
