"""Start-up and drain of a lockstep scenario run over ROS (``ros_scenario.run_on_ros``).

Before sample 0 every node's topics must be matched (:func:`wait_graph_up`), the runner's
recorder must record every per-period topic from all its publishers
(:func:`wait_recorder_matched`), and the plant is released with the readers this process
sees (:func:`release_plant`); after the last sample the recorder catches up
(:func:`drain_recorder`).
"""

import time


def _own_subscriptions(node, topic):
    """Return how many subscriptions on ``topic`` are ``node``'s own (the recorder's)."""
    return sum(1 for sub in node.subscriptions if sub.topic_name == topic)


def wait_graph_up(runner, executor, namespace, feedback, timeout_s, lab):
    """Spin until every node's topics are matched (or raise naming what is missing).

    The runner's recorder subscribes to every topic under the namespace, the runner's own
    publishers included; those subscriptions are on this node and match at once, so they
    are not counted: a topic the runner publishes is up when a subscription of *another*
    node is matched to it (the controllers' reference, the winch's speed reference, the
    plant's driver time).  Counting the recorder let a run start before the position
    controller's reference subscription had matched: its first reference samples were
    lost and the arms sagged for ~10 periods (7 A peak instead of 2.5 A, seen in CI).
    """
    node = runner.node
    ns = namespace.rstrip('/')
    needs = [
        ('publisher', ns + '/io/actuator_currents'),
        ('publisher', ns + '/io/winch_command'),
        ('subscriber', ns + '/io/winch'),
    ]
    if feedback == 'estimator':
        needs += [('subscriber', ns + '/io/adc'), ('publisher', ns + '/joint_states'),
                  ('subscriber', ns + '/imu/lower_arm'), ('subscriber', ns + '/joint_states')]
    # the runner's publishers: matched to a subscription of another node
    streams = (runner.pub_reference, runner.pub_speed, runner.pub_driver_time)
    deadline = time.monotonic() + timeout_s
    missing = needs
    while time.monotonic() < deadline:
        missing = [(kind, topic) for kind, topic in needs
                   if (node.count_publishers(topic) if kind == 'publisher'
                       else node.count_subscribers(topic) - _own_subscriptions(node, topic))
                   <= 0]
        missing += [('matched subscriber', pub.topic_name) for pub in streams
                    if pub.get_subscription_count()
                    - _own_subscriptions(node, pub.topic_name) <= 0]
        if not missing and runner.soft_land.server_is_ready():
            return
        dead = lab.dead()
        if dead:
            raise RuntimeError('node %s exited during start-up (exit code %s)' % (
                dead[0].node.name, dead[0].popen.returncode))
        executor.spin_once(timeout_sec=0.05)
    raise RuntimeError('the lab did not come up within %.0f s; missing: %s' % (
        timeout_s, ', '.join('%s on %s' % m for m in missing) or 'the soft_land server'))


def wait_recorder_matched(runner, executor, namespace, timeout_s):
    """Spin until the recorder records every per-period topic from all its publishers.

    The recorder subscribes once it sees a publisher in the graph; its subscription then
    needs the DDS match with each publisher before it receives anything.  Without this
    wait a run could start with the controllers' outputs of the first samples missing
    from the recording.  Raises naming the topics still unmatched at ``timeout_s``.
    """
    recorder = runner.recorder
    ns = namespace.rstrip('/')
    node = runner.node
    deadline = time.monotonic() + timeout_s
    while True:
        recorder.discover()
        subscriptions = getattr(recorder, '_subscriptions', {})
        unmatched = []
        for relative in PER_PERIOD_TOPICS:
            topic = ns + '/' + relative
            publishers = node.count_publishers(topic)
            entry = subscriptions.get(topic)
            if entry is None:
                if publishers:
                    unmatched.append(topic)
                continue
            if _subscription(entry).get_publisher_count() < publishers:
                unmatched.append(topic)
        if not unmatched:
            # this side's match does not mean the publishers' writers have matched the
            # recorder's readers yet (each side matches when the other's endpoint
            # announcement arrives; seen: a winch_command of sample 0 not recorded although
            # the recorder had matched its writer); give them WRITER_MATCH_MARGIN_S
            settle = time.monotonic() + WRITER_MATCH_MARGIN_S
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.02)
            return
        if time.monotonic() >= deadline:
            raise RuntimeError('the recorder did not match the publishers of %s within %.0f s'
                               % (', '.join(unmatched), timeout_s))
        executor.spin_once(timeout_sec=0.05)


#: Wait after the recorder has matched every publisher, for their writers to match it [s].
WRITER_MATCH_MARGIN_S = 0.5


def _subscription(entry):
    return entry[0] if isinstance(entry, tuple) else entry


#: Topics published once per control period that a finished run's recording must hold up
#: to the last sample (relative to the graph's namespace).
PER_PERIOD_TOPICS = ('io/adc', 'io/winch', 'sim/joint_states', 'io/actuator_currents',
                     'io/winch_command', 'position_controller/status', 'winch/status')
#: Longest wall-clock wait for the recorder to catch up after the last sample [s].
DRAIN_TIMEOUT_S = 20.0


def drain_recorder(recorder, executor, namespace, last_ns, timeout_s=DRAIN_TIMEOUT_S):
    """Spin until the recorder holds every per-period topic up to ``last_ns`` (or timeout)."""
    ns = namespace.rstrip('/')
    topics = [ns + '/' + t for t in PER_PERIOD_TOPICS if ns + '/' + t in recorder.last_stamp_ns]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and last_ns is not None and any(
            recorder.last_stamp_ns.get(t, -1) < last_ns for t in topics):
        executor.spin_once(timeout_sec=0.02)


def _expected_readers(node, namespace):
    """Return lockstep_expected_readers entries: the subscriptions this node sees."""
    from crane_sim.plant_io import SAMPLE_TOPICS
    ns = namespace.rstrip('/')
    entries = []
    for topic in SAMPLE_TOPICS:
        full = topic if topic.startswith('/') else ns + '/' + topic
        entries.append('%s:%d' % (topic, node.count_subscribers(full)))
    return entries


def _parameter_client(node, node_name):
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(node, node_name)
    client.wait_for_services(timeout_sec=10.0)
    return client


def release_plant(runner, executor, namespace):
    """Un-pause the lockstep plant, with the readers of its sample topics this node sees.

    Sample 0 goes out once the plant's writers have matched every reader this node sees
    (the plant's own graph view may lag: the chain then lost sample 0); both parameters
    are set in this order, in one request.  Raises if the plant does not take them.
    """
    from rclpy.parameter import Parameter

    client = _parameter_client(runner.node, namespace.rstrip('/') + '/plant')
    expected = _expected_readers(runner.node, namespace)
    future = client.set_parameters([
        Parameter('lockstep_expected_readers', value=expected),
        Parameter('paused', value=False)])
    executor.spin_until_future_complete(future, timeout_sec=10.0)
    if not future.done() or not all(r.successful for r in future.result().results):
        raise RuntimeError('could not start the plant (lockstep_expected_readers:=%s, '
                           'paused:=false): %s' % (expected, '; '.join(
                               r.reason for r in future.result().results) if future.done()
                               else 'no answer'))
