"""Schema-declared node parameters (crane_common.ros_params.declare_parameters)."""

import math

from crane_bringup.testing import DomainLease
from crane_common.parameter_schema import Schema
from crane_common.ros_params import declare_parameters
from crane_common.stamps import stamp_ns_to_seconds, stamp_to_seconds
import pytest
import rclpy
from rclpy.parameter import Parameter

SCHEMA = '''
test_node:
  tau:
    type: double
    default_value: 0.1
    description: "filter time constant [s]"
    validation:
      bounds<>: [1.0e-4, 10.0]
  gains:
    type: double_array
    default_value: [1.0, 2.0]
    description: "gains [-]"
    validation:
      fixed_size<>: [2]
      lower_element_bounds<>: [0.0]
  mode:
    type: string
    default_value: "lab"
    description: "preset [-]"
    validation:
      one_of<>: [["lab", "thesis"]]
  group:
    count:
      type: int
      default_value: 3
      description: "count [-]"
      validation:
        gt<>: [0]
        lt_eq<>: [10]
    rate:
      type: double
      default_value: 0.1
      description: "rate [1/s]"
      validation:
        gt<>: [0.0]
        lt_eq<>: [10.0]
'''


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


def _schema():
    return Schema.from_yaml(SCHEMA)


def test_valid_values_are_committed_and_reported(node):
    changes = []
    params = declare_parameters(node, _schema(), on_change=changes.append)
    assert params.as_dict() == {'tau': 0.1, 'gains': [1.0, 2.0], 'mode': 'lab',
                                'group.count': 3, 'group.rate': 0.1}
    assert params.group.count == 3 and params['group.rate'] == 0.1
    result = node.set_parameters([Parameter('tau', value=0.5)])[0]
    assert result.successful
    assert changes == [{'tau': 0.5}]
    assert params.tau == 0.5


@pytest.mark.parametrize('name, bad, reason', [
    # scalars with a range: rclpy's own range check answers first
    ('tau', float('nan'), 'out of range'),
    ('tau', -1.0, 'out of range'),
    ('tau', 'fast', 'type'),
    ('gains', [1.0], '2 elements'),
    ('gains', [1.0, -3.0], '>='),
    ('gains', [1.0, float('inf')], 'finite'),
    ('mode', 'other', 'one of'),
    ('group.count', 0, 'out of range'),
    ('group.rate', 0.0, '> 0'),
])
def test_invalid_values_are_rejected_with_a_reason_and_old_value_stays(node, name, bad, reason):
    changes = []
    params = declare_parameters(node, _schema(), on_change=changes.append)
    old = params[name]
    result = node.set_parameters([Parameter(name, value=bad)])[0]
    assert not result.successful
    if reason == 'type':
        assert 'type' in result.reason.lower() or 'Wrong' in result.reason
    else:
        assert reason in result.reason
    assert params[name] == old
    assert node.get_parameter(name).value == old
    assert changes == []


def test_cross_parameter_check(node):
    params = declare_parameters(
        node, _schema(),
        check_all=lambda p: None if p['group.rate'] < p.tau * 10 else 'rate too high')
    result = node.set_parameters([Parameter('group.rate', value=2.0)])[0]
    assert not result.successful and 'too high' in result.reason
    assert params.group.rate == 0.1
    assert math.isclose(node.get_parameter('group.rate').value, 0.1)


def test_double_array_values_from_rclpy_are_checked(node):
    """Double arrays come from rclpy as array.array: they are checked and stored as lists."""
    params = declare_parameters(node, _schema())
    result = node.set_parameters([Parameter('gains', Parameter.Type.DOUBLE_ARRAY,
                                            [1.0, float('nan')])])[0]
    assert not result.successful and 'finite' in result.reason
    result = node.set_parameters([Parameter('gains', Parameter.Type.DOUBLE_ARRAY,
                                            [1.0, 2.0, 3.0])])[0]
    assert not result.successful and '2 elements' in result.reason
    assert params.gains == [1.0, 2.0]
    result = node.set_parameters([Parameter('gains', Parameter.Type.DOUBLE_ARRAY,
                                            [4.0, 5.0])])[0]
    assert result.successful
    assert params.gains == [4.0, 5.0] and isinstance(params.gains, list)


def test_an_exclusive_float_bound_is_a_constraint_not_a_range(node):
    """``ros2 param describe`` of ``> 0``: no "Min 0.0" that 0.0 fails; the text says ``> 0``."""
    declare_parameters(node, _schema())
    descriptor = node.describe_parameter('group.rate')
    assert list(descriptor.floating_point_range) == []
    assert descriptor.description == 'rate [1/s]'
    assert descriptor.additional_constraints == '> 0; <= 10'
    assert not node.set_parameters([Parameter('group.rate', value=0.0)])[0].successful
    assert not node.set_parameters([Parameter('group.rate', value=10.5)])[0].successful
    assert node.set_parameters([Parameter('group.rate', value=1e-9)])[0].successful
    assert node.set_parameters([Parameter('group.rate', value=10.0)])[0].successful


def test_an_exclusive_integer_bound_moves_the_range_end(node):
    declare_parameters(node, _schema())
    descriptor = node.describe_parameter('group.count')
    assert (descriptor.integer_range[0].from_value, descriptor.integer_range[0].to_value) == (
        1, 10)
    assert not node.set_parameters([Parameter('group.count', value=0)])[0].successful
    assert node.set_parameters([Parameter('group.count', value=1)])[0].successful


def test_an_invalid_start_up_value_is_a_startup_error(node):
    from crane_common.node_run import StartupError
    context = node.context
    bad = rclpy.create_node('ros_params_bad', context=context, start_parameter_services=False,
                            parameter_overrides=[Parameter('group.rate', value=0.0)])
    try:
        with pytest.raises(StartupError, match='group.rate'):
            declare_parameters(bad, _schema())
    finally:
        bad.destroy_node()


def test_stamp_ns_to_seconds_is_stamp_to_seconds_of_that_stamp():
    """The in-process lab's sample times are the nodes' to the last bit (every 10 ms, 1 h)."""
    from builtin_interfaces.msg import Time
    for stamp_ns in list(range(0, 3600 * 10**9, 10**7)) + [1, 999999999, 10**9 + 1]:
        stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        assert stamp_ns_to_seconds(stamp_ns) == stamp_to_seconds(stamp), stamp_ns
