"""ROS-free tests of crane_estimation.sensor_driver (the sensor_driver core)."""

import math

import numpy as np
import pytest

from crane_description.parameters import load_parameters
from crane_estimation import adc
from crane_estimation.sensor_driver import (calibration_defaults, CRANE_YAML_DRIVER_KEYS,
                                            driver_schema, MISSING, OK, SATURATED,
                                            SensorDriverCore)

DEG = math.pi / 180.0
CHANNELS = ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm', 'accel_upper_arm']
SENSORS = load_parameters('lab')['sensors']


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
def test_the_schema_calibration_defaults_are_the_crane_yaml_sensors(preset):
    """The schema shows the lab's crane.yaml values; the node declares crane.yaml's."""
    schema = driver_schema().defaults()
    from_crane = calibration_defaults(load_parameters(preset)['sensors'])
    assert from_crane and all(key.split('.')[-1] in CRANE_YAML_DRIVER_KEYS for key in from_crane)
    assert {key: schema[key] for key in from_crane} == pytest.approx(from_crane, rel=1e-15)


def test_driver_converts_flags_rails_and_missing():
    core = SensorDriverCore.from_parameters(SENSORS)
    counts = [adc.volts_to_counts(2.5 + 0.025 * 4.0), 32767, adc.volts_to_counts(1.75),
              -32768]
    readings, ignored = core.process(CHANNELS, counts)
    assert ignored == []
    assert readings['lower_arm_gyro'].status == OK
    assert readings['lower_arm_gyro'].value == pytest.approx(4.0 * DEG, abs=0.0122 * DEG)
    assert readings['lower_arm_accel'].value == pytest.approx(0.5 * 9.80665, abs=6.1e-3)
    assert readings['upper_arm_gyro'].status == SATURATED
    assert readings['upper_arm_gyro'].value is None
    assert readings['upper_arm_accel'].status == SATURATED
    readings, _ = core.process(CHANNELS[:3], counts[:3])
    assert readings['upper_arm_accel'].status == MISSING
    assert 'base_gyro' not in readings and not core.has_base_gyro


@pytest.mark.parametrize('channels, counts, match', [
    (CHANNELS, [0, 0, 0], 'channel names but'),
    (CHANNELS + ['pot'], [0] * 5, 'unknown ADC channel'),
    (CHANNELS[:3] + CHANNELS[:1], [0] * 4, 'duplicate'),
    (CHANNELS, [0, 0, 0, 40000], 'int16'),
])
def test_driver_rejects_malformed_frames(channels, counts, match):
    core = SensorDriverCore.from_parameters(SENSORS)
    with pytest.raises(ValueError, match=match):
        core.process(channels, counts)


def test_driver_mapping_and_non_strict():
    core = SensorDriverCore.from_parameters(SENSORS, {'strict_channels': False})
    _, ignored = core.process(CHANNELS + ['pot'], [0] * 5)
    assert ignored == ['pot']
    with pytest.raises(ValueError, match='mapped to both'):
        core.apply({'channels.upper_arm_gyro': 'gyro_lower_arm'})
    core.apply({'channels.base_gyro': 'gyro_base'})
    assert core.has_base_gyro


def test_driver_calibration_window():
    core = SensorDriverCore.from_parameters(SENSORS, {'calibration.samples': 20})
    with pytest.raises(ValueError, match='only 0 of 20'):
        core.calibrate()
    rng = np.random.default_rng(3)
    base = [adc.volts_to_counts(v) for v in (2.51, 2.49, 1.8, 1.4)]
    for _ in range(30):
        core.process(CHANNELS, [c + int(rng.integers(-2, 3)) for c in base])
    offsets = core.calibrate()
    assert offsets['lower_arm_gyro.offset_v'] == pytest.approx(2.51, abs=2 * adc.VOLTS_PER_COUNT)
    assert offsets['upper_arm_gyro.offset_v'] == pytest.approx(2.49, abs=2 * adc.VOLTS_PER_COUNT)
    core.process(CHANNELS, [32767] + base[1:])           # a rail restarts the window
    with pytest.raises(ValueError, match='saturated'):
        core.calibrate()


def test_driver_reset_empties_the_calibration_window():
    """A restarted io/adc source: the standstill window of the old source is dropped."""
    core = SensorDriverCore.from_parameters(SENSORS, {'calibration.samples': 20})
    base = [adc.volts_to_counts(v) for v in (2.51, 2.49, 1.8, 1.4)]
    for _ in range(30):
        core.process(CHANNELS, base)
    assert core.calibrate()
    core.reset()
    with pytest.raises(ValueError, match='only 0 of 20'):
        core.calibrate()
