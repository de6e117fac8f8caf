"""Scenario report: ``report.md`` with the metric table and thesis-style PNG figures.

:func:`write_report` takes one run (scenario, log, metric results) or several (e.g.
``lab_day`` with 16 kg and 6 kg) and writes into ``output_dir``:

* ``report.md``: per run the set-up, the metric table (metric, value, bound, status,
  source) and the figures;
* per run (``<scenario>_<preset>_<load>kg_``-prefixed PNGs, matplotlib Agg through
  :mod:`crane_bringup.plotting`):
  ``joints.png`` (Figs. 4.2a-4.4a: true angles, estimate, reference per arm),
  ``errors.png`` (Figs. 4.2b: q - x_d per arm), ``tip.png`` (Fig. 4.2c: tip path z over
  x), ``currents.png`` (Fig. 4.2d / 6.2d: current setpoints and K_i xi),
  ``winch.png`` (Fig. 4.7a-d: wire vs path, speed vs profile, voltage, errors; only if
  the run lowers the wire) and ``filters.png`` (Fig. 6.1: raw accelerometer tilt and gyro
  vs the filtered estimate and the truth, absolute arm angles/rates, ERRATA 46).

Angles are plotted in degrees, everything else SI.
"""

import math
import os

import numpy as np

from crane_bringup import metrics as metric_functions
from crane_bringup.plotting import plot_panels

DEG = 180.0 / math.pi
ARM_NAMES = ('lower arm (theta2)', 'upper arm (theta3)')


def figure_names(log):
    """Return the PNG file names :func:`write_report` writes for ``log`` (without folder)."""
    prefix = run_prefix(log)
    names = ['joints', 'errors', 'tip', 'currents']
    if has_winch_motion(log):
        names.append('winch')
    names.append('filters')
    return [prefix + name + '.png' for name in names]


def run_prefix(log):
    """Return the file-name prefix of a run: ``<scenario>_<preset>_<load>kg_``."""
    return '%s_%s_%gkg_' % (log.scenario, log.preset, log.load_mass_kg)


def has_winch_motion(log):
    """Return True if the run used the soft landing or moved the wire."""
    return bool(np.any(np.isfinite(log.path_error))
                or np.ptp(log.wire_on_reel) > 1e-3)


def _joint_panels(log):
    t = log.t
    panels = []
    for number, j in enumerate((1, 2)):
        series = [('reference', t, log.ref[:, j] * DEG), ('true', t, log.q_true[:, j] * DEG)]
        if log.feedback == 'estimator':
            series.append(('estimate', t, log.q_est[:, j] * DEG))
        panels.append({'series': series, 'ylabel': 'angle [deg]', 'title': ARM_NAMES[number]})
    return panels


def _error_panels(log):
    t = log.t
    err = log.q_true - log.ref
    big = np.nanmax(np.abs(err[:, 1:])) > 0.02
    scale, unit = (DEG, 'deg') if big else (1.0, 'rad')
    return [{'series': [('lower arm', t, err[:, 1] * scale), ('upper arm', t, err[:, 2] * scale)],
             'ylabel': 'q - x_d [%s]' % unit, 'title': 'tracking error (true state)'}]


def _current_panels(log):
    t = log.t
    return [{'series': [('lower actuator', t, log.currents[:, 1]),
                        ('upper actuator', t, log.currents[:, 2])],
             'ylabel': 'current [A]', 'title': 'actuator current setpoints'},
            {'series': [('K_i xi (g estimate)', t, log.g_hat)], 'ylabel': '[m/s^2]',
             'title': 'integral state'}]


def _winch_panels(log):
    t = log.t
    return [
        {'series': [('wire on reel', t, log.wire_on_reel), ('path L_d(s)', t, log.path_ref)],
         'ylabel': 'L [m]', 'title': 'wire on the reel vs path (Fig. 4.7a)'},
        {'series': [('wire speed', t, log.wire_speed), ('profile', t, log.speed_ref)],
         'ylabel': 'speed [m/s]', 'title': 'wire speed (paying out > 0) vs profile (Fig. 4.7b)'},
        {'series': [('voltage', t, log.voltage)], 'ylabel': 'V [V]',
         'title': 'motor voltage (Fig. 4.7c)'},
        {'series': [('path error [mm]', t, log.path_error * 1e3),
                    ('speed error [mm/s]', t, log.speed_error * 1e3)],
         'ylabel': 'error', 'title': 'path and speed error (Fig. 4.7d)'},
        {'series': [('load z', t, log.load_z)], 'ylabel': 'z [m]', 'title': 'load height'},
    ]


def _filter_panels(log):
    t = log.t
    true_abs = (log.q_true[:, 1], log.q_true[:, 1] + log.q_true[:, 2])
    est_abs = (log.q_est[:, 1], log.q_est[:, 1] + log.q_est[:, 2])
    true_rate = (log.dq_true[:, 1], log.dq_true[:, 1] + log.dq_true[:, 2])
    est_rate = (log.dq_est[:, 1], log.dq_est[:, 1] + log.dq_est[:, 2])
    panels = []
    for arm, label in enumerate(('lower arm', 'upper arm (absolute)')):
        panels.append({'series': [('accelerometer tilt', t, log.raw_tilt[:, arm] * DEG),
                                  ('Kalman estimate', t, est_abs[arm] * DEG),
                                  ('true', t, true_abs[arm] * DEG)],
                       'ylabel': 'angle [deg]', 'title': '%s orientation (Fig. 6.1a/b)' % label})
    # rates and biases from 1 s on: the filters' start-up transient would hide the rest
    late = t >= min(1.0, t[-1])
    t = t[late]
    true_rate = tuple(r[late] for r in true_rate)
    est_rate = tuple(r[late] for r in est_rate)
    for arm, label in enumerate(('lower arm', 'upper arm (absolute)')):
        panels.append({'series': [('gyro', t, log.raw_gyro[late, arm] * DEG),
                                  ('low-pass', t, log.rate_lowpass[late, arm] * DEG),
                                  ('low-pass - bias', t, est_rate[arm] * DEG),
                                  ('true', t, true_rate[arm] * DEG)],
                       'ylabel': 'rate [deg/s]', 'title': '%s rate (Fig. 6.1c/d)' % label})
    panels.append({'series': [('bias estimate lower', t, log.bias_est[late, 0] * DEG),
                              ('true bias lower', t, log.bias_true[late, 0] * DEG),
                              ('bias estimate upper', t, log.bias_est[late, 1] * DEG),
                              ('true bias upper', t, log.bias_true[late, 1] * DEG)],
                   'ylabel': '[deg/s]', 'title': 'gyro bias'})
    return panels


def write_figures(log, output_dir, title=''):
    """Write the PNGs of one run into ``output_dir``; return their file names."""
    os.makedirs(output_dir, exist_ok=True)
    prefix = run_prefix(log)
    written = []

    def panels(name, items, **options):
        path = os.path.join(output_dir, prefix + name + '.png')
        plot_panels(items, path, title=(title + ': ' if title else '') + name, **options)
        written.append(prefix + name + '.png')

    panels('joints', _joint_panels(log))
    panels('errors', _error_panels(log))
    tip_x, tip_z = log.tip[:, 0], log.tip[:, 2]
    panels('tip', [{'series': [('tip path', tip_x, tip_z)], 'ylabel': 'z [m]',
                    'title': 'crane tip (Fig. 4.2c)'}], xlabel='x [m]', sharex=False)
    panels('currents', _current_panels(log))
    if has_winch_motion(log):
        panels('winch', _winch_panels(log))
    panels('filters', _filter_panels(log))
    return written


def markdown_table(results):
    """Return the metric table as Markdown."""
    lines = ['| metric | value | bound | status | source |', '|---|---|---|---|---|']
    for r in results:
        value, bound = r.formatted()
        if r.error is None and r.unit:
            value += ' ' + r.unit
        status = r.status if r.ok else '**%s**' % r.status
        note = r.source
        if r.known_miss:
            note = (note + '; ' if note else '') + 'known miss: ' + r.known_miss
        note = note.replace('|', '/')
        lines.append('| %s | %s | %s | %s | %s |' % (r.name, value, bound, status, note))
    return '\n'.join(lines)


def write_report(logs, metrics, output_dir, scenario):
    """Write ``report.md`` and the figures; return the path of report.md.

    :param logs: a ScenarioLog or a list of them (one per run).
    :param metrics: the MetricResult list of the run, or a list of such lists.
    :param output_dir: folder (created).
    :param scenario: the Scenario, or a list (one per run).
    """
    if not isinstance(logs, (list, tuple)):
        logs, metrics, scenario = [logs], [metrics], [scenario]
    elif not isinstance(scenario, (list, tuple)):
        scenario = [scenario] * len(logs)
    if not (len(logs) == len(metrics) == len(scenario)):
        raise ValueError('need one metric list and scenario per log (%d logs, %d, %d)'
                         % (len(logs), len(metrics), len(scenario)))
    os.makedirs(output_dir, exist_ok=True)
    lines = ['# Scenario report: %s' % ', '.join(sorted({s.name for s in scenario})), '']
    for log, results, sc in zip(logs, metrics, scenario):
        ok = metric_functions.all_ok(results)
        passed = sum(r.status == 'pass' for r in results)
        known = sum(r.status == 'KNOWN MISS' for r in results)
        reported = sum(r.status == 'reported' for r in results)
        lines += [
            '## %s, preset %s, %g kg (%s)' % (sc.name, sc.preset, log.load_mass_kg, sc.figure),
            '',
            sc.description + '.',
            '',
            '- feedback: %s; seed %d; %.2f s simulated in %.2f s wall (real-time factor %.1f)'
            % (log.feedback, log.seed, log.duration_s, log.wall_time_s,
               log.duration_s / max(log.wall_time_s, 1e-9)),
            '- result: %d of %d metrics pass, %d known misses%s, %s'
            % (passed, len(results), known,
               ', %d reported without a bound' % reported if reported else '',
               'everything as documented' if ok else '**unexpected failures**'),
            '',
            markdown_table(results),
            '',
        ]
        if log.touchdowns:
            lines += ['- touchdowns (time s, speed m/s): ' + ', '.join(
                '(%.2f, %.4f)' % (t, v) for t, v in log.touchdowns), '']
        for result in getattr(log, 'landing_results', []):
            lines += ['- soft landing result: %s' % result.get('message', ''), '']
        title = '%s %s %gkg' % (sc.name, sc.preset, log.load_mass_kg)
        for name in write_figures(log, output_dir, title):
            lines += ['![%s](%s)' % (name, name), '']
    path = os.path.join(output_dir, 'report.md')
    with open(path, 'w') as handle:
        handle.write('\n'.join(lines))
    return path
