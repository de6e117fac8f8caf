"""Position control cycle of the crane lab: law + references + safety states (ROS-free).

:class:`PositionControlCore` is everything the ``position_controller`` node does
except message conversion, so the in-process lab and the node give the same
numbers.  One :meth:`PositionControlCore.update` per measured sample (event
driven, the node calls it on each ``joint_states`` message):

1. Safety state machine (our choices, the thesis is silent):

   * before the first valid sample: holding, reason ``'no joint_states yet'``;
   * ``estop`` active: holding, zero current (the self-locking actuators hold
     the arms, Sec. 6.2), reason ``'estop'``;
   * no valid sample for ``state_timeout_s`` (node clock,
     :meth:`PositionControlCore.watchdog`): holding, zero current, reason
     ``'joint_states stale'``;
   * stall guard (``stall_timeout_s`` > 0; the ``lab`` default 5 s, off in ``thesis``):
     an arm joint at the current limit, both arms still (neither moved more than
     ``stall_travel_rad`` from where it stood) and an arm more than ``stall_error_rad``
     off its reference, all for ``stall_timeout_s`` without a break: the load is beyond what the
     actuators can move (Sec. 6.2.2: "the actuator motor drew full current, but was
     not able to move the arm").  The core then holds at zero current (the
     self-locking actuators hold the arms; a motor at full current and zero speed only
     heats), reason ``'stalled ...'``, resets g_hat to g (the integral wound up against
     friction) and drops what was left of a shaped move.  It controls again, faded in
     over ``resume_ramp_s``, once the reference moves more than ``stall_error_rad`` away
     from where it stood (a new target or stream).  Only for self-locking actuators:
     without friction the arms would fall at zero current (hence off in ``thesis``).
     Without it, in the 16 kg lab_day the upper arm stood 2 deg under its reference at
     6.8 A for 25 s with g_hat wound up to 2.8 g; when the soft landing put the load down
     the friction dropped with the load, the arm jumped up, lifted the load off and came
     down on it again at 0.37 m/s.
   * park rule (``park_timeout_s`` > 0; the ``lab`` default 5 s, off in ``thesis``): the
     reference at rest (zero velocity and acceleration on both arms), both arms still
     (``stall_travel_rad``) and both within ``park_band_rad`` of the reference, all for
     ``park_timeout_s`` without a break: the arms are in position, and the self-locking
     actuators hold them at zero current.  The core holds as for a stall, reason
     ``'parked ...'``, with g_hat reset to g, until the reference moves more than
     ``park_band_rad`` or an arm more than ``stall_travel_rad`` (then faded in over
     ``resume_ramp_s``).  Without it, an arm that stiction holds does not follow the
     estimate's noise, and the integral term winds up on that noise (lab soft landing,
     16 kg: g_hat 9.8 -> 33 m/s^2 in 9 s, 7 A / 5.3 A into standing arms); when the load
     touched down, the friction dropped with it, the upper arm broke loose, lifted the
     load off and dropped it at 0.26 m/s.  Parked, it touches down once at 0.010 m/s.

   Leaving a hold (and the very first sample) re-holds the reference at the
   measured position (:meth:`ReferenceGenerator.hold`), so the position error is
   zero and the command returns to the holding (gravity compensation) level
   without a step of the reference; the integral state xi is kept.

2. Reference (Sec. 4.1, Table 4.3): :class:`crane_control.reference.ReferenceGenerator`
   shapes position-only targets (speed / acceleration limited), follows
   position + velocity + acceleration streams, clamps to the joint limits minus a
   margin and never moves further into an active stop sensor.

3. Law: :class:`crane_control.backstepping.BacksteppingController` (eqs. 4.3-4.16
   as App. A.1, ERRATA 14-20; feed-forward per preset, ERRATA 16), currents
   limited to +-7 A.  The step ``dt`` is the time since the previous sample
   (the nominal ``control_period_s`` for the first one and after a hold),
   at most ``max_step_s``.

The base joint (theta1) is controlled only when its state is measured: the lab's
base gyro is defective (Sec. 5.1.3), so the estimator may publish only the two
arm joints; then the base current is 0 A and the base reference is held.

Units: SI, rad; times in s (sample stamps and node clock, the caller's).
"""

import math

from crane_control.backstepping import BacksteppingController
from crane_control.reference import JointReference, ReferenceGenerator

JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
NUM_JOINTS = 3

HOLD_NO_DATA = 'no joint_states yet'
HOLD_ESTOP = 'estop'
HOLD_STALE = 'joint_states stale'
HOLD_STALLED = 'stalled'
HOLD_PARKED = 'parked'

#: A taut wire must stay taut this long before the law assumes the load hangs again [s]
#: (:meth:`PositionControlCore.set_load_resting`; our choice: 50 control periods).
LOAD_HANG_CONFIRM_S = 0.5

#: The law's load mass moves between 0 and the assumed mass over this time [s] when the
#: load lands or hangs again (our choice).
LOAD_TRANSITION_S = 1.0

#: Default reference margin from each joint limit [rad]: the stop-sensor distance of
#: crane.yaml (end_stops.sensor_distance_deg = 2, 1, 1 deg) plus 1 deg, so a shaped
#: reference never asks for a pose inside a stop sensor's band (our choice).
DEFAULT_LIMIT_MARGIN_RAD = (math.radians(3.0), math.radians(2.0), math.radians(2.0))
#: Default speed limit of shaped moves [rad/s]: the Fig. 4.2 ramp (8 deg/s).
DEFAULT_MAX_JOINT_SPEED_RAD_S = (math.radians(8.0),) * NUM_JOINTS
#: Default acceleration limit of shaped moves [rad/s^2] (thesis silent).
DEFAULT_MAX_JOINT_ACCELERATION_RAD_S2 = (0.5,) * NUM_JOINTS


#: Plausibility bounds of a joint state sample and of a reference (target or stream
#: sample): beyond them it is rejected, not used (found by input fuzzing: a 1e300 rad angle
#: overflowed the law's Lyapunov term, and a stream sample with v = -1e308 rad/s, a = 1e308
#: rad/s^2 extrapolated to inf - inf = NaN and the law published NaN currents).  The
#: acceleration bound is ours: the lab's references need < 1 rad/s^2 (eq. 6.1: 0.86).
MAX_ABS_POSITION_RAD = 2.0 * math.pi
MAX_ABS_VELOCITY_RAD_S = 20.0
MAX_ABS_ACCELERATION_RAD_S2 = 100.0

#: Stall guard defaults (our choices; the thesis has none): still = moved less than
#: 1 deg (the estimate's noise peaks at ~0.5 deg), off by more than 0.5 deg; ``lab``
#: after 5 s, ``thesis`` off (its actuators are not self-locking).
DEFAULT_STALL_TRAVEL_RAD = math.radians(1.0)
DEFAULT_STALL_ERROR_RAD = math.radians(0.5)
STALL_TIMEOUT_S = {'lab': 5.0, 'thesis': 0.0}


DEFAULT_PARK_BAND_RAD = math.radians(0.5)
PARK_TIMEOUT_S = {'lab': 5.0, 'thesis': 0.0}


def default_park_timeout_s(preset):
    """Return the preset's park rule delay [s] (0 = off)."""
    if preset not in PARK_TIMEOUT_S:
        raise ValueError("preset must be 'lab' or 'thesis', got %r" % (preset,))
    return PARK_TIMEOUT_S[preset]


def default_stall_timeout_s(preset):
    """Return the preset's stall guard delay [s] (0 = off)."""
    if preset not in STALL_TIMEOUT_S:
        raise ValueError("preset must be 'lab' or 'thesis', got %r" % (preset,))
    return STALL_TIMEOUT_S[preset]


def parse_joint_state(names, positions, velocities, joint_names=JOINT_NAMES,
                      required=('lower_arm_joint', 'upper_arm_joint')):
    """Map a named joint state (sensor_msgs/JointState layout) to the three joints.

    :param names: joint names; each must be one of ``joint_names``, no duplicates.
    :param positions: one position [rad] per name; ``velocities`` one rate [rad/s]
        per name (the law needs both).
    :param required: joints that must be present.
    :returns: ``(q, dq, present)``: tuples of 3 (absent joints 0.0 / False).
    :raises ValueError: unknown or duplicate names, wrong lengths, missing required
        joints, NaN / Inf, |position| > 2 pi or |velocity| > 20 rad/s.
    """
    names = list(names)
    positions = list(positions)
    velocities = list(velocities)
    if len(positions) != len(names):
        raise ValueError('%d names but %d positions' % (len(names), len(positions)))
    if len(velocities) != len(names):
        raise ValueError('%d names but %d velocities (the controller needs both)'
                         % (len(names), len(velocities)))
    if len(set(names)) != len(names):
        raise ValueError('duplicate joint names %s' % names)
    q = [0.0] * NUM_JOINTS
    dq = [0.0] * NUM_JOINTS
    present = [False] * NUM_JOINTS
    for name, p, v in zip(names, positions, velocities):
        if name not in joint_names:
            raise ValueError('unknown joint %r (known: %s)' % (name, ', '.join(joint_names)))
        p = float(p)
        v = float(v)
        if not (math.isfinite(p) and math.isfinite(v)):
            raise ValueError('%s: position %r / velocity %r not finite' % (name, p, v))
        if abs(p) > MAX_ABS_POSITION_RAD or abs(v) > MAX_ABS_VELOCITY_RAD_S:
            raise ValueError('%s: position %r rad / velocity %r rad/s out of range (|q| <= %g, '
                             '|dq| <= %g)' % (name, p, v, MAX_ABS_POSITION_RAD,
                                              MAX_ABS_VELOCITY_RAD_S))
        i = joint_names.index(name)
        q[i], dq[i], present[i] = p, v, True
    missing = [name for name in required if not present[joint_names.index(name)]]
    if missing:
        raise ValueError('missing joint(s) %s' % ', '.join(missing))
    return tuple(q), tuple(dq), tuple(present)


class CycleOutput:
    """Result of one control cycle (tuples of 3 floats per joint unless stated).

    Fields: ``stamp_s`` (sample time), ``currents_a`` [A] (zero while holding),
    ``forces`` (efforts after the limit, [N m, N, N]), ``saturated`` (bools),
    ``z1`` [rad], ``z2`` [rad/s], ``xi``, ``gravity_estimate_m_s2`` [m/s^2],
    ``reference`` (:data:`JointReference` used), ``holding`` (bool),
    ``hold_reason`` (str, '' when controlling), ``present`` (bools: state measured),
    ``integral_reset`` (bool: the crossing reset fired), ``stop_limited`` (bool: a current
    towards an active stop sensor was cut); as the law's ControlResult also
    ``forces_requested``, ``lyapunov`` (NaN while holding), ``integral_frozen``.
    """

    __slots__ = ('stamp_s', 'currents_a', 'forces', 'saturated', 'z1', 'z2', 'xi',
                 'gravity_estimate_m_s2', 'reference', 'holding', 'hold_reason', 'present',
                 'integral_reset', 'forces_requested', 'lyapunov', 'integral_frozen',
                 'stop_limited')

    def __init__(self, *, stamp_s, currents_a, forces, saturated, z1, z2, xi,
                 gravity_estimate_m_s2, reference, holding, hold_reason, present,
                 integral_reset, forces_requested, lyapunov, integral_frozen, stop_limited):
        """Store the fields, all given as keywords."""
        self.stamp_s = stamp_s
        self.currents_a = currents_a
        self.forces = forces
        self.saturated = saturated
        self.z1 = z1
        self.z2 = z2
        self.xi = xi
        self.gravity_estimate_m_s2 = gravity_estimate_m_s2
        self.reference = reference
        self.holding = holding
        self.hold_reason = hold_reason
        self.present = present
        self.integral_reset = integral_reset
        self.forces_requested = forces_requested
        self.lyapunov = lyapunov
        self.integral_frozen = integral_frozen
        self.stop_limited = stop_limited


class PositionControlCore:
    """Controller + reference generator + safety state machine (see module docstring).

    :param controller: a :class:`BacksteppingController`.
    :param generator: a :class:`ReferenceGenerator`.
    :param state_timeout_s: no valid sample for longer than this -> hold [s], > 0.
    :param control_period_s: nominal sample period [s]: ``dt`` of the first step and
        of the first step after a hold, > 0.
    :param max_step_s: largest ``dt`` handed to the law [s] (a late sample does not
        integrate xi over the whole gap), >= control_period_s.
    :param stall_timeout_s: stall guard (module docstring) after this long [s]; 0 = off.
    :param stall_travel_rad: an arm that moved less than this since the stall
        candidate began is still [rad], > 0.
    :param stall_error_rad: stall only with an arm this far off its reference; the
        stall ends when the reference moves this far [rad], > 0.
    :param limit_current_at_stops: while a joint's stop sensor is active, its current
        towards that stop is cut to the static holding current (:meth:`_limit_at_stops`).
    :param park_timeout_s: park rule (module docstring) after this long [s]; 0 = off.
    :param park_band_rad: park only with both arms within this of their reference; the
        park ends when the reference moves this far, or an arm ``stall_travel_rad``
        [rad], > 0.
    :param resume_ramp_s: after a hold that interrupted control (stale data, estop) the
        currents are faded in linearly over this time [s] (0 = at once), so that the
        step from zero to the holding current and the transient of a restarted
        estimator do not jolt the arms ("recovery without a jump").  The fade advances
        by ``control_period_s`` per computed command, not by elapsed stamp time, so a
        stall or a gap in the samples right after resuming cannot skip it.  Not
        applied at the very first start.
    """

    def __init__(self, controller, generator, state_timeout_s=0.1, control_period_s=0.01,
                 max_step_s=0.1, resume_ramp_s=0.5, stall_timeout_s=0.0,
                 stall_travel_rad=DEFAULT_STALL_TRAVEL_RAD,
                 stall_error_rad=DEFAULT_STALL_ERROR_RAD, limit_current_at_stops=True,
                 park_timeout_s=0.0, park_band_rad=DEFAULT_PARK_BAND_RAD):
        self.controller = controller
        self.limit_current_at_stops = bool(limit_current_at_stops)
        self.stop_limited_cycles = 0     # cycles in which _limit_at_stops cut a current
        self.generator = generator
        self.state_timeout_s = self._positive('state_timeout_s', state_timeout_s)
        self.control_period_s = self._positive('control_period_s', control_period_s)
        self.max_step_s = self._positive('max_step_s', max_step_s)
        self.resume_ramp_s = float(resume_ramp_s)
        if not (math.isfinite(self.resume_ramp_s) and self.resume_ramp_s >= 0.0):
            raise ValueError('resume_ramp_s must be finite and >= 0, got %r' % resume_ramp_s)
        self._controlled = False
        self._resume_weight = None     # fade-in weight after a hold (None = not fading)
        self.stall_timeout_s = stall_timeout_s
        self.stall_travel_rad = stall_travel_rad
        self.stall_error_rad = stall_error_rad
        self.stalled = False
        self._stall_reason = ''
        self._stall_candidate = _StillTimer()
        self._stall_reference = None     # reference position while stalled
        self.park_timeout_s = park_timeout_s
        self.park_band_rad = park_band_rad
        self.parked = False              # the stall hold entered by the park rule
        self._park_candidate = _StillTimer()
        self._parked_q = None            # arm positions when parked
        if self.max_step_s < self.control_period_s:
            raise ValueError('max_step_s (%g) must be >= control_period_s (%g)'
                             % (self.max_step_s, self.control_period_s))
        self.estop = False
        self.stale = False
        self.lower_stop = (False,) * NUM_JOINTS
        self.upper_stop = (False,) * NUM_JOINTS
        self.started = False
        self.last_sample_s = None
        self.last_valid_now_s = None
        self.last_output = None
        self._rehold = True
        self._pending_target = {}
        self._resume_target = {}         # a move in flight when the data went stale
        self._base_position = None
        self.assumed_load_mass_kg = float(controller.load_mass_kg)
        self.load_resting = False
        self.load_hang_confirm_s = LOAD_HANG_CONFIRM_S
        self.load_transition_s = LOAD_TRANSITION_S
        self._taut_since_s = None

    @property
    def stall_timeout_s(self):
        """Return the stall guard delay [s] (>= 0, 0 = off; settable)."""
        return self._stall_timeout_s

    @stall_timeout_s.setter
    def stall_timeout_s(self, value):
        self._stall_timeout_s = self._non_negative('stall_timeout_s', value)

    @property
    def stall_travel_rad(self):
        """Return the arm travel below which the stall guard counts an arm as still [rad]."""
        return self._stall_travel_rad

    @stall_travel_rad.setter
    def stall_travel_rad(self, value):
        self._stall_travel_rad = self._positive('stall_travel_rad', value)

    @property
    def stall_error_rad(self):
        """Return the reference error a stall needs, and the motion that ends it [rad]."""
        return self._stall_error_rad

    @stall_error_rad.setter
    def stall_error_rad(self, value):
        self._stall_error_rad = self._positive('stall_error_rad', value)

    @property
    def park_timeout_s(self):
        """Return the park rule's delay [s] (>= 0, 0 = off; settable)."""
        return self._park_timeout_s

    @park_timeout_s.setter
    def park_timeout_s(self, value):
        self._park_timeout_s = self._non_negative('park_timeout_s', value)

    @property
    def park_band_rad(self):
        """Return the reference error within which the arms may park [rad]."""
        return self._park_band_rad

    @park_band_rad.setter
    def park_band_rad(self, value):
        self._park_band_rad = self._positive('park_band_rad', value)

    @staticmethod
    def _non_negative(name, value):
        value = float(value)
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError('%s must be finite and >= 0, got %r' % (name, value))
        return value

    @staticmethod
    def _positive(name, value):
        value = float(value)
        if not value > 0.0 or math.isinf(value):
            raise ValueError('%s must be finite and > 0, got %r' % (name, value))
        return value

    @classmethod
    def from_preset(cls, preset='lab', params=None, load_mass_kg=0.0,
                    limit_margin_rad=DEFAULT_LIMIT_MARGIN_RAD,
                    max_joint_speed_rad_s=DEFAULT_MAX_JOINT_SPEED_RAD_S,
                    max_joint_acceleration_rad_s2=DEFAULT_MAX_JOINT_ACCELERATION_RAD_S2,
                    stream_timeout_s=0.5, state_timeout_s=0.1, control_period_s=0.01,
                    max_step_s=0.1, resume_ramp_s=0.5, stall_timeout_s=None,
                    stall_travel_rad=DEFAULT_STALL_TRAVEL_RAD,
                    stall_error_rad=DEFAULT_STALL_ERROR_RAD, limit_current_at_stops=True,
                    park_timeout_s=None, park_band_rad=DEFAULT_PARK_BAND_RAD,
                    **controller_kwargs):
        """Build the controller (``BacksteppingController.from_preset``) and the generator.

        ``params`` is a parameter dict (``load_parameters``); default: the preset's.
        ``stall_timeout_s`` / ``park_timeout_s`` None = the preset's
        (:func:`default_stall_timeout_s`, :func:`default_park_timeout_s`).
        ``controller_kwargs`` go to ``BacksteppingController.from_preset`` (gains,
        feedforward, anti_windup, ...); ``control_period_s`` also makes it reject
        gains unstable at that period.
        """
        controller_kwargs.setdefault('control_period_s', control_period_s)
        controller = BacksteppingController.from_preset(
            preset, load_mass_kg=load_mass_kg, params=params, **controller_kwargs)
        generator = make_generator(controller.model, limit_margin_rad, max_joint_speed_rad_s,
                                   max_joint_acceleration_rad_s2, stream_timeout_s)
        if stall_timeout_s is None:
            stall_timeout_s = default_stall_timeout_s(preset)
        if park_timeout_s is None:
            park_timeout_s = default_park_timeout_s(preset)
        return cls(controller, generator, state_timeout_s=state_timeout_s,
                   control_period_s=control_period_s, max_step_s=max_step_s,
                   resume_ramp_s=resume_ramp_s, stall_timeout_s=stall_timeout_s,
                   stall_travel_rad=stall_travel_rad, stall_error_rad=stall_error_rad,
                   limit_current_at_stops=limit_current_at_stops,
                   park_timeout_s=park_timeout_s, park_band_rad=park_band_rad)

    # ------------------------------------------------------------------ state
    @property
    def hold_reason(self):
        """Return why the core holds ('' when it controls); estop has priority."""
        if self.estop:
            return HOLD_ESTOP
        if not self.started:
            return HOLD_NO_DATA
        if self.stale:
            return HOLD_STALE
        if self.stalled:
            return self._stall_reason
        return ''

    @property
    def holding(self):
        """Return True while the output is zero current."""
        return bool(self.hold_reason)

    def set_assumed_load_mass(self, load_mass_kg):
        """Set the mass of the hanging load the law compensates [kg] (ValueError if bad)."""
        self.controller.set_load_mass(load_mass_kg)      # validates
        self.assumed_load_mass_kg = float(load_mass_kg)
        if self.load_resting:
            self.controller.set_load_mass(0.0)

    def set_load_resting(self, resting, t_s=None):
        """Say whether the load rests on the ground (slack wire); returns True on a change.

        While it rests the law assumes no load (tau_L = 0, eq. 3.22: the wire no longer
        pulls on the tip); when it hangs again, :attr:`assumed_load_mass_kg`.  The plant
        unloads the tip in the same step (crane_sim.plant), so the command follows the
        physics; compensating the absent load instead pushes both arms up until they
        break loose from stiction and lift the load off again (README).

        A slack wire is taken at once; a taut one only after it has stayed taut for
        :attr:`load_hang_confirm_s` (time ``t_s`` [s]; None = at once): at the touchdown
        the flag flickers for a few periods (the load settles, the wire pays out), and
        switching the load model back and forth with it stepped the currents by 1-2 A
        and gave a second contact at 0.04 m/s over ROS.
        """
        resting = bool(resting)
        if resting:
            self._taut_since_s = None
        elif self.load_resting and t_s is not None and self.load_hang_confirm_s > 0.0:
            if self._taut_since_s is None or t_s < self._taut_since_s:
                self._taut_since_s = float(t_s)
            if t_s - self._taut_since_s < self.load_hang_confirm_s:
                return False
        if resting == self.load_resting:
            return False
        self.load_resting = resting
        self._taut_since_s = None
        return True                     # the law's mass follows in _advance_load_mass

    def _advance_load_mass(self, dt):
        """Move the law's load mass towards its target by at most assumed / transition * dt.

        The tension does not vanish in one period at a touchdown either (the wire pays
        out, the load settles); a step of the assumed mass stepped the currents by 1.7 A
        while the tip was still moving, and over ROS the arm dropped the load, which was
        hanging again for a moment, at 0.04 m/s.
        """
        target = 0.0 if self.load_resting else self.assumed_load_mass_kg
        mass = self.controller.load_mass_kg
        if mass == target:
            return
        if self.load_transition_s <= 0.0 or self.assumed_load_mass_kg <= 0.0:
            mass = target
        else:
            step = self.assumed_load_mass_kg * dt / self.load_transition_s
            mass = target if abs(target - mass) <= step else mass + math.copysign(
                step, target - mass)
        self.controller.set_load_mass(mass)

    def set_estop(self, active):
        """Engage (True) or release (False) the estop; release re-holds at the next sample."""
        active = bool(active)
        if active:
            self._rehold = True
            self._resume_target = {}     # an estop drops a move in flight
        self.estop = active

    def set_stop_sensors(self, lower_active, upper_active):
        """Set the stop-sensor states per joint (3 bools each, True = active)."""
        lower = tuple(bool(v) for v in lower_active)
        upper = tuple(bool(v) for v in upper_active)
        if len(lower) != NUM_JOINTS or len(upper) != NUM_JOINTS:
            raise ValueError('stop sensor states need 3 entries each')
        self.lower_stop, self.upper_stop = lower, upper

    def watchdog(self, now_s):
        """Check the sample age at clock time ``now_s``; return the hold reason ('' if none).

        Enters the ``'joint_states stale'`` hold (:attr:`stale`) when the last valid
        sample is older than ``state_timeout_s``; the next valid sample ends it.  A shaped
        move in flight is not dropped: after the re-hold at the measured position it is
        planned again from there, from rest, to its target (a data gap of a few periods
        in the middle of a move left the arm where the gap caught it).  An estop, a stall
        or a park does drop it.
        """
        if (self.started and not self.stale and self.last_valid_now_s is not None
                and float(now_s) - self.last_valid_now_s > self.state_timeout_s):
            self.stale = True
            self._rehold = True
            if not (self.estop or self.stalled):
                self._resume_target = self.generator.move_targets()
        return self.hold_reason

    # ------------------------------------------------------------------ references
    def _reference_time(self, t):
        if t is None:
            return self.last_sample_s if self.last_sample_s is not None else 0.0
        return float(t)

    def _current_reference_position(self):
        if self.last_output is not None:
            return list(self.last_output.reference.position)
        return list(self.generator.active_target)

    def set_target(self, positions_rad):
        """Shape a move to ``positions_rad`` ({joint index: rad}); others keep their target.

        Before the first sample, and while holding (stale data, estop), the target is
        kept and applied after the (re)hold.  The trapezoid starts at the latest sample
        time.
        """
        positions = self._check_joint_dict('positions_rad', positions_rad, MAX_ABS_POSITION_RAD)
        if not self.started or (self.holding and not self.stalled):
            # applied after the (re)hold at the next valid sample, which would otherwise
            # replace it with the measured position
            self._pending_target.update(positions)
            return
        target = list(self.generator.active_target)
        for i, p in positions.items():
            target[i] = p
        self.generator.set_target(self._reference_time(None), target)

    def set_stream(self, t, positions_rad, velocities_rad_s=None, accelerations_rad_s2=None):
        """Follow a stream sample given at ``t`` (None = latest sample time).

        The dicts map joint index -> value; velocities / accelerations default to 0.
        Joints not named are frozen at their present reference position.  Ignored
        (returns False) before the first sample.
        """
        positions = self._check_joint_dict('positions_rad', positions_rad, MAX_ABS_POSITION_RAD)
        velocities = self._check_joint_dict('velocities_rad_s', velocities_rad_s or {},
                                            MAX_ABS_VELOCITY_RAD_S)
        accelerations = self._check_joint_dict('accelerations_rad_s2',
                                               accelerations_rad_s2 or {},
                                               MAX_ABS_ACCELERATION_RAD_S2)
        if not self.started:
            return False
        p = self._current_reference_position()
        v = [0.0] * NUM_JOINTS
        a = [0.0] * NUM_JOINTS
        for i, value in positions.items():
            p[i] = value
            v[i] = velocities.get(i, 0.0)
            a[i] = accelerations.get(i, 0.0)
        self.generator.set_stream(self._reference_time(t), p, v, a)
        return True

    @staticmethod
    def _check_joint_dict(name, values, bound):
        """Return {joint index: float}; ValueError for a bad index or |value| > bound."""
        out = {}
        for key, value in (values.items() if type(values) is dict else dict(values).items()):
            i = int(key)
            if i < 0 or i >= NUM_JOINTS:
                raise ValueError('%s: joint index %r out of range' % (name, key))
            value = float(value)
            if not -bound <= value <= bound:        # also False for NaN
                if not math.isfinite(value):
                    raise ValueError('%s[%d] must be finite, got %r' % (name, i, value))
                raise ValueError('%s[%d] = %r beyond the plausible |%g|'
                                 % (name, i, value, bound))
            out[i] = value
        return out

    def configure_reference(self, limit_margin_rad=None, max_joint_speed_rad_s=None,
                            max_joint_acceleration_rad_s2=None, stream_timeout_s=None):
        """Rebuild the reference generator with new limits (validated; None = keep).

        The new generator holds the present reference position (a running move or
        stream ends there; send the target again).
        """
        old = self.generator
        margin = self._margins(old) if limit_margin_rad is None else limit_margin_rad
        generator = make_generator(
            self.controller.model, margin,
            old.max_velocity_rad_s if max_joint_speed_rad_s is None else max_joint_speed_rad_s,
            old.max_acceleration_rad_s2 if max_joint_acceleration_rad_s2 is None
            else max_joint_acceleration_rad_s2,
            old.stream_timeout_s if stream_timeout_s is None else stream_timeout_s)
        if self.started:
            generator.hold(self._reference_time(None), self._current_reference_position())
        self.generator = generator

    def _margins(self, generator):
        return tuple(g - float(lo) for g, lo in zip(generator.lower_rad,
                                                    self.controller.model.joint_lower_limits))

    # ------------------------------------------------------------------ the cycle
    def _hold_output(self, t, reason, present=(False,) * NUM_JOINTS, q=None):
        # the reported reference while holding: the last one; before any, the measured
        # joints ``q`` where given (leaving the hold re-holds there), else the initial target
        controller = self.controller
        if self.last_output is not None:
            position = self.last_output.reference.position
        else:
            position = tuple(self.generator.active_target)
            if q is not None:
                position = tuple(q[i] if present[i] else position[i]
                                 for i in range(NUM_JOINTS))
        reference = JointReference(position, (0.0,) * NUM_JOINTS, (0.0,) * NUM_JOINTS)
        zero = (0.0,) * NUM_JOINTS
        return CycleOutput(
            stamp_s=t, currents_a=zero, forces=zero, saturated=(False,) * NUM_JOINTS,
            z1=zero, z2=zero, xi=controller.xi,
            gravity_estimate_m_s2=controller.gravity_estimate_m_s2, reference=reference,
            holding=True, hold_reason=reason, present=tuple(present), integral_reset=False,
            forces_requested=zero, lyapunov=float('nan'), integral_frozen=True,
            stop_limited=False)

    def hold_output(self, t):
        """Return the zero-current output for time ``t`` (watchdog / estop publishing)."""
        return self._hold_output(float(t), self.hold_reason or HOLD_STALE)

    def update(self, t, q, dq, present=(True,) * NUM_JOINTS, now_s=None):
        """Run one cycle on the sample ``(q, dq)`` measured at ``t`` [s].

        :param q: joint positions (3,) [rad]; ``dq`` rates (3,) [rad/s].
        :param present: per joint, True if measured; the lower and upper arm must be.
        :param now_s: clock time of arrival (for the timeout); default ``t``.
        :returns: :class:`CycleOutput` (zero currents while holding).
        :raises ValueError: NaN / Inf, wrong lengths, missing arm joints, or ``t`` not
            after the previous sample's (nothing changes).
        """
        t = float(t)
        q = list(map(float, q))
        dq = list(map(float, dq))
        present = tuple(map(bool, present))
        if len(q) != NUM_JOINTS or len(dq) != NUM_JOINTS or len(present) != NUM_JOINTS:
            raise ValueError('q, dq and present need 3 entries each')
        if not (present[1] and present[2]):
            raise ValueError('the lower and upper arm joint states are required')
        if not (present[0] and math.isfinite(q[0] + q[1] + q[2] + dq[0] + dq[1] + dq[2])):
            # a joint not finite, the base not measured (its entries are ignored) or an
            # overflow of the sum: look at each joint
            for i in range(NUM_JOINTS):
                if present[i] and not (math.isfinite(q[i]) and math.isfinite(dq[i])):
                    raise ValueError('joint %d: q %r / dq %r not finite' % (i, q[i], dq[i]))
        if not math.isfinite(t):
            raise ValueError('sample time must be finite, got %r' % t)
        if self.last_sample_s is not None and not t > self.last_sample_s:
            raise ValueError('sample time %.9f s is not after the previous one (%.9f s)'
                             % (t, self.last_sample_s))
        now_s = t if now_s is None else float(now_s)
        previous_t = self.last_sample_s
        # holding now (stale data), or the last output was a hold (an estop released
        # since: set_estop(False) cleared the reason before this sample)
        was_holding = self.holding or (self.last_output is not None
                                       and self.last_output.holding)
        self.last_sample_s = t
        self.last_valid_now_s = now_s
        self.stale = False
        if present[0]:
            self._base_position = q[0]
        if not self.started:
            self.started = True
            self._rehold = True
        if self.estop:
            out = self._hold_output(t, HOLD_ESTOP, present, q)
            self.last_output = out
            return out
        if not present[0]:
            q[0] = self._base_position if self._base_position is not None else (
                self.generator.active_target[0])
            dq[0] = 0.0
        if self._rehold:
            self.generator.hold(t, q)
            # the move a data gap interrupted, and targets sent while holding (these win)
            moves = dict(self._resume_target)
            moves.update(self._pending_target)
            self._resume_target, self._pending_target = {}, {}
            if moves:
                target = list(self.generator.active_target)
                for i, p in moves.items():
                    target[i] = p
                self.generator.set_target(t, target)
            self._rehold = False
        if previous_t is None or was_holding:
            dt = self.control_period_s
            if self._controlled and self.resume_ramp_s > 0.0:
                self._resume_weight = 0.0
        else:
            dt = min(t - previous_t, self.max_step_s)
        ref = self.generator.sample(t, q, self.lower_stop, self.upper_stop)
        if self.stalled:
            moved = max(abs(ref.position[i] - self._stall_reference[i]) for i in (1, 2))
            if self.parked:
                # parked: until the reference moves by the band or an arm by stall_travel
                # (the estimate's noise peaks at ~0.5 deg: a parked arm is still)
                drift = max(abs(q[i] - self._parked_q[i]) for i in (1, 2))
                keep = (moved <= self._park_band_rad and drift <= self._stall_travel_rad
                        and self._park_timeout_s > 0.0)
            else:
                keep = moved <= self._stall_error_rad and self._stall_timeout_s > 0.0
            if keep:
                out = self._hold_output(t, self._stall_reason, present)
                self.last_output = out
                return out
            self.stalled = self.parked = False   # a new reference: control, faded in
        self._controlled = True
        if not present[0]:
            # Unmeasured base: no error, no current.
            q[0] = ref.position[0]
        self._advance_load_mass(dt)
        res = self.controller.step(dt, q, dq, ref)
        currents = list(res.currents_a)
        forces = list(res.forces)
        requested = list(res.forces_requested)
        saturated = list(res.saturated)
        if not present[0]:
            currents[0] = 0.0
            forces[0] = requested[0] = 0.0
            saturated[0] = False
        reason = self._stall_tripped(t, q, res.z1, saturated) if self._stall_timeout_s > 0.0 \
            else None
        parked = False
        if reason is None and self._park_timeout_s > 0.0:
            reason = self._park_tripped(t, q, res.z1, ref)
            parked = reason is not None
        if reason is not None:
            self.stalled = True
            self.parked = parked
            self._parked_q = tuple(q) if parked else None
            self._stall_reason = reason
            self.generator.hold(t, list(ref.position))   # drop the rest of a shaped move
            self._stall_reference = tuple(ref.position)
            self.controller.reset(self.controller.g)    # the wind-up against friction
            out = self._hold_output(t, self._stall_reason, present)
            self.last_output = out
            return out
        stop_limited = self.limit_current_at_stops and (
            any(self.lower_stop) or any(self.upper_stop)) and self._limit_at_stops(
                q, currents, forces, saturated)
        if self._resume_weight is not None:
            weight = self._resume_weight + self.control_period_s / max(
                self.resume_ramp_s, self.control_period_s)
            self._resume_weight = weight
            if weight >= 1.0:
                self._resume_weight = None
            else:
                currents = [c * weight for c in currents]
                forces = [f * weight for f in forces]
        out = CycleOutput(
            stamp_s=t, currents_a=tuple(currents), forces=tuple(forces),
            saturated=tuple(saturated), z1=res.z1, z2=res.z2, xi=res.xi,
            gravity_estimate_m_s2=res.gravity_estimate_m_s2, reference=ref, holding=False,
            hold_reason='', present=present, integral_reset=res.integral_reset,
            forces_requested=tuple(requested), lyapunov=res.lyapunov,
            integral_frozen=res.integral_frozen, stop_limited=bool(stop_limited))
        self.last_output = out
        return out

    def _limit_at_stops(self, q, currents, forces, saturated):
        """Never drive further into an active stop sensor (issue 5), at the current level.

        The reference generator already keeps the reference from moving into an active
        stop; this cuts what the law itself commands.  While a joint's sensor at its
        upper (lower) end is active, its current towards that end is at most the
        current that holds the crane still there (:meth:`BacksteppingController.
        holding_currents`, g_hat = g, the assumed load) - zero if holding needs none in
        that direction.  The references stay ``limit_margin`` inside the sensor band, so
        an active sensor means the arm is already past its reference, and what pushes on
        comes from the other arm: the inertia coupling D23 passes the acceleration the
        law demands of a stalled arm to its neighbour's actuator (lab_day, 6 kg: the
        lower arm stalled 43 deg below its reference, 103 A requested for it and 32 A
        for the upper arm, which stood at 7 A against its upper stop for 8 s), or a
        wound-up g_hat (one for both arms, ERRATA 18).  A cut current is reported as
        saturated.  In place on the ``currents``, ``forces`` and ``saturated`` lists;
        returns True if a current was cut.
        """
        controller = self.controller
        hold, lift = controller.holding_currents(q)
        cut = False
        for i in (1, 2):
            for active, direction in ((self.upper_stop[i], 1.0), (self.lower_stop[i], -1.0)):
                if not active:
                    continue
                towards = direction * lift[i]          # sign of a current into the stop
                cap = max(0.0, towards * hold[i])
                if towards * currents[i] > cap:
                    currents[i] = towards * cap
                    force = controller.actuators.current_to_force(
                        [currents[0], currents[1], currents[2]])
                    forces[i] = float(force[i])
                    saturated[i] = True
                    cut = True
        if cut:
            self.stop_limited_cycles += 1
        return cut

    def _park_tripped(self, t, q, z1, ref):
        """Advance the park candidate; return the hold reason when it trips, else None."""
        at_rest = all(ref.velocity[i] == 0.0 and ref.acceleration[i] == 0.0 for i in (1, 2))
        if not self._park_candidate.tripped(
                t, q, at_rest and max(abs(z1[1]), abs(z1[2])) <= self._park_band_rad,
                self._park_timeout_s, self._stall_travel_rad):
            return None
        return ('%s: in position (within %.2f deg) and still for %.3g s; zero current '
                '(self-locking) until the reference moves %.2f deg or an arm %.2f deg'
                % (HOLD_PARKED, math.degrees(self._park_band_rad), self._park_timeout_s,
                   math.degrees(self._park_band_rad), math.degrees(self._stall_travel_rad)))

    def _stall_tripped(self, t, q, z1, saturated):
        """Advance the stall candidate; return the hold reason when it trips, else None."""
        off = max(abs(z1[1]), abs(z1[2])) > self._stall_error_rad
        if not self._stall_candidate.tripped(t, q, (saturated[1] or saturated[2]) and off,
                                             self._stall_timeout_s, self._stall_travel_rad):
            return None
        worst = 1 if abs(z1[1]) >= abs(z1[2]) else 2
        return ('%s: at the current limit and still for %.3g s, %s %.2f deg off its '
                'reference; zero current (self-locking) until the reference moves'
                % (HOLD_STALLED, self._stall_timeout_s, JOINT_NAMES[worst],
                   math.degrees(abs(z1[worst]))))


class _StillTimer:
    """A condition that must hold, with both arms still, for a time (stall guard, park)."""

    def __init__(self):
        self._since_s = None             # start of the candidate (None = none)
        self._from_q = None              # arm positions at its start

    def tripped(self, t, q, condition, timeout_s, travel_rad):
        """Advance on the sample at ``t``; return True (and start over) after ``timeout_s``.

        The candidate breaks when ``condition`` is false, and starts again when an arm
        moved more than ``travel_rad`` from where it stood at its start.
        """
        if not condition:
            self._since_s = None
            return False
        if self._since_s is None or max(
                abs(q[i] - self._from_q[i]) for i in (1, 2)) > travel_rad:
            self._since_s = t
            self._from_q = tuple(q)
            return False
        if t - self._since_s < timeout_s - 1e-9:
            return False
        self._since_s = None
        return True


def make_generator(model, limit_margin_rad, max_joint_speed_rad_s,
                   max_joint_acceleration_rad_s2, stream_timeout_s):
    """Return a :class:`ReferenceGenerator` on the model's joint limits (Table 4.3)."""
    return ReferenceGenerator(
        [float(v) for v in model.joint_lower_limits], [float(v) for v in model.joint_upper_limits],
        margin_rad=_triple(limit_margin_rad), max_velocity_rad_s=_triple(max_joint_speed_rad_s),
        max_acceleration_rad_s2=_triple(max_joint_acceleration_rad_s2),
        stream_timeout_s=stream_timeout_s)


def _triple(value):
    if isinstance(value, (int, float)):
        return (float(value),) * NUM_JOINTS
    return tuple(float(v) for v in value)
