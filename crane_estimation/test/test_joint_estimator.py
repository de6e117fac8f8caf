"""Tests of the joint estimator, incl. the closed chain emulate -> decode -> estimate.

Closed synthetic test (issue acceptance): crane_sim.sensor_emulation with its default
(crane.yaml) noise -> ADC counts -> crane_estimation.sensors -> JointEstimator with the
Table 6.1/6.2 defaults, at 100 Hz, seeded.
"""

import copy
import math

import numpy as np
import pytest

from crane_description.parameters import load_parameters
from crane_estimation.joint_estimator import JOINT_NAMES, JointEstimator
from crane_estimation.sensors import SensorDecoder
from crane_sim.sensor_emulation import SensorEmulator

DEG = math.pi / 180.0
G = 9.81
DT = 0.01
LOWER_ARM_LENGTH_M = 1.251      # L1, App. A.1 arm_length (kinematics of this test only)
LOWER_COM_M = 0.533             # k, App. A.1 dimensions (lower-arm CoM along the arm)
UPPER_COM_M = 0.420             # n, App. A.1 dimensions (upper-arm CoM along the arm)


def smooth_ramp(t, t_start, t_stop, rate, blend=0.25):
    """Position offset, rate and acceleration of a ramp with cosine-blended corners."""
    def corner(tau):   # integral of rate * (1 - cos(pi tau / blend)) / 2 from 0
        return rate * 0.5 * (tau - blend / math.pi * math.sin(math.pi * tau / blend))
    if t <= t_start:
        return 0.0, 0.0, 0.0
    s = t - t_start
    if s < blend:
        return (corner(s), rate * 0.5 * (1 - math.cos(math.pi * s / blend)),
                rate * 0.5 * math.pi / blend * math.sin(math.pi * s / blend))
    cruise_end = t_stop - t_start
    if s < cruise_end:
        return corner(blend) + rate * (s - blend), rate, 0.0
    full = corner(blend) + rate * (cruise_end - blend)
    u = s - cruise_end
    if u < blend:
        return (full + rate * u - corner(u), rate * 0.5 * (1 + math.cos(math.pi * u / blend)),
                -rate * 0.5 * math.pi / blend * math.sin(math.pi * u / blend))
    return full + rate * blend - corner(blend), 0.0, 0.0


def test_smooth_ramp_is_consistent():
    t = np.arange(0.0, 6.0, 1e-4)
    p, v, a = np.array([smooth_ramp(x, 1.0, 4.0, 0.2) for x in t]).T
    np.testing.assert_allclose(np.gradient(p, t), v, atol=1e-5)
    np.testing.assert_allclose(np.gradient(v, t), a, atol=2e-3)
    assert p[-1] == pytest.approx(0.2 * 3.0)


def arm_frame(pitch, rate, accel, pivot_accel, com_m):
    """Rotation, CoM acceleration and far-end acceleration of a planar arm (yaw 0)."""
    c, s = math.cos(pitch), math.sin(pitch)
    rotation = ((c, 0.0, -s), (0.0, 1.0, 0.0), (s, 0.0, c))

    def point(r):
        return (pivot_accel[0] + r * (-s * accel - c * rate ** 2), 0.0,
                pivot_accel[2] + r * (c * accel - s * rate ** 2))
    return rotation, point(com_m), point


def run_chain(duration_s, q2_0, q3_0, ramp=None, seed=0, sensor_params=None, fault=None,
              estimator=None):
    """Simulate the chain; return dict of arrays (true and estimated joint states)."""
    params = sensor_params or load_parameters('lab')['sensors']
    emulator = SensorEmulator(params, gravity_m_s2=G, seed=seed)
    decoder = SensorDecoder.from_parameters(params)
    estimator = estimator or JointEstimator()
    rows = []
    for k in range(int(round(duration_s / DT))):
        t = k * DT
        p, v, a = ramp(t) if ramp else (0.0, 0.0, 0.0)
        q2, w2, a2 = q2_0 + p, v, a
        q3, w3, a3 = q3_0 + p, v, a
        rot_l, com_l, lower_point = arm_frame(q2, w2, a2, (0.0, 0.0, 0.0), LOWER_COM_M)
        rot_u, com_u, _ = arm_frame(q2 + q3, w2 + w3, a2 + a3,
                                    lower_point(LOWER_ARM_LENGTH_M), UPPER_COM_M)
        if fault is not None:
            fault(t, emulator)
        frame = emulator.sample(DT, rot_l, com_l, w2, rot_u, com_u, w2 + w3)
        d = decoder.decode(*frame)
        est = estimator.update(t, d['gyro_lower_arm'].value, d['accel_lower_arm'].value,
                               d['gyro_upper_arm'].value, d['accel_upper_arm'].value)
        bias = emulator.gyro_bias_rad_s
        rows.append((t, q2, q3, w2, w3, est.positions_rad[1], est.positions_rad[2],
                     est.velocities_rad_s[1], est.velocities_rad_s[2], est.lower.bias_rad_s,
                     est.upper.bias_rad_s, bias['gyro_lower_arm'], bias['gyro_upper_arm'],
                     est.valid[1], est.valid[2]))
    names = ('t', 'q2', 'q3', 'w2', 'w3', 'q2_est', 'q3_est', 'w2_est', 'w3_est',
             'b_lower_est', 'b_upper_est', 'b_lower', 'b_upper', 'valid2', 'valid3')
    return dict(zip(names, np.array(rows).T))


@pytest.fixture(scope='module')
def standstill():
    return run_chain(35.0, 45.0 * DEG, -45.0 * DEG, seed=1)


def test_closed_chain_standstill_angle_rms(standstill):
    r = standstill
    window = (r['t'] >= 5.0) & (r['t'] < 10.0)
    for joint in ('q2', 'q3'):
        err = r[joint + '_est'][window] - r[joint][window]
        rms_deg = np.sqrt(np.mean(err ** 2)) / DEG
        assert rms_deg <= 0.5, '%s RMS %.3f deg' % (joint, rms_deg)
    # the upper arm's absolute angle (what its sensors see) as well
    err_abs = (r['q2_est'] + r['q3_est'] - r['q2'] - r['q3'])[window]
    assert np.sqrt(np.mean(err_abs ** 2)) / DEG <= 0.5
    assert r['valid2'][window].all() and r['valid3'][window].all()


def test_closed_chain_bias_estimates_after_30_s(standstill):
    r = standstill
    i30 = int(round(30.0 / DT))
    for arm in ('lower', 'upper'):
        err_deg_s = (r['b_%s_est' % arm][i30] - r['b_%s' % arm][i30]) / DEG
        assert abs(err_deg_s) <= 0.05, '%s bias error %.4f deg/s' % (arm, err_deg_s)
    # Fig. 6.1: once the estimated bias is removed the rate "oscillates around zero mean".
    late = r['t'] >= 30.0
    for joint in ('w2', 'w3'):
        assert abs(np.mean(r[joint + '_est'][late])) / DEG < 0.05


def test_closed_chain_ramp_8_deg_s():
    # 10 s at rest, then both joints ramp at 8 deg/s for 3 s (upper arm's absolute
    # rate 16 deg/s), then 3 s at rest.
    def ramp(t):
        return smooth_ramp(t, 10.0, 13.0, 8.0 * DEG)
    r = run_chain(16.0, 30.0 * DEG, -60.0 * DEG, ramp=ramp, seed=2)
    moving = r['t'] >= 10.0
    assert r['q2'][-1] / DEG == pytest.approx(54.0, abs=1e-6)
    for joint in ('q2', 'q3'):
        err_deg = np.abs(r[joint + '_est'][moving] - r[joint][moving]).max() / DEG
        assert err_deg <= 2.0, '%s max error %.3f deg during the ramp' % (joint, err_deg)
    cruise = (r['t'] >= 11.0) & (r['t'] < 13.0)
    np.testing.assert_allclose(np.mean(r['w2_est'][cruise]) / DEG, 8.0, atol=0.2)
    np.testing.assert_allclose(np.mean(r['w3_est'][cruise]) / DEG, 8.0, atol=0.2)


def test_saturated_accelerometer_predicts_then_goes_invalid():
    def fault(t, emulator):
        emulator.set_fault('accel_upper_arm', 10.0 if 12.0 <= t < 13.0 else None)
    estimator = JointEstimator(arm_kwargs={'sensor_timeout_s': 0.2})
    r = run_chain(14.0, 45.0 * DEG, -45.0 * DEG, seed=3, fault=fault, estimator=estimator)
    t = r['t']
    assert r['valid3'][(t >= 12.0) & (t < 12.2)].all()           # within the timeout
    assert not r['valid3'][(t >= 12.21) & (t < 13.0)].any()      # flagged invalid
    assert r['valid2'][t >= 5.0].all()                           # lower arm unaffected
    assert r['valid3'][t >= 13.0].all()                          # recovers
    # predict-only (gyro integration with the estimated bias): no jump to the rail
    gap = (t >= 12.0) & (t < 13.0)
    assert np.abs(r['q3_est'][gap] - r['q3'][gap]).max() < 0.5 * DEG


def test_relative_upper_joint_and_rates_noise_free():
    est = JointEstimator()
    q2, q3, w2, w3 = 0.6, -0.9, 0.05, -0.02
    res = None
    for k in range(300):
        t = k * DT
        theta2, theta_u = q2 + w2 * t, q2 + q3 + (w2 + w3) * t
        res = est.update(t, w2, G * math.sin(theta2), w2 + w3, G * math.sin(theta_u))
    assert res.joint_names == JOINT_NAMES
    np.testing.assert_allclose(res.positions_rad[1:], (q2 + w2 * t, q3 + w3 * t), atol=3e-3)
    np.testing.assert_allclose(res.velocities_rad_s[1:], (w2, w3), atol=1e-9)
    np.testing.assert_allclose(res.upper.angle_rad, q2 + q3 + (w2 + w3) * t, atol=3e-3)
    assert res.valid == (False, True, True) and res.arms_valid
    assert res.lower.innovation_rad is not None
    assert res.lower.accel_angle_rad == pytest.approx(q2 + w2 * t)


def test_missing_samples_and_timeout():
    est = JointEstimator(arm_kwargs={'sensor_timeout_s': 0.05})
    for k in range(50):
        res = est.update(k * DT, 0.1, G * math.sin(0.3), 0.0, 0.0)
    angle = res.lower.angle_rad
    # gyro missing: zero-order hold of the rate until the timeout, then zero rate
    for k in range(50, 60):
        res = est.update(k * DT, None, None, 0.0, 0.0)
    assert res.lower.innovation_rad is None and res.lower.accel_angle_rad is None
    assert not res.valid[1] and not res.valid[2] and res.upper.valid
    assert res.velocities_rad_s[1] == 0.0
    held = res.lower.angle_rad
    assert held > angle                               # integrated the held rate first
    for k in range(60, 80):
        res = est.update(k * DT, None, None, 0.0, 0.0)
    assert res.lower.angle_rad == pytest.approx(held, abs=1e-12)   # then stands still
    res = est.update(0.8, 0.1, G * math.sin(0.3), 0.0, 0.0)
    assert res.valid[1]


def test_not_valid_before_first_accelerometer_sample():
    est = JointEstimator()
    res = est.update(0.0, 0.0, None, 0.0, None)
    assert res.valid == (False, False, False)
    res = est.update(0.01, 0.0, G * math.sin(0.4), 0.0, G * math.sin(-0.1))
    np.testing.assert_allclose(res.positions_rad[1:], (0.4, -0.5), atol=1e-12)
    assert res.valid == (False, True, True)


def test_base_gyro_dead_reckoning():
    bias = 0.5 * DEG
    est = JointEstimator(base_kwargs={'bias_rad_s': bias, 'initial_angle_rad': 0.1,
                                      'gyro_input': 'raw'})
    rate = 5.0 * DEG
    for k in range(201):
        res = est.update(k * DT, 0.0, 0.0, 0.0, 0.0, base_gyro_rad_s=rate + bias)
    assert res.valid[0]
    # first sample uses the nominal dt: 201 steps of 10 ms
    np.testing.assert_allclose(res.positions_rad[0], 0.1 + rate * 2.01, rtol=1e-12)
    np.testing.assert_allclose(res.velocities_rad_s[0], rate, rtol=1e-12)
    res = est.update(2.5, 0.0, 0.0, 0.0, 0.0, base_gyro_rad_s=None)
    assert not res.valid[0] and res.velocities_rad_s[0] == 0.0


def test_no_base_gyro_is_invalid():
    res = JointEstimator().update(0.0, 0.0, 0.0, 0.0, 0.0)
    assert not res.valid[0] and res.positions_rad[0] == 0.0


def test_runtime_parameters_keep_state():
    est = JointEstimator()
    for k in range(100):
        est.update(k * DT, 0.01, G * math.sin(0.3), 0.0, G * math.sin(0.1))
    angle, p = est.lower.kalman.angle_rad, est.lower.kalman.covariance
    est.lower.tau_s = 0.05
    est.lower.measurement_variance_rad2 = 1e-3
    est.upper.process_noise_rad2 = [1e-7, 1e-7]
    est.sensor_timeout_s = 0.3
    assert est.lower.kalman.angle_rad == angle
    np.testing.assert_array_equal(est.lower.kalman.covariance, p)
    assert est.upper.sensor_timeout_s == 0.3 and est.base.sensor_timeout_s == 0.3
    est.lower.kalman_gyro_input = 'raw'
    est.reset(base_angle_rad=0.2)
    assert not est.lower.initialized and est.base.angle_rad == 0.2


@pytest.mark.parametrize('call, match', [
    (lambda e: e.update(0.0, float('nan'), 0.0, 0.0, 0.0), 'gyro_rate_rad_s must be finite'),
    (lambda e: e.update(0.0, 0.0, float('inf'), 0.0, 0.0), 'specific_force_m_s2'),
    (lambda e: e.update(float('nan'), 0.0, 0.0, 0.0, 0.0), 't_s must be finite'),
    (lambda e: setattr(e, 'sensor_timeout_s', 0.0), 'sensor_timeout_s must be finite and > 0'),
    (lambda e: setattr(e.lower, 'tau_s', -1.0), 'tau_s must be finite and > 0'),
    (lambda e: setattr(e.lower, 'measurement_variance_rad2', -1.0), 'R must be'),
    (lambda e: setattr(e.lower, 'kalman_gyro_input', 'magic'), 'kalman_gyro_input'),
])
def test_rejects_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call(JointEstimator())


def test_time_must_increase():
    est = JointEstimator()
    est.update(1.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='sample time must increase'):
        est.update(1.0, 0.0, 0.0, 0.0, 0.0)


def test_other_seeds_also_meet_the_standstill_targets():
    # Guards against a lucky seed: two more seeds, shorter run (RMS only).
    params = copy.deepcopy(load_parameters('lab')['sensors'])
    for seed in (5, 6):
        r = run_chain(10.0, 45.0 * DEG, -45.0 * DEG, seed=seed, sensor_params=params)
        window = r['t'] >= 5.0
        for joint in ('q2', 'q3'):
            err = r[joint + '_est'][window] - r[joint][window]
            assert np.sqrt(np.mean(err ** 2)) / DEG <= 0.5


def test_the_chain_on_filterpy_equals_the_chain_on_the_scalar_oracle(scalar_kalman):
    """The lab's arm estimators (raw input, tilt gate, bias bound) on filterpy and on 5.6-5.15.

    Both arms run once with filterpy's filter and once with the scalar oracle in its place
    (the same R, Q, P0); a ramp drives the tilt gate, so gated and updated steps mix.
    """
    def ramp(t):
        return smooth_ramp(t, 2.0, 4.0, 40.0 * DEG)
    kwargs = dict(kalman_gyro_input='raw', tilt_gate_rate_rad_s=0.5, max_bias_rad_s=0.05,
                  missing_rate_std_rad_s=5.0, rate_output_tau_s=0.02,
                  initial_covariance=[[1.5e-3, 0.0], [0.0, 1.2e-3]])
    ref = run_chain(5.0, 45.0 * DEG, -45.0 * DEG, ramp=ramp, seed=9,
                    estimator=JointEstimator(arm_kwargs=kwargs))
    oracle_chain = JointEstimator(arm_kwargs=kwargs)
    for arm in (oracle_chain.lower, oracle_chain.upper):
        arm.kalman = scalar_kalman(arm.kalman.measurement_variance_rad2,
                                   arm.kalman.process_noise_rad2, kwargs['initial_covariance'])
    oracle = run_chain(5.0, 45.0 * DEG, -45.0 * DEG, ramp=ramp, seed=9, estimator=oracle_chain)
    for key in ('q2_est', 'q3_est', 'w2_est', 'w3_est', 'b_lower_est', 'b_upper_est'):
        np.testing.assert_allclose(ref[key], oracle[key], rtol=0, atol=1e-12)


@pytest.mark.parametrize('bound', [5.0 * DEG, math.inf])
def test_bias_bound_keeps_a_moving_arm_estimate_moving(bound):
    """A corrupted bias estimate (45 deg/s, as a violent start-up left it) is clipped.

    The arm then rises at 45 deg/s, above the tilt gate, so only the gyro can move the
    estimate: bounded (5 deg/s) it follows within 5 deg/s, unbounded it stays frozen.
    """
    from crane_estimation.joint_estimator import ArmEstimator
    arm = ArmEstimator(kalman_gyro_input='raw', tilt_gate_rate_rad_s=0.5,
                       initial_covariance=[[1.5e-3, 0.0], [0.0, 1.2e-3]],
                       max_bias_rad_s=bound)
    g = 9.81
    arm.update(0.0, DT, 0.5 * DEG, g * math.sin(0.0))
    arm.kalman.set_bias(45.0 * DEG)
    rate = 45.0 * DEG
    start = arm.kalman.angle_rad
    for k in range(1, 101):
        angle = rate * k * DT
        estimate = arm.update(k * DT, DT, rate + 0.5 * DEG, g * math.sin(angle))
    moved = estimate.angle_rad - start
    if math.isinf(bound):
        assert abs(moved) < 2.0 * DEG              # the failure: frozen
        assert estimate.bias_rad_s == pytest.approx(45.0 * DEG, abs=1.0 * DEG)
    else:
        assert abs(estimate.bias_rad_s) <= bound
        assert moved == pytest.approx(45.0 * DEG, abs=5.0 * DEG + 1e-9)


@pytest.mark.parametrize('value', [0.0, -1.0, float('nan')])
def test_bias_bound_validation(value):
    from crane_estimation.joint_estimator import ArmEstimator
    with pytest.raises(ValueError, match='max_bias_rad_s'):
        ArmEstimator(max_bias_rad_s=value)
