"""The validators of the parameter schemas (generate_parameter_library's names).

Each check is ``check(param, value, *args) -> reason or None`` for a coerced value of the
:class:`crane_common.parameter_schema.Parameter` ``param``; :data:`DESCRIBE` gives the
text of each for the descriptor's ``additional_constraints`` and the README.  A custom
validator ``package::module::function`` is ``function(value, *args)`` (see
:func:`validator`).  ROS-free.
"""

import functools
import importlib


def arguments(args):
    """Return a validator's arguments as a list (gpl allows a scalar or none)."""
    if args is None:
        return []
    return list(args) if isinstance(args, list) else [args]


def _size_rule(check, text):
    def rule(param, value, n):
        if param.is_array or isinstance(value, str):
            if not check(len(value), n):
                return '%s needs %s %d elements, got %d' % (param.name, text, n, len(value))
        return None
    return rule


def _compare(check, text):
    def rule(param, value, bound):
        values = value if param.is_array else [value]
        for element in values:
            if not check(element, bound):
                return '%s must be %s %g, got %r' % (
                    param.name + (' elements' if param.is_array else ''), text, bound,
                    element)
        return None
    return rule


def _bounds(param, value, low, high):
    values = value if param.is_array else [value]
    for element in values:
        if not low <= element <= high:
            return '%s must be in [%g, %g], got %r' % (
                param.name + (' elements' if param.is_array else ''), low, high, element)
    return None


def _one_of(param, value, choices):
    if value not in choices:
        return '%s must be one of %s, got %r' % (param.name, ', '.join(map(repr, choices)),
                                                 value)
    return None


def _subset_of(param, value, choices):
    extra = [v for v in value if v not in choices]
    if extra:
        allowed = ', '.join(map(repr, choices))
        return '%s may hold only %s, got %r' % (param.name, allowed, extra)
    return None


def _unique(param, value):
    if len(set(value)) != len(value):
        return '%s must not repeat an element, got %r' % (param.name, value)
    return None


def _not_empty(param, value):
    if len(value) == 0:
        return '%s must not be empty' % param.name
    return None


VALIDATORS = {
    'bounds<>': _bounds,
    'element_bounds<>': _bounds,
    'gt<>': _compare(lambda a, b: a > b, '>'),
    'gt_eq<>': _compare(lambda a, b: a >= b, '>='),
    'lower_element_bounds<>': _compare(lambda a, b: a >= b, '>='),
    'lt<>': _compare(lambda a, b: a < b, '<'),
    'lt_eq<>': _compare(lambda a, b: a <= b, '<='),
    'upper_element_bounds<>': _compare(lambda a, b: a <= b, '<='),
    'fixed_size<>': _size_rule(lambda n, m: n == m, 'exactly'),
    'size_gt<>': _size_rule(lambda n, m: n > m, 'more than'),
    'size_lt<>': _size_rule(lambda n, m: n < m, 'fewer than'),
    'not_empty<>': _not_empty,
    'unique<>': _unique,
    'one_of<>': _one_of,
    'subset_of<>': _subset_of,
}

DESCRIBE = {
    'bounds<>': lambda lo, hi: '%g to %g' % (lo, hi),
    'element_bounds<>': lambda lo, hi: 'each %g to %g' % (lo, hi),
    'gt<>': lambda v: '> %g' % v,
    'gt_eq<>': lambda v: '>= %g' % v,
    'lower_element_bounds<>': lambda v: 'each >= %g' % v,
    'lt<>': lambda v: '< %g' % v,
    'lt_eq<>': lambda v: '<= %g' % v,
    'upper_element_bounds<>': lambda v: 'each <= %g' % v,
    'fixed_size<>': lambda n: '%d elements' % n,
    'size_gt<>': lambda n: 'more than %d elements' % n,
    'size_lt<>': lambda n: 'fewer than %d elements' % n,
    'not_empty<>': lambda: 'not empty',
    'unique<>': lambda: 'no repeats',
    'one_of<>': lambda choices: 'one of %s' % ', '.join(map(str, choices)),
    'subset_of<>': lambda choices: 'of %s' % ', '.join(map(str, choices)),
}


@functools.lru_cache(maxsize=None)
def validator(key):
    """Return the check of validator ``key`` as ``f(param, value, *args) -> reason``.

    Resolved once per key (a custom one imports its module).
    """
    rule = VALIDATORS.get(key)
    if rule is not None:
        return rule
    module, _, name = key.replace('::', '.').rpartition('.')
    function = getattr(importlib.import_module(module), name)

    def custom(param, value, *args):
        reason = function(value, *args)
        return None if reason is None else '%s: %s' % (param.name, reason)
    custom.describe = getattr(function, 'describe', None)
    return custom
