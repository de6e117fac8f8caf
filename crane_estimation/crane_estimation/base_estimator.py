"""Base (theta1) dead reckoning from the optional base gyro (thesis §5.1.3, §5.2).

The lab's base gyro was defective (§5.1.3), so it is optional.  With a base gyro,
:class:`BaseEstimator` integrates (rate - bias) from an initial angle; the bias comes from
a standstill calibration (sensors.StandstillCalibration) and is not observable
afterwards, so the base angle drifts without bound (bias error x time) and has no
absolute reference.  :class:`crane_estimation.joint_estimator.JointEstimator` runs it
beside the two arms.  Also the input checks and defaults both estimators share.

Units: s, rad, rad/s.
"""

import math

from crane_estimation.lowpass import LowPassFilter

KALMAN_GYRO_INPUTS = ('lowpass', 'raw')
"""Gyro signal the arm Kalman prediction and the base integration use."""

DEFAULT_SENSOR_TIMEOUT_S = 0.1
"""Default sensor_timeout [s]: 10 missed samples at the 100 Hz PLC cycle (thesis silent)."""


def check_positive(name, value):
    """Return ``float(value)`` if finite and > 0, else ValueError naming ``name``."""
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError('%s must be finite and > 0, got %r' % (name, value))
    return value


def check_optional_sample(name, value):
    """Return None or ``float(value)`` if finite (a sample; None = missing), else ValueError."""
    if value is None:
        return None
    value = float(value)
    if not math.isfinite(value):
        raise ValueError('%s must be finite or None (missing/saturated), got %r'
                         % (name, value))
    return value


class BaseEstimate:
    """Base (theta1) estimate: ``angle_rad``, ``rate_rad_s``, ``bias_rad_s``, ``valid``."""

    __slots__ = ('angle_rad', 'rate_rad_s', 'bias_rad_s', 'valid')

    def __init__(self, angle_rad, rate_rad_s, bias_rad_s, valid):
        self.angle_rad = angle_rad
        self.rate_rad_s = rate_rad_s
        self.bias_rad_s = bias_rad_s
        self.valid = valid

    def __repr__(self):
        return 'BaseEstimate(angle_rad=%r, rate_rad_s=%r, bias_rad_s=%r, valid=%r)' % (
            self.angle_rad, self.rate_rad_s, self.bias_rad_s, self.valid)


class BaseEstimator:
    """Dead-reckoning of theta1 from the (optional) base gyro.

    theta1 += (rate - bias) dt, with the bias from a standstill calibration; the
    integrated signal is the one chosen by ``gyro_input`` (as for the arms).  There is
    no absolute base sensor, so the angle error grows as (bias error) x time plus a
    random walk of the gyro noise; re-zero with :meth:`reset` at a known heading.

    :param bias_rad_s: gyro zero-rate bias [rad/s] (from calibration).
    :param tau_s: low-pass time constant [s].
    :param initial_angle_rad: theta1 at start [rad].
    :param gyro_input: 'lowpass' or 'raw'.
    :param sensor_timeout_s: validity timeout [s].
    """

    def __init__(self, bias_rad_s=0.0, tau_s=0.1, initial_angle_rad=0.0, gyro_input='lowpass',
                 sensor_timeout_s=DEFAULT_SENSOR_TIMEOUT_S):
        if gyro_input not in KALMAN_GYRO_INPUTS:
            raise ValueError('gyro_input must be one of %s, got %r'
                             % (KALMAN_GYRO_INPUTS, gyro_input))
        self.lowpass = LowPassFilter(tau_s)
        self.gyro_input = gyro_input
        self.bias_rad_s = bias_rad_s
        self.sensor_timeout_s = check_positive('sensor_timeout_s', sensor_timeout_s)
        self.reset(initial_angle_rad)

    @property
    def bias_rad_s(self):
        """Gyro bias [rad/s] subtracted before integration; settable."""
        return self._bias

    @bias_rad_s.setter
    def bias_rad_s(self, value):
        value = float(value)
        if not math.isfinite(value):
            raise ValueError('base gyro bias must be finite, got %r' % value)
        self._bias = value

    def reset(self, angle_rad=0.0):
        """Set theta1 [rad] and clear the gyro history."""
        angle_rad = float(angle_rad)
        if not math.isfinite(angle_rad):
            raise ValueError('base angle must be finite, got %r' % angle_rad)
        self.angle_rad = angle_rad
        self.lowpass.reset()
        self._last_t = None
        self._last_raw = None

    def update(self, t_s, dt_s, gyro_rate_rad_s):
        """Integrate one sample (None = missing/saturated) and return a BaseEstimate."""
        gyro = check_optional_sample('base gyro_rate_rad_s', gyro_rate_rad_s)
        if gyro is not None:
            self._last_t = t_s
            self._last_raw = gyro
            self.lowpass.step(gyro, dt_s)
        fresh = self._last_t is not None and t_s - self._last_t <= self.sensor_timeout_s
        if not fresh:
            return BaseEstimate(self.angle_rad, 0.0, self._bias, False)
        signal = self.lowpass.value if self.gyro_input == 'lowpass' else self._last_raw
        self.angle_rad += (signal - self._bias) * dt_s
        return BaseEstimate(self.angle_rad, self.lowpass.value - self._bias, self._bias, True)
