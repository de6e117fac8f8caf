"""Closed loop over ROS: plant (lockstep) + position_controller (+ sensor_driver, estimator).

The test node streams the Sec. 4.1.4 sine reference theta_d = theta_0 + 5 deg
sin(pi t / 4) on both arms (eq. 4.17 about the start pose, ERRATA 22) as
JointReference samples with position, velocity and acceleration, stamped with the
sim time of each plant sample (it answers every sim/joint_states message).

Measures as test_closed_loop.py (the in-process acceptance runs):

* thesis preset, 16 kg, true-state feedback (the controller's joint_states remapped
  to sim/joint_states): |q - x_d| < 4e-3 rad for t >= 3 s (ERRATA 16 lag without
  feed-forward ~2.5e-3 rad); mean |i| over t in [4, 12] s 2.1 A (lower) and 1.7 A
  (upper) +-10 %; tip x 1.749-1.904 m, z 1.131-1.621 m (+-1 cm).
* lab preset with the estimator in the loop (sensor_driver + estimator), sensor
  noise on, actuator friction off (a crane_parameters file): over the last 10 s the
  true arm angles track the reference with RMS <= 0.5 deg and max <= 1.5 deg.
"""

import math
import os
import time

from crane_bringup.graph import load_graph
from crane_common.qos import command_qos
from crane_description.crane_model import CraneModel
from crane_description.parameters import load_parameters
from crane_msgs.msg import ActuatorCurrents, JointReference, WinchCommand
import numpy as np
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DEG = math.pi / 180.0
Q0 = (0.0, 45.0 * DEG, -45.0 * DEG)
AMPLITUDE = 5.0 * DEG
OMEGA = math.pi / 4.0
LOAD_KG = 16.0
ARMS = ['lower_arm_joint', 'upper_arm_joint']
DEEP = QoSProfile(depth=2000, history=HistoryPolicy.KEEP_LAST,
                  reliability=ReliabilityPolicy.RELIABLE)


def start_plant(graph, parameters, adc_subscribers=0):
    """Start the plant in lockstep, paused; release it once the graph is matched.

    A lockstep plant that is not paused steps freely (zero current) until it has
    discovered its command publishers, on a loaded machine for seconds of sim time in
    which the arms fall (no friction).  Started with ``paused:=true`` it publishes
    sample 0 only when released.  Before releasing, wait until this test node sees the
    plant's subscriptions on both command topics and (``adc_subscribers``) the
    subscribers of io/adc, plus a margin for the plant's own side of the discovery.
    """
    graph.start('crane_sim', 'plant', parameters=dict(parameters, lockstep=True, paused=True))
    graph.wait_for_node('/plant', timeout=30.0)
    node = graph.node

    def matched():
        return (node.count_subscribers('io/actuator_currents') > 0
                and node.count_subscribers('io/winch_command') > 0
                and node.count_publishers('io/actuator_currents') > 0
                and node.count_subscribers('io/adc') >= adc_subscribers
                and node.count_publishers('sim/joint_states') > 0)

    graph.spin_until(matched, 30.0, 'the lockstep graph to be matched')
    graph.spin_for(1.0)
    results = graph.set_parameters('/plant', {'paused': False})
    assert all(r.successful for r in results), [r.reason for r in results]


def require_executable(package, executable):
    """Skip (naming what is missing) if a colleague's executable is not installed."""
    from crane_bringup.testing import executable_path
    try:
        executable_path(package, executable)
    except Exception as error:  # noqa: BLE001 - not built / package unknown
        pytest.skip('%s/%s not available: %s' % (package, executable, error))


def sine(t):
    """Return (position, velocity, acceleration) offsets of eq. 4.17 at sim time t."""
    s, c = math.sin(OMEGA * t), math.cos(OMEGA * t)
    return AMPLITUDE * s, AMPLITUDE * OMEGA * c, -AMPLITUDE * OMEGA * OMEGA * s


def _seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


class SineStreamer:
    """Answers every true-state sample with the reference at its stamp; records the run.

    It also answers each sample with a brake command on io/winch_command once it has
    both the sample and the controller's currents of that stamp, so the lockstep plant
    waits for this node too and nothing is missed (io/actuator_currents has depth 1).
    """

    def __init__(self, graph, start_s=0.0):
        self.graph = graph
        self.start_s = start_s  # sim time of the sine's t = 0; None = no stream yet
        self.pub = graph.publisher(JointReference, 'position_controller/reference',
                                   command_qos())
        self.winch = graph.publisher(WinchCommand, 'io/winch_command', command_qos())
        self.truth = {}
        self.currents = {}
        graph.node.create_subscription(JointState, 'sim/joint_states', self._on_truth, DEEP)
        graph.node.create_subscription(ActuatorCurrents, 'io/actuator_currents',
                                       self._on_currents, DEEP)
        self.last_t = -1.0

    def _on_truth(self, msg):
        t = _seconds(msg.header.stamp)
        self.truth[round(t, 6)] = tuple(msg.position)
        self.last_t = max(self.last_t, t)
        if self.start_s is not None and t >= self.start_s:
            p, v, a = sine(t - self.start_s)
            ref = JointReference(name=ARMS, position=[Q0[1] + p, Q0[2] + p],
                                 velocity=[v, v], acceleration=[a, a])
            ref.header.stamp = msg.header.stamp
            self.pub.publish(ref)
        self._answer(msg.header.stamp)

    def _on_currents(self, msg):
        self.currents[round(_seconds(msg.header.stamp), 6)] = tuple(msg.current)
        self._answer(msg.header.stamp)

    def _answer(self, stamp):
        key = round(_seconds(stamp), 6)
        if key in self.truth and key in self.currents:
            brake = WinchCommand(mode=WinchCommand.MODE_BRAKE)
            brake.header.stamp = stamp
            self.winch.publish(brake)

    def run_until(self, t_end, timeout):
        self.graph.spin_until(lambda: self.last_t >= t_end, timeout,
                              'sim time %.1f s (at %.2f s)' % (t_end, self.last_t))

    def control_start(self, timeout):
        """Wait for the loop to close; return the first stamp of the gated run [s].

        The lockstep plant runs freely (zero current) until it has discovered its
        command publishers, on a loaded machine for seconds of sim time; the measures
        start once the controller answers every sample.
        """
        def closed():
            stamps = sorted(set(self.truth) & set(self.currents))
            return len(stamps) >= 20 and stamps[-1] - stamps[-20] < 0.195 + 1e-6
        self.graph.spin_until(closed, timeout, 'the lockstep loop to close')
        stamps = sorted(set(self.truth) & set(self.currents))
        return stamps[-20]

    def arrays(self):
        """Return t (N,), q (N, 3) true state, i (N, 3) for the stamps with both."""
        stamps = sorted(set(self.truth) & set(self.currents))
        t = np.array(stamps)
        q = np.array([self.truth[s] for s in stamps])
        i = np.array([self.currents[s] for s in stamps])
        return t, q, i


def reference_at(t, start_s=0.0):
    offsets = np.array([sine(x - start_s)[0] for x in t])
    return np.column_stack([Q0[1] + offsets, Q0[2] + offsets])


def start_loop(graph, plant_parameters, controller_parameters, remaps=None):
    """Start the controller first (so the lockstep plant waits for it), then the plant."""
    streamer = SineStreamer(graph)
    preset = controller_parameters.get('preset', 'lab')
    graph.start('crane_control', 'position_controller', remaps=remaps,
                parameters=dict(controller_parameters, use_sim_time=True),
                params_files=load_graph().preset_files('position_controller', preset))
    graph.wait_for_node('/position_controller', timeout=30.0)
    graph.wait_for_subscribers(streamer.pub, timeout=20.0)
    start_plant(graph, plant_parameters)
    return streamer


def test_thesis_sine_tracking_with_true_state_over_ros(ros_graph):
    require_executable('crane_sim', 'plant')
    # no ground under the load: the thesis' runs have none (and nothing lands while the
    # plant runs freely before it discovers the controller)
    streamer = start_loop(
        ros_graph, {'preset': 'thesis', 'load_mass': LOAD_KG, 'seed': 1,
                    'ground_height': -10.0},
        {'preset': 'thesis', 'load_mass': LOAD_KG},
        remaps={'joint_states': 'sim/joint_states'})
    started = time.monotonic()
    t0 = streamer.control_start(timeout=120.0)
    streamer.run_until(t0 + 12.0, timeout=300.0)
    wall = time.monotonic() - started
    t, q, i = streamer.arrays()
    run = t >= t0
    assert np.count_nonzero(run) > 1190, 'lost samples: %d of 1200' % np.count_nonzero(run)
    assert np.all(np.isfinite(i)) and np.max(np.abs(i)) <= 7.0
    error = np.abs(q[:, 1:] - reference_at(t))
    late = t >= t0 + 3.0
    assert np.max(error[late]) < 4e-3, np.max(error[late])
    period = (t >= t0 + 4.0) & (t <= t0 + 12.0)  # one full sine period
    mean_abs = np.mean(np.abs(i[period]), axis=0)
    assert mean_abs[1] == pytest.approx(2.1, rel=0.10)
    assert mean_abs[2] == pytest.approx(1.7, rel=0.10)
    model = CraneModel(load_parameters('thesis'))
    tips = np.array([model.tip_position(x) for x in q[period]])
    assert tips[:, 0].min() == pytest.approx(1.749, abs=0.01)
    assert tips[:, 0].max() == pytest.approx(1.904, abs=0.01)
    assert tips[:, 2].min() == pytest.approx(1.131, abs=0.01)
    assert tips[:, 2].max() == pytest.approx(1.621, abs=0.01)
    print('thesis sine over ROS: control from %.2f s, %d samples in %.1f s wall, max late '
          'error %.2e rad, mean |i| %s A' % (t0, len(t), wall, np.max(error[late]),
                                             np.round(mean_abs, 3)))


def test_lab_sine_tracking_with_estimator_over_ros(ros_graph, tmp_path):
    """Estimator in the loop: settle at q0 first (shaped target), then the sine for 16 s.

    The estimator needs a few seconds to converge after start (its first estimates are
    off); the controller holds its first estimate and moves to the target q0 (8 deg/s
    ramp), the sine starts at t_s = t0 + 8 s and the last 10 s are measured.

    The estimator runs without its warm-up (``warmup: 0``; in-process:
    test_lab_estimator_loop).  The warm-up withholds the arm joints for 0.5 s, so the
    controller holds 0 A, and with friction off nothing holds the arms at 0 A: they fell
    onto their end stops (upper arm at ~350 deg/s, past the gyro's +-300 deg/s rail) and
    the estimate the controller resumed on was 10-30 deg off; 3 of 6 runs diverged
    (RMS up to 13.6 / 34 deg).  With the self-locking actuators of the lab (friction on)
    the hold holds; that start is covered by the lab scenarios.
    """
    for package, executable in (('crane_sim', 'plant'), ('crane_estimation', 'sensor_driver'),
                                ('crane_estimation', 'estimator')):
        require_executable(package, executable)
    no_friction = os.path.join(str(tmp_path), 'lab_no_friction.yaml')
    with open(no_friction, 'w') as stream:
        yaml.safe_dump({'base_preset': 'lab',
                        'actuators': {'friction': {'enabled': False}}}, stream)
    streamer = SineStreamer(ros_graph)
    streamer.start_s = None  # no stream until the estimator settled
    # consumers first, so that the lockstep plant finds its command publishers
    ros_graph.start('crane_estimation', 'estimator',
                    parameters={'preset': 'lab', 'use_sim_time': True, 'warmup': 0.0})
    ros_graph.start('crane_estimation', 'sensor_driver',
                    parameters={'preset': 'lab', 'use_sim_time': True})
    # no park rule: without friction nothing holds the arms at zero current (the 8 s
    # hold at q0 below would park them, and they fell)
    ros_graph.start('crane_control', 'position_controller',
                    parameters={'preset': 'lab', 'load_mass': LOAD_KG, 'use_sim_time': True,
                                'park_timeout': 0.0})
    for name in ('/estimator', '/sensor_driver', '/position_controller'):
        ros_graph.wait_for_node(name, timeout=30.0)
    ros_graph.wait_for_subscribers(streamer.pub, timeout=20.0)
    # a position-only target before the first joint_states: applied after the initial hold
    streamer.pub.publish(JointReference(name=ARMS, position=[Q0[1], Q0[2]]))
    ros_graph.spin_for(0.2)
    start_plant(ros_graph, {'preset': 'lab', 'crane_parameters': no_friction,
                            'load_mass': LOAD_KG, 'seed': 7, 'noise_scale': 1.0},
                adc_subscribers=1)
    t0 = streamer.control_start(timeout=120.0)
    assert t0 < 0.1, 'the controller closed the loop only at %.2f s: the arms fell' % t0
    streamer.start_s = t0 + 8.0
    duration = 16.0
    t_end = streamer.start_s + duration
    streamer.run_until(t_end, timeout=900.0)
    t, q, i = streamer.arrays()
    run = t >= t0
    assert np.count_nonzero(run) > 0.99 * (t_end - t0) * 100
    assert np.all(np.isfinite(i)) and np.max(np.abs(i)) <= 7.0
    window = t >= t_end - 10.0
    error_deg = np.degrees(q[window, 1:] - reference_at(t[window], streamer.start_s))
    rms = np.sqrt(np.mean(error_deg ** 2, axis=0))
    peak = np.max(np.abs(error_deg), axis=0)
    print('lab sine with estimator: RMS %s deg, max %s deg'
          % (np.round(rms, 3), np.round(peak, 3)))
    assert np.all(rms <= 0.5), rms
    assert np.all(peak <= 1.5), peak
