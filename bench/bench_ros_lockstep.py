"""Benchmark the lab over ROS in lockstep: real-time factor of every node as a process.

Runs the first ``--seconds`` (60) of ``lab_day`` with :func:`crane_bringup.ros_scenario.
run_on_ros` (plant in lockstep with ``/clock``, sensor_driver, estimator,
position_controller, winch_controller, each its own process; the runner node publishes
the references and events) in a private ROS domain (``DomainLease``, LOCALHOST
discovery), with and without the runner's recorder (raw subscriptions of every topic,
MCAP writing), alternating, ``--repeat`` times each.  RTF = simulated seconds / wall
seconds of the run proper (start-up and the evaluation of the recording excluded).
Also prints the CPU seconds each node process used during the run (its process group,
/proc), which shows the bottleneck.  Issue target: RTF >= 5.  A third variant hosts every
node in one ``container`` process (``crane up --composed``; no target of its own: the
issue's figure is for one process per node).  The position controller's
stall guard and park rule are off (``NO_ZERO_CURRENT_HOLDS``): the same workload as the
tables before them.

Usage: python bench/bench_ros_lockstep.py [--seconds 60] [--repeat 2] [--json PATH]
(after ``source env.sh``).
"""

import argparse
import copy
import os
import sys
import tempfile

from crane_bringup import scenarios
from crane_bringup.ros_scenario import run_on_ros

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import (add_json_argument, describe, figure, group_cpu_seconds,  # noqa: E402
                      process_cpu_seconds)


NO_ZERO_CURRENT_HOLDS = {'position_controller': {'stall_timeout': 0.0, 'park_timeout': 0.0}}
"""The workload of the tables before the stall guard (bench_inprocess_lab's docstring): with
16 kg the guard holds the stalled arms at 0 A from 28 s on, the park rule arms in position."""


def run_once(seconds, record, preset='lab', load=16.0, composed=False):
    """Return (RTF, {node: CPU s during the run}, runner CPU s, wall s) of one lockstep run."""
    scenario = copy.copy(scenarios.build('lab_day', preset, load))
    scenario.duration_s = float(seconds)
    cpu = {}
    own = {}

    def start(lab):
        own['start'] = process_cpu_seconds(os.getpid())
        for process in lab.processes:
            cpu[process.node.name] = -group_cpu_seconds(process.pid)

    def end(lab):
        own['end'] = process_cpu_seconds(os.getpid())
        for process in lab.processes:
            cpu[process.node.name] += group_cpu_seconds(process.pid)

    with tempfile.TemporaryDirectory(prefix='bench_lockstep_') as folder:
        log = run_on_ros(scenario, folder, record=record, on_run_start=start, on_run_end=end,
                         node_parameters=NO_ZERO_CURRENT_HOLDS, composed=composed)
    return log.real_time_factor, cpu, own['end'] - own['start'], log.run_wall_time_s


def main(argv=None):
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='simulated seconds')
    parser.add_argument('--repeat', type=int, default=2, help='runs per variant')
    parser.add_argument('--no-record-only', action='store_true',
                        help='only the run without the recorder')
    parser.add_argument('--no-composed', action='store_true',
                        help='leave out the run with every node in one container process')
    add_json_argument(parser)
    args = parser.parse_args(argv)
    variants = (False,) if args.no_record_only else (False, True)
    if not args.no_composed:
        variants += ('composed',)
    rtf = {v: [] for v in variants}
    cpu = {v: [] for v in variants}
    labels = {False: 'without recorder', True: 'with recorder', 'composed': 'composed'}
    for _ in range(args.repeat):
        for variant in variants:
            value, nodes, runner, wall = run_once(args.seconds, variant is True,
                                                  composed=variant == 'composed')
            rtf[variant].append(value)
            nodes = dict(nodes, runner=runner)
            cpu[variant].append((nodes, wall))
            print('lockstep %g s lab_day %-17s RTF %5.2f  wall %5.1f s  CPU s: %s' % (
                args.seconds, labels[variant], value,
                wall, ', '.join('%s %.1f' % item for item in nodes.items())))
            sys.stdout.flush()
    best = max(rtf[False])
    nodes, wall = max(cpu[False], key=lambda item: args.seconds / item[1])
    share = ', '.join('%s %.0f%%' % (name, 100.0 * seconds / wall)
                      for name, seconds in sorted(nodes.items(), key=lambda kv: -kv[1]))
    detail = 'without recorder %s; CPU per process (best run, %% of one core): %s' % (
        describe(rtf[False], '%.2f'), share)
    if True in rtf:
        ratio = [a / b for a, b in zip(rtf[False], rtf[True])]
        detail += '; with recorder %s; without/with %s' % (describe(rtf[True], '%.2f'),
                                                           describe(ratio, '%.2f'))
    figure('ros_lockstep_rtf', 'ROS lockstep, all nodes as processes, %g s lab_day: RTF'
           % args.seconds, best, 'x', 5.0, '>=', detail, args.json)
    if True in rtf:
        figure('ros_lockstep_rtf_recorded', 'ROS lockstep with the runner recording every '
               'topic: RTF', max(rtf[True]), 'x', json_path=args.json)
    if 'composed' in rtf:
        nodes, wall = max(cpu['composed'], key=lambda item: args.seconds / item[1])
        figure('ros_lockstep_rtf_composed', 'ROS lockstep, all nodes in one container '
               'process (crane up --composed): RTF', max(rtf['composed']), 'x',
               detail='%s; CPU (best run, %% of one core): %s' % (
                   describe(rtf['composed'], '%.2f'), ', '.join(
                       '%s %.0f%%' % (name, 100.0 * seconds / wall)
                       for name, seconds in nodes.items())), json_path=args.json)
    return 0


if __name__ == '__main__':
    from crane_bringup.launcher import exit_on_sigterm
    exit_on_sigterm()      # a SIGTERM stops the node processes this bench started
    sys.exit(main())
