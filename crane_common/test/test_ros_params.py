"""Validated parameter declaration shared by the nodes (crane_common.ros_params)."""

import math

from crane_bringup.testing import DomainLease
from crane_common.ros_params import (declare_parameters, ParameterSpec,
                                     stamp_ns_to_seconds, stamp_to_seconds)
import pytest
import rclpy
from rclpy.parameter import Parameter


@pytest.fixture
def node():
    lease = DomainLease()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    test_node = rclpy.create_node('ros_params_test', context=context,
                                  start_parameter_services=False)
    yield test_node
    test_node.destroy_node()
    rclpy.shutdown(context=context)
    lease.release()


def _specs():
    return [
        ParameterSpec('tau', 0.1, 'filter time constant [s]', low=1e-4, high=10.0),
        ParameterSpec('gains', [1.0, 2.0], 'gains [-]', low=0.0, length=2),
        ParameterSpec('mode', 'lab', 'preset',
                      check=lambda v: None if v in ('lab', 'thesis') else 'unknown %r' % v),
    ]


def test_valid_values_are_committed_and_reported(node):
    changes = []
    values = declare_parameters(node, _specs(), on_change=changes.append)
    assert values == {'tau': 0.1, 'gains': [1.0, 2.0], 'mode': 'lab'}
    result = node.set_parameters([Parameter('tau', value=0.5)])[0]
    assert result.successful
    assert changes == [{'tau': 0.5}]
    assert values['tau'] == 0.5


@pytest.mark.parametrize('name, bad, reason', [
    # scalars with a range: rclpy's own range check answers first
    ('tau', float('nan'), 'out of range'),
    ('tau', -1.0, 'out of range'),
    ('tau', 'fast', 'type'),
    ('gains', [1.0], '2 elements'),
    ('gains', [1.0, -3.0], '>='),
    ('gains', [1.0, float('inf')], 'finite'),
    ('mode', 'other', 'unknown'),
])
def test_invalid_values_are_rejected_with_a_reason_and_old_value_stays(node, name, bad, reason):
    changes = []
    values = declare_parameters(node, _specs(), on_change=changes.append)
    old = values[name]
    result = node.set_parameters([Parameter(name, value=bad)])[0]
    assert not result.successful
    if reason == 'type':
        assert 'type' in result.reason.lower() or 'Wrong' in result.reason
    else:
        assert reason in result.reason
    assert values[name] == old
    assert node.get_parameter(name).value == old
    assert changes == []


def test_cross_parameter_check(node):
    specs = [ParameterSpec('low', 0.0, 'a [m]'), ParameterSpec('high', 1.0, 'b [m]')]
    values = declare_parameters(
        node, specs,
        check_all=lambda v: None if v['low'] < v['high'] else 'low must be below high')
    result = node.set_parameters([Parameter('low', value=2.0)])[0]
    assert not result.successful and 'below' in result.reason
    assert values['low'] == 0.0
    assert math.isclose(node.get_parameter('high').value, 1.0)


def test_double_array_values_from_rclpy_are_checked(node):
    """Regression: rclpy passes double arrays as array.array, which skipped every check."""
    changes = []
    values = declare_parameters(node, _specs(), on_change=changes.append)
    result = node.set_parameters([Parameter('gains', Parameter.Type.DOUBLE_ARRAY,
                                            [1.0, float('nan')])])[0]
    assert not result.successful and 'finite' in result.reason
    result = node.set_parameters([Parameter('gains', Parameter.Type.DOUBLE_ARRAY,
                                            [1.0, 2.0, 3.0])])[0]
    assert not result.successful and '2 elements' in result.reason
    assert values['gains'] == [1.0, 2.0]
    result = node.set_parameters([Parameter('gains', Parameter.Type.DOUBLE_ARRAY,
                                            [4.0, 5.0])])[0]
    assert result.successful
    assert values['gains'] == [4.0, 5.0] and isinstance(values['gains'], list)


def test_stamp_ns_to_seconds_is_stamp_to_seconds_of_that_stamp():
    """The in-process lab's sample times are the nodes' to the last bit (every 10 ms, 1 h)."""
    from builtin_interfaces.msg import Time
    for stamp_ns in list(range(0, 3600 * 10**9, 10**7)) + [1, 999999999, 10**9 + 1]:
        stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        assert stamp_ns_to_seconds(stamp_ns) == stamp_to_seconds(stamp), stamp_ns


def _positive(value):
    return None if value > 0 else 'must be > 0, got %r' % value


@pytest.mark.parametrize('spec, low, high, text', [
    (ParameterSpec('a', 1.0, 'inclusive [s]', 0.0, 10.0), 0.0, 10.0, ''),
    (ParameterSpec('b', 1.0, 'exclusive low [s]', 0.0, 10.0, check=_positive),
     None, None, '> 0 and <= 10'),
    (ParameterSpec('c', 3, 'exclusive high [-]', 0, 10,
                   check=lambda v: None if v < 10 else 'must be < 10'), 0, 9, '>= 0 and < 10'),
    (ParameterSpec('d', [1.0, 2.0], 'one-sided [-]', low=0.0, length=2), None, None, '>= 0'),
    (ParameterSpec('e', 'lab', 'no numbers [-]'), None, None, ''),
])
def test_bounds_are_what_validation_accepts(spec, low, high, text):
    assert spec.bounds() == (low, high, text)


def test_an_exclusive_float_bound_is_in_the_description_not_a_range(node):
    """``ros2 param describe`` of ``> 0``: no "Min 0.0" that 0.0 fails; the text says ``> 0``."""
    declare_parameters(node, [ParameterSpec('tau', 0.1, 'time constant [s]', 0.0, 10.0,
                                            check=_positive)])
    descriptor = node.describe_parameter('tau')
    assert list(descriptor.floating_point_range) == []
    assert descriptor.description == 'time constant [s] (valid: > 0 and <= 10)'
    result = node.set_parameters([Parameter('tau', value=0.0)])[0]
    assert not result.successful and '> 0' in result.reason
    assert not node.set_parameters([Parameter('tau', value=10.5)])[0].successful
    assert node.set_parameters([Parameter('tau', value=1e-9)])[0].successful
    assert node.set_parameters([Parameter('tau', value=10.0)])[0].successful


def test_an_exclusive_integer_bound_moves_the_range_end(node):
    declare_parameters(node, [ParameterSpec('count', 3, 'count [-]', 0, 10,
                                            check=lambda v: None if v > 0 else 'must be > 0')])
    descriptor = node.describe_parameter('count')
    assert (descriptor.integer_range[0].from_value, descriptor.integer_range[0].to_value) == (
        1, 10)
    assert '> 0' in descriptor.description
    assert not node.set_parameters([Parameter('count', value=0)])[0].successful
    assert node.set_parameters([Parameter('count', value=1)])[0].successful
