"""The ``crane`` command: run the crane lab on a machine without ``ros2 launch``.

Sub-commands:

``crane up [--preset lab|thesis] [--load KG] [--namespace NS] [--base-gyro] [--hardware] ...``
    start every node of ``config/nodes.yaml`` as its own process (``--composed``: all in
    one container process), stream the logs with a ``[node]`` prefix, stop them all on
    Ctrl-C.
``crane nodes``
    print the node graph and the command line of every node.
``crane scenario NAME [--preset] [--output DIR] [--inprocess] [--composed]``
    run a thesis experiment (lift, lower, sine, heave, soft_landing, filters, lab_day)
    on the live node graph in lockstep (or in-process), print its metric table and write
    report.md with figures into DIR.
``crane sweep``
    soft landings over a grid of load masses, in-process, in parallel.
``crane record OUTPUT`` / ``crane plot FILE SPEC...`` / ``crane replay FILE``
    record the running lab to MCAP, plot fields of a recording, replay its io/* topics
    in place of the plant (``crane <command> --help`` for the options).
"""

import signal
import sys

from crane_bringup import arguments
from crane_bringup.graph import load_graph, PRESETS
from crane_bringup.launcher import (child_process_groups, kill_process_groups,
                                    SIGTERM_CLEANUP_S)


def _add_common(parser):
    parser.add_argument('--preset', choices=PRESETS, default='lab',
                        help='physical parameter preset (ERRATA: lab = physically consistent, '
                             'thesis = reproduces the appendix code); default lab')


def _add_lab(parser):
    """Add ``--load`` and ``--namespace``: what every command that starts the lab takes."""
    parser.add_argument('--load', type=arguments.load_mass, default=None, metavar='KG',
                        help="load on the wire [kg], 0..200: the plant's true load and the "
                             "assumption of every controller (with --hardware: the "
                             "controllers'); default: the preset's (lab 0, thesis 16)")
    parser.add_argument('--namespace', type=arguments.namespace, default=None, metavar='NS',
                        help="namespace of every node and topic (e.g. /crane_a: two labs in "
                             "one domain do not hear each other); default: nodes.yaml's "
                             "/crane")


def _add_base_gyro(parser):
    parser.add_argument('--base-gyro', action='store_true',
                        help='fit the base gyro the thesis planned (Sec. 5.1.3): the plant '
                             'emulates it, the driver wires it, the base is then controlled '
                             'in closed loop (crane_control README)')


def _add_feedback(parser):
    from crane_bringup.graph import FEEDBACKS
    parser.add_argument('--feedback', choices=FEEDBACKS, default=None,
                        help="what the position controller closes its loop on: the "
                             "estimator's joint_states or the plant's sim/joint_states "
                             "(default: the preset's, nodes.yaml: lab estimator, thesis "
                             "true_state; the hardware: estimator)")


def _feedback_remaps(args, graph):
    """Return the node remaps of ``args.feedback``, or None after printing the error."""
    try:
        _, remaps = graph.feedback_remaps(args.preset, not args.hardware, args.feedback)
    except ValueError as error:
        print('crane: %s' % error, file=sys.stderr)
        return None
    return remaps


def feedback_lines(preset, remaps):
    """Return the ``crane up`` lines that say what the position controller runs on."""
    if remaps:
        return ["[crane] feedback: the position controller closes its loop on the plant's "
                'true state (joint_states:=sim/joint_states; --feedback estimator for the '
                'estimator)']
    if preset == 'thesis':
        return ['[crane] WARNING: preset thesis with the estimator in the loop: Table '
                "4.1's gains (A = -50) are unstable so in simulation (crane_bringup "
                'README, "Feedback per preset"); the thesis ran the lab with Table 6.3, '
                'preset lab']
    return []


def cmd_up(args):
    """Start the lab and block until Ctrl-C (or --duration)."""
    from crane_bringup.launcher import Lab, print_line
    graph = load_graph(args.graph, namespace=args.namespace)
    remaps = _feedback_remaps(args, graph)
    if remaps is None:
        return 2
    lab = Lab(graph, preset=args.preset, simulation=not args.hardware, lockstep=args.lockstep,
              output=print_line, log_path=args.log, composed=args.composed, remaps=remaps,
              extra_parameters=graph.switch_parameters(args.load, args.base_gyro,
                                                       not args.hardware))
    stopping = []

    def on_signal(signum, _frame):
        stopping.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_signal)
    # also when started with SIGINT ignored (a shell script's `crane up &`), so that
    # `kill -INT` stops the lab as Ctrl-C does
    signal.signal(signal.SIGINT, on_signal)
    names = ', '.join(node.name for node in lab.nodes)
    print_line('[crane] starting %d nodes in %s (preset %s, load %s%s%s): %s' % (
        len(lab.nodes), graph.namespace, args.preset,
        "the preset's" if args.load is None else '%g kg' % args.load,
        ', lockstep' if args.lockstep else '',
        ', composed in one process' if args.composed else '', names))
    for line in feedback_lines(args.preset, remaps):
        print_line(line)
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
    graph = load_graph(args.graph, namespace=args.namespace)
    remaps = _feedback_remaps(args, graph)
    if remaps is None:
        return 2
    switches = graph.switch_parameters(args.load, args.base_gyro, not args.hardware)
    for node in graph.select(simulation=not args.hardware):
        print('%s: ros2 run %s %s %s' % (node.name, node.package, node.executable, ' '.join(
            ros_arguments(node, graph.namespace, args.preset, args.lockstep,
                          switches.get(node.name), remaps=remaps.get(node.name)))))
    return 0


def _scenario_for(args, load):
    from crane_bringup import scenarios as scenario_defs
    scenario = scenario_defs.build(args.name, args.preset, load)
    if args.feedback:
        scenario.feedback = args.feedback
    return scenario


def _run_dir(args, output, scenario):
    import os
    return os.path.join(output, 'runs', '%s_%s_%gkg' % (
        scenario.name, args.preset, scenario.load_mass_kg))


def _run_one_load(args, output, scenario, progress):
    """Run ``scenario`` (one load of ``args.name``) over ROS in lockstep; return its log."""
    import os

    from crane_bringup.ros_scenario import run_on_ros
    run_dir = _run_dir(args, output, scenario)
    print('[crane] %s (%s, %g kg) over ROS in lockstep: %.0f s of sim time; node logs '
          'in %s' % (scenario.name, args.preset, scenario.load_mass_kg,
                     scenario.duration_s, os.path.join(run_dir, 'nodes.log')), flush=True)
    return run_on_ros(scenario, run_dir, seed=args.seed, progress=progress,
                      isolated=not args.environment_domain, composed=args.composed,
                      namespace=args.namespace)


def _load_worker(args, output, load, index, sim_times, results):
    """Child process of a parallel ``crane scenario``: one load, its log to ``results``."""
    import traceback

    from crane_bringup.supervision import bind_worker_to_supervisor
    bind_worker_to_supervisor()      # ends with `crane scenario` (SIGKILL too), its nodes too

    def progress(t_s, _duration_s):
        sim_times[index] = t_s
    from crane_bringup.launcher import exit_on_sigterm
    exit_on_sigterm()                # the parent terminates this run: stop its nodes
    try:
        scenario = _scenario_for(args, load)
        results.put((index, _run_one_load(args, output, scenario, progress), None))
    except BaseException:  # noqa: B902 - reported by the parent, with the traceback
        results.put((index, None, traceback.format_exc()))


#: Longest wait [s] of a parallel ``crane scenario`` for its run processes to end once
#: they have reported or were terminated: their own SIGTERM clean-up is bounded by
#: ``SIGTERM_CLEANUP_S`` (the 5 s more are its faulthandler fallback).
WORKER_JOIN_S = SIGTERM_CLEANUP_S + 5.0


def join_or_kill(workers, timeout_s):
    """Join the ``multiprocessing`` ``workers`` within ``timeout_s`` [s] in all.

    A worker still alive then is stuck (its clean-up hung): the process groups of its
    children (its node processes) are SIGKILLed first, as they would outlive it, then
    the worker.  Returns the workers that had to be killed.
    """
    import time
    deadline = time.monotonic() + timeout_s
    for worker in workers:
        worker.join(max(0.0, deadline - time.monotonic()))
    stuck = [worker for worker in workers if worker.is_alive()]
    for worker in stuck:
        groups = child_process_groups(worker.pid)
        print('[crane] run process %s (pid %d) did not end within %g s: SIGKILL to its '
              '%d node process group(s) %s and to it'
              % (worker.name, worker.pid, timeout_s, len(groups), groups),
              file=sys.stderr, flush=True)
        kill_process_groups(groups)
        worker.kill()
        worker.join(5.0)
    return stuck


def _run_loads_in_parallel(args, output, loads, durations):
    """Run every load in its own process (own leased domain); return their logs in order.

    A lockstep run is a chain (plant -> driver -> estimator -> controllers -> plant), so
    most of the time one node process computes and the others wait: two runs on two
    cores take little longer than one.  Progress (sim time per load, ETA) is shown on a
    terminal only.  ``durations`` [s]: the simulated time of each load's scenario.
    """
    import multiprocessing
    import queue
    import time

    context = multiprocessing.get_context('forkserver')
    # no lock: one writer per element, and a lock held by a worker interrupted in its
    # (Python) __enter__ by the parent's SIGTERM would block the other worker for good
    sim_times = context.Array('d', len(loads), lock=False)
    results = context.Queue()
    workers = [context.Process(target=_load_worker, name='crane-scenario-%g' % (load or 0),
                               args=(args, output, load, i, sim_times, results))
               for i, load in enumerate(loads)]
    show = sys.stderr.isatty() and not args.quiet
    start = time.monotonic()
    for worker in workers:
        worker.start()
    logs, errors = [None] * len(loads), {}
    try:
        while len(errors) + sum(log is not None for log in logs) < len(loads):
            try:
                index, log, error = results.get(timeout=0.5)
            except queue.Empty:
                if not any(w.is_alive() for w in workers) and results.empty():
                    break
            else:
                logs[index] = log
                if error is not None:
                    errors[index] = error
            if show:
                elapsed = time.monotonic() - start
                done = [min(t, d) for t, d in zip(sim_times, durations)]
                eta = max((elapsed / t * (d - t) if t > 0 else float('nan'))
                          for t, d in zip(done, durations))
                sys.stderr.write('\r  %s   ETA %s   ' % ('   '.join(
                    '%g kg: sim %5.1f / %.0f s' % (load, t, d)
                    for load, t, d in zip(loads, done, durations)),
                    '--' if eta != eta else '%.0f s' % eta))
                sys.stderr.flush()
    except BaseException:            # Ctrl-C, SIGTERM: every run stops its own nodes
        for worker in workers:
            if worker.is_alive():
                worker.terminate()
        raise
    finally:
        if show:
            sys.stderr.write('\n')
        join_or_kill(workers, WORKER_JOIN_S)
    for index, load in enumerate(loads):
        if logs[index] is None and index not in errors:
            errors[index] = 'the run process ended without a result (exit code %s)' % (
                workers[index].exitcode)
    for index, error in sorted(errors.items()):
        print('[crane] %s with %g kg failed:\n%s' % (args.name, loads[index], error),
              file=sys.stderr)
    return logs


def cmd_scenario(args):
    """Run a thesis scenario over ROS (default) or in-process; print metrics, write a report."""
    from crane_bringup import inprocess
    if args.inprocess:
        return inprocess.run(args)
    import os

    from crane_bringup import metrics
    from crane_bringup.ros_scenario import print_progress
    loads = args.load
    if loads is None:
        loads = [16.0, 6.0] if args.name == 'lab_day' else [None]
    if len(set(loads)) != len(loads):
        print('crane scenario: each --load once (the runs are named by their load): %s'
              % ', '.join('%g' % load for load in loads), file=sys.stderr)
        return 2
    output = args.output or os.path.join('output', args.name)
    scenario_list = [_scenario_for(args, load) for load in loads]
    jobs = args.jobs if args.jobs > 0 else min(len(loads), os.cpu_count() or 1)
    if args.environment_domain:
        jobs = 1                     # one shared domain: the runs would see each other
    if jobs > 1 and len(loads) > 1:
        if jobs < len(loads):
            print('[crane] --jobs %d < %d loads: running all %d at once' % (
                jobs, len(loads), len(loads)), file=sys.stderr)
        logs = _run_loads_in_parallel(args, output, loads,
                                      [scenario.duration_s for scenario in scenario_list])
    else:
        logs = [_run_one_load(args, output, scenario,
                              None if args.quiet else print_progress())
                for scenario in scenario_list]
    tables, reported, status = [], [], 0
    for scenario, log in zip(scenario_list, logs):
        if log is None:
            status = 1
            continue
        results = metrics.evaluate(scenario, log)
        print(metrics.table(results, '%s (%s, %g kg): %.1f s simulated in %.1f s (RTF %.1f, '
                            'lockstep over ROS); recording %s' % (
                                scenario.name, args.preset, scenario.load_mass_kg,
                                log.duration_s, log.run_wall_time_s, log.real_time_factor,
                                os.path.join(_run_dir(args, output, scenario),
                                             'recording'))))
        print(flush=True)
        if not metrics.all_ok(results):
            status = 1
        tables.append(results)
        reported.append(scenario)
    if not tables:
        return status
    from crane_bringup.report import write_report
    path = write_report([log for log in logs if log is not None], tables, output, reported)
    print('[crane] report: %s' % path)
    return status


def build_parser():
    """Return the argument parser of ``crane``."""
    parser = arguments.OneLineParser(prog='crane', description=__doc__.split('\n\n')[0])
    parser.add_argument('--graph', help='node graph YAML (default: installed nodes.yaml)')
    parser.add_argument('--debug', action='store_true',
                        help='an error also prints its Python traceback (as %s=1 does)'
                        % DEBUG_ENV)
    sub = parser.add_subparsers(dest='command', required=True)

    up = sub.add_parser('up', help='start the whole lab (Ctrl-C stops it)')
    _add_common(up)
    up.add_argument('--hardware', action='store_true',
                    help='leave the plant out: a hardware driver serves the io/* topics')
    up.add_argument('--lockstep', action='store_true',
                    help='simulated time in lockstep with the plant (as fast as possible)')
    up.add_argument('--composed', action='store_true',
                    help='host every node in one process (crane_bringup container, as a '
                         'component container does): same names, parameters and topics, '
                         'less CPU and latency than a process per node (bench/README.md)')
    up.add_argument('--restart', action='store_true',
                    help='restart nodes that die (with --composed: the container)')
    up.add_argument('--duration', type=arguments.positive_float,
                    help='stop after this many seconds')
    up.add_argument('--log', help='also append all node output to this file')
    _add_lab(up)
    _add_base_gyro(up)
    _add_feedback(up)
    up.set_defaults(func=cmd_up)

    nodes = sub.add_parser('nodes', help='print the nodes and their command lines')
    _add_common(nodes)
    nodes.add_argument('--hardware', action='store_true')
    nodes.add_argument('--lockstep', action='store_true')
    _add_lab(nodes)
    _add_base_gyro(nodes)
    _add_feedback(nodes)
    nodes.set_defaults(func=cmd_nodes)

    from crane_bringup import inprocess, plotting, recording, replay, sweep
    scenario = sub.add_parser(
        'scenario', help='run a thesis experiment on the live graph (lockstep) or in-process')
    inprocess.add_arguments(scenario)
    scenario.add_argument('--inprocess', action='store_true',
                          help='run the ROS-free cores wired together (no DDS, fast)')
    scenario.add_argument('--jobs', '-j', type=arguments.non_negative_int, default=0,
                          help='over ROS with several loads (lab_day: 16 and 6 kg): run '
                               'the loads at once, each in its own process and leased '
                               'domain (default 0 = one per load up to the core count; '
                               '1 = one after another)')
    scenario.add_argument('--composed', action='store_true',
                          help='over ROS: host every node in one container process (crane '
                               'up --composed) instead of one process each')
    scenario.add_argument('--environment-domain', action='store_true',
                          help='run in the ROS_DOMAIN_ID of the environment (to watch it '
                               'with other tools) instead of a private leased domain')
    scenario.add_argument('--namespace', type=arguments.namespace, default=None,
                          metavar='NS', help="over ROS: the lab's namespace (default: "
                          "nodes.yaml's /crane)")
    scenario.set_defaults(func=cmd_scenario)
    sweep.add_sweep_arguments(sub.add_parser(
        'sweep', help='soft landings over a grid of load masses (in-process)'))
    sub.choices['sweep'].set_defaults(func=sweep.run_sweep)
    recording.add_arguments(sub.add_parser(
        'record', help='record topics of the running lab to MCAP / a rosbag2 folder'))
    plotting.add_arguments(sub.add_parser('plot', help='PNG time plots from a recording'))
    replay.add_arguments(sub.add_parser(
        'replay', help='publish the recorded io/* topics in place of the plant'))
    return parser


def parse_arguments(argv=None):
    """Parse the command line (``sys.argv[1:]`` if None); exit 2 on a usage error."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        if getattr(args, 'specs', None) is not None and not any(
                text.startswith('-') for text in extra):
            # `crane plot REC SPEC -o OUT SPEC`: argparse ends a '*' positional at the
            # first option and leaves what follows unparsed
            args.specs += extra
        else:
            parser.parse_args(argv)      # argparse's own error (exit code 2)
    return args


def main(argv=None):
    """Entry point of the ``crane`` console script."""
    args = parse_arguments(argv)
    if argv is None:                 # the console script (not a test calling main)
        from crane_bringup.launcher import exit_on_sigterm
        # node processes are stopped on SIGTERM too; the parent of parallel runs waits
        # up to WORKER_JOIN_S for its run processes' own clean-up (bounded by theirs)
        exit_on_sigterm(cleanup_s=WORKER_JOIN_S + SIGTERM_CLEANUP_S)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print('crane %s: interrupted' % args.command, file=sys.stderr)
        return 130
    except Exception as error:  # noqa: B902 - one line: the command, the cause, the fix
        print(error_line(args, error), file=sys.stderr)
        return 2 if isinstance(error, (ValueError, OSError)) else 1


#: Environment variable: ``1`` = an error of ``crane`` also prints its traceback.
DEBUG_ENV = 'CRANE_DEBUG'


def error_line(args, error):
    """Return the one line that reports ``error`` of the command ``args.command``.

    ``crane <command>: <cause>; fix: <fix>``; with ``--debug`` (or ``CRANE_DEBUG=1``) the
    traceback is printed first.
    """
    import os
    if getattr(args, 'debug', False) or os.environ.get(DEBUG_ENV, '') not in ('', '0'):
        import traceback
        traceback.print_exc()
    cause = ' '.join(str(error).split()) or type(error).__name__
    fix = getattr(error, 'fix', None)
    if fix is None:
        if isinstance(error, (ValueError, OSError)):
            fix = 'check the arguments and the files named (crane %s --help)' % args.command
        else:
            cause = '%s: %s' % (type(error).__name__, cause)
            fix = ('an unexpected error: run crane --debug %s ... for the traceback and '
                   'report it' % args.command)
    return 'crane %s: %s; fix: %s' % (args.command, cause, fix)


if __name__ == '__main__':
    sys.exit(main())
