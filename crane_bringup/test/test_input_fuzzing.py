"""Input fuzzing: every topic every lab node subscribes to gets thousands of hostile messages.

One graph per package (the package's nodes plus the upstream nodes that feed them,
started as bringup does, real time).  For every node under test the test node
discovers its subscriptions (``get_subscriber_names_and_types_by_node``) and sends
:data:`MESSAGES_PER_TOPIC` messages per topic from a seeded
:class:`crane_bringup.testing.message_fuzzer.MessageFuzzer` (NaN, +-Inf, huge values, integer
rails, empty and wrong-length arrays, unknown / duplicate names, out-of-order,
duplicate, zero and future stamps, random messages) at :data:`RATE_PER_TOPIC_HZ`,
interleaved with the graph's own traffic; stamps follow the plant's time line
(:class:`~crane_bringup.testing.fuzzing.StreamClock`).  The nodes under test are fuzzed one
after the other (a phase per node), and in each phase the outputs of every node
under test are checked except on the topics being fuzzed (the test's own messages).
Hidden action topics (``*/_action/*``, handled inside rclpy) are not fuzzed.
Asserted per node:

* it stays alive and keeps publishing /diagnostics (~1 status per second);
* its main output never stops for more than :data:`MAX_GAP_S` while fuzzed (an
  event-driven node's rate follows its input, which the fuzzing changes: valid
  fuzzed samples add outputs, fuzzed future stamps make real samples stale) and its
  rate is back to >= :data:`MIN_RATE_AFTER` of the rate before, 1 s after;
* nothing it publishes holds NaN/Inf, no ``io/actuator_currents`` beyond +-7 A, no
  ``io/winch_command`` beyond +-24 V or with an invalid mode;
* its ``rejected_<topic>`` diagnostics counter grew for every fuzzed topic whose
  type can carry invalid content (everything but std_msgs/Bool).
"""

import time
import zlib

from crane_bringup.testing.fuzzing import (DiagnosticsMonitor, discover_inputs,
                                           discover_outputs, lab_entries, matching_qos,
                                           message_class, OutputChecker, RateMeter,
                                           rejection_key, start_entry, StreamClock,
                                           subscribers_matched)
from crane_bringup.testing.message_fuzzer import MessageFuzzer
from crane_msgs.msg import AdcFrame
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.realtime]

NAMESPACE = '/crane'
MESSAGES_PER_TOPIC = 1500
RATE_PER_TOPIC_HZ = 500.0
MAX_GAP_S = 0.5           # longest silence of a node's main output while fuzzed
MIN_RATE_AFTER = 0.7      # of the rate before, measured from 1 s after the fuzzing
RECOVERY_S = 2.2
SEED = 20261214

JOINT_NAMES = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']
#: Known names mixed into the generated string sequences, by message type.
NAME_HINTS = {
    'JointState': JOINT_NAMES, 'JointReference': JOINT_NAMES, 'ActuatorCurrents': JOINT_NAMES,
    'AdcFrame': ['gyro_lower_arm', 'gyro_upper_arm', 'accel_lower_arm', 'accel_upper_arm'],
    'DigitalInputs': ['lower_arm_joint/lower_stop', 'lower_arm_joint/upper_stop',
                      'upper_arm_joint/lower_stop', 'upper_arm_joint/upper_stop'],
}
#: Valid templates for topics nobody in the graph publishes.
TEMPLATES = {'Joy': lambda: Joy(axes=[0.0] * 8, buttons=[0] * 12)}

#: package -> (upstream nodes that feed it, nodes under test)
PACKAGES = {
    'crane_sim': ((), ('plant',)),
    'crane_estimation': (('plant',), ('sensor_driver', 'estimator')),
    'crane_control': (('plant', 'sensor_driver', 'estimator'), ('position_controller', 'teleop')),
    'crane_winch': (('plant',), ('winch_controller',)),
}
#: The output whose rate must be kept (event-driven nodes: follows their input).
STARTUP_S = 20.0                # longest wait for the outputs to flow before the baseline
PRIMARY_OUTPUT = {'plant': 'io/adc', 'sensor_driver': 'imu/lower_arm',
                  'estimator': 'joint_states', 'position_controller': 'io/actuator_currents',
                  'winch_controller': 'io/winch_command'}


def _topic(relative):
    return '%s/%s' % (NAMESPACE, relative)


def _wait_discovered(graph, names, timeout=20.0):
    """Spin until every node in ``names`` shows its subscriptions; return {name: inputs}."""
    found = {}

    def ready():
        for name in names:
            inputs = discover_inputs(graph.node, name, NAMESPACE)
            if inputs:
                found[name] = inputs
        return len(found) == len(names)
    graph.spin_until(ready, timeout, 'the subscriptions of %s' % ', '.join(names))
    graph.spin_for(0.5)       # late subscriptions (created after the first ones)
    return {name: discover_inputs(graph.node, name, NAMESPACE) for name in names}


#: Cases that do not pass reliably, and why (none at the moment).  The estimator case was
#: one until 2026-12-14: its joint_states reached this process at 0-1.3 Hz while the imu
#: topics were fuzzed, because forged samples with plausible stamps (5x the real rate)
#: were processed and drove the estimator to ~900 outputs/s, which this flooded process
#: could not take.  The estimator now rejects a sample stamped closer than
#: ``min_sample_interval`` (5 ms) to its stream's newest one (counted): 3 of 3 runs then
#: passed with 320-430 Hz during the phase and longest gaps of 0.25-0.30 s.
KNOWN_FLAKY = {}


@pytest.mark.parametrize('package', [
    pytest.param(p, marks=pytest.mark.xfail(strict=False, reason=KNOWN_FLAKY[p]))
    if p in KNOWN_FLAKY else p for p in sorted(PACKAGES)])
def test_fuzzed_inputs_are_rejected_and_counted(ros_graph, package):
    upstream, under_test = PACKAGES[package]
    entries = lab_entries()
    missing = [name for name in upstream + under_test if name not in entries]
    under_test = tuple(name for name in under_test if name in entries)
    if not under_test or any(name not in entries for name in upstream):
        pytest.skip('not installed / not in nodes.yaml: %s' % ', '.join(missing))
    clock = time.monotonic
    monitor = DiagnosticsMonitor(clock)
    status_times = {}

    def on_diagnostics(array):
        monitor(array)
        for status in array.status:
            status_times.setdefault(status.name, []).append(clock())
    ros_graph.collect(DiagnosticArray, '/diagnostics', 50).subscription.callback = \
        on_diagnostics
    stream_clock = StreamClock()
    ros_graph.node.create_subscription(AdcFrame, _topic('io/adc'), stream_clock, 10)
    processes = {name: start_entry(ros_graph, entries[name], NAMESPACE)
                 for name in upstream + under_test}
    inputs = _wait_discovered(ros_graph, under_test)
    fqns = {name: '%s/%s' % (NAMESPACE, name) for name in under_test}
    deadline = clock() + 8.0       # a node without /diagnostics is reported below
    while clock() < deadline and not all(f in monitor.latest for f in fqns.values()):
        ros_graph.executor.spin_once(timeout_sec=0.02)

    # outputs of the nodes under test, checked in every phase except where fuzzed
    checker = OutputChecker()
    # depth: this process takes its callbacks in bursts while it publishes (arrival gaps
    # of 0.28 s measured); depth 50 holds 0.23 s of a 220 Hz output, and what the reader
    # history drops looks like a silence of the node under test
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    fuzzed_now = set()
    meters = {}
    output_types = {}
    for name in under_test:
        output_types.update(discover_outputs(ros_graph.node, name, NAMESPACE))
    for name in under_test:
        primary = PRIMARY_OUTPUT.get(name)
        if primary and _topic(primary) in output_types:
            meters[name] = RateMeter(clock)
    meter_of_topic = {_topic(PRIMARY_OUTPUT[name]): meter for name, meter in meters.items()}
    # one subscription per output topic checks it and, for a primary output, feeds its
    # meter (a second subscription doubled the callbacks of this process, which also
    # publishes 1500 messages per second and must not fall behind)
    for topic, types in output_types.items():
        if '/_action/' in topic:
            continue

        def check(msg, info, topic=topic, meter=meter_of_topic.get(topic)):
            if meter is not None:
                meter(msg, info)
            if topic not in fuzzed_now:
                checker.check(topic, msg)
        ros_graph.node.create_subscription(message_class(types[0]), topic, check, reliable)
    # the chain is up when every primary output flows (a slow machine needs a few seconds
    # for discovery and the estimator warmup); a node that never publishes is reported
    # below as 'published nothing before fuzzing'
    deadline = clock() + STARTUP_S
    while clock() < deadline and not all(len(m.times) >= 10 for m in meters.values()):
        ros_graph.executor.spin_once(timeout_sec=0.02)

    failures = []
    report = []
    for name in under_test:
        topics = {topic: types[0] for topic, types in inputs[name].items()
                  if '/_action/' not in topic}
        # templates: a real message per input topic where the graph publishes one
        captured = {}
        capture_subs = []
        for topic, type_name in topics.items():
            def keep(msg, topic=topic):
                captured.setdefault(topic, msg)
            capture_subs.append(ros_graph.node.create_subscription(
                message_class(type_name), topic, keep, matching_qos(ros_graph.node, topic, 10)))
        baseline_start = clock()
        ros_graph.spin_for(1.5)
        baseline_end = clock()
        for sub in capture_subs:
            ros_graph.node.destroy_subscription(sub)
        before = monitor.counters(fqns[name])

        publishers, fuzzers = {}, {}
        for topic, type_name in sorted(topics.items()):
            cls = message_class(type_name)
            template = captured.get(topic)
            if template is None and cls.__name__ in TEMPLATES:
                template = TEMPLATES[cls.__name__]()
            fuzzers[topic] = MessageFuzzer(cls, seed=SEED + zlib.crc32(topic.encode()),
                                           template=template,
                                           names=NAME_HINTS.get(cls.__name__, ()),
                                           clock_ns=stream_clock.clock_ns)
            publishers[topic] = ros_graph.node.create_publisher(
                cls, topic, matching_qos(ros_graph.node, topic))
        ros_graph.spin_until(lambda: all(subscribers_matched(ros_graph.node, p)
                                         for p in publishers.values()), 10.0,
                             'subscribers on the fuzzed topics')
        fuzzed_now.clear()
        fuzzed_now.update(topics)
        fuzz_start = clock()
        period = 1.0 / RATE_PER_TOPIC_HZ
        next_round = fuzz_start
        for _ in range(MESSAGES_PER_TOPIC):
            for topic, publisher in publishers.items():
                publisher.publish(fuzzers[topic].next()[1])
            next_round += period
            while True:
                remaining = next_round - clock()
                ros_graph.executor.spin_once(timeout_sec=max(0.0, min(remaining, 0.005)))
                if remaining <= 0:
                    break
        fuzz_end = clock()
        for topic in topics:                   # leave the graph running, not estopped
            if topic.endswith('/estop'):
                publishers[topic].publish(Bool(data=False))
        ros_graph.spin_for(RECOVERY_S)
        after_end = clock()
        fuzzed_now.clear()
        for publisher in publishers.values():
            ros_graph.node.destroy_publisher(publisher)
        report.append('%s: %d messages per topic on %s in %.1f s' % (
            name, MESSAGES_PER_TOPIC, ', '.join(sorted(topics)), fuzz_end - fuzz_start))

        process = processes[name]
        fqn = fqns[name]
        if not process.alive():
            failures.append('%s died (exit %s) under fuzzing:\n%s' % (
                name, process.returncode, process.log_text(3000)))
            process.expected_exit = True      # reported; fuzz the other nodes still
            continue
        if fqn not in monitor.latest:
            failures.append('%s publishes no /diagnostics status named %s: rejected inputs '
                            'are not counted' % (name, fqn))
        else:
            window = [t for t in status_times.get(fqn, []) if fuzz_start <= t <= after_end]
            if len(window) < int(after_end - fuzz_start) - 1:
                failures.append('%s: only %d /diagnostics statuses in %.1f s of fuzzing + '
                                'recovery' % (name, len(window), after_end - fuzz_start))
            after = monitor.counters(fqn)
            report.append('  %s counters grew: %s' % (name, ', '.join(
                '%s +%d' % (k, v - before.get(k, 0)) for k, v in sorted(after.items())
                if v != before.get(k, 0))))
            for topic, type_name in sorted(topics.items()):
                if type_name == 'std_msgs/msg/Bool':
                    continue
                key = rejection_key(topic, NAMESPACE)
                grew = after.get(key, 0) - before.get(key, 0)
                report.append('  %s %s: %d rejected' % (name, key, grew))
                if grew <= 0:
                    failures.append('%s: diagnostics counter %s did not grow after %d hostile '
                                    'messages on %s (counters now: %s)' % (
                                        name, key, MESSAGES_PER_TOPIC, topic, after))
        meter = meters.get(name)
        if meter is not None:
            output = PRIMARY_OUTPUT[name]
            base = meter.rate(baseline_start, baseline_end)
            during = meter.rate(fuzz_start, fuzz_end)
            gap = meter.max_gap(fuzz_start, fuzz_end)
            recovered = meter.rate(fuzz_end + 1.0, after_end)
            report.append('  %s %s: %.1f Hz before, %.1f Hz during (longest gap %.3f s '
                          'published, %.3f s received here), %.1f Hz after' % (
                              name, output, base, during, gap,
                              meter.max_arrival_gap(fuzz_start, fuzz_end), recovered))
            if base <= 0.0:
                failures.append('%s published nothing on %s before fuzzing' % (name, output))
            else:
                if gap > MAX_GAP_S:
                    failures.append('%s: %s silent for %.3f s while fuzzed (> %.2f s)' % (
                        name, output, gap, MAX_GAP_S))
                if recovered < MIN_RATE_AFTER * base:
                    failures.append('%s: %s rate %.1f Hz after fuzzing < %.0f%% of %.1f Hz' % (
                        name, output, recovered, 100 * MIN_RATE_AFTER, base))
    for name, process in processes.items():
        if name not in under_test and not process.alive():
            failures.append('upstream node %s died (exit %s):\n%s' % (
                name, process.returncode, process.log_text(2000)))
    report.append('%d output messages checked' % checker.checked)
    if checker.violations:
        failures.append('invalid outputs (%d shown):\n  %s' % (
            len(checker.violations), '\n  '.join(checker.violations[:30])))
    print('\n'.join(report))
    assert not failures, '\n'.join(failures)
