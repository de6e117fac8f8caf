"""The thesis experiments as named, backend-neutral scenarios (ROS-free).

A :class:`~crane_bringup.scenario_model.Scenario` says *what* happens, not *how* it is
run: the in-process runner (:mod:`crane_bringup.inprocess`) and the ROS runner (live node
graph in lockstep) read the same definition.  Each scenario gives

* the plant set-up: preset, true load mass, start pose (at rest), wire on the reel,
  ground height, duration;
* a **reference timeline** (:class:`~crane_bringup.scenario_model.ReferenceSegment`,
  sorted by start time), per segment either a *stream* (``reference(t) ->
  JointReference`` with position, velocity, acceleration for the three joints, sampled at
  every control period) or a *position-only target* (sent once at the segment start; the
  position controller's :class:`~crane_control.reference.ReferenceGenerator` shapes it);
* **winch actions** (:class:`~crane_bringup.scenario_model.WinchAction`): ``soft_land``
  (goal distance and profile), ``speed`` (manual wire speed) or ``brake``, each at a time;
* **phases** (named time windows, for plots) and **metric specs**
  (:class:`~crane_bringup.metric_specs.MetricSpec`: a function of
  :mod:`crane_bringup.metrics`, its arguments and the bound the issues set; the rows of
  each scenario and its known misses are in :mod:`crane_bringup.metric_specs`).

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

from crane_bringup.metric_specs import (apply_known_misses, DEG, filters_metrics,
                                        heave_metrics, ramp_metrics, sine_metrics,
                                        soft_landing_metrics, WINDOWED)
from crane_bringup.scenario_model import (CONTROL_PERIOD_S, HoldReference, PRESETS,
                                          ReferenceSegment, Scenario, WinchAction)
from crane_control.reference import RampReference, SineReference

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

LOADS_KG = {'thesis': 16.0, 'lab': 6.0}
"""Default true load per preset [kg]: the thesis' simulations use 16 kg (Sec. 4.1.4), its
lab tests 6 kg (Sec. 6.2.2); ``lab_day`` runs both."""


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
    metrics = ramp_metrics(name, preset, load_mass_kg, settle, t_end)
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
    metrics = sine_metrics(preset, load, settle, end)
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
    metrics = heave_metrics(preset, load, settle)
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
    metrics = soft_landing_metrics(preset, settle)
    if lab:
        distance = drop
        duration = settle + 36.0
    else:
        distance = 3.0
        duration = 14.0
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
    metrics = filters_metrics(standstill_s, end)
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
    return apply_known_misses(builder(preset, load_mass_kg, **kwargs))
