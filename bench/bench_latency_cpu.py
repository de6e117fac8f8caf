"""Benchmark the lab over ROS in real time at 100 Hz: control latency and CPU of all nodes.

Starts the simulated lab as ``crane up`` does (``crane_bringup.launcher.Lab``: plant in
real time at 100 Hz with 1 ms physics, sensor_driver, estimator, position_controller,
winch_controller, each its own process in its own process group; teleop left out) in a
private ROS domain (``DomainLease``, LOCALHOST discovery), with a 6 kg load.  A probe
node (this process) plays the operator: on every ``io/adc`` sample stamped t_k it
publishes the sine reference sample for t_k + 10 ms on ``position_controller/reference``
(what ``crane scenario`` does; eq. 4.17 about the A.2 pose, 5 deg, pi/4 rad/s) and every
2 s a winch speed reference (+-0.05 m/s, 0).

Measured over ``--seconds`` (60) after a settling time:

* latency: the middleware receive time of ``io/actuator_currents`` stamped t_k (message
  info ``received_timestamp``, system clock) minus t_k, the plant's ``io/adc`` stamp (node
  clock = system clock in real time).  The path is plant -> io/adc -> sensor_driver ->
  imu/* -> estimator -> joint_states -> position_controller -> io/actuator_currents; p50,
  p99, max; and the same from the publish time of ``io/adc`` (``source_timestamp``), which
  leaves out how late the plant's tick itself came.
* missed control cycles: samples k whose currents did not arrive before the plant's next
  tick (the publish time of the next ``io/adc``), plus samples without an answer;
  and plant ticks that slipped (a gap of more than 1.5 periods between the publish times
  of two successive ``io/adc`` samples, ``source_timestamp``).
* CPU: utime + stime of every node's process group (/proc) over the window, as a share
  of one core, per node and summed (the probe is not included).

Issue targets: p50 <= 2 ms, p99 <= 5 ms, no cycle missed, all nodes <= 30 % of a core.

Two configurations, one after the other, each measured as above: ``processes`` (a
process per node, ``crane up``) and ``composed`` (every node in one container process,
``crane up --composed``: same nodes, names, parameters and topics).

Usage: python bench/bench_latency_cpu.py [--seconds 60] [--settle 5]
[--configurations processes composed] [--json PATH] (after ``source env.sh``).
"""

import argparse
import functools
import math
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import (add_json_argument, figure, group_cpu_seconds,  # noqa: E402
                      load_average, percentile, realtime_lab, stop_realtime_lab)
from graph_skeleton import skeleton_lab  # noqa: E402

PERIOD_NS = 10000000
CONFIGURATIONS = ('processes', 'composed', 'skeleton')
JOINTS = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']


class Probe:
    """Operator stand-in and latency probe (one rclpy node in its own context)."""

    def __init__(self, context, namespace, stages=False):
        import rclpy
        from crane_common.qos import command_qos, publisher_qos
        from crane_control.reference import SineReference
        from crane_msgs.msg import ActuatorCurrents, AdcFrame, JointReference
        from std_msgs.msg import Float64

        self.node = rclpy.create_node('bench_probe', namespace=namespace, context=context)
        self.sine = SineReference((0.0, math.radians(45.0), math.radians(-45.0)),
                                  (0.0, math.radians(5.0), math.radians(5.0)), math.pi / 4.0)
        self.pub_reference = self.node.create_publisher(
            JointReference, 'position_controller/reference', command_qos())
        self.pub_speed = self.node.create_publisher(Float64, 'winch/speed_reference',
                                                    command_qos())
        self._reference = JointReference
        self._float = Float64
        # deep reader queues: two answers arriving together (after a stall of this probe)
        # must not overwrite each other and count as a cycle without answer
        self.node.create_subscription(AdcFrame, 'io/adc', self._on_adc, publisher_qos())
        self.node.create_subscription(ActuatorCurrents, 'io/actuator_currents',
                                      self._on_currents, publisher_qos())
        self.stages = {}       # topic -> {stamp ns: publish (source) time ns}
        if stages:
            from sensor_msgs.msg import Imu, JointState
            for msg_type, topic in ((Imu, 'imu/upper_arm'), (JointState, 'joint_states')):
                self.stages[topic] = {}
                self.node.create_subscription(
                    msg_type, topic, functools.partial(self._on_stage, topic), publisher_qos())
            self.stages['io/actuator_currents'] = {}
        self.recording = False
        self.adc = {}          # stamp ns -> publish (source) time ns
        self.currents = {}     # stamp ns -> first receive time ns
        self.t0_ns = None
        self._speed_phase = None

    # (msg, info) without a default: rclpy passes the message info (its middleware
    # timestamps) only to a callback that cannot be called with the message alone.
    def _on_adc(self, msg, info):
        stamp = msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec
        if self.t0_ns is None:
            self.t0_ns = stamp
        if self.recording:
            self.adc[stamp] = info['source_timestamp'] if info else time.time_ns()
        t_next = (stamp + PERIOD_NS - self.t0_ns) * 1e-9
        ref = self.sine.sample(t_next)
        out = self._reference(name=JOINTS, position=list(ref.position),
                              velocity=list(ref.velocity), acceleration=list(ref.acceleration))
        next_ns = stamp + PERIOD_NS
        out.header.stamp.sec, out.header.stamp.nanosec = divmod(next_ns, 1000000000)
        self.pub_reference.publish(out)
        phase = int(t_next // 2.0) % 4
        if phase != self._speed_phase:
            self._speed_phase = phase
            self.pub_speed.publish(self._float(data=(0.05, 0.0, -0.05, 0.0)[phase]))

    def _on_currents(self, msg, info):
        if not self.recording:
            return
        stamp = msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec
        if stamp not in self.currents:
            self.currents[stamp] = info['received_timestamp'] if info else time.time_ns()
            if self.stages:
                self.stages['io/actuator_currents'][stamp] = info['source_timestamp']

    def _on_stage(self, topic, msg, info):
        if self.recording:
            stamp = msg.header.stamp.sec * 1000000000 + msg.header.stamp.nanosec
            self.stages[topic].setdefault(stamp, info['source_timestamp'])


STAGES = (('io/adc', 'imu/upper_arm', 'sensor_driver'), ('imu/upper_arm', 'joint_states',
                                                         'estimator'),
          ('joint_states', 'io/actuator_currents', 'position_controller'))


def stage_latencies(probe):
    """Return [(stage name, [ms])]: publish time of a stage's input -> of its output."""
    times = dict(probe.stages, **{'io/adc': probe.adc})
    out = []
    for source, target, name in STAGES:
        values = [(times[target][s] - times[source][s]) * 1e-6 for s in times[target]
                  if s in times[source]]
        out.append((name, values))
    delivery = [(probe.currents[s] - t) * 1e-6
                for s, t in probe.stages['io/actuator_currents'].items() if s in probe.currents]
    out.append(('delivery to the probe', delivery))
    return out


def _wait_until_up(probe, lab, executor, log_dir):
    """Spin until answers arrive (every node started and matched); at most 60 s."""
    deadline = time.monotonic() + 60.0
    probe.recording = True
    while not probe.currents:
        if time.monotonic() > deadline:
            raise RuntimeError('no io/actuator_currents within 60 s; logs in %s' % log_dir)
        if lab.dead():
            name = lab.dead()[0].node.name
            raise RuntimeError('node %s died; logs in %s' % (name, log_dir))
        executor.spin_once(timeout_sec=0.05)
    probe.recording = False


def _latency_figures(probe):
    """Return the latencies [ms], missed cycles, slipped ticks and publish lag of a run."""
    stamps = sorted(probe.adc)
    latencies = []
    from_publish = []
    missed = unanswered = 0
    for i, stamp in enumerate(stamps[:-1]):        # the last one's answer may be in flight
        arrival = probe.currents.get(stamp)
        if arrival is None:
            unanswered += 1
            continue
        latencies.append((arrival - stamp) * 1e-6)
        from_publish.append((arrival - probe.adc[stamp]) * 1e-6)
        if arrival > probe.adc[stamps[i + 1]]:       # after the plant's next tick
            missed += 1
    publish = [probe.adc[s] for s in stamps]
    gaps = [(b - a) * 1e-6 for a, b in zip(publish, publish[1:])]
    slipped = sum(1 for g in gaps if g > 1.5 * PERIOD_NS * 1e-6)
    lags = [(probe.adc[s] - s) * 1e-6 for s in stamps]
    return {
        'samples': len(stamps), 'latencies_ms': latencies, 'missed': missed,
        'from_publish_ms': from_publish,
        'unanswered': unanswered, 'slipped_ticks': slipped,
        'max_gap_ms': max(gaps) if gaps else float('nan'),
        'publish_lag_ms': (percentile(lags, 50), percentile(lags, 99)) if lags else None,
    }


def measure(seconds, settle_s, load_kg=6.0, log_dir=None, stages=False, composed=False,
            skeleton=False):
    """Run the real-time lab; return a dict of latencies [ms], misses and CPU shares.

    ``skeleton``: the processes of ``graph_skeleton.skeleton_lab`` instead of the lab's
    nodes.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from crane_bringup.domains import DomainLease, ros_environment
    from crane_bringup.graph import load_graph

    graph = load_graph()
    lease = DomainLease()
    env = ros_environment(lease.domain_id)
    log_dir = log_dir or tempfile.mkdtemp(prefix='bench_latency_')
    if skeleton:
        lab = skeleton_lab(graph, env, log_dir)
    else:
        lab = realtime_lab(graph, env, log_dir, load_kg, composed=composed)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id, args=[])
    executor = SingleThreadedExecutor(context=context)
    probe = None
    try:
        lab.start()
        probe = Probe(context, graph.namespace, stages=stages)
        executor.add_node(probe.node)
        _wait_until_up(probe, lab, executor, log_dir)
        end = time.monotonic() + settle_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        probe.adc.clear()
        probe.currents.clear()
        cpu0 = {p.node.name: group_cpu_seconds(p.pid) for p in lab.processes}
        wall0 = time.monotonic()
        probe.recording = True
        end = wall0 + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - wall0
        cpu = {p.node.name: (group_cpu_seconds(p.pid) - cpu0[p.node.name]) / wall
               for p in lab.processes}
        probe.recording = False
        dead = [p.node.name for p in lab.dead()]
    finally:
        stop_realtime_lab(lab, probe.node if probe is not None else None, executor, context,
                          lease)
    result = _latency_figures(probe)
    result.update({'cpu': cpu, 'wall_s': wall, 'dead': dead, 'log_dir': log_dir,
                   'stages': stage_latencies(probe) if stages else []})
    return result


def main(argv=None):
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='measured window [s]')
    parser.add_argument('--settle', type=float, default=5.0, help='settling time [s]')
    parser.add_argument('--stages', action='store_true',
                        help='also subscribe to imu/upper_arm and joint_states and print the '
                        'latency of each stage (publish -> publish); adds two readers')
    parser.add_argument('--configurations', nargs='+', choices=CONFIGURATIONS,
                        default=list(CONFIGURATIONS),
                        help='processes = a process per node (crane up), composed = every '
                             'node in one container process (crane up --composed), '
                             'skeleton = a process per node without the nodes\' code '
                             '(graph_skeleton.py: the middleware floor); default all '
                             'three, one after the other')
    add_json_argument(parser)
    args = parser.parse_args(argv)
    for configuration in args.configurations:
        report(configuration, measure(args.seconds, args.settle, stages=args.stages,
                                      composed=configuration == 'composed',
                                      skeleton=configuration == 'skeleton'), args.json)
    return 0


def report(configuration, r, json_path):
    """Print the figures of one configuration's run ``r`` (see :func:`measure`)."""
    key = '' if configuration == 'processes' else '_' + configuration
    where = {'processes': 'a process per node',
             'composed': 'composed in one process',
             'skeleton': 'skeleton graph, no node code'}[configuration]
    # the skeleton is no lab: its figures are the floor beside the lab's, without targets
    floor = configuration == 'skeleton'

    def target(value, op):
        return (None, None) if floor else (value, op)
    print('--- %s (%s)' % (configuration, where))
    lat = r['latencies_ms']
    p50, p99 = percentile(lat, 50), percentile(lat, 99)
    print('%d samples in %.1f s; dead nodes: %s; node logs: %s' % (
        r['samples'], r['wall_s'], ', '.join(r['dead']) or 'none', r['log_dir']))
    print('latency io/adc stamp -> io/actuator_currents received [ms]: p50 %.3f  p90 %.3f  '
          'p99 %.3f  max %.3f' % (p50, percentile(lat, 90), p99, max(lat) if lat else
                                  float('nan')))
    pub = r['from_publish_ms']
    print('latency io/adc published -> io/actuator_currents received [ms]: p50 %.3f  p99 %.3f'
          '  max %.3f' % (percentile(pub, 50), percentile(pub, 99),
                          max(pub) if pub else float('nan')))
    for name, values in r['stages']:
        print('stage %-22s [ms]: p50 %.3f  p90 %.3f  p99 %.3f  (%d samples)' % (
            name, percentile(values, 50), percentile(values, 90), percentile(values, 99),
            len(values)))
    if r['publish_lag_ms']:
        print('plant publish lag (io/adc source time - stamp) [ms]: p50 %.3f  p99 %.3f; '
              'largest gap between ticks %.2f ms' % (r['publish_lag_ms'] + (r['max_gap_ms'],)))
    detail = ('p90 %.3f, max %.3f ms over %d samples (%.0f s); from the io/adc publish time: '
              'p50 %.3f, p99 %.3f ms; plant publish lag behind its stamps p50 %.3f ms; host '
              'load average %s' % (percentile(lat, 90), max(lat) if lat else float('nan'),
                                   len(lat), r['wall_s'], percentile(pub, 50),
                                   percentile(pub, 99), (r['publish_lag_ms'] or (0.0,))[0],
                                   load_average()))
    figure('latency_p50_ms' + key, 'real time 100 Hz over ROS (%s): latency adc stamp -> '
           'currents, p50' % where, p50, 'ms', *target(2.0, '<='), detail, json_path)
    figure('latency_p99_ms' + key, 'real time 100 Hz over ROS (%s): latency adc stamp -> '
           'currents, p99' % where, p99, 'ms', *target(5.0, '<='), json_path=json_path)
    missed = r['missed'] + r['unanswered'] + r['slipped_ticks']
    figure('missed_cycles' + key, 'real time 100 Hz over ROS (%s): control cycles missed'
           % where, missed,
           'cycles', *target(0, '<='),
           'answer after the next tick %d, no answer %d, plant ticks slipped %d (of %d)'
           % (r['missed'], r['unanswered'], r['slipped_ticks'], r['samples']), json_path)
    total = 100.0 * sum(r['cpu'].values())
    shares = sorted(r['cpu'].items(), key=lambda kv: -kv[1])
    per_node = ', '.join('%s %.1f %%' % (name, 100.0 * share) for name, share in shares)
    figure('cpu_all_nodes_pct' + key, 'real time 100 Hz (%s): CPU of all nodes together'
           % where, total,
           '% core', *target(30.0, '<='), per_node + '; host load average %s' % load_average(),
           json_path)


if __name__ == '__main__':
    from crane_bringup.launcher import exit_on_sigterm
    exit_on_sigterm()      # a SIGTERM stops the node processes this bench started
    sys.exit(main())
