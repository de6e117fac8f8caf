"""``ros2 param describe`` shows the range a set accepts, for every lab node (issue 24, 5).

For every parameter of every lab node (built
in-process from ``nodes.yaml``'s plugins, in both presets) the descriptor's range and
the node's validation must agree at the bounds: the range's ends are accepted, the next
numbers outside are rejected; a rule the range cannot show (an exclusive or one-sided
bound) is the descriptor's ``additional_constraints`` (``> 0; <= 10``).
"""

import math

from crane_bringup.container import load_plugin
from crane_bringup.domains import DomainLease
from crane_bringup.graph import load_graph
import pytest
import rclpy

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def context():
    lease = DomainLease()
    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx, domain_id=lease.domain_id)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)
        lease.release()


def _entries():
    return [(entry.name, entry.plugin) for entry in load_graph().select(simulation=True)
            if entry.plugin]


def _below(value, kind):
    return math.nextafter(value, -math.inf) if kind is float else value - 1


def _above(value, kind):
    return math.nextafter(value, math.inf) if kind is float else value + 1


def _spec_bound_problems(spec, descriptor, ranges):
    """Return what a ParameterSpec's descriptor omits: a bound neither range nor text shows."""
    problems = []
    for bound, inclusive, exclusive in ((spec.low, '>=', '>'), (spec.high, '<=', '<')):
        if bound is None or isinstance(spec.default, bool):
            continue
        element = spec.default[0] if isinstance(spec.default, list) and spec.default \
            else spec.default
        if not isinstance(element, (int, float)):
            continue
        relation = inclusive if spec.accepts(type(element)(bound)) else exclusive
        shown = ranges and (ranges[0].from_value == bound if relation == '>=' else
                            ranges[0].to_value == bound if relation == '<=' else False)
        text = '%s %g' % (relation, bound)
        if not shown and text not in descriptor.description:
            problems.append('%s: bound %s is neither the range nor in the description %r'
                            % (spec.name, text, descriptor.description))
    return problems


def test_the_lab_has_nodes_to_check():
    assert len(_entries()) >= 6


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
@pytest.mark.parametrize('name, plugin', _entries())
def test_descriptor_ranges_agree_with_validation_at_the_bounds(context, preset, name, plugin):
    node = load_plugin(plugin)(
        context=context, start_parameter_services=False,
        cli_args=['--ros-args', '-r', '__ns:=/crane', '-p', 'preset:=%s' % preset])
    try:
        specs = node.crane_parameter_specs
        assert specs, 'node %s declared no crane parameter' % name
        problems, ranged = [], 0
        for spec in specs.values():
            descriptor = node.describe_parameter(spec.name)
            ranges = list(descriptor.floating_point_range) or list(descriptor.integer_range)
            kind = float if descriptor.floating_point_range else int
            if ranges:
                ranged += 1
                low, high = ranges[0].from_value, ranges[0].to_value
                for value, accepted in ((low, True), (high, True),
                                        (_below(low, kind), False), (_above(high, kind), False)):
                    if spec.accepts(value) != accepted:
                        problems.append('%s: the range [%r, %r] %s %r, the node %s it' % (
                            spec.name, low, high, 'includes' if accepted else 'excludes',
                            value, 'rejects' if accepted else 'accepts'))
            if not hasattr(spec, 'rule_text'):
                problems += _spec_bound_problems(spec, descriptor, ranges)
                continue
            # a rule the range cannot show (exclusive, one-sided, length, choice) is the
            # descriptor's additional_constraints
            rule = spec.rule_text()
            if rule and not ranges and descriptor.additional_constraints != rule:
                problems.append('%s: rule %r is neither the range nor the constraints %r' % (
                    spec.name, rule, descriptor.additional_constraints))
        assert ranged, 'node %s has no parameter with a range' % name
        assert not problems, '\n'.join(problems)
    finally:
        node.destroy_node()
