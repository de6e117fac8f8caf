"""Emulation of the lab's analogue sensors from the true motion (thesis §5.1.3, §5.2).

The plant calls :meth:`SensorEmulator.sample` once per PLC cycle (100 Hz) and
publishes the result as an ``io/adc`` frame.  Per channel:

- **Gyros** (ADXRS624, Table 5.1) on the lower and upper arm, optionally the base::

      V = offset_v + axis_sign * sens * (omega + b + n),  sens = 25 mV/(deg/s)

  omega is the *absolute* pitch rate of the arm (ERRATA 46: the upper gyro reads
  theta2_dot + theta3_dot), b a bias that starts at ``initial_bias`` and does a random
  walk (``bias_random_walk``), n white noise (``noise_std``).  The base gyro reads the
  slew rate theta1_dot.
- **Accelerometers** (MXR9500G/M, Table 5.2) at the arm mass centres (§5.1.3), one
  sensing axis along the arm (Fig. 5.3 / eq. 5.2: 0 g with the arm horizontal, +1 g
  with the arm pointing up; this is the arm's local x-axis).  They measure specific
  force including the arm's own motion::

      f = x_arm . (a_com - g_vec),   g_vec = (0, 0, -g),  x_arm = R[:, 0]
      V = zero_g_v + axis_sign * sens * (f / g_n + n),  sens = 500 mV/g

  with R the arm-to-inertial rotation and a_com the inertial CoM acceleration.
- **ADC**: each voltage is clipped to the +-10 V input range and quantised by the
  inverse of eq. 5.1, count = round(V * 65535 / 20), clipped to int16 (ERRATA 45).
  This is written here independently of ``crane_estimation.adc`` (the test suite
  checks that the two agree).

Faults: :meth:`SensorEmulator.set_fault` forces a channel to a fixed voltage (e.g.
+10 V for a shorted input) to exercise the saturation handling downstream.

Random numbers: a seeded ``numpy.random.Generator``; normals are drawn in blocks and
consumed as Python floats, so one sample costs a few microseconds.

Units: SI and radians in, int16 counts out.
"""

import math

import numpy as np

CHANNEL_NAMES = ('gyro_base', 'gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm',
                 'accel_upper_arm')
"""All lab sensor channel names (ADC frame ``channels``)."""

GYRO_CHANNELS = ('gyro_base', 'gyro_lower_arm', 'gyro_upper_arm')
ACCEL_CHANNELS = ('accel_lower_arm', 'accel_upper_arm')

ADC_RANGE_V = 10.0
"""Analogue input range +-10 V (§5.2.1)."""

ADC_COUNTS_PER_VOLT = 65535.0 / 20.0
"""Inverse of eq. 5.1 (20 V over 65535 steps)."""

STANDARD_GRAVITY_M_S2 = 9.80665
DEG = math.pi / 180.0

DEFAULTS = {
    'channels': ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm', 'accel_upper_arm'],
    'gyro': {'sensitivity_v_per_deg_s': 0.025, 'offset_v': 2.5},
    'accelerometer': {'sensitivity_v_per_g': 0.5, 'zero_g_offset_v': 1.5,
                      'g_unit_m_s2': STANDARD_GRAVITY_M_S2},
    'axis_signs': {},
    'noise': {
        'gyro_noise_std_deg_s': {'gyro_base': 0.35, 'gyro_lower_arm': 0.35,
                                 'gyro_upper_arm': 0.35},
        'gyro_initial_bias_deg_s': {'gyro_base': 0.5, 'gyro_lower_arm': 0.5,
                                    'gyro_upper_arm': 0.5},
        'gyro_bias_random_walk_deg_s_sqrt_s': {'gyro_base': 0.005, 'gyro_lower_arm': 0.005,
                                               'gyro_upper_arm': 0.005},
        'accel_noise_std_g': {'accel_lower_arm': 0.016, 'accel_upper_arm': 0.037},
    },
}
"""Fallback values, identical to crane.yaml ``sensors`` (used when no params given)."""


def with_base_gyro(params):
    """Return a copy of the parameter dict ``params`` with ``gyro_base`` in sensors.channels.

    The base gyro the thesis planned (Sec. 5.1.3: one gyro per degree of freedom; the
    lab's was defective on delivery): the plant's ``base_gyro`` parameter fits it.
    """
    out = dict(params)
    sensors = dict(out.get('sensors') or DEFAULTS)
    channels = list(sensors.get('channels', DEFAULTS['channels']))
    if 'gyro_base' not in channels:
        channels.insert(0, 'gyro_base')
    sensors['channels'] = channels
    out['sensors'] = sensors
    return out


def volts_to_counts(volts):
    """Clip to +-10 V and quantise with the inverse of eq. 5.1 (round half away from 0)."""
    if volts > ADC_RANGE_V:
        volts = ADC_RANGE_V
    elif volts < -ADC_RANGE_V:
        volts = -ADC_RANGE_V
    scaled = volts * ADC_COUNTS_PER_VOLT
    count = int(scaled + 0.5) if scaled >= 0.0 else -int(-scaled + 0.5)
    if count > 32767:
        count = 32767
    elif count < -32768:
        count = -32768
    return count


def _per_channel(table, name, key):
    try:
        value = float(table[name])
    except KeyError:
        raise ValueError('sensors.noise.%s has no entry for channel %r' % (key, name)) from None
    if not math.isfinite(value):
        raise ValueError('sensors.noise.%s.%s must be finite, got %r' % (key, name, value))
    return value


class SensorEmulator:
    """Lab sensors + ADC for one plant.

    :param sensor_params: the ``sensors`` section of crane.yaml
        (``load_parameters(preset)['sensors']``); None uses :data:`DEFAULTS`.
    :param gravity_m_s2: plant gravity [m/s^2] (crane section; App. A.1: 9.81).
    :param seed: seed of the numpy Generator (or a Generator).
    :param noise_scale: multiplies every noise std and the bias random walk (0 gives
        noise-free sensors with their biases; 1 = defaults).
    :param block_size: normals drawn per batch.
    """

    def __init__(self, sensor_params=None, gravity_m_s2=9.81, seed=0, noise_scale=1.0,
                 block_size=512):
        params = DEFAULTS if sensor_params is None else sensor_params
        channels = list(params['channels'])
        for name in channels:
            if name not in CHANNEL_NAMES:
                raise ValueError('unknown sensor channel %r (known: %s)'
                                 % (name, ', '.join(CHANNEL_NAMES)))
        for name in ('gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm',
                     'accel_upper_arm'):
            if name not in channels:
                raise ValueError('sensors.channels must include %r' % name)
        if len(set(channels)) != len(channels):
            raise ValueError('duplicate names in sensors.channels: %s' % channels)
        if not (math.isfinite(gravity_m_s2) and gravity_m_s2 > 0.0):
            raise ValueError('gravity_m_s2 must be > 0, got %r' % gravity_m_s2)
        if not (math.isfinite(noise_scale) and noise_scale >= 0.0):
            raise ValueError('noise_scale must be finite and >= 0, got %r' % noise_scale)
        self.channel_names = channels
        self.has_base_gyro = 'gyro_base' in channels
        self.gravity_m_s2 = float(gravity_m_s2)

        gyro, accel, noise = params['gyro'], params['accelerometer'], params['noise']
        signs = params.get('axis_signs') or {}
        gyro_sens_v_per_rad_s = float(gyro['sensitivity_v_per_deg_s']) / DEG
        g_unit = float(accel.get('g_unit_m_s2', STANDARD_GRAVITY_M_S2))
        accel_sens_v_per_g = float(accel['sensitivity_v_per_g'])
        if gyro_sens_v_per_rad_s <= 0.0 or accel_sens_v_per_g <= 0.0 or g_unit <= 0.0:
            raise ValueError('sensor sensitivities and g unit must be > 0')

        def sign(name):
            value = float(signs.get(name, 1.0))
            if value not in (1.0, -1.0):
                raise ValueError('axis_signs.%s must be +1 or -1, got %r' % (name, value))
            return value

        self._gyro_offset_v = float(gyro['offset_v'])
        self._gyro_gain = {n: sign(n) * gyro_sens_v_per_rad_s for n in GYRO_CHANNELS}
        self._gyro_noise = {n: noise_scale * DEG * _per_channel(
            noise['gyro_noise_std_deg_s'], n, 'gyro_noise_std_deg_s') for n in GYRO_CHANNELS
            if n in channels}
        self._gyro_rw = {n: noise_scale * DEG * _per_channel(
            noise['gyro_bias_random_walk_deg_s_sqrt_s'], n,
            'gyro_bias_random_walk_deg_s_sqrt_s') for n in GYRO_CHANNELS if n in channels}
        self._initial_bias = {n: DEG * _per_channel(
            noise['gyro_initial_bias_deg_s'], n, 'gyro_initial_bias_deg_s')
            for n in GYRO_CHANNELS if n in channels}
        for table, key in ((self._gyro_noise, 'gyro noise'), (self._gyro_rw, 'bias walk')):
            for name, value in table.items():
                if value < 0.0:
                    raise ValueError('%s std of %s must be >= 0, got %r' % (key, name, value))
        self._accel_zero_v = float(accel['zero_g_offset_v'])
        self._accel_gain = {n: sign(n) * accel_sens_v_per_g for n in ACCEL_CHANNELS}
        self._inv_g_unit = 1.0 / g_unit
        self._accel_noise = {n: noise_scale * _per_channel(
            noise['accel_noise_std_g'], n, 'accel_noise_std_g') for n in ACCEL_CHANNELS}
        for name, value in self._accel_noise.items():
            if value < 0.0:
                raise ValueError('accel noise std of %s must be >= 0, got %r' % (name, value))

        self._rng = seed if isinstance(seed, np.random.Generator) else \
            np.random.default_rng(seed)
        self._block_size = int(block_size)
        self._block = []
        self._faults = {}
        self.reset_biases()

    # ---- state ----
    def reset_biases(self):
        """Set every gyro bias back to its initial value."""
        self.gyro_bias_rad_s = dict(self._initial_bias)

    def set_fault(self, channel, volts=None):
        """Force ``channel`` to ``volts`` [V] (e.g. 10.0 = shorted high); None clears it."""
        if channel not in self.channel_names:
            raise ValueError('unknown channel %r' % (channel,))
        if volts is None:
            self._faults.pop(channel, None)
        else:
            volts = float(volts)
            if math.isnan(volts):
                raise ValueError('fault voltage must not be NaN')
            self._faults[channel] = volts

    def _normals(self):
        # 8 normals per sample: 3 gyro noise, 3 bias walk, 2 accel noise.
        if not self._block:
            self._block = self._rng.standard_normal((self._block_size, 8)).tolist()
            self._block.reverse()
        return self._block.pop()

    # ---- one sample ----
    def specific_force_m_s2(self, rotation, com_accel_m_s2):
        """Return x_arm . (a_com - g_vec) [m/s^2] for one arm (no noise).

        :param rotation: 3x3 arm-to-inertial rotation (numpy array or nested lists),
            arm x-axis along the arm.
        :param com_accel_m_s2: inertial acceleration of the arm's mass centre (3,).
        """
        return (rotation[0][0] * com_accel_m_s2[0] + rotation[1][0] * com_accel_m_s2[1]
                + rotation[2][0] * (com_accel_m_s2[2] + self.gravity_m_s2))

    def sample(self, dt_s, lower_rotation, lower_com_accel_m_s2, lower_pitch_rate_rad_s,
               upper_rotation, upper_com_accel_m_s2, upper_pitch_rate_rad_s,
               base_rate_rad_s=0.0):
        """Emulate one ADC frame.

        :param dt_s: time since the previous sample [s] (bias random walk), >= 0.
        :param lower_rotation: lower-arm rotation, arm -> inertial, 3x3.
        :param lower_com_accel_m_s2: lower-arm CoM acceleration, inertial (3,) [m/s^2].
        :param lower_pitch_rate_rad_s: theta2_dot [rad/s] (> 0 raises the arm).
        :param upper_rotation: upper-arm rotation, arm -> inertial, 3x3.
        :param upper_com_accel_m_s2: upper-arm CoM acceleration, inertial (3,) [m/s^2].
        :param upper_pitch_rate_rad_s: absolute pitch rate theta2_dot + theta3_dot [rad/s].
        :param base_rate_rad_s: theta1_dot [rad/s] (used if the base gyro is fitted).
        :returns: (channel names list, int16 counts list), in ``channel_names`` order.
        """
        if not dt_s >= 0.0:
            raise ValueError('dt_s must be >= 0, got %r' % (dt_s,))
        n = self._normals()
        sqrt_dt = math.sqrt(dt_s)
        bias = self.gyro_bias_rad_s
        rw = self._gyro_rw
        noise = self._gyro_noise
        volts = {}
        rates = (('gyro_base', base_rate_rad_s, 0), ('gyro_lower_arm', lower_pitch_rate_rad_s, 1),
                 ('gyro_upper_arm', upper_pitch_rate_rad_s, 2))
        for name, rate, i in rates:
            if name not in bias:
                continue
            b = bias[name] + rw[name] * sqrt_dt * n[3 + i]
            bias[name] = b
            volts[name] = self._gyro_offset_v + self._gyro_gain[name] * (
                rate + b + noise[name] * n[i])
        arms = (('accel_lower_arm', lower_rotation, lower_com_accel_m_s2, 6),
                ('accel_upper_arm', upper_rotation, upper_com_accel_m_s2, 7))
        for name, rotation, accel, i in arms:
            f = self.specific_force_m_s2(rotation, accel)
            volts[name] = self._accel_zero_v + self._accel_gain[name] * (
                f * self._inv_g_unit + self._accel_noise[name] * n[i])
        for name, value in self._faults.items():
            volts[name] = value
        names = self.channel_names
        return list(names), [volts_to_counts(volts[name]) for name in names]
