"""Test support of crane_estimation: the scalar Kalman oracle of eqs. 5.6-5.15."""

import pytest


class ScalarGyroBiasKalman:
    """Eqs. 5.6-5.15 (ERRATA 48) written out on floats: the oracle of the filterpy filter.

    The same interface as :class:`crane_estimation.kalman.GyroBiasKalman` (the parts the
    arm estimator uses), with the printed form of 5.15, P = (I - K H) P, where filterpy
    uses the Joseph form; both are equal to rounding.  Q is the diagonal (q00, q11) plus
    an optional q01.
    """

    def __init__(self, r, q, p0=((1.0, 0.0), (0.0, 1.0)), angle=0.0, bias=0.0):
        self.r = float(r)
        self.q00, self.q01, self.q11 = float(q[0][0]), float(q[0][1]), float(q[1][1])
        self.p0 = p0
        self.reset(angle, bias)

    def reset(self, angle=0.0, bias=0.0):
        """Set x = (angle, bias) and P = P0."""
        self.x0, self.x1 = float(angle), float(bias)
        (self.p00, self.p01), (_, self.p11) = self.p0
        self.innovation_rad = None
        self.innovation_variance_rad2 = None

    @property
    def angle_rad(self):
        """Angle estimate [rad]."""
        return self.x0

    @property
    def bias_rad_s(self):
        """Bias estimate [rad/s]."""
        return self.x1

    @property
    def covariance(self):
        """P as nested lists."""
        return [[self.p00, self.p01], [self.p01, self.p11]]

    @property
    def variances(self):
        """Diagonal of P."""
        return self.p00, self.p11

    def set_angle(self, angle):
        """Overwrite the angle state."""
        self.x0 = float(angle)

    def set_bias(self, bias):
        """Overwrite the bias state."""
        self.x1 = float(bias)

    def predict(self, gyro, dt, extra=0.0):
        """(5.6) x0 += dt (u - x1); (5.10) P = F P F^T + Q dt with F12 = -dt."""
        p01, p11 = self.p01, self.p11
        q00 = self.q00 + extra
        self.x0 += dt * (gyro - self.x1)
        self.p00 += dt * (dt * p11 - 2.0 * p01 + q00)
        self.p01 = p01 + dt * (self.q01 - p11)
        self.p11 = p11 + dt * self.q11

    def update(self, z):
        """(5.11-5.15) scalar innovation, gain, state and covariance update."""
        innovation = z - self.x0
        p00, p01 = self.p00, self.p01
        s = p00 + self.r
        k0, k1 = p00 / s, p01 / s
        self.x0 += k0 * innovation
        self.x1 += k1 * innovation
        self.p00 = (1.0 - k0) * p00
        self.p01 = (1.0 - k0) * p01
        self.p11 -= k1 * p01
        self.innovation_rad = innovation
        self.innovation_variance_rad2 = s
        return innovation

    def step(self, gyro, z, dt, extra=0.0):
        """Predict, then update unless ``z`` is None; return the innovation or None."""
        self.predict(gyro, dt, extra)
        if z is None:
            self.innovation_rad = None
            self.innovation_variance_rad2 = None
            return None
        return self.update(z)


@pytest.fixture
def scalar_kalman():
    """Return the :class:`ScalarGyroBiasKalman` class (the oracle of eqs. 5.6-5.15)."""
    return ScalarGyroBiasKalman
