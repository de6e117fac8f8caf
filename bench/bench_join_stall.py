"""Benchmark the stall of the running lab when a participant joins (Fast DDS transports).

Starts the simulated lab in real time as ``crane up`` does (``crane_bringup.launcher.Lab``,
6 kg, teleop left out) in a private domain, with a probe node (this process) that
records the middleware reception time of every ``io/actuator_currents`` message.  Once
the loop runs, a bare subscriber process - what ``ros2 topic echo`` is - joins ``--joins``
times (it subscribes to ``io/actuator_currents``, spins 2 s and exits); after each join
the largest gap between two received commands in the following 3 s is taken.  At
100 Hz the gap is 10 ms; above the position controller's ``state_timeout`` (0.1 s) the
loop has opened (the controller held on stale joint_states).

``--transport lab`` is the environment of the lab and of every test
(``crane_bringup.domains.ros_environment``: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and
config/fastdds_discovery.xml, whose default unicast locator keeps user data on UDP
127.0.0.1); ``--transport shared-memory`` is the same with that locator taken out of the
profile, i.e. Fast DDS's own data path, which under LOCALHOST includes the shared-memory
transport.  Without ``--transport`` both run, each in a child process of its own (a
process's Fast DDS reads its profile once).  Measured 2026-12-14 23:40-23:56 UTC:
shared-memory 2 of 6 joins stalled the publishers 0.30-0.34 s, lab 1 of 24 (180 ms).

Usage: python bench/bench_join_stall.py [--joins 8] [--transport lab|shared-memory]
[--json PATH] (after ``source env.sh``).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import (add_json_argument, figure, load_average, realtime_lab,  # noqa: E402
                      stop_realtime_lab)

TRANSPORTS = ('shared-memory', 'lab')
#: The position controller's state_timeout default [ms]: a longer gap opens the loop.
STALL_MS = 100.0

JOINER = '''
import sys, time
import rclpy
from crane_msgs.msg import ActuatorCurrents
rclpy.init()
node = rclpy.create_node('bench_joiner')
node.create_subscription(ActuatorCurrents, sys.argv[1], lambda msg: None, 10)
end = time.monotonic() + 2.0
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
node.destroy_node()
rclpy.shutdown()
'''


def measure(transport, joins, load_kg=6.0, log_dir=None):
    """Run the lab, let a subscriber join ``joins`` times; return the gaps after each [ms]."""
    from crane_bringup.domains import (DomainLease, PROFILE_VARIABLES, ros_environment,
                                       write_profile_without_udp_locator)
    lease = DomainLease()
    env = ros_environment(lease.domain_id)
    log_dir = log_dir or tempfile.mkdtemp(prefix='bench_join_')
    if transport == 'shared-memory':
        path = write_profile_without_udp_locator(
            os.path.join(log_dir, 'fastdds_without_udp_locator.xml'), env[PROFILE_VARIABLES[0]])
        for name in PROFILE_VARIABLES:
            env[name] = path
    # this process's participant (the probe) uses the same transports
    for name in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE',
                 'FASTDDS_DEFAULT_PROFILES_FILE', 'ROS_DOMAIN_ID'):
        if name in env:
            os.environ[name] = env[name]
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from crane_bringup.graph import load_graph
    from crane_description.ros_params import sensor_qos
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
        for _ in range(joins):
            t0 = time.time()
            joiner = subprocess.Popen([sys.executable, '-c', JOINER, topic], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True)
            try:
                end = time.monotonic() + 3.0
                while time.monotonic() < end or joiner.poll() is None:
                    executor.spin_once(timeout_sec=0.02)
                    if time.monotonic() > end + 30.0:
                        raise RuntimeError('the joiner did not exit')
            finally:
                if joiner.poll() is None:
                    os.killpg(joiner.pid, 9)
                    joiner.wait()
            window = [t for t in arrivals if t >= t0]
            gaps.append(1000.0 * max((b - a for a, b in zip(window, window[1:])),
                                     default=float('inf')))
            spin_for(0.5)
        dead = [p.node.name for p in lab.dead()]
    finally:
        stop_realtime_lab(lab, node, executor, context, lease)
    return {'gaps_ms': gaps, 'dead': dead, 'log_dir': log_dir}


def report(transport, result, json_path=None):
    """Print the figure of one transport."""
    gaps = result['gaps_ms']
    stalls = sum(1 for g in gaps if g > STALL_MS)
    figure('join_stall_%s_ms' % transport.replace('-', '_'),
           'participant joins the running lab (%s): largest command gap' % transport,
           max(gaps), 'ms', None, None,
           '%d of %d joins opened the loop (gap > %.0f ms); gaps %s ms; dead nodes: %s; '
           'host load average %s' % (stalls, len(gaps), STALL_MS,
                                     ' '.join('%.0f' % g for g in gaps),
                                     ', '.join(result['dead']) or 'none', load_average()),
           json_path)


def main(argv=None):
    """Run the benchmark for one transport, or both in child processes."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--joins', type=int, default=8, help='joins per transport')
    parser.add_argument('--transport', choices=TRANSPORTS,
                        help='one transport in this process (default: both, one child each)')
    add_json_argument(parser)
    args = parser.parse_args(argv)
    if args.joins < 1:
        parser.error('--joins must be >= 1')
    if args.transport:
        report(args.transport, measure(args.transport, args.joins), args.json)
        return 0
    status = 0
    for transport in TRANSPORTS:
        command = [sys.executable, os.path.abspath(__file__), '--transport', transport,
                   '--joins', str(args.joins)] + (['--json', args.json] if args.json else [])
        status = max(status, subprocess.call(command))
    return status


if __name__ == '__main__':
    from crane_bringup.launcher import exit_on_sigterm
    exit_on_sigterm()      # a SIGTERM stops the node processes this bench started
    sys.exit(main())
