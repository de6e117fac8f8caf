"""The metrics of the scenarios: what each run is judged by, its bounds and known misses.

A :class:`MetricSpec` names a function of :mod:`crane_bringup.metrics`, its arguments and
the bound the issues set; :func:`ramp_metrics`, :func:`sine_metrics`, :func:`heave_metrics`,
:func:`soft_landing_metrics` and :func:`filters_metrics` give the rows of each scenario of
:mod:`crane_bringup.scenarios` per preset.  A row whose bound is known to fail carries the
cause as ``known_miss`` (the table prints KNOWN MISS instead of FAIL); the causes measured
for one scenario and load are :data:`KNOWN_MISSES`, their seed-0 values test data
(``crane_bringup/test/data/known_misses.yaml``).

Units: SI, radians, seconds.
"""

import math

DEG = math.pi / 180.0

ARMS = (1, 2)
"""Joint indices of the arm joints (lower, upper)."""

THESIS_LOAD_KG = 16.0
"""The load of the thesis' simulation figures [kg] (Sec. 4.1.4, Figs. 4.2-4.4)."""


THESIS_CURRENTS = 'the thesis gives its currents for 16 kg only'
INTEGRATOR_SPEED = (
    'how fast the integral action removes the gravity deviation depends on the load (its '
    'regressor tau_L - G grows with it): g_hat = K_i xi 13 s into the lower scenario is 9.1 '
    'of 9.81 at 16 kg, 4.6 at 6 kg, 1.1 at 0 kg; the lower arm error 5 s after that ramp '
    '0.52e-3, 2.1e-3, 2.4e-3 rad')


def _at_thesis_load(load_mass_kg, bound, source, why):
    """Return ``dict(bound=, source=)`` of a row whose bound is a 16 kg thesis figure.

    At :data:`THESIS_LOAD_KG` the row is judged against ``bound``; at another load its
    value is reported without a bound (status 'reported'), ``why`` saying why the
    16 kg figure does not carry over (:data:`THESIS_CURRENTS`, :data:`INTEGRATOR_SPEED`).
    """
    if load_mass_kg == THESIS_LOAD_KG:
        return dict(bound=bound, source=source)
    return dict(bound=(None, None), source='%s; a %g kg figure, no bound at %g kg: %s' % (
        source, THESIS_LOAD_KG, load_mass_kg, why))


TIME_KEYS = ('t_from', 't_to', 't_at', 't_end')
"""Metric keyword arguments that are times (shifted with their scenario part)."""


class MetricSpec:
    """One metric of a scenario: ``metrics.<function>(log, **kwargs)`` within ``bound``.

    :param name: row name in the table (unique within the scenario).
    :param function: name of a function in :mod:`crane_bringup.metrics`.
    :param kwargs: its keyword arguments (times in :data:`TIME_KEYS` are shifted with
        the part).
    :param bound: (low, high); None = unbounded on that side.
    :param unit: unit of the value as printed (the value is SI; ``deg`` / ``mm`` /
        ``mm/s`` / ``deg/s`` columns are converted by the metric function's ``unit``).
    :param known_miss: None, or why this bound is known to fail (then the table prints
        KNOWN MISS instead of FAIL and the tests assert the miss as documented).
    :param source: where the bound comes from (thesis section, ERRATA item, issue).
    """

    def __init__(self, name, function, kwargs=None, bound=(None, None), unit='',
                 known_miss=None, source=''):
        """Store the spec."""
        self.name = name
        self.function = function
        self.kwargs = dict(kwargs or {})
        low, high = bound
        self.bound = (None if low is None else float(low), None if high is None else float(high))
        self.unit = unit
        self.known_miss = known_miss
        self.source = source

    def shifted(self, offset_s, prefix):
        """Return a copy with times shifted by ``offset_s`` and the name prefixed."""
        kwargs = dict(self.kwargs)
        for key in TIME_KEYS:
            if key in kwargs and kwargs[key] is not None:
                kwargs[key] = kwargs[key] + offset_s
        return MetricSpec(prefix + self.name, self.function, kwargs, self.bound, self.unit,
                          self.known_miss, self.source)


# ----------------------------------------------------------------------------- ramps
def ramp_metrics(name, preset, load_mass_kg, settle, t_end):
    """Return the rows of the ``lift`` / ``lower`` ramp (motion from ``settle`` to ``t_end``)."""
    if preset == 'lab':
        metrics = [
            MetricSpec('final error by 10 s after the ramp', 'abs_error_at',
                       dict(joints=ARMS, t_at=t_end + 10.0), (None, 1.0 * DEG), 'deg',
                       source='issue 5 (lab, friction on): within 1 deg by 10 s, the '
                              'Sec. 6.2.1 bar (no load)'),
            MetricSpec('overshoot', 'overshoot', dict(joints=ARMS, t_from=settle,
                                                      direction=1 if name == 'lift' else -1),
                       (None, 2.5 * DEG), 'deg', source='issue; Sec. 6.2.1 saw 2.5 deg'),
            MetricSpec('peak |current| lower', 'peak_abs_current', dict(joint=1),
                       (None, 7.0), 'A', source='current limit 7 A (Sec. 6.2.2)'),
            MetricSpec('peak |current| upper', 'peak_abs_current', dict(joint=2),
                       (None, 7.0), 'A', source='current limit 7 A (Sec. 6.2.2)'),
            MetricSpec('max estimator error', 'estimator_max_error',
                       dict(joints=ARMS, t_from=settle), (None, 2.0 * DEG), 'deg',
                       source='crane_estimation acceptance: <= 2 deg during an 8 deg/s ramp'),
        ]
        if name == 'lift' and load_mass_kg > 0.0:
            metrics[0].known_miss = (
                'Sec. 6.2.2 / Fig. 6.5: with a load the lower actuator cannot lift: the '
                'current saturates at 7 A below the static friction (crane.yaml friction '
                'from Sec. 6.2); the model reproduces the thesis lab result')
    else:
        metrics = [
            MetricSpec('max tracking error', 'max_abs_error', dict(joints=ARMS),
                       (None, 1e-2), 'rad',
                       known_miss=None if name == 'lower' else
                       'the static sag of xi(0) = 0 plus the lag without feed-forward '
                       '(ERRATA 16, 23); crane_control/test/test_closed_loop.py',
                       source='issue: < 1e-2 rad; thesis "scale of 1e-3"'),
            MetricSpec('max error from 5 s after the ramp', 'max_abs_error',
                       dict(joints=ARMS, t_from=t_end + 5.0), unit='rad',
                       **_at_thesis_load(load_mass_kg, (None, 1e-3), 'issue; Sec. 4.1.4: '
                                         'integrator removes the deviation in ~5 s',
                                         INTEGRATOR_SPEED)),
            MetricSpec('peak |current| lower', 'peak_abs_current', dict(joint=1),
                       **_at_thesis_load(load_mass_kg, (1.9, 2.8), 'Sec. 4.1.4 "about 2.3 '
                                         'A"; ERRATA 24/25: ramp-start kick 2.2-2.5 A with '
                                         'the 10 ms hold', THESIS_CURRENTS), unit='A'),
            MetricSpec('peak |current| upper', 'peak_abs_current', dict(joint=2),
                       **_at_thesis_load(load_mass_kg, (1.5, 1.7), 'ERRATA 24/25: 1.59 / '
                                         '1.58 A (the printed 1.2 A contradicts the model)',
                                         THESIS_CURRENTS), unit='A'),
            MetricSpec('settling time (1e-3 rad)', 'settling_time',
                       dict(joints=ARMS, band=1e-3, t_from=t_end), unit='s',
                       **_at_thesis_load(load_mass_kg, (None, 5.0), 'Sec. 4.1.4: deviation '
                                         'removed in about five seconds', INTEGRATOR_SPEED)),
        ]
    return metrics


# ----------------------------------------------------------------------------- sines
STICK_SLIP = ('lab friction: the lower arm sticks (static friction a multiple of the axial '
              'load, crane.yaml) and moves in slips at the sine\'s peak rate; the '
              'scalar xi cannot break both arms loose (crane_control README); Sec. 6.2 saw '
              'the same lag')


def sine_metrics(preset, load_mass_kg, settle, end):
    """Return the rows of the ``sine`` scenario (the sine from ``settle`` to ``end``)."""
    load = load_mass_kg
    if preset == 'lab':
        last = max(settle, end - 10.0)
        metrics = [
            MetricSpec('RMS error, last 10 s', 'rms_error', dict(joints=ARMS, t_from=last),
                       (None, 0.5 * DEG), 'deg', known_miss=STICK_SLIP,
                       source='issue 5: lab, estimator + noise, friction off'),
            MetricSpec('max error, last 10 s', 'max_abs_error', dict(joints=ARMS, t_from=last),
                       (None, 1.5 * DEG), 'deg', known_miss=STICK_SLIP,
                       source='issue 5: lab, estimator + noise, friction off'),
            MetricSpec('peak |current| lower', 'peak_abs_current', dict(joint=1, t_from=settle),
                       (None, 7.0), 'A', source='current limit (Sec. 6.2.2)'),
            MetricSpec('RMS estimator error', 'estimator_rms_error',
                       dict(joints=ARMS, t_from=settle), (None, 0.5 * DEG), 'deg',
                       source='estimator acceptance (crane_estimation README)'),
        ]
    else:
        metrics = [
            MetricSpec('max error after 3 s', 'max_abs_error', dict(joints=ARMS, t_from=3.0),
                       unit='rad',
                       **_at_thesis_load(load, (None, 4e-3), 'Sec. 4.1.4 "converge in about '
                                         'two seconds", "scale of 1e-3"; ERRATA 16 lag 2.5e-3',
                                         INTEGRATOR_SPEED)),
            MetricSpec('mean |current| lower', 'mean_abs_current',
                       dict(joint=1, t_from=4.0, t_to=12.0),
                       **_at_thesis_load(load, (1.89, 2.31), 'Sec. 4.1.4: about 2.1 A +-10 %',
                                         THESIS_CURRENTS), unit='A'),
            MetricSpec('mean |current| upper', 'mean_abs_current',
                       dict(joint=2, t_from=4.0, t_to=12.0),
                       **_at_thesis_load(load, (1.53, 1.87), 'Sec. 4.1.4: about 1.7 A +-10 %',
                                         THESIS_CURRENTS), unit='A'),
            MetricSpec('tip x min', 'tip_extreme', dict(axis=0, which='min', t_from=4.0),
                       (1.72, 1.76), 'm', source='Sec. 4.1.4: x 1.74-1.9 m (ERRATA 22)'),
            MetricSpec('tip x max', 'tip_extreme', dict(axis=0, which='max', t_from=4.0),
                       (1.88, 1.92), 'm', source='Sec. 4.1.4: x 1.74-1.9 m (ERRATA 22)'),
            MetricSpec('tip z min', 'tip_extreme', dict(axis=2, which='min', t_from=4.0),
                       (1.08, 1.15), 'm', source='Sec. 4.1.4: z 1.1-1.6 m (ERRATA 22)'),
            MetricSpec('tip z max', 'tip_extreme', dict(axis=2, which='max', t_from=4.0),
                       (1.58, 1.64), 'm', source='Sec. 4.1.4: z 1.1-1.6 m (ERRATA 22)'),
        ]
    return metrics


def heave_metrics(preset, load_mass_kg, settle):
    """Return the rows of the ``heave`` scenario (the heave from ``settle``)."""
    load = load_mass_kg
    late = settle + 2.0
    if preset == 'lab':
        metrics = [
            MetricSpec('max upper error after 2 s', 'max_abs_error',
                       dict(joints=(2,), t_from=late), (None, 4.0 * DEG), 'deg',
                       source='Sec. 6.2.2: lab error peaking at 4 deg with 6 kg'),
            MetricSpec('RMS upper error after 2 s', 'rms_error',
                       dict(joints=(2,), t_from=late), (None, 1.5 * DEG), 'deg',
                       source='our bound (thesis: "slightly out of phase")'),
            MetricSpec('lower arm excursion', 'max_abs_error',
                       dict(joints=(1,), t_from=settle), (None, 0.5 * DEG), 'deg',
                       source='Sec. 6.2.1: the lower arm was kept fixed'),
        ]
    else:
        metrics = [
            MetricSpec('max upper error after 2 s', 'max_abs_error',
                       dict(joints=(2,), t_from=late), (None, 1.5e-2), 'rad',
                       source='ERRATA 16 lag 0.04 x_d\' = 1.1e-2 rad at 5 deg x pi 1/s'),
            MetricSpec('lower arm excursion', 'max_abs_error',
                       dict(joints=(1,), t_from=late), unit='rad',
                       **_at_thesis_load(load, (None, 2e-3), 'lower arm held (eq. 6.1)',
                                         INTEGRATOR_SPEED)),
        ]
    return metrics


# ----------------------------------------------------------------------------- winch
def soft_landing_metrics(preset, settle):
    """Return the rows of the ``soft_landing`` scenario (the landing from ``settle``)."""
    if preset == 'lab':
        metrics = [
            MetricSpec('touchdown speed', 'touchdown_speed', dict(t_from=settle), (0.0, 0.02),
                       'm/s',
                       source='issue: <= 0.02 m/s (ERRATA 39/44 lab: 10 mm/s end speed)'),
            MetricSpec('hardest touchdown', 'max_touchdown_speed', dict(t_from=settle),
                       (0.0, 0.02), 'm/s',
                       source='our bound: every contact of the landing as soft as the first'),
            MetricSpec('max |path error|', 'max_abs_path_error', dict(t_from=settle),
                       (None, 5e-3), 'm', source='issue: <= 5 mm'),
            MetricSpec('max |speed error|', 'max_abs_speed_error', dict(t_from=settle),
                       (None, 0.02), 'm/s', source='our bound (profile start from rest)'),
            MetricSpec('max |V|', 'max_abs_voltage', dict(t_from=settle), (None, 24.0), 'V',
                       source='issue: |V| <= 24 V (Sec. 4.2.5 limit)'),
        ]
    else:
        metrics = [
            MetricSpec('max |path error| after 1 s', 'max_abs_path_error',
                       dict(t_from=1.0), (None, 3e-3), 'm',
                       known_miss='at the 100 Hz control period the appendix law (a3 = '
                       '-5000 1/s) chatters between +-24 V; with a 1 ms control period '
                       '(control_period_s=0.001) it meets the bound',
                       source='ERRATA preamble: "path error of a few mm"; ERRATA 41: '
                       '1.16 mm after 0.5 s'),
            MetricSpec('max |speed error| after 1 s', 'max_abs_speed_error',
                       dict(t_from=1.0), (None, 0.025), 'm/s',
                       known_miss='the same chattering at the 100 Hz control period',
                       source='ERRATA 41: 0.0188 m/s after 0.5 s'),
            MetricSpec('max |V|', 'max_abs_voltage', {}, (None, 24.0), 'V',
                       source='Sec. 4.2.5: limit +-24 V'),
            MetricSpec('final speed error', 'final_speed_error', {}, (0.006, 0.010), 'm/s',
                       known_miss='the same chattering at the 100 Hz control period',
                       source='ERRATA 39/44: v(s2) = 7.95 mm/s fed after the path ends'),
        ]
    return metrics


# ----------------------------------------------------------------------------- filters
def filters_metrics(standstill_s, end):
    """Return the rows of the ``filters`` scenario (standstill, then motion until ``end``)."""
    return [
        MetricSpec('standstill RMS angle error', 'estimator_rms_error',
                   dict(joints=ARMS, t_from=5.0, t_to=standstill_s), (None, 0.5 * DEG), 'deg',
                   source='issue: standstill RMS <= 0.5 deg'),
        MetricSpec('motion RMS angle error', 'estimator_rms_error',
                   dict(joints=ARMS, t_from=standstill_s, t_to=end), (None, 0.5 * DEG), 'deg',
                   source='our bound (small motion, 2 deg)'),
        MetricSpec('motion max angle error', 'estimator_max_error',
                   dict(joints=ARMS, t_from=standstill_s, t_to=end), (None, 2.0 * DEG), 'deg',
                   source='crane_estimation acceptance: <= 2 deg during a ramp'),
        MetricSpec('bias error at end of standstill', 'bias_error_at',
                   dict(t_at=standstill_s), (None, 0.05 * DEG), 'deg/s',
                   source='crane_estimation acceptance: 0.05 deg/s'),
        MetricSpec('raw tilt / filtered RMS ratio', 'noise_reduction',
                   dict(t_from=5.0, t_to=standstill_s), (3.0, None), '',
                   source='Fig. 6.1: "removed a significant part of the noise"'),
        MetricSpec('filtered rate noise (standstill)', 'estimator_rate_rms_error',
                   dict(joints=ARMS, t_from=5.0, t_to=standstill_s), (None, 0.5 * DEG), 'deg/s',
                   source='Fig. 6.1c/d: bias removed, zero mean; our bound'),
    ]


WINDOWED = ('max_abs_error', 'rms_error', 'peak_abs_current', 'mean_abs_current',
            'tip_extreme', 'estimator_rms_error', 'estimator_max_error', 'overshoot',
            'max_abs_path_error', 'max_abs_speed_error', 'max_abs_voltage', 'settling_time',
            'estimator_rate_rms_error', 'noise_reduction', 'touchdown_speed',
            'max_touchdown_speed')
"""Metric functions that take a (t_from, t_to) window."""


# ----------------------------------------------------------------------------- known misses
_AFTER_FAILED_LIFT = ('lab_day: starts from where a previous move that needs a lift with this '
                      'load ended (Sec. 6.2.2: the lower actuator cannot lift a load)')
_HEAVE_AFTER_STALLED_LIFT = (
    "lab_day: 'move to heave' must lift the lower arm to 45 deg; with the load it stalls "
    'short of it at the 7 A current limit (Sec. 6.2.2: the lower actuator cannot lift a load) '
    'and stays there through the heave, so its error to the 45 deg reference is the stall, '
    'not motion')

_HEAVE_STICK_SLIP = ('eq. 6.1 with friction: the self-locking upper actuator must reverse its '
                     'current every half period and moves in stick-slip, lagging the sine '
                     '(thesis Fig. 6.4/6.7 lab runs lag and are out of phase too); max stays '
                     'within the 4 deg the thesis lab saw')

_THESIS_DAY_LOWER = (
    'lab_day: the ramp does not start with xi(0) = 0 (ERRATA 23) but with the gravity '
    'estimate g_hat = K_i xi converged at the upper limits; it falls during the ramp and '
    'climbs back at the law\'s slow gravity-estimate mode (ERRATA 18: one estimate for '
    'both arms)')
_THESIS_DAY_LIFT = (
    'lab_day: the ramp starts with g_hat = K_i xi where the lower ramp left it, not '
    'xi(0) = 0 as in ERRATA 23, short of what the lift needs; plus the lag without '
    'feed-forward (ERRATA 16)')

_BREAK_LOOSE = (
    'the self-locking upper actuator breaks loose at the ramp start with a jerk faster than '
    'the 8 deg/s the estimator bound is for, and the estimate lags it')
_HEAVY_UPPER_STUCK = (
    'with 16 kg the upper actuator\'s static friction (proportional to its axial load) '
    'holds the arm above the heave mean after its first move up; the law\'s current cannot '
    'break it loose downwards')
_HEAVY_LOWER_STUCK = (
    'with 16 kg both self-locking actuators stick short of their references, and the '
    'scalar xi cannot remove both offsets (it drives both arms the same way, crane_control '
    'README); the lower arm\'s offset is at the 1 deg bar, so it may pass')

_HEAVE_AFTER_STUCK_SINE = (
    'lab_day without a load: the sine\'s stick-slip (STICK_SLIP) leaves the lower arm stuck '
    'short of 45 deg; it enters the heave low and creeps back in slips while the scalar xi '
    'winds up on both arms\' errors')

KNOWN_MISSES = {
    ('lab', 'lift', 0.0, 'max estimator error'): _BREAK_LOOSE,
    ('lab', 'lab_day', 0.0, 'heave: lower arm excursion'): _HEAVE_AFTER_STUCK_SINE,
    ('lab', 'heave', 16.0, 'max upper error after 2 s'): _HEAVY_UPPER_STUCK,
    ('lab', 'heave', 16.0, 'RMS upper error after 2 s'): _HEAVY_UPPER_STUCK,
    ('lab', 'lower', 16.0, 'final error by 10 s after the ramp'): _HEAVY_LOWER_STUCK,
    ('thesis', 'lab_day', 16.0, 'lower: max error from 5 s after the ramp'): _THESIS_DAY_LOWER,
    ('thesis', 'lab_day', 16.0, 'lower: settling time (1e-3 rad)'): _THESIS_DAY_LOWER,
    ('thesis', 'lab_day', 16.0, 'lift: max tracking error'): _THESIS_DAY_LIFT,
    ('thesis', 'lab_day', 6.0, 'lift: max tracking error'): _THESIS_DAY_LIFT,
    ('lab', 'heave', 6.0, 'RMS upper error after 2 s'): _HEAVE_STICK_SLIP,
    ('lab', 'lab_day', 16.0, 'heave: max upper error after 2 s'): _AFTER_FAILED_LIFT,
    ('lab', 'lab_day', 16.0, 'heave: RMS upper error after 2 s'): _AFTER_FAILED_LIFT,
    ('lab', 'lab_day', 16.0, 'lower: final error by 10 s after the ramp'): _AFTER_FAILED_LIFT,
    ('lab', 'lab_day', 16.0, 'heave: lower arm excursion'): _HEAVE_AFTER_STALLED_LIFT,
    ('lab', 'lab_day', 6.0, 'heave: RMS upper error after 2 s'): _HEAVE_STICK_SLIP,
    ('lab', 'lab_day', 6.0, 'heave: lower arm excursion'): _HEAVE_AFTER_STALLED_LIFT,
    ('lab', 'lab_day', 6.0, 'lower: final error by 10 s after the ramp'): _AFTER_FAILED_LIFT,
}
"""(preset, scenario, load kg, metric) -> cause: misses documented instead of loosening the
bound.  The measured values (seed 0, in-process) are test data:
crane_bringup/test/data/known_misses.yaml, checked by test_inprocess.py."""


def apply_known_misses(scenario):
    """Set the cause of every row of ``scenario`` that :data:`KNOWN_MISSES` lists; return it."""
    # an entry measured for this very scenario and load replaces the reason a lab_day
    # part brought along (measured on the part run alone)
    for metric in scenario.metrics:
        reason = KNOWN_MISSES.get((scenario.preset, scenario.name, scenario.load_mass_kg,
                                   metric.name))
        if reason is not None:
            metric.known_miss = reason
    return scenario
