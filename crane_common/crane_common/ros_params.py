"""Node parameters declared from their schema (:mod:`crane_common.parameter_schema`).

:func:`declare_parameters` gives every schema parameter a ``ParameterDescriptor`` whose
range is what a set accepts; an on-set callback rejects wrong types, NaN/Inf, what the
validation or the node's rule between parameters refuses, with a reason (the old value
stays); a post-set callback hands the accepted values to the node (``on_change``), so
nodes never validate and commit in the same place (ros2/demos
``set_parameters_callback``).  rclpy is imported inside the functions.
"""

from crane_common.node_run import StartupError


def _descriptor(param):
    """Return the ``ParameterDescriptor`` of a schema :class:`Parameter`.

    The range is the one a set accepts (``ros2 param describe`` tells the truth); a rule
    a range cannot show (an exclusive or one-sided bound, a list length, a choice, a
    custom check) is the descriptor's ``additional_constraints``, as
    generate_parameter_library writes it.
    """
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                    ParameterDescriptor)
    low, high, text = param.numeric_range()
    descriptor = ParameterDescriptor(description=param.description, read_only=param.read_only,
                                     additional_constraints=text)
    if low is not None and high is not None:
        if param.element_type is float:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=low, to_value=high, step=0.0)]
        else:
            descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
    return descriptor


def _startup_value(node, param):
    """Declare ``param`` on ``node``; return its start-up value (StartupError if invalid)."""
    from rclpy.exceptions import ParameterException
    fix = ('give a valid value with -p %s:=VALUE or in the --params-file (ros2 param '
           'describe %s %s shows its type and range)' % (
               param.name, node.get_fully_qualified_name(), param.name))
    try:
        declared = node.declare_parameter(param.name, param.default, _descriptor(param))
        value = param.coerce(declared.value)
    except (ParameterException, ValueError) as error:
        raise StartupError('invalid start-up value of parameter %s: %s' % (
            param.name, error.args[0] if error.args else error), fix) from None
    reason = param.validate(value)
    if reason is not None:
        raise StartupError('invalid start-up value of parameter %s: %s' % (
            param.name, reason), fix)
    return value


def declare_parameters(node, schema, on_change=None, check_all=None):
    """Declare every parameter of ``schema`` on ``node``; return its :class:`Params`.

    :param schema: the node's :class:`crane_common.parameter_schema.Schema`.
    :param on_change: ``on_change(changed: dict)`` called after a set succeeded.
    :param check_all: optional ``check_all(proposed) -> reason or None`` for rules between
        parameters (the package's ``validators`` module); ``proposed`` is a
        :class:`Params` of the current values merged with the request.
    Values given at start-up (``--params-file``, ``-p``) are validated too; an invalid
    start-up value raises :class:`StartupError` (a ValueError) naming the parameter, the
    reason and the fix.  A set is validated (type, NaN/Inf, the schema's validation,
    ``check_all``) before it is accepted; a refused set keeps the old values and gives
    the reason.  The schema's parameters are kept in ``node.crane_parameter_specs``.
    """
    from rcl_interfaces.msg import SetParametersResult
    from crane_common.parameter_schema import Params
    by_name = schema.by_name
    if getattr(node, 'crane_parameter_specs', None) is None:
        node.crane_parameter_specs = {}
    node.crane_parameter_specs.update(by_name)
    values = {param.name: _startup_value(node, param) for param in schema.parameters}
    params = Params(values)
    if check_all is not None:
        reason = check_all(Params(dict(values)))
        if reason is not None:
            raise StartupError('invalid start-up parameters: %s' % reason,
                               'correct the values (-p NAME:=VALUE or the --params-file) or '
                               'the file named')

    def refuse(what, reason):
        node.get_logger().warn('rejected parameter %s: %s' % (what, reason))
        return SetParametersResult(successful=False, reason=reason)

    def validate(requested):
        proposed = {}
        for request in requested:
            param = by_name.get(request.name)
            if param is None:
                continue
            try:
                value = param.coerce(request.value)
            except ValueError as error:
                return refuse('%s=%r' % (request.name, request.value), str(error))
            reason = param.validate(value)
            if reason is not None:
                return refuse('%s=%r' % (request.name, value), reason)
            proposed[request.name] = value
        if check_all is not None and proposed:
            merged = dict(values)
            merged.update(proposed)
            reason = check_all(Params(merged))
            if reason is not None:
                return refuse(', '.join(sorted(proposed)), reason)
        return SetParametersResult(successful=True)

    def commit(accepted):
        changed = {request.name: by_name[request.name].coerce(request.value)
                   for request in accepted if request.name in by_name}
        params.update(changed)
        if changed and on_change is not None:
            on_change(changed)

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(commit)
    return params
