"""Over ROS: an io/* source that starts again, and a /clock that jumps back (issue 24.8).

A test publisher plays the lab's io/adc, io/digital and io/winch frames of an arm at rest
with stamps 0..T, then again from 0 (a recording replayed a second time, a driver or
simulator restarted with its clock from zero).  The nodes must take the second source:
joint_states, io/actuator_currents and io/winch_command come again for its samples, the
current fades in without a step, each node logs the restart once, and a sample out of
order by two periods is still rejected and counted in /diagnostics.  The last test is
the user's case: ``crane up --hardware`` and ``crane replay`` of one recording twice.
"""

import math
import re
import sys
import time

from crane_common.qos import sensor_qos
from crane_estimation import adc
from crane_msgs.msg import (ActuatorCurrents, AdcFrame, DigitalInputs, WinchCommand,
                            WinchFeedback)
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

PERIOD_NS = 10_000_000                    # the PLC's 100 Hz
CHANNELS = ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm', 'accel_upper_arm']
STOPS = ['%s/%s' % (joint, end) for joint in ('lower_arm_joint', 'upper_arm_joint')
         for end in ('lower_stop', 'upper_stop')]
FIRST_FRAMES = 200                        # the first source: 0.01 .. 2 s
SECOND_FRAMES = 200                       # then again from 0.01 s
LATE = 2                                  # the out-of-order sample: 2 periods back


def _stamp(msg, stamp_ns):
    msg.header.stamp.sec = stamp_ns // 1_000_000_000
    msg.header.stamp.nanosec = stamp_ns % 1_000_000_000
    return msg


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _rest_counts():
    """Return the counts of an arm at rest: lower arm 45 deg up, upper arm level (Table 5.1)."""
    volts = [2.5, 2.5, 1.5 + 0.5 * math.sin(math.radians(45.0)), 1.5]
    return [adc.volts_to_counts(v) for v in volts]


class Source:
    """The io/* source of the test: one frame of each topic per period, stamped."""

    def __init__(self, graph):
        self.graph = graph
        self.adc = graph.publisher(AdcFrame, 'io/adc', sensor_qos())
        self.digital = graph.publisher(DigitalInputs, 'io/digital', sensor_qos())
        self.winch = graph.publisher(WinchFeedback, 'io/winch', sensor_qos())
        self.counts = _rest_counts()

    def publish(self, k):
        stamp_ns = k * PERIOD_NS
        self.adc.publish(_stamp(AdcFrame(channels=CHANNELS, counts=self.counts), stamp_ns))
        if k % 5 == 0:
            self.digital.publish(_stamp(DigitalInputs(channels=STOPS, state=[False] * 4),
                                        stamp_ns))
        self.winch.publish(_stamp(WinchFeedback(wire_on_reel=95.0, brake_engaged=True),
                                  stamp_ns))

    def play(self, frames, late_at=None):
        """Publish frames 1..frames at the PLC rate (spinning the test node in between)."""
        for k in range(1, frames + 1):
            self.publish(k)
            if k == late_at:
                self.publish(k - LATE)             # out of order by two periods
            self.graph.spin_for(PERIOD_NS * 1e-9)


def _diagnostic_values(diagnostics, node):
    values = {}
    for msg in diagnostics.messages:
        for status in msg.status:
            if status.name.endswith('/' + node):
                values = {kv.key: kv.value for kv in status.values}
    return values


def test_a_restarted_io_source_is_taken_without_a_current_step(ros_graph):
    graph = ros_graph
    for package, executable in (('crane_estimation', 'sensor_driver'),
                                ('crane_estimation', 'estimator'),
                                ('crane_control', 'position_controller'),
                                ('crane_winch', 'winch_controller')):
        graph.start(package, executable)
    joints = graph.collect(JointState, 'joint_states', sensor_qos())
    currents = graph.collect(ActuatorCurrents, 'io/actuator_currents', sensor_qos())
    winch = graph.collect(WinchCommand, 'io/winch_command', sensor_qos())
    diagnostics = graph.collect(DiagnosticArray, '/diagnostics', 50)
    source = Source(graph)
    for pub in (source.adc, source.winch):
        graph.wait_for_subscribers(pub, count=2 if pub is source.winch else 1, timeout=20.0)
    for node in ('sensor_driver', 'estimator', 'position_controller', 'winch_controller'):
        graph.wait_for_node(node)
    graph.spin_until(lambda: joints.subscription.get_publisher_count() > 0
                     and currents.subscription.get_publisher_count() > 0
                     and winch.subscription.get_publisher_count() > 0, 20.0,
                     'the publishers of the nodes')

    source.play(FIRST_FRAMES)
    end_ns = FIRST_FRAMES * PERIOD_NS
    graph.spin_until(lambda: any(_ns(m.header.stamp) == end_ns and m.name
                                 for m in joints.messages), 5.0,
                     'joint_states of the first source')
    graph.spin_until(lambda: any(_ns(m.header.stamp) == end_ns for m in currents.messages),
                     5.0, 'the currents of the first source')
    first = [m for m in currents.messages if _ns(m.header.stamp) == end_ns][-1]
    holding = abs(first.current[1])
    assert holding > 0.3, 'the lower arm needs a holding current at 45 deg: %s' % (
        list(first.current),)
    joints.clear()
    currents.clear()
    winch.clear()

    # the source starts again from 0, and one sample comes two periods late
    source.play(SECOND_FRAMES, late_at=SECOND_FRAMES - 20)
    end_ns = SECOND_FRAMES * PERIOD_NS

    def new(collector):
        return [m for m in collector.messages if _ns(m.header.stamp) <= end_ns]

    graph.spin_until(lambda: any(_ns(m.header.stamp) == end_ns and m.name
                                 for m in new(joints)), 5.0,
                     'joint_states of the restarted source (all rejected before)')
    graph.spin_until(lambda: any(_ns(m.header.stamp) == end_ns for m in new(currents)), 5.0,
                     'io/actuator_currents for the restarted source')
    graph.spin_until(lambda: any(_ns(m.header.stamp) == end_ns for m in new(winch)), 5.0,
                     'io/winch_command for the restarted source')
    assert all(m.mode == WinchCommand.MODE_BRAKE for m in new(winch))

    # no current step: from the hold (0 A) the current fades in over resume_ramp (0.5 s)
    lower = [m.current[1] for m in new(currents)]
    assert lower[-1] == pytest.approx(first.current[1], rel=0.05, abs=0.02)
    steps = [abs(b - a) for a, b in zip([0.0] + lower, lower)]
    assert max(steps) <= 0.1 * holding, (
        'largest step %.3f A of %.3f A' % (max(steps), holding))

    # each node logs the restart once
    graph.spin_until(lambda: _diagnostic_values(diagnostics, 'sensor_driver').get(
        'rejected_io_adc') == '1' and _diagnostic_values(diagnostics, 'winch_controller').get(
        'rejected_io_winch') == '1', 5.0, 'the late samples counted in /diagnostics')
    driver = _diagnostic_values(diagnostics, 'sensor_driver')
    assert driver['source_restarts'] == '1' and driver['out_of_order_samples'] == '1'
    expected = {'sensor_driver': ['io/adc'], 'estimator': ['imu/lower_arm'],
                'position_controller': ['io/winch', 'joint_states'],
                'winch_controller': ['io/winch']}
    for process in graph.processes:
        text = process.log_text()
        streams = re.findall(r'\]: (\S+): stamps went back by [0-9.]+ s .*the source '
                             'restarted', text)
        assert sorted(streams) == expected[process.label], (process.label, text)


def test_clock_jumping_back_under_sim_time_keeps_the_timeouts(ros_graph):
    """/clock from 100 s, then from 0 (its publisher restarted) while joint_states stop.

    The position controller's state timeout (0.1 s on the node clock) must still expire:
    before, now - last_arrival was about -100 s after the jump and stayed below the
    timeout for 100 s of /clock, so the controller kept its last current.
    """
    graph = ros_graph
    process = graph.start('crane_control', 'position_controller',
                          parameters={'use_sim_time': True})
    clock = graph.publisher(Clock, '/clock', 10)
    states = graph.publisher(JointState, 'joint_states', sensor_qos())
    currents = graph.collect(ActuatorCurrents, 'io/actuator_currents', sensor_qos())
    graph.wait_for_subscribers(clock)
    graph.wait_for_subscribers(states)
    graph.wait_for_node('position_controller')
    graph.spin_until(lambda: currents.subscription.get_publisher_count() > 0, 20.0,
                     'io/actuator_currents publisher')

    def tick(ns, with_state):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        clock.publish(msg)
        if with_state:
            states.publish(_stamp(JointState(
                name=['lower_arm_joint', 'upper_arm_joint'],
                position=[math.radians(45.0), math.radians(-45.0)], velocity=[0.0, 0.0]),
                ns))
        graph.spin_for(PERIOD_NS * 1e-9)

    start = 100_000_000_000
    for k in range(150):
        tick(start + k * PERIOD_NS, True)
    graph.spin_until(lambda: currents.messages and abs(currents.last.current[1]) > 0.3, 5.0,
                     'a holding current while controlling')
    currents.clear()
    for k in range(60):                                 # /clock from 0, no joint_states
        tick(k * PERIOD_NS, False)
    graph.spin_until(lambda: currents.messages and currents.last.current[1] == 0.0, 5.0,
                     'zero current after state_timeout on the jumped-back clock')
    text = process.log_text()
    assert len(re.findall('node clock jumped back', text)) == 1, text
    assert 'joint_states stale' in text


def _write_recording(path, frames):
    """Write an io/* recording of the arm at rest: ``frames`` periods from a stamp of 100 s."""
    from crane_bringup.recording import RecordingWriter, serialize_message_exact
    start_ns, log_start_ns = 100_000_000_000, 1_700_000_000_000_000_000
    types = {'/crane/io/adc': 'crane_msgs/msg/AdcFrame',
             '/crane/io/digital': 'crane_msgs/msg/DigitalInputs',
             '/crane/io/winch': 'crane_msgs/msg/WinchFeedback'}
    counts = _rest_counts()
    with RecordingWriter(path) as writer:
        for topic, type_name in types.items():
            writer.add_topic(topic, type_name)
        for k in range(frames):
            stamp_ns = start_ns + k * PERIOD_NS
            log_ns = log_start_ns + k * PERIOD_NS
            messages = [('/crane/io/adc', AdcFrame(channels=CHANNELS, counts=counts)),
                        ('/crane/io/winch', WinchFeedback(wire_on_reel=95.0,
                                                          brake_engaged=True))]
            if k % 5 == 0:
                messages.append(('/crane/io/digital', DigitalInputs(channels=STOPS,
                                                                    state=[False] * 4)))
            for offset, (topic, msg) in enumerate(messages):
                writer.write(topic, serialize_message_exact(_stamp(msg, stamp_ns)),
                             log_ns + offset, stamp_ns)
    return start_ns, start_ns + (frames - 1) * PERIOD_NS


def test_crane_replay_twice_against_one_running_hardware_lab(ros_graph, tmp_path):
    """The user's case: ``crane up --hardware``, then ``crane replay`` of one recording twice.

    The second replay's samples were all rejected as older than the first's last one and
    joint_states never came again; now every node takes the second replay as a restarted
    source and the lab answers it as it answered the first.
    """
    from crane_bringup.launcher import executable_path
    graph = ros_graph
    path = str(tmp_path / 'rest.mcap')
    first_ns, last_ns = _write_recording(path, 200)
    lab = graph.start_process([executable_path('crane_bringup', 'crane'), 'up', '--hardware'],
                              label='crane_up')
    joints = graph.collect(JointState, '/crane/joint_states', sensor_qos())
    currents = graph.collect(ActuatorCurrents, '/crane/io/actuator_currents', sensor_qos())
    winch = graph.collect(WinchCommand, '/crane/io/winch_command', sensor_qos())
    graph.spin_until(lambda: joints.subscription.get_publisher_count() > 0
                     and currents.subscription.get_publisher_count() > 0, 60.0,
                     'the nodes of crane up --hardware')

    def answered(since):
        """Return True once the last recorded sample was answered after ``since``."""
        def late(collector, full=False):
            return any(_ns(m.header.stamp) == last_ns and arrival >= since
                       and (not full or m.name)
                       for m, arrival in zip(collector.messages, collector.arrival))
        return late(joints, True) and late(currents) and late(winch)

    for run in range(2):
        replay = graph.start_process(
            [sys.executable, '-m', 'crane_bringup.replay', path, '--wait-for-subscribers',
             '20'], label='replay_%d' % run)
        replay.expected_exit = True
        started = time.monotonic()
        graph.spin_until(lambda: not replay.alive(), 60.0, 'replay %d to end' % run)
        assert replay.returncode == 0, replay.log_text()
        graph.spin_until(lambda: answered(started), 10.0,
                         'joint_states, currents and winch commands for replay %d' % run)
        second = [m for m, arrival in zip(joints.messages, joints.arrival)
                  if arrival >= started and first_ns <= _ns(m.header.stamp) <= last_ns
                  and m.name]
        assert len(second) >= 100, 'replay %d: %d joint_states' % (run, len(second))
    text = lab.log_text()
    for node in ('sensor_driver', 'estimator', 'position_controller', 'winch_controller'):
        lines = [line for line in text.splitlines()
                 if '[%s]' % node in line and 'the source restarted' in line]
        assert lines, (node, text[-4000:])
