"""Joint reference generation for the position controller (ROS-free).

The backstepping law of Sec. 4.1 needs a reference x_d and, in the ``lab``
preset, its derivatives (ERRATA 16: reference feed-forward uses x_d', x_d'').
:class:`ReferenceGenerator` produces ``(position, velocity, acceleration)``
for the three joints (base, lower arm, upper arm) from either

* a position-only *target*: shaped into a time-optimal trapezoidal
  (rate- and acceleration-limited) profile whose position, velocity and
  acceleration are exact piecewise polynomials, re-planned from the current
  reference state (so a new target never makes the reference jump);
* a *stream* of position + velocity + acceleration samples (e.g. a scenario
  script or ``position_controller/reference`` messages), followed as given and
  extrapolated between samples with its own derivatives; after
  ``stream_timeout_s`` without a new sample the reference brakes to rest at
  the acceleration limit;
* :meth:`ReferenceGenerator.hold`: the reference is set to the measured
  position at rest (safety recovery: the controller's error is then zero, so
  its command does not jump).

Every output is clamped to ``[lower limit + margin, upper limit - margin]``
(Table 4.3; the base has no limits) and, with the stop-sensor inputs, never
moves further into an active end-stop sensor than the measured position.

Units: rad, rad/s, rad/s^2, s.  The clock ``t`` is supplied by the caller
(simulated or ROS time), so the generator is deterministic.
"""

import math
from collections import namedtuple

NUM_JOINTS = 3

JointReference = namedtuple('JointReference', ['position', 'velocity', 'acceleration'])
JointReference.__doc__ = """Reference for the three joints (tuples of 3 floats).

Units: position rad, velocity rad/s, acceleration rad/s^2.
"""


def _as_triple(name, value, allow_inf=False):
    """Return ``value`` as a tuple of 3 floats, or raise ValueError."""
    try:
        items = tuple(map(float, value))
    except TypeError:
        raise ValueError('%s must be a sequence of %d numbers, got %r'
                         % (name, NUM_JOINTS, value)) from None
    if len(items) != NUM_JOINTS:
        raise ValueError('%s must have %d entries, got %d' % (name, NUM_JOINTS, len(items)))
    if math.isfinite(items[0] + items[1] + items[2]):
        return items        # all finite (a sum with a NaN or an Inf in it is not)
    for i, v in enumerate(items):
        if math.isnan(v) or (not allow_inf and math.isinf(v)):
            raise ValueError('%s[%d] must be finite, got %r' % (name, i, v))
    return items


def _as_flags(name, value):
    """Return ``value`` as a tuple of 3 bools (None -> all False)."""
    if value is None:
        return (False, False, False)
    items = tuple(map(bool, value))
    if len(items) != NUM_JOINTS:
        raise ValueError('%s must have %d entries, got %d' % (name, NUM_JOINTS, len(items)))
    return items


class TrapezoidProfile:
    """Time-optimal 1-D move to rest at ``target`` from ``(p0, v0)`` at ``t0``.

    Constant-acceleration segments (accelerate/decelerate at ``a_max``,
    cruise at ``v_max``; triangular when the distance is short).  A start
    velocity pointing away from the target, or one too fast to stop in time,
    is handled by braking first (one combined segment).  ``sample(t)``
    returns the exact position, velocity and acceleration.

    Units: rad, rad/s, rad/s^2, s.
    """

    __slots__ = ('t0', 'segments', 'end_time', 'target')

    def __init__(self, t0, p0, v0, target, v_max, a_max):
        """Plan the move; ``v_max`` and ``a_max`` must be > 0."""
        self.t0 = t0
        self.target = target
        d = target - p0
        stop_dist = v0 * abs(v0) / (2.0 * a_max)
        gap = d - stop_dist
        if gap > 0.0:
            s = 1.0
        elif gap < 0.0:
            s = -1.0
        else:
            s = 1.0 if v0 >= 0.0 else -1.0
        # Work in the frame where the main motion is positive.
        dp = s * d
        vs = s * v0
        v_peak = math.sqrt(max(a_max * dp + 0.5 * vs * vs, 0.0))
        if v_peak > v_max:
            v_peak = v_max
        # Phase 1: vs -> v_peak, phase 3: v_peak -> 0; cruise fills the rest.
        a1 = a_max if v_peak >= vs else -a_max
        t1 = abs(v_peak - vs) / a_max
        d1 = (v_peak * v_peak - vs * vs) / (2.0 * a1) if t1 > 0.0 else 0.0
        t3 = v_peak / a_max
        d3 = v_peak * v_peak / (2.0 * a_max)
        d2 = dp - d1 - d3
        t2 = d2 / v_peak if (v_peak > 0.0 and d2 > 0.0) else 0.0
        segments = []
        t, p, v = t0, p0, v0
        for duration, acc in ((t1, s * a1), (t2, 0.0), (t3, -s * a_max)):
            if duration > 0.0:
                segments.append((t, p, v, acc))
                p = p + v * duration + 0.5 * acc * duration * duration
                v = v + acc * duration
                t = t + duration
        self.segments = segments
        self.end_time = t

    def sample(self, t):
        """Return ``(position, velocity, acceleration)`` at time ``t``."""
        if t >= self.end_time or not self.segments:
            return self.target, 0.0, 0.0
        seg = self.segments[0]
        for candidate in self.segments:
            if t >= candidate[0]:
                seg = candidate
            else:
                break
        ts, p, v, acc = seg
        tau = t - ts
        if tau < 0.0:
            tau = 0.0
        return p + v * tau + 0.5 * acc * tau * tau, v + acc * tau, acc


class _Hold:
    """Constant reference (used by hold() and stop clamps)."""

    __slots__ = ('position',)

    def __init__(self, position):
        self.position = position

    def sample(self, t):
        return self.position, 0.0, 0.0


class _StreamSample:
    """A streamed sample, extrapolated with its own derivatives."""

    __slots__ = ('t0', 'p', 'v', 'a')

    def __init__(self, t0, p, v, a):
        self.t0, self.p, self.v, self.a = t0, p, v, a

    def sample(self, t):
        tau = t - self.t0
        if tau < 0.0:
            tau = 0.0
        return self.p + self.v * tau + 0.5 * self.a * tau * tau, self.v + self.a * tau, self.a


class ReferenceGenerator:
    """Shape, stream, clamp and hold joint references (see module docstring).

    :param lower_limits_rad: joint lower limits (3,), ``-inf`` for none
        (Table 4.3 via ``CraneModel.joint_lower_limits``).
    :param upper_limits_rad: joint upper limits (3,), ``+inf`` for none.
    :param margin_rad: distance kept from each finite limit, >= 0 (scalar
        or (3,)).
    :param max_velocity_rad_s: speed limit of shaped moves (3,) or scalar, > 0.
        Default 8 deg/s: the Fig. 4.2 ramp (30.2 -> 86 deg in 7 s).
    :param max_acceleration_rad_s2: acceleration limit of shaped moves and of
        braking, > 0.  Default 0.5 rad/s^2 (thesis silent).
    :param stream_timeout_s: a stream older than this brakes to rest; > 0.
    """

    def __init__(self, lower_limits_rad, upper_limits_rad, margin_rad=0.0,
                 max_velocity_rad_s=math.radians(8.0), max_acceleration_rad_s2=0.5,
                 stream_timeout_s=0.5):
        lower = _as_triple('lower_limits_rad', lower_limits_rad, allow_inf=True)
        upper = _as_triple('upper_limits_rad', upper_limits_rad, allow_inf=True)
        margin = self._per_joint('margin_rad', margin_rad)
        for i in range(NUM_JOINTS):
            if margin[i] < 0.0:
                raise ValueError('margin_rad[%d] must be >= 0, got %r' % (i, margin[i]))
            if not lower[i] + margin[i] <= upper[i] - margin[i]:
                raise ValueError('joint %d: lower limit + margin (%g) exceeds upper limit - '
                                 'margin (%g)' % (i, lower[i] + margin[i], upper[i] - margin[i]))
        self.lower_rad = tuple(lower[i] + margin[i] for i in range(NUM_JOINTS))
        self.upper_rad = tuple(upper[i] - margin[i] for i in range(NUM_JOINTS))
        self.max_velocity_rad_s = self._positive('max_velocity_rad_s', max_velocity_rad_s)
        self.max_acceleration_rad_s2 = self._positive('max_acceleration_rad_s2',
                                                      max_acceleration_rad_s2)
        stream_timeout_s = float(stream_timeout_s)
        if not stream_timeout_s > 0.0 or math.isinf(stream_timeout_s):
            raise ValueError('stream_timeout_s must be finite and > 0, got %r'
                             % stream_timeout_s)
        self.stream_timeout_s = stream_timeout_s
        self._plans = [_Hold(self._clamp_joint(i, 0.0)) for i in range(NUM_JOINTS)]
        self._stream_time = None
        self._last = None

    # ----------------------------------------------------------- validation
    @staticmethod
    def _per_joint(name, value):
        if isinstance(value, (int, float)):
            value = (value,) * NUM_JOINTS
        return _as_triple(name, value)

    def _positive(self, name, value):
        values = self._per_joint(name, value)
        for i, v in enumerate(values):
            if not v > 0.0:
                raise ValueError('%s[%d] must be > 0, got %r' % (name, i, v))
        return values

    def _clamp_joint(self, i, p):
        lo, hi = self.lower_rad[i], self.upper_rad[i]
        return lo if p < lo else hi if p > hi else p

    # ---------------------------------------------------------------- modes
    def hold(self, t, position_rad):
        """Hold at the measured ``position_rad`` (3,) with zero velocity from ``t``.

        For safety recovery: the controller's tracking error becomes zero, so
        its command does not jump.  The position is clamped to the limits.
        """
        q = _as_triple('position_rad', position_rad)
        self._plans = [_Hold(self._clamp_joint(i, q[i])) for i in range(NUM_JOINTS)]
        self._stream_time = None
        self._last = None

    def hold_joint(self, i, position_rad):
        """Hold joint ``i`` alone at ``position_rad`` (clamped), at rest; the others go on.

        For a joint the controller does not control (no feedback, or not yet engaged):
        its reference follows the measurement, so taking it over later starts from there.
        """
        self._plans[i] = _Hold(self._clamp_joint(i, float(position_rad)))

    def set_target(self, t, position_rad):
        """Move to ``position_rad`` (3,) along trapezoidal profiles from the current reference.

        The target is clamped to the limits.  Each joint is planned
        independently from the reference's present position and velocity.
        """
        target = _as_triple('position_rad', position_rad)
        t = float(t)
        state = [plan.sample(t) for plan in self._plans]
        self._plans = [self._plan_move(t, state[i][0], state[i][1], target[i], i)
                       for i in range(NUM_JOINTS)]
        self._stream_time = None

    def set_stream(self, t, position_rad, velocity_rad_s=None, acceleration_rad_s2=None):
        """Follow a streamed sample ``(position, velocity, acceleration)`` given at ``t``.

        Velocity and acceleration default to zero.  The sample is followed as
        given (no shaping) and extrapolated until the next one.
        """
        p = _as_triple('position_rad', position_rad)
        v = (0.0,) * NUM_JOINTS if velocity_rad_s is None else _as_triple(
            'velocity_rad_s', velocity_rad_s)
        a = (0.0,) * NUM_JOINTS if acceleration_rad_s2 is None else _as_triple(
            'acceleration_rad_s2', acceleration_rad_s2)
        t = float(t)
        self._plans = [_StreamSample(t, p[i], v[i], a[i]) for i in range(NUM_JOINTS)]
        self._stream_time = t

    def _plan_move(self, t, p0, v0, target, i):
        target = self._clamp_joint(i, target)
        vmax = self.max_velocity_rad_s[i]
        if abs(v0) > vmax:
            v0 = math.copysign(vmax, v0)
        if p0 == target and v0 == 0.0:
            return _Hold(target)
        return TrapezoidProfile(t, p0, v0, target, vmax, self.max_acceleration_rad_s2[i])

    def move_targets(self):
        """Return ``{joint index: target}`` of the shaped moves (trapezoids) in the plans."""
        return {i: plan.target for i, plan in enumerate(self._plans)
                if isinstance(plan, TrapezoidProfile)}

    @property
    def active_target(self):
        """Return the final positions (3,) of the plans (streams: last sample position)."""
        out = []
        for plan in self._plans:
            if isinstance(plan, TrapezoidProfile):
                out.append(plan.target)
            elif isinstance(plan, _Hold):
                out.append(plan.position)
            else:
                out.append(plan.p)
        return tuple(out)

    # ------------------------------------------------------------- sampling
    def sample(self, t, measured_position_rad=None, lower_stop_active=None,
               upper_stop_active=None):
        """Return the :data:`JointReference` at time ``t``.

        :param measured_position_rad: measured joint positions (3,); required
            when a stop sensor is active.
        :param lower_stop_active: per joint, True while the stop sensor at the
            lower end is active; the reference then may not be below the
            measured position and has no velocity/acceleration downwards.  The
            joint's plan is replaced by a hold at the clamped position so that
            releasing the sensor does not make the reference jump.
        :param upper_stop_active: same for the upper end.
        """
        t = float(t)
        if (self._stream_time is not None
                and t - self._stream_time > self.stream_timeout_s):
            # Stale stream: brake to rest from the extrapolated state.
            t_stale = self._stream_time + self.stream_timeout_s
            new_plans = []
            for i, plan in enumerate(self._plans):
                p, v, _ = plan.sample(t_stale)
                a = self.max_acceleration_rad_s2[i]
                stop = p + v * abs(v) / (2.0 * a)
                new_plans.append(self._plan_move(t_stale, p, v, stop, i))
            self._plans = new_plans
            self._stream_time = None
        lower_stop = _as_flags('lower_stop_active', lower_stop_active)
        upper_stop = _as_flags('upper_stop_active', upper_stop_active)
        q = None
        if any(lower_stop) or any(upper_stop):
            if measured_position_rad is None:
                raise ValueError('measured_position_rad is required while a stop sensor '
                                 'is active')
            q = _as_triple('measured_position_rad', measured_position_rad)
        pos, vel, acc = [0.0] * 3, [0.0] * 3, [0.0] * 3
        for i, plan in enumerate(self._plans):
            p, v, a = plan.sample(t)
            lo, hi = self.lower_rad[i], self.upper_rad[i]
            if p <= lo:
                p = lo
                v = v if v > 0.0 else 0.0
                a = a if a > 0.0 else 0.0
            elif p >= hi:
                p = hi
                v = v if v < 0.0 else 0.0
                a = a if a < 0.0 else 0.0
            if lower_stop[i] and (p < q[i] or v < 0.0):
                p = max(p, q[i])
                self._plans[i] = _Hold(p)
                v = a = 0.0
            elif upper_stop[i] and (p > q[i] or v > 0.0):
                p = min(p, q[i])
                self._plans[i] = _Hold(p)
                v = a = 0.0
            pos[i], vel[i], acc[i] = p, v, a
        self._last = JointReference(tuple(pos), tuple(vel), tuple(acc))
        return self._last


class SineReference:
    """theta_d = theta_0 + amplitude sin(omega t) per joint, with exact derivatives.

    The Sec. 4.1.4 sine test, eq. 4.17, about the start pose (ERRATA 22):
    ``SineReference(q0, [0, 5 deg, 5 deg], pi / 4)``.

    Units: rad, rad/s (omega), s.
    """

    def __init__(self, offset_rad, amplitude_rad, omega_rad_s, t0=0.0):
        """Store offset (3,), amplitude (3,) or scalar, angular frequency and start time."""
        self.offset = _as_triple('offset_rad', offset_rad)
        if isinstance(amplitude_rad, (int, float)):
            amplitude_rad = (amplitude_rad,) * NUM_JOINTS
        self.amplitude = _as_triple('amplitude_rad', amplitude_rad)
        self.omega = float(omega_rad_s)
        if not math.isfinite(self.omega):
            raise ValueError('omega_rad_s must be finite')
        self.t0 = float(t0)

    def sample(self, t):
        """Return the :data:`JointReference` at ``t``."""
        tau = t - self.t0
        s, c = math.sin(self.omega * tau), math.cos(self.omega * tau)
        w = self.omega
        return JointReference(
            tuple(o + a * s for o, a in zip(self.offset, self.amplitude)),
            tuple(a * w * c for a in self.amplitude),
            tuple(-a * w * w * s for a in self.amplitude))

    __call__ = sample


class RampReference:
    """Constant-speed ramp from ``start`` (held before ``t0``) to ``end`` (held after).

    The lifting / lowering test of Fig. 4.2 / 4.3: joint limits to joint
    limits in 7 s.  The velocity is piecewise constant (its steps are not
    represented in the acceleration, which is 0).

    Units: rad, s.
    """

    def __init__(self, start_rad, end_rad, duration_s, t0=0.0):
        """Store start (3,), end (3,), duration > 0 and start time."""
        self.start = _as_triple('start_rad', start_rad)
        self.end = _as_triple('end_rad', end_rad)
        self.duration = float(duration_s)
        if not self.duration > 0.0 or math.isinf(self.duration):
            raise ValueError('duration_s must be finite and > 0')
        self.t0 = float(t0)
        self.rate = tuple((e - s) / self.duration for s, e in zip(self.start, self.end))

    @property
    def end_time(self):
        """Time at which the ramp arrives [s]."""
        return self.t0 + self.duration

    def sample(self, t):
        """Return the :data:`JointReference` at ``t``."""
        tau = t - self.t0
        zero = (0.0, 0.0, 0.0)
        if tau <= 0.0:
            return JointReference(self.start, zero, zero)
        if tau >= self.duration:
            return JointReference(self.end, zero, zero)
        return JointReference(tuple(s + r * tau for s, r in zip(self.start, self.rate)),
                              self.rate, zero)

    __call__ = sample
