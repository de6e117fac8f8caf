"""ROS-free cores of the ``sensor_driver`` and ``estimator`` nodes (thesis §5.1-5.2, §6.1).

The nodes only convert messages; everything that changes an output number is here,
so the in-process lab (scenario runner, :mod:`crane_estimation.plot_filters`) and the
node graph give the same numbers.

:class:`SensorDriverCore` (``sensor_driver``)
    ADC frame (channel names + SINT16 counts) -> per sensor slot an SI value, the
    voltage and a status ``ok`` / ``saturated`` / ``missing``.  Eq. 5.1 (ERRATA 45)
    then Table 5.1 (gyro) / Table 5.2 (accelerometer) via :mod:`crane_estimation.sensors`.
    A channel at an ADC rail is *saturated*: its value is None, never a number.  The
    channel -> slot mapping, sensitivities, offsets, axis signs and noise stds are
    parameters (:func:`driver_parameter_specs`, defaults from crane.yaml ``sensors``).
    A rolling :class:`~crane_estimation.sensors.StandstillCalibration` window gives the
    gyros' zero-rate offsets on request (:meth:`SensorDriverCore.calibrate`).

:class:`EstimatorCore` (``estimator``)
    Wraps :class:`~crane_estimation.joint_estimator.JointEstimator` (low-pass eq. 5.5,
    tilt eq. 5.2, Kalman eqs. 5.6-5.15; ERRATA 46-48), maps the estimator parameters
    onto it (runtime changes keep the filter state), pairs the per-arm samples of one
    stamp (:meth:`EstimatorCore.add`), and decides which joints are valid and why not.

Sign conventions of the sensor_msgs/Imu messages between the two nodes (the IMU
frames are the arm body frames of ``crane_description.crane_model.body_poses``: x
along the arm, y along the joint axis, z = x cross y; the base frame has z up):
raising an arm is a rotation about -y, so ``angular_velocity.y = -pitch_rate``
(:data:`IMU_PITCH_SIGN`); a positive slew theta1 is a rotation about -z (frame 1
turns by -theta1, ERRATA 6), so ``imu/base`` ``angular_velocity.z = -theta1_dot``
(:data:`IMU_SLEW_SIGN`); ``linear_acceleration.x`` = specific force along the arm.
A measured field that is saturated or missing has ``covariance[0] = -1`` and value 0
(REP-145 "not available").

Units: SI, radians; counts [-], volts [V].
"""

import math

from crane_common.ros_params import ParameterSpec
from crane_common.stamps import (classify_stamp, DEFAULT_RESTART_TOLERANCE_S, NANOSECONDS,
                                 RESTART, restart_tolerance_spec)
from crane_estimation import adc
from crane_estimation.joint_estimator import (DEFAULT_SENSOR_TIMEOUT_S, JointEstimator,
                                              KALMAN_GYRO_INPUTS)
from crane_estimation.kalman import BACKENDS, DEFAULT_Q_RAD2, DEFAULT_R_RAD2
from crane_estimation.sensors import (AccelerometerConversion, DEG_TO_RAD, GyroConversion,
                                      STANDARD_GRAVITY_M_S2, StandstillCalibration)

# ----------------------------------------------------------------------------- conventions
IMU_PITCH_SIGN = -1.0
"""Imu ``angular_velocity.y`` = IMU_PITCH_SIGN * absolute arm pitch rate (raising = -y)."""

IMU_SLEW_SIGN = -1.0
"""``imu/base`` ``angular_velocity.z`` = IMU_SLEW_SIGN * theta1_dot (ERRATA 6: -theta1 about z)."""

NOT_AVAILABLE = -1.0
"""covariance[0] of a field whose measurement is saturated or missing (REP-145)."""

UNMEASURED_AXIS_VARIANCE = 1.0e6
"""Covariance diagonal of the axes the single-axis sensors do not measure [SI^2]."""

ARMS = ('lower_arm', 'upper_arm')
PARTS = ('lower_arm', 'upper_arm', 'base')
"""Imu streams of one sample: imu/lower_arm, imu/upper_arm, imu/base."""

# ----------------------------------------------------------------------------- sensor driver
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

DEFAULT_CHANNEL_MAP = {'base_gyro': '', 'lower_arm_gyro': 'gyro_lower_arm',
                       'upper_arm_gyro': 'gyro_upper_arm',
                       'lower_arm_accel': 'accel_lower_arm',
                       'upper_arm_accel': 'accel_upper_arm'}
"""Code default of ``channels.*``: the lab wiring; '' = not fitted (base gyro, §5.1.3)."""

DEFAULT_FRAME_IDS = {'base': 'base_imu', 'lower_arm': 'lower_arm_imu',
                     'upper_arm': 'upper_arm_imu'}

DEFAULT_CALIBRATION_SAMPLES = 200
"""Standstill window [samples]: 2 s at the 100 Hz PLC cycle (StandstillCalibration default)."""

OK, SATURATED, MISSING = 'ok', 'saturated', 'missing'

_FALLBACK_SENSORS = {
    'gyro': {'sensitivity_v_per_deg_s': 0.025, 'offset_v': 2.5},
    'accelerometer': {'sensitivity_v_per_g': 0.5, 'zero_g_offset_v': 1.5,
                      'g_unit_m_s2': STANDARD_GRAVITY_M_S2},
    'axis_signs': {},
    'noise': {'gyro_noise_std_deg_s': {}, 'accel_noise_std_g': {}},
}
"""Tables 5.1/5.2 (used only when no crane.yaml ``sensors`` section is given)."""


def _check_sign(value):
    if value not in (1.0, -1.0):
        return 'axis_sign must be +1.0 or -1.0, got %r' % (value,)
    return None


def _check_nonempty(value):
    if not value:
        return 'frame_id must not be empty'
    return None


def _sensor_section(sensor_params):
    return _FALLBACK_SENSORS if sensor_params is None else sensor_params


def driver_defaults(sensor_params=None):
    """Return the sensor_driver parameter defaults (name -> value).

    Wiring, frames and the calibration window are code defaults; sensitivities, offsets,
    axis signs and noise stds come from crane.yaml ``sensors`` (Tables 5.1, 5.2; the
    physical constants live only there).

    :param sensor_params: ``load_parameters(preset)['sensors']`` (None: Tables 5.1/5.2).
    """
    sp = _sensor_section(sensor_params)
    gyro, accel = sp['gyro'], sp['accelerometer']
    signs = sp.get('axis_signs') or {}
    noise = sp.get('noise') or {}
    gyro_noise = noise.get('gyro_noise_std_deg_s') or {}
    accel_noise = noise.get('accel_noise_std_g') or {}
    g_unit = float(accel.get('g_unit_m_s2', STANDARD_GRAVITY_M_S2))
    values = {'channels.' + slot: DEFAULT_CHANNEL_MAP[slot] for slot in SLOTS}
    values['strict_channels'] = True
    for arm, frame in DEFAULT_FRAME_IDS.items():
        values['frame_id.' + arm] = frame
    values['calibration.samples'] = DEFAULT_CALIBRATION_SAMPLES
    values['restart_tolerance'] = DEFAULT_RESTART_TOLERANCE_S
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


CRANE_YAML_DRIVER_KEYS = ('sensitivity_v_per_deg_s', 'offset_v', 'sensitivity_v_per_g',
                          'zero_g_offset_v', 'axis_sign', 'noise_std_rad_s', 'noise_std_m_s2')
"""Driver parameter suffixes whose defaults come from crane.yaml (not in sensor_driver.yaml)."""


def driver_parameter_specs(sensor_params=None):
    """Return the ParameterSpec list of the sensor_driver (without preset/crane_parameters)."""
    d = driver_defaults(sensor_params)
    specs = []
    for slot in SLOTS:
        specs.append(ParameterSpec(
            'channels.' + slot, d['channels.' + slot],
            'ADC channel name (AdcFrame.channels) wired to the %s; empty = not fitted [-]'
            % slot.replace('_', ' ')))
    specs += [
        ParameterSpec('strict_channels', d['strict_channels'],
                      'true: reject an io/adc frame holding a channel no channels.* names; '
                      'false: ignore such channels [bool]'),
        ParameterSpec('calibration.samples', d['calibration.samples'],
                      'standstill window of sensor_driver/calibrate [samples]', 10, 100000),
        restart_tolerance_spec(d['restart_tolerance'], 'io/adc'),
    ]
    for arm in ('base', 'lower_arm', 'upper_arm'):
        specs.append(ParameterSpec('frame_id.' + arm, d['frame_id.' + arm],
                                   'frame_id of imu/%s [-]' % arm, check=_check_nonempty))
    for slot in SLOTS:
        label = slot.replace('_', ' ')
        if SLOT_KIND[slot] == 'gyro':
            specs += [
                ParameterSpec(slot + '.sensitivity_v_per_deg_s',
                              d[slot + '.sensitivity_v_per_deg_s'],
                              '%s sensitivity (Table 5.1) [V/(deg/s)]' % label, 1e-6, 100.0),
                ParameterSpec(slot + '.offset_v', d[slot + '.offset_v'],
                              '%s zero-rate output (Table 5.1; set by calibrate) [V]' % label,
                              -10.0, 10.0),
                ParameterSpec(slot + '.axis_sign', d[slot + '.axis_sign'],
                              '%s mounting sign: +1 = positive volts for a raising arm '
                              '(base: positive theta1_dot) [-]' % label, check=_check_sign),
                ParameterSpec(slot + '.noise_std_rad_s', d[slot + '.noise_std_rad_s'],
                              '%s white-noise std for the Imu covariance [rad/s]' % label,
                              0.0, 10.0),
            ]
        else:
            specs += [
                ParameterSpec(slot + '.sensitivity_v_per_g', d[slot + '.sensitivity_v_per_g'],
                              '%s sensitivity (Table 5.2) [V/g]' % label, 1e-6, 100.0),
                ParameterSpec(slot + '.zero_g_offset_v', d[slot + '.zero_g_offset_v'],
                              '%s output at 0 g (Table 5.2) [V]' % label, -10.0, 10.0),
                ParameterSpec(slot + '.axis_sign', d[slot + '.axis_sign'],
                              '%s mounting sign: +1 = output rises when the arm points up [-]'
                              % label, check=_check_sign),
                ParameterSpec(slot + '.noise_std_m_s2', d[slot + '.noise_std_m_s2'],
                              '%s white-noise std for the Imu covariance [m/s^2]' % label,
                              0.0, 100.0),
            ]
    return specs


def check_driver_parameters(values):
    """Return a reason if the channel mapping is inconsistent (two slots, one channel)."""
    used = {}
    for slot in SLOTS:
        channel = values['channels.' + slot]
        if not channel:
            continue
        if channel in used:
            return 'ADC channel %r is mapped to both %s and %s' % (channel, used[channel], slot)
        used[channel] = slot
    return None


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
        reason = check_driver_parameters(self.values)
        if reason is not None:
            raise ValueError(reason)
        self._build()

    @classmethod
    def from_parameters(cls, sensor_params=None, overrides=None):
        """Build from crane.yaml ``sensors`` (None: Tables 5.1/5.2) plus parameter overrides."""
        sp = _sensor_section(sensor_params)
        values = driver_defaults(sensor_params)
        values.update(overrides or {})
        adc_params = sp.get('adc') or {}
        volts_per_count = (float(adc_params.get('voltage_range_v', adc.VOLTAGE_RANGE_V))
                           / float(adc_params.get('counts_span', adc.COUNTS_SPAN)))
        return cls(values, sp['accelerometer'].get('g_unit_m_s2', STANDARD_GRAVITY_M_S2),
                   volts_per_count)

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
        reason = check_driver_parameters(merged)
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


# ----------------------------------------------------------------------------- estimator
LAB_RATE_TAU_S = 0.02
"""Default rate-output low-pass tau [s] (departure from Table 6.1, see ESTIMATOR_DEFAULTS)."""

LAB_INITIAL_COVARIANCE = [DEFAULT_R_RAD2, (2.0 * DEG_TO_RAD) ** 2]
"""Default P0 diagonal [rad^2, (rad/s)^2]: the angle is set from one tilt sample (variance R,
Table 6.2), the bias is within about 2 deg/s (Fig. 6.1: 0.5 deg/s)."""

ESTIMATOR_DEFAULTS = {
    'lowpass_gain': 1.0,
    'lower_arm.tau': 0.1,
    'upper_arm.tau': 0.1,
    'base.tau': 0.1,
    'lower_arm.rate_tau': LAB_RATE_TAU_S,
    'upper_arm.rate_tau': LAB_RATE_TAU_S,
    'tilt_gate_rate': 0.5,
    'missing_gyro_rate_std': 5.0,
    'max_gyro_bias': 5.0 * DEG_TO_RAD,
    'max_angular_rate': 10.0,
    'max_specific_force': 250.0,
    'lower_arm.measurement_variance': DEFAULT_R_RAD2,
    'upper_arm.measurement_variance': DEFAULT_R_RAD2,
    'lower_arm.process_noise': list(DEFAULT_Q_RAD2),
    'upper_arm.process_noise': list(DEFAULT_Q_RAD2),
    'initial_covariance': list(LAB_INITIAL_COVARIANCE),
    'kalman_gyro_input': 'raw',
    'kalman_backend': 'scalar',
    'sensor_timeout': DEFAULT_SENSOR_TIMEOUT_S,
    'sync_tolerance': 0.05,
    'min_sample_interval': 0.005,
    'future_stamp_tolerance': 0.1,
    'warmup': 0.5,
    'restart_tolerance': DEFAULT_RESTART_TOLERANCE_S,
    'base.gyro_bias': 0.0,
    'base.initial_angle': 0.0,
}
"""Estimator parameter defaults: Table 6.1 (tau, K) and 6.2 (R, Q in rad^2, ERRATA 48), with
four departures for closed-loop use (the controller feeds back theta and theta_dot):

* ``kalman_gyro_input: raw`` and ``<arm>.rate_tau: 0.02`` s (Table 6.1 / the reference:
  the low-pass output feeds the Kalman filter and is the published rate, tau = 0.1 s).
  tau = 0.1 s puts a 10 rad/s lag into *both* fed-back signals (the Kalman angle
  integrates the low-pass output): per joint the loop becomes tau s^3 + s^2 + kd s + kp,
  unstable for kd < tau kp, which the lab's upper arm (kd 125, kp 2500 1/s^2) was
  (measured in-process: sine RMS 16.7 deg, currents at 7 A); even the lower arm rings
  (damping 0.12).  The raw rate drives the prediction (no angle lag) and the rate is a
  short low-pass (8 Hz) of the raw gyro minus the bias; the Table 6.1 low-pass (tau) is
  still computed (estimator/state, Fig. 6.1 comparison) but feeds nothing by default.
* ``initial_covariance: [R, (2 deg/s)^2]`` (reference: I): the angle is initialised from
  one tilt sample, so its variance is R, not 1 rad^2; with P0 = I the next noisy tilts
  move the angle by degrees per sample and the bias estimate swings by tens of deg/s in
  the first 0.5 s, which a closed loop turns into 7 A kicks (the upper arm then bangs
  between its end stops).
* ``tilt_gate_rate: 0.5`` rad/s (29 deg/s, above every scenario's reference rate) and
  ``missing_gyro_rate_std: 5`` rad/s (the +-300 deg/s rail): eq. 5.2 is quasi-static
  (ERRATA 46); see crane_estimation.joint_estimator.
* ``max_gyro_bias: 5 deg/s`` (thesis: unbounded): the bias estimate is projected onto
  +-5 deg/s, ten times the bias of Fig. 6.1; a violent start-up otherwise put 45 deg/s
  into it and froze the estimate of a moving arm (crane_estimation.joint_estimator).

Thesis filter (Tables 6.1/6.2 as the reference reads them): ``kalman_gyro_input: lowpass``,
``<arm>.rate_tau: 0``, ``initial_covariance: [1, 1]``, ``tilt_gate_rate: 0``,
``missing_gyro_rate_std: 0``, ``max_gyro_bias: 0``.
"""


def _check_choice(name, choices):
    def check(value):
        if value not in choices:
            return '%s must be one of %s, got %r' % (name, '|'.join(choices), value)
        return None
    return check


def _check_positive(name):
    def check(value):
        if not value > 0.0:
            return '%s must be > 0, got %r' % (name, value)
        return None
    return check


def _check_vector(name, length, low, strictly=False):
    """Return a check of a float array, element-wise.

    rclpy hands double arrays over as array.array, which ParameterSpec's own
    range/length checks do not see.
    """
    def check(value):
        values = list(value)
        if len(values) != length:
            return '%s needs %d elements, got %d' % (name, length, len(values))
        for element in values:
            if not math.isfinite(element):
                return '%s elements must be finite, got %r' % (name, values)
            if element < low or (strictly and element == low):
                return '%s elements must be %s %g, got %r' % (
                    name, '>' if strictly else '>=', low, values)
        return None
    return check


def estimator_parameter_specs():
    """Return the ParameterSpec list of the estimator (without preset/crane_parameters)."""
    d = ESTIMATOR_DEFAULTS
    specs = [ParameterSpec('lowpass_gain', d['lowpass_gain'],
                           'low-pass passband gain K of every gyro (eq. 5.5, Table 6.1) [-]',
                           0.0, 100.0)]
    for arm, label in (('lower_arm', 'lower-arm gyro (Gyro 1)'),
                       ('upper_arm', 'upper-arm gyro (Gyro 2)'), ('base', 'base gyro')):
        specs.append(ParameterSpec(arm + '.tau', d[arm + '.tau'],
                                   'low-pass time constant of the %s (eq. 5.5, Table 6.1, '
                                   'ERRATA 47: 0.1 s = 1.59 Hz) [s]' % label, 0.0, 100.0,
                                   check=_check_positive(arm + '.tau')))
    for arm in ARMS:
        specs.append(ParameterSpec(
            arm + '.rate_tau', d[arm + '.rate_tau'],
            'time constant of a separate low-pass (eq. 5.5) of the raw %s gyro for the '
            'published rate (rate = that - bias); 0 = the rate is the Kalman-input low-pass '
            '(tau) - bias, as Fig. 6.1 [s]' % arm.replace('_', ' '), 0.0, 100.0))
    specs += [
        ParameterSpec('tilt_gate_rate', d['tilt_gate_rate'],
                      'skip the accelerometer-tilt update while |raw gyro rate| exceeds this or '
                      'the gyro sample is saturated (eq. 5.2 is quasi-static, ERRATA 46); '
                      '0 = never skip [rad/s]', 0.0, 100.0),
        ParameterSpec('missing_gyro_rate_std', d['missing_gyro_rate_std'],
                      'angle process noise std while a gyro sample is missing or saturated: '
                      'P00 += (std dt)^2 per sample; 0 = none [rad/s]', 0.0, 1000.0),
        ParameterSpec('max_gyro_bias', d['max_gyro_bias'],
                      'the gyro-bias estimate of each arm is clipped to +-this after every '
                      'step (Fig. 6.1 bias: 0.5 deg/s); 0 = unbounded [rad/s]', 0.0, 10.0),
        ParameterSpec('max_angular_rate', d['max_angular_rate'],
                      'an imu angular rate beyond +-this is no reading of the gyros and the '
                      'sample is rejected (ADXRS624 at 25 mV/(deg/s) on the +-10 V ADC: '
                      '-500..+300 deg/s, Table 5.1) [rad/s]', 0.0, 1000.0,
                      check=_check_positive('max_angular_rate')),
        ParameterSpec('max_specific_force', d['max_specific_force'],
                      'an imu specific force beyond +-this is no reading of the '
                      'accelerometers and the sample is rejected (MXR9500G/M at 500 mV/g '
                      'on the +-10 V ADC: -23..+17 g, Table 5.2) [m/s^2]', 0.0, 1.0e4,
                      check=_check_positive('max_specific_force')),
    ]
    for arm in ARMS:
        specs += [
            ParameterSpec(arm + '.measurement_variance', d[arm + '.measurement_variance'],
                          'Kalman R of the %s accelerometer tilt (Table 6.2: 5 deg^2) [rad^2]'
                          % arm.replace('_', ' '), 0.0, 100.0,
                          check=_check_positive(arm + '.measurement_variance')),
            ParameterSpec(arm + '.process_noise', list(d[arm + '.process_noise']),
                          'Kalman Q diagonal [angle, bias] of the %s, times dt (eq. 5.10, '
                          'Table 6.2) [rad^2/s, (rad/s)^2/s]' % arm.replace('_', ' '),
                          0.0, 100.0, length=2,
                          check=_check_vector(arm + '.process_noise', 2, 0.0)),
        ]
    specs += [
        ParameterSpec('initial_covariance', list(d['initial_covariance']),
                      'Kalman P0 diagonal [angle, bias], applied at (re)initialisation '
                      '[rad^2, (rad/s)^2]', 0.0, 1.0e6, length=2,
                      check=_check_vector('initial_covariance', 2, 0.0)),
        ParameterSpec('kalman_gyro_input', d['kalman_gyro_input'],
                      "gyro signal driving the Kalman prediction: 'lowpass' | 'raw' [-]",
                      check=_check_choice('kalman_gyro_input', KALMAN_GYRO_INPUTS)),
        ParameterSpec('kalman_backend', d['kalman_backend'],
                      "Kalman implementation: 'filterpy' | 'scalar' (same equations); "
                      'changing it re-initialises the filters [-]',
                      check=_check_choice('kalman_backend', BACKENDS)),
        ParameterSpec('sensor_timeout', d['sensor_timeout'],
                      'a sensor without a valid sample for longer than this makes its joint '
                      'invalid (joint_states then omit it) [s]', 0.0, 3600.0,
                      check=_check_positive('sensor_timeout')),
        ParameterSpec('warmup', d['warmup'],
                      'after start and estimator/reset the arm joints are withheld from '
                      'joint_states for this long while the filters converge [s]', 0.0, 60.0),
        restart_tolerance_spec(d['restart_tolerance'], 'imu/*'),
        ParameterSpec('sync_tolerance', d['sync_tolerance'],
                      'wait this long (node clock) for the other arm sample of a stamp '
                      'before treating it as missing [s]', 0.0, 10.0,
                      check=_check_positive('sync_tolerance')),
        ParameterSpec('min_sample_interval', d['min_sample_interval'],
                      'a sample stamped closer than this to the last accepted sample of '
                      'its stream, or with a new stamp this close to the newest of another '
                      'stream (the streams of one ADC frame share its stamp), is rejected '
                      '(counted as too_frequent): a 100 Hz stream never has two samples 2 ms '
                      'apart, a flood of forged ones has; 0 = off [s]', 0.0, 1.0),
        ParameterSpec('future_stamp_tolerance', d['future_stamp_tolerance'],
                      'an imu sample stamped further ahead of the node clock is rejected: '
                      'one accepted sample from the future makes every real (older) sample '
                      'late, and joint_states stop, until time passes it; at most the '
                      "controller's state_timeout, so such a sample cannot blind the loop "
                      'for longer [s]', 0.0, 3600.0,
                      check=_check_positive('future_stamp_tolerance')),
        ParameterSpec('base.gyro_bias', d['base.gyro_bias'],
                      'base gyro bias subtracted before integration (standstill '
                      'calibration) [rad/s]', -10.0, 10.0),
        ParameterSpec('base.initial_angle', d['base.initial_angle'],
                      'theta1 at start and after estimator/reset [rad]', -math.pi, math.pi),
    ]
    return specs


_SPECS_BY_NAME = {}


def _estimator_specs_by_name():
    if not _SPECS_BY_NAME:
        _SPECS_BY_NAME.update({spec.name: spec for spec in estimator_parameter_specs()})
    return _SPECS_BY_NAME


class EstimatorOutput:
    """One processed sample of :class:`EstimatorCore`.

    ``t_s``, ``stamp_ns``, ``estimate`` (JointEstimate), ``names`` / ``positions`` /
    ``velocities`` of the *valid* joints only (what joint_states carry), ``invalid``
    (dict joint name -> reason), ``missing`` (Imu parts absent from this sample).
    """

    __slots__ = ('t_s', 'stamp_ns', 'estimate', 'names', 'positions', 'velocities',
                 'invalid', 'missing')

    def __init__(self, t_s, stamp_ns, estimate, names, positions, velocities, invalid,
                 missing):
        self.t_s = t_s
        self.stamp_ns = stamp_ns
        self.estimate = estimate
        self.names = names
        self.positions = positions
        self.velocities = velocities
        self.invalid = invalid
        self.missing = missing


class _Group:
    __slots__ = ('stamp_ns', 'parts', 'arrival_s')

    def __init__(self, stamp_ns, arrival_s):
        self.stamp_ns = stamp_ns
        self.parts = {}
        self.arrival_s = arrival_s


MAX_PENDING_GROUPS = 50
"""Pending stamps kept while waiting for a partner sample (older ones are flushed)."""


class EstimatorCore:
    """JointEstimator + parameter mapping + sample pairing + validity reasons.

    In-process use: :meth:`step` per sample.  Node use: :meth:`add` per Imu message
    (pairs the parts of one stamp, processes complete samples in stamp order) and
    :meth:`poll` from a watchdog (flushes a sample whose partner is later than
    ``sync_tolerance``).

    :param values: parameter dict as :data:`ESTIMATOR_DEFAULTS` (missing keys default).
    :param gravity_m_s2: g of the tilt (eq. 5.2) [m/s^2] (crane.yaml crane.gravity_m_s2).
    """

    def __init__(self, values=None, gravity_m_s2=9.81):
        self.values = dict(ESTIMATOR_DEFAULTS)
        self.values.update(values or {})
        self.gravity_m_s2 = float(gravity_m_s2)
        self.counters = {'late_samples': 0, 'duplicate_samples': 0, 'incomplete_samples': 0,
                         'too_frequent_samples': 0, 'source_restarts': 0}
        #: a stamp further back than this before the last processed one is a restart of
        #: the source (:mod:`crane_common.stamps`) [s]
        self.restart_tolerance_s = self.values['restart_tolerance']
        #: (last processed stamp, new stamp) [ns] of the last restart, None before one
        self.last_restart = None
        self._build()

    @classmethod
    def from_parameters(cls, params=None, overrides=None):
        """Build from a ``load_parameters()`` dict (for g) and estimator parameter overrides."""
        gravity = 9.81 if params is None else float(params['crane']['gravity_m_s2'])
        values = dict(ESTIMATOR_DEFAULTS)
        values.update(overrides or {})
        return cls(values, gravity)

    def _arm_kwargs(self, arm):
        v = self.values
        p0 = v['initial_covariance']
        return dict(tau_s=v[arm + '.tau'], lowpass_gain=v['lowpass_gain'],
                    measurement_variance_rad2=v[arm + '.measurement_variance'],
                    process_noise_rad2=list(v[arm + '.process_noise']),
                    initial_covariance=[[p0[0], 0.0], [0.0, p0[1]]],
                    kalman_gyro_input=v['kalman_gyro_input'], gravity_m_s2=self.gravity_m_s2,
                    sensor_timeout_s=v['sensor_timeout'], kalman_backend=v['kalman_backend'],
                    rate_output_tau_s=v[arm + '.rate_tau'] or None,
                    tilt_gate_rate_rad_s=v['tilt_gate_rate'] or math.inf,
                    missing_rate_std_rad_s=v['missing_gyro_rate_std'],
                    max_bias_rad_s=v['max_gyro_bias'] or math.inf)

    def _build(self):
        v = self.values
        self.joint = JointEstimator(
            lower_kwargs=self._arm_kwargs('lower_arm'),
            upper_kwargs=self._arm_kwargs('upper_arm'),
            base_kwargs=dict(bias_rad_s=v['base.gyro_bias'], tau_s=v['base.tau'],
                             initial_angle_rad=v['base.initial_angle'],
                             gyro_input=v['kalman_gyro_input'],
                             sensor_timeout_s=v['sensor_timeout']))
        self.joint.base.lowpass.gain = v['lowpass_gain']
        self._clear_pairing()

    def _clear_pairing(self):
        self._groups = {}
        self._latest_ns = {part: None for part in PARTS}
        self._last_processed_ns = None
        self._last_valid_t = {(arm, kind): None for arm in ARMS for kind in ('gyro', 'accel')}
        self._last_valid_t[('base', 'gyro')] = None
        self._first_t = None

    # ---- parameters ----
    def apply(self, changed):
        """Apply changed parameters; filter state is kept except for ``kalman_backend``.

        tau, K, R, Q, kalman_gyro_input, sensor_timeout, base.gyro_bias take effect on
        the next sample; initial_covariance and base.initial_angle at the next reset.
        :raises ValueError: invalid value (checked by the cores).
        """
        merged = dict(self.values)
        merged.update(changed)
        joint = self.joint
        arms = {'lower_arm': joint.lower, 'upper_arm': joint.upper}
        # validate everything first, then commit (a rejected change leaves no trace)
        specs = _estimator_specs_by_name()
        for key, value in changed.items():
            if key not in ESTIMATOR_DEFAULTS:
                raise ValueError('unknown estimator parameter %r' % (key,))
            reason = specs[key].validate(value)
            if reason is not None:
                raise ValueError(reason)
        if 'kalman_backend' in changed and changed['kalman_backend'] != self.values[
                'kalman_backend']:
            if changed['kalman_backend'] not in BACKENDS:
                raise ValueError('kalman_backend must be one of %s' % (BACKENDS,))
            self.values = merged
            self._build()
            return
        self.values = merged
        for arm, estimator in arms.items():
            if arm + '.tau' in changed:
                estimator.tau_s = changed[arm + '.tau']
            if arm + '.measurement_variance' in changed:
                estimator.measurement_variance_rad2 = changed[arm + '.measurement_variance']
            if arm + '.process_noise' in changed:
                estimator.process_noise_rad2 = list(changed[arm + '.process_noise'])
            if arm + '.rate_tau' in changed:
                estimator.rate_output_tau_s = changed[arm + '.rate_tau'] or None
            if 'lowpass_gain' in changed:
                estimator.lowpass.gain = changed['lowpass_gain']
            if 'lowpass_gain' in changed and estimator.rate_lowpass is not None:
                estimator.rate_lowpass.gain = changed['lowpass_gain']
            if 'kalman_gyro_input' in changed:
                estimator.kalman_gyro_input = changed['kalman_gyro_input']
            if 'tilt_gate_rate' in changed:
                estimator.tilt_gate_rate_rad_s = changed['tilt_gate_rate'] or math.inf
            if 'missing_gyro_rate_std' in changed:
                estimator.missing_rate_std_rad_s = changed['missing_gyro_rate_std']
            if 'max_gyro_bias' in changed:
                estimator.max_bias_rad_s = changed['max_gyro_bias'] or math.inf
        if 'lowpass_gain' in changed:
            joint.base.lowpass.gain = changed['lowpass_gain']
        if 'base.tau' in changed:
            joint.base.lowpass.tau_s = changed['base.tau']
        if 'kalman_gyro_input' in changed:
            joint.base.gyro_input = changed['kalman_gyro_input']
        if 'base.gyro_bias' in changed:
            joint.base.bias_rad_s = changed['base.gyro_bias']
        if 'sensor_timeout' in changed:
            joint.sensor_timeout_s = changed['sensor_timeout']
        if 'restart_tolerance' in changed:
            self.restart_tolerance_s = changed['restart_tolerance']

    def reset(self):
        """Re-initialise every filter (next valid accelerometer sample sets the angles)."""
        self.joint.reset(self.values['base.initial_angle'])
        for estimator in (self.joint.lower, self.joint.upper):
            p0 = self.values['initial_covariance']
            estimator.kalman.reset(0.0, 0.0, [[p0[0], 0.0], [0.0, p0[1]]])
        self._clear_pairing()

    # ---- one sample ----
    def step(self, t_s, lower_gyro_rad_s, lower_accel_m_s2, upper_gyro_rad_s,
             upper_accel_m_s2, base_gyro_rad_s=None, stamp_ns=None, missing=()):
        """Process one sample of all sensors (None = saturated / missing).

        :param t_s: sample time [s], strictly increasing.
        :returns: EstimatorOutput.
        :raises ValueError: non-finite reading or time not increasing.
        """
        est = self.joint.update(t_s, lower_gyro_rad_s, lower_accel_m_s2, upper_gyro_rad_s,
                                upper_accel_m_s2, base_gyro_rad_s)
        last_valid = self._last_valid_t
        if lower_gyro_rad_s is not None:
            last_valid[('lower_arm', 'gyro')] = t_s
        if lower_accel_m_s2 is not None:
            last_valid[('lower_arm', 'accel')] = t_s
        if upper_gyro_rad_s is not None:
            last_valid[('upper_arm', 'gyro')] = t_s
        if upper_accel_m_s2 is not None:
            last_valid[('upper_arm', 'accel')] = t_s
        names, positions, velocities = [], [], []
        invalid = {}
        joint_names = est.joint_names
        if self._first_t is None:
            self._first_t = t_s
        warming = t_s - self._first_t < self.values['warmup'] - 1e-9
        for i in range(3):
            if warming and i > 0:
                invalid[joint_names[i]] = 'initialising: filters converge for %.3g s after ' \
                    'start / reset (warmup)' % self.values['warmup']
            elif est.valid[i]:
                names.append(joint_names[i])
                positions.append(est.positions_rad[i])
                velocities.append(est.velocities_rad_s[i])
        if base_gyro_rad_s is not None:
            self._last_valid_t[('base', 'gyro')] = t_s
        last_base = self._last_valid_t[('base', 'gyro')]
        if not est.valid[0] and last_base is not None:
            invalid[joint_names[0]] = 'base: no valid gyro sample for %.3f s (saturated or ' \
                'missing; sensor_timeout %.3g s)' % (t_s - last_base, self.joint.sensor_timeout_s)
        for i, arm in ((1, 'lower_arm'), (2, 'upper_arm')):
            if not est.valid[i] and not warming:
                reason = self._arm_reason(arm, t_s)
                if i == 2 and reason is None:
                    reason = 'needs the lower arm (%s)' % self._arm_reason('lower_arm', t_s)
                invalid[joint_names[i]] = reason
        if stamp_ns is None:
            stamp_ns = int(round(t_s * 1e9))
        return EstimatorOutput(t_s, stamp_ns, est, names, positions, velocities, invalid,
                               tuple(missing))

    def _arm_reason(self, arm, t_s):
        estimator = self.joint.lower if arm == 'lower_arm' else self.joint.upper
        if not estimator.initialized:
            return '%s: no valid accelerometer sample yet' % arm
        timeout = self.joint.sensor_timeout_s
        for kind, label in (('gyro', 'gyro'), ('accel', 'accelerometer')):
            last = self._last_valid_t[(arm, kind)]
            if last is None or t_s - last > timeout:
                age = 'ever' if last is None else 'for %.3f s' % (t_s - last)
                return '%s: no valid %s sample %s (saturated or missing; sensor_timeout ' \
                       '%.3g s)' % (arm, label, age, timeout)
        return None

    # ---- pairing of the Imu streams (node) ----
    def _base_expected(self, stamp_ns):
        latest = self._latest_ns['base']
        return latest is not None and \
            stamp_ns - latest <= self.values['sensor_timeout'] * 1e9

    def add(self, part, stamp_ns, gyro_rad_s, accel_m_s2, arrival_s):
        """Add one Imu sample and return the samples that became processable.

        :param part: 'lower_arm', 'upper_arm' or 'base'.
        :param stamp_ns: header stamp [ns] (int).
        :param gyro_rad_s: pitch (base: slew) rate in joint sign [rad/s] or None.
        :param accel_m_s2: specific force along the arm [m/s^2] or None (base: ignored).
        :param arrival_s: arrival time on the node clock [s].
        :returns: list of EstimatorOutput, in stamp order (often empty or one).
        """
        if part not in PARTS:
            raise ValueError('unknown sample part %r (known: %s)' % (part, ', '.join(PARTS)))
        # a finite but impossible reading (a corrupt or forged sample) would overflow the
        # filters to inf / NaN: rejected before it touches any state
        if gyro_rad_s is not None and not abs(gyro_rad_s) <= self.values['max_angular_rate']:
            raise ValueError('%s angular rate %r rad/s beyond max_angular_rate %g rad/s'
                             % (part, gyro_rad_s, self.values['max_angular_rate']))
        if accel_m_s2 is not None and not abs(accel_m_s2) <= self.values['max_specific_force']:
            raise ValueError('%s specific force %r m/s^2 beyond max_specific_force %g m/s^2'
                             % (part, accel_m_s2, self.values['max_specific_force']))
        stamp_ns = int(stamp_ns)
        last = self._last_processed_ns
        if last is not None and stamp_ns <= last:
            if classify_stamp(stamp_ns, last, self.restart_tolerance_s * NANOSECONDS) \
                    != RESTART:
                self.counters['late_samples'] += 1
                return []
            # the source started again (stamps from an earlier time base): the filters,
            # the pairing and the warm-up start over from this sample
            self.reset()
            self.counters['source_restarts'] += 1
            self.last_restart = (last, stamp_ns)
        latest = self._latest_ns[part]
        interval_ns = self.values['min_sample_interval'] * 1e9
        if interval_ns > 0.0:
            if latest is not None and abs(stamp_ns - latest) < interval_ns and \
                    stamp_ns != latest:
                self.counters['too_frequent_samples'] += 1
                return []
            # The streams of one ADC frame share its stamp: a new sample time closer than
            # min_sample_interval to another stream's newest one is forged too (each lone
            # forged stamp would otherwise become a sample of its own - a flood on three
            # topics made ~470 joint_states per second out of a 100 Hz sensor stream).
            if stamp_ns not in self._groups and any(
                    other is not None and other != stamp_ns
                    and abs(stamp_ns - other) < interval_ns
                    for other in self._latest_ns.values()):
                self.counters['too_frequent_samples'] += 1
                return []
        if latest is None or stamp_ns > latest:
            self._latest_ns[part] = stamp_ns
        group = self._groups.get(stamp_ns)
        if group is None:
            group = self._groups[stamp_ns] = _Group(stamp_ns, arrival_s)
        if part in group.parts:
            self.counters['duplicate_samples'] += 1
            return []
        group.parts[part] = (gyro_rad_s, accel_m_s2)
        return self._drain(arrival_s)

    def poll(self, now_s):
        """Flush samples whose partner is later than ``sync_tolerance``; return outputs."""
        return self._drain(now_s)

    def _required(self, stamp_ns):
        if self._base_expected(stamp_ns):
            return PARTS
        return ARMS

    def _drain(self, now_s):
        outputs = []
        tolerance = self.values['sync_tolerance']
        while self._groups:
            stamp_ns = min(self._groups)
            group = self._groups[stamp_ns]
            missing = [p for p in self._required(stamp_ns) if p not in group.parts]
            if missing:
                # a newer sample on every missing stream: the missing one will not come
                gone = all(self._latest_ns[p] is not None and self._latest_ns[p] > stamp_ns
                           for p in missing)
                if not (gone or now_s - group.arrival_s > tolerance
                        or len(self._groups) > MAX_PENDING_GROUPS):
                    break
                self.counters['incomplete_samples'] += 1
            del self._groups[stamp_ns]
            outputs.append(self._process(group, missing))
        return outputs

    def _process(self, group, missing):
        lower = group.parts.get('lower_arm', (None, None))
        upper = group.parts.get('upper_arm', (None, None))
        base = group.parts.get('base', (None, None))
        self._last_processed_ns = group.stamp_ns
        return self.step(self.sample_time_s(group.stamp_ns), lower[0], lower[1], upper[0],
                         upper[1], base[0], stamp_ns=group.stamp_ns, missing=missing)

    @staticmethod
    def sample_time_s(stamp_ns):
        """Return the sample time [s] :meth:`add` gives :meth:`step` for ``stamp_ns``."""
        return stamp_ns * 1e-9

    # ---- estimator/state fields ----
    @staticmethod
    def state_fields(output):
        """Return the EstimatorState arrays (lists, arm order) of one output; never NaN."""
        est = output.estimate
        fields = {'joints': ['lower_arm_joint', 'upper_arm_joint'], 'angle': [], 'rate': [],
                  'gyro_bias': [], 'angle_variance': [], 'bias_variance': [],
                  'innovation': [], 'accel_angle': [], 'sensor_ok': []}
        for arm in (est.lower, est.upper):
            fields['angle'].append(arm.angle_rad)
            fields['rate'].append(arm.rate_rad_s)
            fields['gyro_bias'].append(arm.bias_rad_s)
            fields['angle_variance'].append(arm.angle_variance_rad2)
            fields['bias_variance'].append(arm.bias_variance_rad2_s2)
            fields['innovation'].append(arm.innovation_rad if arm.innovation_rad is not None
                                        else 0.0)
            fields['accel_angle'].append(arm.accel_angle_rad if arm.accel_angle_rad is not None
                                         else 0.0)
            fields['sensor_ok'].append(bool(arm.valid))
        return fields


def run_chain(decoder, estimator, t_s, channels, counts):
    """In-process: one ADC frame through SensorDriverCore and EstimatorCore.

    Exactly what the two nodes compute for the frame (the Imu sign convention is a
    lossless x(-1) round trip).

    :returns: (readings, EstimatorOutput).
    """
    readings, _ = decoder.process(channels, counts)
    lower = SensorDriverCore.arm_sample(readings, 'lower_arm')
    upper = SensorDriverCore.arm_sample(readings, 'upper_arm')
    base = readings.get('base_gyro')
    output = estimator.step(t_s, lower[0], lower[1], upper[0], upper[1],
                            base.value if base is not None else None)
    return readings, output
