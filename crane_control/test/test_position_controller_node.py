"""Tests of the position_controller node over ROS with synthetic joint_states.

The test node plays the estimator: it publishes one joint_states sample and
spins until the node's io/actuator_currents with that sample's stamp arrives
(the lockstep contract), so every exchange is deterministic.
"""

import math
import re
import time

from crane_bringup.graph import load_graph
from crane_common.qos import command_qos, latched_qos, sensor_qos
from crane_control.backstepping_gains import BacksteppingGains, default_gains
from crane_msgs.msg import ActuatorCurrents, ControllerStatus, DigitalInputs, JointReference
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

DEG = math.pi / 180.0
ARMS = ['lower_arm_joint', 'upper_arm_joint']
JOINTS = ['base_joint'] + ARMS
Q0 = (45.0 * DEG, -45.0 * DEG)
NODE = 'position_controller'


class FakeEstimator:
    """Publishes joint_states with increasing stamps and waits for the answer."""

    def __init__(self, graph, t0=100.0, period=0.01):
        self.graph = graph
        self.pub = graph.publisher(JointState, 'joint_states', sensor_qos())
        self.currents = graph.collect(ActuatorCurrents, 'io/actuator_currents', command_qos())
        self.status = graph.collect(ControllerStatus, 'position_controller/status',
                                    sensor_qos())
        self.t = t0
        self.period = period

    def wait_ready(self):
        self.graph.wait_for_subscribers(self.pub, timeout=20.0)
        self.graph.spin_until(lambda: self.currents.subscription.get_publisher_count() > 0,
                              20.0, 'the io/actuator_currents publisher')

    def stamp(self):
        return Time(nanoseconds=int(round(self.t * 1e9))).to_msg()

    def send(self, positions=Q0, velocities=(0.0, 0.0), names=ARMS, wait=True):
        """Publish one sample at the next stamp; return the answer (or None if not waited)."""
        self.t += self.period
        msg = JointState(name=list(names), position=[float(v) for v in positions],
                         velocity=[float(v) for v in velocities])
        msg.header.stamp = self.stamp()
        stamp_ns = int(round(self.t * 1e9))
        self.pub.publish(msg)
        if not wait:
            return None
        # The first sample, or the node's answer to it, can go before both sides of the
        # matches are complete (DDS discovery is not symmetric in time): send the sample
        # again with the next stamp until one is answered (the node ignores a stamp it
        # has already answered, so repeating the same stamp could never succeed).
        for attempt in range(10):
            try:
                self.graph.spin_until(lambda: any(_ns(m.header.stamp) == stamp_ns
                                                  for m in self.currents.messages[-5:]),
                                      1.0, 'currents stamped %.2f s' % self.t)
                break
            except AssertionError:
                if attempt == 9:
                    raise
                self.t += self.period
                msg.header.stamp = self.stamp()
                stamp_ns = int(round(self.t * 1e9))
                self.pub.publish(msg)
        self.graph.spin_until(lambda: any(_ns(m.header.stamp) == stamp_ns
                                          for m in self.status.messages[-5:]),
                              10.0, 'status stamped %.2f s' % self.t)
        current = next(m for m in reversed(self.currents.messages)
                       if _ns(m.header.stamp) == stamp_ns)
        status = next(m for m in reversed(self.status.messages)
                      if _ns(m.header.stamp) == stamp_ns)
        return current, status


def _ns(stamp):
    return stamp.sec * 1000000000 + stamp.nanosec


def start(graph, **parameters):
    graph.start('crane_control', 'position_controller', parameters=parameters or None)
    estimator = FakeEstimator(graph)
    estimator.wait_ready()
    return estimator


def assert_valid_currents(msg):
    assert list(msg.joints) == JOINTS
    assert all(math.isfinite(v) and abs(v) <= 7.0 for v in msg.current), list(msg.current)


def test_currents_stamped_bounded_and_base_zero(ros_graph):
    est = start(ros_graph, load_mass=6.0)
    first, status = est.send()
    assert_valid_currents(first)
    assert not status.holding and status.hold_reason == ''
    # initial reference = hold the first measured position (no jump at start)
    assert list(status.reference)[1:] == pytest.approx(list(Q0), abs=1e-12)
    assert list(status.z1) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert list(status.z2) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)   # at rest
    assert first.current[0] == 0.0  # the base state is not estimated
    # lab preset: g_hat(0) = g, so the first command already holds the arms (> 0 A lifts)
    assert first.current[1] > 0.5 and first.current[2] > 0.1
    # a large error saturates at +-7 A and is reported
    for _ in range(3):
        msg, status = est.send(positions=(Q0[0] - 20 * DEG, Q0[1]), velocities=(-1.0, 0.0))
        assert_valid_currents(msg)
    assert status.saturated[1] and abs(msg.current[1]) == pytest.approx(7.0)
    assert len(status.z1) == 3 and len(status.force) == 3 and math.isfinite(status.xi)
    # z1 = x1 - x1d, z2 = x2 - alpha1 with alpha1 = A1 z1 at a resting reference (eq. 4.5)
    assert status.z1[1] == pytest.approx(-20 * DEG, rel=1e-9)
    a1 = BacksteppingGains.from_values(**default_gains('lab')).a1   # from P1, Q1 (lab)
    assert status.z2[1] == pytest.approx(-1.0 - a1[1] * status.z1[1], rel=1e-9)


def test_bad_joint_states_are_rejected_and_node_survives(ros_graph):
    est = start(ros_graph, state_timeout=5.0)
    good, _ = est.send()
    bad_samples = [
        dict(positions=(float('nan'), Q0[1])),
        dict(positions=(Q0[0], float('inf'))),
        dict(names=['lower_arm_joint', 'elbow'], positions=Q0),
        dict(names=ARMS, positions=(Q0[0],), velocities=(0.0, 0.0)),
        dict(names=ARMS, positions=Q0, velocities=()),
        dict(names=['lower_arm_joint'], positions=(Q0[0],), velocities=(0.0,)),
        dict(names=['lower_arm_joint', 'lower_arm_joint'], positions=Q0),
    ]
    for sample in bad_samples:
        # rejected samples are answered with the last command held (lockstep keeps going)
        est.send(wait=False, **sample)
        ros_graph.spin_for(0.03)
    for msg in est.currents.messages:
        assert_valid_currents(msg)
    held = [m for m in est.currents.messages if _ns(m.header.stamp) > _ns(good.header.stamp)]
    assert held and all(list(m.current) == list(good.current) for m in held)
    after, status = est.send()
    assert_valid_currents(after)
    assert not status.holding
    assert after.current[1] == pytest.approx(good.current[1], abs=0.05)
    # stamps going backwards are rejected (no answer with an old stamp)
    est.t -= 0.05
    count = len(est.currents)
    est.send(wait=False)
    ros_graph.spin_for(0.2)
    assert all(_ns(m.header.stamp) > _ns(after.header.stamp) or m is after
               for m in est.currents.messages[count:])


def test_stale_joint_states_hold_within_timeout_and_recover_without_jump(ros_graph):
    est = start(ros_graph, state_timeout=0.1)
    # steady state first: a hold of its own (the first samples of a slow start can be
    # more than state_timeout apart) restarts the 0.5 s fade-in, so wait for 60 answered
    # samples in a row without a hold (the fade takes 50)
    steady = 0
    for _ in range(500):
        before, status = est.send()
        steady = 0 if status.holding else steady + 1
        if steady >= 60:
            break
    assert steady >= 60, 'no steady control within 500 samples'
    stopped = time.monotonic()
    ros_graph.spin_until(lambda: est.status.last.holding, 2.0, 'the stale hold')
    held_after = time.monotonic() - stopped
    # watchdog period = state_timeout / 4; allow for scheduling on a shared machine
    assert held_after < 0.1 + 0.025 + 0.15
    assert est.status.last.hold_reason == 'joint_states stale'
    ros_graph.spin_until(lambda: list(est.currents.last.current) == [0.0, 0.0, 0.0], 1.0,
                         'zero current')
    # zero current keeps coming from the watchdog while there is no input
    n = len(est.currents)
    ros_graph.spin_for(0.2)
    assert len(est.currents) > n and all(list(m.current) == [0.0] * 3
                                         for m in est.currents.messages[n:])
    # data returns at a slightly different pose: the reference re-holds there, and the
    # currents fade in from zero over resume_ramp (0.5 s): no jump either way
    moved = (Q0[0] + 0.5 * DEG, Q0[1] - 0.3 * DEG)
    after, status = est.send(positions=moved)
    assert not status.holding
    assert list(status.reference)[1:] == pytest.approx(list(moved), abs=1e-12)
    assert list(status.z1)[1:] == pytest.approx([0.0, 0.0], abs=1e-12)
    ramp = [after.current[1]]
    for _ in range(55):
        ramp.append(est.send(positions=moved)[0].current[1])
    steps = [abs(b - a) for a, b in zip([0.0] + ramp, ramp)]
    assert max(steps) <= 0.05 * abs(before.current[1])
    assert ramp[-1] == pytest.approx(before.current[1], rel=0.05)


def test_estop_gives_zero_current_and_release_recovers(ros_graph):
    est = start(ros_graph)
    before, _ = est.send()
    estop = ros_graph.publisher(Bool, 'estop', latched_qos())
    estop.publish(Bool(data=True))
    ros_graph.spin_until(lambda: est.status.last.holding, 5.0, 'the estop hold')
    for _ in range(3):
        msg, status = est.send()
        assert list(msg.current) == [0.0, 0.0, 0.0]
        assert status.holding and status.hold_reason == 'estop'
    estop.publish(Bool(data=False))
    released = []

    def control_resumed():
        msg, status = est.send()
        if not status.holding:
            released.append((msg, status))
        return bool(released)
    ros_graph.spin_until(control_resumed, 5.0, 'the estop release')
    msg, status = released[0]
    assert list(status.z1)[1:] == pytest.approx([0.0, 0.0], abs=1e-9)
    # the currents fade in from zero over resume_ramp (0.5 s), as after stale data
    ramp = [msg.current[1]] + [est.send()[0].current[1] for _ in range(55)]
    steps = [abs(b - a) for a, b in zip([0.0] + ramp, ramp)]
    assert max(steps) <= 0.05 * abs(before.current[1])
    assert ramp[-1] == pytest.approx(before.current[1], rel=0.05)


def test_invalid_gains_rejected_with_reason(ros_graph):
    start(ros_graph)
    cases = [
        ({'gains.p1': [0.1, -0.01, 0.001]}, '> 0|>= 0'),
        ({'gains.q2': [1.0, 0.0, 5.0]}, '> 0'),
        ({'gains.k_i': -1.0}, 'range'),  # rclpy's descriptor range check answers first
        ({'gains.k_i': float('nan')}, 'nan'),
        ({'gains.p2': [0.1, 0.1]}, '3 (entries|elements)'),
        ({'max_joint_speed': [0.1, float('nan'), 0.1]}, 'finite'),
        ({'limit_margin': [0.1, -0.1, 0.1]}, r'in \[0, 0.5\]|>= 0'),
        # Table 6.3's A1 = diag(-5, -50, -500) (lab P1 with Q1 = I): unstable at the 10 ms
        # period (README, backstepping.py)
        ({'gains.q1': [1.0, 1.0, 1.0]}, 'unstable'),
        ({'stall_timeout': -1.0}, 'range'),
        ({'stall_travel': 0.0}, 'range'),
    ]
    for values, reason in cases:
        results = ros_graph.set_parameters(NODE, values)
        assert not all(r.successful for r in results), values
        assert any(re.search(reason, r.reason) for r in results), [r.reason for r in results]
    got = ros_graph.get_parameters(NODE, ['gains.p1', 'gains.k_i', 'gains.q1', 'gains.q2'])
    assert got['gains.p1'] == pytest.approx([0.1, 0.01, 0.001])
    assert got['gains.k_i'] == 50.0
    assert got['gains.q1'] == pytest.approx([1.0, 1.0, 0.1])
    assert got['gains.q2'] == pytest.approx([1.0, 4.0, 10.0])


def hold_lower_arm_above(graph, est, offset_rad):
    """After one sample, stream a resting reference ``offset_rad`` above the lower arm."""
    est.send()
    ref = graph.publisher(JointReference, 'position_controller/reference', command_qos())
    graph.wait_for_subscribers(ref)
    msg = JointReference(name=ARMS, position=[Q0[0] + offset_rad, Q0[1]], velocity=[0.0, 0.0],
                         acceleration=[0.0, 0.0])
    msg.header.stamp = est.stamp()
    ref.publish(msg)
    graph.spin_for(0.2)


def test_gain_change_takes_effect_without_jump(ros_graph):
    est = start(ros_graph, state_timeout=5.0, **{'gains.k_i': 0.0, 'gain_transition': 0.2})
    hold_lower_arm_above(ros_graph, est, 1.0 * DEG)     # a constant error
    currents = [est.send()[0].current[1] for _ in range(5)]
    assert currents[-1] == pytest.approx(currents[0], abs=1e-9)  # K_i = 0: nothing drifts
    results = ros_graph.set_parameters(NODE, {'gains.q1': [1.0, 2.0, 0.2]})
    assert all(r.successful for r in results)
    for _ in range(40):  # 0.4 s of samples: blend (0.2 s) complete
        currents.append(est.send()[0].current[1])
    steps = [abs(b - a) for a, b in zip(currents, currents[1:])]
    change = currents[-1] - currents[4]
    assert change > 0.05  # stiffer A1 (-100 instead of -50): more lifting current
    assert max(steps) < 0.25 * change  # blended over 20 samples, no jump
    assert ros_graph.get_parameters(NODE, ['gains.q1'])['gains.q1'] == [1.0, 2.0, 0.2]


def test_load_is_dropped_while_io_winch_reports_a_slack_wire(ros_graph):
    """slack_wire on io/winch: the law assumes no load; taut for 0.5 s or stale: load_mass."""
    from crane_msgs.msg import WinchFeedback
    est = start(ros_graph, load_mass=16.0, state_timeout=0.5, gain_transition=0.0, resume_ramp=0.0,
                load_transition=0.0,
                **{'gains.k_i': 0.0})
    winch = ros_graph.publisher(WinchFeedback, 'io/winch', sensor_qos())
    ros_graph.wait_for_subscribers(winch)
    hanging = est.send()[0].current[1]

    def publish(slack, tension=0.0):
        msg = WinchFeedback(slack_wire=slack, wire_tension=tension)
        msg.header.stamp = est.stamp()
        winch.publish(msg)
        ros_graph.spin_for(0.05)

    publish(True, tension=float('nan'))     # corrupt: rejected, its flag not trusted
    assert est.send()[0].current[1] == pytest.approx(hanging, abs=1e-6)
    publish(True)
    resting = est.send()[0].current[1]
    # no tip load: the lower actuator carries only the arms (16 kg at the tip: ~1 A more)
    assert resting < hanging - 0.5
    publish(False)                          # taut: confirmed only after 0.5 s
    assert est.send()[0].current[1] == pytest.approx(resting, abs=1e-6)
    for _ in range(14):
        publish(False)
    assert est.send()[0].current[1] == pytest.approx(hanging, abs=1e-6)
    publish(True)
    assert est.send()[0].current[1] == pytest.approx(resting, abs=1e-6)
    ros_graph.spin_for(1.0)                 # io/winch silent for > state_timeout
    assert est.send()[0].current[1] == pytest.approx(hanging, abs=1e-6)
    results = ros_graph.set_parameters(NODE, {'load_follows_slack_wire': False})
    assert all(r.successful for r in results)
    publish(True)
    assert est.send()[0].current[1] == pytest.approx(hanging, abs=1e-6)


def test_stop_sensor_keeps_reference_from_moving_further(ros_graph):
    est = start(ros_graph, state_timeout=5.0)  # the test pauses the samples
    est.send()
    digital = ros_graph.publisher(DigitalInputs, 'io/digital', sensor_qos())
    ros_graph.wait_for_subscribers(digital)
    channels = ['lower_arm_joint/lower_stop', 'lower_arm_joint/upper_stop',
                'upper_arm_joint/lower_stop', 'upper_arm_joint/upper_stop']
    digital.publish(DigitalInputs(channels=channels, state=[False, True, False, False]))
    ros_graph.spin_for(0.2)
    ref = ros_graph.publisher(JointReference, 'position_controller/reference', command_qos())
    ros_graph.wait_for_subscribers(ref)
    # position-only targets 10 deg up on both arms (shaped ramp)
    ref.publish(JointReference(name=ARMS, position=[Q0[0] + 10 * DEG, Q0[1] + 10 * DEG]))
    ros_graph.spin_for(0.2)
    statuses = [est.send()[1] for _ in range(50)]
    lower_refs = [s.reference[1] for s in statuses]
    upper_refs = [s.reference[2] for s in statuses]
    assert max(lower_refs) <= Q0[0] + 1e-12      # upper stop active: not further up
    assert upper_refs[-1] > Q0[1] + 1.0 * DEG    # the other joint moves
    # released: the lower arm moves on, starting where it was held (no jump)
    digital.publish(DigitalInputs(channels=channels, state=[False] * 4))
    ros_graph.spin_for(0.2)
    ref.publish(JointReference(name=['lower_arm_joint'], position=[Q0[0] + 10 * DEG]))
    ros_graph.spin_for(0.2)
    statuses = [est.send()[1] for _ in range(20)]
    lower_refs = [s.reference[1] for s in statuses]
    assert lower_refs[0] == pytest.approx(Q0[0], abs=0.2 * DEG)
    assert lower_refs[-1] > Q0[0] + 0.2 * DEG


def test_stall_guard_holds_a_stuck_arm_and_a_new_target_resumes(ros_graph):
    """An arm at the current limit that does not move: zero current, then control again."""
    est = start(ros_graph, state_timeout=5.0)  # the test pauses the samples
    results = ros_graph.set_parameters(NODE, {'stall_timeout': 0.5})   # live parameter
    assert all(r.successful for r in results), [r.reason for r in results]
    est.send()
    ref = ros_graph.publisher(JointReference, 'position_controller/reference', command_qos())
    ros_graph.wait_for_subscribers(ref)
    ref.publish(JointReference(name=['upper_arm_joint'], position=[Q0[1] + 20 * DEG]))
    ros_graph.spin_for(0.2)
    answers = [est.send() for _ in range(200)]  # 2 s of stamps; the arms never move
    first_held = next(k for k, (_, s) in enumerate(answers) if s.holding)
    stalled = answers[first_held][1]
    assert stalled.hold_reason.startswith('stalled'), stalled.hold_reason
    assert any(s.saturated[2] for _, s in answers[:first_held])     # it pushed at 7 A
    assert all(max(abs(v) for v in c.current) == 0.0 for c, _ in answers[first_held:])
    assert all(s.holding for _, s in answers[first_held:])
    assert stalled.gravity_estimate == pytest.approx(9.81, abs=0.01)  # g_hat back to g
    ref.publish(JointReference(name=['upper_arm_joint'], position=[Q0[1] + 5 * DEG]))
    ros_graph.spin_for(0.2)
    resumed = [est.send() for _ in range(50)]
    assert not resumed[-1][1].holding
    assert max(abs(c.current[2]) for c, _ in resumed) > 0.5


def test_park_rule_parks_arms_in_position_and_a_new_target_resumes(ros_graph):
    """Arms still in position under a resting reference: zero current, then control again."""
    est = start(ros_graph, state_timeout=5.0)  # the test pauses the samples
    results = ros_graph.set_parameters(NODE, {'park_timeout': 0.5})    # live parameter
    assert all(r.successful for r in results), [r.reason for r in results]
    bad = ros_graph.set_parameters(NODE, {'park_band': -0.01})
    assert not bad[0].successful and 'park_band' in bad[0].reason
    answers = [est.send() for _ in range(100)]  # 1 s of stamps at the held pose
    first_held = next(k for k, (_, s) in enumerate(answers) if s.holding)
    parked = answers[first_held][1]
    assert parked.hold_reason.startswith('parked'), parked.hold_reason
    assert 0.45 < first_held * 0.01 < 0.6
    assert max(abs(v) for v in answers[first_held - 1][0].current) > 0.1  # held at > 0 A
    assert all(max(abs(v) for v in c.current) == 0.0 for c, _ in answers[first_held:])
    assert parked.gravity_estimate == pytest.approx(9.81, abs=0.01)
    # a park is normal operation: /diagnostics says OK (a stall or an estop is a WARN)
    statuses = []
    ros_graph.node.create_subscription(
        DiagnosticArray, '/diagnostics', lambda array: statuses.extend(
            s for s in array.status if s.name.endswith('position_controller')), 50)
    ros_graph.spin_until(lambda: statuses, 3.0, 'a position_controller status')
    assert statuses[-1].message.startswith('holding: parked'), statuses[-1].message
    assert statuses[-1].level == DiagnosticStatus.OK
    ref = ros_graph.publisher(JointReference, 'position_controller/reference', command_qos())
    ros_graph.wait_for_subscribers(ref)
    ref.publish(JointReference(name=['upper_arm_joint'], position=[Q0[1] + 5 * DEG]))
    ros_graph.spin_for(0.2)
    resumed = [est.send() for _ in range(50)]
    assert not resumed[-1][1].holding
    assert max(abs(c.current[2]) for c, _ in resumed) > 0.1


def test_unknown_digital_channels_are_counted_and_known_ones_still_apply(ros_graph):
    est = start(ros_graph, state_timeout=5.0)  # the test pauses the samples
    est.send()
    counts = []

    def on_diagnostics(array):
        for status in array.status:
            if status.name.endswith('position_controller'):
                counts.extend(int(v.value) for v in status.values
                              if v.key == 'unknown_io_digital_channels')
    ros_graph.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 50)
    digital = ros_graph.publisher(DigitalInputs, 'io/digital', sensor_qos())
    ros_graph.wait_for_subscribers(digital)
    # a driver serving one more input than the stop sensors, and a misspelt joint
    channels = ['lower_arm_joint/upper_stop', 'winch/slack_switch', 'lower_arm/lower_stop']
    digital.publish(DigitalInputs(channels=channels, state=[True, True, True]))
    ros_graph.spin_for(0.2)
    ref = ros_graph.publisher(JointReference, 'position_controller/reference', command_qos())
    ros_graph.wait_for_subscribers(ref)
    ref.publish(JointReference(name=['lower_arm_joint'], position=[Q0[0] + 10 * DEG]))
    ros_graph.spin_for(0.2)
    statuses = [est.send()[1] for _ in range(30)]
    assert max(s.reference[1] for s in statuses) <= Q0[0] + 1e-12   # the known stop applies
    ros_graph.spin_until(lambda: counts and counts[-1] >= 2, 5.0,
                         'unknown_io_digital_channels >= 2 on /diagnostics')


def test_position_target_is_clamped_to_limits_minus_margin(ros_graph):
    est = start(ros_graph, state_timeout=5.0, limit_margin=[0.05, 0.05, 0.05],
                max_joint_speed=[1.0, 1.0, 1.0], max_joint_acceleration=[10.0, 10.0, 10.0])
    est.send()
    ref = ros_graph.publisher(JointReference, 'position_controller/reference', command_qos())
    ros_graph.wait_for_subscribers(ref)
    ref.publish(JointReference(name=ARMS, position=[3.0, 0.0]))  # far above the limits
    ros_graph.spin_for(0.2)
    statuses = [est.send()[1] for _ in range(150)]
    assert statuses[-1].reference[1] == pytest.approx(86.0 * DEG - 0.05, abs=1e-9)
    assert statuses[-1].reference[2] == pytest.approx(-24.4 * DEG - 0.05, abs=1e-9)
    assert max(s.reference_velocity[1] for s in statuses) <= 1.0 + 1e-9


def test_thesis_preset_file_sets_the_thesis_gains(ros_graph):
    ros_graph.start('crane_control', 'position_controller', parameters={'preset': 'thesis'},
                    params_files=load_graph().preset_files(NODE, 'thesis'))
    FakeEstimator(ros_graph).wait_ready()
    got = ros_graph.get_parameters(NODE, ['gains.p1', 'gains.q1', 'gains.k_i',
                                          'reference_feedforward'])
    assert got == {'gains.p1': [0.01] * 3, 'gains.q1': [1.0] * 3, 'gains.k_i': 400.0,
                   'reference_feedforward': False}
