"""Tests of the lab sensor emulation (Tables 5.1, 5.2, eq. 5.1, ERRATA 45-46)."""

import copy
import math

import numpy as np
import pytest

from crane_description.parameters import load_parameters
from crane_sim.sensor_emulation import CHANNEL_NAMES, DEFAULTS, SensorEmulator, volts_to_counts

DEG = math.pi / 180.0
G = 9.81
G_N = 9.80665
ZERO = (0.0, 0.0, 0.0)


def arm_rotation(pitch_rad, yaw_rad=0.0):
    """Arm -> inertial rotation: arm x along the arm, pitched up by pitch, slewed by yaw.

    q1 > 0 turns the arm towards -y (ERRATA 6), so x_arm = (c1 cp, -s1 cp, sp).
    """
    cp, sp, c1, s1 = math.cos(pitch_rad), math.sin(pitch_rad), math.cos(yaw_rad), math.sin(
        yaw_rad)
    return np.array([[c1 * cp, s1, -c1 * sp], [-s1 * cp, c1, s1 * sp], [sp, 0.0, cp]])


def sensor_params(**noise_overrides):
    params = copy.deepcopy(load_parameters('lab')['sensors'])
    for key, value in noise_overrides.items():
        params['noise'][key] = value
    return params


def quiet_params():
    return sensor_params(
        gyro_noise_std_deg_s=dict.fromkeys(CHANNEL_NAMES[:3], 0.0),
        gyro_bias_random_walk_deg_s_sqrt_s=dict.fromkeys(CHANNEL_NAMES[:3], 0.0),
        accel_noise_std_g=dict.fromkeys(CHANNEL_NAMES[3:], 0.0))


def test_rotation_helper_is_a_rotation():
    r = arm_rotation(0.3, 0.7)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_defaults_equal_crane_yaml():
    params = load_parameters('lab')['sensors']
    for key in ('channels', 'gyro', 'noise'):
        assert DEFAULTS[key] == params[key]
    assert load_parameters('thesis')['sensors'] == params      # same in both presets


def test_channel_names_and_optional_base_gyro():
    names, counts = SensorEmulator(seed=0).sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3),
                                                  ZERO, 0.0)
    assert names == ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm', 'accel_upper_arm']
    assert all(isinstance(c, int) and -32768 <= c <= 32767 for c in counts)
    params = sensor_params()
    params['channels'] = ['gyro_base'] + params['channels']
    emulator = SensorEmulator(params, seed=0)
    assert emulator.has_base_gyro
    assert emulator.sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)[0][0] == 'gyro_base'


@pytest.mark.parametrize('lower_deg, upper_abs_deg, yaw_deg', [(45.0, 0.0, 0.0),
                                                               (30.0, -20.0, 60.0),
                                                               (-10.0, 85.0, -120.0)])
def test_noise_free_static_counts(lower_deg, upper_abs_deg, yaw_deg):
    emulator = SensorEmulator(quiet_params(), gravity_m_s2=G, seed=0)
    names, counts = emulator.sample(
        0.01, arm_rotation(lower_deg * DEG, yaw_deg * DEG), ZERO, 0.1,
        arm_rotation(upper_abs_deg * DEG, yaw_deg * DEG), ZERO, -0.2)
    got = dict(zip(names, counts))
    bias_v = 0.025 * 0.5                                            # 0.5 deg/s initial bias
    expected = {
        'gyro_lower_arm': 2.5 + bias_v + 0.025 * 0.1 / DEG,
        'gyro_upper_arm': 2.5 + bias_v - 0.025 * 0.2 / DEG,
        'accel_lower_arm': 1.5 + 0.5 * G / G_N * math.sin(lower_deg * DEG),
        'accel_upper_arm': 1.5 + 0.5 * G / G_N * math.sin(upper_abs_deg * DEG),
    }
    for name, volts in expected.items():
        assert got[name] == round(volts * 65535 / 20), name


def test_specific_force_includes_arm_motion():
    emulator = SensorEmulator(gravity_m_s2=G, seed=0)
    theta, omega, radius = 0.6, 0.5, 0.533
    r = arm_rotation(theta)
    # Constant-rate rotation about the pivot: a_com = -omega^2 * radius * x_arm.
    a_com = -omega ** 2 * radius * r[:, 0]
    np.testing.assert_allclose(emulator.specific_force_m_s2(r, a_com),
                               G * math.sin(theta) - omega ** 2 * radius, rtol=1e-12)
    # Tangential acceleration is perpendicular to the sensing axis: no effect.
    tangential = 2.0 * radius * np.array([-math.sin(theta), 0.0, math.cos(theta)])
    np.testing.assert_allclose(emulator.specific_force_m_s2(r, tangential),
                               G * math.sin(theta), rtol=1e-12)
    # Free fall reads zero specific force.
    assert emulator.specific_force_m_s2(r, (0.0, 0.0, -G)) == pytest.approx(0.0, abs=1e-15)


def test_seeded_reproducibility():
    def run(seed):
        emulator = SensorEmulator(seed=seed)
        return [emulator.sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)[1]
                for _ in range(600)]                     # crosses a random block boundary
    assert run(3) == run(3)
    assert run(3) != run(4)
    rng_run = [SensorEmulator(seed=np.random.default_rng(3)).sample(
        0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)[1]]
    assert rng_run[0] == run(3)[0]


def test_noise_statistics_match_parameters():
    params = sensor_params(gyro_bias_random_walk_deg_s_sqrt_s=dict.fromkeys(
        CHANNEL_NAMES[:3], 0.0))
    emulator = SensorEmulator(params, seed=7)
    frames = np.array([emulator.sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)[1]
                       for _ in range(4000)], dtype=float) * 20.0 / 65535.0
    rate_deg_s = (frames[:, :2] - 2.5) / 0.025
    accel_g = (frames[:, 2:] - 1.5) / 0.5
    np.testing.assert_allclose(rate_deg_s.mean(axis=0), [0.5, 0.5], atol=0.02)
    np.testing.assert_allclose(rate_deg_s.std(axis=0), [0.35, 0.35], rtol=0.05)
    np.testing.assert_allclose(accel_g.std(axis=0), [0.016, 0.037], rtol=0.05)
    np.testing.assert_allclose(accel_g.mean(axis=0), [0.0, 0.0], atol=0.003)


def test_bias_random_walk_increments():
    emulator = SensorEmulator(seed=11)
    history = []
    for _ in range(5000):
        emulator.sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)
        history.append(emulator.gyro_bias_rad_s['gyro_lower_arm'])
    steps = np.diff(history)
    np.testing.assert_allclose(steps.std(), 0.005 * DEG * math.sqrt(0.01), rtol=0.05)
    emulator.reset_biases()
    assert emulator.gyro_bias_rad_s['gyro_lower_arm'] == pytest.approx(0.5 * DEG)


@pytest.mark.parametrize('volts, count', [(12.0, 32767), (10.0, 32767), (-10.0, -32768),
                                          (-99.0, -32768), (0.0, 0)])
def test_clipping_and_faults(volts, count):
    emulator = SensorEmulator(seed=0)
    emulator.set_fault('accel_upper_arm', volts)
    names, counts = emulator.sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)
    assert counts[names.index('accel_upper_arm')] == count
    emulator.set_fault('accel_upper_arm', None)
    names, counts = emulator.sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)
    assert abs(counts[names.index('accel_upper_arm')] - 4915) < 400   # ~1.5 V again


def test_round_trip_with_crane_estimation_adc():
    # Independent implementations of eq. 5.1 must agree (ERRATA 45).
    from crane_estimation import adc
    from crane_estimation.sensors import SensorDecoder
    lsb = 20.0 / 65535.0
    sweep = np.concatenate([np.linspace(-10.5, 10.5, 4001),
                            (np.arange(-40, 40) + 0.5) * lsb,           # exact halves
                            [-10.0, 10.0, -9.99985, 9.99985]])
    for volts in sweep:
        count = volts_to_counts(volts)
        assert count == adc.volts_to_counts(volts), volts
        if abs(volts) < 9.9998:
            assert abs(adc.counts_to_volts(count) - volts) <= 0.5 * lsb + 1e-12
    # Whole chain: faults at the rails are decoded as saturated, not as numbers.
    emulator = SensorEmulator(seed=0)
    emulator.set_fault('gyro_lower_arm', 10.0)
    emulator.set_fault('accel_lower_arm', -10.0)
    decoded = SensorDecoder.from_parameters(load_parameters('lab')['sensors']).decode(
        *emulator.sample(0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0))
    assert decoded['gyro_lower_arm'].saturated and decoded['gyro_lower_arm'].value is None
    assert decoded['accel_lower_arm'].saturated and decoded['accel_lower_arm'].value is None
    assert not decoded['gyro_upper_arm'].saturated


@pytest.mark.parametrize('mutate, match', [
    (lambda p: p.__setitem__('channels', p['channels'] + ['thermometer']), 'unknown sensor'),
    (lambda p: p.__setitem__('channels', p['channels'][1:]), 'must include'),
    (lambda p: p.__setitem__('channels', p['channels'] + ['gyro_lower_arm']), 'duplicate'),
    (lambda p: p['noise']['accel_noise_std_g'].__setitem__('accel_lower_arm', -0.1),
     'must be >= 0'),
    (lambda p: p['noise']['accel_noise_std_g'].pop('accel_upper_arm'), 'no entry'),
    (lambda p: p['axis_signs'].__setitem__('gyro_upper_arm', 2.0), r'\+1 or -1'),
])
def test_rejects_bad_parameters(mutate, match):
    params = sensor_params()
    mutate(params)
    with pytest.raises(ValueError, match=match):
        SensorEmulator(params)


def test_rejects_bad_calls():
    emulator = SensorEmulator()
    with pytest.raises(ValueError, match='dt_s must be >= 0'):
        emulator.sample(-0.01, np.eye(3), ZERO, 0.0, np.eye(3), ZERO, 0.0)
    with pytest.raises(ValueError, match='unknown channel'):
        emulator.set_fault('gyro_base', 1.0)             # not fitted in the default list
    with pytest.raises(ValueError, match='noise_scale'):
        SensorEmulator(noise_scale=-1.0)


def test_plant_with_the_base_gyro_switch_emits_the_slew_rate():
    """``with_base_gyro`` (plant parameter ``base_gyro``): io/adc carries gyro_base."""
    from crane_sim.plant import Plant
    from crane_sim.sensor_emulation import with_base_gyro
    lab = load_parameters('lab')
    params = with_base_gyro(lab)
    assert 'gyro_base' not in lab['sensors']['channels']          # the input is unchanged
    assert params['sensors']['channels'][0] == 'gyro_base'
    assert with_base_gyro(params)['sensors']['channels'].count('gyro_base') == 1
    assert 'gyro_base' not in Plant(lab).sample_io()[0]
    plant = Plant(params, noise_scale=0.0)
    plant.dq = [12.0 * DEG, 0.0, 0.0]
    names, counts = plant.sample_io()
    bias_deg_s = lab['sensors']['noise']['gyro_initial_bias_deg_s']['gyro_base']
    # Table 5.1: 2.5 V + 25 mV/(deg/s) * (rate + bias), eq. 5.1 inverse
    assert counts[names.index('gyro_base')] == volts_to_counts(2.5 + 0.025 * (12.0 + bias_deg_s))
