"""The thesis experiments as named, backend-neutral scenarios (ROS-free).

A :class:`Scenario` says *what* happens, not *how* it is run: the in-process runner
(:mod:`crane_bringup.inprocess`) and the ROS runner (live node graph in lockstep) read the
same definition.  Each scenario gives

* the plant set-up: preset, true load mass, start pose (at rest), wire on the reel,
  ground height, duration;
* a **reference timeline** (:class:`ReferenceSegment`, sorted by start time), per
  segment either a *stream* (``reference(t) -> JointReference`` with position, velocity,
  acceleration for the three joints, sampled at every control period) or a
  *position-only target* (sent once at the segment start; the position controller's
  :class:`~crane_control.reference.ReferenceGenerator` shapes it);
* **winch actions** (:class:`WinchAction`): ``soft_land`` (goal distance and profile),
  ``speed`` (manual wire speed) or ``brake``, each at a time;
* **phases** (named time windows, for plots) and **metric specs**
  (:class:`MetricSpec`: a function of :mod:`crane_bringup.metrics`, its arguments and the
  bound the issues set).

Timing contract (both runners): control period ``T = 0.01 s`` (plant 100 Hz, 1 ms
physics).  At period k the plant's sample k (stamp ``t_k = k T``) goes through sensor
driver, estimator and position controller, and winch feedback k through the winch
controller; both commands carry stamp ``t_k`` and act on ``[t_k, t_k+1)``.  The
controller uses the exact reference sample ``reference(t_k)`` (the ROS runner publishes
the sample for ``t_k+1`` right after ``/clock`` ``t_k``).  An event (target segment start
or winch action) at time ``t_e`` is in effect for the first period with
``t_k >= t_e - 1e-9`` (the ROS runner publishes it together with the reference sample of
that period, stamped ``t_e``; a shaped target is planned from that stamp).

Choices where the thesis is silent (see also ERRATA 22, 23, 36):

* Ramp end points are the Table 4.3 limits minus :data:`JOINT_MARGIN_RAD` (2 deg): the
  plant has hard end stops and stop sensors 1 deg before them (crane.yaml), so a ramp to
  the exact limits would hit them on any overshoot.
* ``lab`` scenarios start with a :data:`LAB_SETTLE_S` standstill so that the estimator's
  Kalman filters (initialised from one noisy tilt sample) converge before the motion.
  ``thesis`` scenarios start their motion at t = 0 from rest (ERRATA 23).
* Soft landing: ``lab`` lowers from the A.2 pose to a ground :data:`LAB_GROUND_HEIGHT_M`
  (about 1.2 m below the load; the goal distance is that geometric drop), ``thesis``
  lowers s in [0, 3] m (ERRATA 36) with the ground far below (no touchdown; the
  thesis' "final destination" is the path end).
* ``lab_day`` is one continuous timeline per load (one bring-up): filters, sine, heave,
  lift, lower, soft landing, joined by shaped position-only moves and holds.

Units: SI, radians, seconds.
"""

import math

from crane_control.reference import JointReference, RampReference, SineReference

DEG = math.pi / 180.0
CONTROL_PERIOD_S = 0.01
"""Control period of both runners [s] (the lab PLC's 10 ms cycle, §6.1)."""

JOINT_MARGIN_RAD = 2.0 * DEG
"""Distance of the ramp end points from the Table 4.3 limits [rad] (our choice)."""

A2_POSE = (0.0, 45.0 * DEG, -45.0 * DEG)
"""App. A.2 q0 [rad]: the sine offsets (ERRATA 22) and the default plant start pose."""

HEAVE_POSE = (0.0, 45.0 * DEG, -55.0 * DEG)
"""Eq. 6.1 offset: theta3 = -55 deg, the lower arm held at 45 deg (our choice)."""

LAB_SETTLE_S = 3.0
"""Standstill before the motion in ``lab`` scenarios [s] (estimator convergence)."""

LAB_GROUND_HEIGHT_M = -0.35
"""z of the landing surface in ``lab`` [m]: below every load position of the arm tests
(lowest: -0.14 m at the lower ramp end with 0.5 m of wire out), 1.23 m below the load at
the A.2 pose."""

THESIS_GROUND_HEIGHT_M = -3.0
"""z of the surface in ``thesis`` [m]: far below the 3 m path (no touchdown)."""

HANGING_LENGTH_M = 0.5
"""Wire below the tip at start [m] (§6.2.2)."""

PRESETS = ('lab', 'thesis')
LOADS_KG = {'thesis': 16.0, 'lab': 6.0}
"""Default true load per preset [kg]: the thesis' simulations use 16 kg (Sec. 4.1.4), its
lab tests 6 kg (Sec. 6.2.2); ``lab_day`` runs both."""

THESIS_LOAD_KG = 16.0
"""The load of the thesis' simulation figures [kg] (Sec. 4.1.4, Figs. 4.2-4.4)."""


THESIS_CURRENTS = 'the thesis gives its currents for 16 kg only'
INTEGRATOR_SPEED = (
    'how fast the integral action removes the gravity deviation depends on the load (its '
    'regressor tau_L - G grows with it): g_hat = K_i xi 13 s into the lower scenario is 9.1 '
    'of 9.81 at 16 kg, 4.6 at 6 kg, 1.1 at 0 kg; the lower arm error 5 s after that ramp '
    '0.52e-3, 2.1e-3, 2.4e-3 rad')


def _at_thesis_load(load_mass_kg, bound, source, why):
    """Return ``dict(bound=, source=)`` of a row whose bound is a 16 kg thesis figure.

    At :data:`THESIS_LOAD_KG` the row is judged against ``bound``; at another load its
    value is reported without a bound (status 'reported'), ``why`` saying why the
    16 kg figure does not carry over (:data:`THESIS_CURRENTS`, :data:`INTEGRATOR_SPEED`).
    """
    if load_mass_kg == THESIS_LOAD_KG:
        return dict(bound=bound, source=source)
    return dict(bound=(None, None), source='%s; a %g kg figure, no bound at %g kg: %s' % (
        source, THESIS_LOAD_KG, load_mass_kg, why))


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


TIME_KEYS = ('t_from', 't_to', 't_at', 't_end')
"""Metric keyword arguments that are times (shifted with their scenario part)."""


class MetricSpec:
    """One metric of a scenario: ``metrics.<function>(log, **kwargs)`` within ``bound``.

    :param name: row name in the table (unique within the scenario).
    :param function: name of a function in :mod:`crane_bringup.metrics`.
    :param kwargs: its keyword arguments (times in :data:`TIME_KEYS` are shifted with
        the part).
    :param bound: (low, high); None = unbounded on that side.
    :param unit: unit of the value as printed (the value is SI; ``deg`` / ``mm`` /
        ``mm/s`` / ``deg/s`` columns are converted by the metric function's ``unit``).
    :param known_miss: None, or why this bound is known to fail (then the table prints
        KNOWN MISS instead of FAIL and the tests assert the miss as documented).
    :param source: where the bound comes from (thesis section, ERRATA item, issue).
    """

    def __init__(self, name, function, kwargs=None, bound=(None, None), unit='',
                 known_miss=None, source=''):
        """Store the spec."""
        self.name = name
        self.function = function
        self.kwargs = dict(kwargs or {})
        low, high = bound
        self.bound = (None if low is None else float(low), None if high is None else float(high))
        self.unit = unit
        self.known_miss = known_miss
        self.source = source

    def shifted(self, offset_s, prefix):
        """Return a copy with times shifted by ``offset_s`` and the name prefixed."""
        kwargs = dict(self.kwargs)
        for key in TIME_KEYS:
            if key in kwargs and kwargs[key] is not None:
                kwargs[key] = kwargs[key] + offset_s
        return MetricSpec(prefix + self.name, self.function, kwargs, self.bound, self.unit,
                          self.known_miss, self.source)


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


# ----------------------------------------------------------------------------- helpers
_PARAMETERS = {}


def _parameters(preset):
    """Return the physical parameters of ``preset``, parsed once per process (read-only)."""
    if preset not in _PARAMETERS:
        from crane_description.parameters import load_parameters
        _PARAMETERS[preset] = load_parameters(preset)
    return _PARAMETERS[preset]


def _limits(preset):
    crane = _parameters(preset)['crane']
    lower = [v * DEG for v in crane['joint_lower_limits_deg']]
    upper = [v * DEG for v in crane['joint_upper_limits_deg']]
    return lower, upper


def ramp_end_points(preset, margin_rad=JOINT_MARGIN_RAD):
    """Return (low pose, high pose) [rad]: Table 4.3 limits -/+ margin, base at 0."""
    lower, upper = _limits(preset)
    low = (0.0, lower[1] + margin_rad, lower[2] + margin_rad)
    high = (0.0, upper[1] - margin_rad, upper[2] - margin_rad)
    return low, high


def load_height(preset, pose, hanging_length_m=HANGING_LENGTH_M):
    """Return z of the load [m] hanging ``hanging_length_m`` below the tip at ``pose``."""
    g = _parameters(preset)['crane']['geometry']
    return (g['h'] + g['L1'] * math.sin(pose[1]) + g['L2'] * math.sin(pose[1] + pose[2])
            - hanging_length_m)


def _wire0(preset):
    return float(_parameters(preset)['winch']['wire_length_m']) - HANGING_LENGTH_M


def _ground(preset):
    return LAB_GROUND_HEIGHT_M if preset == 'lab' else THESIS_GROUND_HEIGHT_M


def _scenario(name, preset, load, duration, pose, segments, **kw):
    kw.setdefault('initial_wire_on_reel', _wire0(preset))
    if preset == 'lab':
        settle = kw.pop('settle', 0.0)
        kw.setdefault('estop_until_s', settle)
    else:
        kw.pop('settle', None)
    kw.setdefault('ground_height', _ground(preset))
    return Scenario(name, preset, load, duration, pose, segments, **kw)


ARMS = (1, 2)
"""Joint indices of the arm joints (lower, upper)."""


# ----------------------------------------------------------------------------- ramps
def _ramp(name, preset, load_mass_kg, settle_s=None, after_s=None):
    low, high = ramp_end_points(preset)
    start, end = (low, high) if name == 'lift' else (high, low)
    lab = preset == 'lab'
    settle = (LAB_SETTLE_S if lab else 0.0) if settle_s is None else settle_s
    after = (12.0 if lab else 6.0) if after_s is None else after_s
    ramp_s = 7.0
    t_end = settle + ramp_s
    segments = [ReferenceSegment(0.0, 'stream', RampReference(start, end, ramp_s, settle),
                                 label='ramp %s' % name)]
    phases = {'settle': (0.0, settle), 'ramp': (settle, t_end), 'hold': (t_end, t_end + after)}
    if lab:
        metrics = [
            MetricSpec('final error by 10 s after the ramp', 'abs_error_at',
                       dict(joints=ARMS, t_at=t_end + 10.0), (None, 1.0 * DEG), 'deg',
                       source='issue 5 (lab, friction on): within 1 deg by 10 s, the '
                              'Sec. 6.2.1 bar (no load)'),
            MetricSpec('overshoot', 'overshoot', dict(joints=ARMS, t_from=settle,
                                                      direction=1 if name == 'lift' else -1),
                       (None, 2.5 * DEG), 'deg', source='issue; Sec. 6.2.1 saw 2.5 deg'),
            MetricSpec('peak |current| lower', 'peak_abs_current', dict(joint=1),
                       (None, 7.0), 'A', source='current limit 7 A (Sec. 6.2.2)'),
            MetricSpec('peak |current| upper', 'peak_abs_current', dict(joint=2),
                       (None, 7.0), 'A', source='current limit 7 A (Sec. 6.2.2)'),
            MetricSpec('max estimator error', 'estimator_max_error',
                       dict(joints=ARMS, t_from=settle), (None, 2.0 * DEG), 'deg',
                       source='crane_estimation acceptance: <= 2 deg during an 8 deg/s ramp'),
        ]
        if name == 'lift' and load_mass_kg > 0.0:
            metrics[0].known_miss = (
                'Sec. 6.2.2 / Fig. 6.5: with a load the lower actuator cannot lift: the '
                'current saturates at 7 A below the static friction (crane.yaml friction '
                'from Sec. 6.2); the model reproduces the thesis lab result')
    else:
        metrics = [
            MetricSpec('max tracking error', 'max_abs_error', dict(joints=ARMS),
                       (None, 1e-2), 'rad',
                       known_miss=None if name == 'lower' else
                       'peaks 1.1-1.2e-2 rad at t ~ 0.4 s: static sag of xi(0) = 0'
                       ' plus the lag without feed-forward (ERRATA 16, 23); '
                       'crane_control/test/test_closed_loop.py',
                       source='issue: < 1e-2 rad; thesis "scale of 1e-3"'),
            MetricSpec('max error from 5 s after the ramp', 'max_abs_error',
                       dict(joints=ARMS, t_from=t_end + 5.0), unit='rad',
                       **_at_thesis_load(load_mass_kg, (None, 1e-3), 'issue; Sec. 4.1.4: '
                                         'integrator removes the deviation in ~5 s',
                                         INTEGRATOR_SPEED)),
            MetricSpec('peak |current| lower', 'peak_abs_current', dict(joint=1),
                       **_at_thesis_load(load_mass_kg, (1.9, 2.8), 'Sec. 4.1.4 "about 2.3 '
                                         'A"; ERRATA 24/25: ramp-start kick 2.2-2.5 A with '
                                         'the 10 ms hold', THESIS_CURRENTS), unit='A'),
            MetricSpec('peak |current| upper', 'peak_abs_current', dict(joint=2),
                       **_at_thesis_load(load_mass_kg, (1.5, 1.7), 'ERRATA 24/25: 1.59 / '
                                         '1.58 A (the printed 1.2 A contradicts the model)',
                                         THESIS_CURRENTS), unit='A'),
            MetricSpec('settling time (1e-3 rad)', 'settling_time',
                       dict(joints=ARMS, band=1e-3, t_from=t_end), unit='s',
                       **_at_thesis_load(load_mass_kg, (None, 5.0), 'Sec. 4.1.4: deviation '
                                         'removed in about five seconds', INTEGRATOR_SPEED)),
        ]
    return _scenario(
        name, preset, load_mass_kg, t_end + after, start, segments, metrics=metrics,
        phases=phases, settle=settle, figure='Fig. 4.2/6.2' if name == 'lift' else 'Fig. 4.3/6.3',
        description='%s both arms between the joint limits (Table 4.3 -/+ %.0f deg) in 7 s, '
                    '%g kg, start at rest at the ramp start (ERRATA 23)'
                    % ('lift' if name == 'lift' else 'lower', JOINT_MARGIN_RAD / DEG,
                       load_mass_kg))


def lift(preset='lab', load_mass_kg=None, **kw):
    """Fig. 4.2 / 6.2: ramp both arms from the lower to the upper limits in 7 s."""
    return _ramp('lift', preset, LOADS_KG[preset] if load_mass_kg is None else load_mass_kg,
                 **kw)


def lower(preset='lab', load_mass_kg=None, **kw):
    """Fig. 4.3 / 6.3: ramp both arms from the upper to the lower limits in 7 s."""
    return _ramp('lower', preset, LOADS_KG[preset] if load_mass_kg is None else load_mass_kg,
                 **kw)


# ----------------------------------------------------------------------------- sines
STICK_SLIP = ('lab friction: the lower arm sticks (static friction 5.35x / 4.46x the axial '
              'load, crane.yaml) and moves in slips at the sine\'s 3.9 deg/s peak rate; the '
              'scalar xi cannot break both arms loose (crane_control README); Sec. 6.2 saw '
              'the same lag')


def sine(preset='lab', load_mass_kg=None, settle_s=None, periods=None):
    """Fig. 4.4: theta_d = q0 + 5 deg sin(pi t / 4) on both arms (eq. 4.17, ERRATA 22)."""
    load = LOADS_KG[preset] if load_mass_kg is None else load_mass_kg
    lab = preset == 'lab'
    settle = (LAB_SETTLE_S if lab else 0.0) if settle_s is None else settle_s
    periods = (2.0 if lab else 1.5) if periods is None else periods
    omega = math.pi / 4.0
    duration = settle + periods * 8.0
    source = SineReference(A2_POSE, (0.0, 5.0 * DEG, 5.0 * DEG), omega, t0=settle)
    segments = [ReferenceSegment(0.0, 'stream', HoldReference(A2_POSE), label='hold q0'),
                ReferenceSegment(settle, 'stream', source, label='sine')] if settle > 0 else \
        [ReferenceSegment(0.0, 'stream', source, label='sine')]
    end = duration
    if lab:
        last = max(settle, end - 10.0)
        metrics = [
            MetricSpec('RMS error, last 10 s', 'rms_error', dict(joints=ARMS, t_from=last),
                       (None, 0.5 * DEG), 'deg', known_miss=STICK_SLIP,
                       source='issue 5: lab, estimator + noise, friction off'),
            MetricSpec('max error, last 10 s', 'max_abs_error', dict(joints=ARMS, t_from=last),
                       (None, 1.5 * DEG), 'deg', known_miss=STICK_SLIP,
                       source='issue 5: lab, estimator + noise, friction off'),
            MetricSpec('peak |current| lower', 'peak_abs_current', dict(joint=1, t_from=settle),
                       (None, 7.0), 'A', source='current limit (Sec. 6.2.2)'),
            MetricSpec('RMS estimator error', 'estimator_rms_error',
                       dict(joints=ARMS, t_from=settle), (None, 0.5 * DEG), 'deg',
                       source='estimator acceptance (crane_estimation README)'),
        ]
    else:
        metrics = [
            MetricSpec('max error after 3 s', 'max_abs_error', dict(joints=ARMS, t_from=3.0),
                       unit='rad',
                       **_at_thesis_load(load, (None, 4e-3), 'Sec. 4.1.4 "converge in about '
                                         'two seconds", "scale of 1e-3"; ERRATA 16 lag 2.5e-3',
                                         INTEGRATOR_SPEED)),
            MetricSpec('mean |current| lower', 'mean_abs_current',
                       dict(joint=1, t_from=4.0, t_to=12.0),
                       **_at_thesis_load(load, (1.89, 2.31), 'Sec. 4.1.4: about 2.1 A +-10 %',
                                         THESIS_CURRENTS), unit='A'),
            MetricSpec('mean |current| upper', 'mean_abs_current',
                       dict(joint=2, t_from=4.0, t_to=12.0),
                       **_at_thesis_load(load, (1.53, 1.87), 'Sec. 4.1.4: about 1.7 A +-10 %',
                                         THESIS_CURRENTS), unit='A'),
            MetricSpec('tip x min', 'tip_extreme', dict(axis=0, which='min', t_from=4.0),
                       (1.72, 1.76), 'm', source='Sec. 4.1.4: x 1.74-1.9 m (ERRATA 22)'),
            MetricSpec('tip x max', 'tip_extreme', dict(axis=0, which='max', t_from=4.0),
                       (1.88, 1.92), 'm', source='Sec. 4.1.4: x 1.74-1.9 m (ERRATA 22)'),
            MetricSpec('tip z min', 'tip_extreme', dict(axis=2, which='min', t_from=4.0),
                       (1.08, 1.15), 'm', source='Sec. 4.1.4: z 1.1-1.6 m (ERRATA 22)'),
            MetricSpec('tip z max', 'tip_extreme', dict(axis=2, which='max', t_from=4.0),
                       (1.58, 1.64), 'm', source='Sec. 4.1.4: z 1.1-1.6 m (ERRATA 22)'),
        ]
    return _scenario('sine', preset, load, duration, A2_POSE, segments, metrics=metrics,
                     settle=settle,
                     phases={'settle': (0.0, settle), 'sine': (settle, end)}, figure='Fig. 4.4',
                     description='both arms q0 + 5 deg sin(pi t/4) (eq. 4.17, ERRATA 22), '
                                 '%g kg' % load)


def heave(preset='lab', load_mass_kg=None, settle_s=None, duration_s=None):
    """Eq. 6.1 / Fig. 6.4, 6.7: theta3_d = -55 deg + 5 deg sin(pi t), lower arm held."""
    load = LOADS_KG[preset] if load_mass_kg is None else load_mass_kg
    lab = preset == 'lab'
    settle = (LAB_SETTLE_S if lab else 0.0) if settle_s is None else settle_s
    length = (12.0 if lab else 8.0) if duration_s is None else duration_s
    duration = settle + length
    source = SineReference(HEAVE_POSE, (0.0, 0.0, 5.0 * DEG), math.pi, t0=settle)
    segments = [ReferenceSegment(0.0, 'stream', HoldReference(HEAVE_POSE), label='hold'),
                ReferenceSegment(settle, 'stream', source, label='heave')] if settle > 0 \
        else [ReferenceSegment(0.0, 'stream', source, label='heave')]
    late = settle + 2.0
    if lab:
        metrics = [
            MetricSpec('max upper error after 2 s', 'max_abs_error',
                       dict(joints=(2,), t_from=late), (None, 4.0 * DEG), 'deg',
                       source='Sec. 6.2.2: lab error peaking at 4 deg with 6 kg'),
            MetricSpec('RMS upper error after 2 s', 'rms_error',
                       dict(joints=(2,), t_from=late), (None, 1.5 * DEG), 'deg',
                       source='our bound (thesis: "slightly out of phase")'),
            MetricSpec('lower arm excursion', 'max_abs_error',
                       dict(joints=(1,), t_from=settle), (None, 0.5 * DEG), 'deg',
                       source='Sec. 6.2.1: the lower arm was kept fixed'),
        ]
    else:
        metrics = [
            MetricSpec('max upper error after 2 s', 'max_abs_error',
                       dict(joints=(2,), t_from=late), (None, 1.5e-2), 'rad',
                       source='ERRATA 16 lag 0.04 x_d\' = 1.1e-2 rad at 5 deg x pi 1/s'),
            MetricSpec('lower arm excursion', 'max_abs_error',
                       dict(joints=(1,), t_from=late), unit='rad',
                       **_at_thesis_load(load, (None, 2e-3), 'lower arm held (eq. 6.1)',
                                         INTEGRATOR_SPEED)),
        ]
    return _scenario('heave', preset, load, duration, HEAVE_POSE, segments, metrics=metrics,
                     settle=settle,
                     phases={'settle': (0.0, settle), 'heave': (settle, duration)},
                     figure='Fig. 6.4/6.7',
                     description='upper arm -55 deg + 5 deg sin(pi t) (eq. 6.1), lower arm '
                                 'held at 45 deg, %g kg' % load)


# ----------------------------------------------------------------------------- winch
REEL_IN_SPEED_M_S = 0.1
"""Manual reel-in speed after a lab_day landing [m/s] (below the 0.15 m/s manual limit)."""


def soft_landing(preset='lab', load_mass_kg=None, settle_s=None, reel_in=False):
    """Fig. 4.7: the winch lowers the load along the path at the arctan speed profile.

    :param reel_in: afterwards reel the wire back in by the landed distance at
        :data:`REEL_IN_SPEED_M_S` in manual mode, then brake (``lab_day``: the load hangs
        0.5 m below the tip again for the next parts).
    """
    load = LOADS_KG[preset] if load_mass_kg is None else load_mass_kg
    lab = preset == 'lab'
    settle = (2.0 if lab else 0.5) if settle_s is None else settle_s
    ground = _ground(preset)
    drop = load_height(preset, A2_POSE) - ground
    if lab:
        distance = drop
        duration = settle + 36.0
        metrics = [
            MetricSpec('touchdown speed', 'touchdown_speed', dict(t_from=settle), (0.0, 0.02),
                       'm/s',
                       source='issue: <= 0.02 m/s (ERRATA 39/44 lab: 10 mm/s end speed)'),
            MetricSpec('hardest touchdown', 'max_touchdown_speed', dict(t_from=settle),
                       (0.0, 0.02), 'm/s',
                       source='our bound: every contact of the landing as soft as the first'),
            MetricSpec('max |path error|', 'max_abs_path_error', dict(t_from=settle),
                       (None, 5e-3), 'm', source='issue: <= 5 mm'),
            MetricSpec('max |speed error|', 'max_abs_speed_error', dict(t_from=settle),
                       (None, 0.02), 'm/s', source='our bound (profile start from rest)'),
            MetricSpec('max |V|', 'max_abs_voltage', dict(t_from=settle), (None, 24.0), 'V',
                       source='issue: |V| <= 24 V (Sec. 4.2.5 limit)'),
        ]
    else:
        distance = 3.0
        duration = 14.0
        metrics = [
            MetricSpec('max |path error| after 1 s', 'max_abs_path_error',
                       dict(t_from=1.0), (None, 3e-3), 'm',
                       known_miss='at the 100 Hz control period the appendix law (a3 = '
                       '-5000 1/s) chatters between +-24 V (about 75 % saturated), '
                       'path error ~10 mm; at 1 ms it is 1.35 mm (run with '
                       'control_period_s=0.001)',
                       source='ERRATA preamble: "path error of a few mm"; ERRATA 41: '
                       '1.16 mm after 0.5 s'),
            MetricSpec('max |speed error| after 1 s', 'max_abs_speed_error',
                       dict(t_from=1.0), (None, 0.025), 'm/s',
                       known_miss='same chattering at 100 Hz (0.03 m/s; 0.021 at 1 ms)',
                       source='ERRATA 41: 0.0188 m/s after 0.5 s'),
            MetricSpec('max |V|', 'max_abs_voltage', {}, (None, 24.0), 'V',
                       source='Sec. 4.2.5: limit +-24 V'),
            MetricSpec('final speed error', 'final_speed_error', {}, (0.006, 0.010), 'm/s',
                       known_miss='the same 100 Hz chattering (0.017 m/s; 7.9 mm/s at 1 ms)',
                       source='ERRATA 39/44: v(s2) = 7.95 mm/s fed after the path ends'),
        ]
    actions = [WinchAction(settle, 'soft_land', distance_m=distance)]
    phases = {'settle': (0.0, settle), 'landing': (settle, duration)}
    if reel_in:
        reel_s = math.ceil(distance / REEL_IN_SPEED_M_S / CONTROL_PERIOD_S) * CONTROL_PERIOD_S
        actions += [WinchAction(duration, 'speed', speed_m_s=-REEL_IN_SPEED_M_S),
                    WinchAction(duration + reel_s, 'brake')]
        phases['reel in'] = (duration, duration + reel_s + 2.0)
        for metric in metrics:
            if metric.function in WINDOWED:
                metric.kwargs.setdefault('t_to', duration)
        duration += reel_s + 2.0
    segments = [ReferenceSegment(0.0, 'stream', HoldReference(A2_POSE), label='hold q0')]
    return _scenario('soft_landing', preset, load, duration, A2_POSE, segments,
                     settle=settle if lab else 0.0,
                     winch_actions=actions, metrics=metrics, phases=phases,
                     figure='Fig. 4.7',
                     description='soft landing of %g kg over %.2f m (u_max %s m/s, ERRATA 36), '
                                 'arms held at q0' % (load, distance,
                                                      '0.1' if lab else '0.5'))


# ----------------------------------------------------------------------------- filters
def filters(preset='lab', load_mass_kg=None, standstill_s=15.0, motion_s=16.0):
    """Fig. 6.1: standstill, then a small motion; raw tilt/gyro vs the filtered estimate."""
    load = 0.0 if load_mass_kg is None else load_mass_kg
    source = SineReference(A2_POSE, (0.0, 2.0 * DEG, 2.0 * DEG), math.pi / 4.0,
                           t0=standstill_s)
    segments = [ReferenceSegment(0.0, 'stream', HoldReference(A2_POSE), label='standstill'),
                ReferenceSegment(standstill_s, 'stream', source, label='small sine')]
    end = standstill_s + motion_s
    metrics = [
        MetricSpec('standstill RMS angle error', 'estimator_rms_error',
                   dict(joints=ARMS, t_from=5.0, t_to=standstill_s), (None, 0.5 * DEG), 'deg',
                   source='issue: standstill RMS <= 0.5 deg'),
        MetricSpec('motion RMS angle error', 'estimator_rms_error',
                   dict(joints=ARMS, t_from=standstill_s, t_to=end), (None, 0.5 * DEG), 'deg',
                   source='our bound (small motion, 2 deg)'),
        MetricSpec('motion max angle error', 'estimator_max_error',
                   dict(joints=ARMS, t_from=standstill_s, t_to=end), (None, 2.0 * DEG), 'deg',
                   source='crane_estimation acceptance: <= 2 deg during a ramp'),
        MetricSpec('bias error at end of standstill', 'bias_error_at',
                   dict(t_at=standstill_s), (None, 0.05 * DEG), 'deg/s',
                   source='crane_estimation acceptance: 0.05 deg/s'),
        MetricSpec('raw tilt / filtered RMS ratio', 'noise_reduction',
                   dict(t_from=5.0, t_to=standstill_s), (3.0, None), '',
                   source='Fig. 6.1: "removed a significant part of the noise"'),
        MetricSpec('filtered rate noise (standstill)', 'estimator_rate_rms_error',
                   dict(joints=ARMS, t_from=5.0, t_to=standstill_s), (None, 0.5 * DEG), 'deg/s',
                   source='Fig. 6.1c/d: bias removed, zero mean; our bound'),
    ]
    return _scenario('filters', preset, load, end, A2_POSE, segments, metrics=metrics,
                     settle=min(LAB_SETTLE_S, standstill_s),
                     phases={'standstill': (0.0, standstill_s), 'motion': (standstill_s, end)},
                     figure='Fig. 6.1',
                     description='standstill %g s at q0, then q0 + 2 deg sin(pi t/4) on both '
                                 'arms; estimator vs truth (%g kg)' % (standstill_s, load))


# ----------------------------------------------------------------------------- lab day
TRANSITION_HOLD_S = 3.0
"""Hold after each shaped transition move of lab_day [s]."""


def _shaped_move_time(start, end, v_max=8.0 * DEG, a_max=0.5):
    """Upper bound of the trapezoid time of the controller's shaped move [s]."""
    dist = max(abs(e - s) for s, e in zip(start, end))
    return dist / v_max + v_max / a_max


def lab_day(preset='lab', load_mass_kg=None):
    """All scenarios in one continuous timeline (one bring-up per load).

    filters -> soft landing (+ reel in, lab) -> sine -> heave -> lower -> lift; each part
    is preceded by a shaped position-only move to its start pose and a hold of
    :data:`TRANSITION_HOLD_S`.  The order puts the parts that need the A.2 pose first and
    ``lift`` last: with a load the lab's lower actuator cannot lift (Sec. 6.2.2), so the
    move to the ``lower`` start pose and ``lift`` miss (documented per load), and nothing
    after them depends on them.  Metrics are the parts' metrics, prefixed with the part
    name.
    """
    load = LOADS_KG[preset] if load_mass_kg is None else load_mass_kg
    parts = [filters(preset, load, standstill_s=15.0, motion_s=8.0),
             soft_landing(preset, load, settle_s=1.0, reel_in=preset == 'lab'),
             sine(preset, load, settle_s=0.0, periods=2.0),
             heave(preset, load, settle_s=0.0, duration_s=10.0),
             lower(preset, load, settle_s=0.0, after_s=12.0),
             lift(preset, load, settle_s=0.0, after_s=12.0)]
    names = [part.name.replace('_', ' ') for part in parts]
    segments, actions, metrics, phases = [], [], [], {}
    t = 0.0
    pose = parts[0].initial_positions
    for number, part in enumerate(parts):
        if number > 0 and max(abs(a - b) for a, b in zip(pose, part.initial_positions)) > 1e-9:
            move = _shaped_move_time(pose, part.initial_positions)
            segments.append(ReferenceSegment(t, 'target', position=part.initial_positions,
                                             label='move to %s' % part.name))
            phases['move to %s' % part.name] = (t, t + move + TRANSITION_HOLD_S)
            t += math.ceil((move + TRANSITION_HOLD_S) / CONTROL_PERIOD_S) * CONTROL_PERIOD_S
        offset = t
        for segment in part.segments:
            segments.append(segment.shifted(offset))
        actions += [a.shifted(offset) for a in part.winch_actions]
        metrics += [m.shifted(offset, part.name + ': ') for m in part.metrics]
        phases[part.name] = (offset, offset + part.duration_s)
        t = offset + part.duration_s
        last = part.segments[-1]
        pose = tuple(last.source.sample(part.duration_s).position) if last.kind == 'stream' \
            else last.position
    # metrics without a time window would cover the whole day: restrict them to their part
    for m in metrics:
        part = m.name.split(': ')[0]
        start, end = phases[part]
        if m.function in WINDOWED and m.kwargs.get('t_from') is None:
            m.kwargs['t_from'] = start
        if m.function in WINDOWED and m.kwargs.get('t_to') is None:
            m.kwargs['t_to'] = end
    return _scenario('lab_day', preset, load, t, parts[0].initial_positions, segments,
                     settle=parts[0].estop_until_s,
                     winch_actions=actions, metrics=metrics, phases=phases,
                     figure='Ch. 6',
                     description='%s and %s in one continuous run with %g kg, in this order'
                                 % (', '.join(names[:-1]), names[-1], load))


WINDOWED = ('max_abs_error', 'rms_error', 'peak_abs_current', 'mean_abs_current',
            'tip_extreme', 'estimator_rms_error', 'estimator_max_error', 'overshoot',
            'max_abs_path_error', 'max_abs_speed_error', 'max_abs_voltage', 'settling_time',
            'estimator_rate_rms_error', 'noise_reduction', 'touchdown_speed',
            'max_touchdown_speed')
"""Metric functions that take a (t_from, t_to) window."""


# ----------------------------------------------------------------------------- known misses
_AFTER_FAILED_LIFT = ('lab_day: starts from where a previous move that needs a lift with this '
                      'load ended (Sec. 6.2.2: the lower actuator cannot lift a load)')
_HEAVE_AFTER_STALLED_LIFT = (
    "lab_day: 'move to heave' must lift the lower arm to 45 deg; with the load it stalls "
    'short of it at the 7 A current limit (Sec. 6.2.2: the lower actuator cannot lift a load) '
    'and stays there through the heave, so its error to the 45 deg reference is the stall, '
    'not motion')

_HEAVE_STICK_SLIP = ('eq. 6.1 with friction: the self-locking upper actuator must reverse its '
                     'current every half period and moves in stick-slip, lagging the sine '
                     '(thesis Fig. 6.4/6.7 lab runs lag and are out of phase too); max stays '
                     'within the 4 deg the thesis lab saw')

_THESIS_DAY_LOWER = (
    'lab_day: the ramp does not start with xi(0) = 0 (ERRATA 23) but with the gravity '
    'estimate g_hat = K_i xi converged at the upper limits; it falls during the ramp and '
    'climbs back at the law\'s slow gravity-estimate mode (ERRATA 18: one estimate for '
    'both arms)')
_THESIS_DAY_LIFT = (
    'lab_day: the ramp starts with g_hat = K_i xi where the lower ramp left it, not '
    'xi(0) = 0 as in ERRATA 23, short of what the lift needs; plus the lag without '
    'feed-forward (ERRATA 16)')

_BREAK_LOOSE = (
    'the self-locking upper actuator breaks loose at the ramp start with a jerk faster than '
    'the 8 deg/s the estimator bound is for, and the estimate lags it')
_HEAVY_UPPER_STUCK = (
    'with 16 kg the upper actuator\'s static friction (proportional to its axial load) '
    'holds the arm above the heave mean after its first move up; the law\'s current cannot '
    'break it loose downwards')
_HEAVY_LOWER_STUCK = (
    'with 16 kg both self-locking actuators stick short of their references, and the '
    'scalar xi cannot remove both offsets (it drives both arms the same way, crane_control '
    'README); the lower arm\'s offset is at the 1 deg bar, so it may pass')

_HEAVE_AFTER_STUCK_SINE = (
    'lab_day without a load: the sine\'s stick-slip (STICK_SLIP) leaves the lower arm stuck '
    'short of 45 deg; it enters the heave low and creeps back in slips while the scalar xi '
    'winds up on both arms\' errors')

KNOWN_MISSES = {
    ('lab', 'lift', 0.0, 'max estimator error'): _BREAK_LOOSE,
    ('lab', 'lab_day', 0.0, 'heave: lower arm excursion'): _HEAVE_AFTER_STUCK_SINE,
    ('lab', 'heave', 16.0, 'max upper error after 2 s'): _HEAVY_UPPER_STUCK,
    ('lab', 'heave', 16.0, 'RMS upper error after 2 s'): _HEAVY_UPPER_STUCK,
    ('lab', 'lower', 16.0, 'final error by 10 s after the ramp'): _HEAVY_LOWER_STUCK,
    ('thesis', 'lab_day', 16.0, 'lower: max error from 5 s after the ramp'): _THESIS_DAY_LOWER,
    ('thesis', 'lab_day', 16.0, 'lower: settling time (1e-3 rad)'): _THESIS_DAY_LOWER,
    ('thesis', 'lab_day', 16.0, 'lift: max tracking error'): _THESIS_DAY_LIFT,
    ('thesis', 'lab_day', 6.0, 'lift: max tracking error'): _THESIS_DAY_LIFT,
    ('lab', 'heave', 6.0, 'RMS upper error after 2 s'): _HEAVE_STICK_SLIP,
    ('lab', 'lab_day', 16.0, 'heave: max upper error after 2 s'): _AFTER_FAILED_LIFT,
    ('lab', 'lab_day', 16.0, 'heave: RMS upper error after 2 s'): _AFTER_FAILED_LIFT,
    ('lab', 'lab_day', 16.0, 'lower: final error by 10 s after the ramp'): _AFTER_FAILED_LIFT,
    ('lab', 'lab_day', 16.0, 'heave: lower arm excursion'): _HEAVE_AFTER_STALLED_LIFT,
    ('lab', 'lab_day', 6.0, 'heave: RMS upper error after 2 s'): _HEAVE_STICK_SLIP,
    ('lab', 'lab_day', 6.0, 'heave: lower arm excursion'): _HEAVE_AFTER_STALLED_LIFT,
    ('lab', 'lab_day', 6.0, 'lower: final error by 10 s after the ramp'): _AFTER_FAILED_LIFT,
}
"""(preset, scenario, load kg, metric) -> cause: misses documented instead of loosening the
bound.  The measured values (seed 0, in-process) are test data:
crane_bringup/test/data/known_misses.yaml, checked by test_inprocess.py."""


def _apply_known_misses(scenario):
    # an entry measured for this very scenario and load replaces the reason a lab_day
    # part brought along (measured on the part run alone)
    for metric in scenario.metrics:
        reason = KNOWN_MISSES.get((scenario.preset, scenario.name, scenario.load_mass_kg,
                                   metric.name))
        if reason is not None:
            metric.known_miss = reason
    return scenario


# ----------------------------------------------------------------------------- registry
SCENARIOS = {
    'lift': lift,
    'lower': lower,
    'sine': sine,
    'heave': heave,
    'soft_landing': soft_landing,
    'filters': filters,
    'lab_day': lab_day,
}
"""CLI name -> builder ``f(preset='lab', load_mass_kg=None, ...) -> Scenario``."""


def build(name, preset='lab', load_mass_kg=None, **kwargs):
    """Return the scenario ``name`` for ``preset`` (ValueError for an unknown name)."""
    try:
        builder = SCENARIOS[name]
    except KeyError:
        raise ValueError('unknown scenario %r (known: %s)'
                         % (name, ', '.join(SCENARIOS))) from None
    if preset not in PRESETS:
        raise ValueError('preset must be one of %s, got %r' % (PRESETS, preset))
    return _apply_known_misses(builder(preset, load_mass_kg, **kwargs))
