"""Tests of the plant node over ROS (node process in a private domain, ros_graph fixture)."""

import math
import time

from builtin_interfaces.msg import Time
from crane_common.qos import command_qos, latched_qos, sensor_qos
from crane_description.parameters import load_parameters
from crane_estimation.sensors import SensorDecoder, tilt_angle_rad
from crane_msgs.msg import ActuatorCurrents, AdcFrame, DigitalInputs, WinchCommand, WinchFeedback
from geometry_msgs.msg import PointStamped, Vector3Stamped
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

pytestmark = pytest.mark.ros

PERIOD_NS = 10000000            # 1 / 100 Hz
JOINTS = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']
DEG = math.pi / 180.0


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
    # on the 10 ms grid of the node clock: one period apart, except where a tick came
    # more than a period late on the busy host - the plant then simulates the missed
    # periods without publishing them (plant_node._on_timer), a gap of whole periods
    # (seen once in a clean-clone CI run during the start-up)
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert all(step > 0 and step % PERIOD_NS == 0 for step in steps), steps
    assert sorted(steps)[len(steps) // 2] == PERIOD_NS, steps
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


def test_hold_until_commanded_keeps_the_start_state_until_the_first_command(ros_graph):
    """Thesis preset in real time: its crane has no self-locking; held until commanded."""
    joints = ros_graph.collect(JointState, 'sim/joint_states', sensor_qos())
    ros_graph.start('crane_sim', 'plant', parameters={
        'preset': 'thesis', 'load_mass': 16.0, 'hold_until_commanded': True})
    ros_graph.wait_for_messages(joints, 50, timeout=20.0)     # 0.5 s of samples ...
    stamps = [ns(m.header.stamp) for m in joints.messages]
    assert stamps[-1] - stamps[0] >= 40 * PERIOD_NS           # ... that go on
    for msg in joints.messages:                                # of the crane standing still
        assert msg.position[1] == pytest.approx(math.pi / 4, abs=1e-12)
        assert msg.position[2] == pytest.approx(-math.pi / 4, abs=1e-12)
        assert msg.velocity[1] == 0.0 and msg.velocity[2] == 0.0
    pub = ros_graph.publisher(ActuatorCurrents, 'io/actuator_currents', command_qos())
    ros_graph.wait_for_subscribers(pub)
    pub.publish(currents_msg([0.0, 0.0, 0.0]))   # the first command: 0 A, and it falls
    ros_graph.spin_until(lambda: joints.last.position[1] < math.pi / 4 - 2 * DEG, 10.0,
                         'the unpowered frictionless lower arm to fall')
    assert 'first actuator command: the simulation starts' in ros_graph.logs()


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


def test_lockstep_clock_period_sends_clock_with_every_nth_sample(ros_graph):
    """``lockstep_clock_period: 3``: /clock for samples 0, 3, 6, ... and io/adc for all."""
    deep = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    adc = ros_graph.collect(AdcFrame, 'io/adc', deep)
    clock = ros_graph.collect(Clock, '/clock', deep)
    pub = ros_graph.publisher(ActuatorCurrents, 'io/actuator_currents', command_qos())
    ros_graph.start('crane_sim', 'plant', parameters={
        'lockstep': True, 'lockstep_timeout': 60.0, 'lockstep_clock_period': 3,
        'paused': True, 'lockstep_required_commands': ['io/actuator_currents']})
    ros_graph.wait_for_subscribers(pub)
    ros_graph.spin_until(lambda: adc.subscription.get_publisher_count() > 0
                         and clock.subscription.get_publisher_count() > 0, 10.0,
                         'the plant publishers')
    assert ros_graph.set_parameters('/plant', {'paused': False})[0].successful
    ros_graph.wait_for_messages(adc, 1, timeout=20.0)
    for _ in range(12):
        count = len(adc)
        pub.publish(currents_msg([0.0, 0.0, 0.0], stamp=adc.last.header.stamp))
        ros_graph.spin_until(lambda: len(adc) > count, 10.0, 'the next lockstep sample')
    ros_graph.spin_for(0.3)
    samples = [ns(m.header.stamp) for m in adc.messages]
    assert samples == [k * PERIOD_NS for k in range(len(samples))], samples
    assert len(samples) >= 13
    clocks = [ns(m.clock) for m in clock.messages]
    assert clocks == [k * PERIOD_NS for k in range(0, len(samples), 3)], clocks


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

    # sim/joint_states is built only while a reader is matched: its first sample can come
    # after io/winch's (joints.last None)
    spin_commanding(lambda: winch.last is not None and not winch.last.brake_engaged
                    and joints.last is not None and joints.last.effort[1] > 0.0,
                    'commands applied')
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
    from crane_sim.plant_io import parse_expected_readers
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


# ---------------------------------------------------------------- plant behaviour over ROS
# The in-process versions of these checks are in test_plant.py; here the plant runs as its
# own process and everything goes through the io/* and sim/* topics.  The plant runs in
# lockstep and this test node is its controller: 'lockstep_required_commands' makes every
# sample wait for our answer, and the plant starts paused until our readers and our
# publisher have matched (both ends), so that we get every sample from sample 0 on.  The
# runs are deterministic (fixed commands per sample, seeded noise) and as fast as the
# round trip (~2 ms a sample).

class LockstepRun:
    """A lockstep plant whose every sample this test node answers with actuator currents."""

    def __init__(self, graph, frequency=100.0, **parameters):
        self.graph = graph
        self.period_ns = int(round(1e9 / frequency))
        self.adc = graph.collect(AdcFrame, 'io/adc', sensor_qos())
        self.digital = graph.collect(DigitalInputs, 'io/digital', sensor_qos())
        self.joints = graph.collect(JointState, 'sim/joint_states', sensor_qos())
        self.bias = graph.collect(Vector3Stamped, 'sim/gyro_bias', sensor_qos())
        self.pub = graph.publisher(ActuatorCurrents, 'io/actuator_currents', command_qos())
        values = {'lockstep': True, 'paused': True, 'frequency': frequency,
                  'lockstep_timeout': 10.0,
                  'lockstep_required_commands': ['io/actuator_currents'],
                  'lockstep_expected_readers': ['io/adc:1', 'io/digital:1',
                                                'sim/joint_states:1']}
        values.update(parameters)
        self.plant = graph.start('crane_sim', 'plant', parameters=values)
        self.answered = 0
        # un-pause once both ends of every stream have matched: a writer can count a
        # reader that has not yet matched it, and that reader loses the first samples
        readers = (self.adc, self.digital, self.joints, self.bias)
        graph.wait_for_node('/plant')
        graph.wait_for_subscribers(self.pub)
        graph.spin_until(lambda: all(c.subscription.get_publisher_count() > 0
                                     for c in readers), 10.0, 'the plant publishers')
        assert graph.set_parameters('/plant', {'paused': False})[0].successful

    def drive(self, currents, samples=None, until=None, timeout=30.0):
        """Answer the next ``samples`` samples (or until ``until()``) with ``currents`` [A]."""
        end = None if samples is None else self.answered + samples

        def answer():
            while len(self.adc) > self.answered and (end is None or self.answered < end):
                stamp = self.adc.messages[self.answered].header.stamp
                assert ns(stamp) == self.answered * self.period_ns, 'lost a lockstep sample'
                self.pub.publish(currents_msg(currents, stamp=stamp))
                self.answered += 1
                if until is not None and until():
                    return True
            return end is not None and self.answered >= end

        self.graph.spin_until(answer, timeout, 'lockstep samples up to %s' % end)

    def samples(self, first, last, bias=False):
        """Return [(adc, digital, joint state, gyro bias)] of the samples first..last-1."""
        streams = (self.digital, self.joints) + ((self.bias,) if bias else ())
        final = (last - 1) * self.period_ns
        self.graph.spin_until(
            lambda: all(c.last is not None and ns(c.last.header.stamp) >= final
                        for c in streams), 10.0, 'the sim/* and io/* of sample %d' % (last - 1))
        by_stamp = [{ns(m.header.stamp): m for m in c.messages}
                    for c in (self.digital, self.joints, self.bias)]
        out = []
        for k in range(first, last):
            adc = self.adc.messages[k]
            stamp = ns(adc.header.stamp)
            row = (adc,) + tuple(table.get(stamp) for table in by_stamp)
            assert None not in row[:3 if not bias else 4], 'sample %d incomplete' % k
            out.append(row)
        return out


def test_constant_currents_move_the_arms_the_expected_way(ros_graph):
    """Positive current lifts, negative lowers, each arm alone (lab preset, friction on).

    Sign convention (README "Sign conventions", crane.yaml actuators): a positive current
    on io/actuator_currents extends the actuator, which lifts its arm, i.e. theta2 > 0
    raises the lower arm and theta3 (relative) grows when the upper arm lifts.  The lab
    preset's lead screws are self-locking with breakaway at about +5.5 A / -3 A (lower)
    and +1 A / -0.4 A (upper) at q0, so the drive currents +6.5 / -4 A and +1.5 / -1 A
    are beyond breakaway, and zero current holds the arms still between the phases.
    """
    run = LockstepRun(ros_graph)
    phases = [(1, 6.5, +1), (1, -4.0, -1), (2, 1.5, +1), (2, -1.0, -1)]
    drive_samples, hold_samples = 8, 20     # 80 ms drive, 200 ms to come to rest
    starts = []
    for joint, current, _ in phases:
        starts.append(run.answered)
        currents = [0.0, 0.0, 0.0]
        currents[joint] = current
        run.drive(currents, drive_samples)
        run.drive([0.0, 0.0, 0.0], hold_samples)
    for (joint, current, direction), start in zip(phases, starts):
        samples = run.samples(start, start + drive_samples + hold_samples)
        before, after = samples[0][2], samples[drive_samples][2]
        what = 'joint %s at %+.1f A' % (JOINTS[joint], current)
        # at rest when the phase starts: the previous zero current held both arms
        assert max(abs(v) for v in before.velocity) < 1e-3, what
        moved = after.position[joint] - before.position[joint]
        assert direction * moved > 1.0 * DEG, (what, moved / DEG)
        assert direction * after.velocity[joint] > 5.0 * DEG, what
        assert direction * after.effort[joint] > 0.0, what    # Q u has the sign of i
        other = 3 - joint
        assert abs(after.position[other] - before.position[other]) < 0.2 * DEG, what
        assert after.effort[other] == 0.0, what
    assert run.plant.alive()


def test_end_stops_hold_and_stop_sensors_switch_over_ros(ros_graph):
    """Drive the lower arm into its lower stop, then the upper arm into its upper stop.

    Lab preset, -3.5 A lower / +1.5 A upper (beyond breakaway, see the test above), from
    q0 = [0, 34, -29] deg.  Sampled at 1 kHz (one physics step per sample) so that the
    arm moves < 0.1 deg per sample where its stop sensor switches, 1 deg (crane.yaml
    end_stops.sensor_distance_deg) before the stop.  The stop is the one-sided spring of
    CraneModel: the joint may press into it by its deflection (~0.2 deg static here), far
    less than the 0.05 rad (2.9 deg) the inelastic backstop would allow.
    """
    crane = load_parameters('lab')['crane']
    lower_limit = crane['joint_lower_limits_deg'][1] * DEG
    upper_limit = crane['joint_upper_limits_deg'][2] * DEG
    distance = [d * DEG for d in crane['end_stops']['sensor_distance_deg']]
    run = LockstepRun(ros_graph, frequency=1000.0,
                      initial_positions=[0.0, 34.0 * DEG, -29.0 * DEG])
    phase = 200                                        # samples = 0.2 s each
    run.drive([0.0, -3.5, 0.0], phase)
    run.drive([0.0, -3.5, 1.5], phase)
    samples = run.samples(0, 2 * phase)
    channels = list(samples[0][1].channels)
    cases = [(1, 'lower_arm_joint/lower_stop', lower_limit, -1, 0),
             (2, 'upper_arm_joint/upper_stop', upper_limit, +1, phase)]
    for joint, channel, limit, side, start in cases:
        index = channels.index(channel)
        states = [digital.state[index] for _, digital, _, _ in samples]
        # short of the stop by: > 0 while outside the stop, < 0 pressed into it
        gap = [side * (limit - j.position[joint]) for _, _, j, _ in samples]
        assert not any(states[:start + 1]), channel        # off at the start of the drive
        on = states.index(True)
        assert all(states[on:]), channel                   # and on from there on
        assert gap[on - 1] > distance[joint], channel      # was off while beyond its distance
        assert distance[joint] - 0.2 * DEG < gap[on] <= distance[joint] + 1e-9, (
            channel, gap[on] / DEG)                        # on about 1 deg before the stop
        assert all(g > 0.0 for g in gap[:on + 1]), channel  # i.e. before the stop is reached
        # the stop holds: never more than 0.5 deg past the limit, at rest on it at the end
        assert min(gap) > -0.5 * DEG, (channel, min(gap) / DEG)
        end = samples[-1][2]
        assert abs(end.position[joint] - limit) < 0.35 * DEG, channel
        assert abs(end.velocity[joint]) < 0.01, channel
    # the other two sensors never switch
    for channel in ('lower_arm_joint/upper_stop', 'upper_arm_joint/lower_stop'):
        index = channels.index(channel)
        assert not any(digital.state[index] for _, digital, _, _ in samples), channel


def test_adc_counts_decode_to_the_true_rates_and_angles_over_ros(ros_graph):
    """Decode io/adc with crane_estimation (eq. 5.1, Tables 5.1/5.2) against sim/* truth.

    Lab preset, seed 0, noise_scale 1.  The upper arm's sensors read the absolute angle
    theta2 + theta3 and rate theta2_dot + theta3_dot (ERRATA 46); the start pose
    [0, 60, -70] deg makes that absolute angle (-10 deg) far from theta3.  First a
    standstill (zero current holds, self-locking): tilt and gyro at rest; then both
    arms driven up (+6.5 A, +1.5 A) for 15 samples: gyro vs the true rates (< 300 deg/s,
    the rate at the +10 V ADC rail).
    """
    params = load_parameters('lab')
    sensors, gravity = params['sensors'], params['crane']['gravity_m_s2']
    noise = sensors['noise']
    decoder = SensorDecoder.from_parameters(sensors)
    # Bounds.  The gyro reads rate + bias + n, n white with std sigma_g (noise
    # gyro_noise_std_deg_s); sim/gyro_bias gives the true bias of each sample.  The mean
    # of N residuals (decoded - rate - bias) has std sigma_g / sqrt(N); the ADC rounding
    # adds at most half a count, 20 V / 65535 / 25 mV/(deg/s) / 2 = 0.006 deg/s.  Bound:
    # 5 sigma_g / sqrt(N) + 0.5 count.  Accelerometer: f / g = sin(theta) + n, n white
    # with std sigma_a [g], so one tilt sample has std sigma_a / cos(theta) [rad]; the
    # mean of N: sigma_a / cos(theta) / sqrt(N) (the asin curvature bias,
    # tan(theta) sigma_a^2 / (2 cos^2 theta) < 0.02 deg here, and the 0.0006 g count,
    # are negligible).  Bound: 5 sigma / sqrt(N) + 0.05 deg.
    gyro_count = (sensors['adc']['voltage_range_v'] / sensors['adc']['counts_span']
                  / sensors['gyro']['sensitivity_v_per_deg_s'] * DEG)

    def gyro_bound(channel, n):
        return 5.0 * noise['gyro_noise_std_deg_s'][channel] * DEG / math.sqrt(n) \
            + 0.5 * gyro_count

    run = LockstepRun(ros_graph, initial_positions=[0.0, 60.0 * DEG, -70.0 * DEG])
    # zero current until sim/gyro_bias (not a lockstep-synchronised reader) flows too
    run.drive([0.0, 0.0, 0.0], until=lambda: run.answered >= 10 and len(run.bias) > 0)
    still_start, still_samples, moving_samples = run.answered, 150, 15
    run.drive([0.0, 0.0, 0.0], still_samples)
    run.drive([0.0, 6.5, 1.5], moving_samples)
    end = run.answered

    def decode(rows):
        out = []
        for adc, _, joints, bias in rows:
            values = decoder.decode(adc.channels, adc.counts)
            assert not any(v.saturated for v in values.values())
            q, dq = joints.position, joints.velocity
            out.append({
                'gyro_lower_arm': values['gyro_lower_arm'].value - dq[1] - bias.vector.x,
                'gyro_upper_arm': values['gyro_upper_arm'].value - dq[1] - dq[2]
                - bias.vector.y,
                'accel_lower_arm': tilt_angle_rad(values['accel_lower_arm'].value,
                                                  gravity) - q[1],
                'accel_upper_arm': tilt_angle_rad(values['accel_upper_arm'].value,
                                                  gravity) - q[1] - q[2],
                'rate_lower': dq[1], 'rate_upper': dq[1] + dq[2],
                'angle_lower': q[1], 'angle_upper': q[1] + q[2]})
        return out

    def mean(rows, key):
        return sum(r[key] for r in rows) / len(rows)

    still = decode(run.samples(still_start, still_start + still_samples, bias=True))
    moving = decode(run.samples(still_start + still_samples, end, bias=True))
    n = len(still)
    assert max(abs(r['rate_lower']) + abs(r['rate_upper']) for r in still) < 1e-6
    for channel in ('gyro_lower_arm', 'gyro_upper_arm'):
        # at rest the gyro reads its bias: mean residual within the bound, and the
        # residual's spread is the configured white noise (rel. std of a std: 1/sqrt(2N))
        average = mean(still, channel)
        assert abs(average) < gyro_bound(channel, n), (channel, average / DEG)
        spread = math.sqrt(sum((r[channel] - average) ** 2 for r in still) / (n - 1))
        assert spread == pytest.approx(noise['gyro_noise_std_deg_s'][channel] * DEG,
                                       rel=5.0 / math.sqrt(2 * n))
    # the truth bias is the configured initial bias plus a short random walk (< 3 s)
    last_bias = run.bias.last.vector
    for value, channel in ((last_bias.x, 'gyro_lower_arm'), (last_bias.y, 'gyro_upper_arm')):
        walk = noise['gyro_bias_random_walk_deg_s_sqrt_s'][channel] * DEG * math.sqrt(3.0)
        assert value == pytest.approx(noise['gyro_initial_bias_deg_s'][channel] * DEG,
                                      abs=5.0 * walk)
    for channel, angle_key in (('accel_lower_arm', 'angle_lower'),
                               ('accel_upper_arm', 'angle_upper')):
        sigma = noise['accel_noise_std_g'][channel] / math.cos(mean(still, angle_key))
        assert abs(mean(still, channel)) < 5.0 * sigma / math.sqrt(n) + 0.05 * DEG, (
            channel, mean(still, channel) / DEG)
    assert mean(still, 'angle_upper') == pytest.approx(-10.0 * DEG, abs=0.1 * DEG)
    # moving: the true rates are large (so a relative upper rate, or a wrong sign, would
    # be off by tens of deg/s) and the gyros still decode to them within the noise
    assert mean(moving, 'rate_lower') > 10.0 * DEG
    assert mean(moving, 'rate_upper') > 50.0 * DEG
    for channel in ('gyro_lower_arm', 'gyro_upper_arm'):
        assert abs(mean(moving, channel)) < gyro_bound(channel, len(moving)), (
            channel, mean(moving, channel) / DEG)


def test_sample_filled_ahead_is_the_state_published_and_a_parameter_set_refills_it():
    """Real time: the sample after a step-ahead is filled when its commands arrive.

    The node in this process, driven by hand (no executor): answers for sample k step
    the period and fill sample k+1 (one sensor draw); the tick publishes exactly the
    values of that state.  A parameter set between the answers and the tick (the load
    mass: the wire tension of io/winch) makes the tick fill the sample anew.
    """
    import rclpy
    from rclpy.parameter import Parameter

    from crane_bringup.domains import DomainLease
    from crane_sim.plant_node import PlantNode

    lease = DomainLease()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id, args=[])
    node = None
    try:
        # 2 Hz: the test's steps take far less than the period, so the tick never
        # catches up periods of its own
        node = PlantNode(context=context, parameter_overrides=[
            Parameter('frequency', value=2.0), Parameter('load_mass', value=6.0)])
        draws = []
        sample_io = node.plant.sample_io

        def counting_sample_io():
            draws.append(node._sim_ns)
            return sample_io()
        node.plant.sample_io = counting_sample_io
        sent = []
        for pub in (node.pub_adc, node.pub_winch):
            pub.publish = (lambda msg, topic=pub.topic_name: sent.append(
                (topic, ns(msg.header.stamp), list(getattr(msg, 'counts', [])),
                 getattr(msg, 'wire_tension', None), getattr(msg, 'wire_on_reel', None))))

        def answer():
            stamp_ns = node._stamp_base_ns + node._sim_ns
            stamp = Time(sec=stamp_ns // 1000000000, nanosec=stamp_ns % 1000000000)
            currents = currents_msg([0.0, 2.0, -1.0], stamp=stamp)
            winch = WinchCommand(mode=WinchCommand.MODE_SPEED, speed=0.05)
            winch.header.stamp = stamp
            node._on_currents(currents)
            node._on_winch(winch)

        node._on_timer()                        # the first sample
        assert len(draws) == 1 and len(sent) == 2
        first_ns = node._sim_ns
        answer()                                # stepped ahead: the next sample filled now
        assert node._ahead_ns and draws == [first_ns, node._sim_ns]
        expected = node.plant.winch_feedback()
        counts_filled = list(node._msg_adc.counts)
        del sent[:]
        node._on_timer()                        # the tick only stamps and publishes
        assert len(draws) == 2, 'the tick drew the sensors again'
        (adc_topic, adc_ns, counts, _, _), (_, winch_ns, _, tension, wire) = sent
        assert adc_topic.endswith('io/adc') and adc_ns == winch_ns
        assert adc_ns == node._stamp_base_ns + node._sim_ns
        assert counts == counts_filled
        assert tension == expected['wire_tension'] and wire == expected['wire_on_reel']
        # a parameter set after the answers: the tick fills sample 2 anew
        answer()
        assert len(draws) == 3
        old_tension = node.plant.winch_feedback()['wire_tension']
        assert node.set_parameters([Parameter('load_mass', value=12.0)])[0].successful
        new_tension = node.plant.winch_feedback()['wire_tension']
        assert new_tension > 1.5 * old_tension
        del sent[:]
        node._on_timer()
        assert len(draws) == 4
        assert sent[1][3] == new_tension
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.shutdown(context=context)
        lease.release()
