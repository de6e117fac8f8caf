"""Safety supervisor of the position control cycle: when the command is zero current (ROS-free).

:class:`SafetySupervisor` holds the rules of the crane lab's position control that stop
or limit the law's command (our choices, the thesis is silent);
:class:`crane_control.position_control.PositionControlCore` asks it once per sample
and applies its verdict.  The holds:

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
  Otherwise an arm that friction holds short of its reference stands at full current
  while g_hat winds up; when the load is put down the friction drops with it, and the
  arm jumps up, lifts the load off and comes down on it again (16 kg lab_day).
* park rule (``park_timeout_s`` > 0; the ``lab`` default 5 s, off in ``thesis``): the
  reference at rest (zero velocity and acceleration on both arms), both arms still
  (``stall_travel_rad``) and both within ``park_band_rad`` of the reference, all for
  ``park_timeout_s`` without a break: the arms are in position, and the self-locking
  actuators hold them at zero current.  The core holds as for a stall, reason
  ``'parked ...'``, with g_hat reset to g, until the reference moves more than
  ``park_band_rad`` or an arm more than ``stall_travel_rad`` (then faded in over
  ``resume_ramp_s``).  Otherwise an arm that stiction holds does not follow the
  estimate's noise, and the integral term winds up on that noise into the standing
  arms; at the touchdown the friction drops with the load, the upper arm breaks loose
  and lifts the load off again (16 kg soft landing).  Parked, it touches down once.

Leaving a hold the core re-holds the reference at the measured position (no step of
the reference); xi is kept, except after an estop release
(:meth:`SafetySupervisor.set_estop`: g_hat back to g, held through the fade-in) and a
source restart (:meth:`SafetySupervisor.restart`).

Beside the holds it limits the command: the currents fade in after a hold
(``resume_ramp_s``), a current towards an active stop sensor is cut to the holding
current (:meth:`SafetySupervisor.limit_at_stops`), and the law's load mass follows the
slack wire of a resting load (:class:`crane_control.load_resting.LoadResting`,
:attr:`SafetySupervisor.load`).

Units: SI, rad; times in s (sample stamps and node clock, the caller's).
"""

import math

from crane_control.joint_state import JOINT_NAMES, NUM_JOINTS
from crane_control.load_resting import LoadResting

HOLD_NO_DATA = 'no joint_states yet'
HOLD_ESTOP = 'estop'
HOLD_STALE = 'joint_states stale'
HOLD_STALLED = 'stalled'
HOLD_PARKED = 'parked'

#: Constructor defaults of the stall guard and park rule, equal to the node schema's
#: (position_controller_parameters.yaml, which gives the reasons; test_safety checks it).
DEFAULT_STALL_TRAVEL_RAD = math.radians(1.0)
DEFAULT_STALL_ERROR_RAD = math.radians(0.5)
DEFAULT_PARK_BAND_RAD = math.radians(0.5)


def non_negative(name, value):
    """Return ``value`` as a float; ValueError unless finite and >= 0."""
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError('%s must be finite and >= 0, got %r' % (name, value))
    return value


def positive(name, value):
    """Return ``value`` as a float; ValueError unless finite and > 0."""
    value = float(value)
    if not value > 0.0 or math.isinf(value):
        raise ValueError('%s must be finite and > 0, got %r' % (name, value))
    return value


class SafetySupervisor:
    """Hold, fade-in, stop-sensor and load-resting rules of the control cycle (module doc).

    :param controller: the :class:`~crane_control.backstepping.BacksteppingController`
        whose g_hat the holds reset and whose load mass follows the resting load.
    :param state_timeout_s: no valid sample for longer than this -> hold [s], > 0.
    :param control_period_s: nominal sample period [s] (the fade-in step), > 0.
    :param resume_ramp_s: after a hold that interrupted control (stale data, estop) the
        currents fade in linearly over this time [s] (0 = at once): the step from zero to
        the holding current and a restarted estimator's transient do not jolt the arms.
        The fade advances by ``control_period_s`` per computed command, not by stamp
        time, so a stall or a gap right after resuming cannot skip it; not at the start.
    :param stall_timeout_s: stall guard (module docstring) after this long [s]; 0 = off.
    :param stall_travel_rad: an arm that moved less than this since the stall
        candidate began is still [rad], > 0.
    :param stall_error_rad: stall only with an arm this far off its reference; the
        stall ends when the reference moves this far [rad], > 0.
    :param limit_current_at_stops: while a joint's stop sensor is active, its current
        towards that stop is cut to the static holding current (:meth:`limit_at_stops`).
    :param park_timeout_s: park rule (module docstring) after this long [s]; 0 = off.
    :param park_band_rad: park only with both arms within this of their reference; the
        park ends when the reference moves this far, or an arm ``stall_travel_rad``
        [rad], > 0.
    """

    def __init__(self, controller, state_timeout_s=0.1, control_period_s=0.01,
                 resume_ramp_s=0.5, stall_timeout_s=0.0,
                 stall_travel_rad=DEFAULT_STALL_TRAVEL_RAD,
                 stall_error_rad=DEFAULT_STALL_ERROR_RAD, limit_current_at_stops=True,
                 park_timeout_s=0.0, park_band_rad=DEFAULT_PARK_BAND_RAD):
        self.controller = controller
        self.limit_current_at_stops = bool(limit_current_at_stops)
        self.stop_limited_cycles = 0     # cycles in which limit_at_stops cut a current
        self.state_timeout_s = positive('state_timeout_s', state_timeout_s)
        self.control_period_s = positive('control_period_s', control_period_s)
        self.resume_ramp_s = float(resume_ramp_s)
        if not (math.isfinite(self.resume_ramp_s) and self.resume_ramp_s >= 0.0):
            raise ValueError('resume_ramp_s must be finite and >= 0, got %r' % resume_ramp_s)
        self._controlled = False       # the law has computed a command since the start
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
        self.estop = False
        self.stale = False
        self.started = False
        self.last_valid_now_s = None
        self.lower_stop = (False,) * NUM_JOINTS
        self.upper_stop = (False,) * NUM_JOINTS
        self.load = LoadResting(controller)

    @property
    def stall_timeout_s(self):
        """Return the stall guard delay [s] (>= 0, 0 = off; settable)."""
        return self._stall_timeout_s

    @stall_timeout_s.setter
    def stall_timeout_s(self, value):
        self._stall_timeout_s = non_negative('stall_timeout_s', value)

    @property
    def stall_travel_rad(self):
        """Return the arm travel below which the stall guard counts an arm as still [rad]."""
        return self._stall_travel_rad

    @stall_travel_rad.setter
    def stall_travel_rad(self, value):
        self._stall_travel_rad = positive('stall_travel_rad', value)

    @property
    def stall_error_rad(self):
        """Return the reference error a stall needs, and the motion that ends it [rad]."""
        return self._stall_error_rad

    @stall_error_rad.setter
    def stall_error_rad(self, value):
        self._stall_error_rad = positive('stall_error_rad', value)

    @property
    def park_timeout_s(self):
        """Return the park rule's delay [s] (>= 0, 0 = off; settable)."""
        return self._park_timeout_s

    @park_timeout_s.setter
    def park_timeout_s(self, value):
        self._park_timeout_s = non_negative('park_timeout_s', value)

    @property
    def park_band_rad(self):
        """Return the reference error within which the arms may park [rad]."""
        return self._park_band_rad

    @park_band_rad.setter
    def park_band_rad(self, value):
        self._park_band_rad = positive('park_band_rad', value)

    # ------------------------------------------------------------------ holds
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

    @property
    def integral_held(self):
        """Return True while xi is held through the fade-in after an estop release."""
        return self._fade_frozen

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
        if not active and self.estop:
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
        self.last_valid_now_s = None
        self.stalled = self.parked = False
        self._stall_candidate = _StillTimer()
        self._park_candidate = _StillTimer()
        self.load.restart()
        self.controller.reset(self.controller.g)
        self._released = True        # and the estop release rule: xi held through the fade

    def set_stop_sensors(self, lower_active, upper_active):
        """Set the stop-sensor states per joint (3 bools each, True = active)."""
        lower = tuple(bool(v) for v in lower_active)
        upper = tuple(bool(v) for v in upper_active)
        if len(lower) != NUM_JOINTS or len(upper) != NUM_JOINTS:
            raise ValueError('stop sensor states need 3 entries each')
        self.lower_stop, self.upper_stop = lower, upper

    def input_went_stale(self, now_s):
        """Enter the ``'joint_states stale'`` hold if the last valid sample is too old.

        True when it entered the hold at clock time ``now_s``: the last valid sample is
        older than ``state_timeout_s``; the next valid sample ends it
        (:meth:`sample_arrived`).
        """
        if (self.started and not self.stale and self.last_valid_now_s is not None
                and float(now_s) - self.last_valid_now_s > self.state_timeout_s):
            self.stale = True
            return True
        return False

    def sample_arrived(self, now_s):
        """Take a valid sample at clock time ``now_s``; return True if it is the first one."""
        self.last_valid_now_s = now_s
        self.stale = False
        first = not self.started
        self.started = True
        return first

    def resume(self, after_hold):
        """Apply the estop release rule and start the fade-in; the law runs in this cycle.

        ``after_hold``: the previous output was a hold (or there was none), so the
        currents fade in from zero (if the law has controlled before).
        """
        if self._released:
            self._released = False
            if self._controlled:
                # estop release rule (set_estop): g_hat back to g, held through the fade
                self.controller.reset(self.controller.g)
                self._fade_frozen = self.resume_ramp_s > 0.0
        if after_hold and self._controlled and self.resume_ramp_s > 0.0:
            self._resume_weight = 0.0

    def stall_hold_continues(self, q, ref, present, base_closed, open_loop_active):
        """While stalled or parked: True if the hold goes on at this sample, else end it.

        A stall ends when the reference moves more than ``stall_error_rad``; a park when
        it moves more than ``park_band_rad``, an arm more than ``stall_travel_rad`` or an
        open-loop base (``open_loop_active()``, base not measured) starts to move.
        """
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
                not present[0] and open_loop_active())
        else:
            keep = moved <= self._stall_error_rad and self._stall_timeout_s > 0.0
        if not keep:
            self.stalled = self.parked = False   # a new reference: control, faded in
        return keep

    def controlling(self):
        """Note that the law computes a command in this cycle (a later hold fades in)."""
        self._controlled = True

    def trip(self, t, q, z1, saturated, ref, base_closed, open_loop_active):
        """Run the stall guard, then the park rule; on a trip enter the hold.

        Returns the hold reason, or None.  Entering it resets g_hat to g (the wind-up
        against friction) and ends the integral hold of a fade; the caller drops the
        rest of a shaped move (the reference is held at ``ref.position``).
        """
        reason = self._stall_tripped(t, q, z1, saturated) if self._stall_timeout_s > 0.0 \
            else None
        parked = False
        if reason is None and self._park_timeout_s > 0.0:
            reason = self._park_tripped(t, q, z1, ref, base_closed, open_loop_active)
            parked = reason is not None
        if reason is None:
            return None
        self.stalled = True
        self.parked = parked
        self._parked_q = tuple(q) if parked else None
        self._stall_reason = reason
        self._stall_reference = tuple(ref.position)
        self.controller.reset(self.controller.g)    # the wind-up against friction
        self._fade_frozen = False
        return reason

    def fade(self, currents, forces):
        """Return the currents and forces scaled by the fade-in weight (lists of 3)."""
        if self._resume_weight is None:
            return currents, forces
        weight = self._resume_weight + self.control_period_s / max(
            self.resume_ramp_s, self.control_period_s)
        self._resume_weight = weight
        if weight >= 1.0:
            self._resume_weight = None
            self._fade_frozen = False
            return currents, forces
        return [c * weight for c in currents], [f * weight for f in forces]

    def limit_at_stops(self, q, currents, forces, saturated):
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
        if not (self.limit_current_at_stops and (any(self.lower_stop) or any(self.upper_stop))):
            return False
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

    def _park_tripped(self, t, q, z1, ref, base_closed, open_loop_active):
        """Advance the park candidate; return the hold reason when it trips, else None.

        A base in closed loop parks with the arms (its reference at rest and within the
        band too); an open-loop base that moves keeps the arms from parking.
        """
        joints = (0, 1, 2) if base_closed else (1, 2)
        at_rest = all(ref.velocity[i] == 0.0 and ref.acceleration[i] == 0.0 for i in joints)
        if open_loop_active():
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
