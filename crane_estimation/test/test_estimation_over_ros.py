"""Accuracy of plant -> sensor_driver -> estimator over ROS (lab preset, default noise, seeded).

The plant runs in lockstep; the test node plays the controller: it answers every
``estimator/state`` with an ``io/actuator_currents`` command of the same stamp, so the
plant advances one PLC cycle only after the whole chain processed the last one (no
sample is lost, the run is deterministic and as fast as the machine allows).  To move
the arms without the position controller, the test node runs a velocity PI loop on
the ground truth ``sim/joint_states`` (test-only; nothing in the control path reads
``sim/*``).

The plant is told that ``io/actuator_currents`` is required (``lockstep_required_commands``),
so it does not start before it has matched the test node's publisher.  A sample may still
time out (``lockstep_timeout``) on a loaded machine, so the controller starts its schedule
(rest, ramp) at ``t0``: the stamp after which every sample arrived in order, found online as
the start of the first 1 s run of consecutive 10 ms stamps.  All windows are relative to
``t0``.

The true gyro biases are reproduced in-process from the same seed (the bias random walk
of :class:`crane_sim.sensor_emulation.SensorEmulator` depends only on the seed and the
sample times, not on the motion), so the run needs no ``sim/gyro_bias`` subscription.

``bench/estimator_accuracy.py --ros`` prints the same figures as a table
(:func:`run_lab`, :func:`figures`).
"""

import math
import time

from crane_msgs.msg import ActuatorCurrents, EstimatorState
import numpy as np
import pytest
from sensor_msgs.msg import JointState

from crane_bringup.testing import RosTestGraph
from crane_common.qos import command_qos, sensor_qos
from crane_description.parameters import load_parameters
from crane_sim.sensor_emulation import SensorEmulator

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SEED = 11
PERIOD_S = 0.01
DEG = math.pi / 180.0
REST_S = 30.0                      # standstill, then the ramp
RAMP_S = 3.0
RAMP_RATE = (8.0 * DEG, -8.0 * DEG)    # lower arm raises, upper arm folds (joint limits)
END_S = REST_S + RAMP_S + 0.5
# velocity PI of the test-node "controller" [A/(rad/s)], [A/rad] (tuned in-process on the
# lab plant: velocity error < 0.15 deg/s one second into the ramp)
GAINS = {1: (5.0, 200.0), 2: (5.0 / 3.0, 200.0 / 3.0)}


def true_biases(stamps_s, seed=SEED):
    """Return the plant's gyro biases [rad/s] at ``stamps_s`` (lockstep stamps k * 10 ms)."""
    params = load_parameters('lab')
    emulator = SensorEmulator(params['sensors'], gravity_m_s2=params['crane']['gravity_m_s2'],
                              seed=seed)
    eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    wanted = {int(round(t / PERIOD_S)): t for t in stamps_s}
    out = {}
    for k in range(max(wanted) + 1):
        emulator.sample(0.0 if k == 0 else PERIOD_S, eye, [0, 0, 0], 0.0, eye, [0, 0, 0], 0.0)
        if k in wanted:
            out[wanted[k]] = (emulator.gyro_bias_rad_s['gyro_lower_arm'],
                              emulator.gyro_bias_rad_s['gyro_upper_arm'])
    return out


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class LabController:
    """Answers each estimator/state with currents: zero at rest, velocity PI in the ramp."""

    def __init__(self, graph):
        self.graph = graph
        self.truth = {}
        self.estimate = {}
        self.states = {}
        self.latest_truth = None
        self.integral = {1: 0.0, 2: 0.0}
        self.last_ns = 0
        self.t0 = None
        self.truth_late = 0
        self._run = 0
        self._previous_ns = None
        node = graph.node
        self.pub = node.create_publisher(ActuatorCurrents, 'io/actuator_currents',
                                         command_qos())
        node.create_subscription(JointState, 'sim/joint_states', self._on_truth, sensor_qos())
        node.create_subscription(JointState, 'joint_states', self._on_estimate, sensor_qos())
        node.create_subscription(EstimatorState, 'estimator/state', self._on_state,
                                 sensor_qos())

    def _on_truth(self, msg):
        self.latest_truth = msg
        self.truth[_ns(msg.header.stamp)] = (list(msg.position), list(msg.velocity))

    def _on_estimate(self, msg):
        pairs = zip(msg.position, msg.velocity)
        self.estimate[_ns(msg.header.stamp)] = dict(zip(msg.name, pairs))

    def _on_state(self, msg):
        stamp_ns = _ns(msg.header.stamp)
        self.states[stamp_ns] = (list(msg.gyro_bias), list(msg.sensor_ok))
        self.last_ns = stamp_ns
        if self.t0 is None:
            contiguous = self._previous_ns is not None and \
                stamp_ns - self._previous_ns == int(PERIOD_S * 1e9)
            self._run = self._run + 1 if contiguous else 0
            if self._run >= int(1.0 / PERIOD_S):
                self.t0 = stamp_ns * 1e-9 - 1.0
        self._previous_ns = stamp_ns
        t = stamp_ns * 1e-9 - (self.t0 if self.t0 is not None else 1e9)
        currents = [0.0, 0.0, 0.0]
        truth = self.truth.get(stamp_ns)
        if truth is None and self.latest_truth is not None:     # not yet arrived: newest
            self.truth_late += 1
            truth = (list(self.latest_truth.position), list(self.latest_truth.velocity))
        if REST_S <= t < REST_S + RAMP_S and truth is not None:
            for j in (1, 2):
                error = RAMP_RATE[j - 1] - truth[1][j]
                self.integral[j] += error * PERIOD_S
                kp, ki = GAINS[j]
                currents[j] = max(-7.0, min(7.0, kp * error + ki * self.integral[j]))
        elif t >= REST_S + RAMP_S:
            for j in (1, 2):       # brake the motion with a damping current
                if truth is not None:
                    currents[j] = max(-7.0, min(7.0, -GAINS[j][0] * truth[1][j]))
        command = ActuatorCurrents(joints=['base_joint', 'lower_arm_joint', 'upper_arm_joint'],
                                   current=currents)
        command.header.stamp = msg.header.stamp
        self.pub.publish(command)


def run_lab(log_dir, seed=SEED, print_logs=True):
    """Run the chain for END_S simulated seconds; return the matched records.

    Also used by ``bench/estimator_accuracy.py --ros`` (the same protocol as a table).

    :param print_logs: print the node logs at the end (on failure they are in the error).
    """
    graph = RosTestGraph(log_dir=log_dir)
    start = time.monotonic()
    try:
        controller = LabController(graph)
        # the chain first, so that no sample is lost while it starts; the plant then
        # waits for the test node's command of every sample (lockstep)
        graph.start('crane_estimation', 'sensor_driver', parameters={'use_sim_time': True})
        graph.start('crane_estimation', 'estimator', parameters={'use_sim_time': True})
        graph.wait_for_node('sensor_driver', 30.0)
        graph.wait_for_node('estimator', 30.0)
        graph.spin_until(lambda: graph.node.count_subscribers('io/adc') >= 1
                         and graph.node.count_subscribers('imu/upper_arm') >= 1
                         and graph.node.count_publishers('estimator/state') >= 1, 30.0,
                         'the estimation chain to be connected')
        # lockstep_required_commands: sample 0 goes out only once the plant has matched
        # the test node's command publisher (no free run while discovery is slow)
        graph.start('crane_sim', 'plant', parameters={
            'preset': 'lab', 'seed': seed, 'lockstep': True, 'lockstep_timeout': 0.5,
            'lockstep_required_commands': ['io/actuator_currents']})
        graph.spin_until(lambda: controller.t0 is not None
                         and controller.last_ns * 1e-9 - controller.t0 >= END_S, 240.0,
                         'the lab run to reach %.1f s of simulated time' % END_S)
    finally:
        if print_logs:
            print(graph.logs())
        graph.close()
    wall_s = time.monotonic() - start
    t0 = controller.t0
    stamps = sorted(s for s in set(controller.truth) & set(controller.estimate)
                    if s * 1e-9 >= t0 - 1e-6)
    rows = []
    for stamp_ns in stamps:
        truth = controller.truth[stamp_ns]
        est = controller.estimate[stamp_ns]
        if 'lower_arm_joint' not in est or 'upper_arm_joint' not in est:
            continue
        rows.append((stamp_ns * 1e-9 - t0, truth[0][1], truth[0][2], est['lower_arm_joint'][0],
                     est['upper_arm_joint'][0], truth[1][1], truth[1][2]))
    data = np.array(rows)
    return {'t': data[:, 0], 'q2': data[:, 1], 'q3': data[:, 2], 'q2_est': data[:, 3],
            'q3_est': data[:, 4], 'w2': data[:, 5], 'w3': data[:, 6],
            'states': controller.states, 't0': t0, 'seed': seed,
            'truth_late': controller.truth_late, 'wall_s': wall_s,
            'domain_id': graph.domain_id}


def standstill_window(run):
    """Return the mask of the standstill window (5-10 s after t0)."""
    return (run['t'] >= 5.0) & (run['t'] < 10.0)


def ramp_window(run):
    """Return the mask of the ramp (REST_S to REST_S + RAMP_S after t0)."""
    return (run['t'] >= REST_S) & (run['t'] < REST_S + RAMP_S)


def bias_sample(run):
    """Return (t [s], (lower, upper) estimate, truth, sensor_ok) nearest t0 + REST_S [rad/s]."""
    states = run['states']
    target_ns = int(round((run['t0'] + REST_S) * 1e9))
    stamp_ns = min(states, key=lambda s: abs(s - target_ns))
    assert abs(stamp_ns - target_ns) < 11_000_000, 'no estimator/state near t0 + %g s' % REST_S
    t = stamp_ns * 1e-9
    estimate, ok = states[stamp_ns]
    return t, estimate, true_biases([t], run['seed'])[t], ok


def figures(run):
    """Return the acceptance figures of one run, the keys of bench/estimator_accuracy.py.

    ``q2_rms``/``q3_rms``: standstill RMS angle error [deg]; ``b2_err``/``b3_err``: gyro
    bias error at t0 + REST_S [deg/s]; ``q2_ramp``/``q3_ramp``: max angle error in the
    ramp [deg].
    """
    out = {}
    rest, ramp = standstill_window(run), ramp_window(run)
    for joint in ('q2', 'q3'):
        error_deg = (run[joint + '_est'] - run[joint]) / DEG
        out[joint + '_rms'] = math.sqrt(float(np.mean(error_deg[rest] ** 2)))
        out[joint + '_ramp'] = float(np.max(np.abs(error_deg[ramp])))
    _, estimate, truth, _ = bias_sample(run)
    for key, b_est, b_true in zip(('b2_err', 'b3_err'), estimate, truth):
        out[key] = (b_est - b_true) / DEG
    return out


@pytest.fixture(scope='module')
def lab_run(tmp_path_factory):
    """Run the lab: plant, sensor_driver and estimator over ROS, lockstep."""
    run = run_lab(str(tmp_path_factory.mktemp('lab_run')))
    print('samples whose sim/joint_states came after estimator/state: %d' % run['truth_late'])
    return run


def test_no_sample_lost_and_joint_states_complete(lab_run):
    t = lab_run['t']
    print('lockstep from t0 = %.2f s of plant time' % lab_run['t0'])
    # every PLC cycle from t0 + 1 s on reached the estimator and produced both joints
    # (the test node's own queues may still drop a few sim/ messages just after t0)
    assert t[0] < 1.0
    late = t[t >= 1.0]
    assert np.all(np.diff(late) < 1.5 * PERIOD_S)
    assert late[-1] >= END_S - 0.05


def test_standstill_rms_angle_error(lab_run):
    r = lab_run
    window = standstill_window(r)
    assert window.sum() >= 490
    # the arms really stand still (self-locking actuators, zero current)
    assert np.ptp(r['q2'][window]) < 1e-3 and np.ptp(r['q3'][window]) < 1e-3
    got = figures(r)
    for joint in ('q2', 'q3'):
        rms = got[joint + '_rms']
        print('standstill %s RMS error %.3f deg' % (joint, rms))
        assert rms <= 0.5, '%s RMS error %.3f deg' % (joint, rms)


def test_gyro_bias_estimates_after_30_s(lab_run):
    t, estimate, truth, ok = bias_sample(lab_run)
    assert ok == [True, True]
    got = figures(lab_run)
    for arm, key, b_est, b_true in zip(('lower', 'upper'), ('b2_err', 'b3_err'), estimate,
                                       truth):
        error = got[key]
        print('%s gyro bias at %.2f s: estimate %.4f, true %.4f deg/s (error %.4f)'
              % (arm, t, b_est / DEG, b_true / DEG, error))
        assert abs(error) <= 0.05, '%s bias error %.4f deg/s' % (arm, error)


def test_ramp_8_deg_s_angle_error(lab_run):
    r = lab_run
    ramp = ramp_window(r)
    assert ramp.sum() >= 290
    # the test controller really ramps both joints at 8 deg/s
    steady = (r['t'] >= REST_S + 1.0) & (r['t'] < REST_S + RAMP_S)
    for joint, rate in (('w2', RAMP_RATE[0]), ('w3', RAMP_RATE[1])):
        deviation = np.abs(r[joint][steady] - rate) / DEG
        print('ramp %s: true rate deviates from %.1f deg/s by median %.3f, max %.3f deg/s' % (
            joint, rate / DEG, np.median(deviation), deviation.max()))
        assert np.median(deviation) < 0.5
    got = figures(r)
    for joint in ('q2', 'q3'):
        error = got[joint + '_ramp']
        print('ramp %s max error %.3f deg' % (joint, error))
        assert error <= 2.0, '%s max error %.3f deg' % (joint, error)
