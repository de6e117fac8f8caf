"""Tests of the plant node over ROS (node process in a private domain, ros_graph fixture)."""

import math
import time

from crane_description.ros_params import command_qos, latched_qos, sensor_qos
from crane_msgs.msg import ActuatorCurrents, AdcFrame, DigitalInputs, WinchCommand, WinchFeedback
from geometry_msgs.msg import PointStamped
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

pytestmark = pytest.mark.ros

PERIOD_NS = 10000000            # 1 / 100 Hz
JOINTS = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']


def ns(stamp):
    return stamp.sec * 1000000000 + stamp.nanosec


def currents_msg(values, stamp=None, joints=None):
    msg = ActuatorCurrents(joints=list(JOINTS if joints is None else joints),
                           current=[float(v) for v in values])
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def wait_quiet(graph, collector, quiet_s=0.4, timeout=15.0):
    """Spin until ``collector`` got nothing new for ``quiet_s`` (the lockstep plant waits)."""
    state = {'count': -1, 'since': time.monotonic()}

    def quiet():
        if len(collector) != state['count']:
            state['count'] = len(collector)
            state['since'] = time.monotonic()
            return False
        return len(collector) > 0 and time.monotonic() - state['since'] > quiet_s

    graph.spin_until(quiet, timeout, 'the lockstep plant to wait for a command')


def test_real_time_samples_share_stamps_and_period(ros_graph):
    adc = ros_graph.collect(AdcFrame, 'io/adc', sensor_qos())
    digital = ros_graph.collect(DigitalInputs, 'io/digital', sensor_qos())
    winch = ros_graph.collect(WinchFeedback, 'io/winch', sensor_qos())
    joints = ros_graph.collect(JointState, 'sim/joint_states', sensor_qos())
    ros_graph.start('crane_sim', 'plant', parameters={'load_mass': 6.0})
    ros_graph.wait_for_messages(adc, 30, timeout=20.0)
    ros_graph.spin_for(0.1)
    stamps = [ns(m.header.stamp) for m in adc.messages]
    assert all(b - a == PERIOD_NS for a, b in zip(stamps, stamps[1:]))
    common = set(stamps) & {ns(m.header.stamp) for m in digital.messages} \
        & {ns(m.header.stamp) for m in winch.messages} \
        & {ns(m.header.stamp) for m in joints.messages}
    assert len(common) >= 20
    assert adc.last.channels == ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm',
                                 'accel_upper_arm']
    assert list(digital.last.channels) == ['lower_arm_joint/lower_stop',
                                           'lower_arm_joint/upper_stop',
                                           'upper_arm_joint/lower_stop',
                                           'upper_arm_joint/upper_stop']
    assert winch.last.brake_engaged and winch.last.wire_on_reel == pytest.approx(99.5)
    assert winch.last.wire_tension == pytest.approx(6.0 * 9.81)
    assert list(joints.last.name) == JOINTS
    assert joints.last.position[1] == pytest.approx(math.pi / 4)
    # stamps look like the node clock (wall) in real time
    assert abs(stamps[-1] * 1e-9 - time.time()) < 5.0


def test_lockstep_advances_exactly_one_period_per_command(ros_graph):
    adc = ros_graph.collect(AdcFrame, 'io/adc', sensor_qos())
    clock = ros_graph.collect(Clock, '/clock', sensor_qos())
    joints = ros_graph.collect(JointState, 'sim/joint_states', sensor_qos())
    ros_graph.start('crane_sim', 'plant', parameters={'lockstep': True,
                                                      'lockstep_timeout': 60.0})
    # no command publisher yet: the plant runs freely; then it waits for our commands
    ros_graph.wait_for_messages(adc, 3, timeout=20.0)
    pub = ros_graph.publisher(ActuatorCurrents, 'io/actuator_currents', command_qos())
    ros_graph.wait_for_subscribers(pub)
    wait_quiet(ros_graph, adc)
    q2_start = joints.last.position[1]
    for _ in range(40):
        last = adc.last.header.stamp
        count = len(adc)
        pub.publish(currents_msg([0.0, 6.0, 0.0], stamp=last))
        ros_graph.spin_until(lambda: len(adc) > count, 10.0, 'the next lockstep sample')
        assert len(adc) == count + 1
        assert ns(adc.last.header.stamp) - ns(last) == PERIOD_NS
        ros_graph.spin_until(lambda: ns(clock.last.clock) == ns(adc.last.header.stamp), 5.0,
                             '/clock of the new sample')
    # a command with a stale stamp does not advance the plant
    count = len(adc)
    pub.publish(currents_msg([0.0, 6.0, 0.0], stamp=clock.messages[0].clock))
    ros_graph.spin_for(0.5)
    assert len(adc) == count
    # +6 A on the lower actuator (model / io sign, above the ~5.5 A breakaway) lifts it
    ros_graph.spin_until(lambda: ns(joints.last.header.stamp) == ns(adc.last.header.stamp),
                         5.0, 'joint states of the last sample')
    assert joints.last.position[1] > q2_start + math.radians(0.2)
    assert joints.last.velocity[1] > 0.0


def test_lockstep_timeout_advances_without_commands(ros_graph):
    adc = ros_graph.collect(AdcFrame, 'io/adc', sensor_qos())
    pub = ros_graph.publisher(ActuatorCurrents, 'io/actuator_currents', command_qos())
    ros_graph.start('crane_sim', 'plant', parameters={'lockstep': True,
                                                      'lockstep_timeout': 0.2})
    ros_graph.wait_for_subscribers(pub)
    ros_graph.wait_for_messages(adc, 1)
    ros_graph.spin_for(0.3)
    count = len(adc)
    ros_graph.spin_for(1.0)
    advanced = len(adc) - count
    assert 2 <= advanced <= 7      # one period per 0.2 s wall timeout


@pytest.mark.parametrize('bad', [
    currents_msg([0.0, float('nan'), 0.0]),
    currents_msg([0.0, float('inf'), 0.0]),
    currents_msg([1.0, 2.0]),
    currents_msg([1.0], joints=['elbow_joint']),
    ActuatorCurrents(joints=[], current=[]),
])
def test_bad_commands_are_rejected_and_the_node_survives(ros_graph, bad):
    joints = ros_graph.collect(JointState, 'sim/joint_states', sensor_qos())
    pub = ros_graph.publisher(ActuatorCurrents, 'io/actuator_currents', command_qos())
    winch_pub = ros_graph.publisher(WinchCommand, 'io/winch_command', command_qos())
    # lab preset: 1 A / 0.5 A stay below breakaway, the pose (and so Q) stays put
    plant = ros_graph.start('crane_sim', 'plant', parameters={'command_timeout': 30.0})
    ros_graph.wait_for_subscribers(pub)
    ros_graph.wait_for_subscribers(winch_pub)
    pub.publish(currents_msg([0.0, 1.0, 0.5]))
    ros_graph.spin_until(lambda: joints.last is not None and joints.last.effort[1] > 0.0, 5.0,
                         'the valid command to apply')
    effort = list(joints.last.effort)
    for _ in range(5):
        pub.publish(bad)
        winch_pub.publish(WinchCommand(mode=7))
        winch_pub.publish(WinchCommand(mode=1, voltage=float('nan')))
        ros_graph.spin_for(0.05)
    ros_graph.spin_for(0.3)
    assert plant.alive()
    last = joints.last
    assert all(math.isfinite(v) for v in list(last.position) + list(last.velocity))
    assert list(last.effort) == pytest.approx(effort, rel=0.05)   # last valid command kept
    log = plant.log_text()
    assert 'rejected io/actuator_currents' in log and 'rejected io/winch_command' in log


def test_command_timeout_and_estop_hold(ros_graph):
    winch = ros_graph.collect(WinchFeedback, 'io/winch', sensor_qos())
    joints = ros_graph.collect(JointState, 'sim/joint_states', sensor_qos())
    pub = ros_graph.publisher(ActuatorCurrents, 'io/actuator_currents', command_qos())
    winch_pub = ros_graph.publisher(WinchCommand, 'io/winch_command', command_qos())
    estop = ros_graph.publisher(Bool, 'estop', latched_qos())
    ros_graph.start('crane_sim', 'plant', parameters={'command_timeout': 0.2,
                                                      'load_mass': 6.0})
    ros_graph.wait_for_subscribers(pub)
    ros_graph.wait_for_subscribers(winch_pub)

    def command():
        pub.publish(currents_msg([0.0, 1.0, 0.5]))
        winch_pub.publish(WinchCommand(mode=WinchCommand.MODE_SPEED, speed=0.02))

    def spin_commanding(predicate, what):
        deadline = time.monotonic() + 10.0
        while not predicate():
            assert time.monotonic() < deadline, what
            command()
            ros_graph.spin_for(0.03)

    spin_commanding(lambda: winch.last is not None and not winch.last.brake_engaged
                    and joints.last.effort[1] > 0.0, 'commands applied')
    # stop commanding: after command_timeout the plant holds
    ros_graph.spin_until(lambda: winch.last.brake_engaged and joints.last.effort[1] == 0.0,
                         10.0, 'hold after the command timeout')
    assert list(joints.last.effort) == [0.0, 0.0, 0.0]
    assert winch.last.wire_speed == 0.0
    # commands again, then estop: hold although commands keep coming
    spin_commanding(lambda: not winch.last.brake_engaged, 'commands applied again')
    estop.publish(Bool(data=True))
    spin_commanding(lambda: winch.last.brake_engaged and joints.last.effort[1] == 0.0,
                    'hold on estop')
    for _ in range(10):
        command()
        ros_graph.spin_for(0.03)
    assert winch.last.brake_engaged and list(joints.last.effort) == [0.0, 0.0, 0.0]
    estop.publish(Bool(data=False))
    spin_commanding(lambda: not winch.last.brake_engaged, 'estop released')


def test_invalid_parameters_are_rejected_with_a_reason(ros_graph):
    ros_graph.start('crane_sim', 'plant')
    ros_graph.wait_for_node('plant')
    cases = [
        ({'frequency': 0.0}, 'frequency'),
        ({'frequency': 30.0}, 'multiple of physics_dt'),
        ({'load_mass': float('nan')}, 'load_mass'),
        ({'load_mass': -2.0}, 'load_mass'),
        ({'command_timeout': float('inf')}, 'command_timeout'),
        ({'preset': 'thesis'}, 'read-only'),
        ({'lockstep': True}, 'read-only'),
    ]
    for values, reason in cases:
        results = ros_graph.set_parameters('plant', values)
        assert not results[0].successful, values
        assert reason in results[0].reason, (values, results[0].reason)
    current = ros_graph.get_parameters('plant', ['frequency', 'load_mass', 'preset',
                                                 'command_timeout'])
    assert current == {'frequency': 100.0, 'load_mass': 0.0, 'preset': 'lab',
                       'command_timeout': 0.5}
    assert ros_graph.set_parameters('plant', {'load_mass': 5.0})[0].successful
    assert ros_graph.get_parameters('plant', ['load_mass'])['load_mass'] == 5.0


def test_load_touchdown_reported_on_sim_load(ros_graph):
    load = ros_graph.collect(PointStamped, 'sim/load', sensor_qos())
    touchdown = ros_graph.collect(Float64, 'sim/touchdown', latched_qos())
    winch = ros_graph.collect(WinchFeedback, 'io/winch', sensor_qos())
    ros_graph.start('crane_sim', 'plant', parameters={
        'load_mass': 6.0, 'ground_height': 0.8, 'lockstep': True, 'lockstep_timeout': 5.0})
    ros_graph.wait_for_messages(load, 1, timeout=20.0)
    ros_graph.wait_for_messages(winch, 1)
    winch_pub = ros_graph.publisher(WinchCommand, 'io/winch_command', command_qos())
    ros_graph.wait_for_subscribers(winch_pub)
    assert load.last.point.z == pytest.approx(1.3796 - 0.5, abs=1e-3)   # 0.5 m below the tip

    def answer():
        # lockstep controller: pay out at 0.1 m/s, stamped with the sample it answers
        if winch.last is not None:
            winch_pub.publish(WinchCommand(header=winch.last.header,
                                           mode=WinchCommand.MODE_SPEED, speed=0.1))
        return len(touchdown) > 0

    deadline = time.monotonic() + 20.0
    while not answer():
        assert time.monotonic() < deadline, ros_graph.logs()
        ros_graph.executor.spin_once(timeout_sec=0.02)
    assert touchdown.last.data == pytest.approx(0.1, abs=0.01)
    ros_graph.spin_until(lambda: winch.last.slack_wire, 5.0, 'slack wire')
    ros_graph.spin_for(0.2)
    assert load.last.point.z == pytest.approx(0.8)
    assert winch.last.wire_tension == 0.0


def test_paused_lockstep_publishes_sample_zero_only_when_released(ros_graph):
    # released without command publishers the plant runs as fast as it can: deep readers,
    # so that the first samples are not overwritten in this node's queue
    deep = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    adc = ros_graph.collect(AdcFrame, 'io/adc', deep)
    clock = ros_graph.collect(Clock, '/clock', deep)
    ros_graph.start('crane_sim', 'plant', parameters={'lockstep': True, 'paused': True,
                                                      'lockstep_timeout': 0.05})
    ros_graph.wait_for_node('/plant')
    ros_graph.spin_until(lambda: adc.subscription.get_publisher_count() > 0, 10.0,
                         'the plant publisher')
    ros_graph.spin_for(0.5)
    assert len(adc) == 0 and len(clock) == 0, 'a paused plant must not publish samples'
    results = ros_graph.set_parameters('/plant', {'paused': False})
    assert results[0].successful
    ros_graph.wait_for_messages(adc, 5, timeout=10.0)
    stamps = [ns(m.header.stamp) for m in adc.messages]
    assert stamps[0] == 0
    assert all(b - a == PERIOD_NS for a, b in zip(stamps, stamps[1:]))


def test_expected_readers_entries_are_parsed_and_checked():
    from crane_sim.plant_node import parse_expected_readers
    assert parse_expected_readers(['']) == {}
    assert parse_expected_readers(['io/adc:2', '/clock:1', 'sim/joint_states:0']) == {
        'io/adc': 2, '/clock': 1, 'sim/joint_states': 0}
    for bad in (['io/adc'], ['io/adc:two'], ['io/other:1'], ['io/adc:-1'], ['io/adc:1e9']):
        with pytest.raises(ValueError):
            parse_expected_readers(bad)


def test_sample_zero_waits_for_the_expected_readers(ros_graph):
    """lockstep_expected_readers: sample 0 waits until the writer matched that many readers.

    A driver sets it from its own graph view (the plant's may lag): without it, sample 0
    went out while the sensor driver's io/adc subscription was not yet in the plant's view
    and the whole chain lost the sample.
    """
    first = ros_graph.collect(AdcFrame, 'io/adc', sensor_qos())
    ros_graph.start('crane_sim', 'plant', parameters={
        'lockstep': True, 'paused': True, 'lockstep_timeout': 4.0,
        'lockstep_expected_readers': ['io/adc:2']})
    ros_graph.wait_for_node('/plant')
    ros_graph.spin_until(lambda: first.subscription.get_publisher_count() > 0, 10.0,
                         'the plant publisher')
    assert ros_graph.set_parameters('/plant', {'paused': False})[0].successful
    ros_graph.spin_for(1.0)
    assert len(first) == 0, 'sample 0 went out with 1 of the 2 expected io/adc readers'
    second = ros_graph.collect(AdcFrame, 'io/adc', sensor_qos())
    start = time.monotonic()
    ros_graph.wait_for_messages(second, 1, timeout=3.0)
    assert time.monotonic() - start < 3.0          # before the 4 s lockstep_timeout
    assert ns(second.messages[0].header.stamp) == 0
    ros_graph.wait_for_messages(first, 1, timeout=3.0)
    assert ns(first.messages[0].header.stamp) == 0
    assert not ros_graph.set_parameters(
        '/plant', {'lockstep_expected_readers': ['io/nothing:1']})[0].successful
