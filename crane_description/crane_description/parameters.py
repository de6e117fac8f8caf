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


#: What to do about a :class:`ParameterFileError` in the file itself.
LAYOUT_FIX = ('correct the file: the layout of crane.yaml, or base_preset: lab|thesis and '
              'only the sections to override')


class ParameterFileError(ValueError):
    """A crane-parameter file that cannot be used: the message says why, ``fix`` what to do."""

    def __init__(self, cause, fix=LAYOUT_FIX):
        """Keep ``cause`` (the message) and ``fix``."""
        super().__init__(cause)
        self.fix = fix


def read_parameter_file(path):
    """Return the mapping of the crane-parameter YAML ``path``.

    :raises ParameterFileError: (one line) the file cannot be read, is no valid YAML or
        holds no mapping; the message names the file, the line and column.
    """
    try:
        with open(path) as stream:
            data = yaml.safe_load(stream)
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = '' if mark is None else ' at line %d, column %d' % (
            mark.line + 1, mark.column + 1)
        problem = getattr(error, 'problem', None) or str(error)
        raise ParameterFileError('crane-parameter file %s is no valid YAML%s: %s' % (
            path, where, ' '.join(str(problem).split()))) from None
    except (OSError, UnicodeDecodeError) as error:
        raise ParameterFileError('crane-parameter file %s cannot be read: %s' % (
            path, ' '.join(str(error).split())), 'give a readable YAML file') from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParameterFileError('crane-parameter file %s holds a %s, not a mapping of '
                                 'sections' % (path, type(data).__name__))
    return data


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_layout(base, override, source, prefix=''):
    """Raise an error (one line) where ``override`` does not fit the layout of ``base``.

    Every key must exist in ``base`` (a misspelt key would be ignored silently), a section
    (mapping) stays a section and a number stays a number (:class:`ParameterFileError`).
    """
    for key, value in override.items():
        name = prefix + str(key)
        if key not in base:
            raise ParameterFileError('crane-parameter file %s: unknown key %s' % (
                source, name), 'correct its spelling (known there: %s)' % ', '.join(
                    sorted(str(k) for k in base)))
        known = base[key]
        if isinstance(known, dict):
            if not isinstance(value, dict):
                raise ParameterFileError('crane-parameter file %s: %s must be a section '
                                         '(mapping) as in crane.yaml, got %r' % (
                                             source, name, value))
            check_layout(known, value, source, name + '.')
        elif _is_number(known) and not _is_number(value):
            raise ParameterFileError('crane-parameter file %s: %s must be a number, got %r'
                                     % (source, name, value))


def load_parameters(preset='lab', overrides=None):
    """Load the physical parameters of one preset.

    :param preset: ``'lab'`` (physically consistent, the default), ``'thesis'``
        (reproduces the appendix code), or the path of a YAML file with the same
        layout as ``crane.yaml``; such a file may also hold only a ``base_preset:``
        key naming the base preset (default ``lab``) plus overriding sections.
    :param overrides: optional dict deep-merged on top of the result.
    :returns: nested dict of SI values, with ``'preset'`` naming the preset.
    :raises ValueError: unknown preset name; a file that is no valid YAML, or whose
        layout is not that of ``crane.yaml`` (the message names the file, the place
        and what to correct: one line).
    """
    with open(default_parameter_file()) as stream:
        data = yaml.safe_load(stream)
    if preset in PRESETS:
        params = deep_merge(data['common'], data['presets'][preset] or {})
        params['preset'] = preset
    elif isinstance(preset, str) and os.path.isfile(preset):
        user = read_parameter_file(preset)
        base_name = user.pop('base_preset', 'lab')
        if base_name not in PRESETS:
            raise ParameterFileError('crane-parameter file %s: base_preset must be one of '
                                     '%s, got %r' % (preset, ', '.join(PRESETS), base_name))
        if 'common' in user:
            params = deep_merge(user['common'], (user.get('presets') or {}).get(base_name) or {})
        else:
            params = load_parameters(base_name)
            check_layout(params, user, preset)
            params = deep_merge(params, user)
        params['preset'] = base_name
        params['source_file'] = os.path.abspath(preset)
    else:
        raise ValueError(
            "preset must be one of %s or an existing YAML file, got %r" % (PRESETS, preset))
    if overrides:
        params = deep_merge(params, overrides)
    return params
