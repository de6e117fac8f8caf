"""ROS-free core of the ``sensor_driver`` node (thesis §5.1-5.2, eq. 5.1, Tables 5.1/5.2).

:class:`SensorDriverCore` turns an ADC frame (channel names + SINT16 counts) into, per
sensor slot, an SI value, the voltage and a status ``ok`` / ``saturated`` / ``missing``:
eq. 5.1 (ERRATA 45), then Table 5.1 (gyro) / Table 5.2 (accelerometer) via
:mod:`crane_estimation.sensors`.  A channel at an ADC rail is *saturated*: its value is
None, never a number.  The channel -> slot mapping, sensitivities, offsets, axis signs
and noise stds are parameters (sensor_driver_parameters.yaml; the calibration defaults
from crane.yaml ``sensors``, :func:`calibration_defaults`).  A rolling
:class:`~crane_estimation.sensors.StandstillCalibration` window gives the gyros' zero-rate
offsets on request (:meth:`SensorDriverCore.calibrate`).
The node only converts messages, so the in-process lab and the node graph give the
same numbers.

Sign conventions of the sensor_msgs/Imu messages the driver publishes and the estimator
reads (the IMU frames are the arm body frames of
``crane_description.crane_model.body_poses``: x along the arm, y along the joint axis,
z = x cross y; the base frame has z up): raising an arm is a rotation about -y, so
``angular_velocity.y = -pitch_rate`` (:data:`IMU_PITCH_SIGN`); a positive slew theta1
is a rotation about -z (frame 1 turns by -theta1, ERRATA 6), so ``imu/base``
``angular_velocity.z = -theta1_dot`` (:data:`IMU_SLEW_SIGN`);
``linear_acceleration.x`` = specific force along the arm.  A measured field that is
saturated or missing has ``covariance[0] = -1`` and value 0 (REP-145 "not available").

Units: SI, radians; counts [-], volts [V].
"""

from crane_common.parameter_schema import package_schema
from crane_estimation.validators import sensor_driver as check_driver_wiring
from crane_estimation import adc
from crane_estimation.sensors import (AccelerometerConversion, DEG_TO_RAD, GyroConversion,
                                      STANDARD_GRAVITY_M_S2, StandstillCalibration)

# ----------------------------------------------------------------------------- Imu fields
IMU_PITCH_SIGN = -1.0
"""Imu ``angular_velocity.y`` = IMU_PITCH_SIGN * absolute arm pitch rate (raising = -y)."""

IMU_SLEW_SIGN = -1.0
"""``imu/base`` ``angular_velocity.z`` = IMU_SLEW_SIGN * theta1_dot (ERRATA 6: -theta1 about z)."""

NOT_AVAILABLE = -1.0
"""covariance[0] of a field whose measurement is saturated or missing (REP-145)."""

UNMEASURED_AXIS_VARIANCE = 1.0e6
"""Covariance diagonal of the axes the single-axis sensors do not measure [SI^2]."""


# ----------------------------------------------------------------------------- slots
SLOTS = ('base_gyro', 'lower_arm_gyro', 'upper_arm_gyro', 'lower_arm_accel',
         'upper_arm_accel')
"""Sensor slots of the lab; ``channels.<slot>`` names the ADC channel wired to each."""

SLOT_KIND = {'base_gyro': 'gyro', 'lower_arm_gyro': 'gyro', 'upper_arm_gyro': 'gyro',
             'lower_arm_accel': 'accel', 'upper_arm_accel': 'accel'}

SLOT_STANDARD_CHANNEL = {'base_gyro': 'gyro_base', 'lower_arm_gyro': 'gyro_lower_arm',
                         'upper_arm_gyro': 'gyro_upper_arm',
                         'lower_arm_accel': 'accel_lower_arm',
                         'upper_arm_accel': 'accel_upper_arm'}
"""crane.yaml / plant channel name of each slot (its sensor parameters are keyed by it)."""

OK, SATURATED, MISSING = 'ok', 'saturated', 'missing'

MODEL_PARAMETERS = ('preset', 'crane_parameters')
"""The node parameters that select the crane model; the others are the driver's settings."""

CRANE_YAML_DRIVER_KEYS = ('sensitivity_v_per_deg_s', 'offset_v', 'sensitivity_v_per_g',
                          'zero_g_offset_v', 'axis_sign', 'noise_std_rad_s', 'noise_std_m_s2')
"""Per-slot parameter suffixes whose start-up defaults are crane.yaml ``sensors``."""


def driver_schema():
    """Return the node's parameter schema (sensor_driver_parameters.yaml)."""
    return package_schema('crane_estimation', 'sensor_driver')


def calibration_defaults(sensor_params):
    """Return the per-slot calibration defaults of crane.yaml ``sensors`` (name -> value).

    Sensitivities, offsets, axis signs and noise stds are physical constants of the
    sensors (Tables 5.1, 5.2), written once in crane.yaml: the node declares its
    calibration parameters with these defaults (the schema's defaults are the lab
    preset's values, checked equal by test_sensor_driver_core).
    """
    gyro, accel = sensor_params['gyro'], sensor_params['accelerometer']
    signs = sensor_params.get('axis_signs') or {}
    noise = sensor_params.get('noise') or {}
    gyro_noise = noise.get('gyro_noise_std_deg_s') or {}
    accel_noise = noise.get('accel_noise_std_g') or {}
    g_unit = float(accel.get('g_unit_m_s2', STANDARD_GRAVITY_M_S2))
    values = {}
    for slot in SLOTS:
        channel = SLOT_STANDARD_CHANNEL[slot]
        sign = float(signs.get(channel, 1.0))
        if SLOT_KIND[slot] == 'gyro':
            values[slot + '.sensitivity_v_per_deg_s'] = float(gyro['sensitivity_v_per_deg_s'])
            values[slot + '.offset_v'] = float(gyro['offset_v'])
            values[slot + '.axis_sign'] = sign
            values[slot + '.noise_std_rad_s'] = float(gyro_noise.get(channel, 0.35)) * DEG_TO_RAD
        else:
            values[slot + '.sensitivity_v_per_g'] = float(accel['sensitivity_v_per_g'])
            values[slot + '.zero_g_offset_v'] = float(accel['zero_g_offset_v'])
            values[slot + '.axis_sign'] = sign
            values[slot + '.noise_std_m_s2'] = float(accel_noise.get(channel, 0.016)) * g_unit
    return values


def driver_defaults(sensor_params=None):
    """Return the driver settings' defaults (name -> value), without the model parameters.

    The schema's defaults; with ``sensor_params`` (``load_parameters(preset)['sensors']``)
    the calibration from it (:func:`calibration_defaults`).
    """
    values = {name: value for name, value in driver_schema().defaults().items()
              if name not in MODEL_PARAMETERS}
    if sensor_params is not None:
        values.update(calibration_defaults(sensor_params))
    return values


class SlotReading:
    """One sensor slot of one frame: ``value`` (SI, None unless ok), ``volts``, ``status``."""

    __slots__ = ('value', 'volts', 'status')

    def __init__(self, value, volts, status):
        self.value = value
        self.volts = volts
        self.status = status

    def __repr__(self):
        return 'SlotReading(value=%r, volts=%r, status=%r)' % (self.value, self.volts,
                                                               self.status)


class SensorDriverCore:
    """ADC frame -> per-slot SI readings (the sensor_driver's core).

    Gyro slots give the pitch (arms) or slew (base) rate in joint sign [rad/s],
    accelerometer slots the specific force along the arm [m/s^2] (Tables 5.1, 5.2).

    :param values: parameter dict as :func:`driver_defaults` returns (all keys).
    :param g_unit_m_s2: the data sheet's g [m/s^2] (crane.yaml accelerometer.g_unit_m_s2).
    :param volts_per_count: ADC scale [V/count] (eq. 5.1: 20/65535).
    """

    def __init__(self, values, g_unit_m_s2=STANDARD_GRAVITY_M_S2,
                 volts_per_count=adc.VOLTS_PER_COUNT):
        self.g_unit_m_s2 = float(g_unit_m_s2)
        self.volts_per_count = float(volts_per_count)
        self.values = dict(values)
        reason = check_driver_wiring(self.values)
        if reason is not None:
            raise ValueError(reason)
        self._build()

    @classmethod
    def from_parameters(cls, sensor_params=None, overrides=None):
        """Build from crane.yaml ``sensors`` (None: the schema's Tables 5.1/5.2) plus overrides."""
        sp = sensor_params or {}
        values = driver_defaults(sensor_params)
        values.update(overrides or {})
        adc_params = sp.get('adc') or {}
        volts_per_count = (float(adc_params.get('voltage_range_v', adc.VOLTAGE_RANGE_V))
                           / float(adc_params.get('counts_span', adc.COUNTS_SPAN)))
        g_unit = (sp.get('accelerometer') or {}).get('g_unit_m_s2', STANDARD_GRAVITY_M_S2)
        return cls(values, g_unit, volts_per_count)

    def _build(self):
        v = self.values
        self.conversions = {}
        self.channel_of = {}
        for slot in SLOTS:
            channel = v['channels.' + slot]
            if not channel:
                continue
            if SLOT_KIND[slot] == 'gyro':
                conversion = GyroConversion(v[slot + '.sensitivity_v_per_deg_s'],
                                            v[slot + '.offset_v'], v[slot + '.axis_sign'])
            else:
                conversion = AccelerometerConversion(
                    v[slot + '.sensitivity_v_per_g'], v[slot + '.zero_g_offset_v'],
                    v[slot + '.axis_sign'], self.g_unit_m_s2)
            self.conversions[slot] = conversion
            self.channel_of[slot] = channel
        self.slot_of = {channel: slot for slot, channel in self.channel_of.items()}
        self.strict_channels = bool(v['strict_channels'])
        kinds = {channel: SLOT_KIND[slot] for slot, channel in self.channel_of.items()}
        self.calibration = StandstillCalibration(
            kinds, min_samples=int(v['calibration.samples']),
            max_samples=int(v['calibration.samples'])) if kinds else None

    @property
    def has_base_gyro(self):
        """Return True if a channel is wired to the base gyro."""
        return 'base_gyro' in self.conversions

    def noise_variance(self, slot):
        """Return the configured noise variance of ``slot`` [(rad/s)^2 or (m/s^2)^2]."""
        key = '.noise_std_rad_s' if SLOT_KIND[slot] == 'gyro' else '.noise_std_m_s2'
        return self.values[slot + key] ** 2

    def apply(self, changed):
        """Take new parameter values.

        The converters are stateless; the calibration window restarts only when the
        wiring or the window length changes.
        :raises ValueError: inconsistent mapping (the old values stay).
        """
        merged = dict(self.values)
        merged.update(changed)
        reason = check_driver_wiring(merged)
        if reason is not None:
            raise ValueError(reason)
        old_calibration, old_values = self.calibration, self.values
        self.values = merged
        try:
            self._build()
        except ValueError:
            self.values = old_values
            self._build()
            raise
        structural = any(k.startswith('channels.') or k == 'calibration.samples'
                         for k in changed)
        if not structural and old_calibration is not None:
            self.calibration = old_calibration

    def process(self, channels, counts):
        """Decode one frame.

        :param channels: channel names (AdcFrame.channels).
        :param counts: int16 counts, one per name.
        :returns: (readings: dict slot -> SlotReading for every wired slot, ignored:
            list of unknown channel names ignored because strict_channels is false).
        :raises ValueError: length mismatch, duplicate names, counts outside int16, or
            (strict_channels) a channel that no ``channels.*`` parameter names.
        """
        frame = adc.decode_frame(list(channels), list(counts), self.volts_per_count)
        unknown = [name for name in frame if name not in self.slot_of]
        if unknown and self.strict_channels:
            raise ValueError('unknown ADC channel(s) %s (wired: %s; set channels.* or '
                             'strict_channels:=false)' % (
                                 ', '.join(unknown), ', '.join(sorted(self.slot_of)) or '-'))
        readings = {}
        calibration_volts = {}
        complete = True
        for slot, conversion in self.conversions.items():
            entry = frame.get(self.channel_of[slot])
            if entry is None:
                readings[slot] = SlotReading(None, None, MISSING)
                complete = False
                continue
            volts, at_rail = entry
            if at_rail:
                readings[slot] = SlotReading(None, volts, SATURATED)
                complete = False
            else:
                readings[slot] = SlotReading(conversion.to_si(volts), volts, OK)
                calibration_volts[self.channel_of[slot]] = volts
        if self.calibration is not None:
            if complete:
                self.calibration.add(calibration_volts)
            else:
                self.calibration.add({}, saturated=True)
        return readings, unknown

    def reset(self):
        """Forget what depends on the source's time base: the standstill window.

        Called when the io/adc source restarted (:mod:`crane_common.stamps`): the
        window's samples belong to the old source.  The conversions are stateless.
        """
        if self.calibration is not None:
            self.calibration.reset()

    def calibrate(self):
        """Return the gyros' zero-rate offsets from the standstill window.

        :returns: dict parameter name (``<slot>.offset_v``) -> mean voltage [V].
        :raises ValueError: no gyro wired, window too short, or motion (with the reason).
        """
        gyros = [slot for slot in self.conversions if SLOT_KIND[slot] == 'gyro']
        if not gyros or self.calibration is None:
            raise ValueError('no gyro channel is wired (channels.*_gyro)')
        offsets = self.calibration.offsets_v()
        return {slot + '.offset_v': offsets[self.channel_of[slot]] for slot in gyros}

    @staticmethod
    def arm_sample(readings, arm):
        """Return (gyro rate [rad/s] or None, specific force [m/s^2] or None) of ``arm``."""
        gyro = readings.get(arm + '_gyro')
        accel = readings.get(arm + '_accel')
        return (gyro.value if gyro is not None else None,
                accel.value if accel is not None else None)
