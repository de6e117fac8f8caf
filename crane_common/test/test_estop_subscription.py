"""The estop subscription helper of ros_params (ROS-free parts: the sample order rule)."""

import inspect

from crane_common.estop import EstopSampleOrder, _WithMessageInfo


def test_each_sample_is_passed_on_once_and_never_an_older_one():
    order = EstopSampleOrder()
    assert order.take(1000) == 'new'
    # the same sample over the other two subscriptions
    assert order.take(1000) == 'copy'
    assert order.take(1000) == 'copy'
    assert order.take(2000) == 'new'
    # a late copy of the first sample (true after false, or false after true)
    assert order.take(1000) == 'stale'
    assert order.take(2000) == 'copy'
    assert order.take(3000) == 'new'
    assert (order.passed, order.copies, order.stale) == (3, 3, 1)
    assert order.newest_ns == 3000


def test_a_sample_without_source_timestamp_is_passed_on():
    order = EstopSampleOrder()
    assert order.take(5000) == 'new'
    assert order.take(0) == 'new'           # an RMW without source timestamps
    assert order.take(0) == 'new'
    assert order.take(4000) == 'stale'      # the order of the stamped ones still holds


def test_the_callback_takes_message_info_from_either_executor():
    seen = []
    callback = _WithMessageInfo(lambda msg, info: seen.append((msg, info)))
    # rclpy's Subscription.callback setter: one argument fails, two bind -> WithMessageInfo
    signature = inspect.signature(callback)
    try:
        signature.bind(object())
        one_argument = True
    except TypeError:
        one_argument = False
    assert not one_argument
    signature.bind(object(), object())
    callback('msg', {'source_timestamp': 1})            # SingleThreadedExecutor
    callback(('msg', {'source_timestamp': 2}))          # EventsExecutor (rclpy 7.1.6)
    assert seen == [('msg', {'source_timestamp': 1}), ('msg', {'source_timestamp': 2})]
