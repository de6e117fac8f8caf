"""Tests of crane_bringup.replay: recorded io/* topics re-published at the recorded timing."""

import sys
import threading
import time

from builtin_interfaces.msg import Time
from crane_bringup.recording import RecordingWriter, serialize_message_exact
from crane_bringup.replay import replay, Replayer, select_topics
from crane_msgs.msg import AdcFrame, DigitalInputs, WinchFeedback
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

PERIOD_NS = 20_000_000          # 50 Hz
SIM_START_NS = 100_000_000_000  # stamps: sim time from 100 s
LOG_START_NS = 1_700_000_000_000_000_000
COUNT = 20                      # io/adc and io/winch messages; io/digital every 4th


def stamp(ns):
    """Return a builtin_interfaces/Time of ``ns`` nanoseconds."""
    return Time(sec=ns // 1000000000, nanosec=ns % 1000000000)


def expected_messages():
    """Return ``{topic: [message, ...]}`` and the stamps of the test recording."""
    messages = {'/crane/io/adc': [], '/crane/io/digital': [], '/crane/io/winch': [],
                '/crane/sim/joint_states': []}
    for k in range(COUNT):
        header = Header(stamp=stamp(SIM_START_NS + k * PERIOD_NS))
        messages['/crane/io/adc'].append(AdcFrame(header=header, channels=['gyro'],
                                                  counts=[100 + k]))
        messages['/crane/io/winch'].append(WinchFeedback(header=header, wire_on_reel=0.1 * k))
        messages['/crane/sim/joint_states'].append(JointState(header=header, name=['a'],
                                                              position=[float(k)]))
        if k % 4 == 0:
            messages['/crane/io/digital'].append(DigitalInputs(
                header=header, channels=['base_joint/lower_stop'], state=[k % 8 == 0]))
    return messages


@pytest.fixture
def recording(tmp_path):
    """Write the test recording and return its path; log time = stamp + 1 ms + offset."""
    path = str(tmp_path / 'io_run.mcap')
    messages = expected_messages()
    types = {'/crane/io/adc': 'crane_msgs/msg/AdcFrame',
             '/crane/io/digital': 'crane_msgs/msg/DigitalInputs',
             '/crane/io/winch': 'crane_msgs/msg/WinchFeedback',
             '/crane/sim/joint_states': 'sensor_msgs/msg/JointState'}
    with RecordingWriter(path) as writer:
        for topic, type_name in types.items():
            writer.add_topic(topic, type_name)
        for offset, (topic, items) in enumerate(messages.items()):
            for msg in items:
                stamp_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                log_ns = LOG_START_NS + (stamp_ns - SIM_START_NS) + 1_000_000 + offset
                writer.write(topic, serialize_message_exact(msg), log_ns, stamp_ns)
    return path


def collectors(ros_graph, topics):
    """Subscribe deep RELIABLE collectors, so that the test drops nothing replay sends."""
    qos = QoSProfile(depth=200, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE)
    return {topic: ros_graph.collect(msg_type, topic, qos) for topic, msg_type in topics.items()}


IO_TYPES = {'/crane/io/adc': AdcFrame, '/crane/io/digital': DigitalInputs,
            '/crane/io/winch': WinchFeedback}


def check_replayed(received, expected):
    """Per topic: same count, order and content as recorded."""
    for topic in IO_TYPES:
        assert len(received[topic]) == len(expected[topic]), topic
        assert received[topic].messages == expected[topic], topic


def test_select_topics():
    recorded = {'/crane/io/adc', '/crane/io/winch', '/crane/sim/joint_states', '/clock'}
    assert select_topics(recorded) == ['/crane/io/adc', '/crane/io/winch']
    assert select_topics(recorded, ['/clock', 'sim/joint_states']) == [
        '/clock', '/crane/sim/joint_states']
    with pytest.raises(ValueError, match='none of io/digital is in the recording'):
        select_topics(recorded, ['io/digital'])


@pytest.mark.ros
def test_bad_rate_is_rejected(ros_graph, recording):
    with pytest.raises(ValueError, match='rate must be a finite number > 0'):
        Replayer(recording, node=ros_graph.node, rate=0.0)
    with pytest.raises(ValueError, match='rate must be'):
        Replayer(recording, node=ros_graph.node, rate=float('nan'))


@pytest.mark.ros
def test_replay_function_in_a_thread(ros_graph, recording):
    received = collectors(ros_graph, IO_TYPES)
    result = {}
    rate = 4.0

    def play():
        result['counts'] = replay(recording, rate=rate, context=ros_graph.context,
                                  wait_for_subscribers_s=10.0)

    thread = threading.Thread(target=play)
    thread.start()
    try:
        expected = expected_messages()
        ros_graph.spin_until(
            lambda: all(len(received[t]) >= len(expected[t]) for t in IO_TYPES), 15.0,
            'every replayed io message')
    finally:
        thread.join(10.0)
    assert not thread.is_alive()
    assert result['counts'] == {t: len(expected[t]) for t in IO_TYPES}
    check_replayed(received, expected)
    # Recorded timing, 4x: the 19 periods of io/adc take >= 0.38 s / 4 (minus jitter).
    adc = received['/crane/io/adc'].arrival
    assert adc[-1] - adc[0] >= (COUNT - 1) * PERIOD_NS * 1e-9 / rate - 0.03


@pytest.mark.ros
def test_replay_process_with_clock_and_remap(ros_graph, recording):
    topics = dict(IO_TYPES)
    topics['/replayed/adc'] = AdcFrame
    topics['/sim_out'] = JointState
    received = collectors(ros_graph, topics)
    clock = ros_graph.collect(Clock, '/clock', QoSProfile(
        depth=200, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE))
    process = ros_graph.start_process(
        [sys.executable, '-m', 'crane_bringup.replay', recording, '--rate', '2', '--clock',
         '--topics', 'io/adc', 'io/digital', 'io/winch', '/crane/sim/joint_states',
         '-r', '/crane/io/adc:=/replayed/adc', '-r', '/crane/sim/joint_states:=/sim_out',
         '--wait-for-subscribers', '10'], label='replay')
    process.expected_exit = True
    expected = expected_messages()
    start = time.monotonic()
    ros_graph.spin_until(lambda: len(received['/replayed/adc']) >= COUNT, 20.0,
                         'replayed io/adc on /replayed/adc')
    ros_graph.spin_until(lambda: not process.alive(), 10.0, 'the replay process to end')
    ros_graph.spin_for(0.1)
    assert process.returncode == 0, process.log_text()
    assert received['/replayed/adc'].messages == expected['/crane/io/adc']
    assert len(received['/crane/io/adc']) == 0   # remapped away
    for topic in ('/crane/io/digital', '/crane/io/winch'):
        assert received[topic].messages == expected[topic], topic
    # /clock: every distinct recorded stamp once, increasing.
    stamps = [c.clock.sec * 10**9 + c.clock.nanosec for c in clock.messages]
    assert stamps == [SIM_START_NS + k * PERIOD_NS for k in range(COUNT)]
    assert received['/sim_out'].messages == expected['/crane/sim/joint_states']
    assert '20  /crane/sim/joint_states' in process.log_text()
    assert time.monotonic() - start >= (COUNT - 1) * PERIOD_NS * 1e-9 / 2.0 - 0.03
