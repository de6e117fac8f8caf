"""Volts -> SI for the lab's gyros and accelerometers, tilt, standstill calibration.

Thesis §5.1.3, §5.2.2; Tables 5.1 and 5.2; ERRATA 45, 46.

- Gyro (ADXRS624, Table 5.1): sensitivity 25 mV/(deg/s), zero-rate offset 2.5 V::

      rate [rad/s] = axis_sign * (V - offset_v) / sensitivity_v_per_deg_s * pi/180

- Accelerometer (MXR9500G/M, Table 5.2): 500 mV/g, zero-g offset 1.5 V, one sensing
  axis along the arm (Fig. 5.3: 0 g with the arm horizontal, 1 g pointing up)::

      specific force [m/s^2] = axis_sign * (V - zero_g_v) / sensitivity_v_per_g * g_n

  with g_n = 9.80665 m/s^2, the unit "g" of the data sheet.
- Tilt, eq. 5.2 with clipping (ERRATA 46): theta = asin(clip(f / g, -1, 1)).  The
  sensors read the *absolute* inclination of their arm: the upper arm's accelerometer
  gives theta2 + theta3 and its gyro theta2_dot + theta3_dot.  Valid quasi-statically
  (the arm's own acceleration is an error term).
- Saturation: a channel at the ADC rails (+-10 V, :func:`adc.is_at_rail`) is reported
  as saturated and its SI value is ``None``; it is never turned into a number.

Units: volts [V], rad/s, m/s^2, rad.  Scalar Python (hot path).
"""

from collections import deque
import math

from crane_estimation import adc

STANDARD_GRAVITY_M_S2 = 9.80665
"""The data sheet's unit g [m/s^2] (used for mV/g)."""

DEG_TO_RAD = math.pi / 180.0

SENSOR_KINDS = ('gyro', 'accel')

DEFAULT_CHANNELS = {
    'gyro_base': 'gyro',
    'gyro_lower_arm': 'gyro',
    'gyro_upper_arm': 'gyro',
    'accel_lower_arm': 'accel',
    'accel_upper_arm': 'accel',
}
"""Lab channel names (crane.yaml ``sensors.channels``) and the kind of each."""


def _finite(name, value):
    value = float(value)
    if not math.isfinite(value):
        raise ValueError('%s must be finite, got %r' % (name, value))
    return value


def _check_sign(axis_sign):
    axis_sign = float(axis_sign)
    if axis_sign not in (1.0, -1.0):
        raise ValueError('axis_sign must be +1 or -1, got %r' % axis_sign)
    return axis_sign


class GyroConversion:
    """Gyro output voltage -> angular rate, Table 5.1.

    :param sensitivity_v_per_deg_s: scale [V/(deg/s)], default 0.025 (Table 5.1), > 0.
    :param offset_v: zero-rate output [V], default 2.5 (Table 5.1); a standstill
        calibration may replace it.
    :param axis_sign: +1 if a positive output voltage means a positive joint rate
        (q2 > 0 raises the arm), -1 if the sensor is mounted reversed.
    """

    kind = 'gyro'

    def __init__(self, sensitivity_v_per_deg_s=0.025, offset_v=2.5, axis_sign=1.0):
        sensitivity = _finite('sensitivity_v_per_deg_s', sensitivity_v_per_deg_s)
        if sensitivity <= 0.0:
            raise ValueError('sensitivity_v_per_deg_s must be > 0, got %r' % sensitivity)
        self.sensitivity_v_per_deg_s = sensitivity
        self.offset_v = _finite('offset_v', offset_v)
        self.axis_sign = _check_sign(axis_sign)
        self._rad_s_per_v = self.axis_sign * DEG_TO_RAD / sensitivity

    def to_si(self, volts):
        """Return the angular rate [rad/s] for an output voltage [V]."""
        return (volts - self.offset_v) * self._rad_s_per_v

    def to_volts(self, rate_rad_s):
        """Return the ideal output voltage [V] for an angular rate [rad/s] (inverse)."""
        return self.offset_v + rate_rad_s / self._rad_s_per_v


class AccelerometerConversion:
    """Accelerometer output voltage -> specific force along its axis, Table 5.2.

    :param sensitivity_v_per_g: scale [V/g], default 0.5 (Table 5.2), > 0.
    :param zero_g_offset_v: output at 0 g [V], default 1.5 (Table 5.2).
    :param axis_sign: +1 if the output rises when the arm points up.
    :param g_unit_m_s2: the data sheet's g [m/s^2], default 9.80665.
    """

    kind = 'accel'

    def __init__(self, sensitivity_v_per_g=0.5, zero_g_offset_v=1.5, axis_sign=1.0,
                 g_unit_m_s2=STANDARD_GRAVITY_M_S2):
        sensitivity = _finite('sensitivity_v_per_g', sensitivity_v_per_g)
        if sensitivity <= 0.0:
            raise ValueError('sensitivity_v_per_g must be > 0, got %r' % sensitivity)
        g_unit = _finite('g_unit_m_s2', g_unit_m_s2)
        if g_unit <= 0.0:
            raise ValueError('g_unit_m_s2 must be > 0, got %r' % g_unit)
        self.sensitivity_v_per_g = sensitivity
        self.zero_g_offset_v = _finite('zero_g_offset_v', zero_g_offset_v)
        self.axis_sign = _check_sign(axis_sign)
        self.g_unit_m_s2 = g_unit
        self._m_s2_per_v = self.axis_sign * g_unit / sensitivity

    def to_si(self, volts):
        """Return the specific force [m/s^2] for an output voltage [V]."""
        return (volts - self.zero_g_offset_v) * self._m_s2_per_v

    def to_volts(self, specific_force_m_s2):
        """Return the ideal output voltage [V] for a specific force [m/s^2] (inverse)."""
        return self.zero_g_offset_v + specific_force_m_s2 / self._m_s2_per_v


def tilt_angle_rad(specific_force_m_s2, gravity_m_s2=9.81):
    """Return the accelerometer's inclination, eq. 5.2 with clipping (ERRATA 46).

    theta = asin(clip(f / g, -1, 1)): 0 with the sensing axis horizontal, +pi/2 pointing
    up.  Exact only when the arm's own acceleration is negligible.

    :param specific_force_m_s2: specific force along the sensing axis [m/s^2], finite.
    :param gravity_m_s2: local gravity [m/s^2], default 9.81 (App. A.1 ``g_num``).
    :returns: angle [rad] in [-pi/2, pi/2].
    :raises ValueError: NaN/inf input or gravity <= 0.
    """
    if not (math.isfinite(specific_force_m_s2) and gravity_m_s2 > 0.0):
        raise ValueError('tilt needs a finite specific force and gravity > 0, got %r, %r'
                         % (specific_force_m_s2, gravity_m_s2))
    ratio = specific_force_m_s2 / gravity_m_s2
    if ratio > 1.0:
        ratio = 1.0
    elif ratio < -1.0:
        ratio = -1.0
    return math.asin(ratio)


class ChannelValue:
    """One decoded channel: SI value (None when saturated), volts, saturation flag."""

    __slots__ = ('value', 'volts', 'saturated')

    def __init__(self, value, volts, saturated):
        self.value = value
        self.volts = volts
        self.saturated = saturated

    def __repr__(self):
        return 'ChannelValue(value=%r, volts=%r, saturated=%r)' % (
            self.value, self.volts, self.saturated)


class SensorDecoder:
    """ADC frame (channel names + SINT16 counts) -> per-channel SI values and flags.

    This is the core of the ``sensor_driver`` node: eq. 5.1 (adc.py), then the
    sensor's volts -> SI conversion.  Channels of the frame that have no conversion
    are ignored; configured channels missing from the frame are absent in the result.

    :param conversions: dict channel name -> GyroConversion / AccelerometerConversion.
    :param volts_per_count: ADC scale [V/count], default eq. 5.1's 20/65535.
    """

    def __init__(self, conversions, volts_per_count=adc.VOLTS_PER_COUNT):
        if not conversions:
            raise ValueError('SensorDecoder needs at least one channel conversion')
        for name, conversion in conversions.items():
            if not hasattr(conversion, 'to_si'):
                raise ValueError('conversion for channel %r has no to_si(): %r'
                                 % (name, conversion))
        self.conversions = dict(conversions)
        volts_per_count = float(volts_per_count)
        if not (math.isfinite(volts_per_count) and volts_per_count > 0.0):
            raise ValueError('volts_per_count must be finite and > 0, got %r' % volts_per_count)
        self.volts_per_count = volts_per_count

    @classmethod
    def from_parameters(cls, sensor_params):
        """Build the decoder from the ``sensors`` section of crane.yaml.

        :param sensor_params: ``load_parameters(preset)['sensors']``.
        """
        gyro = sensor_params['gyro']
        accel = sensor_params['accelerometer']
        conversions = {}
        for name in sensor_params['channels']:
            kind = DEFAULT_CHANNELS.get(name)
            sign = sensor_params.get('axis_signs', {}).get(name, 1.0)
            if kind == 'gyro':
                conversions[name] = GyroConversion(
                    gyro['sensitivity_v_per_deg_s'], gyro['offset_v'], sign)
            elif kind == 'accel':
                conversions[name] = AccelerometerConversion(
                    accel['sensitivity_v_per_g'], accel['zero_g_offset_v'], sign,
                    accel.get('g_unit_m_s2', STANDARD_GRAVITY_M_S2))
            else:
                raise ValueError('unknown sensor channel %r in crane.yaml sensors.channels'
                                 % (name,))
        adc_params = sensor_params.get('adc', {})
        volts_per_count = (float(adc_params.get('voltage_range_v', adc.VOLTAGE_RANGE_V))
                           / float(adc_params.get('counts_span', adc.COUNTS_SPAN)))
        return cls(conversions, volts_per_count)

    def decode(self, channels, counts):
        """Decode one frame.

        :param channels: channel names.
        :param counts: int16 counts, one per name.
        :returns: dict name -> ChannelValue (value None if the channel is at a rail).
        :raises ValueError: malformed frame (see :func:`adc.decode_frame`).
        """
        frame = adc.decode_frame(channels, counts, self.volts_per_count)
        result = {}
        for name, conversion in self.conversions.items():
            entry = frame.get(name)
            if entry is None:
                continue
            volts, saturated = entry
            value = None if saturated else conversion.to_si(volts)
            result[name] = ChannelValue(value, volts, saturated)
        return result


class StandstillCalibration:
    """Accumulate channel voltages while the crane stands still -> zero-rate offsets.

    Feed every decoded sample with :meth:`add`; :meth:`check_still` tells whether the
    window is long enough and shows no motion; :meth:`offsets_v` returns the mean
    voltage of each channel (for a gyro, its zero-rate offset, to replace the 2.5 V of
    Table 5.1 in :class:`GyroConversion`; for an accelerometer, only the static reading).

    Stillness test (thesis silent; chosen here): per channel, the standard deviation
    of the window is at most ``max_std_v`` and the means of its first and second half
    differ by at most ``max_drift_v`` (a slow, steady motion has a small std but shows
    up as drift of the accelerometer reading).  Defaults: gyro 25 mV std (1 deg/s) and
    12.5 mV drift (0.5 deg/s); accelerometer 50 mV std (0.1 g) and 10 mV drift (0.02 g,
    about 1.1 deg of tilt).

    :param channels: dict name -> kind ('gyro' or 'accel').
    :param min_samples: samples needed before offsets are available (default 200 =
        2 s at 100 Hz).
    :param max_samples: window length; older samples are dropped (default 1000).
    """

    DEFAULT_MAX_STD_V = {'gyro': 0.025, 'accel': 0.05}
    DEFAULT_MAX_DRIFT_V = {'gyro': 0.0125, 'accel': 0.01}

    def __init__(self, channels, min_samples=200, max_samples=1000, max_std_v=None,
                 max_drift_v=None):
        if not channels:
            raise ValueError('StandstillCalibration needs at least one channel')
        for name, kind in channels.items():
            if kind not in SENSOR_KINDS:
                raise ValueError('channel %r: kind must be one of %s, got %r'
                                 % (name, SENSOR_KINDS, kind))
        if int(min_samples) < 2 or int(max_samples) < int(min_samples):
            raise ValueError('need 2 <= min_samples <= max_samples, got %r, %r'
                             % (min_samples, max_samples))
        self.channels = dict(channels)
        self.min_samples = int(min_samples)
        self.max_samples = int(max_samples)
        self.max_std_v = dict(self.DEFAULT_MAX_STD_V, **(max_std_v or {}))
        self.max_drift_v = dict(self.DEFAULT_MAX_DRIFT_V, **(max_drift_v or {}))
        for table in (self.max_std_v, self.max_drift_v):
            for key, value in table.items():
                if not (math.isfinite(value) and value > 0.0):
                    raise ValueError('threshold for %r must be finite and > 0, got %r'
                                     % (key, value))
        self.reset()

    def reset(self):
        """Discard all samples."""
        self._samples = {name: deque(maxlen=self.max_samples) for name in self.channels}
        self._saturated = False

    @property
    def sample_count(self):
        """Return the number of complete samples in the window."""
        return min(len(samples) for samples in self._samples.values())

    def add(self, volts_by_channel, saturated=False):
        """Add one sample.

        :param volts_by_channel: dict name -> volts [V]; every calibrated channel is
            required.  A saturated sample (``saturated=True``) restarts the window.
        :raises ValueError: a channel is missing or not finite.
        """
        if saturated:
            self.reset()
            self._saturated = True
            return
        values = {}
        for name in self.channels:
            if name not in volts_by_channel:
                raise ValueError('calibration sample lacks channel %r' % (name,))
            values[name] = _finite(name, volts_by_channel[name])
        self._saturated = False
        samples = self._samples
        for name, value in values.items():
            samples[name].append(value)      # a deque of max_samples: drops the oldest

    def check_still(self):
        """Return (still, reason): whether the window shows a standstill, and why not."""
        count = self.sample_count
        if count < self.min_samples:
            return False, 'only %d of %d samples%s' % (
                count, self.min_samples, ' (window restarted: saturated input)'
                if self._saturated else '')
        for name, kind in self.channels.items():
            samples = list(self._samples[name])
            n = len(samples)
            mean = sum(samples) / n
            std = math.sqrt(sum((v - mean) ** 2 for v in samples) / (n - 1))
            if std > self.max_std_v[kind]:
                return False, '%s: std %.4f V > %.4f V' % (name, std, self.max_std_v[kind])
            half = n // 2
            drift = abs(sum(samples[half:]) / (n - half) - sum(samples[:half]) / half)
            if drift > self.max_drift_v[kind]:
                return False, '%s: drift %.4f V > %.4f V' % (
                    name, drift, self.max_drift_v[kind])
        return True, 'still'

    def offsets_v(self):
        """Return dict name -> mean voltage [V] of the window.

        :raises ValueError: the window is too short or shows motion (with the reason).
        """
        still, reason = self.check_still()
        if not still:
            raise ValueError('standstill calibration not available: %s' % reason)
        return {name: sum(samples) / len(samples) for name, samples in self._samples.items()}
