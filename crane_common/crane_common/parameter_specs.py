"""Parameters declared from hand-written :class:`ParameterSpec` lists.

The winch controller, the sensor driver, the estimator and the fault relay of the tests
still declare their parameters this way; the other nodes declare a schema
(:mod:`crane_common.parameter_schema`, ``ros_params.declare_parameters``).  Each spec
gets a ``ParameterDescriptor`` with its description and range; an on-set callback
rejects wrong types, NaN/Inf, values outside the range and whatever the spec's own
``check`` refuses, with a reason (the old value stays); a post-set callback hands the
accepted values to the node (``on_change``).
"""

import array
import math


def check_preset(value):
    """Return why ``value`` is no model preset, or None (ERRATA.md: 'lab' or 'thesis')."""
    if value not in ('lab', 'thesis'):
        return "preset must be 'lab' or 'thesis', got %r" % (value,)
    return None


def check_parameter_file(value):
    """Return why ``value`` is no existing crane-parameter YAML ('' = none), or None."""
    import os
    if value and not os.path.isfile(value):
        return 'crane_parameters file %r does not exist' % (value,)
    return None


class ParameterSpec:
    """Declaration of one node parameter.

    :param name: parameter name (dots allowed for groups, e.g. ``gains.p1``).
    :param default: default value; its Python type fixes the ROS type
        (float, int, bool, str, or a list of one of them).
    :param description: meaning, ending with the unit in brackets, e.g. ``'... [s]'``.
    :param low, high: inclusive range for numbers (each element of a list); a bound the
        ``check`` refuses is exclusive, and the descriptor says so (:meth:`bounds`).
    :param check: optional ``check(value) -> str or None``: a reason to reject.
    :param length: required list length (None = any).
    :param read_only: cannot change after start-up.
    """

    def __init__(self, name, default, description, low=None, high=None, check=None,
                 length=None, read_only=False):
        self.name = name
        self.default = default
        self.description = description
        self.low = low
        self.high = high
        self.check = check
        self.length = length
        self.read_only = read_only

    def validate(self, value):
        """Return None if ``value`` is acceptable, else the reason it is not."""
        # rclpy hands array parameters over as list or array.array
        is_array = isinstance(value, (list, tuple, array.array))
        values = list(value) if is_array else [value]
        if self.length is not None and is_array and len(values) != self.length:
            return '%s needs %d elements, got %d' % (self.name, self.length, len(values))
        for element in values:
            if isinstance(element, bool) or not isinstance(element, (int, float)):
                continue
            if not math.isfinite(element):
                return '%s must be finite, got %r' % (self.name, element)
            if self.low is not None and element < self.low:
                return '%s must be >= %g, got %r' % (self.name, self.low, element)
            if self.high is not None and element > self.high:
                return '%s must be <= %g, got %r' % (self.name, self.high, element)
        if self.check is not None:
            return self.check(value)
        return None

    def _scalar(self):
        """Return the element type of the parameter: float, int, or None (no numbers)."""
        default = self.default
        if isinstance(default, (list, tuple)):
            if not default:
                return None
            default = default[0]
        if isinstance(default, bool):
            return None
        if isinstance(default, float):
            return float
        return int if isinstance(default, int) else None

    def accepts(self, element):
        """Return True if :meth:`validate` accepts ``element`` (every element of a list)."""
        value = element
        if isinstance(self.default, (list, tuple)):
            value = [element] * (self.length or len(self.default))
        try:
            return self.validate(value) is None
        except Exception:  # noqa: BLE001 - a check that cannot judge it: as declared
            return True

    def bounds(self):
        """Return ``(from, to, text)``: the descriptor's range and its description's addition.

        ``from`` / ``to``: the ends of the ``FloatingPointRange`` / ``IntegerRange`` (None:
        no range), which are the smallest and largest values a set accepts.  A bound the
        spec's ``check`` refuses (e.g. ``low=0.0`` with a check ``> 0``) is exclusive: an
        integer range moves that end by one; a float range cannot hold it (its ends are
        inclusive, and the next double above 0 reads as "Min 5e-324"), so a float spec
        with an exclusive bound gets no range and ``text`` states both bounds
        (``'> 0 and <= 100'``), as for a one-sided bound ('' where the range says all).
        The reason a set is refused then comes from :meth:`validate` ("must be > 0").
        """
        kind = self._scalar()
        if kind is None:
            return None, None, ''
        parts, low, high, exclusive = [], self.low, self.high, False
        if low is not None:
            low = kind(low)
            if self.accepts(low):
                parts.append('>= %g' % low)
            else:
                parts.append('> %g' % low)
                low, exclusive = low + 1, True
        if high is not None:
            high = kind(high)
            if self.accepts(high):
                parts.append('<= %g' % high)
            else:
                parts.append('< %g' % high)
                high, exclusive = high - 1, True
        if low is None or high is None or (exclusive and kind is float):
            return None, None, ' and '.join(parts)
        return low, high, ' and '.join(parts) if exclusive else ''


def _descriptor(spec):
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                    ParameterDescriptor)
    low, high, text = spec.bounds()
    description = spec.description
    if text:
        description += ' (valid: %s)' % text
    descriptor = ParameterDescriptor(description=description, read_only=spec.read_only)
    if low is not None and high is not None:
        if spec._scalar() is float:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=low, to_value=high, step=0.0)]
        else:
            descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
    return descriptor


def declare_parameter_specs(node, specs, on_change=None, check_all=None):
    """Declare ``specs`` on ``node`` and install validation; return dict name -> value.

    :param on_change: ``on_change(changed: dict)`` called after a set succeeded.
    :param check_all: optional ``check_all(proposed: dict of all values) -> reason or
        None`` for constraints between parameters (the proposal merges the request
        into the current values).
    Values given at start-up (``--params-file``, ``-p``) are validated too; an invalid
    start-up value raises :class:`StartupError` (a ValueError) naming the parameter, the
    reason and the fix.  The specs are kept in ``node.crane_parameter_specs`` (by name).
    """
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import ParameterException
    from crane_common.ros_params import StartupError
    by_name = {spec.name: spec for spec in specs}
    if getattr(node, 'crane_parameter_specs', None) is None:
        node.crane_parameter_specs = {}
    node.crane_parameter_specs.update(by_name)
    values = {}
    for spec in specs:
        fix = ('give a valid value with -p %s:=VALUE or in the --params-file (ros2 param '
               'describe %s %s shows its type and range)' % (
                   spec.name, node.get_fully_qualified_name(), spec.name))
        try:
            param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except ParameterException as error:
            raise StartupError('invalid start-up value of parameter %s: %s' % (
                spec.name, error.args[0] if error.args else error), fix) from None
        value = param.value
        if isinstance(spec.default, float) and isinstance(value, int):
            value = float(value)
        if isinstance(value, array.array):
            value = list(value)
        reason = spec.validate(value)
        if reason is not None:
            raise StartupError('invalid start-up value of parameter %s: %s' % (
                spec.name, reason), fix)
        values[spec.name] = value
    if check_all is not None:
        reason = check_all(dict(values))
        if reason is not None:
            raise StartupError('invalid start-up parameters: %s' % reason,
                               'correct the values (-p NAME:=VALUE or the --params-file) or '
                               'the file named')

    def validate(params):
        proposed = {}
        for param in params:
            spec = by_name.get(param.name)
            if spec is None:
                continue
            value = param.value
            reason = spec.validate(value)
            if reason is not None:
                node.get_logger().warn('rejected parameter %s=%r: %s' % (
                    param.name, value, reason))
                return SetParametersResult(successful=False, reason=reason)
            proposed[param.name] = value
        if check_all is not None and proposed:
            merged = dict(values)
            merged.update(proposed)
            reason = check_all(merged)
            if reason is not None:
                node.get_logger().warn('rejected parameters %s: %s' % (sorted(proposed), reason))
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def commit(params):
        changed = {}
        for param in params:
            if param.name in by_name:
                value = param.value
                if isinstance(by_name[param.name].default, float) and isinstance(value, int):
                    value = float(value)
                if isinstance(value, array.array):
                    value = list(value)
                values[param.name] = value
                changed[param.name] = value
        if changed and on_change is not None:
            on_change(changed)

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(commit)
    return values
