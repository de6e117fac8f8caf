"""Soft-landing goals of the winch controller: start, supervise, touchdown, cancel, result.

The law itself is :class:`crane_winch.soft_landing.SoftLandingController` (thesis §4.2,
eqs. 4.21-4.36, ERRATA 36-44): path L_d(s) = L_0 - s (eq. 4.21), arctan speed profile
(eq. 4.22), three-step backstepping on the winch model (§3.2, eq. 3.42; 'derived' law in
the lab preset, the appendix law in the thesis preset, ERRATA 41), voltage limited to
+-24 V (§4.2.5).  This module is what the thesis leaves to the operator (README.md):

* **Goal check**: the distance must be > 0 and leave the safety wraps (plus the
  overrun) on the drum; no goal while another runs, under estop or on stale feedback.
* **Touchdown** (slack-wire detection): the feedback's ``slack_wire`` flag rising during
  the landing (after a taut wire was seen), or the law's tension-based detector.  After
  the slack flag the winch pays out ``touchdown.landing_slack`` at the touchdown speed
  with the speed loop (so that the unloaded crane tip cannot lift the load again), then
  brakes; the result reports the wire speed of the last sample with a taut wire.
* **Cancel**: decelerate at ``stop_deceleration`` with the speed loop, then brake.
* **Abort**: the bottom wire limit, estop, stale or restarted feedback
  (:class:`crane_winch.winch_control.WinchControlCore` calls :meth:`_finish_landing`).
* **End of path** without touchdown: the law's brake request, or ``path_end_timeout``
  after s2.

Units: m, m/s, V, A, s; ``stamp_s`` is the feedback sample time.
"""

import math

from crane_winch.commands import BRAKE, COMMAND_VOLTAGE, MODE_SOFT_LANDING, WinchCommandOut
from crane_winch.settings import make_landing_controller


class LandingResult:
    """Outcome of one soft landing (the fields of SoftLand.Result) and its terminal state.

    ``state`` is ``'succeeded'``, ``'aborted'`` or ``'canceled'``.
    """

    __slots__ = ('state', 'success', 'landed', 'touchdown_speed', 'duration',
                 'distance_lowered', 'max_path_error', 'max_speed_error', 'message')

    def __init__(self, **fields):
        """Set the fields (defaults: not successful, zeros, empty message)."""
        self.state = 'aborted'
        self.success = False
        self.landed = False
        self.touchdown_speed = 0.0
        self.duration = 0.0
        self.distance_lowered = 0.0
        self.max_path_error = 0.0
        self.max_speed_error = 0.0
        self.message = ''
        for key, value in fields.items():
            setattr(self, key, value)

    def as_dict(self):
        """Return the SoftLand.Result fields as a dict."""
        return {k: getattr(self, k) for k in self.__slots__ if k != 'state'}


class LandingSupervisorMixin:
    """The soft-landing goal part of :class:`crane_winch.winch_control.WinchControlCore`.

    Uses the core's ``feedback``, ``settings``, ``model``, ``speed_loop``, ``mode``,
    ``message``, ``status``, ``estop``, ``stale``, ``last_stamp`` and the wire limits, and
    its ``_enter_brake``, ``_initial_current`` and ``_set_status_values``.
    """

    def check_goal(self, distance, max_speed=0.0, profile_a1=0.0, profile_a2=0.0,
                   profile_a3=0.0, now_s=None):
        """Return None if a SoftLand goal can start now, else the reason it is rejected.

        0 in a profile field means the node's parameter.  The distance must be > 0 and
        leave at least the safety wraps (plus the overrun) on the reel.
        """
        values = dict(distance=distance, max_speed=max_speed, profile_a1=profile_a1,
                      profile_a2=profile_a2, profile_a3=profile_a3)
        for name, value in values.items():
            try:
                ok = math.isfinite(float(value))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                return '%s must be finite, got %r' % (name, value)
        if not distance > 0.0:
            return 'distance must be > 0 m, got %r' % (distance,)
        if max_speed < 0.0:
            return 'max_speed must be >= 0 m/s (0 = parameter), got %r' % (max_speed,)
        if self.landing is not None:
            return 'a soft landing is already running'
        if self.estop:
            return 'estop active'
        if self.feedback is None:
            return 'no io/winch feedback yet'
        if self.stale or (now_s is not None and
                          now_s - self.last_feedback_time > self.settings['feedback_timeout']):
            return 'io/winch feedback stale'
        length = self.feedback['wire_on_reel']
        room = length - self.min_wire_on_reel - self.settings['touchdown.overrun']
        if distance > room:
            return ('distance %.4g m beyond the wire: at most %.4g m can be paid out from '
                    'L = %.4g m keeping %g wraps (%.3f m) and the %.3g m overrun'
                    % (distance, max(room, 0.0), length, self.settings['limits.safety_wraps'],
                       self.min_wire_on_reel, self.settings['touchdown.overrun']))
        try:
            controller = self._goal_controller(distance, max_speed, profile_a1, profile_a2,
                                               profile_a3)
            controller.reset(length, max(self.feedback['wire_speed'], 0.0), distance)
        except ValueError as error:
            return str(error)
        return None

    def _goal_controller(self, distance, max_speed, a1, a2, a3):
        return make_landing_controller(
            self.model, self.settings, distance_m=float(distance),
            u_max=float(max_speed) or None, a1=float(a1) or None, a2=float(a2) or None,
            a3=float(a3) or None)

    def start_landing(self, distance, max_speed=0.0, profile_a1=0.0, profile_a2=0.0,
                      profile_a3=0.0, now_s=None):
        """Start a soft landing from the last sample; return None or the reason it cannot."""
        reason = self.check_goal(distance, max_speed, profile_a1, profile_a2, profile_a3,
                                 now_s)
        if reason is not None:
            return reason
        fb = self.feedback
        controller = self._goal_controller(distance, max_speed, profile_a1, profile_a2,
                                           profile_a3)
        controller.reset(fb['wire_on_reel'], max(fb['wire_speed'], 0.0), float(distance))
        self._clear_landing_state()
        self.landing = controller
        self.landing_result = None
        self.landing_distance = float(distance)
        self._start_length = fb['wire_on_reel']
        self._slack_at_start = bool(fb['slack_wire'])
        self._taut_speed = fb['wire_speed']
        self.mode = MODE_SOFT_LANDING
        self.message = 'soft_landing: lowering %.3f m at up to %.3g m/s' % (
            float(distance), controller.profile.u_max)
        return None

    def cancel_landing(self):
        """Request a controlled stop of the active landing (decelerate, then brake)."""
        if self.landing is not None and not self._canceling:
            self._canceling = True
            self._cancel_speed = self.feedback['wire_speed'] if self.feedback else 0.0
            self.speed_loop.reset(self._initial_current())
            self.message = 'soft_landing: canceling, decelerating'

    @property
    def landing_active(self):
        """Return True while a soft-landing goal runs (including its cancel deceleration)."""
        return self.landing is not None

    def landing_feedback(self):
        """Return the SoftLand.Feedback fields of the active landing as a dict."""
        st = self.status
        return dict(wire_on_reel=st['wire_on_reel'], wire_speed=st['wire_speed'],
                    path_parameter=self.landing.s if self.landing is not None else 0.0,
                    path_reference=st['path_reference'], speed_reference=st['speed_reference'],
                    path_error=st['path_error'], speed_error=st['speed_error'],
                    voltage=st['voltage'])

    def _clear_landing_state(self):
        self.landing_distance = 0.0
        self._start_stamp = None
        self._start_length = 0.0
        self._slack_at_start = False
        self._seen_taut = False
        self._taut_speed = 0.0
        self._canceling = False
        self._cancel_speed = 0.0
        self._cancel_started = None
        self._path_end_stamp = None
        self._touchdown_stamp = None
        self._touchdown_speed = None
        self._slack_target = None
        self._max_path_error = 0.0
        self._max_speed_error = 0.0

    def _landing_step(self, dt, stamp_s):
        fb = self.feedback
        ctl = self.landing
        s = self.settings
        length, speed = fb['wire_on_reel'], fb['wire_speed']
        if self._start_stamp is None:
            self._start_stamp = stamp_s
        if length < self.min_wire_on_reel - 1e-9:
            return self._finish_landing('aborted', 'aborted: bottom wire limit reached (L = '
                                        '%.3f m < %.3f m)' % (length, self.min_wire_on_reel))
        if self._canceling:
            return self._cancel_step(dt, stamp_s)
        if self._slack_target is not None:
            return self._slack_step(dt, stamp_s)
        slack = fb['slack_wire']
        if not slack:
            self._seen_taut = True
        elif (s['touchdown.use_slack_flag'] and self._seen_taut and self._touchdown_stamp is None):
            # the feedback says the load no longer pulls: pay out landing_slack at the
            # touchdown speed (so that the unloaded crane tip cannot lift the load again),
            # then brake
            self._touchdown_stamp = stamp_s
            self._touchdown_speed = self._taut_speed
            self._slack_target = length - s['touchdown.landing_slack']
            self.speed_loop.reset(fb['motor_current'])
            self.message = 'soft_landing: touchdown at %.4f m/s (slack wire)' % (
                self._touchdown_speed)
            return self._slack_step(dt, stamp_s)
        voltage = ctl.step(dt, length, -speed, fb['motor_current'])
        if ctl.touchdown_detected and self._touchdown_stamp is None:
            self._touchdown_stamp = stamp_s
            self._touchdown_speed = self._taut_speed
            self.message = 'soft_landing: touchdown detected at %.4f m/s' % self._touchdown_speed
        if self._touchdown_stamp is None and ctl.phase in ('lowering', 'final'):
            self._max_path_error = max(self._max_path_error, abs(ctl.path_error_m))
            self._max_speed_error = max(self._max_speed_error, abs(ctl.speed_error_m_s))
        if self._path_end_stamp is None and ctl.s >= ctl.profile.s_end - 1e-12:
            self._path_end_stamp = stamp_s
        if not slack and not ctl.touchdown_detected:
            self._taut_speed = speed
        self._set_status_values(ctl, voltage=voltage)
        if ctl.brake_requested:
            if ctl.touchdown_detected:
                return self._finish_landing(
                    'succeeded', 'touchdown at %.4f m/s (tension detector)'
                    % self._touchdown_speed, landed=True)
            return self._finish_landing('succeeded', 'end of path reached without touchdown')
        if self._path_end_stamp is not None and \
                stamp_s - self._path_end_stamp >= s['path_end_timeout']:
            return self._finish_landing('succeeded', 'end of path reached without touchdown '
                                        '(%.3g s after s2)' % s['path_end_timeout'])
        return WinchCommandOut(COMMAND_VOLTAGE, voltage, 0.0)

    def _slack_step(self, dt, stamp_s):
        fb = self.feedback
        s = self.settings
        speed = max(self.landing.profile.end_speed, 1e-3)
        limit_s = s['touchdown.landing_slack'] / speed + s['brake.max_delay']
        if fb['wire_on_reel'] <= self._slack_target or stamp_s - self._touchdown_stamp > limit_s:
            return self._finish_landing('succeeded', 'touchdown at %.4f m/s (slack wire)'
                                        % self._touchdown_speed, landed=True)
        voltage = self.speed_loop.step(dt, speed, fb['wire_on_reel'], -fb['wire_speed'],
                                       fb['motor_current'])
        self._set_status_values(None, speed_reference=speed, voltage=voltage)
        self.status['mode'] = MODE_SOFT_LANDING
        return WinchCommandOut(COMMAND_VOLTAGE, voltage, 0.0)

    def _cancel_step(self, dt, stamp_s):
        fb = self.feedback
        s = self.settings
        if self._cancel_started is None:
            self._cancel_started = stamp_s
        elapsed = stamp_s - self._cancel_started
        ramp = max(0.0, abs(self._cancel_speed) - s['stop_deceleration'] * elapsed)
        reference = math.copysign(ramp, self._cancel_speed)
        if (ramp == 0.0 and abs(fb['wire_speed']) < s['brake.engage_speed']) or \
                elapsed >= abs(self._cancel_speed) / s['stop_deceleration'] + s['brake.max_delay']:
            return self._finish_landing('canceled', 'canceled: decelerated and braked')
        voltage = self.speed_loop.step(dt, reference, fb['wire_on_reel'], -fb['wire_speed'],
                                       fb['motor_current'])
        self._set_status_values(None, speed_reference=reference, voltage=voltage)
        self.status['mode'] = MODE_SOFT_LANDING
        return WinchCommandOut(COMMAND_VOLTAGE, voltage, 0.0)

    def _finish_landing(self, state, message, landed=False):
        fb = self.feedback
        end_stamp = self._touchdown_stamp or self._path_end_stamp or self.last_stamp
        duration = 0.0
        if self._start_stamp is not None and end_stamp is not None:
            duration = max(0.0, end_stamp - self._start_stamp)
        lowered = (self._start_length - fb['wire_on_reel']) if fb else 0.0
        self.landing_result = LandingResult(
            state=state, success=state == 'succeeded', landed=bool(landed),
            touchdown_speed=float(self._touchdown_speed) if landed else 0.0,
            duration=float(duration), distance_lowered=float(lowered),
            max_path_error=float(self._max_path_error),
            max_speed_error=float(self._max_speed_error), message=message)
        self.landing = None
        self._enter_brake(message)
        self._set_status_values(None)
        return BRAKE

    def pop_landing_result(self):
        """Return the LandingResult of the goal that just finished (once), else None."""
        result, self.landing_result = self.landing_result, None
        return result
