"""Parameters of the ``estimator`` node: defaults and ParameterSpec list (thesis §5.2, §6.1).

:data:`ESTIMATOR_DEFAULTS` are the lab's closed-loop settings (Tables 6.1/6.2 with the
departures listed there); :func:`estimator_parameter_specs` declares them with meaning,
unit and range.  :class:`crane_estimation.estimator.EstimatorCore` maps them onto
:class:`~crane_estimation.joint_estimator.JointEstimator`.

Units: SI, radians.
"""

import math

from crane_common.ros_params import ParameterSpec
from crane_common.stamps import DEFAULT_RESTART_TOLERANCE_S, restart_tolerance_spec
from crane_estimation.joint_estimator import DEFAULT_SENSOR_TIMEOUT_S, KALMAN_GYRO_INPUTS
from crane_estimation.kalman import DEFAULT_Q_RAD2, DEFAULT_R_RAD2
from crane_estimation.sensors import DEG_TO_RAD

ARMS = ('lower_arm', 'upper_arm')
"""The two arms, in the order of every per-arm list (estimator/state, parameters)."""

LAB_RATE_TAU_S = 0.02
"""Default rate-output low-pass tau [s] (departure from Table 6.1, see ESTIMATOR_DEFAULTS)."""

LAB_INITIAL_COVARIANCE = [DEFAULT_R_RAD2, (2.0 * DEG_TO_RAD) ** 2]
"""Default P0 diagonal [rad^2, (rad/s)^2]: the angle is set from one tilt sample (variance R,
Table 6.2), the bias is within about 2 deg/s (Fig. 6.1: 0.5 deg/s)."""

ESTIMATOR_DEFAULTS = {
    'lowpass_gain': 1.0,
    'lower_arm.tau': 0.1,
    'upper_arm.tau': 0.1,
    'base.tau': 0.1,
    'lower_arm.rate_tau': LAB_RATE_TAU_S,
    'upper_arm.rate_tau': LAB_RATE_TAU_S,
    'tilt_gate_rate': 0.5,
    'missing_gyro_rate_std': 5.0,
    'max_gyro_bias': 5.0 * DEG_TO_RAD,
    'max_angular_rate': 10.0,
    'max_specific_force': 250.0,
    'lower_arm.measurement_variance': DEFAULT_R_RAD2,
    'upper_arm.measurement_variance': DEFAULT_R_RAD2,
    'lower_arm.process_noise': list(DEFAULT_Q_RAD2),
    'upper_arm.process_noise': list(DEFAULT_Q_RAD2),
    'initial_covariance': list(LAB_INITIAL_COVARIANCE),
    'kalman_gyro_input': 'raw',
    'sensor_timeout': DEFAULT_SENSOR_TIMEOUT_S,
    'sync_tolerance': 0.05,
    'min_sample_interval': 0.005,
    'future_stamp_tolerance': 0.1,
    'warmup': 0.5,
    'restart_tolerance': DEFAULT_RESTART_TOLERANCE_S,
    'base.gyro_bias': 0.0,
    'base.initial_angle': 0.0,
}
"""Estimator parameter defaults: Table 6.1 (tau, K) and 6.2 (R, Q in rad^2, ERRATA 48), with
four departures for closed-loop use (the controller feeds back theta and theta_dot):

* ``kalman_gyro_input: raw`` and ``<arm>.rate_tau: 0.02`` s (Table 6.1 / the reference:
  the low-pass output feeds the Kalman filter and is the published rate, tau = 0.1 s).
  tau = 0.1 s puts a 10 rad/s lag into *both* fed-back signals (the Kalman angle
  integrates the low-pass output): per joint the loop becomes tau s^3 + s^2 + kd s + kp,
  unstable for kd < tau kp, which the lab's upper arm (kd 125, kp 2500 1/s^2) was
  (measured in-process: sine RMS 16.7 deg, currents at 7 A); even the lower arm rings
  (damping 0.12).  The raw rate drives the prediction (no angle lag) and the rate is a
  short low-pass (8 Hz) of the raw gyro minus the bias; the Table 6.1 low-pass (tau) is
  still computed (estimator/state, Fig. 6.1 comparison) but feeds nothing by default.
* ``initial_covariance: [R, (2 deg/s)^2]`` (reference: I): the angle is initialised from
  one tilt sample, so its variance is R, not 1 rad^2; with P0 = I the next noisy tilts
  move the angle by degrees per sample and the bias estimate swings by tens of deg/s in
  the first 0.5 s, which a closed loop turns into 7 A kicks (the upper arm then bangs
  between its end stops).
* ``tilt_gate_rate: 0.5`` rad/s (29 deg/s, above every scenario's reference rate) and
  ``missing_gyro_rate_std: 5`` rad/s (the +-300 deg/s rail): eq. 5.2 is quasi-static
  (ERRATA 46); see crane_estimation.joint_estimator.
* ``max_gyro_bias: 5 deg/s`` (thesis: unbounded): the bias estimate is projected onto
  +-5 deg/s, ten times the bias of Fig. 6.1; a violent start-up otherwise put 45 deg/s
  into it and froze the estimate of a moving arm (crane_estimation.joint_estimator).

Thesis filter (Tables 6.1/6.2 as the reference reads them): ``kalman_gyro_input: lowpass``,
``<arm>.rate_tau: 0``, ``initial_covariance: [1, 1]``, ``tilt_gate_rate: 0``,
``missing_gyro_rate_std: 0``, ``max_gyro_bias: 0``.
"""


def _check_choice(name, choices):
    def check(value):
        if value not in choices:
            return '%s must be one of %s, got %r' % (name, '|'.join(choices), value)
        return None
    return check


def _check_positive(name):
    def check(value):
        if not value > 0.0:
            return '%s must be > 0, got %r' % (name, value)
        return None
    return check


def _check_vector(name, length, low, strictly=False):
    """Return a check of a float array, element-wise.

    rclpy hands double arrays over as array.array, which ParameterSpec's own
    range/length checks do not see.
    """
    def check(value):
        values = list(value)
        if len(values) != length:
            return '%s needs %d elements, got %d' % (name, length, len(values))
        for element in values:
            if not math.isfinite(element):
                return '%s elements must be finite, got %r' % (name, values)
            if element < low or (strictly and element == low):
                return '%s elements must be %s %g, got %r' % (
                    name, '>' if strictly else '>=', low, values)
        return None
    return check


def estimator_parameter_specs():
    """Return the ParameterSpec list of the estimator (without preset/crane_parameters)."""
    d = ESTIMATOR_DEFAULTS
    return _gyro_specs(d) + _kalman_specs(d) + _stream_specs(d)


def _gyro_specs(d):
    """Low-pass, tilt gate, bias bound and input ranges (eqs. 5.2, 5.5, Table 6.1)."""
    specs = [ParameterSpec('lowpass_gain', d['lowpass_gain'],
                           'low-pass passband gain K of every gyro (eq. 5.5, Table 6.1) [-]',
                           0.0, 100.0)]
    for arm, label in (('lower_arm', 'lower-arm gyro (Gyro 1)'),
                       ('upper_arm', 'upper-arm gyro (Gyro 2)'), ('base', 'base gyro')):
        specs.append(ParameterSpec(arm + '.tau', d[arm + '.tau'],
                                   'low-pass time constant of the %s (eq. 5.5, Table 6.1, '
                                   'ERRATA 47: 0.1 s = 1.59 Hz) [s]' % label, 0.0, 100.0,
                                   check=_check_positive(arm + '.tau')))
    for arm in ARMS:
        specs.append(ParameterSpec(
            arm + '.rate_tau', d[arm + '.rate_tau'],
            'time constant of a separate low-pass (eq. 5.5) of the raw %s gyro for the '
            'published rate (rate = that - bias); 0 = the rate is the Kalman-input low-pass '
            '(tau) - bias, as Fig. 6.1 [s]' % arm.replace('_', ' '), 0.0, 100.0))
    specs += [
        ParameterSpec('tilt_gate_rate', d['tilt_gate_rate'],
                      'skip the accelerometer-tilt update while |raw gyro rate| exceeds this or '
                      'the gyro sample is saturated (eq. 5.2 is quasi-static, ERRATA 46); '
                      '0 = never skip [rad/s]', 0.0, 100.0),
        ParameterSpec('missing_gyro_rate_std', d['missing_gyro_rate_std'],
                      'angle process noise std while a gyro sample is missing or saturated: '
                      'P00 += (std dt)^2 per sample; 0 = none [rad/s]', 0.0, 1000.0),
        ParameterSpec('max_gyro_bias', d['max_gyro_bias'],
                      'the gyro-bias estimate of each arm is clipped to +-this after every '
                      'step (Fig. 6.1 bias: 0.5 deg/s); 0 = unbounded [rad/s]', 0.0, 10.0),
        ParameterSpec('max_angular_rate', d['max_angular_rate'],
                      'an imu angular rate beyond +-this is no reading of the gyros and the '
                      'sample is rejected (ADXRS624 at 25 mV/(deg/s) on the +-10 V ADC: '
                      '-500..+300 deg/s, Table 5.1) [rad/s]', 0.0, 1000.0,
                      check=_check_positive('max_angular_rate')),
        ParameterSpec('max_specific_force', d['max_specific_force'],
                      'an imu specific force beyond +-this is no reading of the '
                      'accelerometers and the sample is rejected (MXR9500G/M at 500 mV/g '
                      'on the +-10 V ADC: -23..+17 g, Table 5.2) [m/s^2]', 0.0, 1.0e4,
                      check=_check_positive('max_specific_force')),
    ]
    return specs


def _kalman_specs(d):
    """R, Q per arm, P0 and the prediction input (eqs. 5.6-5.15, Table 6.2, ERRATA 48)."""
    specs = []
    for arm in ARMS:
        specs += [
            ParameterSpec(arm + '.measurement_variance', d[arm + '.measurement_variance'],
                          'Kalman R of the %s accelerometer tilt (Table 6.2: 5 deg^2) [rad^2]'
                          % arm.replace('_', ' '), 0.0, 100.0,
                          check=_check_positive(arm + '.measurement_variance')),
            ParameterSpec(arm + '.process_noise', list(d[arm + '.process_noise']),
                          'Kalman Q diagonal [angle, bias] of the %s, times dt (eq. 5.10, '
                          'Table 6.2) [rad^2/s, (rad/s)^2/s]' % arm.replace('_', ' '),
                          0.0, 100.0, length=2,
                          check=_check_vector(arm + '.process_noise', 2, 0.0)),
        ]
    specs += [
        ParameterSpec('initial_covariance', list(d['initial_covariance']),
                      'Kalman P0 diagonal [angle, bias], applied at (re)initialisation '
                      '[rad^2, (rad/s)^2]', 0.0, 1.0e6, length=2,
                      check=_check_vector('initial_covariance', 2, 0.0)),
        ParameterSpec('kalman_gyro_input', d['kalman_gyro_input'],
                      "gyro signal driving the Kalman prediction: 'lowpass' | 'raw' [-]",
                      check=_check_choice('kalman_gyro_input', KALMAN_GYRO_INPUTS)),
    ]
    return specs


def _stream_specs(d):
    """Timeouts, Imu pairing and stamp checks, warm-up and the base integration."""
    return [
        ParameterSpec('sensor_timeout', d['sensor_timeout'],
                      'a sensor without a valid sample for longer than this makes its joint '
                      'invalid (joint_states then omit it) [s]', 0.0, 3600.0,
                      check=_check_positive('sensor_timeout')),
        ParameterSpec('warmup', d['warmup'],
                      'after start and estimator/reset the arm joints are withheld from '
                      'joint_states for this long while the filters converge [s]', 0.0, 60.0),
        restart_tolerance_spec(d['restart_tolerance'], 'imu/*'),
        ParameterSpec('sync_tolerance', d['sync_tolerance'],
                      'wait this long (node clock) for the other arm sample of a stamp '
                      'before treating it as missing [s]', 0.0, 10.0,
                      check=_check_positive('sync_tolerance')),
        ParameterSpec('min_sample_interval', d['min_sample_interval'],
                      'a sample stamped closer than this to the last accepted sample of '
                      'its stream, or with a new stamp this close to the newest of another '
                      'stream (the streams of one ADC frame share its stamp), is rejected '
                      '(counted as too_frequent): a 100 Hz stream never has two samples 2 ms '
                      'apart, a flood of forged ones has; 0 = off [s]', 0.0, 1.0),
        ParameterSpec('future_stamp_tolerance', d['future_stamp_tolerance'],
                      'an imu sample stamped further ahead of the node clock is rejected: '
                      'one accepted sample from the future makes every real (older) sample '
                      'late, and joint_states stop, until time passes it; at most the '
                      "controller's state_timeout, so such a sample cannot blind the loop "
                      'for longer [s]', 0.0, 3600.0,
                      check=_check_positive('future_stamp_tolerance')),
        ParameterSpec('base.gyro_bias', d['base.gyro_bias'],
                      'base gyro bias subtracted before integration (standstill '
                      'calibration) [rad/s]', -10.0, 10.0),
        ParameterSpec('base.initial_angle', d['base.initial_angle'],
                      'theta1 at start and after estimator/reset [rad]', -math.pi, math.pi),
    ]


_SPECS_BY_NAME = {}


def estimator_specs_by_name():
    """Return {name: ParameterSpec} of :func:`estimator_parameter_specs` (built once)."""
    if not _SPECS_BY_NAME:
        _SPECS_BY_NAME.update({spec.name: spec for spec in estimator_parameter_specs()})
    return _SPECS_BY_NAME
