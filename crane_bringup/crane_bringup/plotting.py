r"""Time plots (PNG) of recorded topics: ``crane plot FILE SPEC ...`` and report figures.

Field spec syntax (one command-line argument = one subplot)::

    TOPIC:FIELD[+TOPIC:FIELD...]

* ``TOPIC`` is the recorded topic name, absolute (``/crane/sim/joint_states``) or a
  unique suffix of one (``sim/joint_states``).  Topic names never contain ``:``.
* ``FIELD`` is a field path with indices: ``position[1]``, ``position[lower_arm_joint]``
  (a name is looked up in the message's ``name`` / ``joints`` / ``channels`` array),
  ``wire_on_reel``, ``angular_velocity.z``, ``counts[gyro_lower_arm]``.
* ``+`` joins specs that share one axis (e.g. estimate vs. ground truth; index joints by
  name: the estimator's ``joint_states`` leaves out a joint without a valid estimate, so
  positions differ between the two topics)::

      crane plot run1 -o run1.png sim/load:point.z \\
          /crane/joint_states:position[lower_arm_joint]+sim/joint_states:position[lower_arm_joint]

Time axis: seconds from the start of the recording (first message, log time) unless
``--stamp`` (header stamps).  Rendering uses matplotlib's Agg backend (no display).

:func:`plot_series` and :func:`plot_panels` are the library entry points that scenario
reports reuse for thesis-style figures.
"""

import argparse
import os
import re
import sys

#: Default figure width [in] and height per subplot [in], resolution [dpi].
FIGURE_WIDTH_IN = 7.0
PANEL_HEIGHT_IN = 2.4
DPI = 120


def _pyplot():
    import matplotlib
    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt
    return plt


def _check_series(label, t, y):
    import numpy as np
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.shape != y.shape:
        raise ValueError('series %r: t has %d samples but y has %d' % (label, t.size, y.size))
    return t, y


def plot_panels(panels, path, title=None, xlabel='time [s]', width_in=FIGURE_WIDTH_IN,
                panel_height_in=PANEL_HEIGHT_IN, dpi=DPI, sharex=True):
    """Write a PNG with one subplot per panel, stacked, sharing the time axis.

    :param panels: list of dicts ``{'series': [(label, t, y), ...], 'ylabel': str,
        'title': str (optional)}``.
    :param path: output PNG path (folders are created).
    :return: the number of axes in the saved figure.
    """
    if not panels:
        raise ValueError('nothing to plot: no panels')
    for number, panel in enumerate(panels):
        if not panel.get('series'):
            raise ValueError('panel %d has no series' % number)
    plt = _pyplot()
    figure, axes = plt.subplots(len(panels), 1, sharex=sharex, squeeze=False,
                                figsize=(width_in, panel_height_in * len(panels) + 0.6))
    try:
        for axis, panel in zip(axes[:, 0], panels):
            for label, t, y in panel['series']:
                t, y = _check_series(label, t, y)
                axis.plot(t, y, label=label, linewidth=1.2)
            axis.set_ylabel(panel.get('ylabel') or '')
            if panel.get('title'):
                axis.set_title(panel['title'], fontsize='medium')
            axis.grid(True, alpha=0.35)
            axis.legend(loc='best', fontsize='small')
        axes[-1, 0].set_xlabel(xlabel)
        if title:
            figure.suptitle(title)
        figure.tight_layout()
        folder = os.path.dirname(os.path.abspath(os.fspath(path)))
        os.makedirs(folder, exist_ok=True)
        figure.savefig(path, dpi=dpi)
        count = len(figure.get_axes())
    finally:
        plt.close(figure)
    return count


def plot_series(series, path, title=None, ylabel=None, xlabel='time [s]', **options):
    """Write a PNG with every ``(label, t, y)`` of ``series`` on one axis.

    The building block of scenario report figures, e.g.
    ``plot_series([('reference', t, r), ('measured', t, y)], 'fig.png',
    title='Lower arm step', ylabel='theta2 [rad]')``.  Options: see :func:`plot_panels`.
    :return: the number of axes drawn (1).
    """
    return plot_panels([{'series': list(series), 'ylabel': ylabel}], path, title=title,
                       xlabel=xlabel, **options)


# -- specs -----------------------------------------------------------------------------------
def parse_spec(text):
    """Parse ``TOPIC:FIELD[+TOPIC:FIELD...]`` into a list of ``(topic, field)``."""
    specs = []
    for part in text.split('+'):
        topic, sep, field = part.strip().partition(':')
        if not sep or not topic or not field:
            raise ValueError('bad plot spec %r: expected TOPIC:FIELD, e.g. '
                             '/crane/sim/joint_states:position[1]' % part)
        specs.append((topic.strip(), field.strip()))
    return specs


def resolve_topic(topic, recorded):
    """Return the recorded topic named ``topic`` or uniquely ending in ``/topic``."""
    if topic in recorded:
        return topic
    suffix = '/' + topic.lstrip('/')
    matches = sorted(name for name in recorded if name.endswith(suffix))
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise ValueError('topic %s is not in the recording (topics: %s)'
                         % (topic, ', '.join(sorted(recorded))))
    raise ValueError('topic %s is ambiguous: %s' % (topic, ', '.join(matches)))


def axis_label(fields):
    """Return the y label of fields that share one axis.

    ``position`` for ``position[1]`` and ``position[2]``, else the paths joined by commas.
    """
    fields = sorted(set(fields))
    bases = {re.sub(r'\[[^\]]*\]', '', field) for field in fields}
    return bases.pop() if len(bases) == 1 and len(fields) > 1 else ', '.join(fields)


def plot_recording(path, specs, output, title=None, time_source='log', overlay=False):
    """Plot field specs of a recording into ``output`` (PNG); return the number of axes.

    :param specs: spec strings (:func:`parse_spec`), one subplot each (``overlay``: all
        on one axis).
    """
    import numpy as np

    from crane_bringup.recording import multi_series, recording_info
    if not specs:
        raise ValueError('no field spec given (e.g. /crane/sim/joint_states:position[1])')
    recorded = recording_info(path)['topics']
    groups = [[(resolve_topic(topic, recorded), field) for topic, field in parse_spec(spec)]
              for spec in specs]
    flat = [item for group in groups for item in group]
    data = iter(multi_series(path, flat, time_source=time_source))
    panels = []
    for group in groups:
        series = []
        for topic, field in group:
            t, y = next(data)
            if len(t) and not np.isfinite(y).any():
                # a missing index / name is NaN per message (an empty joint_states);
                # missing in every message, the spec names nothing there is to plot
                raise ValueError('%s:%s has no value in any of its %d messages (index or '
                                 'name out of range)' % (topic, field, len(t)))
            series.append(('%s %s' % (topic, field), t, y))
        panels.append({'series': series, 'ylabel': axis_label(field for _, field in group)})
    if overlay:
        panels = [{'series': [s for panel in panels for s in panel['series']],
                   'ylabel': axis_label(field for _, field in flat)}]
    xlabel = 'time [s] (%s)' % ('header stamp' if time_source == 'stamp'
                                else 'from recording start')
    return plot_panels(panels, output, title=title or os.path.basename(
        os.path.normpath(os.fspath(path))), xlabel=xlabel)


def list_fields(path, out=None):
    """Print every topic of a recording with its type, count and numeric fields."""
    out = out or sys.stdout
    from crane_bringup.recording import read_messages, recording_info
    info = recording_info(path)
    for topic, (type_name, count) in sorted(info['topics'].items()):
        fields = []
        for _t, _type, _log, msg in read_messages(path, topics=[topic]):
            fields = numeric_fields(msg)
            break
        print('%s [%s] %d messages' % (topic, type_name, count), file=out)
        for field in fields:
            print('    %s:%s' % (topic, field), file=out)


def numeric_fields(msg, prefix='', limit=12):
    """Return plottable field paths of one message (arrays: first ``limit`` indices)."""
    from crane_bringup.recording.series import _field_names
    paths = []
    for name in _field_names(msg):
        value = getattr(msg, name, None)
        path = prefix + name
        if isinstance(value, bool) or isinstance(value, (int, float)):
            paths.append(path)
        elif hasattr(value, 'sec') and hasattr(value, 'nanosec'):
            paths.append(path)
        elif isinstance(value, (str, bytes)) or value is None:
            continue
        elif hasattr(value, '__len__') and not hasattr(value, 'get_fields_and_field_types'):
            items = list(value)[:limit]
            for index, item in enumerate(items):
                if isinstance(item, (bool, int, float)) or hasattr(item, 'dtype'):
                    paths.append('%s[%d]' % (path, index))
        else:
            paths.extend(numeric_fields(value, path + '.', limit))
    return paths


# -- command line ----------------------------------------------------------------------------
def add_arguments(parser):
    """Add the ``crane plot`` arguments to an argparse (sub)parser."""
    parser.add_argument('recording', help='a .mcap file or rosbag2 folder')
    parser.add_argument('specs', nargs='*', metavar='TOPIC:FIELD[+TOPIC:FIELD]',
                        help='one subplot per argument; + overlays on one axis; e.g. '
                             '/crane/sim/joint_states:position[lower_arm_joint]')
    parser.add_argument('-o', '--output', help='PNG path (default <recording>.png)')
    parser.add_argument('--title', help='figure title (default: the recording name)')
    parser.add_argument('--stamp', action='store_true',
                        help='time axis from header stamps instead of receive times')
    parser.add_argument('--overlay', action='store_true', help='all specs on one axis')
    parser.add_argument('--list', action='store_true',
                        help='list the topics and plottable fields, plot nothing')
    parser.set_defaults(func=run)


def run(args):
    """Run ``crane plot``; return the exit code."""
    try:
        if args.list or not args.specs:
            list_fields(args.recording)
            if not args.list:
                print('crane plot: give at least one TOPIC:FIELD spec (listed above)',
                      file=sys.stderr)
                return 2
            return 0
        output = args.output or os.path.normpath(args.recording) + '.png'
        count = plot_recording(args.recording, args.specs, output, title=args.title,
                               time_source='stamp' if args.stamp else 'log',
                               overlay=args.overlay)
    except (ValueError, FileNotFoundError) as error:
        print('crane plot: %s' % error, file=sys.stderr)
        return 2
    print('[crane plot] wrote %s (%d axes)' % (output, count))
    return 0


def main(argv=None):
    """``python -m crane_bringup.plotting``: same as ``crane plot``."""
    parser = argparse.ArgumentParser(prog='crane plot', description=__doc__.split('\n')[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
