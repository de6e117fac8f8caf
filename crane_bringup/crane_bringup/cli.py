"""The ``crane`` command: run the crane lab on a machine without ``ros2 launch``.

Sub-commands:

``crane up [--preset lab|thesis] [--hardware] [--lockstep] [--restart] [--duration S]``
    start every node of ``config/nodes.yaml`` as its own process, stream the logs
    with a ``[node]`` prefix, stop them all on Ctrl-C.
``crane nodes``
    print the node graph and the command line of every node.
``crane scenario NAME [--preset] [--output DIR] [--inprocess]``
    run a thesis experiment (lift, lower, sine, heave, soft_landing, filters, lab_day)
    on the live node graph in lockstep (or in-process), print its metric table and write
    report.md with figures into DIR.
``crane sweep``
    soft landings over a grid of load masses, in-process, in parallel.
``crane record OUTPUT`` / ``crane plot FILE SPEC...`` / ``crane replay FILE``
    record the running lab to MCAP, plot fields of a recording, replay its io/* topics
    in place of the plant (``crane <command> --help`` for the options).
"""

import argparse
import signal
import sys

from crane_bringup.graph import load_graph, PRESETS


def _add_common(parser):
    parser.add_argument('--preset', choices=PRESETS, default='lab',
                        help='physical parameter preset (ERRATA: lab = physically consistent, '
                             'thesis = reproduces the appendix code); default lab')


def cmd_up(args):
    """Start the lab and block until Ctrl-C (or --duration)."""
    from crane_bringup.launcher import Lab, print_line
    graph = load_graph(args.graph)
    lab = Lab(graph, preset=args.preset, simulation=not args.hardware, lockstep=args.lockstep,
              output=print_line, log_path=args.log)
    stopping = []

    def on_signal(signum, _frame):
        stopping.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_signal)
    names = ', '.join(node.name for node in lab.nodes)
    print_line('[crane] starting %d nodes in %s (preset %s%s): %s' % (
        len(lab.nodes), graph.namespace, args.preset,
        ', lockstep' if args.lockstep else '', names))
    try:
        lab.start()
        lab.watch(restart=args.restart, duration=args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        codes = lab.stop()
        print_line('[crane] stopped: ' + ', '.join(
            '%s (%s)' % (name, code) for name, code in codes.items()))
    return 0


def cmd_nodes(args):
    """Print the node graph."""
    from crane_bringup.graph import ros_arguments
    graph = load_graph(args.graph)
    for node in graph.select(simulation=not args.hardware):
        print('%s: ros2 run %s %s %s' % (node.name, node.package, node.executable, ' '.join(
            ros_arguments(node, graph.namespace, args.preset, args.lockstep))))
    return 0


def cmd_scenario(args):
    """Run a thesis scenario over ROS (default) or in-process; print metrics, write a report."""
    from crane_bringup import inprocess
    if args.inprocess:
        return inprocess.run(args)
    import os

    from crane_bringup import metrics
    from crane_bringup import scenarios as scenario_defs
    from crane_bringup.ros_scenario import print_progress, run_on_ros
    loads = args.load
    if loads is None:
        loads = [16.0, 6.0] if args.name == 'lab_day' else [None]
    output = args.output or os.path.join('output', args.name)
    logs, tables, scenario_list, status = [], [], [], 0
    for load in loads:
        scenario = scenario_defs.build(args.name, args.preset, load)
        if args.feedback:
            scenario.feedback = args.feedback
        run_dir = os.path.join(output, 'runs', '%s_%s_%gkg' % (
            scenario.name, args.preset, scenario.load_mass_kg))
        print('[crane] %s (%s, %g kg) over ROS in lockstep: %.0f s of sim time; node logs '
              'in %s' % (scenario.name, args.preset, scenario.load_mass_kg,
                         scenario.duration_s, os.path.join(run_dir, 'nodes.log')), flush=True)
        log = run_on_ros(scenario, run_dir, seed=args.seed,
                         progress=None if args.quiet else print_progress(),
                         isolated=not args.environment_domain)
        results = metrics.evaluate(scenario, log)
        print(metrics.table(results, '%s (%s, %g kg): %.1f s simulated in %.1f s (RTF %.1f, '
                            'lockstep over ROS); recording %s' % (
                                scenario.name, args.preset, scenario.load_mass_kg,
                                log.duration_s, log.run_wall_time_s, log.real_time_factor,
                                os.path.join(run_dir, 'recording'))))
        print(flush=True)
        if not metrics.all_ok(results):
            status = 1
        logs.append(log)
        tables.append(results)
        scenario_list.append(scenario)
    from crane_bringup.report import write_report
    path = write_report(logs, tables, output, scenario_list)
    print('[crane] report: %s' % path)
    return status


def build_parser():
    """Return the argument parser of ``crane``."""
    parser = argparse.ArgumentParser(prog='crane', description=__doc__.split('\n\n')[0])
    parser.add_argument('--graph', help='node graph YAML (default: installed nodes.yaml)')
    sub = parser.add_subparsers(dest='command', required=True)

    up = sub.add_parser('up', help='start the whole lab (Ctrl-C stops it)')
    _add_common(up)
    up.add_argument('--hardware', action='store_true',
                    help='leave the plant out: a hardware driver serves the io/* topics')
    up.add_argument('--lockstep', action='store_true',
                    help='simulated time in lockstep with the plant (as fast as possible)')
    up.add_argument('--restart', action='store_true', help='restart nodes that die')
    up.add_argument('--duration', type=float, help='stop after this many seconds')
    up.add_argument('--log', help='also append all node output to this file')
    up.set_defaults(func=cmd_up)

    nodes = sub.add_parser('nodes', help='print the nodes and their command lines')
    _add_common(nodes)
    nodes.add_argument('--hardware', action='store_true')
    nodes.add_argument('--lockstep', action='store_true')
    nodes.set_defaults(func=cmd_nodes)

    from crane_bringup import inprocess, plotting, recording, replay
    scenario = sub.add_parser(
        'scenario', help='run a thesis experiment on the live graph (lockstep) or in-process')
    inprocess.add_arguments(scenario)
    scenario.add_argument('--inprocess', action='store_true',
                          help='run the ROS-free cores wired together (no DDS, fast)')
    scenario.add_argument('--environment-domain', action='store_true',
                          help='run in the ROS_DOMAIN_ID of the environment (to watch it '
                               'with other tools) instead of a private leased domain')
    scenario.set_defaults(func=cmd_scenario)
    inprocess.add_sweep_arguments(sub.add_parser(
        'sweep', help='soft landings over a grid of load masses (in-process)'))
    sub.choices['sweep'].set_defaults(func=inprocess.run_sweep)
    recording.add_arguments(sub.add_parser(
        'record', help='record topics of the running lab to MCAP / a rosbag2 folder'))
    plotting.add_arguments(sub.add_parser('plot', help='PNG time plots from a recording'))
    replay.add_arguments(sub.add_parser(
        'replay', help='publish the recorded io/* topics in place of the plant'))
    return parser


def main(argv=None):
    """Entry point of the ``crane`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except FileNotFoundError as error:
        print('crane: %s' % error, file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
