"""Winch controller core (ROS-free): modes, limits, estop, staleness, soft-landing goals.

Everything that decides what the ``winch_controller`` node sends on ``io/winch_command``
lives here and in the modules it is built from, so the in-process lab and the node give
the same numbers.  The node only converts messages, owns the parameters and the timers
and calls:

* :meth:`WinchControlCore.update` on every winch feedback sample (``io/winch``): returns
  the :class:`~crane_winch.commands.WinchCommandOut` for that sample (the node stamps it
  with the sample's stamp, the plant's lockstep contract);
* :meth:`WinchControlCore.watchdog` from a slow timer: brake when the feedback is stale;
* :meth:`set_speed_reference`, :meth:`set_estop`, :meth:`check_goal`,
  :meth:`start_landing`, :meth:`cancel_landing`, :meth:`apply_settings`.

Modes (crane_msgs/WinchStatus, :mod:`crane_winch.commands`): ``brake`` (start-up
default), ``manual`` (follows the wire speed reference, positive = paying out) and
``soft_landing`` (a winch/soft_land goal, :mod:`crane_winch.landing_supervisor`, the law
of thesis §4.2).  Manual mode drives the motor voltage with
:class:`crane_winch.speed_loop.SpeedLoop` on the winch model of thesis §3.2, eq. 3.42
(``manual.command_mode: voltage``, WinchCommand.MODE_VOLTAGE) or hands the reference to
the motor controller's own speed loop (``speed``, MODE_SPEED).  The settings, their
ranges and the build of the landing law are :mod:`crane_winch.settings`.

Sign conventions: L = wire on the reel [m] (thesis symbol); message wire speeds are
positive when paying out (``wire_speed = -dL/dt``); a positive voltage reels in.

Safety behaviour (thesis silent; see README.md):

* Wire limits: the winch never pays out below L_min = ``limits.safety_wraps`` wraps on the
  empty drum, nor reels in above L_max = wire length - ``limits.top_hanging_length``.  In
  manual mode the pay-out / reel-in speed is limited to ``limits.slowdown_gain`` times the
  distance to the limit, so the winch slows down and brakes at the limit.
* ``estop`` or feedback older than ``feedback_timeout`` (node clock): brake at once and
  abort an active landing with the reason.
* Speed reference 0 (or stale for ``manual.reference_timeout``): decelerate, then brake
  once |wire speed| < ``brake.engage_speed`` or after ``brake.max_delay``.
* A rejected (non-finite, time-reversed) feedback sample is answered with the previous
  command while the last valid sample is fresh, else with the brake; it never reaches a law.
"""

import math

from crane_description.winch_model import WinchModel
from crane_winch.commands import (BRAKE, COMMAND_SPEED, COMMAND_VOLTAGE, MODE_BRAKE,
                                  MODE_MANUAL, MODE_NAMES, MODE_SOFT_LANDING, WinchCommandOut)
from crane_winch.landing_supervisor import LandingSupervisorMixin
from crane_winch.settings import (cached_parameters, check_settings, default_settings,
                                  detector_settings, landing_gains)
from crane_winch.speed_loop import SpeedLoop


class WinchControlCore(LandingSupervisorMixin):
    """Mode state machine of the winch controller (see the module docstring).

    Units: m, m/s, V, A, s.  Times: ``now_s`` is the node clock (arrival, timeouts),
    ``stamp_s`` the feedback sample time (sample periods, durations).

    :param settings: dict of settings (the node's parameters; a missing key takes its
        schema default, the lab's); invalid settings raise ValueError.
    """

    def __init__(self, settings=None):
        """Validate the settings, build the model and the speed loop; start braked."""
        merged = default_settings()
        merged.update(settings or {})
        reason = check_settings(merged)
        if reason is not None:
            raise ValueError('invalid winch controller settings: %s' % reason)
        self.settings = merged
        self._build_model()
        self.speed_loop = SpeedLoop(self.model, kp_v_per_m_s=merged['manual.kp'],
                                    ki_v_per_m=merged['manual.ki'],
                                    current_filter_s=merged['manual.current_filter'],
                                    voltage_limit_v=merged['voltage_limit'])
        self.mode = MODE_BRAKE
        self.message = 'brake: start-up'
        self.estop = False
        self.command = BRAKE
        self.speed_reference = 0.0          # manual reference [m/s], + pays out
        self.speed_reference_time = None    # node clock of the last reference [s]
        self.last_feedback_time = None      # node clock of the last valid sample [s]
        self.last_stamp = None              # stamp of the last valid sample [s]
        self.feedback = None                # dict of the last valid sample
        self.sample_period = merged['control_period']
        self.limit_active = None            # 'bottom' / 'top' / None
        self.stale = False
        self._stopping = False              # manual: decelerating before the brake
        self._stop_started = None
        self.landing = None                 # SoftLandingController while a goal runs
        self.landing_result = None          # LandingResult of the last finished goal
        self._clear_landing_state()
        self.status = {}
        self._set_status_values(None)

    def _build_model(self):
        s = self.settings
        params = cached_parameters(
            s['crane_parameters'] or s['preset'],
            overrides={'winch': {'safety_wraps': s['limits.safety_wraps'],
                                 'voltage_limit_v': s['voltage_limit']}})
        self.model = WinchModel(params)
        self.min_wire_on_reel = self.model.minimum_wire_on_reel_m
        self.max_wire_on_reel = self.model.wire_length_m - s['limits.top_hanging_length']

    def apply_settings(self, changed):
        """Apply validated changed settings (name -> value) at runtime.

        Gains and detector settings act on an active landing at once; the assumed load,
        the profile settings and the law take effect at the next goal.  Raises ValueError
        (nothing changed) if the merged settings are inconsistent.
        """
        merged = dict(self.settings)
        merged.update(changed)
        reason = check_settings(merged)
        if reason is not None:
            raise ValueError(reason)
        self.settings = merged
        if any(k in changed for k in ('limits.safety_wraps', 'limits.top_hanging_length',
                                      'voltage_limit')):
            self._build_model()
            self.speed_loop.model = self.model
        self.speed_loop.set_gains(kp_v_per_m_s=merged['manual.kp'],
                                  ki_v_per_m=merged['manual.ki'],
                                  current_filter_s=merged['manual.current_filter'],
                                  voltage_limit_v=merged['voltage_limit'])
        if self.landing is not None:
            self.landing.set_gains(**landing_gains(merged))
            self.landing.set_detector(**detector_settings(merged))
            self.landing.voltage_limit_v = merged['voltage_limit']

    def set_estop(self, active, now_s=None):
        """Engage (True) or release (False) the estop; return the command to send now."""
        active = bool(active)
        if active and not self.estop:
            self.estop = True
            self._enter_brake('estop engaged')
            if self.landing is not None:
                self._finish_landing('aborted', 'aborted: estop')
            self.speed_reference = 0.0
        elif not active and self.estop:
            self.estop = False
            self.message = 'brake: estop released'
        return self.command

    def set_speed_reference(self, speed_m_s, now_s):
        """Take a manual wire speed reference [m/s, + pays out].

        Returns None, or the reason the reference was rejected or clipped (the caller
        logs it); a non-finite reference counts as 0 (stop, then brake).
        """
        reason = None
        try:
            speed = float(speed_m_s)
        except (TypeError, ValueError):
            speed = float('nan')
        if not math.isfinite(speed):
            reason = 'speed reference %r is not finite: stopping' % (speed_m_s,)
            speed = 0.0
        limit = self.settings['manual.max_speed']
        if abs(speed) > limit:
            reason = 'speed reference %.4g m/s clipped to +-%.4g m/s' % (speed, limit)
            speed = math.copysign(limit, speed)
        self.speed_reference_time = now_s
        if self.landing is not None:
            if speed != 0.0:
                return 'soft landing active: speed reference %.4g m/s ignored' % speed
            return reason
        if self.estop:
            self.speed_reference = 0.0
            return 'estop active: speed reference ignored' if speed != 0.0 else reason
        self.speed_reference = speed
        if speed != 0.0:
            if self.mode != MODE_MANUAL:
                self.speed_loop.reset(self._initial_current())
                self.mode = MODE_MANUAL
            self.message = 'manual'
            self._stopping = False
        elif self.mode == MODE_MANUAL and not self._stopping:
            self._stopping = True
            self._stop_started = None
            self.message = 'manual: reference 0, stopping'
        return reason

    def update(self, now_s, stamp_s, wire_on_reel, wire_speed, motor_current,
               wire_tension=float('nan'), slack_wire=False, brake_engaged=False):
        """Process one io/winch sample; return the WinchCommandOut for its stamp.

        :param now_s: node clock at arrival [s]; :param stamp_s: sample stamp [s]
        :param wire_on_reel: L [m]; :param wire_speed: [m/s], + pays out
        :param motor_current: [A]; :param wire_tension: [N] or NaN (not measured)
        :raises ValueError: invalid sample (non-finite, L out of range, stamp going
            backwards); then use :meth:`command_for_rejected_sample`.
        """
        for name, value in (('stamp', stamp_s), ('wire_on_reel', wire_on_reel),
                            ('wire_speed', wire_speed), ('motor_current', motor_current)):
            if not math.isfinite(value):
                raise ValueError('%s is not finite (%r)' % (name, value))
        if not -1.0 <= wire_on_reel <= self.model.wire_length_m + 1.0:
            raise ValueError('wire_on_reel %.6g m outside [0, %g] m'
                             % (wire_on_reel, self.model.wire_length_m))
        if self.last_stamp is not None:
            if stamp_s < self.last_stamp:
                raise ValueError('stamp %.6f s is older than the previous %.6f s'
                                 % (stamp_s, self.last_stamp))
            delta = stamp_s - self.last_stamp
            if 0.0 < delta <= 10.0 * self.settings['control_period']:
                self.sample_period = delta
        dt = self.sample_period
        self.last_stamp = stamp_s
        self.last_feedback_time = now_s
        self.feedback = dict(wire_on_reel=wire_on_reel, wire_speed=wire_speed,
                             motor_current=motor_current, wire_tension=wire_tension,
                             slack_wire=bool(slack_wire), brake_engaged=bool(brake_engaged))
        if self.stale:
            self.stale = False
            if self.mode == MODE_BRAKE:
                self.message = 'brake: io/winch back'
        if self.estop:
            self.command = BRAKE
            self._set_status_values(None)
            return self.command
        if self.mode == MODE_SOFT_LANDING:
            self.command = self._landing_step(dt, stamp_s)
        elif self.mode == MODE_MANUAL:
            self.command = self._manual_step(dt, now_s)
        else:
            self.command = BRAKE
            self._set_status_values(None)
        return self.command

    def restart_source(self):
        """Take the io/winch source as started again (its stamps went back in time).

        Called by the node when the stamps jump back by more than the restart tolerance
        (:mod:`crane_common.stamps`), before it passes the first new sample to
        :meth:`update`.  The stamp bookkeeping starts over (sample period =
        ``control_period``).  A soft landing in flight is aborted with the result
        ``'aborted: io/winch source restarted ...'`` (its path, touchdown and timing are
        on the old stamps, and the wire it measured may not be the wire now); manual mode
        stops as well: the winch brakes, and the next non-zero speed reference starts
        manual mode again with a fresh speed loop.  Returns the command to send now.
        """
        reason = 'io/winch source restarted (stamps went back in time)'
        if self.landing is not None:
            self._finish_landing('aborted', 'aborted: ' + reason)
        elif self.mode != MODE_BRAKE:
            self._enter_brake(reason)
        self.last_stamp = None
        self.sample_period = self.settings['control_period']
        self.speed_loop.reset(self._initial_current())
        self._set_status_values(None)
        return self.command

    def command_for_rejected_sample(self, now_s):
        """Return the command answering a rejected sample: the last one if fresh, else brake."""
        if self.estop or self.last_feedback_time is None or \
                now_s - self.last_feedback_time > self.settings['feedback_timeout']:
            return BRAKE
        return self.command

    def watchdog(self, now_s):
        """Check staleness at node time ``now_s``; return the brake command if stale, else None.

        No feedback yet also returns the brake (the safe command to keep sending).
        """
        if self.last_feedback_time is None:
            return BRAKE
        age = now_s - self.last_feedback_time
        if age <= self.settings['feedback_timeout']:
            return None
        if not self.stale:
            self.stale = True
            reason = 'io/winch stale for %.3f s (> feedback_timeout %.3g s)' % (
                age, self.settings['feedback_timeout'])
            if self.landing is not None:
                self._finish_landing('aborted', 'aborted: ' + reason)
            self._enter_brake(reason)
        self.command = BRAKE
        return BRAKE

    def _limited_reference(self, reference, length):
        gain = self.settings['limits.slowdown_gain']
        self.limit_active = None
        if reference > 0.0:     # paying out: bottom limit
            allowed = max(0.0, (length - self.min_wire_on_reel) * gain)
            if reference > allowed:
                self.limit_active = 'bottom'
                return allowed
        elif reference < 0.0:   # reeling in: top limit
            allowed = max(0.0, (self.max_wire_on_reel - length) * gain)
            if -reference > allowed:
                self.limit_active = 'top'
                return -allowed
        return reference

    def _manual_step(self, dt, now_s):
        fb = self.feedback
        s = self.settings
        timeout = s['manual.reference_timeout']
        if (timeout > 0.0 and self.speed_reference != 0.0 and self.speed_reference_time is not None
                and now_s - self.speed_reference_time > timeout):
            self.speed_reference = 0.0
            self._stopping = True
            self._stop_started = None
            self.message = 'manual: speed reference older than %.3g s, stopping' % timeout
        reference = 0.0 if self._stopping else self.speed_reference
        reference = self._limited_reference(reference, fb['wire_on_reel'])
        if self.limit_active is not None:
            self.message = 'manual: %s wire limit (L = %.3f m), slowing down' % (
                self.limit_active, fb['wire_on_reel'])
        brake_speed = s['brake.engage_speed']
        if self._stopping or (self.limit_active is not None and abs(reference) < brake_speed):
            if self._stop_started is None:
                self._stop_started = now_s
            if abs(fb['wire_speed']) < brake_speed or \
                    now_s - self._stop_started >= s['brake.max_delay']:
                why = ('%s wire limit' % self.limit_active if self.limit_active
                       else 'speed reference 0')
                self._enter_brake(why)
                self._set_status_values(None)
                return BRAKE
        else:
            self._stop_started = None
        voltage = self.speed_loop.step(dt, reference, fb['wire_on_reel'], -fb['wire_speed'],
                                       fb['motor_current'])
        self._set_status_values(None, speed_reference=reference)
        if s['manual.command_mode'] == 'speed':
            self.status['voltage'] = 0.0
            return WinchCommandOut(COMMAND_SPEED, 0.0, reference)
        return WinchCommandOut(COMMAND_VOLTAGE, voltage, 0.0)

    def _initial_current(self):
        """Return the current [A] the speed loop's feed-forward filter starts from.

        While the brake holds the load the armature current has decayed, so the loop starts
        from the holding current of the assumed load (``load_mass``) instead of 0.
        """
        fb = self.feedback
        if fb is None:
            return 0.0
        if self.mode == MODE_BRAKE or fb['brake_engaged']:
            return self.model.holding_current(fb['wire_on_reel'], self.settings['load_mass'])
        return fb['motor_current']

    def _enter_brake(self, reason):
        self.mode = MODE_BRAKE
        self._stopping = False
        self._stop_started = None
        self.command = BRAKE
        self.message = 'brake: %s' % reason

    def _set_status_values(self, ctl, speed_reference=None, voltage=0.0):
        fb = self.feedback or {}
        length = fb.get('wire_on_reel', float('nan'))
        speed = fb.get('wire_speed', float('nan'))
        st = self.status
        st['mode'] = self.mode
        st['mode_name'] = MODE_NAMES[self.mode]
        st['wire_on_reel'] = length
        st['wire_speed'] = speed
        if ctl is not None:
            st['path_reference'] = ctl.path_m
            st['speed_reference'] = -ctl.wire_rate_reference_m_s
            st['path_error'] = ctl.path_error_m
            st['speed_error'] = -ctl.speed_error_m_s
        else:
            ref = 0.0 if speed_reference is None else speed_reference
            st['path_reference'] = length
            st['speed_reference'] = ref
            st['path_error'] = 0.0
            st['speed_error'] = speed - ref
        st['voltage'] = voltage
        st['brake'] = self.mode == MODE_BRAKE
        st['estop'] = self.estop
        st['message'] = self.message
