"""The base joint over ROS: the lab chain in real time, with and without the base gyro.

plant -> io/adc -> sensor_driver -> imu/* -> estimator -> joint_states ->
position_controller -> io/actuator_currents -> plant (lab preset), the test node
reading the plant's true state on ``sim/joint_states``.

Without the base gyro (the lab as it is, Sec. 5.1.3) the estimator publishes no
``base_joint``: a base reference is rejected and counted, the base does not move, and
the teleop's base axis drives it open loop (crane_control README, "Joints without
feedback").  With the base gyro switched on as ``crane up --base-gyro`` /
``base_gyro:=true`` do (:func:`crane_bringup.graph.base_gyro_parameters`), a base step
is tracked in closed loop through the estimator.

Bound of the closed-loop step (derived, not fitted).  The controller follows the
estimate, so the true angle's error is the estimate's, plus the law's residue:

* the estimate is the base gyro's rate integrated from the estimator reset (no
  absolute base sensor), after a standstill calibration of 200 frames (driver
  ``calibration.samples``).  Residual bias: the mean's noise 0.35 deg/s / sqrt(200)
  = 0.025 deg/s (crane.yaml ``gyro_noise_std_deg_s``), 4 sigma 0.099 deg/s; half an
  ADC count 0.0061 deg/s (eq. 5.1, Table 5.1); the bias random walk 0.005
  deg/s/sqrt(s) from the window's start (2.2 s before the reset) to the end, 4 sigma;
  times the time T from the reset to the end (measured: the controller starts after the
  reset);
* the integrated white noise, 4 sigma: 4 * 0.35 deg/s * 10 ms * sqrt(T / 10 ms);
* the law's residue 2 s after the shaped move ends (base A1 = A2 = -5 1/s, an exact
  model of a frictionless slew: in-process on the true state 4e-5 rad): < 0.05 deg.

For T = 8 s: 1.8 deg, against the 11.5 deg step (an uncontrolled base stays at 0).
"""

import math
import time

from crane_bringup.graph import base_gyro_parameters
from crane_common.qos import command_qos, sensor_qos
from crane_msgs.msg import JointReference
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from sensor_msgs.msg import JointState, Joy
from std_srvs.srv import Trigger

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

DEG = math.pi / 180.0
STEP_RAD = 0.2


def step_bound_deg(t_s):
    """Return the bound of the module docstring [deg] for T = ``t_s`` after the reset."""
    bias = 4.0 * 0.35 / math.sqrt(200.0) + 0.0061 + 4.0 * 0.005 * math.sqrt(t_s + 2.2)
    noise = 4.0 * 0.35 * 0.01 * math.sqrt(t_s / 0.01)
    return bias * t_s + noise + 0.05


class Lab:
    """The chain's nodes, the true state, joint_states and the controller's counters."""

    def __init__(self, graph, base_gyro, teleop=False, controller=True):
        self.graph = graph
        extra = base_gyro_parameters(base_gyro)
        graph.start('crane_sim', 'plant', parameters=dict({'seed': 3}, **extra.get('plant', {})))
        graph.start('crane_estimation', 'sensor_driver', parameters=extra.get('sensor_driver'))
        graph.start('crane_estimation', 'estimator')
        if controller:
            graph.start('crane_control', 'position_controller')
        if teleop:
            graph.start('crane_control', 'teleop')
        self.truth = graph.collect(JointState, 'sim/joint_states', sensor_qos())
        self.joints = graph.collect(JointState, 'joint_states', sensor_qos())
        self.ref = graph.publisher(JointReference, 'position_controller/reference',
                                   command_qos())
        self.counters = {}
        self.message = ''
        graph.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        if controller:
            graph.wait_for_subscribers(self.ref, timeout=30.0)
        graph.spin_until(lambda: self.joints.messages and 'lower_arm_joint'
                         in self.joints.last.name and self.truth.messages, 60.0,
                         'joint_states after the warm-up, and sim/joint_states')

    def _on_diag(self, array):
        for status in array.status:
            if status.name.endswith('position_controller'):
                self.message = status.message
                for value in status.values:
                    self.counters[value.key] = value.value

    def base(self):
        return self.truth.last.position[0]

    def reference(self, names, position):
        self.ref.publish(JointReference(name=list(names), position=list(position)))


def test_without_base_gyro_a_base_reference_is_rejected_and_the_stick_drives_it(ros_graph):
    lab = Lab(ros_graph, base_gyro=False, teleop=True)
    assert 'base_joint' not in lab.joints.last.name
    start = lab.base()
    lab.reference(['base_joint'], [STEP_RAD])
    ros_graph.spin_until(lambda: int(lab.counters.get('references_without_feedback', 0)) >= 1,
                         10.0, 'references_without_feedback on /diagnostics\n'
                         + ros_graph.logs())
    assert int(lab.counters['rejected_position_controller_reference']) >= 1
    ros_graph.spin_for(2.0)
    # no current on a frictionless slew: it does not move at all
    assert abs(lab.base() - start) < 1e-9, (start, lab.base())

    # the teleop's base axis (0), deadman button 4, at +half stick: 4 deg/s requested
    joy = ros_graph.publisher(Joy, 'joy', sensor_qos())
    ros_graph.wait_for_subscribers(joy, timeout=20.0)
    stick = {'base': 0.5, 'deadman': 1}

    def send_joy():
        axes = [0.0] * 6
        axes[0] = stick['base']
        buttons = [0] * 8
        buttons[4] = stick['deadman']
        joy.publish(Joy(axes=axes, buttons=buttons))
    timer = ros_graph.node.create_timer(0.05, send_joy)
    ros_graph.spin_for(2.5)
    moved = lab.base() - start
    stick['deadman'] = 0                       # release: braked to rest
    ros_graph.spin_for(1.0)
    rest = lab.base()
    ros_graph.spin_for(1.0)
    ros_graph.node.destroy_timer(timer)
    creep = abs(lab.base() - rest)
    print('open loop: base +%.2f deg in 2.5 s at 4 deg/s requested; %.3f deg in the '
          'second after the stop' % (moved / DEG, creep / DEG))
    # in the stick's direction, at least half of 4 deg/s over the last 1.5 s (the first
    # second: discovery of the teleop's writer, 0.14 s of acceleration)
    assert moved > 3.0 * DEG, moved / DEG
    assert moved < 10.5 * DEG, moved / DEG     # not faster than requested: 4 deg/s * 2.5 s
    # braked: open loop on a frictionless slew, what remains is the timing mismatch of the
    # real-time loop (a current applied one period longer than planned leaves 0.5 rad/s^2
    # * 10 ms = 0.29 deg/s); less than a quarter of the 4 deg/s it ran at
    assert creep < 1.0 * DEG, creep / DEG


def test_with_base_gyro_a_base_step_is_tracked_in_closed_loop(ros_graph):
    # the standstill calibration before the controller starts: the lab's self-locking
    # arms and the undriven base stand still for the gyros' 200-frame window
    lab = Lab(ros_graph, base_gyro=True, controller=False)
    ros_graph.spin_until(lambda: 'base_joint' in lab.joints.last.name, 30.0,
                         'base_joint in joint_states')
    ros_graph.spin_for(2.2)
    response = ros_graph.call_service(Trigger, 'sensor_driver/calibrate', Trigger.Request())
    assert response.success, response.message
    assert ros_graph.call_service(Trigger, 'estimator/reset', Trigger.Request()).success
    reset_s = time.monotonic()
    ros_graph.start('crane_control', 'position_controller')
    ros_graph.wait_for_subscribers(lab.ref, timeout=30.0)
    lab.joints.clear()
    ros_graph.spin_until(lambda: lab.joints.messages and 'base_joint' in lab.joints.last.name
                         and 'lower_arm_joint' in lab.joints.last.name, 30.0,
                         'joint_states with the base after the reset')
    ros_graph.spin_for(0.5)
    assert abs(lab.base()) < 1e-9               # never driven: still at its start
    lab.reference(['base_joint'], [STEP_RAD])
    # the shaped move: 8 deg/s, 0.5 rad/s^2 -> 1.71 s; then 2 s to settle, 1 s checked
    ros_graph.spin_for(3.7)
    samples = []
    timer = ros_graph.node.create_timer(0.05, lambda: samples.append(lab.base()))
    ros_graph.spin_for(1.0)
    ros_graph.node.destroy_timer(timer)
    errors = [abs(b - STEP_RAD) / DEG for b in samples]
    bound = step_bound_deg(time.monotonic() - reset_s)
    print('closed loop: base %.3f deg against %.3f (max error %.3f deg, bound %.2f deg, '
          '%.1f s after the reset)' % (samples[-1] / DEG, STEP_RAD / DEG, max(errors), bound,
                                       time.monotonic() - reset_s))
    assert samples and max(errors) <= bound, ros_graph.logs()
