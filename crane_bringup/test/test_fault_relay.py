"""Tests of the fault relay: the ROS-free corruption logic and the ``fault_relay`` node."""

from array import array

from crane_bringup.test_nodes.fault_relay import (ADC_MAX_COUNTS, ADC_MIN_COUNTS,
                                                  format_stuck, FrameCorruptor,
                                                  parse_stuck_adc, parse_stuck_digital)
import pytest

ADC_CHANNELS = ('accel_lower_arm', 'gyro_lower_arm', 'accel_upper_arm', 'gyro_upper_arm')
DIGITAL_CHANNELS = ('lower_arm_joint/lower_stop', 'lower_arm_joint/upper_stop')


# ----------------------------------------------------------------------------- parsing
@pytest.mark.parametrize('text, expected', [
    ('', {}),
    ('  ', {}),
    ('accel_lower_arm:32767', {'accel_lower_arm': 32767}),
    (' accel_lower_arm : 32767 , gyro_upper_arm:-32768',
     {'accel_lower_arm': 32767, 'gyro_upper_arm': -32768}),
    ('a:0', {'a': 0}),
])
def test_parse_stuck_adc(text, expected):
    assert parse_stuck_adc(text) == expected


@pytest.mark.parametrize('text, match', [
    ('accel_lower_arm', 'not name:value'),
    ('accel_lower_arm:', 'not name:value'),
    (':5', 'not name:value'),
    ('a:1,', 'empty entry'),
    ('a:1,,b:2', 'empty entry'),
    ('a:1.5', 'not an integer'),
    ('a:nan', 'not an integer'),
    ('a:%d' % (ADC_MAX_COUNTS + 1), 'outside the int16 range'),
    ('a:%d' % (ADC_MIN_COUNTS - 1), 'outside the int16 range'),
    ('a:1,a:2', 'twice'),
    ('my channel:1', 'white space'),
])
def test_parse_stuck_adc_rejects_with_reason(text, match):
    with pytest.raises(ValueError, match=match):
        parse_stuck_adc(text)


@pytest.mark.parametrize('text, expected', [
    ('', {}),
    ('lower_arm_joint/lower_stop:false', {'lower_arm_joint/lower_stop': False}),
    ('x:TRUE,y:0,z:on', {'x': True, 'y': False, 'z': True}),
])
def test_parse_stuck_digital(text, expected):
    assert parse_stuck_digital(text) == expected


@pytest.mark.parametrize('text, match', [
    ('x:maybe', 'not true/false'),
    ('x', 'not name:value'),
    ('x:true,x:false', 'twice'),
])
def test_parse_stuck_digital_rejects_with_reason(text, match):
    with pytest.raises(ValueError, match=match):
        parse_stuck_digital(text)


@pytest.mark.parametrize('stuck', [{}, {'a': 32767, 'b': -5}, {'s/lower_stop': False, 't': True}])
def test_format_is_the_inverse_of_parsing(stuck):
    text = format_stuck(stuck)
    parse = parse_stuck_digital if any(isinstance(v, bool) for v in stuck.values()) \
        else parse_stuck_adc
    assert parse(text) == stuck


# ----------------------------------------------------------------------------- frames
def test_frames_pass_unchanged_without_a_fault():
    corruptor = FrameCorruptor()
    counts = array('h', [1, -2, 3, 4])
    out, changed = corruptor.adc(ADC_CHANNELS, counts)
    assert out is counts and not changed
    states = [True, False]
    out, changed = corruptor.digital(DIGITAL_CHANNELS, states)
    assert out is states and not changed
    assert corruptor.forwarded == {'adc': 1, 'digital': 1}
    assert corruptor.corrupted == {'adc': 0, 'digital': 0}


def test_stuck_adc_channel_is_forced_and_others_kept():
    corruptor = FrameCorruptor()
    corruptor.set_stuck_adc('accel_lower_arm:32767,gyro_upper_arm:-32768')
    counts = array('h', [1, -2, 3, 4])
    out, changed = corruptor.adc(ADC_CHANNELS, counts)
    assert changed and list(out) == [32767, -2, 3, -32768]
    assert list(counts) == [1, -2, 3, 4], 'the input frame must not be modified in place'
    assert corruptor.corrupted['adc'] == 1
    # a frame already at the stuck values is not counted as corrupted
    out, changed = corruptor.adc(ADC_CHANNELS, [32767, 0, 0, -32768])
    assert not changed and corruptor.corrupted['adc'] == 1
    corruptor.set_stuck_adc('')
    out, changed = corruptor.adc(ADC_CHANNELS, counts)
    assert out is counts and not changed


def test_stuck_digital_input_is_forced():
    corruptor = FrameCorruptor()
    corruptor.digital(DIGITAL_CHANNELS, [False, False])
    corruptor.set_stuck_digital('lower_arm_joint/lower_stop:false')
    out, changed = corruptor.digital(DIGITAL_CHANNELS, [True, True])
    assert changed and out == [False, True]
    out, changed = corruptor.digital(DIGITAL_CHANNELS, [False, True])
    assert not changed


def test_unknown_channels_are_rejected_once_frames_were_seen():
    corruptor = FrameCorruptor()
    assert corruptor.check_stuck_adc('no_such_channel:1') is None   # nothing seen yet
    corruptor.adc(ADC_CHANNELS, [0, 0, 0, 0])
    corruptor.digital(DIGITAL_CHANNELS, [False, False])
    assert 'no_such_channel' in corruptor.check_stuck_adc('no_such_channel:1')
    assert 'not in the frames' in corruptor.check_stuck_digital('base_joint/lower_stop:true')
    assert corruptor.check_stuck_adc('accel_upper_arm:-1') is None
    with pytest.raises(ValueError, match='not in the frames'):
        corruptor.set_stuck_adc('accel_lower_arm:1,bogus:2')
    assert corruptor.stuck_adc == {}, 'a rejected set keeps the old faults'
    with pytest.raises(ValueError, match='int16'):
        corruptor.set_stuck_adc('accel_lower_arm:40000')


def test_malformed_frame_raises():
    corruptor = FrameCorruptor()
    with pytest.raises(ValueError, match='4 channels but 3 values'):
        corruptor.adc(ADC_CHANNELS, [0, 0, 0])
    with pytest.raises(ValueError, match='2 channels but 1 values'):
        corruptor.digital(DIGITAL_CHANNELS, [True])


# ----------------------------------------------------------------------------- node
@pytest.mark.ros
def test_node_forwards_corrupts_on_parameter_and_rejects_bad_sets(ros_graph):
    from crane_common.qos import publisher_qos, sensor_qos
    from crane_msgs.msg import AdcFrame, DigitalInputs
    ros_graph.start('crane_bringup', 'fault_relay', namespace='/crane')
    adc_out = ros_graph.collect(AdcFrame, '/crane/io/adc', sensor_qos())
    digital_out = ros_graph.collect(DigitalInputs, '/crane/io/digital', sensor_qos())
    pub_adc = ros_graph.publisher(AdcFrame, '/crane/io/adc_raw', publisher_qos())
    pub_digital = ros_graph.publisher(DigitalInputs, '/crane/io/digital_raw', publisher_qos())
    ros_graph.wait_for_subscribers(pub_adc)
    ros_graph.wait_for_subscribers(pub_digital)
    ros_graph.wait_for_node('/crane/fault_relay')

    def send(counts, states, stamp_s):
        adc = AdcFrame(channels=list(ADC_CHANNELS), counts=array('h', counts))
        adc.header.stamp.sec = stamp_s
        pub_adc.publish(adc)
        digital = DigitalInputs(channels=list(DIGITAL_CHANNELS), state=states)
        digital.header.stamp.sec = stamp_s
        pub_digital.publish(digital)

    ros_graph.spin_until(lambda: adc_out.last is not None and digital_out.last is not None
                         or send([1, 2, 3, 4], [True, False], 1), 10.0,
                         'the first forwarded frames')
    assert list(adc_out.last.counts) == [1, 2, 3, 4]
    assert adc_out.last.header.stamp.sec == 1, 'stamps are forwarded unchanged'
    assert list(digital_out.last.state) == [True, False]

    results = ros_graph.set_parameters('/crane/fault_relay', {
        'stuck_adc': 'accel_lower_arm:32767', 'stuck_digital': 'lower_arm_joint/lower_stop:0'})
    assert all(r.successful for r in results), [r.reason for r in results]
    # the first phase sent stamp-1 frames until one came back: more may still be in
    # flight, so wait for the frames stamped 2 (seen: a late stamp-1 frame taken for the
    # corrupted one)
    send([1, 2, 3, 4], [True, False], 2)
    ros_graph.spin_until(lambda: adc_out.last.header.stamp.sec == 2, 5.0,
                         'the corrupted ADC frame')
    ros_graph.spin_until(lambda: digital_out.last.header.stamp.sec == 2, 5.0,
                         'the corrupted digital frame')
    assert list(adc_out.last.counts) == [32767, 2, 3, 4]
    assert list(digital_out.last.state) == [False, False]

    for name, value, match in (('stuck_adc', 'accel_lower_arm:99999', 'int16'),
                               ('stuck_adc', 'no_such_channel:1', 'not in the frames'),
                               ('stuck_digital', 'lower_arm_joint/lower_stop:maybe',
                                'true/false'),
                               ('stuck_adc', 5, None)):
        results = ros_graph.set_parameters('/crane/fault_relay', {name: value})
        assert not results[0].successful, (name, value)
        if match is not None:
            assert match in results[0].reason
    assert ros_graph.get_parameters('/crane/fault_relay', ['stuck_adc']) == {
        'stuck_adc': 'accel_lower_arm:32767'}, 'a rejected set keeps the old value'

    ros_graph.set_parameters('/crane/fault_relay', {'stuck_adc': '', 'stuck_digital': ''})
    send([5, 6, 7, 8], [True, True], 3)
    ros_graph.spin_until(lambda: adc_out.last.header.stamp.sec == 3, 5.0,
                         'an ADC frame after the fault cleared')
    assert list(adc_out.last.counts) == [5, 6, 7, 8]
