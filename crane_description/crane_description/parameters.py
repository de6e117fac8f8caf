"""Physical parameters of the crane lab: one YAML file, two presets.

``config/crane.yaml`` holds every physical constant once, each with its unit and
its source (thesis table, appendix line or ERRATA item).  Its layout is::

    common:            # values both presets share
      crane: {...}
      actuators: {...}
      winch: {...}
      sensors: {...}
    presets:
      lab: {...}       # overrides of `common` (deep merge), ERRATA "lab" column
      thesis: {...}    # overrides reproducing the appendix code

:func:`load_parameters` returns the merged dictionary of one preset.
"""

import copy
import os

import yaml

PRESETS = ('lab', 'thesis')


def default_parameter_file():
    """Return the path of the installed (or source-tree) ``crane.yaml``."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', 'config', 'crane.yaml')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, os.path.join(
            get_package_share_directory('crane_description'), 'config', 'crane.yaml'))
    except Exception:  # noqa: BLE001 - not on an ament index: use the source tree
        pass
    for path in candidates:
        if os.path.isfile(path):
            return os.path.normpath(path)
    raise FileNotFoundError('crane.yaml not found in %s' % candidates)


def deep_merge(base, override):
    """Return ``base`` updated recursively by ``override`` (neither is modified)."""
    merged = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def load_parameters(preset='lab', overrides=None):
    """Load the physical parameters of one preset.

    :param preset: ``'lab'`` (physically consistent, the default), ``'thesis'``
        (reproduces the appendix code), or the path of a YAML file with the same
        layout as ``crane.yaml``; such a file may also hold only a ``base_preset:``
        key naming the base preset (default ``lab``) plus overriding sections.
    :param overrides: optional dict deep-merged on top of the result.
    :returns: nested dict of SI values, with ``'preset'`` naming the preset.
    :raises ValueError: unknown preset name.
    """
    with open(default_parameter_file()) as stream:
        data = yaml.safe_load(stream)
    if preset in PRESETS:
        params = deep_merge(data['common'], data['presets'][preset] or {})
        params['preset'] = preset
    elif isinstance(preset, str) and os.path.isfile(preset):
        with open(preset) as stream:
            user = yaml.safe_load(stream) or {}
        if 'common' in user:
            base_name = user.get('base_preset', 'lab')
            params = deep_merge(user['common'], (user.get('presets') or {}).get(base_name) or {})
        else:
            base_name = user.pop('base_preset', 'lab')
            params = load_parameters(base_name)
            params = deep_merge(params, user)
        params['preset'] = base_name
        params['source_file'] = os.path.abspath(preset)
    else:
        raise ValueError(
            "preset must be one of %s or an existing YAML file, got %r" % (PRESETS, preset))
    if overrides:
        params = deep_merge(params, overrides)
    return params
