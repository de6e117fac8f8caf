"""Settings of the winch controller: schema, consistency, the landing law's build.

The settings are the node's parameters, written once in its schema
(``winch_controller_parameters.yaml``, :func:`settings_schema`); :func:`check_settings`
checks a full set against it and holds the rules between them.
:func:`make_landing_controller` builds the soft-landing law (thesis §4.2,
:class:`crane_winch.soft_landing.SoftLandingController`) from the settings: the
Lyapunov weights and gains of Table 4.5 (``gains.*``, ERRATA 20), the speed profile of
eq. 4.22 and Table 4.4 (``profile.*``, ERRATA 37-39, 44) and the touchdown detector.
The winch model (thesis §3.2, eq. 3.42) comes from the crane parameters of the preset
(:func:`cached_parameters`).
"""

import copy
import os

from crane_common.parameter_schema import package_schema
from crane_description.parameters import default_parameter_file, load_parameters
from crane_description.winch_model import WinchModel
from crane_winch.soft_landing import SoftLandingController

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


def settings_schema():
    """Return the winch controller's parameter schema (winch_controller_parameters.yaml)."""
    global _SCHEMA
    if _SCHEMA is None:
        _SCHEMA = package_schema('crane_winch', 'winch_controller')
    return _SCHEMA


_SCHEMA = None


def default_settings():
    """Return the schema defaults of every setting (name -> value): the lab preset.

    The thesis preset's values are winch_controller_thesis.yaml
    (ERRATA D decision table: appendix law, u_max 0.5 m/s, A.5 ends and derivatives, no
    touchdown detection, 16 kg);
    ``crane_common.parameter_schema.node_parameters`` merges them.
    """
    return settings_schema().defaults()


def check_settings(settings):
    """Return None if ``settings`` (a full dict) is valid and consistent, else the reason.

    Each value is checked against the schema (type, range, choice); the rest involves
    several keys: the touchdown thresholds, the profile's end speed and a trial
    soft-landing controller (ERRATA 20, 37-39).
    """
    schema = settings_schema()
    missing = [name for name in schema.names() if name not in settings]
    if missing:
        return 'missing setting(s) %s' % ', '.join(missing)
    try:
        schema.check(settings)
    except ValueError as error:
        return str(error)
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
