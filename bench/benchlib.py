"""Shared helpers of the bench scripts: figures with targets, statistics, process CPU.

Every bench script prints its figures for a human and, with ``--json PATH``, appends
them to ``PATH`` (one JSON object per line) for ``bench/run_all``, which prints the
table of every figure with its target and a pass/miss mark.

A figure is ``{key, label, value, unit, target, op, detail}``: ``op`` is ``'<='`` or
``'>='`` (``value op target`` passes) or ``None`` (printed only, no target).
"""

import json
import os
import statistics
import sys


def add_json_argument(parser):
    """Add ``--json PATH`` (append the figures as JSON lines) to an argparse parser."""
    parser.add_argument('--json', default=None, metavar='PATH',
                        help='append the figures to PATH as JSON lines (bench/run_all)')


def figure(key, label, value, unit, target=None, op=None, detail='', json_path=None):
    """Print one figure line and append it to ``json_path`` (if given); return the dict."""
    entry = {'key': key, 'label': label, 'value': value, 'unit': unit, 'target': target,
             'op': op, 'detail': detail}
    mark = verdict(entry)
    print('FIGURE %-58s %10s %-8s %s %s' % (
        label, format_value(value), unit,
        '' if op is None else 'target %s %s' % (op, format_value(target)), mark))
    if detail:
        print('       %s' % detail)
    if json_path:
        with open(json_path, 'a') as stream:
            stream.write(json.dumps(entry) + '\n')
    sys.stdout.flush()
    return entry


def verdict(entry):
    """Return 'pass', 'MISS' or '' (no target) for a figure dict."""
    op, value, target = entry['op'], entry['value'], entry['target']
    if op is None or target is None:
        return ''
    if value is None or value != value:
        return 'MISS'
    ok = value <= target if op == '<=' else value >= target
    return 'pass' if ok else 'MISS'


def format_value(value):
    """Return a short text of a number (3 significant digits, integers as they are)."""
    if value is None:
        return '-'
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return '%d' % value
    if value != value:
        return 'nan'
    if abs(value) >= 100:
        return '%.0f' % value
    if abs(value) >= 10:
        return '%.1f' % value
    return '%.2f' % value


def stats(values):
    """Return (min, median, max) of a non-empty sequence."""
    values = list(values)
    return min(values), statistics.median(values), max(values)


def describe(values, fmt='%.1f'):
    """Return 'all: a b c  min x  median y' for repeated measurements."""
    lo, med, _ = stats(values)
    return 'runs: %s  min %s  median %s' % (' '.join(fmt % v for v in values), fmt % lo,
                                            fmt % med)


def percentile(values, p):
    """Return the p-th percentile (0..100) by linear interpolation (numpy's default)."""
    data = sorted(values)
    if not data:
        return float('nan')
    position = (len(data) - 1) * p / 100.0
    low = int(position)
    high = min(low + 1, len(data) - 1)
    return data[low] + (data[high] - data[low]) * (position - low)


def clock_ticks():
    """Return the kernel clock ticks per second (utime/stime unit)."""
    return os.sysconf('SC_CLK_TCK')


def process_cpu_seconds(pid):
    """Return utime + stime of process ``pid`` [s] (None if it is gone)."""
    try:
        with open('/proc/%d/stat' % pid) as stream:
            fields = stream.read().rsplit(')', 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return None
    return (int(fields[11]) + int(fields[12])) / clock_ticks()


def group_cpu_seconds(pgid):
    """Return utime + stime summed over the live processes of process group ``pgid`` [s].

    Only the group given (one of ours: every node runs in its own group) is read; the
    scan of /proc reads the stat files and touches nothing.
    """
    total = 0.0
    for name in os.listdir('/proc'):
        if not name.isdigit():
            continue
        try:
            with open('/proc/%s/stat' % name) as stream:
                fields = stream.read().rsplit(')', 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
        if int(fields[2]) == pgid:          # field 5: pgrp
            total += (int(fields[11]) + int(fields[12])) / clock_ticks()
    return total


def machine():
    """Return 'N cores, <CPU model>' of this host."""
    model = 'unknown CPU'
    try:
        with open('/proc/cpuinfo') as stream:
            for line in stream:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    return '%d cores (nproc), %s' % (os.cpu_count() or 1, model)


def load_average():
    """Return the 1-minute load average as text (how busy the shared host was)."""
    try:
        return '%.2f' % os.getloadavg()[0]
    except OSError:
        return '?'


def realtime_lab(graph, env, log_dir, load_kg=6.0, composed=False):
    """Return the simulated lab as ``crane up`` runs it, for the real-time benches.

    ``crane_bringup.launcher.Lab`` on ``graph`` in real time (plant at 100 Hz), with
    ``load_kg`` on the plant and assumed by both controllers, teleop left out, node logs
    in ``log_dir/nodes.log``; ``composed``: every node in one container process (``crane
    up --composed``).  Not started.
    """
    from crane_bringup.launcher import Lab
    return Lab(graph, preset='lab', lockstep=False, env=env, output=None,
               log_path=os.path.join(log_dir, 'nodes.log'), skip=('teleop',),
               extra_parameters={'plant': {'load_mass': load_kg},
                                 'position_controller': {'load_mass': load_kg},
                                 'winch_controller': {'load_mass': load_kg}},
               composed=composed)


def stop_realtime_lab(lab, node, executor, context, lease):
    """Stop the lab's processes, then this process's ROS side (also if the stop failed).

    ``node`` (the bench's own rclpy node, or None) is destroyed, ``executor`` shut down,
    ``context`` shut down and the domain ``lease`` released
    (``crane_bringup.launcher.stop_lab_then_ros``).
    """
    from crane_bringup.launcher import stop_lab_then_ros
    stop_lab_then_ros(lab, executor, context, lease,
                      destroy=node.destroy_node if node is not None else None)
