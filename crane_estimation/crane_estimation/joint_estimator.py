"""Joint estimator: gyro + accelerometer per arm -> theta, theta_dot (thesis §5.2, §6.1).

One :class:`ArmEstimator` per arm chains, per sample:

1. low-pass filter of the gyro rate (eq. 5.5, Table 6.1, ERRATA 47);
2. tilt of the accelerometer, theta_m = asin(clip(f / g, -1, 1)) (eq. 5.2, ERRATA 46);
3. angle/bias Kalman filter (eqs. 5.6-5.15, Table 6.2, ERRATA 48), predicted with the
   low-pass output (ERRATA 48: the reference feeds the low-pass output; the thesis is
   silent; ``kalman_gyro_input='raw'`` feeds the raw rate instead) and updated with
   theta_m when the accelerometer sample is valid (predict-only otherwise);
4. rate output = low-pass output - bias estimate (what Fig. 6.1 shows), or, with
   ``rate_output_tau_s``, a separate low-pass (eq. 5.5) of the raw gyro - bias.

Three options beyond the thesis (off by default here, so the class reproduces §5.2 /
Tables 6.1-6.2; the ``estimator`` node's lab defaults switch them on, see
``crane_estimation.estimator_parameters.ESTIMATOR_DEFAULTS`` and the README):

* ``tilt_gate_rate_rad_s``: eq. 5.2 holds only quasi-statically (ERRATA 46); while the
  raw gyro rate exceeds the gate (raw, not bias-corrected, so a wrong bias estimate
  cannot lock the tilt out for good; for the upper arm also the lower arm's gyro, since
  the upper accelerometer rides on the lower arm), or the gyro sample is
  missing/saturated (within ``sensor_timeout_s``), the tilt update is skipped and the
  filter only predicts with the gyro: the arm accelerations of a fast motion would put
  tens of degrees of tilt error into the slow Table 6.2 filter.
* ``missing_rate_std_rad_s``: while the gyro sample is missing or saturated the
  prediction holds the last rate (ZOH), wrong by an unknown amount (above the
  +-300 deg/s rail); the angle variance grows by (std * dt)^2 per sample, so the filter
  re-locks on the tilt within a few samples once the motion has ended.
* ``max_bias_rad_s``: the bias estimate is projected onto [-max, +max] after every step
  (a constrained Kalman filter; the gyro's bias is small, Fig. 6.1: 0.5 deg/s).  An
  unbounded estimate can take up the rate of a violent start-up; while the arm then
  moves at that rate the tilt gate keeps the tilt from correcting it, the
  bias-corrected rate reads 0 and the estimate of the moving arm freezes
  (``test_bias_bound_keeps_a_moving_arm_estimate_moving``).

The arm sensors read *absolute* inclination and rate (ERRATA 46): the upper-arm
estimator tracks theta_u = theta2 + theta3, and :class:`JointEstimator` returns the
relative joint angle theta3 = theta_u - theta2 and rate theta3_dot = w_u - w_2.

Base (theta1): :class:`~crane_estimation.base_estimator.BaseEstimator` integrates the
optional base gyro (the lab's was defective, §5.1.3); without a base gyro theta1 stays
at its initial value and is flagged invalid.

Validity: an arm is valid once it has been initialised by an accelerometer sample and
both of its sensors delivered a valid sample within ``sensor_timeout_s``.  A missing
gyro sample holds the last low-pass output (zero-order hold) until the timeout, then
the filter predicts with zero rate (input = bias estimate), so a dead gyro does not
integrate a stale rate forever.

Units: s, rad, rad/s, m/s^2.  Scalar Python except the filterpy Kalman steps.
"""

import math

from crane_estimation.base_estimator import (BaseEstimator, check_optional_sample,
                                             check_positive, DEFAULT_SENSOR_TIMEOUT_S,
                                             KALMAN_GYRO_INPUTS)
from crane_estimation.kalman import DEFAULT_Q_RAD2, DEFAULT_R_RAD2, GyroBiasKalman
from crane_estimation.lowpass import LowPassFilter
from crane_estimation.sensors import tilt_angle_rad

JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
DEFAULT_NOMINAL_DT_S = 0.01
"""Step assumed for the very first sample [s] (PLC cycle ~10 ms, §6.1)."""


def _positive_or_inf(name, value, inf_means):
    """Return ``float(value)`` if > 0 (inf allowed: ``inf_means``), else ValueError."""
    value = float(value)
    if not value > 0.0:
        raise ValueError('%s must be > 0 (inf = %s), got %r' % (name, inf_means, value))
    return value


class ArmEstimate:
    """Estimate of one arm after a sample (absolute angle and rate of the arm).

    Fields: ``angle_rad``, ``rate_rad_s``, ``bias_rad_s``, ``angle_variance_rad2``,
    ``bias_variance_rad2_s2``, ``innovation_rad`` (None when predict-only),
    ``accel_angle_rad`` (None when no valid accelerometer sample), ``valid``.
    """

    __slots__ = ('angle_rad', 'rate_rad_s', 'bias_rad_s', 'angle_variance_rad2',
                 'bias_variance_rad2_s2', 'innovation_rad', 'accel_angle_rad', 'valid')

    def __init__(self, angle_rad, rate_rad_s, bias_rad_s, angle_variance_rad2,
                 bias_variance_rad2_s2, innovation_rad, accel_angle_rad, valid):
        self.angle_rad = angle_rad
        self.rate_rad_s = rate_rad_s
        self.bias_rad_s = bias_rad_s
        self.angle_variance_rad2 = angle_variance_rad2
        self.bias_variance_rad2_s2 = bias_variance_rad2_s2
        self.innovation_rad = innovation_rad
        self.accel_angle_rad = accel_angle_rad
        self.valid = valid

    def __repr__(self):
        return 'ArmEstimate(%s)' % ', '.join(
            '%s=%r' % (name, getattr(self, name)) for name in self.__slots__)


class ArmEstimator:
    """Low-pass + tilt + Kalman for one arm.

    :param tau_s: low-pass time constant [s] (Table 6.1: 0.1).
    :param lowpass_gain: low-pass K [-] (Table 6.1: 1).
    :param measurement_variance_rad2: Kalman R [rad^2] (Table 6.2: 5 deg^2).
    :param process_noise_rad2: Kalman Q [rad^2/s, (rad/s)^2/s] (Table 6.2).
    :param initial_covariance: P0 (default identity).
    :param initial_bias_rad_s: initial bias estimate [rad/s] (e.g. from calibration).
    :param kalman_gyro_input: 'lowpass' (default, ERRATA 48 reference) or 'raw'.
    :param gravity_m_s2: g used by the tilt (eq. 5.2) [m/s^2].
    :param sensor_timeout_s: validity timeout [s].
    :param rate_output_tau_s: time constant [s] of a separate low-pass (eq. 5.5, gain
        ``lowpass_gain``) of the raw gyro for the rate output; None (default) = the rate
        output is the Kalman-input low-pass (``tau_s``) minus the bias, as Fig. 6.1.
    :param tilt_gate_rate_rad_s: skip the tilt update while |raw gyro| exceeds this
        [rad/s] or the gyro sample is missing (module docstring); inf (default) = never.
    :param missing_rate_std_rad_s: angle process noise std [rad/s] added while the gyro
        sample is missing: P00 += (std dt)^2 per sample; 0 (default) = none.
    :param max_bias_rad_s: the bias estimate is clipped to +-this after every step
        [rad/s] (> 0; inf, the default, = no bound; module docstring).
    """

    def __init__(self, tau_s=0.1, lowpass_gain=1.0, measurement_variance_rad2=DEFAULT_R_RAD2,
                 process_noise_rad2=DEFAULT_Q_RAD2, initial_covariance=None,
                 initial_bias_rad_s=0.0, kalman_gyro_input='lowpass', gravity_m_s2=9.81,
                 sensor_timeout_s=DEFAULT_SENSOR_TIMEOUT_S, rate_output_tau_s=None,
                 tilt_gate_rate_rad_s=math.inf, missing_rate_std_rad_s=0.0,
                 max_bias_rad_s=math.inf):
        self.max_bias_rad_s = max_bias_rad_s
        self.lowpass = LowPassFilter(tau_s, lowpass_gain)
        self.rate_lowpass = None
        self.rate_output_tau_s = rate_output_tau_s
        self.tilt_gate_rate_rad_s = tilt_gate_rate_rad_s
        self.missing_rate_std_rad_s = missing_rate_std_rad_s
        self.kalman = GyroBiasKalman(measurement_variance_rad2, process_noise_rad2,
                                     initial_covariance, 0.0, initial_bias_rad_s)
        self.kalman_gyro_input = kalman_gyro_input
        self.gravity_m_s2 = check_positive('gravity_m_s2', gravity_m_s2)
        self.sensor_timeout_s = sensor_timeout_s
        self._initial_bias_rad_s = float(initial_bias_rad_s)
        self.reset()

    # ---- runtime parameters ----
    @property
    def kalman_gyro_input(self):
        """'lowpass' or 'raw': which gyro signal drives the Kalman prediction."""
        return self._kalman_gyro_input

    @kalman_gyro_input.setter
    def kalman_gyro_input(self, value):
        if value not in KALMAN_GYRO_INPUTS:
            raise ValueError('kalman_gyro_input must be one of %s, got %r'
                             % (KALMAN_GYRO_INPUTS, value))
        self._kalman_gyro_input = value

    @property
    def sensor_timeout_s(self):
        """Return the validity timeout [s] (> 0; settable)."""
        return self._sensor_timeout_s

    @sensor_timeout_s.setter
    def sensor_timeout_s(self, value):
        self._sensor_timeout_s = check_positive('sensor_timeout_s', value)

    @property
    def rate_output_tau_s(self):
        """Rate-output low-pass time constant [s], or None (= the Kalman-input low-pass).

        Runtime-changeable; switching from None starts the new filter at the present
        rate-output low-pass value.
        """
        return None if self.rate_lowpass is None else self.rate_lowpass.tau_s

    @rate_output_tau_s.setter
    def rate_output_tau_s(self, value):
        if value is None:
            self.rate_lowpass = None
        elif self.rate_lowpass is None:
            self.rate_lowpass = LowPassFilter(value, self.lowpass.gain,
                                              initial_value=self.lowpass.value)
        else:
            self.rate_lowpass.tau_s = value

    @property
    def tilt_gate_rate_rad_s(self):
        """Return the tilt-update gate [rad/s] (> 0, inf = off; settable)."""
        return self._tilt_gate

    @tilt_gate_rate_rad_s.setter
    def tilt_gate_rate_rad_s(self, value):
        self._tilt_gate = _positive_or_inf('tilt_gate_rate_rad_s', value, 'off')

    @property
    def max_bias_rad_s(self):
        """Return the bound of the bias estimate [rad/s] (> 0, inf = none; settable)."""
        return self._max_bias

    @max_bias_rad_s.setter
    def max_bias_rad_s(self, value):
        self._max_bias = _positive_or_inf('max_bias_rad_s', value, 'no bound')

    @property
    def missing_rate_std_rad_s(self):
        """Return the angle process noise std while the gyro is missing [rad/s] (>= 0)."""
        return self._missing_rate_std

    @missing_rate_std_rad_s.setter
    def missing_rate_std_rad_s(self, value):
        value = float(value)
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError('missing_rate_std_rad_s must be finite and >= 0, got %r' % value)
        self._missing_rate_std = value

    @property
    def tau_s(self):
        """Low-pass time constant [s]; runtime-changeable, state kept."""
        return self.lowpass.tau_s

    @tau_s.setter
    def tau_s(self, value):
        self.lowpass.tau_s = value

    @property
    def measurement_variance_rad2(self):
        """Kalman R [rad^2]; runtime-changeable, state kept."""
        return self.kalman.measurement_variance_rad2

    @measurement_variance_rad2.setter
    def measurement_variance_rad2(self, value):
        self.kalman.measurement_variance_rad2 = value

    @property
    def process_noise_rad2(self):
        """Kalman Q; runtime-changeable, state kept."""
        return self.kalman.process_noise_rad2

    @process_noise_rad2.setter
    def process_noise_rad2(self, value):
        self.kalman.process_noise_rad2 = value

    # ---- state ----
    def reset(self, initial_bias_rad_s=None):
        """Forget everything; the next valid accelerometer sample re-initialises the angle."""
        if initial_bias_rad_s is not None:
            self._initial_bias_rad_s = float(initial_bias_rad_s)
        self.lowpass.reset()
        if self.rate_lowpass is not None:
            self.rate_lowpass.reset()
        self.kalman.reset(0.0, self._initial_bias_rad_s)
        self.initialized = False
        self._last_gyro_t = None
        self._last_accel_t = None
        self._last_raw_rate = None

    def update(self, t_s, dt_s, gyro_rate_rad_s, specific_force_m_s2, carrier_gyro_rad_s=None):
        """Process one sample.

        :param t_s: sample time [s].
        :param dt_s: time since the previous sample [s], > 0.
        :param gyro_rate_rad_s: gyro reading [rad/s] (rate + bias), or None if missing
            or saturated.
        :param specific_force_m_s2: accelerometer reading along the arm [m/s^2], or
            None if missing or saturated.
        :param carrier_gyro_rad_s: gyro reading of the arm this one is mounted on (the
            upper arm rides on the lower one, whose motion also accelerates the upper
            accelerometer) or None; only the tilt gate uses it.
        :returns: ArmEstimate.
        """
        gyro = check_optional_sample('gyro_rate_rad_s', gyro_rate_rad_s)
        accel = check_optional_sample('specific_force_m_s2', specific_force_m_s2)
        timeout = self._sensor_timeout_s
        if gyro is not None:
            self._last_gyro_t = t_s
            self._last_raw_rate = gyro
            self.lowpass.step(gyro, dt_s)
            if self.rate_lowpass is not None:
                self.rate_lowpass.step(gyro, dt_s)
        gyro_fresh = self._last_gyro_t is not None and t_s - self._last_gyro_t <= timeout
        accel_angle = None
        if accel is not None:
            self._last_accel_t = t_s
            accel_angle = tilt_angle_rad(accel, self.gravity_m_s2)
        accel_fresh = self._last_accel_t is not None and t_s - self._last_accel_t <= timeout

        kalman = self.kalman
        innovation = None
        if not self.initialized:
            if accel_angle is not None:
                kalman.set_angle(accel_angle)
                self.initialized = True
        else:
            if gyro_fresh:
                if self._kalman_gyro_input == 'lowpass':
                    u = self.lowpass.value
                else:
                    u = self._last_raw_rate
            else:
                u = kalman.bias_rad_s          # no (fresh) gyro: assume zero rate
            measurement = accel_angle
            if measurement is not None and self._tilt_gate < math.inf and gyro_fresh and (
                    gyro is None or abs(gyro) > self._tilt_gate or (
                        carrier_gyro_rad_s is not None
                        and abs(carrier_gyro_rad_s) > self._tilt_gate)):
                measurement = None             # not quasi-static: eq. 5.2 invalid
            if gyro is None and self._missing_rate_std > 0.0:
                # the held rate is wrong by an unknown amount: inflate the angle variance
                # of this step (Q[0, 0] + std^2 dt, then scaled by dt as Q is)
                innovation = kalman.step(u, measurement, dt_s,
                                         self._missing_rate_std ** 2 * dt_s)
            else:
                innovation = kalman.step(u, measurement, dt_s)
            if abs(kalman.bias_rad_s) > self._max_bias:
                kalman.set_bias(math.copysign(self._max_bias, kalman.bias_rad_s))

        bias = kalman.bias_rad_s
        filtered = self.lowpass.value if self.rate_lowpass is None else self.rate_lowpass.value
        rate = filtered - bias if (filtered is not None and gyro_fresh) else 0.0
        angle_var, bias_var = kalman.variances
        return ArmEstimate(kalman.angle_rad, rate, bias, angle_var, bias_var, innovation,
                           accel_angle, self.initialized and gyro_fresh and accel_fresh)


class JointEstimate:
    """Result of :meth:`JointEstimator.update`.

    ``positions_rad`` = (theta1, theta2, theta3 relative), ``velocities_rad_s`` likewise,
    ``valid`` per joint (theta3 needs both arms), ``lower`` / ``upper`` ArmEstimate
    (absolute arm angles), ``base`` BaseEstimate, ``t_s``.
    """

    __slots__ = ('t_s', 'positions_rad', 'velocities_rad_s', 'valid', 'base', 'lower',
                 'upper')
    joint_names = JOINT_NAMES

    def __init__(self, t_s, positions_rad, velocities_rad_s, valid, base, lower, upper):
        self.t_s = t_s
        self.positions_rad = positions_rad
        self.velocities_rad_s = velocities_rad_s
        self.valid = valid
        self.base = base
        self.lower = lower
        self.upper = upper

    @property
    def arms_valid(self):
        """Return True if both arm joints (theta2, theta3) are valid."""
        return self.valid[1] and self.valid[2]


class JointEstimator:
    """Both arms plus the optional base: sensor SI values -> joint states.

    The ``estimator`` node is a thin wrapper: per pair of Imu messages call
    :meth:`update` and publish ``positions_rad`` / ``velocities_rad_s`` as JointState.

    :param arm_kwargs: keyword arguments for both ArmEstimators (see ArmEstimator).
    :param lower_kwargs, upper_kwargs: per-arm overrides (Tables 6.1/6.2 list
        "Gyro 1" and "Gyro 2" separately).
    :param base_kwargs: keyword arguments for the BaseEstimator.
    :param nominal_dt_s: step used for the very first sample [s].
    """

    def __init__(self, arm_kwargs=None, lower_kwargs=None, upper_kwargs=None,
                 base_kwargs=None, nominal_dt_s=DEFAULT_NOMINAL_DT_S):
        common = dict(arm_kwargs or {})
        self.lower = ArmEstimator(**dict(common, **(lower_kwargs or {})))
        self.upper = ArmEstimator(**dict(common, **(upper_kwargs or {})))
        base_kwargs = dict(base_kwargs or {})
        if 'sensor_timeout_s' in common:
            base_kwargs.setdefault('sensor_timeout_s', common['sensor_timeout_s'])
        if 'tau_s' in common:
            base_kwargs.setdefault('tau_s', common['tau_s'])
        self.base = BaseEstimator(**base_kwargs)
        self.nominal_dt_s = check_positive('nominal_dt_s', nominal_dt_s)
        self._last_t = None

    @property
    def sensor_timeout_s(self):
        """Return the validity timeout [s] of all sensors; setting it applies to all."""
        return self.lower.sensor_timeout_s

    @sensor_timeout_s.setter
    def sensor_timeout_s(self, value):
        value = check_positive('sensor_timeout_s', value)
        self.lower.sensor_timeout_s = value
        self.upper.sensor_timeout_s = value
        self.base.sensor_timeout_s = value

    def reset(self, base_angle_rad=0.0):
        """Reset both arms and the base (base angle to ``base_angle_rad``)."""
        self.lower.reset()
        self.upper.reset()
        self.base.reset(base_angle_rad)
        self._last_t = None

    def update(self, t_s, lower_gyro_rad_s, lower_accel_m_s2, upper_gyro_rad_s,
               upper_accel_m_s2, base_gyro_rad_s=None):
        """Process one sample of all sensors.

        Every reading may be None (missing or saturated).  Upper-arm readings are
        absolute (ERRATA 46).

        :param t_s: sample time [s], strictly increasing.
        :param lower_gyro_rad_s: lower-arm gyro [rad/s].
        :param lower_accel_m_s2: lower-arm specific force along the arm [m/s^2].
        :param upper_gyro_rad_s: upper-arm gyro (theta2_dot + theta3_dot + bias) [rad/s].
        :param upper_accel_m_s2: upper-arm specific force along the arm [m/s^2].
        :param base_gyro_rad_s: base gyro [rad/s] or None (no base sensor).
        :returns: JointEstimate.
        :raises ValueError: non-finite readings or non-increasing time.
        """
        t_s = float(t_s)
        if not math.isfinite(t_s):
            raise ValueError('t_s must be finite, got %r' % t_s)
        if self._last_t is None:
            dt = self.nominal_dt_s
        else:
            dt = t_s - self._last_t
            if dt <= 0.0:
                raise ValueError('sample time must increase: t_s = %r after %r'
                                 % (t_s, self._last_t))
        self._last_t = t_s
        lower = self.lower.update(t_s, dt, lower_gyro_rad_s, lower_accel_m_s2)
        upper = self.upper.update(t_s, dt, upper_gyro_rad_s, upper_accel_m_s2,
                                  carrier_gyro_rad_s=lower_gyro_rad_s)
        base = self.base.update(t_s, dt, base_gyro_rad_s)
        positions = (base.angle_rad, lower.angle_rad, upper.angle_rad - lower.angle_rad)
        velocities = (base.rate_rad_s, lower.rate_rad_s, upper.rate_rad_s - lower.rate_rad_s)
        valid = (base.valid, lower.valid, lower.valid and upper.valid)
        return JointEstimate(t_s, positions, velocities, valid, base, lower, upper)
