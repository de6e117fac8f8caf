"""Two-state Kalman filter per arm: angle and gyro bias (thesis §5.2.4, eqs. 5.6-5.15).

Model (5.6/5.7, ERRATA 48: gyro = theta_dot + b, so the bias is subtracted)::

    [theta_k]   [1  -dt] [theta_{k-1}]   [dt]
    [b_k    ] = [0    1] [b_{k-1}    ] + [ 0] * gyro_k          (F12 = -dt)

    y_k = H x_k + v_k,   H = [1 0]      (5.8a as corrected in ERRATA 48)

with the accelerometer tilt (eq. 5.2) as measurement y_k.  Prediction
P = F P F^T + Q dt (5.10, Q scaled by dt as printed), scalar innovation covariance
S = H P H^T + R (5.12), gain, update (5.13-5.15).  The equations run in
``filterpy.kalman.KalmanFilter`` (DESIGN.md); its update uses the Joseph form of 5.15,
which is algebraically equal and stays symmetric.  filterpy shapes: x is (2, 1); the
input and the measurement are (1, 1) columns.

Per-step cost: F, B and Q dt are rewritten in place only when dt changes, the input and
measurement columns are preallocated, the measurement matrix is handed to
``update`` (so filterpy does not reshape z), and S is 1 x 1, so the filter's documented
``inv`` hook is the reciprocal instead of ``numpy.linalg.inv``.  The tests compare the
filter with a scalar transcription of 5.6-5.15 to rounding.

Tuning (Table 6.2) is given in degrees (ERRATA 48): R = 5 deg^2,
Q = diag(1e-4, 3e-4) deg^2 (per second, since it is multiplied by dt).  The defaults
below are those values converted to rad^2.  P0 = I (the reference implementation's
choice; the thesis is silent): 1 rad^2 and 1 (rad/s)^2, i.e. "unknown".

Units: rad, rad/s, s; R in rad^2; Q in rad^2/s (angle) and (rad/s)^2/s (bias).
"""

import math

import numpy as np

DEG2_TO_RAD2 = (math.pi / 180.0) ** 2

THESIS_R_DEG2 = 5.0
"""Table 6.2 measurement variance [deg^2]."""

THESIS_Q_DEG2 = (1.0e-4, 3.0e-4)
"""Table 6.2 process noise diagonal [deg^2/s, (deg/s)^2/s], scaled by dt (5.10)."""

DEFAULT_R_RAD2 = THESIS_R_DEG2 * DEG2_TO_RAD2
DEFAULT_Q_RAD2 = (THESIS_Q_DEG2[0] * DEG2_TO_RAD2, THESIS_Q_DEG2[1] * DEG2_TO_RAD2)


def _as_process_noise(q):
    """Return Q as a validated symmetric PSD (2, 2) array; accepts a diagonal (2,)."""
    q = np.array(q, dtype=float)
    if q.shape == (2,):
        q = np.diag(q)
    if q.shape != (2, 2):
        raise ValueError('Q must be a 2-vector (diagonal) or a 2x2 matrix, got shape %s'
                         % (q.shape,))
    if not np.all(np.isfinite(q)):
        raise ValueError('Q must be finite, got %s' % (q.tolist(),))
    if not np.allclose(q, q.T, rtol=0.0, atol=1e-15 + 1e-12 * np.abs(q).max()):
        raise ValueError('Q must be symmetric, got %s' % (q.tolist(),))
    if np.any(np.diag(q) < 0.0) or np.linalg.eigvalsh(q).min() < -1e-15:
        raise ValueError('Q must be positive semi-definite (no negative variances), got %s'
                         % (q.tolist(),))
    return q


def _as_measurement_variance(r):
    r = float(r)
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError('R must be a finite variance > 0 [rad^2], got %r' % r)
    return r


def _as_covariance(p):
    p = np.array(p, dtype=float)
    if p.shape != (2, 2):
        raise ValueError('P0 must be a 2x2 matrix, got shape %s' % (p.shape,))
    if not np.all(np.isfinite(p)) or not np.allclose(p, p.T):
        raise ValueError('P0 must be finite and symmetric, got %s' % (p.tolist(),))
    if np.linalg.eigvalsh(p).min() < 0.0:
        raise ValueError('P0 must be positive semi-definite, got %s' % (p.tolist(),))
    return p


def _reciprocal(s):
    """Inverse of the 1 x 1 innovation covariance S (5.13): 1 / S."""
    return 1.0 / s


class GyroBiasKalman:
    """Angle + gyro-bias Kalman filter of one arm, eqs. 5.6-5.15 (ERRATA 48).

    :param measurement_variance_rad2: R [rad^2], > 0 (default Table 6.2, 5 deg^2).
    :param process_noise_rad2: Q, diagonal (2,) or (2, 2) PSD [rad^2/s, (rad/s)^2/s]
        (default Table 6.2); multiplied by dt in every prediction (5.10).
    :param initial_covariance: P0, (2, 2) PSD (default identity).
    :param initial_angle_rad: theta_0 [rad].
    :param initial_bias_rad_s: b_0 [rad/s].

    ``filter`` is the ``filterpy.kalman.KalmanFilter`` that holds x, P and runs the steps.
    """

    def __init__(self, measurement_variance_rad2=DEFAULT_R_RAD2,
                 process_noise_rad2=DEFAULT_Q_RAD2, initial_covariance=None,
                 initial_angle_rad=0.0, initial_bias_rad_s=0.0):
        # Imported here: filterpy.kalman pulls in scipy.stats (about 1 s of CPU), which a
        # module that only needs the defaults or the parameter specs does not pay.
        from filterpy.kalman import KalmanFilter
        self._r = _as_measurement_variance(measurement_variance_rad2)
        self._q = _as_process_noise(process_noise_rad2)
        self._q_scalars = (float(self._q[0, 0]), float(self._q[0, 1]), float(self._q[1, 1]))
        self._p0 = np.eye(2) if initial_covariance is None else _as_covariance(
            initial_covariance)
        kf = self.filter = KalmanFilter(dim_x=2, dim_z=1, dim_u=1)
        kf.H = np.array([[1.0, 0.0]])
        kf.R = np.array([[self._r]])
        kf.F = np.eye(2)
        kf.B = np.zeros((2, 1))
        kf.Q = np.zeros((2, 2))
        kf.inv = _reciprocal
        self._u = np.zeros((1, 1))
        self._z = np.zeros((1, 1))
        self._dt = None
        self.reset(initial_angle_rad, initial_bias_rad_s)

    # ---- parameters (runtime-changeable, no reset) ----
    @property
    def measurement_variance_rad2(self):
        """R [rad^2]; setting it keeps the state and covariance."""
        return self._r

    @measurement_variance_rad2.setter
    def measurement_variance_rad2(self, value):
        self._r = _as_measurement_variance(value)
        self.filter.R = np.array([[self._r]])

    @property
    def process_noise_rad2(self):
        """Q [(2, 2), rad^2/s, (rad/s)^2/s]; setting it keeps the state and covariance."""
        return self._q.copy()

    @process_noise_rad2.setter
    def process_noise_rad2(self, value):
        self._q = _as_process_noise(value)
        self._q_scalars = (float(self._q[0, 0]), float(self._q[0, 1]), float(self._q[1, 1]))
        if self._dt is not None:
            self._set_dt(self._dt)

    # ---- state ----
    def reset(self, initial_angle_rad=0.0, initial_bias_rad_s=0.0, initial_covariance=None):
        """Reset the state to (theta_0, b_0) and the covariance to P0."""
        angle, bias = float(initial_angle_rad), float(initial_bias_rad_s)
        if not (math.isfinite(angle) and math.isfinite(bias)):
            raise ValueError('initial angle and bias must be finite, got %r, %r'
                             % (angle, bias))
        if initial_covariance is not None:
            self._p0 = _as_covariance(initial_covariance)
        self.filter.x = np.array([[angle], [bias]])
        self.filter.P = self._p0.copy()
        self.innovation_rad = None
        self.innovation_variance_rad2 = None

    @property
    def angle_rad(self):
        """Angle estimate theta [rad]."""
        return float(self.filter.x[0, 0])

    @property
    def bias_rad_s(self):
        """Gyro bias estimate b [rad/s] (gyro = theta_dot + b)."""
        return float(self.filter.x[1, 0])

    @property
    def covariance(self):
        """Copy of P (2, 2)."""
        return self.filter.P.copy()

    @property
    def variances(self):
        """(angle variance [rad^2], bias variance [(rad/s)^2]): the diagonal of P."""
        p = self.filter.P
        return float(p[0, 0]), float(p[1, 1])

    def set_bias(self, bias_rad_s):
        """Overwrite the bias state (e.g. from a standstill calibration); P is kept."""
        bias = float(bias_rad_s)
        if not math.isfinite(bias):
            raise ValueError('bias must be finite, got %r' % bias)
        self.filter.x[1, 0] = bias

    def set_angle(self, angle_rad):
        """Overwrite the angle state (e.g. from the first accelerometer sample)."""
        angle = float(angle_rad)
        if not math.isfinite(angle):
            raise ValueError('angle must be finite, got %r' % angle)
        self.filter.x[0, 0] = angle

    # ---- filter steps ----
    def _set_dt(self, dt_s):
        """Write F (F12 = -dt), B = [dt, 0]^T and Q dt (5.6, 5.10) for a new step length.

        Element by element: sample times from integer stamps give a dt that differs in its
        last bits from step to step, and four float stores cost less than an array op.
        """
        self._dt = dt_s
        kf = self.filter
        kf.F[0, 1] = -dt_s
        kf.B[0, 0] = dt_s
        q00, q01, q11 = self._q_scalars
        qdt = kf.Q
        qdt[0, 0] = q00 * dt_s
        qdt[0, 1] = qdt[1, 0] = q01 * dt_s
        qdt[1, 1] = q11 * dt_s

    def predict(self, gyro_rate_rad_s, dt_s, extra_angle_noise_rad2_s=0.0):
        """Run the a priori step (5.6, 5.10) with the gyro reading as input.

        :param gyro_rate_rad_s: measured rate (true rate + bias) [rad/s], finite.
        :param dt_s: time step [s], > 0.
        :param extra_angle_noise_rad2_s: added to Q[0, 0] for this step only
            [rad^2/s], >= 0 (a held gyro rate of unknown error); Q itself is unchanged.
        """
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError('Kalman dt_s must be finite and > 0 [s], got %r' % (dt_s,))
        if not math.isfinite(gyro_rate_rad_s):
            raise ValueError('gyro rate must be finite, got %r' % (gyro_rate_rad_s,))
        if not (extra_angle_noise_rad2_s >= 0.0 and math.isfinite(extra_angle_noise_rad2_s)):
            raise ValueError('extra angle noise must be finite and >= 0 [rad^2/s], got %r'
                             % (extra_angle_noise_rad2_s,))
        if dt_s != self._dt:
            self._set_dt(dt_s)
        self._u[0, 0] = gyro_rate_rad_s
        if extra_angle_noise_rad2_s:
            inflated = self._q.copy()
            inflated[0, 0] += extra_angle_noise_rad2_s
            self.filter.predict(u=self._u, Q=inflated * dt_s)
        else:
            self.filter.predict(u=self._u)

    def update(self, angle_measurement_rad):
        """Measurement step (5.11-5.15); returns the innovation [rad].

        :param angle_measurement_rad: accelerometer tilt [rad], finite.
        """
        if not math.isfinite(angle_measurement_rad):
            raise ValueError('angle measurement must be finite, got %r'
                             % (angle_measurement_rad,))
        kf = self.filter
        self._z[0, 0] = angle_measurement_rad
        kf.update(self._z, H=kf.H)
        self.innovation_rad = float(kf.y[0, 0])
        self.innovation_variance_rad2 = float(kf.S[0, 0])
        return self.innovation_rad

    def step(self, gyro_rate_rad_s, angle_measurement_rad, dt_s, extra_angle_noise_rad2_s=0.0):
        """Predict, then update if a measurement is given.

        :param angle_measurement_rad: tilt [rad], or None (missing / saturated
            accelerometer): predict only, the innovation is then None.
        :param extra_angle_noise_rad2_s: see :meth:`predict`.
        :returns: the innovation [rad] or None.
        """
        self.predict(gyro_rate_rad_s, dt_s, extra_angle_noise_rad2_s)
        if angle_measurement_rad is None:
            self.innovation_rad = None
            self.innovation_variance_rad2 = None
            return None
        return self.update(angle_measurement_rad)
