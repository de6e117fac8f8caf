"""The scenario data model: reference pieces, timeline segments, winch actions, Scenario.

The timing contract these types serve is the one of :mod:`crane_bringup.scenarios`
(its module docstring); the scenario builders live there.

Units: SI, radians, seconds.
"""

import math

from crane_control.reference import JointReference

CONTROL_PERIOD_S = 0.01
"""Control period of both runners [s] (the lab PLC's 10 ms cycle, §6.1)."""

PRESETS = ('lab', 'thesis')


# ----------------------------------------------------------------------------- pieces
class HoldReference:
    """Constant reference (position held, zero velocity and acceleration)."""

    def __init__(self, position_rad):
        """Store the held position (3,) [rad]."""
        self.position = tuple(float(v) for v in position_rad)
        if len(self.position) != 3:
            raise ValueError('position_rad must have 3 entries, got %d' % len(self.position))

    def sample(self, t):
        """Return the held JointReference at any time ``t``."""
        return JointReference(self.position, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    __call__ = sample


class ShiftedReference:
    """A reference source evaluated at ``t - offset_s`` (for time-shifted scenario parts)."""

    def __init__(self, source, offset_s):
        """Wrap ``source`` (``sample(t)``) shifted by ``offset_s`` [s]."""
        self.source = source
        self.offset_s = float(offset_s)

    def sample(self, t):
        """Return the source's sample at ``t - offset_s``."""
        return self.source.sample(t - self.offset_s)

    __call__ = sample


class ReferenceSegment:
    """One piece of the reference timeline, active from ``start_s`` to the next segment.

    :param start_s: start time [s].
    :param kind: ``'stream'`` (``source.sample(t)`` every period) or ``'target'``
        (``position`` sent once at ``start_s``, shaped by the controller).
    :param source: reference source (``sample(t) -> JointReference``) for streams.
    :param position: target position (3,) [rad] for targets.
    :param label: what the segment is (plots, logs).
    """

    KINDS = ('stream', 'target')

    def __init__(self, start_s, kind, source=None, position=None, label=''):
        """Validate and store."""
        if kind not in self.KINDS:
            raise ValueError('segment kind must be one of %s, got %r' % (self.KINDS, kind))
        self.start_s = float(start_s)
        if not math.isfinite(self.start_s) or self.start_s < 0.0:
            raise ValueError('segment start_s must be finite and >= 0, got %r' % start_s)
        if kind == 'stream' and source is None:
            raise ValueError('a stream segment needs a source')
        if kind == 'target':
            if position is None or len(position) != 3:
                raise ValueError('a target segment needs a position of 3 joints')
            position = tuple(float(v) for v in position)
        self.kind = kind
        self.source = source
        self.position = position
        self.label = label

    def shifted(self, offset_s):
        """Return a copy starting ``offset_s`` later (stream source shifted too)."""
        source = None if self.source is None else ShiftedReference(self.source, offset_s)
        return ReferenceSegment(self.start_s + offset_s, self.kind, source, self.position,
                                self.label)

    def __repr__(self):
        """Return a short description."""
        return 'ReferenceSegment(%.2f, %r, %r)' % (self.start_s, self.kind, self.label)


class WinchAction:
    """A winch action at ``time_s``.

    ``kind``: ``'soft_land'`` (``distance_m`` to pay out; ``u_max_m_s`` 0 = the
    controller's preset value; the SoftLand action goal), ``'speed'`` (manual wire speed
    ``speed_m_s``, positive pays out; winch/speed_reference, re-sent every control period
    until the next winch action) or ``'brake'`` (speed reference 0: the winch stops, then
    brakes).
    """

    KINDS = ('soft_land', 'speed', 'brake')

    def __init__(self, time_s, kind, distance_m=0.0, u_max_m_s=0.0, speed_m_s=0.0):
        """Validate and store."""
        if kind not in self.KINDS:
            raise ValueError('winch action must be one of %s, got %r' % (self.KINDS, kind))
        self.time_s = float(time_s)
        if not math.isfinite(self.time_s) or self.time_s < 0.0:
            raise ValueError('winch action time must be finite and >= 0, got %r' % time_s)
        if kind == 'soft_land' and not distance_m > 0.0:
            raise ValueError('soft_land needs distance_m > 0, got %r' % distance_m)
        self.kind = kind
        self.distance_m = float(distance_m)
        self.u_max_m_s = float(u_max_m_s)
        self.speed_m_s = float(speed_m_s)

    def shifted(self, offset_s):
        """Return a copy ``offset_s`` later."""
        return WinchAction(self.time_s + offset_s, self.kind, self.distance_m, self.u_max_m_s,
                           self.speed_m_s)

    def __repr__(self):
        """Return a short description."""
        return 'WinchAction(%.2f, %r)' % (self.time_s, self.kind)


class Scenario:
    """A named experiment (module docstring): set-up, timeline, winch actions, metrics.

    Query helpers used by both runners: :meth:`segment_at`, :meth:`stream_sample`,
    :meth:`events`.
    """

    def __init__(self, name, preset, load_mass_kg, duration_s, initial_positions,
                 segments, winch_actions=(), metrics=(), phases=None,
                 initial_wire_on_reel=None, ground_height=0.0, feedback=None,
                 description='', figure='', controller_load_mass_kg=None, estop_until_s=0.0):
        """Validate and store (segments sorted by start; the first must start at 0)."""
        if preset not in PRESETS:
            raise ValueError('preset must be one of %s, got %r' % (PRESETS, preset))
        self.name = name
        self.preset = preset
        self.load_mass_kg = float(load_mass_kg)
        if not self.load_mass_kg >= 0.0:
            raise ValueError('load_mass_kg must be >= 0, got %r' % load_mass_kg)
        self.controller_load_mass_kg = (self.load_mass_kg if controller_load_mass_kg is None
                                        else float(controller_load_mass_kg))
        self.duration_s = float(duration_s)
        if not self.duration_s > 0.0:
            raise ValueError('duration_s must be > 0, got %r' % duration_s)
        self.initial_positions = tuple(float(v) for v in initial_positions)
        self.segments = sorted(segments, key=lambda s: s.start_s)
        if not self.segments or self.segments[0].start_s != 0.0:
            raise ValueError('the first reference segment must start at t = 0')
        self.winch_actions = sorted(winch_actions, key=lambda a: a.time_s)
        self.metrics = list(metrics)
        names = [m.name for m in self.metrics]
        if len(set(names)) != len(names):
            raise ValueError('duplicate metric names in scenario %r' % name)
        self.phases = dict(phases or {})
        self.initial_wire_on_reel = initial_wire_on_reel
        self.ground_height = float(ground_height)
        self.feedback = feedback or ('estimator' if preset == 'lab' else 'true_state')
        self.description = description
        self.figure = figure
        self.estop_until_s = float(estop_until_s)
        if not 0.0 <= self.estop_until_s < self.duration_s:
            raise ValueError('estop_until_s must be in [0, duration), got %r' % estop_until_s)
        for action in self.winch_actions:
            if action.time_s < max(CONTROL_PERIOD_S, self.estop_until_s) - 1e-9:
                raise ValueError('winch action at %.3f s: winch actions need a feedback sample '
                                 'and no estop (t >= %.3f s)'
                                 % (action.time_s, max(CONTROL_PERIOD_S, self.estop_until_s)))
        self._starts = [s.start_s for s in self.segments]

    @property
    def steps(self):
        """Return the number of control periods (samples t_k = k T, k < steps)."""
        return int(round(self.duration_s / CONTROL_PERIOD_S))

    def segment_at(self, t):
        """Return the index of the segment active at time ``t`` [s]."""
        index = 0
        for i, start in enumerate(self._starts):
            if start <= t + 1e-9:
                index = i
            else:
                break
        return index

    def stream_sample(self, t):
        """Return the stream JointReference at ``t``, or None inside a target segment."""
        segment = self.segments[self.segment_at(t)]
        if segment.kind != 'stream':
            return None
        return segment.source.sample(t)

    def events(self):
        """Return the time-ordered events as (t, kind, payload) tuples.

        kinds: ``'estop_release'`` (payload None; the scenario starts with estop engaged
        when ``estop_until_s`` > 0), ``'target'`` (a target ReferenceSegment) and
        ``'winch'`` (a WinchAction).
        """
        out = [(s.start_s, 1, 'target', s) for s in self.segments if s.kind == 'target']
        out += [(a.time_s, 2, 'winch', a) for a in self.winch_actions]
        if self.estop_until_s > 0.0:
            out.append((self.estop_until_s, 0, 'estop_release', None))
        out.sort(key=lambda e: (e[0], e[1]))
        return [(t, kind, payload) for t, _, kind, payload in out]

    def __repr__(self):
        """Return a short description."""
        return 'Scenario(%r, preset=%r, load=%g kg, %g s)' % (
            self.name, self.preset, self.load_mass_kg, self.duration_s)
