"""winch_controller with the crane_sim plant over ROS, in lockstep (sim time from /clock).

Manual mode follows its speed reference and brakes when it goes to 0; a 1 m soft
landing in the lab preset touches down softly, checked against the plant's ground
truth (sim/touchdown, sim/load), which the controller never reads.
"""

from crane_common.qos import command_qos, latched_qos, sensor_qos
from crane_msgs.action import SoftLand
from crane_msgs.msg import WinchCommand, WinchFeedback, WinchStatus
from geometry_msgs.msg import PointStamped
from crane_winch.settings import default_settings
import numpy as np
import pytest
from rclpy.action import ActionClient
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, Float64

from crane_sim.plant import Plant

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

STATUS_SUCCEEDED = 4
STATUS_ABORTED = 6


def seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def start_lab(graph, load_mass, wire_on_reel, ground_height=-10.0, controller=None):
    """Start the lockstep plant and the controller; return the io/winch collector."""
    feedback = graph.collect(WinchFeedback, 'io/winch', sensor_qos())
    status = graph.collect(WinchStatus, 'winch/status', sensor_qos())
    graph.start('crane_sim', 'plant', parameters={
        'preset': 'lab', 'load_mass': load_mass, 'initial_wire_on_reel': wire_on_reel,
        'ground_height': ground_height, 'lockstep': True, 'noise_scale': 0.0})
    params = {'use_sim_time': True, 'load_mass': load_mass}
    params.update(controller or {})
    graph.start('crane_winch', 'winch_controller', parameters=params)
    graph.wait_for_node('winch_controller', timeout=20.0)
    graph.wait_for_messages(status, 5, timeout=20.0, what='winch/status (feedback flowing)')
    graph.node.destroy_subscription(status.subscription)
    graph.wait_for_messages(feedback, 5, timeout=20.0)
    return feedback


def sim_time(feedback):
    return seconds(feedback.last.header.stamp)


def every_sample_qos():
    """Reliable and deep: the test probe, slower than the lockstep loop, keeps every sample."""
    return QoSProfile(depth=100000, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def feedback_sample_stamps(progress, samples):
    """Stamps [s] of the io/winch samples the action feedback messages were sent on.

    A feedback message repeats the wire on reel and wire speed of its sample, which
    identify the sample while the wire moves.  A value seen on several samples (the
    braked wire before the landing) gets the latest of them, the landing's first sample.
    None for a feedback whose sample the probe did not receive.
    """
    stamp_of = {}
    for m in samples:
        stamp_of[(m.wire_on_reel, m.wire_speed)] = seconds(m.header.stamp)
    return [stamp_of.get((p.wire_on_reel, p.wire_speed)) for p in progress]


def check_action_feedback(progress, samples, result, wire_on_reel, ground_distance):
    """Check the SoftLand feedback: >= 10 Hz of sample (sim) time, fields match the result."""
    fields = ('wire_on_reel', 'wire_speed', 'path_parameter', 'path_reference',
              'speed_reference', 'path_error', 'speed_error', 'voltage')
    assert all(np.isfinite(getattr(p, k)) for p in progress for k in fields)
    assert max(abs(p.voltage) for p in progress) <= 24.0
    # the rate, counted over the result's duration (the node's time base: the io/winch
    # stamps, here sim time; from the first sample of the landing to touchdown): the
    # messages sent while the load still hangs above the ground
    hanging = [p for p in progress if p.wire_on_reel > wire_on_reel - ground_distance]
    assert len(hanging) >= 10.0 * result.duration
    # ... and at every message: no gap between two consecutive ones above 0.1 s
    stamps = feedback_sample_stamps(progress, samples)
    assert stamps[0] is not None and stamps[-1] is not None
    assert (len(progress) - 1) / (stamps[-1] - stamps[0]) >= 10.0
    matched = [(k, t) for k, t in enumerate(stamps) if t is not None]
    assert len(matched) >= 0.9 * len(progress)        # the probe misses almost no sample
    for (k0, t0), (k1, t1) in zip(matched, matched[1:]):    # k1 - k0 > 1: a sample missed
        assert 0.0 < t1 - t0 <= 0.1 * (k1 - k0) + 1e-6, (k0, t0, k1, t1)
    # the result's maxima are taken over the lowering before touchdown: the feedback
    # sent then (a subset of its samples) stays within them
    assert max(abs(p.path_error) for p in hanging) <= result.max_path_error + 1e-12
    assert max(abs(p.speed_error) for p in hanging) <= result.max_speed_error + 1e-12
    # max_speed_error: finite, <= 0.02 m/s (the bound of the speed error, as of the
    # touchdown speed); from rest the profile starts at the 0.01 m/s touchdown speed, so
    # the first sample's speed error, and the result, are at least that (README)
    assert np.isfinite(result.max_speed_error) and np.isfinite(result.max_path_error)
    assert 0.01 - 1e-6 <= result.max_speed_error <= 0.02


@pytest.mark.parametrize('mode, load_mass, reference', [
    ('voltage', 6.0, 0.08), ('voltage', 16.0, -0.05), ('speed', 6.0, 0.08)])
def test_manual_mode_follows_reference_and_brakes(ros_graph, mode, load_mass, reference):
    feedback = start_lab(ros_graph, load_mass, 95.0, controller={
        'manual.command_mode': mode, 'manual.reference_timeout': 0.0})
    commands = ros_graph.collect(WinchCommand, 'io/winch_command', command_qos())
    pub = ros_graph.publisher(Float64, 'winch/speed_reference', command_qos())
    ros_graph.wait_for_subscribers(pub)
    pub.publish(Float64(data=reference))
    ros_graph.spin_until(lambda: not feedback.last.brake_engaged, 10.0, 'the brake released')
    released = sim_time(feedback)
    ros_graph.spin_until(lambda: sim_time(feedback) > released + 3.0, 60.0, '3 s of sim time')
    steady = [m.wire_speed for m in feedback.messages
              if seconds(m.header.stamp) > released + 2.0]
    assert np.mean(steady) == pytest.approx(reference, rel=0.1)
    assert max(abs(s - reference) for s in steady) < 0.1 * abs(reference)
    expected = WinchCommand.MODE_VOLTAGE if mode == 'voltage' else WinchCommand.MODE_SPEED
    assert commands.last.mode == expected
    # reference 0: brake engaged within 0.5 s (sim time, from the sample the stop was sent at)
    stop = sim_time(feedback)
    pub.publish(Float64(data=0.0))
    ros_graph.spin_until(lambda: feedback.last.brake_engaged, 20.0, 'the brake')
    assert sim_time(feedback) - stop < 0.5
    assert abs(feedback.last.wire_speed) < 1e-9


def test_soft_landing_1m_lab_touchdown_against_ground_truth(ros_graph):
    wire_on_reel = 99.0
    start_z = Plant('lab', load_mass_kg=16.0, initial_wire_on_reel=wire_on_reel).load_position[2]
    touchdown = ros_graph.collect(Float64, 'sim/touchdown', latched_qos())
    load = ros_graph.collect(PointStamped, 'sim/load', sensor_qos())
    status = ros_graph.collect(WinchStatus, 'winch/status', sensor_qos())
    samples = ros_graph.collect(WinchFeedback, 'io/winch', every_sample_qos())
    feedback = start_lab(ros_graph, 16.0, wire_on_reel, ground_height=start_z - 1.0)
    client = ActionClient(ros_graph.node, SoftLand, 'winch/soft_land',
                          feedback_sub_qos_profile=every_sample_qos())
    ros_graph.spin_until(client.server_is_ready, 10.0, 'the winch/soft_land server')
    # and its feedback publisher, or the first feedback messages can be lost
    ros_graph.spin_until(
        lambda: ros_graph.node.count_publishers('winch/soft_land/_action/feedback') > 0,
        10.0, 'the winch/soft_land feedback publisher')
    progress = []
    handle = ros_graph.spin_until_future(
        client.send_goal_async(SoftLand.Goal(distance=1.0),
                               feedback_callback=lambda m: progress.append(m.feedback)),
        10.0, 'the goal response')
    assert handle.accepted
    start = sim_time(feedback)
    response = ros_graph.spin_until_future(handle.get_result_async(), 240.0, 'the landing')
    result = response.result
    assert response.status == STATUS_SUCCEEDED, result.message
    assert result.success and result.landed and 'touchdown' in result.message
    # the plant's ground truth
    ros_graph.wait_for_messages(touchdown, 1, timeout=5.0)
    true_speed = touchdown.messages[0].data
    assert len(touchdown) == 1                                   # landed once, not lifted
    assert 0.0 < true_speed <= 0.02
    assert result.touchdown_speed == pytest.approx(true_speed, abs=2e-3)
    assert result.max_path_error <= 5e-3
    # the 1 m to the ground plus the landing slack paid out after the touchdown
    slack = default_settings()['touchdown.landing_slack']
    assert result.distance_lowered == pytest.approx(1.0 + slack, abs=0.01)
    assert 20.0 < result.duration < 30.0                         # 1 m at <= 0.1 m/s
    assert load.last.point.z == pytest.approx(start_z - 1.0, abs=1e-6)   # still on the ground
    # limits over the landing: |V| <= 24 V, brake at the end
    during = [m for m in feedback.messages if seconds(m.header.stamp) >= start]
    assert max(abs(m.motor_voltage) for m in during) <= 24.0
    last = (progress[-1].wire_on_reel, progress[-1].wire_speed)
    ros_graph.spin_until(lambda: any((m.wire_on_reel, m.wire_speed) == last
                                     for m in reversed(samples.messages)),
                         5.0, 'the io/winch sample of the last feedback')
    check_action_feedback(progress, samples.messages, result, wire_on_reel, 1.0)
    ros_graph.spin_until(lambda: feedback.last.brake_engaged, 5.0, 'the brake after touchdown')
    assert status.last.mode_name == 'brake' and 'touchdown' in status.last.message


def test_landing_after_an_estop_aborted_one_returns_its_full_result(ros_graph):
    """An estop aborts landing 1 with a reason; landing 2 then ends with its own result.

    Regression: the node logged both outcomes from one call site with two severities,
    which rclpy refuses ('Logger severity cannot be changed between calls'); the
    exception after ``succeed()`` made the action return an empty default Result.
    """
    wire_on_reel = 99.0
    start_z = Plant('lab', load_mass_kg=6.0, initial_wire_on_reel=wire_on_reel).load_position[2]
    feedback = start_lab(ros_graph, 6.0, wire_on_reel, ground_height=start_z - 0.3)
    estop = ros_graph.publisher(Bool, 'estop', latched_qos())
    ros_graph.wait_for_subscribers(estop)
    client = ActionClient(ros_graph.node, SoftLand, 'winch/soft_land')
    ros_graph.spin_until(client.server_is_ready, 10.0, 'the winch/soft_land server')

    first = ros_graph.spin_until_future(client.send_goal_async(SoftLand.Goal(distance=0.3)),
                                        10.0, 'the first goal response')
    assert first.accepted
    ros_graph.spin_until(lambda: feedback.last.wire_speed > 0.005, 30.0, 'paying out')
    estop.publish(Bool(data=True))
    aborted = ros_graph.spin_until_future(first.get_result_async(), 30.0, 'the abort')
    assert aborted.status == STATUS_ABORTED
    assert not aborted.result.success and 'estop' in aborted.result.message
    estop.publish(Bool(data=False))
    ros_graph.spin_until(lambda: feedback.last.brake_engaged, 10.0, 'the brake')

    second = ros_graph.spin_until_future(client.send_goal_async(SoftLand.Goal(distance=0.3)),
                                         10.0, 'the second goal response')
    assert second.accepted
    response = ros_graph.spin_until_future(second.get_result_async(), 120.0, 'landing 2')
    result = response.result
    assert response.status == STATUS_SUCCEEDED, result.message
    assert result.success and result.landed and 'touchdown' in result.message
    assert 0.0 < result.touchdown_speed <= 0.02
    assert result.duration > 0.0 and result.distance_lowered > 0.0
