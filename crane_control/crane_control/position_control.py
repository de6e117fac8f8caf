"""Position control cycle of the crane lab: references + law + safety supervisor (ROS-free).

:class:`PositionControlCore` is everything the ``position_controller`` node does
except message conversion, so the in-process lab and the node give the same
numbers.  One :meth:`PositionControlCore.update` per measured sample (event
driven, the node calls it on each ``joint_states`` message):

1. Safety: :class:`crane_control.safety.SafetySupervisor` decides when the command is
   zero current (before the first sample, estop, stale input, stall guard, park rule,
   source restart), fades the currents in after a hold, cuts a current towards an
   active stop sensor to the holding current and moves the law's load mass with a
   resting load (rules and reasons in its module docstring).  The core asks it at
   every sample and applies the verdict; leaving a hold (and the very first sample)
   the core re-holds the reference at the measured position
   (:meth:`ReferenceGenerator.hold`), so the command has no step.

2. Reference (Sec. 4.1, Table 4.3): :class:`crane_control.reference.ReferenceGenerator`
   shapes position-only targets (speed / acceleration limited), follows
   position + velocity + acceleration streams, clamps to the joint limits minus a
   margin and never moves further into an active stop sensor.  The core takes targets,
   streams and open-loop rates through
   :class:`crane_control.position_references.ReferenceInputs`, which also holds the
   rules for joints without feedback (the lab's base may lack it).

3. Law: :class:`crane_control.backstepping.BacksteppingController` (eqs. 4.3-4.16
   as App. A.1, ERRATA 14-20; feed-forward per preset, ERRATA 16), currents
   limited to +-7 A.  The step ``dt`` is the time since the previous sample
   (the nominal ``control_period_s`` for the first one and after a hold),
   at most ``max_step_s``.

Units: SI, rad; times in s (sample stamps and node clock, the caller's).
"""

import math

from crane_control.backstepping import BacksteppingController
from crane_control.joint_state import MAX_STATE_ANGLE_RAD, MAX_STATE_RATE_RAD_S, NUM_JOINTS
from crane_control.open_loop import OpenLoopDrive
from crane_control.position_references import make_generator, ReferenceInputs
from crane_control.reference import JointReference
from crane_control.safety import (DEFAULT_PARK_BAND_RAD, DEFAULT_STALL_ERROR_RAD,
                                  DEFAULT_STALL_TRAVEL_RAD, HOLD_ESTOP, HOLD_STALE, positive,
                                  SafetySupervisor)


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


class _Supervised:
    """An attribute of the core kept by its :class:`SafetySupervisor` (read and set).

    ``part``: the supervisor's component that keeps it (``'load'``: :class:`LoadResting`).
    """

    def __init__(self, part=None):
        self.part = part

    def __set_name__(self, owner, name):
        self.name = name

    def _owner(self, core):
        return core.safety if self.part is None else getattr(core.safety, self.part)

    def __get__(self, core, owner=None):
        if core is None:
            return self
        return getattr(self._owner(core), self.name)

    def __set__(self, core, value):
        setattr(self._owner(core), self.name, value)


class PositionControlCore(ReferenceInputs):
    """Reference generator + law + safety supervisor (see module docstring).

    :param controller: a :class:`BacksteppingController`.
    :param generator: a :class:`ReferenceGenerator`.
    :param max_step_s: largest ``dt`` handed to the law [s] (a late sample does not
        integrate xi over the whole gap), >= control_period_s.
    :param control_period_s: nominal sample period [s]: ``dt`` of the first step and
        of the first step after a hold, > 0.
    The other parameters (``state_timeout_s``, ``resume_ramp_s``, ``stall_*``,
    ``limit_current_at_stops``, ``park_*``) are those of :class:`SafetySupervisor`
    (:attr:`safety`); its settings and states read and set as attributes of the core too
    (``core.stall_timeout_s``, ``core.estop``, ...).
    """

    estop = _Supervised()
    stale = _Supervised()
    started = _Supervised()
    stalled = _Supervised()
    parked = _Supervised()
    hold_reason = _Supervised()
    holding = _Supervised()
    control_period_s = _Supervised()
    state_timeout_s = _Supervised()
    last_valid_now_s = _Supervised()
    resume_ramp_s = _Supervised()
    stall_timeout_s = _Supervised()
    stall_travel_rad = _Supervised()
    stall_error_rad = _Supervised()
    park_timeout_s = _Supervised()
    park_band_rad = _Supervised()
    limit_current_at_stops = _Supervised()
    stop_limited_cycles = _Supervised()
    lower_stop = _Supervised()
    upper_stop = _Supervised()
    set_stop_sensors = _Supervised()
    assumed_load_mass_kg = _Supervised('load')
    load_resting = _Supervised('load')
    load_hang_confirm_s = _Supervised('load')
    load_transition_s = _Supervised('load')
    set_assumed_load_mass = _Supervised('load')
    set_load_resting = _Supervised('load')

    def __init__(self, controller, generator, state_timeout_s=0.1, control_period_s=0.01,
                 max_step_s=0.1, resume_ramp_s=0.5, stall_timeout_s=0.0,
                 stall_travel_rad=DEFAULT_STALL_TRAVEL_RAD,
                 stall_error_rad=DEFAULT_STALL_ERROR_RAD, limit_current_at_stops=True,
                 park_timeout_s=0.0, park_band_rad=DEFAULT_PARK_BAND_RAD):
        self.controller = controller
        self.generator = generator
        self.safety = SafetySupervisor(
            controller, state_timeout_s=state_timeout_s, control_period_s=control_period_s,
            resume_ramp_s=resume_ramp_s, stall_timeout_s=stall_timeout_s,
            stall_travel_rad=stall_travel_rad, stall_error_rad=stall_error_rad,
            limit_current_at_stops=limit_current_at_stops, park_timeout_s=park_timeout_s,
            park_band_rad=park_band_rad)
        self.max_step_s = positive('max_step_s', max_step_s)
        if self.max_step_s < self.control_period_s:
            raise ValueError('max_step_s (%g) must be >= control_period_s (%g)'
                             % (self.max_step_s, self.control_period_s))
        self.last_sample_s = None
        self.last_output = None
        self._rehold = True
        self._pending_target = {}
        self._resume_target = {}         # a move in flight when the data went stale
        self._base_position = None
        # joints without feedback: which joints the samples contain (None = no sample
        # yet), references refused for it, the open-loop drive; joints engaged for
        # closed-loop control
        self.feedback = None
        self.references_without_feedback = 0
        self.last_without_feedback = ''
        self.open_loop = OpenLoopDrive()
        self._engaged = [False, True, True]

    @classmethod
    def from_preset(cls, preset='lab', params=None, load_mass_kg=0.0, **settings):
        """Build the controller (``BacksteppingController.from_preset``) and the generator.

        The settings default to the position controller node's parameters of ``preset``
        (its schema, then position_controller_thesis.yaml; :func:`core_settings`); keyword
        ``settings`` (the names of :func:`core_settings`) override them.  ``params`` is a
        crane-parameter dict (``load_parameters``); default: the preset's.
        ``load_mass_kg`` is the load the controller assumes [kg].
        """
        from crane_common.parameter_schema import node_parameters
        kwargs = core_settings(node_parameters('crane_control', 'position_controller', preset))
        kwargs.update(settings)
        kwargs['load_mass_kg'] = load_mass_kg
        return cls.from_settings(preset, params, **kwargs)

    @classmethod
    def from_settings(cls, preset, params, load_mass_kg, limit_margin_rad,
                      max_joint_speed_rad_s, max_joint_acceleration_rad_s2, stream_timeout_s,
                      state_timeout_s, control_period_s, max_step_s, resume_ramp_s,
                      stall_timeout_s, stall_travel_rad, stall_error_rad,
                      limit_current_at_stops, park_timeout_s, park_band_rad,
                      **controller_kwargs):
        """Build the core from every setting (:func:`core_settings` names)."""
        controller_kwargs.setdefault('control_period_s', control_period_s)
        controller = BacksteppingController.from_preset(
            preset, load_mass_kg=load_mass_kg, params=params, **controller_kwargs)
        generator = make_generator(controller.model, limit_margin_rad, max_joint_speed_rad_s,
                                   max_joint_acceleration_rad_s2, stream_timeout_s)
        return cls(controller, generator, state_timeout_s=state_timeout_s,
                   control_period_s=control_period_s, max_step_s=max_step_s,
                   resume_ramp_s=resume_ramp_s, stall_timeout_s=stall_timeout_s,
                   stall_travel_rad=stall_travel_rad, stall_error_rad=stall_error_rad,
                   limit_current_at_stops=limit_current_at_stops,
                   park_timeout_s=park_timeout_s, park_band_rad=park_band_rad)

    # ------------------------------------------------------------------ holds
    def set_estop(self, active):
        """Engage (True) or release (False) the estop; release re-holds at the next sample.

        An estop drops a move in flight; the release rule (g_hat back to g, the fade-in
        with xi held) is :meth:`SafetySupervisor.set_estop`.
        """
        if bool(active):
            self._rehold = True
            self._resume_target = {}     # an estop drops a move in flight
        self.safety.set_estop(active)

    def restart(self):
        """Take the sample source as started again (:meth:`SafetySupervisor.restart`).

        The core drops its stamp bookkeeping, a shaped move or stream in flight and the
        targets sent for the old source; the next valid sample re-holds the reference at
        the measured position.
        """
        self.last_sample_s = None
        self._rehold = True
        self._resume_target = {}
        self._pending_target = {}
        self.safety.restart()

    def watchdog(self, now_s):
        """Check the sample age at clock time ``now_s``; return the hold reason ('' if none).

        Enters the ``'joint_states stale'`` hold (:attr:`stale`) when the last valid
        sample is older than ``state_timeout_s``; the next valid sample ends it.  A shaped
        move in flight is not dropped: after the re-hold at the measured position it is
        planned again from there, from rest, to its target (a data gap of a few periods
        in the middle of a move left the arm where the gap caught it).  An estop, a stall
        or a park does drop it (a target sent while parked or stalled is kept).
        """
        if self.safety.input_went_stale(now_s):
            self._rehold = True
            if not self.safety.estop:
                # parked or stalled: the trip dropped the move, so a move here is a
                # target sent since (it would end the park at the next sample)
                self._resume_target = self.generator.move_targets()
        return self.safety.hold_reason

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

    def _hold(self, t, reason, present, q=None):
        """Return (and keep as the last output) a zero-current hold; open-loop drive stops."""
        self.open_loop.drop()
        out = self._hold_output(t, reason, present, q)
        self.last_output = out
        return out

    def update(self, t, q, dq, present=(True,) * NUM_JOINTS, now_s=None):
        """Run one cycle on the sample ``(q, dq)`` measured at ``t`` [s].

        :param q: joint positions (3,) [rad]; ``dq`` rates (3,) [rad/s].
        :param present: per joint, True if measured; the lower and upper arm must be.
        :param now_s: clock time of arrival (for the timeout); default ``t``.
        :returns: :class:`CycleOutput` (zero currents while holding).
        :raises ValueError: NaN / Inf, wrong lengths, missing arm joints, or ``t`` not
            after the previous sample's (nothing changes).
        """
        t, q, dq, present = self._checked_sample(t, q, dq, present)
        safety = self.safety
        now_s = t if now_s is None else float(now_s)
        previous_t = self.last_sample_s
        # holding now (stale data), or the last output was a hold (an estop released
        # since: set_estop(False) cleared the reason before this sample)
        was_holding = safety.holding or (self.last_output is not None
                                         and self.last_output.holding)
        self.last_sample_s = t
        if safety.sample_arrived(now_s):
            self._rehold = True
        self.set_feedback(present)
        if present[0]:
            self._base_position = q[0]
        if safety.estop:
            return self._hold(t, HOLD_ESTOP, present, q)
        if not present[0]:
            q[0] = self._base_position if self._base_position is not None else (
                self.generator.active_target[0])
            dq[0] = 0.0
        if self._rehold:
            self._rehold_at(t, q, present)
        after_hold = previous_t is None or was_holding
        safety.resume(after_hold)
        base_closed = present[0] and self._engaged[0]
        if not base_closed:
            # not controlled: the reference follows the (last) measured angle
            self.generator.hold_joint(0, q[0])
        dt = self.control_period_s if after_hold else min(t - previous_t, self.max_step_s)
        ref = self.generator.sample(t, q, safety.lower_stop, safety.upper_stop)
        if safety.stalled and safety.stall_hold_continues(q, ref, present, base_closed,
                                                          self._open_loop_active):
            return self._hold(t, safety.hold_reason, present)
        safety.controlling()
        if not base_closed:
            # base not controlled in closed loop: no error; its current below
            q[0] = ref.position[0]
        safety.load.advance_load_mass(dt)
        # after an estop release xi is held through the fade (SafetySupervisor.set_estop)
        res = self.controller.step(dt, q, dq, ref, hold_integral=safety.integral_held)
        currents, forces, requested, saturated, ref = self._base_command(
            res, ref, t, dt, q, dq, present, base_closed)
        reason = safety.trip(t, q, res.z1, saturated, ref, base_closed, self._open_loop_active)
        if reason is not None:
            self.generator.hold(t, list(ref.position))   # drop the rest of a shaped move
            return self._hold(t, reason, present)
        stop_limited = safety.limit_at_stops(q, currents, forces, saturated)
        currents, forces = safety.fade(currents, forces)
        out = CycleOutput(
            stamp_s=t, currents_a=tuple(currents), forces=tuple(forces),
            saturated=tuple(saturated), z1=res.z1, z2=res.z2, xi=res.xi,
            gravity_estimate_m_s2=res.gravity_estimate_m_s2, reference=ref, holding=False,
            hold_reason='', present=present, integral_reset=res.integral_reset,
            forces_requested=tuple(requested), lyapunov=res.lyapunov,
            integral_frozen=res.integral_frozen, stop_limited=bool(stop_limited))
        self.last_output = out
        return out

    def _checked_sample(self, t, q, dq, present):
        """Return ``t, q, dq, present`` as float / lists / bools; ValueError if bad."""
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
        return t, q, dq, present

    def _rehold_at(self, t, q, present):
        """Re-hold the reference at the measured ``q``, then apply the moves due."""
        self.generator.hold(t, q)
        # the move a data gap interrupted, and targets sent while holding (these win)
        moves = dict(self._resume_target)
        moves.update(self._pending_target)
        self._resume_target, self._pending_target = {}, {}
        self.open_loop.drop()        # a rate request from before the hold is not resumed
        # a target sent before the first sample may name a joint this one lacks
        self._without_feedback(moves, present=present, held=q)
        self._engage(moves)
        if moves:
            target = list(self.generator.active_target)
            for i, p in moves.items():
                target[i] = p
            self.generator.set_target(t, target)
        self._rehold = False

    def _base_command(self, res, ref, t, dt, q, dq, present, base_closed):
        """Return currents, forces, requested forces, saturated (lists) and the reference.

        A base not in closed loop gets zero from the law; without feedback it is driven
        open loop (:class:`OpenLoopDrive`) while a request asks it to move, and the
        reported reference carries its shaped rate and acceleration.
        """
        currents = list(res.currents_a)
        forces = list(res.forces)
        requested = list(res.forces_requested)
        saturated = list(res.saturated)
        if not base_closed:
            currents[0] = forces[0] = requested[0] = 0.0
            saturated[0] = False
            if not present[0] and self._open_loop_active():
                currents[0], forces[0], saturated[0], rate, accel = self.open_loop.current(
                    t, dt, q, dq, self.controller, self.generator)
                requested[0] = forces[0]
                ref = JointReference(ref.position, (rate,) + tuple(ref.velocity[1:]),
                                     (accel,) + tuple(ref.acceleration[1:]))
        return currents, forces, requested, saturated, ref


def core_settings(params):
    """Return the :meth:`PositionControlCore.from_settings` keywords of node parameters.

    ``params``: the position controller node's parameters (its schema's names).
    """
    from crane_control.validators import gains_from_params
    period = params['control_period']
    return dict(
        load_mass_kg=params['load_mass'], limit_margin_rad=tuple(params['limit_margin']),
        max_joint_speed_rad_s=tuple(params['max_joint_speed']),
        max_joint_acceleration_rad_s2=tuple(params['max_joint_acceleration']),
        stream_timeout_s=params['stream_timeout'], state_timeout_s=params['state_timeout'],
        control_period_s=period, max_step_s=max(0.1, period),
        resume_ramp_s=params['resume_ramp'], stall_timeout_s=params['stall_timeout'],
        stall_travel_rad=params['stall_travel'], stall_error_rad=params['stall_error'],
        park_timeout_s=params['park_timeout'], park_band_rad=params['park_band'],
        limit_current_at_stops=params['limit_current_at_stops'],
        gains=gains_from_params(params), feedforward=params['reference_feedforward'],
        anti_windup=params['anti_windup'],
        integral_reset_on_crossing=params['integral_reset_on_crossing'],
        gain_transition_s=params['gain_transition'])
