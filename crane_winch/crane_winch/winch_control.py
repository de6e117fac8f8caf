"""Winch controller core (ROS-free): modes, limits, estop, staleness, soft-landing goals.

Everything that decides what the ``winch_controller`` node sends on ``io/winch_command``
lives here, so the in-process lab and the node give the same numbers.  The node only
converts messages, owns the parameters and the timers and calls:

* :meth:`WinchControlCore.update` on every winch feedback sample (``io/winch``): returns
  the :class:`WinchCommandOut` for that sample (the node stamps it with the sample's
  stamp, the plant's lockstep contract);
* :meth:`WinchControlCore.watchdog` from a slow timer: brake when the feedback is stale;
* :meth:`set_speed_reference`, :meth:`set_estop`, :meth:`check_goal`,
  :meth:`start_landing`, :meth:`cancel_landing`, :meth:`apply_settings`.

Modes (crane_msgs/WinchStatus): ``brake`` (start-up default), ``manual`` (follows the
wire speed reference, positive = paying out) and ``soft_landing`` (a winch/soft_land
goal).  Manual mode drives the motor voltage with :class:`crane_winch.speed_loop.SpeedLoop`
(``manual.command_mode: voltage``, WinchCommand.MODE_VOLTAGE) or hands the reference to
the motor controller's own speed loop (``speed``, MODE_SPEED).  The soft landing is
:class:`crane_winch.soft_landing.SoftLandingController` (thesis Sec. 4.2, eqs. 4.21-4.36,
ERRATA 36-44): path L_d(s) = L_0 - s (eq. 4.21), arctan profile (eq. 4.22), three-step
backstepping ('derived' law in the lab preset, the appendix law in the thesis preset,
ERRATA 41), voltage limited to +-24 V.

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
* Cancel of a landing: decelerate at ``stop_deceleration`` with the speed loop, then brake.
* Touchdown: the feedback's ``slack_wire`` flag rising during the landing, or the soft-landing
  core's tension-based detector: the winch pays out ``touchdown.landing_slack`` (30 mm) of
  slack at the touchdown speed, stops and brakes; the result reports the wire speed of the
  last sample with a taut wire.
* A rejected (non-finite, time-reversed) feedback sample is answered with the previous
  command while the last valid sample is fresh, else with the brake; it never reaches a law.
"""

import copy
import math
import os

from crane_common.stamps import DEFAULT_RESTART_TOLERANCE_S
from crane_description.parameters import (default_load_mass, default_parameter_file,
                                          load_parameters)
from crane_description.winch_model import WinchModel
from crane_winch.soft_landing import LAWS, CURRENT_LOOPS, SoftLandingController
from crane_winch.speed_loop import SpeedLoop
from crane_winch.speed_profile import ENDS

_PARAMETER_CACHE = {}


def _parameters(source, overrides=None):
    """Return the parameters of ``source`` with ``overrides``, parsed once per file version.

    Parsing crane.yaml takes ~70 ms (pure-Python YAML) and the core needs it at every
    construction and settings check; the memo is keyed by the source, the overrides and
    the modification times of crane.yaml and of a source file, and hands out deep copies.
    """
    files = [default_parameter_file()]
    if os.path.isfile(source):
        files.append(source)
    key = (source, repr(overrides), tuple(os.stat(f).st_mtime_ns for f in files))
    params = _PARAMETER_CACHE.get(key)
    if params is None:
        params = _PARAMETER_CACHE[key] = load_parameters(source, overrides=overrides)
    return copy.deepcopy(params)


#: WinchStatus modes
MODE_BRAKE, MODE_MANUAL, MODE_SOFT_LANDING = 0, 1, 2
MODE_NAMES = {MODE_BRAKE: 'brake', MODE_MANUAL: 'manual', MODE_SOFT_LANDING: 'soft_landing'}
#: WinchCommand modes
COMMAND_BRAKE, COMMAND_VOLTAGE, COMMAND_SPEED = 0, 1, 2
MANUAL_COMMAND_MODES = ('voltage', 'speed')
PRESETS = ('lab', 'thesis')


class WinchCommandOut:
    """One io/winch_command: ``mode`` (COMMAND_*), ``voltage`` [V], ``speed`` [m/s, + pays out]."""

    __slots__ = ('mode', 'voltage', 'speed')

    def __init__(self, mode=COMMAND_BRAKE, voltage=0.0, speed=0.0):
        """Store the fields."""
        self.mode = mode
        self.voltage = voltage
        self.speed = speed

    def __repr__(self):
        """Return a readable form."""
        return 'WinchCommandOut(mode=%d, voltage=%.4g, speed=%.4g)' % (
            self.mode, self.voltage, self.speed)


BRAKE = WinchCommandOut(COMMAND_BRAKE, 0.0, 0.0)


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


def default_settings(preset='lab'):
    """Return the parameter defaults of the node for ``preset`` (name -> value).

    The lab values equal crane_bringup/config/winch_controller.yaml; the thesis values
    equal its block in crane_bringup/config/presets/thesis.yaml (ERRATA D decision table:
    appendix law, u_max 0.5 m/s, A.5 ends and derivatives, no touchdown detection, 16 kg).
    """
    if preset not in PRESETS:
        raise ValueError("preset must be 'lab' or 'thesis', got %r" % (preset,))
    thesis = preset == 'thesis'
    return {
        'preset': preset,
        'crane_parameters': '',
        'load_mass': default_load_mass(preset),   # the plant's and position controller's too
        'manual.command_mode': 'voltage',
        'manual.max_speed': 0.15,
        'manual.reference_timeout': 0.5,
        'manual.kp': 20.0,
        'manual.ki': 200.0,
        'manual.current_filter': 0.01,
        'brake.engage_speed': 0.005,
        'brake.max_delay': 0.3,
        'stop_deceleration': 0.5,
        'feedback_timeout': 0.1,
        'restart_tolerance': DEFAULT_RESTART_TOLERANCE_S,
        'watchdog_frequency': 20.0,
        'control_period': 0.01,
        'feedback_period': 0.05,
        'limits.safety_wraps': 3.0,
        'limits.top_hanging_length': 0.2,
        'limits.slowdown_gain': 2.0,
        'voltage_limit': 24.0,
        'soft_landing_law': 'thesis' if thesis else 'derived',
        'soft_landing.current_loop': 'zoh',
        'gains.p1': 0.01,
        'gains.p2': 0.1,
        'gains.p3': 0.0001,
        'gains.a1': -50.0,
        'gains.a2': -5.0,
        'gains.a3': -5000.0,
        'profile.max_speed': 0.5 if thesis else 0.1,
        'profile.a1': 0.01,
        'profile.a2': 0.01,
        'profile.a3': 0.2,
        'profile.f': 0.8,
        'profile.touchdown_speed': 0.01,
        'profile.ends': 'thesis' if thesis else 'lab',
        'profile.thesis_derivatives': thesis,
        'touchdown.detector': not thesis,
        'touchdown.use_slack_flag': True,
        'touchdown.fraction': 0.5,
        'touchdown.arm_fraction': 0.7,
        'touchdown.confirm_time': 0.02,
        'touchdown.filter_time': 0.005,
        'touchdown.min_tension': 10.0,
        'touchdown.overrun': 0.05,
        'touchdown.landing_slack': 0.03,
        'touchdown.brake_speed': 0.002,
        'path_end_timeout': 10.0,
    }


def _choice(options):
    def check(value):
        if value not in options:
            return 'must be one of %s, got %r' % (', '.join(options), value)
        return None
    return check


#: name -> (low, high, check, meaning [unit]) of every setting (the node's ParameterSpecs)
SETTING_RULES = {
    'preset': (None, None, _choice(PRESETS), "physical parameter preset and defaults, 'lab' "
               "or 'thesis' (ERRATA.md) [-]"),
    'crane_parameters': (None, None, None, "crane-parameter YAML overriding the preset "
                         "('' = the preset) [path]"),
    'load_mass': (0.0, 200.0, None, 'load mass the controller assumes [kg]'),
    'manual.command_mode': (None, None, _choice(MANUAL_COMMAND_MODES),
                            "manual mode output: 'voltage' (SpeedLoop -> MODE_VOLTAGE) or "
                            "'speed' (motor controller speed mode, MODE_SPEED) [-]"),
    'manual.max_speed': (1e-3, 10.0, None, 'largest |speed reference| followed, larger '
                         'values are clipped [m/s]'),
    'manual.reference_timeout': (0.0, 3600.0, None, 'speed reference older than this is '
                                 'taken as 0 (0 = never) [s]'),
    'manual.kp': (0.0, 1e4, None, 'speed loop proportional gain [V/(m/s)]'),
    'manual.ki': (0.0, 1e6, None, 'speed loop integral gain [V/m]'),
    'manual.current_filter': (1e-5, 10.0, None, 'speed loop current feed-forward filter '
                              'time constant [s]'),
    'brake.engage_speed': (1e-5, 1.0, None, 'the brake engages when stopping once |wire '
                           'speed| is below this [m/s]'),
    'brake.max_delay': (0.0, 10.0, None, 'longest deceleration before the brake engages '
                        'anyway [s]'),
    'stop_deceleration': (1e-3, 100.0, None, 'deceleration of a canceled landing [m/s^2]'),
    'feedback_timeout': (1e-3, 60.0, None, 'io/winch older than this (node clock) -> brake '
                         '[s]'),
    'restart_tolerance': (0.0, 3600.0, None, 'an io/winch stamp further back than this before '
                          'the last one is a restart of the source (a replay played again, a '
                          'driver restarted): logged once, a landing aborted, the winch braked, '
                          'the new samples used; one less far back is out of order (rejected, '
                          'counted) [s]'),
    'watchdog_frequency': (0.1, 1000.0, None, 'rate of the stale-feedback watchdog [Hz]'),
    'control_period': (1e-5, 1.0, None, 'nominal io/winch period, used when the stamps do '
                       'not give one [s]'),
    'feedback_period': (1e-3, 0.1, None, 'period of the soft-land action feedback (>= 10 '
                        'Hz) [s]'),
    'limits.safety_wraps': (0.0, 1000.0, None, 'wraps that always stay on the drum (bottom '
                            'limit; crane.yaml winch.safety_wraps) [wraps]'),
    'limits.top_hanging_length': (0.0, 1000.0, None, 'top limit: wire that always hangs '
                                  'below the tip, wire length - L_max [m]'),
    'limits.slowdown_gain': (0.01, 1000.0, None, 'manual speed limit near a wire limit, '
                             'per metre to the limit [1/s]'),
    'voltage_limit': (0.1, 24.0, None, 'motor voltage limit of the laws (Sec. 4.2.5: '
                      '+-24 V) [V]'),
    'soft_landing_law': (None, None, _choice(LAWS), "'derived' (correct, lab) or 'thesis' "
                         "(appendix A.3 law), ERRATA 41 [-]"),
    'soft_landing.current_loop': (None, None, _choice(CURRENT_LOOPS),
                                  "step 3 of the law: 'zoh' (sampled) or 'continuous' "
                                  "(eq. 4.36 verbatim) [-]"),
    'gains.p1': (1e-12, 1e12, None, 'Lyapunov weight p1 (Table 4.5), > 0 [-]'),
    'gains.p2': (1e-12, 1e12, None, 'Lyapunov weight p2 (Table 4.5), > 0 [-]'),
    'gains.p3': (1e-12, 1e12, None, 'Lyapunov weight p3 (Table 4.5), > 0 [-]'),
    'gains.a1': (-1e9, -1e-12, None, 'backstepping gain a1 (Table 4.5, ERRATA 20), < 0 [1/s]'),
    'gains.a2': (-1e9, -1e-12, None, 'backstepping gain a2 (Table 4.5), < 0 [1/s]'),
    'gains.a3': (-1e9, -1e-12, None, 'backstepping gain a3 (Table 4.5), < 0 [1/s]'),
    'profile.max_speed': (1e-4, 10.0, None, 'u_max of the speed profile (Table 4.4 / A.4) '
                          '[m/s]'),
    'profile.a1': (-100.0, 100.0, None, 'profile shape a1 (Table 4.4, ERRATA 37) [m]'),
    'profile.a2': (1e-6, 100.0, None, 'profile shape a2 (Table 4.4), > 0 [m]'),
    'profile.a3': (-100.0, 100.0, None, 'profile shape a3 (Table 4.4) [m]'),
    'profile.f': (1e-6, 1.0 - 1e-6, None, 'branch-switch fraction f, 0 < f < 1 (eq. 4.22; '
                  "'thesis' ends only) [-]"),
    'profile.touchdown_speed': (1e-5, 10.0, None, "end speed of the profile, 'lab' ends "
                                '(ERRATA 39, 44) [m/s]'),
    'profile.ends': (None, None, _choice(ENDS), "'lab' (from the current speed to the "
                     "touchdown speed) or 'thesis' (A.5), ERRATA 39/44 [-]"),
    'profile.thesis_derivatives': (None, None, None, "use A.5's derivative formulas "
                                   '(ERRATA 38) [bool]'),
    'touchdown.detector': (None, None, None, 'tension-based touchdown detector of the '
                           'soft-landing core [bool]'),
    'touchdown.use_slack_flag': (None, None, None, 'io/winch slack_wire rising = touchdown '
                                 '[bool]'),
    'touchdown.fraction': (1e-6, 1.0 - 1e-6, None, 'touchdown when the tension estimate < '
                           'fraction m g [-]'),
    'touchdown.arm_fraction': (1e-6, 1.0, None, 'detector arms once the estimate > '
                               'fraction m g [-]'),
    'touchdown.confirm_time': (0.0, 10.0, None, 'time below the threshold before '
                               'touchdown [s]'),
    'touchdown.filter_time': (1e-5, 10.0, None, 'tension-estimate filter time constant [s]'),
    'touchdown.min_tension': (0.0, 1e5, None, 'detector off for an assumed weight below '
                              'this [N]'),
    'touchdown.overrun': (0.0, 10.0, None, "wire paid out past the path end waiting for "
                          "touchdown ('lab' ends) [m]"),
    'touchdown.landing_slack': (0.0, 1.0, None, 'slack paid out after a detected touchdown '
                                '[m]'),
    'touchdown.brake_speed': (1e-5, 1.0, None, 'landed: brake once |wire speed| is below '
                              'this [m/s]'),
    'path_end_timeout': (0.0, 3600.0, None, 'brake this long after the path end s2 if the '
                         'core has not stopped (thesis ends keep feeding v(s2)) [s]'),
}


def check_settings(settings):
    """Return None if ``settings`` (a full dict) is consistent, else the reason.

    Per-key ranges are checked by :data:`SETTING_RULES`; this checks what involves
    several keys by building a trial soft-landing controller (ERRATA 20, 37-39).
    """
    for key, (low, high, check, _) in SETTING_RULES.items():
        if key not in settings:
            return 'missing setting %s' % key
        value = settings[key]
        if isinstance(value, float):
            if not math.isfinite(value):
                return '%s must be finite, got %r' % (key, value)
            if (low is not None and value < low) or (high is not None and value > high):
                return '%s must be in [%g, %g], got %r' % (key, low, high, value)
        if check is not None:
            reason = check(value)
            if reason is not None:
                return '%s %s' % (key, reason)
    if not settings['touchdown.fraction'] < settings['touchdown.arm_fraction']:
        return 'touchdown.fraction must be < touchdown.arm_fraction'
    if settings['profile.ends'] == 'lab' and \
            settings['profile.touchdown_speed'] > settings['profile.max_speed']:
        return 'profile.touchdown_speed must be <= profile.max_speed'
    try:
        model = WinchModel(_parameters(settings['crane_parameters'] or settings['preset']))
        _make_landing_controller(model, settings, distance_m=1.0)
    except (ValueError, KeyError, TypeError, OSError) as error:
        return str(error)
    return None


def _profile(settings, u_max=None, a1=None, a2=None, a3=None, distance_m=1.0):
    return dict(u_max=settings['profile.max_speed'] if u_max is None else u_max,
                distance_m=distance_m,
                shape_a1=settings['profile.a1'] if a1 is None else a1,
                shape_a2=settings['profile.a2'] if a2 is None else a2,
                shape_a3=settings['profile.a3'] if a3 is None else a3,
                f=settings['profile.f'], path_slope=-1.0, ends=settings['profile.ends'],
                thesis_derivatives=bool(settings['profile.thesis_derivatives']),
                end_speed=settings['profile.touchdown_speed'])


def _gains(settings):
    return {k: settings['gains.' + k] for k in ('p1', 'p2', 'p3', 'a1', 'a2', 'a3')}


def _detector(settings):
    return dict(touchdown_fraction=settings['touchdown.fraction'],
                touchdown_arm_fraction=settings['touchdown.arm_fraction'],
                touchdown_confirm_s=settings['touchdown.confirm_time'],
                touchdown_filter_s=settings['touchdown.filter_time'],
                touchdown_min_tension_n=settings['touchdown.min_tension'],
                overrun_m=settings['touchdown.overrun'],
                landing_slack_m=settings['touchdown.landing_slack'],
                brake_speed_m_s=settings['touchdown.brake_speed'])


def _make_landing_controller(model, settings, distance_m, **profile_overrides):
    return SoftLandingController(
        model, law=settings['soft_landing_law'], load_mass_kg=settings['load_mass'],
        gains=_gains(settings), profile=_profile(settings, distance_m=distance_m,
                                                 **profile_overrides),
        current_loop=settings['soft_landing.current_loop'],
        touchdown_detection=bool(settings['touchdown.detector']),
        voltage_limit_v=settings['voltage_limit'], **_detector(settings))


class WinchControlCore:
    """Mode state machine of the winch controller (see the module docstring).

    Units: m, m/s, V, A, s.  Times: ``now_s`` is the node clock (arrival, timeouts),
    ``stamp_s`` the feedback sample time (sample periods, durations).

    :param settings: dict of every key of :func:`default_settings` (missing keys take
        the defaults of ``settings['preset']``); invalid settings raise ValueError.
    """

    def __init__(self, settings=None):
        """Validate the settings, build the model and the speed loop; start braked."""
        preset = (settings or {}).get('preset', 'lab')
        merged = default_settings(preset if preset in PRESETS else 'lab')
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

    # ------------------------------------------------------------------ settings
    def _build_model(self):
        s = self.settings
        params = _parameters(s['crane_parameters'] or s['preset'],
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
            self.landing.set_gains(**_gains(merged))
            self.landing.set_detector(**_detector(merged))
            self.landing.voltage_limit_v = merged['voltage_limit']

    # ------------------------------------------------------------------ inputs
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

    # ------------------------------------------------------------------ feedback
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

    # ------------------------------------------------------------------ manual mode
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

    # ------------------------------------------------------------------ soft landing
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
        return _make_landing_controller(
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

    # ------------------------------------------------------------------ status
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
