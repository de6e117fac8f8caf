"""Tests of crane_bringup.recording: MCAP writer, Recorder, readers, series()."""

import pathlib
import signal
import sys

from builtin_interfaces.msg import Time
from crane_bringup.recording import (
    DEFINITION_SEPARATOR, FieldError, header_stamp_ns, message_definition, mcap_files,
    parse_field_path, read_messages, read_raw, Recorder, recording_info, RecordingWriter,
    serialize_message_exact, series, type_description_hash)
from crane_msgs.msg import AdcFrame, WinchFeedback
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header

JOINTS = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']
START_NS = 1_700_000_000_000_000_000


def stamp(ns):
    """Return a builtin_interfaces/Time of ``ns`` nanoseconds."""
    return Time(sec=ns // 1000000000, nanosec=ns % 1000000000)


def adc(k):
    """Return AdcFrame number ``k`` (known content)."""
    return AdcFrame(header=Header(stamp=stamp(START_NS + k * 10_000_000), frame_id='plc'),
                    channels=['gyro_lower_arm', 'accel_upper_arm'], counts=[k, -1000 - k])


def joints(k):
    """Return JointState number ``k`` (known content)."""
    return JointState(header=Header(stamp=stamp(START_NS + k * 10_000_000)), name=JOINTS,
                      position=[0.01 * k, 0.5 + 0.1 * k, -0.25 * k], velocity=[1.0, 2.0, 3.0])


def winch(k):
    """Return WinchFeedback number ``k`` (known content)."""
    return WinchFeedback(header=Header(stamp=stamp(START_NS + k * 10_000_000)),
                         wire_on_reel=3.0 - 0.01 * k, wire_speed=0.01, brake_engaged=k % 2 == 0)


def write_recording(path, count=5):
    """Write a recording of adc, joint_states, winch, speed topics; return its path."""
    with RecordingWriter(path) as writer:
        writer.add_topic('/crane/io/adc', 'crane_msgs/msg/AdcFrame')
        writer.add_topic('/crane/sim/joint_states', 'sensor_msgs/JointState')
        writer.add_topic('/crane/io/winch', 'crane_msgs/msg/WinchFeedback')
        writer.add_topic('/crane/winch/speed_reference', 'std_msgs/msg/Float64')
        for k in range(count):
            log_ns = START_NS + k * 10_000_000 + 1_000_000   # received 1 ms after the stamp
            writer.write('/crane/io/adc', serialize_message_exact(adc(k)), log_ns,
                         START_NS + k * 10_000_000)
            writer.write('/crane/sim/joint_states', serialize_message_exact(joints(k)), log_ns + 1,
                         START_NS + k * 10_000_000)
            writer.write('/crane/io/winch', serialize_message_exact(winch(k)), log_ns + 2,
                         START_NS + k * 10_000_000)
            writer.write('/crane/winch/speed_reference',
                         serialize_message_exact(Float64(data=-0.5 * k)), log_ns + 3)
    return path


# -- message definitions -------------------------------------------------------------------
@pytest.mark.parametrize('type_name, nested', [
    ('crane_msgs/msg/AdcFrame', ['std_msgs/Header', 'builtin_interfaces/Time']),
    ('sensor_msgs/msg/JointState', ['std_msgs/Header', 'builtin_interfaces/Time']),
    ('sensor_msgs/msg/Imu', ['std_msgs/Header', 'builtin_interfaces/Time',
                             'geometry_msgs/Quaternion', 'geometry_msgs/Vector3']),
    ('std_msgs/msg/Float64', []),
])
def test_message_definition_holds_every_nested_type_once(type_name, nested):
    text = message_definition(type_name)
    assert text.count(DEFINITION_SEPARATOR) == len(nested)
    for name in nested:
        assert text.count('%s\nMSG: %s\n' % (DEFINITION_SEPARATOR, name)) == 1, name
    assert 'MSG: %s' % type_name.replace('/msg/', '/') not in text
    assert 'builtin_interfaces/Time stamp' in text if nested else 'float64 data' in text


def test_message_definition_starts_with_the_msg_file():
    text = message_definition('crane_msgs/AdcFrame')
    first = text.split('\n' + DEFINITION_SEPARATOR)[0]
    assert 'std_msgs/Header header' in first and 'int16[] counts' in first
    assert 'MSG:' not in first


def test_message_definition_is_byte_exact_rosbag2_layout():
    """Match rosbag2: root text, then per dependency (sorted, depth first) newline, '=', MSG."""
    from ament_index_python.packages import get_package_share_directory

    def msg_text(package, name):
        path = pathlib.Path(get_package_share_directory(package)) / 'msg' / (name + '.msg')
        return path.read_text(encoding='utf-8')

    def block(type_name):
        package, name = type_name.split('/')
        return '\n%s\nMSG: %s\n%s' % (DEFINITION_SEPARATOR, type_name, msg_text(package, name))

    expected = (msg_text('geometry_msgs', 'PointStamped') + block('geometry_msgs/Point')
                + block('std_msgs/Header') + block('builtin_interfaces/Time'))
    assert message_definition('geometry_msgs/msg/PointStamped') == expected


def test_definition_hashes_like_rosidl():
    """The text parses back (rosbags) to the type whose RIHS01 rosidl computed."""
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    for type_name in ('crane_msgs/msg/AdcFrame', 'crane_msgs/msg/WinchFeedback',
                      'sensor_msgs/msg/JointState', 'std_msgs/msg/Float64'):
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(message_definition(type_name), type_name))
        assert type_description_hash(type_name).startswith('RIHS01_')
        assert store.hash_rihs01(type_name) == type_description_hash(type_name)


def test_unknown_type_is_a_lookup_error():
    with pytest.raises(LookupError, match='no_such_pkg'):
        message_definition('no_such_pkg/msg/Thing')
    with pytest.raises(ValueError, match='not pkg/msg/Type'):
        message_definition('Thing')


@pytest.mark.parametrize('msg', [JointState(), joints(3), adc(2), Float64(data=2.5), winch(1)])
def test_exact_serialization_is_what_a_strict_reader_accepts(msg):
    from rclpy.serialization import serialize_message
    from rosbags.typesys import get_typestore, Stores
    data = serialize_message_exact(msg)
    assert len(data) <= len(serialize_message(msg))
    assert deserialize_message(data, type(msg)) == msg
    with pytest.raises(Exception):
        deserialize_message(data[:-1], type(msg))
    store = get_typestore(Stores.ROS2_JAZZY)
    if type(msg).__module__.startswith(('std_msgs', 'sensor_msgs')):
        name = '%s/msg/%s' % (type(msg).__module__.split('.')[0], type(msg).__name__)
        store.deserialize_cdr(data, name)   # raises on a size mismatch


def test_header_stamp_is_read_from_the_cdr_bytes():
    data = serialize_message_exact(adc(7))
    assert header_stamp_ns(data) == START_NS + 70_000_000
    assert header_stamp_ns(b'\x00\x01') is None


# -- writer and readers ----------------------------------------------------------------------
@pytest.mark.parametrize('name', ['run.mcap', 'run'])
def test_written_recording_reads_back(tmp_path, name):
    path = write_recording(str(tmp_path / name))
    if name == 'run':
        assert (tmp_path / 'run' / 'metadata.yaml').is_file()
        assert mcap_files(path) == [str(tmp_path / 'run' / 'run_0.mcap')]
    info = recording_info(path)
    assert info['message_count'] == 20
    assert info['topics']['/crane/io/adc'] == ('crane_msgs/msg/AdcFrame', 5)
    assert info['start_ns'] == START_NS + 1_000_000
    records = list(read_messages(path, topics=['/crane/io/adc', '/crane/io/winch']))
    assert [r[0] for r in records] == ['/crane/io/adc', '/crane/io/winch'] * 5
    for k, (topic, type_name, log_ns, msg) in enumerate(records[::2]):
        assert type_name == 'crane_msgs/msg/AdcFrame'
        assert log_ns == START_NS + k * 10_000_000 + 1_000_000
        assert msg == adc(k)
    winch_msgs = [r[3] for r in records[1::2]]
    assert winch_msgs == [winch(k) for k in range(5)]
    raw = list(read_raw(path, ['/crane/sim/joint_states']))
    assert [r.publish_time_ns for r in raw] == [START_NS + k * 10_000_000 for k in range(5)]
    # (compare decoded: CDR padding bytes are not initialised by the serializer)
    assert deserialize_message(raw[2].data, JointState) == joints(2)


def test_dynamic_decoding_needs_no_message_classes(tmp_path):
    path = write_recording(str(tmp_path / 'dyn.mcap'), count=3)
    messages = [m for _, _, _, m in read_messages(
        path, ['/crane/sim/joint_states'], decode='dynamic')]
    assert not isinstance(messages[0], JointState)
    assert list(messages[2].name) == JOINTS
    np.testing.assert_allclose(messages[2].position, joints(2).position)


@pytest.mark.parametrize('name', ['bag.mcap', 'bag'])
def test_rosbags_reads_the_recording_and_checks_type_hashes(tmp_path, name):
    from rosbags.highlevel import AnyReader
    path = write_recording(str(tmp_path / name), count=4)
    with AnyReader([pathlib.Path(path)]) as reader:   # raises on a type hash mismatch
        assert {c.topic: c.msgtype for c in reader.connections} == {
            '/crane/io/adc': 'crane_msgs/msg/AdcFrame',
            '/crane/sim/joint_states': 'sensor_msgs/msg/JointState',
            '/crane/io/winch': 'crane_msgs/msg/WinchFeedback',
            '/crane/winch/speed_reference': 'std_msgs/msg/Float64'}
        assert reader.message_count == 16
        values = {}
        for connection, timestamp, data in reader.messages():
            msg = reader.deserialize(data, connection.msgtype)
            values.setdefault(connection.topic, []).append((timestamp, msg))
    assert [m.counts.tolist() for _, m in values['/crane/io/adc']] == [
        [k, -1000 - k] for k in range(4)]
    assert [m.data for _, m in values['/crane/winch/speed_reference']] == [
        -0.5 * k for k in range(4)]
    assert values['/crane/io/winch'][3][1].wire_on_reel == pytest.approx(2.97)
    assert values['/crane/sim/joint_states'][1][1].header.stamp.nanosec == 10_000_000


def test_writer_refuses_bad_input(tmp_path):
    writer = RecordingWriter(str(tmp_path / 'x.mcap'))
    writer.add_topic('/a', 'std_msgs/msg/Float64')
    with pytest.raises(ValueError, match='not added'):
        writer.write('/b', b'\x00\x01\x00\x00', 1)
    with pytest.raises(ValueError, match='recorded as std_msgs/msg/Float64'):
        writer.add_topic('/a', 'std_msgs/msg/Bool')
    with pytest.raises(ValueError, match='negative'):
        writer.write('/a', serialize_message_exact(Float64()), -5)
    writer.close()
    with pytest.raises(ValueError, match='exists already'):
        RecordingWriter(str(tmp_path / 'x.mcap'))
    with pytest.raises(ValueError, match='compression'):
        RecordingWriter(str(tmp_path / 'y.mcap'), compression='gzip')


# -- series ----------------------------------------------------------------------------------
def test_series_extracts_nested_fields_and_indices(tmp_path):
    path = write_recording(str(tmp_path / 's.mcap'), count=6)
    t, y = series(path, '/crane/sim/joint_states', 'position[1]')
    np.testing.assert_allclose(y, [0.5 + 0.1 * k for k in range(6)])
    np.testing.assert_allclose(t, [0.01 * k + 1e-9 for k in range(6)], atol=1e-12)
    _, y_named = series(path, '/crane/sim/joint_states', 'position[upper_arm_joint]')
    np.testing.assert_allclose(y_named, [-0.25 * k for k in range(6)])
    _, last = series(path, '/crane/sim/joint_states', 'velocity[-1]')
    np.testing.assert_allclose(last, 3.0)
    t_stamp, wire = series(path, '/crane/io/winch', 'wire_on_reel', time_source='stamp')
    np.testing.assert_allclose(wire, [3.0 - 0.01 * k for k in range(6)])
    np.testing.assert_allclose(t_stamp, [0.01 * k - 0.001 for k in range(6)], atol=1e-12)
    _, counts = series(path, '/crane/io/adc', 'counts[accel_upper_arm]')
    np.testing.assert_array_equal(counts, [-1000 - k for k in range(6)])
    _, stamps = series(path, '/crane/io/adc', 'header.stamp')
    np.testing.assert_allclose(stamps - stamps[0], [0.01 * k for k in range(6)], atol=1e-6)
    _, brake = series(path, '/crane/io/winch', 'brake_engaged')
    np.testing.assert_array_equal(brake, [1, 0, 1, 0, 1, 0])


def test_series_missing_entries_are_nan_bad_paths_raise(tmp_path):
    path = write_recording(str(tmp_path / 'bad.mcap'), count=2)
    _, y = series(path, '/crane/sim/joint_states', 'position[7]')
    assert np.isnan(y).all() and y.size == 2
    with pytest.raises(FieldError, match="field 'positon'"):
        series(path, '/crane/sim/joint_states', 'positon[1]')
    with pytest.raises(FieldError, match='not a number'):
        series(path, '/crane/sim/joint_states', 'position')
    with pytest.raises(ValueError, match='topic /nope is not in'):
        series(path, '/nope', 'data')
    with pytest.raises(ValueError, match="time_source"):
        series(path, '/crane/io/adc', 'counts[0]', time_source='wall')


@pytest.mark.parametrize('text, tokens', [
    ('position[1]', [('position', [1])]),
    ('header.stamp.sec', [('header', []), ('stamp', []), ('sec', [])]),
    ('a[2][-1].b[lower_arm_joint]', [('a', [2, -1]), ('b', ['lower_arm_joint'])]),
])
def test_parse_field_path(text, tokens):
    assert parse_field_path(text) == tokens


@pytest.mark.parametrize('text', ['', 'a..b', 'pos[1', '1abc', 'a[]'])
def test_parse_field_path_rejects(text):
    with pytest.raises(ValueError):
        parse_field_path(text)


# -- Recorder in a ROS graph -----------------------------------------------------------------
@pytest.mark.ros
def test_recorder_round_trip_in_a_ros_graph(ros_graph, tmp_path):
    from crane_common.qos import sensor_qos
    from rosbags.highlevel import AnyReader
    pubs = {
        '/crane/io/adc': ros_graph.publisher(AdcFrame, '/crane/io/adc', sensor_qos()),
        '/crane/sim/joint_states': ros_graph.publisher(JointState, '/crane/sim/joint_states',
                                                       sensor_qos()),
        '/crane/winch/speed_reference': ros_graph.publisher(
            Float64, '/crane/winch/speed_reference', 10),
    }
    outside = ros_graph.publisher(Float64, '/elsewhere', 10)
    path = str(tmp_path / 'graph_run')
    recorder = Recorder(path, node=ros_graph.node, namespace='/crane',
                        discovery_period_s=0.1)
    try:
        ros_graph.spin_until(lambda: recorder.subscribed_topics == sorted(pubs), 10.0,
                             'the recorder to subscribe to %s' % sorted(pubs))
        for publisher in pubs.values():
            ros_graph.wait_for_subscribers(publisher, count_own=True)   # the recorder's
        count = 8
        for k in range(count):
            pubs['/crane/io/adc'].publish(adc(k))
            pubs['/crane/sim/joint_states'].publish(joints(k))
            pubs['/crane/winch/speed_reference'].publish(Float64(data=0.25 * k))
            outside.publish(Float64(data=1.0))
            ros_graph.spin_for(0.005)
        ros_graph.spin_until(lambda: recorder.counts == {topic: count for topic in pubs},
                             10.0, '%d messages per topic recorded' % count)
    finally:
        recorder.close()
    by_topic = {}
    for topic, type_name, log_ns, msg in read_messages(path):
        by_topic.setdefault(topic, []).append((type_name, log_ns, msg))
    assert sorted(by_topic) == sorted(pubs)
    assert [m for _, _, m in by_topic['/crane/io/adc']] == [adc(k) for k in range(count)]
    assert [m for _, _, m in by_topic['/crane/sim/joint_states']] == [
        joints(k) for k in range(count)]
    assert [m.data for _, _, m in by_topic['/crane/winch/speed_reference']] == [
        0.25 * k for k in range(count)]
    assert by_topic['/crane/io/adc'][0][0] == 'crane_msgs/msg/AdcFrame'
    # publish_time = header stamp; log_time = receive time (node clock, now-ish).
    raw = list(read_raw(path, ['/crane/io/adc']))
    assert [r.publish_time_ns for r in raw] == [START_NS + k * 10_000_000 for k in range(count)]
    now_ns = ros_graph.node.get_clock().now().nanoseconds
    assert all(now_ns - 60e9 < r.log_time_ns <= now_ns for r in raw)
    with AnyReader([pathlib.Path(path)]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections}['/crane/sim/joint_states'] \
            == 'sensor_msgs/msg/JointState'
        schema = [c for c in reader.connections if c.topic == '/crane/io/adc'][0].msgdef.data
        assert 'MSG: std_msgs/Header' in schema and 'MSG: builtin_interfaces/Time' in schema
        # The publishers' QoS as discovery reports it (no history / depth over DDS).
        adc_connection = [c for c in reader.connections if c.topic == '/crane/io/adc'][0]
        assert adc_connection.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'
        for connection, _, data in reader.messages():   # wire bytes: strict CDR sizes
            reader.deserialize(data, connection.msgtype)
    _, y = series(path, '/crane/sim/joint_states', 'position[lower_arm_joint]')
    np.testing.assert_allclose(y, [0.5 + 0.1 * k for k in range(count)])


@pytest.mark.ros
def test_recorder_logs_sim_time(ros_graph, tmp_path):
    path = str(tmp_path / 'sim.mcap')
    clock_pub = ros_graph.publisher(Clock, '/clock', 10)
    float_pub = ros_graph.publisher(Float64, '/crane/winch/speed_reference', 10)
    recorder = Recorder(path, topics=['/crane/winch/speed_reference'],
                        context=ros_graph.context, use_sim_time=True, discovery_period_s=0.1)
    ros_graph.executor.add_node(recorder.node)
    sim_ns = [5_000_000_000, 5_010_000_000, 7_250_000_000]
    try:
        ros_graph.spin_until(lambda: recorder.subscribed_topics == [float_pub.topic_name],
                             10.0, 'the recorder subscription')
        ros_graph.wait_for_subscribers(float_pub)
        ros_graph.wait_for_subscribers(clock_pub)
        for k, ns in enumerate(sim_ns):
            clock_pub.publish(Clock(clock=stamp(ns)))
            ros_graph.spin_until(lambda: recorder.node.get_clock().now().nanoseconds == ns,
                                 10.0, 'the recorder clock at %d ns' % ns)
            float_pub.publish(Float64(data=float(k)))
            ros_graph.spin_until(lambda: recorder.counts[float_pub.topic_name] == k + 1,
                                 10.0, 'message %d recorded' % k)
    finally:
        ros_graph.executor.remove_node(recorder.node)
        recorder.close()
    raw = list(read_raw(path))
    assert [r.log_time_ns for r in raw] == sim_ns
    assert [r.publish_time_ns for r in raw] == sim_ns   # no header: receive time
    t, y = series(path, '/crane/winch/speed_reference', 'data')
    np.testing.assert_allclose(t, [0.0, 0.01, 2.25])
    np.testing.assert_allclose(y, [0.0, 1.0, 2.0])


@pytest.mark.ros
def test_recorder_log_time_keeps_up_with_the_sample_stamps(ros_graph, tmp_path):
    """``sample_clock_topics``: no log time before the newest sample out.

    For a plant that sends /clock with every N-th sample only (``lockstep_clock_period``).
    """
    path = str(tmp_path / 'samples.mcap')
    clock_pub = ros_graph.publisher(Clock, '/clock', 10)
    adc_pub = ros_graph.publisher(AdcFrame, '/crane/io/adc', 10)
    float_pub = ros_graph.publisher(Float64, '/crane/winch/speed_reference', 10)
    topics = ['/crane/io/adc', '/crane/winch/speed_reference']
    recorder = Recorder(path, topics=topics, context=ros_graph.context, use_sim_time=True,
                        discovery_period_s=0.1, sample_clock_topics=['/crane/io/adc'])
    ros_graph.executor.add_node(recorder.node)
    ms = 1_000_000
    try:
        ros_graph.spin_until(lambda: sorted(recorder.subscribed_topics) == topics, 10.0,
                             'the recorder subscriptions')
        for pub in (clock_pub, adc_pub, float_pub):
            ros_graph.wait_for_subscribers(pub)
        recorded = 0
        # /clock 10 ms; samples 10, 20, 30 ms, each followed by a reference; /clock 50 ms
        # and a reference; a sample stamped 40 ms (older than the clock) and a reference
        steps = [('clock', 10), ('adc', 10), ('float', 0), ('adc', 20), ('float', 1),
                 ('adc', 30), ('float', 2), ('clock', 50), ('float', 3), ('adc', 40),
                 ('float', 4)]
        for kind, value in steps:
            if kind == 'clock':
                clock_pub.publish(Clock(clock=stamp(value * ms)))
                ros_graph.spin_until(
                    lambda: recorder.node.get_clock().now().nanoseconds == value * ms,
                    10.0, 'the recorder clock at %d ms' % value)
                continue
            if kind == 'adc':
                adc_pub.publish(AdcFrame(header=Header(stamp=stamp(value * ms))))
            else:
                float_pub.publish(Float64(data=float(value)))
            recorded += 1
            ros_graph.spin_until(lambda: sum(recorder.counts.values()) == recorded, 10.0,
                                 'message %d recorded' % recorded)
    finally:
        ros_graph.executor.remove_node(recorder.node)
        recorder.close()
    log_ms = [(r.topic, r.log_time_ns // ms) for r in read_raw(path)]
    adc, ref = topics
    assert sorted(log_ms, key=lambda entry: entry[1]) == [
        (adc, 10), (ref, 10), (adc, 20), (ref, 20), (adc, 30), (ref, 30), (ref, 50),
        (adc, 50), (ref, 50)], log_ms


@pytest.mark.ros
def test_record_command_finishes_the_file_on_ctrl_c(ros_graph, tmp_path):
    path = str(tmp_path / 'cli_run')
    publisher = ros_graph.publisher(WinchFeedback, '/crane/io/winch', 10)
    process = ros_graph.start_process(
        [sys.executable, '-m', 'crane_bringup.recording', '-o', path, '--namespace', '/crane'],
        label='record')
    ros_graph.wait_for_subscribers(publisher, timeout=15.0)
    for k in range(10):
        publisher.publish(winch(k))
    ros_graph.spin_until(lambda: 'recorded 10 messages on 1 topics' in process.log_text(),
                         10.0, 'the recorder to report 10 messages')
    process.expected_exit = True
    process.signal(signal.SIGINT)
    ros_graph.spin_until(lambda: not process.alive(), 10.0, 'crane record to stop')
    assert process.returncode == 0, process.log_text()
    assert '10  /crane/io/winch' in process.log_text()
    _, wire = series(path, '/crane/io/winch', 'wire_on_reel')
    np.testing.assert_allclose(wire, [3.0 - 0.01 * k for k in range(10)])
    assert 'no topic matched' not in process.log_text()


@pytest.mark.ros
def test_record_command_with_nothing_to_record_says_why(ros_graph, tmp_path):
    """No lab in the domain: an empty recording, and a hint instead of silence."""
    process = ros_graph.start_process(
        [sys.executable, '-m', 'crane_bringup.recording', '-o', str(tmp_path / 'empty'),
         '--namespace', '/crane', '--duration', '1'], label='record')
    process.expected_exit = True
    ros_graph.spin_until(lambda: not process.alive(), 20.0, 'crane record to end')
    assert process.returncode == 0, process.log_text()
    assert '0 messages in' in process.log_text()
    assert 'no topic matched: is the lab running, in this ROS_DOMAIN_ID (%d)' % (
        ros_graph.domain_id) in process.log_text()
