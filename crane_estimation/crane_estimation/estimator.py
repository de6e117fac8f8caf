"""ROS-free core of the ``estimator`` node (thesis §5.2.3-5.2.4, §6.1).

:class:`EstimatorCore` wraps :class:`~crane_estimation.joint_estimator.JointEstimator`
(low-pass eq. 5.5, tilt eq. 5.2, Kalman eqs. 5.6-5.15 on filterpy; ERRATA 46-48), maps
the estimator parameters (:mod:`crane_estimation.estimator_parameters`) onto it
(runtime changes keep the filter state), pairs the per-arm Imu samples of one stamp
(:meth:`EstimatorCore.add`), and decides which joints are valid and why not.  The node
only converts messages (the Imu field convention is
:mod:`crane_estimation.sensor_driver`'s), so the in-process lab and the node graph give
the same numbers.

Units: SI, radians.
"""

import math

from crane_common.stamps import classify_stamp, NANOSECONDS, RESTART
from crane_estimation.estimator_parameters import (ARMS, check_estimator_settings,
                                                   estimator_defaults)
from crane_estimation.joint_estimator import JointEstimator

PARTS = ('lower_arm', 'upper_arm', 'base')
"""Imu streams of one sample: imu/lower_arm, imu/upper_arm, imu/base."""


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

    :param values: filter settings as :func:`estimator_defaults` (missing keys default).
    :param gravity_m_s2: g of the tilt (eq. 5.2) [m/s^2] (crane.yaml crane.gravity_m_s2).
    """

    def __init__(self, values=None, gravity_m_s2=9.81):
        self.values = estimator_defaults()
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
        values = estimator_defaults()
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
                    sensor_timeout_s=v['sensor_timeout'],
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
        """Apply changed parameters; the filter state is kept.

        tau, K, R, Q, kalman_gyro_input, sensor_timeout, base.gyro_bias take effect on
        the next sample; initial_covariance and base.initial_angle at the next reset.
        :raises ValueError: invalid value (checked by the cores).
        """
        merged = dict(self.values)
        joint = self.joint
        arms = {'lower_arm': joint.lower, 'upper_arm': joint.upper}
        # validate everything first, then commit (a rejected change leaves no trace)
        changed = check_estimator_settings(changed)
        merged.update(changed)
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
