"""Settings of the winch controller: defaults, ranges, consistency, the landing law's build.

:func:`default_settings` and :data:`SETTING_RULES` are the node's parameters (the
``winch_controller`` ParameterSpecs are built from them); :func:`check_settings` holds
the rules between them.  :func:`make_landing_controller` builds the soft-landing law
(thesis §4.2, :class:`crane_winch.soft_landing.SoftLandingController`) from the settings:
the Lyapunov weights and gains of Table 4.5 (``gains.*``, ERRATA 20), the speed profile
of eq. 4.22 and Table 4.4 (``profile.*``, ERRATA 37-39, 44) and the touchdown detector.
The winch model (thesis §3.2, eq. 3.42) comes from the crane parameters of the preset
(:func:`cached_parameters`).
"""

import copy
import math
import os

from crane_common.stamps import DEFAULT_RESTART_TOLERANCE_S
from crane_description.parameters import (default_load_mass, default_parameter_file,
                                          load_parameters)
from crane_description.winch_model import WinchModel
from crane_winch.soft_landing import LAWS, CURRENT_LOOPS, SoftLandingController
from crane_winch.speed_profile import ENDS

_PARAMETER_CACHE = {}


def cached_parameters(source, overrides=None):
    """Return the parameters of ``source`` with ``overrides``, parsed once per file version.

    Parsing crane.yaml is slow (pure-Python YAML) and the core needs it at every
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


MANUAL_COMMAND_MODES = ('voltage', 'speed')
PRESETS = ('lab', 'thesis')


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
        model = WinchModel(cached_parameters(settings['crane_parameters'] or settings['preset']))
        make_landing_controller(model, settings, distance_m=1.0)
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


def landing_gains(settings):
    """Return the soft-landing law's Lyapunov weights and gains (Table 4.5) of ``settings``."""
    return {k: settings['gains.' + k] for k in ('p1', 'p2', 'p3', 'a1', 'a2', 'a3')}


def detector_settings(settings):
    """Return the touchdown detector's keyword arguments of ``settings``."""
    return dict(touchdown_fraction=settings['touchdown.fraction'],
                touchdown_arm_fraction=settings['touchdown.arm_fraction'],
                touchdown_confirm_s=settings['touchdown.confirm_time'],
                touchdown_filter_s=settings['touchdown.filter_time'],
                touchdown_min_tension_n=settings['touchdown.min_tension'],
                overrun_m=settings['touchdown.overrun'],
                landing_slack_m=settings['touchdown.landing_slack'],
                brake_speed_m_s=settings['touchdown.brake_speed'])


def make_landing_controller(model, settings, distance_m, **profile_overrides):
    """Return the SoftLandingController of ``settings`` for a goal of ``distance_m`` [m].

    ``profile_overrides`` (``u_max``, ``a1``, ``a2``, ``a3``; None = the setting) are a
    goal's own profile fields.
    """
    return SoftLandingController(
        model, law=settings['soft_landing_law'], load_mass_kg=settings['load_mass'],
        gains=landing_gains(settings),
        profile=_profile(settings, distance_m=distance_m, **profile_overrides),
        current_loop=settings['soft_landing.current_loop'],
        touchdown_detection=bool(settings['touchdown.detector']),
        voltage_limit_v=settings['voltage_limit'], **detector_settings(settings))
