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
   without a step of the reference; the integral state xi is kept, except after an
   estop release (:meth:`PositionControlCore.set_estop`: g_hat back to g, held through
   the fade-in).

2. Reference (Sec. 4.1, Table 4.3): :class:`crane_control.reference.ReferenceGenerator`
   shapes position-only targets (speed / acceleration limited), follows
   position + velocity + acceleration streams, clamps to the joint limits minus a
   margin and never moves further into an active stop sensor.

3. Law: :class:`crane_control.backstepping.BacksteppingController` (eqs. 4.3-4.16
   as App. A.1, ERRATA 14-20; feed-forward per preset, ERRATA 16), currents
   limited to +-7 A.  The step ``dt`` is the time since the previous sample
   (the nominal ``control_period_s`` for the first one and after a hold),
   at most ``max_step_s``.

Joints without feedback (crane_control README, "Joints without feedback"): the
lower and upper arm must be measured; the base joint (theta1) may not be, the lab's
base gyro was defective (Sec. 5.1.3).  "Feedback" = the joint is in the sample.

* A position reference (target or stream) for a joint without feedback is refused
  (:class:`NoFeedbackError`, counted in :attr:`PositionControlCore.
  references_without_feedback`).  Before the first sample it is not known which joints
  have feedback: a target is kept and judged at the first sample (dropped and counted
  there if its joint is missing), a stream sample is ignored as for any joint.
* Such a joint is driven open loop instead (:meth:`PositionControlCore.
  set_open_loop_rate`): a rate request becomes a current through the model's
  inverse dynamics of the slew, ``tau_1 = D11(q) theta1'' + (C q')_1`` (eq. 3.19; D is
  block diagonal, so the base row needs no arm acceleration), with the rate shaped by
  the joint's speed and acceleration limits and braked to rest when the request is
  older than the stream timeout.  No angle is known, so no joint limit applies; the
  holds (estop, stale data, stall, park) give it zero current like every joint.
  Without a request its current is 0 A and its reference follows the last known angle.
* A joint with feedback that the controller has never been asked to move is not
  engaged either (0 A, reference at the measured angle) until a reference names it:
  for the base that leaves the standstill for a gyro calibration (a base held on a
  dead-reckoned angle turns at minus the gyro bias, and its gyro then reads zero).
  The arms are engaged from the first sample.

Units: SI, rad; times in s (sample stamps and node clock, the caller's).
"""

import math

from crane_control.backstepping import BacksteppingController
from crane_control.reference import JointReference, ReferenceGenerator
import numpy as np

JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
NUM_JOINTS = 3

HOLD_NO_DATA = 'no joint_states yet'
HOLD_ESTOP = 'estop'
HOLD_STALE = 'joint_states stale'
HOLD_STALLED = 'stalled'
HOLD_PARKED = 'parked'

#: Largest |angle| [rad] and |rate| [rad/s] a joint_states sample may report: every joint
#: range lies within +-pi (crane.yaml); 1000 rad/s is far beyond any motion of the crane
#: (the plant's true state reaches ~12 rad/s when an arm without friction hits its end
#: stop) and keeps the law's squares far from overflow.  A sample beyond is rejected.
MAX_STATE_ANGLE_RAD = 2.0 * math.pi
MAX_STATE_RATE_RAD_S = 1000.0


class NoFeedbackError(ValueError):
    """A reference names a joint whose state the samples do not contain."""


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
        self._released = False         # an estop was released since the last sample
        self._fade_frozen = False      # xi held through the fade after an estop release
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
        # joints without feedback: which joints the samples contain (None = no sample
        # yet), references refused for it, the open-loop rate request (t, rad/s) and
        # the shaped rate it drives; joints engaged for closed-loop control
        self.feedback = None
        self.references_without_feedback = 0
        self.last_without_feedback = ''
        self._open_loop_request = {}
        self._open_loop_rate = [0.0] * NUM_JOINTS
        self._engaged = [False, True, True]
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
        """Engage (True) or release (False) the estop; release re-holds at the next sample.

        The release rule (at the first sample after the release, when the core had
        controlled before the estop; the very first start keeps the initial state):

        * the reference is re-held at the measured position (z1 = 0; the arm stands, so
          z2 = q' - A1 z1 ~ 0), a move in flight was dropped at the engagement, a target
          sent during the estop is planned from there;
        * g_hat = K_i xi is set back to the model's g, as the stall and park rules do.  At
          z = 0, q' = 0 the law's command is its static part u = -Q^-1 Phi g_hat
          (ERRATA 18/19), the holding current scaled by g_hat / g.  The g_hat of before the
          estop was adapted to the motion it interrupted (friction, a stuck arm); the arm
          then stood at 0 A on its self-locking actuators, which says nothing about g, so
          resuming it scaled the holding current by that factor (test_estop_release: g_hat
          wound to 2.6 g against a stuck lower arm, then 2.4 A into the standing arm over
          4 s, 1.0 A with g, holding current 0.86 A).  K_i xi = g is the minimum of the
          adaptation term (g - K_i xi)^2 / (2 K_i) of V (ERRATA 19);
        * the currents fade in from 0 A over ``resume_ramp_s`` (as after every hold), and
          xi is held (xi' = 0) until the fade is complete: during the fade the arm gets
          w u (w < 1), the deficit (1 - w) u shows in z2, and the integral law
          xi' = (D^-1 Phi)^T P2 z2 would take the fade itself for a gravity error and
          wind g_hat up by it.  Afterwards the integral adapts as usual (and the park
          rule parks arms that stand in position).
        """
        active = bool(active)
        if active:
            self._rehold = True
            self._resume_target = {}     # an estop drops a move in flight
        elif self.estop:
            self._released = True        # the release rule runs at the next sample
        self.estop = active

    def restart(self):
        """Take the sample source as started again (its stamps went back in time).

        Called by the node when the joint_states stamps jump back by more than the
        restart tolerance (:mod:`crane_common.stamps`: a replay played again, a
        driver or simulator restarted with its clock from zero).  Everything timed on the
        old stamps is dropped: the stamp bookkeeping, a shaped move or stream in flight,
        targets sent for the old source, the stall and park timers, the load-hang
        confirmation, and the integral state (g_hat back to g, as after a stall).  Until
        the next valid sample the core holds at zero current (reason
        ``'no joint_states yet'``); that sample re-holds the reference at the measured
        position and the currents fade in over ``resume_ramp_s``, as after stale data,
        so the command has no step.
        """
        self.started = False
        self.stale = False
        self.last_sample_s = None
        self.last_valid_now_s = None
        self._rehold = True
        self._resume_target = {}
        self._pending_target = {}
        self.stalled = self.parked = False
        self._stall_candidate = _StillTimer()
        self._park_candidate = _StillTimer()
        self._taut_since_s = None
        self.controller.reset(self.controller.g)
        self._released = True        # and the estop release rule: xi held through the fade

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
        or a park does drop it (a target sent while parked or stalled is kept).
        """
        if (self.started and not self.stale and self.last_valid_now_s is not None
                and float(now_s) - self.last_valid_now_s > self.state_timeout_s):
            self.stale = True
            self._rehold = True
            if not self.estop:
                # parked or stalled: the trip dropped the move, so a move here is a
                # target sent since (it would end the park at the next sample)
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
        :raises NoFeedbackError: after applying the others, if it asks a joint without
            feedback to move (module docstring).
        """
        positions = self._check_joint_dict('positions_rad', positions_rad, MAX_ABS_POSITION_RAD)
        refused = self._without_feedback(positions)
        self._engage(positions)
        if not self.started or self._rehold or (self.holding and not self.stalled):
            # applied after the (re)hold at the next valid sample, which would otherwise
            # replace it with the measured position (also parked or stalled: a re-hold
            # is due after stale data there too)
            self._pending_target.update(positions)
        elif positions:
            target = list(self.generator.active_target)
            for i, p in positions.items():
                target[i] = p
            self.generator.set_target(self._reference_time(None), target)
        if refused:
            raise NoFeedbackError(self.last_without_feedback)

    def set_stream(self, t, positions_rad, velocities_rad_s=None, accelerations_rad_s2=None):
        """Follow a stream sample given at ``t`` (None = latest sample time).

        The dicts map joint index -> value; velocities / accelerations default to 0.
        Joints not named are frozen at their present reference position.  Ignored
        (returns False) before the first sample.
        :raises NoFeedbackError: after applying the others, if it asks a joint without
            feedback to move (module docstring).
        """
        positions = self._check_joint_dict('positions_rad', positions_rad, MAX_ABS_POSITION_RAD)
        velocities = self._check_joint_dict('velocities_rad_s', velocities_rad_s or {},
                                            MAX_ABS_VELOCITY_RAD_S)
        accelerations = self._check_joint_dict('accelerations_rad_s2',
                                               accelerations_rad_s2 or {},
                                               MAX_ABS_ACCELERATION_RAD_S2)
        if not self.started:
            return False
        refused = self._without_feedback(positions, velocities, accelerations)
        self._engage(positions)
        if positions:
            p = self._current_reference_position()
            v = [0.0] * NUM_JOINTS
            a = [0.0] * NUM_JOINTS
            for i, value in positions.items():
                p[i] = value
                v[i] = velocities.get(i, 0.0)
                a[i] = accelerations.get(i, 0.0)
            self.generator.set_stream(self._reference_time(t), p, v, a)
        if refused:
            raise NoFeedbackError(self.last_without_feedback)
        return True

    def set_feedback(self, present):
        """Say which joints the newest sample contains (3 bools); :meth:`update` does too.

        A node calls it before it applies the references due at that sample, so that
        they are judged against it (the first sample included).
        """
        present = tuple(bool(v) for v in present)
        if len(present) != NUM_JOINTS:
            raise ValueError('present needs 3 entries, got %d' % len(present))
        if not present[0]:
            self._engaged[0] = False     # taken over again by a reference once it is back
        self.feedback = present

    def _without_feedback(self, positions, velocities=None, accelerations=None,
                          present=None, held=None):
        """Take the joints without feedback out of the reference dicts (in place).

        An entry that asks such a joint to stay where its reference is, at rest (within
        1e-9 rad; a scenario that names all three joints with the base at its start), is
        no motion and goes silently; any other is refused: counted in
        :attr:`references_without_feedback` with the reason in
        :attr:`last_without_feedback`.  Returns the refused joint names.
        ``present`` / ``held``: the feedback and reference positions to judge against
        (default :attr:`feedback`, the present reference).
        """
        present = self.feedback if present is None else present
        if present is None:
            return []
        velocities = {} if velocities is None else velocities
        accelerations = {} if accelerations is None else accelerations
        held = self._current_reference_position() if held is None else held
        refused = []
        for i in sorted(positions):
            if present[i]:
                continue
            still = (abs(positions.pop(i) - held[i]) <= 1e-9
                     and not velocities.pop(i, 0.0) and not accelerations.pop(i, 0.0))
            if not still:
                refused.append(JOINT_NAMES[i])
        if refused:
            self.references_without_feedback += 1
            self.last_without_feedback = (
                'no feedback for %s (not in joint_states): a position reference needs the '
                'measured state; the other joints apply; send a velocity-only (open-loop) '
                'reference to drive it' % ', '.join(refused))
        return refused

    def _engage(self, joints):
        """Take the named joints over for closed-loop control (from their measured angle)."""
        if self.feedback is None:
            return
        for i in joints:
            if not self._engaged[i] and self.feedback[i]:
                self._engaged[i] = True
                if self.started and self._base_position is not None and i == 0:
                    self.generator.hold_joint(0, self._base_position)

    def set_open_loop_rate(self, t, rates_rad_s):
        """Drive joints without feedback open loop at ``rates_rad_s`` ({index: rad/s}).

        The request holds until the next one; older than the stream timeout (from ``t``,
        None = the latest sample time) the joint brakes to rest.  Returns False (ignored)
        before the first sample, when it is not known which joints have feedback.
        :raises ValueError: a joint with feedback (use a position reference), a bad
            index or |rate| > 20 rad/s (nothing changes).
        """
        rates = self._check_joint_dict('rates_rad_s', rates_rad_s, MAX_ABS_VELOCITY_RAD_S)
        if self.feedback is None:
            return False
        measured = [JOINT_NAMES[i] for i in sorted(rates) if self.feedback[i]]
        if measured:
            raise ValueError('%s has feedback: send a position (+ velocity) reference; '
                             'open-loop rate commands are for joints without feedback'
                             % ', '.join(measured))
        t = self._reference_time(t)
        for i, rate in rates.items():
            self._open_loop_request[i] = (t, rate)
        return True

    def _open_loop_active(self):
        """Return True while an open-loop joint moves or a fresh request asks it to."""
        now = self._reference_time(None)
        timeout = self.generator.stream_timeout_s
        return any(self._open_loop_rate) or any(
            rate != 0.0 and now - t <= timeout for t, rate in self._open_loop_request.values())

    def _drop_open_loop(self):
        self._open_loop_request = {}
        self._open_loop_rate = [0.0] * NUM_JOINTS

    def _open_loop_current(self, t, dt, q, dq, i=0):
        """Return (current [A], effort, saturated, rate, acceleration) of joint ``i`` open loop.

        The requested rate (zero once older than the stream timeout) is approached at the
        joint's acceleration limit and capped at its speed limit; the effort is the
        model's inverse dynamics of that motion, D_ii theta_i'' + (C q')_i (eq. 3.19, the
        base row: D is block diagonal), with the shaped rate in q'.
        """
        generator = self.generator
        request = self._open_loop_request.get(i)
        target = 0.0
        if request is not None and t - request[0] <= generator.stream_timeout_s:
            vmax = generator.max_velocity_rad_s[i]
            target = min(max(request[1], -vmax), vmax)
        rate = self._open_loop_rate[i]
        step = generator.max_acceleration_rad_s2[i] * dt
        new_rate = rate + min(max(target - rate, -step), step)
        accel = (new_rate - rate) / dt
        self._open_loop_rate[i] = new_rate
        if rate == 0.0 and new_rate == 0.0:
            return 0.0, 0.0, False, 0.0, 0.0
        controller = self.controller
        state_rate = list(dq)
        state_rate[i] = rate
        dyn = controller.model.dynamics_terms(q, state_rate, controller.load_mass_kg)
        effort = float(dyn[0][i][i]) * accel + float(dyn[1][i])
        efforts = [0.0] * NUM_JOINTS
        efforts[i] = effort
        current = float(controller.actuators.force_to_current(np.array(efforts))[i])
        limit = controller.current_limit_a
        saturated = abs(current) > limit
        if saturated:
            current = math.copysign(limit, current)
            efforts = [0.0] * NUM_JOINTS
            efforts[i] = current
            effort = float(controller.actuators.current_to_force(np.array(efforts))[i])
        return current, effort, saturated, new_rate, accel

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
        for i in range(NUM_JOINTS):
            # a joint not measured: its entries are ignored; NaN fails the comparisons too
            if present[i] and not (abs(q[i]) <= MAX_STATE_ANGLE_RAD
                                   and abs(dq[i]) <= MAX_STATE_RATE_RAD_S):
                if not (math.isfinite(q[i]) and math.isfinite(dq[i])):
                    raise ValueError('joint %d: q %r / dq %r not finite' % (i, q[i], dq[i]))
                # finite but no state of this crane (a forged sample): the law's squares
                # would overflow (MAX_STATE_ANGLE_RAD, MAX_STATE_RATE_RAD_S)
                raise ValueError('joint %d: q %r rad / dq %r rad/s beyond +-%g rad / +-%g rad/s'
                                 % (i, q[i], dq[i], MAX_STATE_ANGLE_RAD, MAX_STATE_RATE_RAD_S))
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
        self.set_feedback(present)
        if present[0]:
            self._base_position = q[0]
        if not self.started:
            self.started = True
            self._rehold = True
        if self.estop:
            self._drop_open_loop()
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
            self._drop_open_loop()       # a rate request from before the hold is not resumed
            # a target sent before the first sample may name a joint this one lacks
            self._without_feedback(moves, present=present, held=q)
            self._engage(moves)
            if moves:
                target = list(self.generator.active_target)
                for i, p in moves.items():
                    target[i] = p
                self.generator.set_target(t, target)
            self._rehold = False
        if self._released:
            self._released = False
            if self._controlled:
                # estop release rule (set_estop): g_hat back to g, held through the fade
                self.controller.reset(self.controller.g)
                self._fade_frozen = self.resume_ramp_s > 0.0
        base_closed = present[0] and self._engaged[0]
        if not base_closed:
            # not controlled: the reference follows the (last) measured angle
            self.generator.hold_joint(0, q[0])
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
                moved = max(moved, abs(ref.position[0] - self._stall_reference[0])
                            if base_closed else 0.0)
                keep = keep and moved <= self._park_band_rad and not (
                    not present[0] and self._open_loop_active())
            else:
                keep = moved <= self._stall_error_rad and self._stall_timeout_s > 0.0
            if keep:
                self._drop_open_loop()
                out = self._hold_output(t, self._stall_reason, present)
                self.last_output = out
                return out
            self.stalled = self.parked = False   # a new reference: control, faded in
        self._controlled = True
        if not base_closed:
            # base not controlled in closed loop: no error; its current below
            q[0] = ref.position[0]
        self._advance_load_mass(dt)
        # after an estop release xi is held through the fade (set_estop)
        res = self.controller.step(dt, q, dq, ref, hold_integral=self._fade_frozen)
        currents = list(res.currents_a)
        forces = list(res.forces)
        requested = list(res.forces_requested)
        saturated = list(res.saturated)
        if not base_closed:
            currents[0] = forces[0] = requested[0] = 0.0
            saturated[0] = False
            if not present[0] and self._open_loop_active():
                currents[0], forces[0], saturated[0], rate, accel = self._open_loop_current(
                    t, dt, q, dq)
                requested[0] = forces[0]
                ref = JointReference(ref.position, (rate,) + tuple(ref.velocity[1:]),
                                     (accel,) + tuple(ref.acceleration[1:]))
        reason = self._stall_tripped(t, q, res.z1, saturated) if self._stall_timeout_s > 0.0 \
            else None
        parked = False
        if reason is None and self._park_timeout_s > 0.0:
            reason = self._park_tripped(t, q, res.z1, ref, base_closed)
            parked = reason is not None
        if reason is not None:
            self._drop_open_loop()
            self.stalled = True
            self.parked = parked
            self._parked_q = tuple(q) if parked else None
            self._stall_reason = reason
            self.generator.hold(t, list(ref.position))   # drop the rest of a shaped move
            self._stall_reference = tuple(ref.position)
            self.controller.reset(self.controller.g)    # the wind-up against friction
            self._fade_frozen = False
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
                self._fade_frozen = False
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

    def _park_tripped(self, t, q, z1, ref, base_closed=False):
        """Advance the park candidate; return the hold reason when it trips, else None.

        A base in closed loop parks with the arms (its reference at rest and within the
        band too); an open-loop base that moves keeps the arms from parking.
        """
        joints = (0, 1, 2) if base_closed else (1, 2)
        at_rest = all(ref.velocity[i] == 0.0 and ref.acceleration[i] == 0.0 for i in joints)
        if self._open_loop_active():
            at_rest = False
        if not self._park_candidate.tripped(
                t, q, at_rest and max(abs(z1[i]) for i in joints) <= self._park_band_rad,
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
