"""Metric functions of the scenarios and their evaluation against the bounds (ROS-free).

Every metric is ``f(log, **kwargs) -> float`` on a
:class:`crane_bringup.scenario_log.ScenarioLog` (or anything with the same arrays, e.g. a
log the ROS runner assembled from recorded topics).  Windows are ``t_from <= t <= t_to``
(None = open).  Values are SI (rad, m, m/s, A, V, s); :func:`display` converts ``deg`` /
``deg/s`` / ``mm`` columns for the table.

Definitions (the thesis reads values off plots; these are ours):

* tracking error = true joint angle - reference used by the controller (``q_true - ref``),
  max |.| or RMS over the window and the given joints (all samples of all joints pooled);
* settling time = time after ``t_from`` from which |error| stays within ``band``;
* overshoot = largest excursion past the final reference in the move direction after
  ``t_from``;
* currents: peak |i| or mean |i| of the setpoints over the window;
* tip: min / max of the true tip coordinate (eq. 3.21) over the window;
* soft landing: touchdown speed from the plant's ground truth (load's downward speed at
  contact), path / speed errors of the winch controller while it lands, |V| commanded;
* estimator: estimate - truth of the arm joint angles / rates (valid samples only), gyro
  bias estimate - true bias of the emulated gyros (absolute arm rates, ERRATA 46).

Units: SI.
"""

import math

import numpy as np

DEG = math.pi / 180.0


def _mask(log, t_from=None, t_to=None):
    mask = log.window(t_from, t_to)
    if not np.any(mask):
        raise ValueError('empty metric window [%s, %s] s (log %.2f-%.2f s)'
                         % (t_from, t_to, log.t[0], log.t[-1]))
    return mask


def _errors(log, joints, t_from, t_to):
    mask = _mask(log, t_from, t_to)
    return (log.q_true - log.ref)[mask][:, list(joints)]


def max_abs_error(log, joints=(1, 2), t_from=None, t_to=None):
    """Return max |q_true - ref| over the window and joints [rad]."""
    return float(np.max(np.abs(_errors(log, joints, t_from, t_to))))


def rms_error(log, joints=(1, 2), t_from=None, t_to=None):
    """Return the RMS of q_true - ref over the window, pooled over the joints [rad]."""
    return float(np.sqrt(np.mean(_errors(log, joints, t_from, t_to) ** 2)))


def abs_error_at(log, joints=(1, 2), t_at=None):
    """Return max over joints of |q_true - ref| at the sample nearest ``t_at`` [rad]."""
    index = int(np.argmin(np.abs(log.t - (log.t[-1] if t_at is None else t_at))))
    return float(np.max(np.abs((log.q_true - log.ref)[index, list(joints)])))


def settling_time(log, joints=(1, 2), band=1e-3, t_from=None, t_to=None):
    """Return the time after ``t_from`` from which |error| <= band to the window end [s].

    ``inf`` if the error is outside the band at the end of the window.
    """
    mask = _mask(log, t_from, t_to)
    t = log.t[mask]
    err = np.max(np.abs((log.q_true - log.ref)[mask][:, list(joints)]), axis=1)
    outside = np.nonzero(err > band)[0]
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == t.size - 1:
        return math.inf
    return float(t[last + 1] - t[0])


def overshoot(log, joints=(1, 2), t_from=None, t_to=None, direction=1):
    """Return the largest excursion past the final reference in ``direction`` (+1 / -1) [rad].

    0 if the joint never passes the final reference.
    """
    mask = _mask(log, t_from, t_to)
    q = log.q_true[mask][:, list(joints)]
    final = log.ref[mask][-1, list(joints)]
    past = direction * (q - final)
    return float(max(0.0, np.max(past)))


def peak_abs_current(log, joint=1, t_from=None, t_to=None):
    """Return max |current setpoint| of ``joint`` over the window [A].

    A period without a recorded setpoint (NaN; over ROS the answer to the very first
    sample can precede the recorder's match) is left out; more than 1 % of the window
    missing is an error.
    """
    mask = _mask(log, t_from, t_to)
    values = np.abs(log.currents[mask, joint])
    missing = np.isnan(values)
    if values.size == 0 or missing.mean() > 0.01:
        raise ValueError('%d of %d current setpoints missing in the window'
                         % (int(missing.sum()), values.size))
    return float(np.max(values[~missing]))


def mean_abs_current(log, joint=1, t_from=None, t_to=None):
    """Return mean |current setpoint| of ``joint`` over the window [A]."""
    mask = _mask(log, t_from, t_to)
    return float(np.mean(np.abs(log.currents[mask, joint])))


def tip_extreme(log, axis=0, which='min', t_from=None, t_to=None):
    """Return min or max of the true tip coordinate ``axis`` (0 x, 1 y, 2 z) [m]."""
    mask = _mask(log, t_from, t_to)
    values = log.tip[mask, axis]
    if which == 'min':
        return float(np.min(values))
    if which == 'max':
        return float(np.max(values))
    raise ValueError("which must be 'min' or 'max', got %r" % (which,))


# ----------------------------------------------------------------------------- winch
def _landing_mask(log, t_from=None, t_to=None):
    mask = _mask(log, t_from, t_to) & np.isfinite(log.path_error)
    if not np.any(mask):
        raise ValueError('no soft-landing samples in [%s, %s] s' % (t_from, t_to))
    return mask


def touchdown_speed(log, t_from=None, t_to=None):
    """Return the downward load speed at the first touchdown in the window [m/s]; inf if none.

    Plant ground truth (``log.touchdowns``: (time, speed) of every touchdown).
    """
    for time_s, speed in getattr(log, 'touchdowns', ()):
        if (t_from is None or time_s >= t_from - 1e-9) and (t_to is None or time_s <= t_to):
            return float(speed)
    return math.inf


def max_touchdown_speed(log, t_from=None, t_to=None):
    """Return the largest downward load speed of every touchdown in the window [m/s].

    A landing whose first contact is soft can still end hard: the load can lift off and
    come down again (``log.touchdowns`` has every contact); 0 if there is none.
    """
    speeds = [float(speed) for time_s, speed in getattr(log, 'touchdowns', ())
              if (t_from is None or time_s >= t_from - 1e-9)
              and (t_to is None or time_s <= t_to)]
    return max(speeds, default=0.0)


def max_abs_path_error(log, t_from=None, t_to=None):
    """Return max |wire on reel - path| while the soft landing runs [m]."""
    mask = _landing_mask(log, t_from, t_to)
    return float(np.max(np.abs(log.path_error[mask])))


def max_abs_speed_error(log, t_from=None, t_to=None):
    """Return max |wire speed - profile speed| while the soft landing runs [m/s]."""
    mask = _landing_mask(log, t_from, t_to)
    return float(np.max(np.abs(log.speed_error[mask])))


def final_speed_error(log):
    """Return |speed error| of the last soft-landing sample [m/s] (ERRATA 44)."""
    finite = np.nonzero(np.isfinite(log.speed_error))[0]
    if finite.size == 0:
        raise ValueError('no soft-landing samples in the log')
    return float(abs(log.speed_error[finite[-1]]))


def max_abs_voltage(log, t_from=None, t_to=None):
    """Return max |commanded winch voltage| over the window [V]."""
    mask = _mask(log, t_from, t_to)
    return float(np.max(np.abs(log.voltage[mask])))


# ----------------------------------------------------------------------------- estimator
def _estimate_errors(log, joints, t_from, t_to, rates=False):
    mask = _mask(log, t_from, t_to)
    if rates:
        err = (log.dq_est - log.dq_true)[mask][:, list(joints)]
    else:
        err = (log.q_est - log.q_true)[mask][:, list(joints)]
    err = err[np.all(np.isfinite(err), axis=1)]
    if err.size == 0:
        raise ValueError('no valid estimates in [%s, %s] s' % (t_from, t_to))
    return err


def estimator_rms_error(log, joints=(1, 2), t_from=None, t_to=None):
    """Return the RMS of q_est - q_true (valid samples, joints pooled) [rad]."""
    return float(np.sqrt(np.mean(_estimate_errors(log, joints, t_from, t_to) ** 2)))


def estimator_max_error(log, joints=(1, 2), t_from=None, t_to=None):
    """Return max |q_est - q_true| (valid samples) [rad]."""
    return float(np.max(np.abs(_estimate_errors(log, joints, t_from, t_to))))


def estimator_rate_rms_error(log, joints=(1, 2), t_from=None, t_to=None):
    """Return the RMS of dq_est - dq_true (valid samples, joints pooled) [rad/s]."""
    return float(np.sqrt(np.mean(_estimate_errors(log, joints, t_from, t_to, True) ** 2)))


def bias_error_at(log, t_at=None):
    """Return max over arms of |bias estimate - true gyro bias| at ``t_at`` [rad/s]."""
    index = int(np.argmin(np.abs(log.t - (log.t[-1] if t_at is None else t_at))))
    return float(np.max(np.abs(log.bias_est[index] - log.bias_true[index])))


def noise_reduction(log, t_from=None, t_to=None):
    """Return RMS(raw tilt error) / RMS(filtered angle error) of both arms' absolute angles.

    The accelerometer tilt (eq. 5.2) and the Kalman estimate are both compared with the
    true absolute arm angles (lower theta2, upper theta2 + theta3, ERRATA 46).
    """
    mask = _mask(log, t_from, t_to)
    true_abs = np.column_stack((log.q_true[:, 1], log.q_true[:, 1] + log.q_true[:, 2]))
    est_abs = np.column_stack((log.q_est[:, 1], log.q_est[:, 1] + log.q_est[:, 2]))
    raw = (log.raw_tilt - true_abs)[mask]
    filtered = (est_abs - true_abs)[mask]
    ok = np.all(np.isfinite(raw), axis=1) & np.all(np.isfinite(filtered), axis=1)
    raw_rms = np.sqrt(np.mean(raw[ok] ** 2))
    filtered_rms = np.sqrt(np.mean(filtered[ok] ** 2))
    return float(raw_rms / filtered_rms) if filtered_rms > 0.0 else math.inf


# ----------------------------------------------------------------------------- evaluation
UNIT_SCALE = {'deg': 1.0 / DEG, 'deg/s': 1.0 / DEG, 'mm': 1e3, 'mm/s': 1e3}
"""Display unit -> factor from SI."""


def display(value, unit):
    """Return ``value`` (SI) in the display ``unit`` (deg, deg/s, mm, mm/s or as is)."""
    return value * UNIT_SCALE.get(unit, 1.0)


class MetricResult:
    """One evaluated metric.

    Fields: ``name``, ``value`` (SI), ``bound`` (low, high), ``unit``, ``passed``,
    ``status`` ('pass' | 'FAIL' | 'KNOWN MISS' | 'known miss passed' | 'reported'),
    ``known_miss`` (reason or None), ``source``, ``error`` (str if it could not be
    evaluated).  'reported' = a value without a bound (``bound == (None, None)``), e.g. a
    thesis figure given for another load: printed, not judged.
    """

    __slots__ = ('name', 'value', 'bound', 'unit', 'passed', 'status', 'known_miss', 'source',
                 'error')

    def __init__(self, name, value, bound, unit, known_miss, source, error=None):
        """Evaluate pass/fail and the status."""
        self.name = name
        self.value = value
        self.bound = bound
        self.unit = unit
        self.known_miss = known_miss
        self.source = source
        self.error = error
        low, high = bound
        self.passed = (error is None and value is not None and not math.isnan(value)
                       and (low is None or value >= low) and (high is None or value <= high))
        if known_miss:
            self.status = 'KNOWN MISS' if not self.passed else 'known miss passed'
        elif low is None and high is None and self.passed:
            self.status = 'reported'
        else:
            self.status = 'pass' if self.passed else 'FAIL'

    @property
    def ok(self):
        """Return True if the row is as documented: pass, or a documented known miss.

        A documented miss that passes in this run ('known miss passed') is also accepted:
        the lab closed loop (stick-slip friction, estimator) is sensitive to small changes,
        so some documented lab_day misses come and go between revisions; the table flags
        them and the understood misses are asserted with their values in the tests.
        """
        return self.status in ('pass', 'KNOWN MISS', 'known miss passed', 'reported')

    def formatted(self):
        """Return (value, bound) as display strings."""
        unit = self.unit
        if self.error is not None:
            value = 'error: %s' % self.error
        else:
            value = _fmt(display(self.value, unit))
        low, high = self.bound
        if low is not None and high is not None:
            bound = '%s .. %s' % (_fmt(display(low, unit)), _fmt(display(high, unit)))
        elif high is not None:
            bound = '<= %s' % _fmt(display(high, unit))
        elif low is not None:
            bound = '>= %s' % _fmt(display(low, unit))
        else:
            bound = '-'
        if unit and bound != '-':
            bound += ' ' + unit
        return value, bound


def _fmt(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return 'nan'
    if math.isinf(value):
        return 'inf'
    if value != 0.0 and (abs(value) < 1e-2 or abs(value) >= 1e4):
        return '%.3e' % value
    return '%.4g' % value


def evaluate(scenario, log):
    """Evaluate every MetricSpec of ``scenario`` on ``log``; return a list of MetricResult.

    Metrics whose window lies beyond a shortened log are reported with an error (FAIL).
    """
    results = []
    for spec in scenario.metrics:
        function = globals().get(spec.function)
        if function is None:
            raise ValueError('scenario %r: unknown metric function %r'
                             % (scenario.name, spec.function))
        try:
            value = float(function(log, **spec.kwargs))
            error = None
        except ValueError as exc:
            value, error = float('nan'), str(exc)
        results.append(MetricResult(spec.name, value, spec.bound, spec.unit, spec.known_miss,
                                    spec.source, error))
    return results


def table(results, title=None):
    """Return the metric table as text (metric, value, bound, status)."""
    rows = [('metric', 'value', 'bound', 'status')]
    for r in results:
        value, bound = r.formatted()
        rows.append((r.name, value + (' ' + r.unit if r.unit and r.error is None else ''),
                     bound, r.status))
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = [] if title is None else [title]
    for number, row in enumerate(rows):
        lines.append('  '.join(cell.ljust(widths[i]) for i, cell in enumerate(row)).rstrip())
        if number == 0:
            lines.append('  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def all_ok(results):
    """Return True if every row is as documented (passes, known misses miss)."""
    return all(r.ok for r in results)
