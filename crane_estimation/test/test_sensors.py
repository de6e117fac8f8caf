"""Tests of volts -> SI (Tables 5.1, 5.2), tilt (eq. 5.2) and standstill calibration."""

import math

import numpy as np
import pytest

from crane_description.parameters import load_parameters
from crane_estimation import adc
from crane_estimation.sensors import (AccelerometerConversion, GyroConversion, SensorDecoder,
                                      StandstillCalibration, tilt_angle_rad)

DEG = math.pi / 180.0
G_N = 9.80665


@pytest.mark.parametrize('volts, rate_deg_s', [
    (2.5, 0.0), (2.525, 1.0), (2.475, -1.0), (3.75, 50.0), (1.25, -50.0),
])
def test_gyro_table_5_1(volts, rate_deg_s):
    gyro = GyroConversion()
    np.testing.assert_allclose(gyro.to_si(volts), rate_deg_s * DEG, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gyro.to_volts(rate_deg_s * DEG), volts, rtol=1e-12)


@pytest.mark.parametrize('volts, force_g', [(1.5, 0.0), (2.0, 1.0), (1.0, -1.0), (1.75, 0.5)])
def test_accelerometer_table_5_2(volts, force_g):
    accel = AccelerometerConversion()
    np.testing.assert_allclose(accel.to_si(volts), force_g * G_N, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(accel.to_volts(force_g * G_N), volts, rtol=1e-12)


def test_axis_sign_flips():
    assert GyroConversion(axis_sign=-1).to_si(2.525) == pytest.approx(-DEG)
    assert AccelerometerConversion(axis_sign=-1).to_si(2.0) == pytest.approx(-G_N)


@pytest.mark.parametrize('kwargs, match', [
    ({'sensitivity_v_per_deg_s': 0.0}, 'must be > 0'),
    ({'sensitivity_v_per_deg_s': float('nan')}, 'finite'),
    ({'offset_v': float('inf')}, 'finite'),
    ({'axis_sign': 0.5}, r'\+1 or -1'),
])
def test_gyro_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GyroConversion(**kwargs)


@pytest.mark.parametrize('kwargs, match', [
    ({'sensitivity_v_per_g': -0.5}, 'must be > 0'),
    ({'g_unit_m_s2': 0.0}, 'must be > 0'),
    ({'zero_g_offset_v': float('nan')}, 'finite'),
])
def test_accelerometer_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AccelerometerConversion(**kwargs)


@pytest.mark.parametrize('angle_deg', [-89.0, -45.0, -10.0, 0.0, 30.0, 45.0, 80.0])
def test_tilt_inverts_gravity_projection(angle_deg):
    f = 9.81 * math.sin(angle_deg * DEG)
    np.testing.assert_allclose(tilt_angle_rad(f, 9.81), angle_deg * DEG, atol=1e-12)


@pytest.mark.parametrize('force, angle', [(11.0, math.pi / 2), (-30.0, -math.pi / 2)])
def test_tilt_clips_beyond_one_g(force, angle):
    # ERRATA 46: asin needs |a| <= 1; noise or arm acceleration can exceed it.
    assert tilt_angle_rad(force, 9.81) == angle


@pytest.mark.parametrize('force, g', [(float('nan'), 9.81), (1.0, 0.0), (1.0, -9.81)])
def test_tilt_rejects_bad_input(force, g):
    with pytest.raises(ValueError, match='finite specific force and gravity > 0'):
        tilt_angle_rad(force, g)


def test_decoder_from_parameters_and_saturation():
    decoder = SensorDecoder.from_parameters(load_parameters('lab')['sensors'])
    names = ['gyro_lower_arm', 'accel_lower_arm', 'gyro_upper_arm', 'accel_upper_arm', 'x']
    counts = [adc.volts_to_counts(2.525), adc.volts_to_counts(2.0), 32767, -32768, 5]
    out = decoder.decode(names, counts)
    assert set(out) == {'gyro_lower_arm', 'accel_lower_arm', 'gyro_upper_arm',
                        'accel_upper_arm'}
    half_lsb_v = 0.501 * 20.0 / 65535.0   # 2.0 V is exactly half-way between counts
    np.testing.assert_allclose(out['gyro_lower_arm'].value, DEG, rtol=0,
                               atol=half_lsb_v / 0.025 * DEG)
    np.testing.assert_allclose(out['accel_lower_arm'].value, G_N, rtol=0,
                               atol=half_lsb_v / 0.5 * G_N)
    assert not out['gyro_lower_arm'].saturated
    # Rails are flagged and NOT converted into a plausible number.
    for name in ('gyro_upper_arm', 'accel_upper_arm'):
        assert out[name].saturated
        assert out[name].value is None
    np.testing.assert_allclose(out['gyro_upper_arm'].volts, 9.99985, atol=1e-5)


def test_decoder_rejects_unknown_channel_and_empty():
    params = load_parameters('lab')['sensors']
    params['channels'] = ['gyro_lower_arm', 'thermometer']
    with pytest.raises(ValueError, match='unknown sensor channel'):
        SensorDecoder.from_parameters(params)
    with pytest.raises(ValueError, match='at least one'):
        SensorDecoder({})


def _calibration_samples(rng, n, gyro_rate_deg_s=0.0, tilt_rate_deg_s=0.0):
    out = []
    for k in range(n):
        angle = (45.0 + tilt_rate_deg_s * k * 0.01) * DEG
        out.append({'gyro_base': 2.5 + 0.0125 + 0.025 * gyro_rate_deg_s
                    + 0.00875 * rng.standard_normal(),
                    'accel_lower_arm': 1.5 + 0.5 * math.sin(angle)
                    + 0.008 * rng.standard_normal()})
    return out


CAL_CHANNELS = {'gyro_base': 'gyro', 'accel_lower_arm': 'accel'}


def test_standstill_calibration_offsets():
    rng = np.random.default_rng(1)
    cal = StandstillCalibration(CAL_CHANNELS, min_samples=200)
    for sample in _calibration_samples(rng, 150):
        cal.add(sample)
    still, reason = cal.check_still()
    assert not still and 'only 150 of 200' in reason
    with pytest.raises(ValueError, match='not available'):
        cal.offsets_v()
    for sample in _calibration_samples(rng, 150):
        cal.add(sample)
    assert cal.check_still() == (True, 'still')
    offsets = cal.offsets_v()
    # true zero-rate output 2.5125 V (0.5 deg/s bias); mean of 300 samples, std 8.75 mV
    np.testing.assert_allclose(offsets['gyro_base'], 2.5125, atol=3 * 0.00875 / math.sqrt(300))
    bias = GyroConversion().to_si(offsets['gyro_base'])
    np.testing.assert_allclose(bias, 0.5 * DEG, atol=0.05 * DEG)


@pytest.mark.parametrize('gyro_rate, tilt_rate, culprit', [
    (0.0, 8.0, 'accel_lower_arm: drift'),   # slow steady lift: accelerometer drifts
])
def test_standstill_detects_motion(gyro_rate, tilt_rate, culprit):
    rng = np.random.default_rng(2)
    cal = StandstillCalibration(CAL_CHANNELS, min_samples=200)
    for sample in _calibration_samples(rng, 200, gyro_rate, tilt_rate):
        cal.add(sample)
    still, reason = cal.check_still()
    assert not still
    assert reason.startswith(culprit)


def test_standstill_detects_shaking_gyro():
    rng = np.random.default_rng(3)
    cal = StandstillCalibration(CAL_CHANNELS, min_samples=200)
    for k, sample in enumerate(_calibration_samples(rng, 200)):
        sample['gyro_base'] += 0.1 * math.sin(2 * math.pi * 2.0 * k * 0.01)   # +-4 deg/s
        cal.add(sample)
    still, reason = cal.check_still()
    assert not still and reason.startswith('gyro_base: std')


def test_standstill_saturated_sample_restarts_and_missing_channel_raises():
    rng = np.random.default_rng(4)
    cal = StandstillCalibration(CAL_CHANNELS, min_samples=10)
    for sample in _calibration_samples(rng, 20):
        cal.add(sample)
    cal.add({}, saturated=True)
    assert cal.sample_count == 0
    assert 'saturated' in cal.check_still()[1]
    with pytest.raises(ValueError, match="lacks channel 'accel_lower_arm'"):
        cal.add({'gyro_base': 2.5})
    with pytest.raises(ValueError, match='finite'):
        cal.add({'gyro_base': float('nan'), 'accel_lower_arm': 1.5})


def test_standstill_window_keeps_the_latest_max_samples():
    cal = StandstillCalibration(CAL_CHANNELS, min_samples=10, max_samples=20)
    for k in range(50):
        cal.add({'gyro_base': 2.5 if k < 30 else 2.6, 'accel_lower_arm': 1.5 + 1e-4 * k})
    assert cal.sample_count == 20
    offsets = cal.offsets_v()          # samples 30..49 only
    assert offsets['gyro_base'] == pytest.approx(2.6, abs=1e-12)
    assert offsets['accel_lower_arm'] == pytest.approx(1.5 + 1e-4 * 39.5, abs=1e-12)


@pytest.mark.parametrize('kwargs, match', [
    ({'channels': {}}, 'at least one channel'),
    ({'channels': {'a': 'magnetometer'}}, 'kind must be one of'),
    ({'channels': CAL_CHANNELS, 'min_samples': 1}, 'min_samples'),
    ({'channels': CAL_CHANNELS, 'max_std_v': {'gyro': -1.0}}, 'must be finite and > 0'),
])
def test_standstill_rejects_bad_configuration(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StandstillCalibration(**kwargs)
