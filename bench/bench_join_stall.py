"""Benchmark the stall of the running lab when a bare participant joins (Fast DDS transports).

Starts the simulated lab in real time as ``crane up`` does (``crane_bringup.launcher.Lab``,
6 kg, teleop left out) in a private domain, with a probe node (this process) that
records the middleware reception time of every ``io/actuator_currents`` message.  Once
the loop runs, ``--joins`` bare participants join, one every ``--spacing`` s: processes
with nothing but ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (no
profile variables; ``crane_bringup.domains.start_bare_joiner``), what ``ros2 topic echo``
or ``ros2 param get`` in a plain shell are.  Each subscribes to ``io/actuator_currents``
and ``joint_states`` and asks the position controller for a parameter; 0.5 s after it
has both it gets SIGINT (Ctrl-C) or SIGKILL (``--end``: every second one by default).
Between two joiner starts the largest gap between two received commands is taken (a gap
counts in the window where it begins).  At
100 Hz the gap is 10 ms; above the position controller's ``state_timeout`` (0.1 s) the
loop has opened (the controller held on stale joint_states).

``--transport lab``: the lab's node processes take their Fast DDS settings themselves at
start-up (``crane_common.dds_transport``: UDPv4 only, no shared memory).
``--transport shared-memory``: the same nodes with a profile file in the environment that
sets only the discovery timing; a user's profile wins, so the nodes keep rmw_fastrtps's
LOCALHOST transports (shared memory + UDPv4).  Without ``--transport`` both run, each in
a child process of its own (a process's Fast DDS reads its profile once).

Usage: python bench/bench_join_stall.py [--joins 20] [--spacing 0.8]
[--end mixed|exit|kill] [--transport lab|shared-memory] [--json PATH] (after
``source env.sh``).
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import (add_json_argument, figure, load_average, realtime_lab,  # noqa: E402
                      stop_realtime_lab)

TRANSPORTS = ('shared-memory', 'lab')
#: The position controller's state_timeout default [ms]: a longer gap opens the loop.
STALL_MS = 100.0


def _end_joined(running, end):
    """End each joiner 0.5 s after it joined: SIGINT, SIGKILL, or alternately ('mixed')."""
    for index, joiner, lines, _, ended in running:
        if lines and not ended and joiner.poll() is None:
            ended.append(time.monotonic() + 0.5)
        if ended and time.monotonic() >= ended[0] and joiner.poll() is None:
            kill = end == 'kill' or (end == 'mixed' and index % 2)
            os.killpg(joiner.pid, signal.SIGKILL if kill else signal.SIGINT)


def _probe_environment(transport, domain_id, log_dir):
    """Return the lab's environment; give this process (the probe) the same DDS settings.

    ``shared-memory``: a profile file with the discovery timing only, in the environment.
    """
    from crane_bringup.domains import ros_environment
    from crane_common.dds_transport import (apply_lab_transport, PROFILE_VARIABLES,
                                            profile_xml, write_profile)
    env = ros_environment(domain_id)
    if transport == 'shared-memory':
        path = write_profile(profile_xml(udp_only=False), log_dir)
        for name in PROFILE_VARIABLES:
            env[name] = path
    # this process's participant (the probe) as the lab's nodes
    for name in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID') + PROFILE_VARIABLES:
        if name in env:
            os.environ[name] = env[name]
    apply_lab_transport()
    return env


def _run_joiners(executor, domain_id, namespace, joins, spacing_s, end):
    """Start ``joins`` bare joiners ``spacing_s`` apart, wait until all ended.

    Return (start times [s, system clock], [(index, joiner, lines, reader, ended)]).
    """
    from crane_bringup.domains import start_bare_joiner
    starts, running = [], []
    for index in range(joins):
        starts.append(time.time())
        joiner = start_bare_joiner(domain_id, namespace, 30.0)
        lines = []
        reader = threading.Thread(target=lambda j=joiner, out=lines: out.extend(j.stdout),
                                  daemon=True)
        reader.start()
        running.append((index, joiner, lines, reader, []))
        window_end = time.monotonic() + spacing_s
        while time.monotonic() < window_end:
            executor.spin_once(timeout_sec=0.02)
            _end_joined(running, end)
    deadline = time.monotonic() + 30.0
    while any(j.poll() is None for _, j, _, _, _ in running):
        executor.spin_once(timeout_sec=0.02)
        _end_joined(running, end)
        if time.monotonic() > deadline:
            raise RuntimeError('a joiner did not end')
    return starts, running


def _window_gaps(arrivals, bounds):
    """Return the largest gap [ms] between two arrivals in each window of ``bounds``."""
    received = [t for t in arrivals if t >= bounds[0]]
    pairs = list(zip(received, received[1:]))
    gaps = []
    for t0, t1 in zip(bounds, bounds[1:]):      # a gap counts where it begins
        gaps.append(1000.0 * max((b - a for a, b in pairs if t0 <= a < t1),
                                 default=0.0))
    return gaps


def measure(transport, joins, load_kg=6.0, log_dir=None, end='mixed', spacing_s=0.8):
    """Run the lab, let bare participants join ``joins`` times; return the gaps [ms].

    A joiner starts every ``spacing_s``; 0.5 s after it has received data and a parameter
    answer it gets SIGINT (``end`` 'exit': Ctrl-C), SIGKILL ('kill') or alternately both
    ('mixed').  Gap i is the largest in the window from start i to start i + 1 (the last:
    until every joiner has ended, plus 1 s).
    """
    from crane_bringup.domains import DomainLease
    lease = DomainLease()
    log_dir = log_dir or tempfile.mkdtemp(prefix='bench_join_')
    env = _probe_environment(transport, lease.domain_id, log_dir)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from crane_bringup.graph import load_graph
    from crane_common.qos import sensor_qos
    from crane_msgs.msg import ActuatorCurrents

    graph = load_graph()
    lab = realtime_lab(graph, env, log_dir, load_kg)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id, args=[])
    executor = SingleThreadedExecutor(context=context)
    topic = graph.namespace.rstrip('/') + '/io/actuator_currents'
    arrivals = []
    node = None
    gaps = []
    joined = []
    try:
        lab.start()
        node = rclpy.create_node('bench_join_probe', context=context)
        node.create_subscription(
            ActuatorCurrents, topic,
            lambda msg, info: arrivals.append(info['received_timestamp'] * 1e-9), sensor_qos())
        executor.add_node(node)

        def spin_for(seconds):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.02)

        deadline = time.monotonic() + 60.0
        while len(arrivals) < 100:
            if time.monotonic() > deadline or lab.dead():
                raise RuntimeError('the loop did not run within 60 s (dead: %s); logs in %s'
                                   % ([p.node.name for p in lab.dead()], log_dir))
            executor.spin_once(timeout_sec=0.05)
        spin_for(2.0)
        starts, running = _run_joiners(executor, lease.domain_id, graph.namespace, joins,
                                       spacing_s, end)
        spin_for(1.0)
        for _, joiner, lines, reader, _ in running:
            reader.join(5.0)
            joined.append(bool(lines))
        gaps = _window_gaps(arrivals, starts + [time.time()])
        dead = [p.node.name for p in lab.dead()]
    finally:
        stop_realtime_lab(lab, node, executor, context, lease)
    return {'gaps_ms': gaps, 'joined': joined, 'dead': dead, 'log_dir': log_dir}


def report(transport, result, json_path=None):
    """Print the figure of one transport."""
    gaps = result['gaps_ms']
    stalls = sum(1 for g in gaps if g > STALL_MS)
    figure('join_stall_%s_ms' % transport.replace('-', '_'),
           'bare participant joins the running lab (%s): largest command gap' % transport,
           max(gaps), 'ms', None, None,
           '%d of %d joins opened the loop (gap > %.0f ms); gaps %s ms; %d of %d joiners '
           'received data and a parameter answer; dead nodes: %s; host load average %s'
           % (stalls, len(gaps), STALL_MS, ' '.join('%.0f' % g for g in gaps),
              sum(result['joined']), len(gaps), ', '.join(result['dead']) or 'none',
              load_average()),
           json_path)


def main(argv=None):
    """Run the benchmark for one transport, or both in child processes."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--joins', type=int, default=20, help='joins per transport')
    parser.add_argument('--end', choices=('exit', 'kill', 'mixed'), default='mixed',
                        help="a joiner gets SIGINT ('exit'), SIGKILL ('kill') or, alternately, "
                             "both ('mixed', default) 0.5 s after it has joined")
    parser.add_argument('--spacing', type=float, default=0.8,
                        help='seconds between joiner starts (default 0.8)')
    parser.add_argument('--transport', choices=TRANSPORTS,
                        help='one transport in this process (default: both, one child each)')
    add_json_argument(parser)
    args = parser.parse_args(argv)
    if args.joins < 1:
        parser.error('--joins must be >= 1')
    if not args.spacing > 0:
        parser.error('--spacing must be > 0')
    if args.transport:
        result = measure(args.transport, args.joins, end=args.end, spacing_s=args.spacing)
        report(args.transport, result, args.json)
        return 0
    status = 0
    for transport in TRANSPORTS:
        command = [sys.executable, os.path.abspath(__file__), '--transport', transport,
                   '--joins', str(args.joins), '--end', args.end,
                   '--spacing', str(args.spacing)] + (['--json', args.json] if args.json else [])
        status = max(status, subprocess.call(command))
    return status


if __name__ == '__main__':
    from crane_bringup.launcher import exit_on_sigterm
    exit_on_sigterm()      # a SIGTERM stops the node processes this bench started
    sys.exit(main())
