"""Tests of the angle/gyro-bias Kalman filter (eqs. 5.6-5.15, ERRATA 48)."""

import math

import numpy as np
import pytest

from crane_estimation.kalman import DEFAULT_Q_RAD2, DEFAULT_R_RAD2, GyroBiasKalman

DEG = math.pi / 180.0


def test_the_filter_is_filterpys():
    from filterpy.kalman import KalmanFilter
    kf = GyroBiasKalman()
    assert isinstance(kf.filter, KalmanFilter)
    kf.step(0.1, 0.2, 0.01)
    np.testing.assert_array_equal(kf.filter.x[:, 0], [kf.angle_rad, kf.bias_rad_s])
    np.testing.assert_array_equal(kf.filter.P, kf.covariance)


def test_filterpy_equals_the_scalar_oracle_on_a_known_signal(scalar_kalman):
    """60 s of a known arm motion: filterpy's filter and 5.6-5.15 on floats, to rounding.

    The signal covers every path of the arm estimator: varying dt, a correlated Q, tilt
    updates and predict-only steps, the step-only extra angle noise, R and Q changed at
    runtime, bias projection (set_bias) and re-initialisation (set_angle).
    """
    rng = np.random.default_rng(7)
    r, q = 1.5e-3, np.array([[3e-8, 1e-9], [1e-9, 9e-8]])
    p0 = [[1.5e-3, 0.0], [0.0, 1.2e-3]]
    kf = GyroBiasKalman(r, q, initial_covariance=p0, initial_angle_rad=0.4)
    oracle = scalar_kalman(r, q, p0, angle=0.4)
    bias = 0.5 * DEG
    t = 0.0
    for k in range(6000):
        dt = 0.01 + (1e-4 if k % 7 == 0 else 0.0) - (1e-15 if k % 3 == 0 else 0.0)
        t += dt
        theta = 0.5 + 0.2 * math.sin(0.5 * t)
        gyro = 0.1 * math.cos(0.5 * t) + bias + rng.normal(0.0, 0.35 * DEG)
        z = theta + rng.normal(0.0, 2.0 * DEG) if k % 5 else None
        extra = 25.0 * dt if k % 11 == 0 else 0.0
        got = kf.step(gyro, z, dt, extra)
        want = oracle.step(gyro, z, dt, extra)
        if k == 2000:
            kf.measurement_variance_rad2 = oracle.r = 4e-3
            kf.process_noise_rad2 = [2e-8, 5e-8]
            oracle.q00, oracle.q01, oracle.q11 = 2e-8, 0.0, 5e-8
        if k % 997 == 0:
            for f in (kf, oracle):
                f.set_bias(math.copysign(0.2 * DEG, f.bias_rad_s))
                f.set_angle(theta)
        if want is None:
            assert got is None and kf.innovation_variance_rad2 is None
        else:
            assert got == pytest.approx(want, rel=1e-9, abs=1e-14)
            assert kf.innovation_variance_rad2 == pytest.approx(
                oracle.innovation_variance_rad2, rel=1e-12)
        np.testing.assert_allclose([kf.angle_rad, kf.bias_rad_s], [oracle.x0, oracle.x1],
                                   rtol=1e-11, atol=1e-15)
        np.testing.assert_allclose(kf.covariance, oracle.covariance, rtol=1e-9, atol=1e-18)


def test_defaults_are_table_6_2_in_rad2():
    np.testing.assert_allclose(DEFAULT_R_RAD2, 5.0 * DEG ** 2)
    np.testing.assert_allclose(DEFAULT_Q_RAD2, (1e-4 * DEG ** 2, 3e-4 * DEG ** 2))
    kf = GyroBiasKalman()
    np.testing.assert_allclose(kf.covariance, np.eye(2))        # P0 = I


def test_matches_hand_written_equations_5_6_to_5_15():
    rng = np.random.default_rng(0)
    r, q = 2e-3, np.array([[3e-6, 1e-6], [1e-6, 7e-6]])
    kf = GyroBiasKalman(r, q, initial_angle_rad=0.1, initial_bias_rad_s=0.02)
    x = np.array([0.1, 0.02])
    p = np.eye(2)
    h = np.array([1.0, 0.0])
    for k in range(50):
        dt = 0.01 if k % 3 else 0.012          # varying step
        u, z = rng.normal(0.0, 0.1), rng.normal(0.1, 0.05)
        f = np.array([[1.0, -dt], [0.0, 1.0]])                 # F12 = -dt (ERRATA 48)
        x = f @ x + np.array([dt, 0.0]) * u                     # (5.6)
        p = f @ p @ f.T + q * dt                                # (5.10): Q scaled by dt
        innovation = z - h @ x                                  # (5.11)
        s = h @ p @ h + r                                       # (5.12), scalar
        gain = p @ h / s                                        # (5.13)
        x = x + gain * innovation                               # (5.14)
        p = (np.eye(2) - np.outer(gain, h)) @ p                 # (5.15)
        got = kf.step(u, z, dt)
        np.testing.assert_allclose(got, innovation, rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose([kf.angle_rad, kf.bias_rad_s], x, rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose(kf.covariance, p, rtol=1e-8, atol=1e-15)
        assert kf.filter.x.shape == (2, 1)       # filterpy column state did not broadcast
        np.testing.assert_allclose(kf.innovation_variance_rad2, s, rtol=1e-9)


def test_extra_angle_noise_acts_on_one_step_as_a_larger_q00():
    """``extra_angle_noise_rad2_s``: that step's (5.10) with Q[0, 0] + extra; Q unchanged."""
    rng = np.random.default_rng(1)
    q = np.array([[3e-6, 1e-6], [1e-6, 7e-6]])
    with_extra = GyroBiasKalman(2e-3, q)
    inflated = GyroBiasKalman(2e-3, q)
    for k in range(40):
        dt = 0.01 if k % 3 else 0.012
        u, z = rng.normal(0.0, 0.1), (rng.normal(0.1, 0.05) if k % 4 else None)
        extra = 0.0 if k % 2 else 4e-4 * dt
        with_extra.step(u, z, dt, extra)
        # the same step by hand: Q with the larger Q[0, 0] for this step only
        bigger = q.copy()
        bigger[0, 0] += extra
        inflated.process_noise_rad2 = bigger
        inflated.step(u, z, dt)
        inflated.process_noise_rad2 = q
        np.testing.assert_allclose(with_extra.covariance, inflated.covariance, rtol=1e-12,
                                   atol=1e-18)
        np.testing.assert_allclose([with_extra.angle_rad, with_extra.bias_rad_s],
                                   [inflated.angle_rad, inflated.bias_rad_s], rtol=1e-12,
                                   atol=1e-15)
        np.testing.assert_array_equal(with_extra.process_noise_rad2, q)
    # a larger step-only noise makes that step's angle variance larger, by extra * dt
    a = GyroBiasKalman(2e-3, q)
    b = GyroBiasKalman(2e-3, q)
    a.predict(0.0, 0.01)
    b.predict(0.0, 0.01, 1e-3)
    assert b.covariance[0, 0] - a.covariance[0, 0] == pytest.approx(1e-3 * 0.01, rel=1e-9)
    with pytest.raises(ValueError, match='extra angle noise'):
        a.predict(0.0, 0.01, -1e-6)


@pytest.mark.parametrize('bias_deg_s', [0.5, -0.8, 2.0])
def test_converges_to_a_known_bias(bias_deg_s):
    # Synthetic signal: theta = 0.5 + 0.2 sin(0.5 t) rad; gyro = theta_dot + b + noise.
    # The estimate has the bias's sign (gyro = theta_dot + b, F12 = -dt; a +dt model
    # would converge to -b, ERRATA 48).
    rng = np.random.default_rng(42)
    dt, bias = 0.01, bias_deg_s * DEG
    kf = GyroBiasKalman()
    kf.reset(initial_angle_rad=0.5)
    angle_errors, bias_estimates = [], []
    for k in range(1, 6001):               # 60 s
        t = k * dt
        theta = 0.5 + 0.2 * math.sin(0.5 * t)
        gyro = 0.1 * math.cos(0.5 * t) + bias + rng.normal(0.0, 0.35 * DEG)
        kf.step(gyro, theta + rng.normal(0.0, 2.0 * DEG), dt)
        if t >= 30.0:
            angle_errors.append(kf.angle_rad - theta)
            bias_estimates.append(kf.bias_rad_s)
    np.testing.assert_allclose(np.mean(bias_estimates), bias, atol=0.03 * DEG)
    assert np.abs(np.array(bias_estimates) - bias).max() < 0.1 * DEG
    assert np.sqrt(np.mean(np.square(angle_errors))) < 0.3 * DEG


def test_predict_only_propagates_the_model():
    kf = GyroBiasKalman(initial_angle_rad=1.0, initial_bias_rad_s=0.1)
    p0 = kf.covariance
    assert kf.step(0.3, None, 0.5) is None
    assert kf.innovation_rad is None
    np.testing.assert_allclose(kf.angle_rad, 1.0 + 0.5 * (0.3 - 0.1))
    assert kf.bias_rad_s == pytest.approx(0.1)
    f = np.array([[1.0, -0.5], [0.0, 1.0]])
    np.testing.assert_allclose(kf.covariance, f @ p0 @ f.T + 0.5 * np.diag(DEFAULT_Q_RAD2))


def test_runtime_r_and_q_change_without_reset():
    kf = GyroBiasKalman()
    for k in range(20):
        kf.step(0.01, 0.2, 0.01)
    x, p = (kf.angle_rad, kf.bias_rad_s), kf.covariance
    kf.measurement_variance_rad2 = 1e-3
    kf.process_noise_rad2 = [1e-6, 2e-6]
    assert (kf.angle_rad, kf.bias_rad_s) == x
    np.testing.assert_array_equal(kf.covariance, p)
    kf.predict(0.0, 0.01)
    f = np.array([[1.0, -0.01], [0.0, 1.0]])
    np.testing.assert_allclose(kf.covariance, f @ p @ f.T + 0.01 * np.diag([1e-6, 2e-6]))
    kf.update(0.2)
    np.testing.assert_allclose(kf.innovation_variance_rad2,
                               (f @ p @ f.T)[0, 0] + 1e-8 + 1e-3)


def test_reset_restores_state_and_p0():
    kf = GyroBiasKalman(initial_covariance=np.diag([0.1, 0.2]))
    kf.step(1.0, 0.5, 0.01)
    kf.reset(0.3, -0.02)
    assert (kf.angle_rad, kf.bias_rad_s) == (0.3, -0.02)
    np.testing.assert_array_equal(kf.covariance, np.diag([0.1, 0.2]))
    kf.set_bias(0.01)
    kf.set_angle(-0.2)
    assert kf.variances == (0.1, 0.2)
    assert (kf.angle_rad, kf.bias_rad_s) == (-0.2, 0.01)


@pytest.mark.parametrize('r', [0.0, -1e-3, float('nan'), float('inf')])
def test_rejects_bad_r(r):
    with pytest.raises(ValueError, match=r'R must be a finite variance > 0'):
        GyroBiasKalman(measurement_variance_rad2=r)
    kf = GyroBiasKalman()
    with pytest.raises(ValueError, match=r'R must be a finite variance > 0'):
        kf.measurement_variance_rad2 = r
    assert kf.measurement_variance_rad2 == DEFAULT_R_RAD2      # old value kept


@pytest.mark.parametrize('q, match', [
    ([1e-6, -1e-6], 'positive semi-definite'),
    ([[1e-6, 1e-5], [1e-5, 1e-6]], 'positive semi-definite'),  # symmetric, indefinite
    ([[1e-6, 1e-7], [0.0, 1e-6]], 'symmetric'),
    ([float('nan'), 1e-6], 'finite'),
    ([1e-6, 1e-6, 1e-6], 'shape'),
    (np.zeros((2, 1)), 'shape'),
])
def test_rejects_bad_q(q, match):
    with pytest.raises(ValueError, match=match):
        GyroBiasKalman(process_noise_rad2=q)
    kf = GyroBiasKalman()
    with pytest.raises(ValueError, match=match):
        kf.process_noise_rad2 = q
    np.testing.assert_array_equal(kf.process_noise_rad2, np.diag(DEFAULT_Q_RAD2))


@pytest.mark.parametrize('p0, match', [
    (np.eye(3), 'shape'), (-np.eye(2), 'positive semi-definite'),
    ([[1.0, 0.5], [0.0, 1.0]], 'symmetric'),
])
def test_rejects_bad_p0(p0, match):
    with pytest.raises(ValueError, match=match):
        GyroBiasKalman(initial_covariance=p0)


@pytest.mark.parametrize('call, match', [
    (lambda kf: kf.predict(0.0, 0.0), 'dt_s must be finite and > 0'),
    (lambda kf: kf.predict(float('nan'), 0.01), 'gyro rate must be finite'),
    (lambda kf: kf.update(float('inf')), 'angle measurement must be finite'),
    (lambda kf: kf.reset(float('nan')), 'must be finite'),
    (lambda kf: kf.set_bias(float('nan')), 'must be finite'),
])
def test_rejects_bad_calls(call, match):
    with pytest.raises(ValueError, match=match):
        call(GyroBiasKalman())
