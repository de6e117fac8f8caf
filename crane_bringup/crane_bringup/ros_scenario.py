"""Run a scenario against the live node graph, in lockstep sim time (``crane scenario``).

The same :class:`~crane_bringup.scenarios.Scenario` definitions as the in-process
runner (:mod:`crane_bringup.inprocess`), but every core runs inside its node and
talks over DDS:

1. A private ROS domain is leased (``crane_bringup.domains``) unless the caller
   asks for the environment's, and the graph of ``config/nodes.yaml`` is started
   with ``crane_bringup.launcher.Lab`` (the teleop node is left out: nobody holds a
   joystick): the plant in lockstep, *paused*, every other node with
   ``use_sim_time``; the plant gets the scenario's load, start pose, wire, ground
   and seed; the controllers the load mass they assume; with ``true_state``
   feedback the position controller's ``joint_states`` is remapped to
   ``sim/joint_states``.
2. The runner node waits until every node is up (its topics are matched), then
   un-pauses the plant.  For every ``io/adc`` sample ``t_k`` it publishes the reference
   sample for ``t_k+4`` (the controller queues future-stamped samples and applies
   each with the ``joint_states`` of its instant, so it has the exact sample even
   when this process is slow) and the events due by then (shaped targets, SoftLand
   goals, winch speed references, estop release), as the in-process runner applies
   them.  Events that carry no stamp (a SoftLand goal, a winch speed or brake, the
   estop release) instead hold the plant at the sample before their time until the
   controllers answered it, and go out before that time is released.
3. Every topic under the namespace is recorded (raw CDR) to a rosbag2 folder
   ``<output>/recording``; after the run the :class:`ScenarioLog` is built from the
   recording, so the metrics are computed from what a user could replay.
"""

import math
import os
import sys
import time

import numpy as np

from crane_bringup import scenarios as scenario_defs
from crane_bringup.inprocess import ScenarioLog, signal_arrays, SIGNALS

NS = 1000000000
PLANT_CLOCK_PERIOD = 5
"""The lockstep plant sends /clock with every 5th sample (``lockstep_clock_period``): each
node takes a fifth of the /clock messages, about a fifth of its CPU in these runs
(bench/README.md).  Every node is timed by the sample stamps; its clock, 0-40 ms behind
the newest sample, only times its timeouts (0.1 s and longer) and watchdogs."""
PERIOD_NS = int(round(scenario_defs.CONTROL_PERIOD_S * NS))
LOOKAHEAD_PERIODS = 4
"""Reference samples go out this many periods before their control instant (the
position controller queues future-stamped samples and applies each at its instant)."""


def _node_parameters(scenario, seed):
    """Return ``{node: {parameter: value}}`` for the scenario's set-up."""
    plant = {
        'load_mass': scenario.load_mass_kg,
        'initial_positions': list(scenario.initial_positions),
        'ground_height': scenario.ground_height,
        'seed': int(seed),
        'paused': True,
        'lockstep_timeout': 2.0,
        'lockstep_required_commands': ['io/actuator_currents', 'io/winch_command'],
        'lockstep_driver': True,
        'lockstep_clock_period': PLANT_CLOCK_PERIOD,
    }
    if scenario.initial_wire_on_reel is not None:
        plant['initial_wire_on_reel'] = float(scenario.initial_wire_on_reel)
    return {
        'plant': plant,
        'position_controller': {'load_mass': scenario.controller_load_mass_kg},
        'winch_controller': {'load_mass': scenario.controller_load_mass_kg},
    }


class _Runner:
    """The scenario driver node: references, events and the recording."""

    def __init__(self, scenario, context, namespace, recording_path, progress):
        import rclpy
        from crane_common.cdr_views import create_view_subscription
        from crane_common.ros_params import command_qos, latched_qos, sensor_qos
        from crane_msgs.action import SoftLand
        from crane_msgs.msg import AdcFrame, JointReference
        from rclpy.action import ActionClient
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool, Float64

        from crane_bringup.recording import Recorder

        self.scenario = scenario
        self.node = rclpy.create_node('crane_scenario', namespace=namespace, context=context)
        self.namespace = namespace
        self.progress = progress
        # a stream published ahead: KEEP_LAST 5 so that no sample is overwritten in flight
        self.pub_reference = self.node.create_publisher(
            JointReference, 'position_controller/reference', sensor_qos())
        self.pub_speed = self.node.create_publisher(Float64, 'winch/speed_reference',
                                                    command_qos())
        self.pub_estop = self.node.create_publisher(Bool, 'estop', latched_qos())
        # tells the lockstep plant up to which sample time everything is published
        self.pub_driver_time = self.node.create_publisher(Clock, 'lockstep/driver_time',
                                                          sensor_qos())
        self._clock = Clock
        self.soft_land = ActionClient(self.node, SoftLand, 'winch/soft_land')
        # The runner's ticks: io/adc, one per sample (/clock goes out with every
        # PLANT_CLOCK_PERIOD-th sample only); a view (crane_common.cdr_views), as the
        # nodes take their per-period topics
        create_view_subscription(self.node, AdcFrame, 'io/adc', self._on_sample, sensor_qos())
        self._msg = JointReference
        self._goal_type = SoftLand.Goal
        self._float = Float64
        self._bool = Bool
        self.events = scenario.events()
        self.next_event = 0
        self.manual_speed = None       # winch speed [m/s] of the active 'speed' action
        # A SoftLand goal starts its landing at the first io/winch sample the winch
        # controller handles after accepting it.  To start it at the event's sample as
        # in-process, the runner withholds everything from the event's time on (the plant
        # then waits at the sample before it, lockstep/driver_time), sends the goal once
        # the winch has answered that sample, and releases the rest on acceptance.
        self._deferred = []            # sample times [s] whose publish_for waits
        self._goal_in_flight = None    # send_goal future the withheld samples wait for
        self._withheld_driver_s = None  # lockstep/driver_time sent once the goal is in
        self.sim_ns = None
        self.goal_futures = []
        self.rejections = []
        prefix = namespace.rstrip('/') + '/'
        self.recorder = None if recording_path is None else Recorder(
            recording_path, node=self.node, namespace=namespace, use_sim_time=True,
            logger=lambda text: None, sample_clock_topics=[
                prefix + topic for topic in ('io/adc', 'io/digital', 'io/winch')])
        if scenario.estop_until_s > 0.0:
            self.pub_estop.publish(Bool(data=True))
        self._last_progress = -1

    def _stamp(self, t_s):
        from builtin_interfaces.msg import Time
        ns = int(round(t_s * NS))
        return Time(sec=ns // NS, nanosec=ns % NS)

    def publish_for(self, t_s):
        """Publish what the controllers need at sample time ``t_s`` (events, then stream)."""
        # in order: behind withheld samples, or withheld itself (it waits for a goal)
        if self._deferred or self._goal_in_flight is not None or not self._publish_for(t_s):
            self._deferred.append(t_s)

    def _answered_before(self, t_event):
        """Return True once the plant waits at the sample before ``t_event``, answered.

        Answered: both controllers' commands for that sample are in (seen by the
        recorder; without one, the io/adc sample alone).
        """
        before_ns = int(round((t_event - scenario_defs.CONTROL_PERIOD_S) * NS))
        if before_ns < 0:
            return True
        if self.sim_ns is None or self.sim_ns < before_ns:
            return False
        if self.recorder is None:
            return True
        prefix = self.namespace.rstrip('/') + '/'
        return all(self.recorder.last_stamp_ns.get(prefix + topic, -1) >= before_ns
                   for topic in ('io/actuator_currents', 'io/winch_command'))

    @property
    def waiting(self):
        """Return True while samples are withheld for a SoftLand goal."""
        return bool(self._deferred) or self._goal_in_flight is not None

    def poll(self):
        """Send a withheld goal when its time has come; release the samples on acceptance."""
        if self._goal_in_flight is not None:
            if not self._goal_in_flight.done():
                return
            self._goal_in_flight = None
            if self._withheld_driver_s is not None:
                self.pub_driver_time.publish(self._clock(clock=self._stamp(
                    self._withheld_driver_s)))
                self._withheld_driver_s = None
        while self._deferred and self._goal_in_flight is None:
            if not self._publish_for(self._deferred[0]):
                return
            self._deferred.pop(0)

    def _publish_for(self, t_s):
        """Publish for ``t_s``; return False if it waits for a SoftLand goal (see poll)."""
        events = self.events
        while self.next_event < len(events) and events[self.next_event][0] <= t_s + 1e-9:
            t_event, kind, payload = events[self.next_event]
            # Only a target carries a stamp (the controller queues it for its instant).
            # A winch action (a SoftLand goal, a Float64 speed) and the estop Bool do not:
            # sent ahead with the stream they acted 1-4 periods early.  They wait until the
            # controllers answered the sample before their time, then go out before that
            # time's lockstep/driver_time, so they act from t_event on, as in-process.
            if kind != 'target' and not self._answered_before(t_event):
                return False
            self.next_event += 1
            if kind == 'estop_release':
                self.pub_estop.publish(self._bool(data=False))
            elif kind == 'target':
                msg = self._msg(name=['base_joint', 'lower_arm_joint', 'upper_arm_joint'],
                                position=list(payload.position))
                msg.header.stamp = self._stamp(t_event)
                self.pub_reference.publish(msg)
            elif payload.kind == 'soft_land':
                goal = self._goal_type(distance=payload.distance_m,
                                       max_speed=payload.u_max_m_s)
                future = self.soft_land.send_goal_async(goal)
                self.goal_futures.append((t_event, future))
                self._goal_in_flight = future
            elif payload.kind == 'speed':
                self.manual_speed = payload.speed_m_s
            else:
                self.manual_speed = None
                self.pub_speed.publish(self._float(data=0.0))
        if self.manual_speed is not None:
            # winch/speed_reference is a stream: re-sent every period until the next winch
            # action, as the in-process runner does (the winch controller stops a reference
            # older than manual.reference_timeout)
            self.pub_speed.publish(self._float(data=self.manual_speed))
        ref = self.scenario.stream_sample(t_s)
        if ref is not None:
            msg = self._msg(name=['base_joint', 'lower_arm_joint', 'upper_arm_joint'],
                            position=list(ref.position), velocity=list(ref.velocity),
                            acceleration=list(ref.acceleration))
            msg.header.stamp = self._stamp(t_s)
            self.pub_reference.publish(msg)
        if self._goal_in_flight is not None:
            # lockstep/driver_time of t_s (which lets the plant publish sample t_s) goes
            # out once the goal is accepted (poll): the landing starts at that sample
            self._withheld_driver_s = t_s
            return True
        self.pub_driver_time.publish(self._clock(clock=self._stamp(t_s)))
        return True

    def _on_sample(self, msg):
        ns = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        if self.sim_ns is not None and ns <= self.sim_ns:
            return
        self.sim_ns = ns
        # the sample's index, and the time of the sample LOOKAHEAD_PERIODS ahead as the
        # in-process lab computes it (k * period): the stream is sampled at the same floats
        k = (ns + PERIOD_NS // 2) // PERIOD_NS
        self.publish_for((k + LOOKAHEAD_PERIODS) * scenario_defs.CONTROL_PERIOD_S)
        second = int(ns // NS)
        if self.progress is not None and second != self._last_progress:
            self._last_progress = second
            self.progress(ns / NS, self.scenario.duration_s)

    def destroy(self):
        """Close the recording and the node."""
        if self.recorder is not None:
            self.recorder.close()
        self.soft_land.destroy()
        self.node.destroy_node()


def _own_subscriptions(node, topic):
    """Return how many subscriptions on ``topic`` are ``node``'s own (the recorder's)."""
    return sum(1 for sub in node.subscriptions if sub.topic_name == topic)


def _wait_graph_up(runner, executor, namespace, feedback, timeout_s, lab):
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


def _wait_recorder_matched(runner, executor, namespace, timeout_s):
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


def run_on_ros(scenario, output_dir, seed=0, progress=None, isolated=True, output=None,
               startup_timeout_s=60.0, record=True, on_run_start=None, on_run_end=None,
               node_parameters=None, composed=False, namespace=None):
    """Run ``scenario`` on the live graph in lockstep; return its :class:`ScenarioLog`.

    :param output_dir: the rosbag2 recording goes to ``<output_dir>/recording``, the node
        logs to ``<output_dir>/nodes.log``.
    :param isolated: lease a private ROS domain (LOCALHOST discovery) so that other ROS
        processes on the host are neither seen nor disturbed; False = the environment's.
    :param output: callable for node log lines (None = only the log file).
    :param record: record every topic (the log is built from the recording); False =
        no recording (benchmarks): the returned log then has no signal arrays, only
        the run's scalars (``real_time_factor``, ``run_wall_time_s``, ``goals``, ...).
    :param on_run_start, on_run_end: optional ``callable(lab)`` called right after the
        plant is released and right after the last sample (e.g. to read the CPU time
        of the node processes, ``lab.processes``).
    :param node_parameters: ``{node: {parameter: value}}`` set on top of the scenario's
        (e.g. a study, a benchmark's fixed workload).
    :param composed: host every node in one ``container`` process (``crane up
        --composed``) instead of one process each.
    :param namespace: the lab's namespace (None: nodes.yaml's ``/crane``).
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from crane_bringup.domains import DomainLease, ros_environment, use_lab_transport
    from crane_bringup.graph import load_graph
    from crane_bringup.launcher import Lab, stop_lab_then_ros
    from rclpy.parameter import Parameter

    os.makedirs(output_dir, exist_ok=True)
    graph = load_graph(namespace=namespace)
    lease = DomainLease() if isolated else None
    env = ros_environment(lease.domain_id) if lease else dict(os.environ)
    domain_id = lease.domain_id if lease else int(os.environ.get('ROS_DOMAIN_ID', '0'))
    _, remaps = graph.feedback_remaps(scenario.preset, True, scenario.feedback)
    parameters = _node_parameters(scenario, seed)
    for node, values in (node_parameters or {}).items():
        parameters[node] = dict(parameters.get(node, {}), **values)
    lab = Lab(graph, preset=scenario.preset, lockstep=True, env=env, output=output,
              log_path=os.path.join(output_dir, 'nodes.log'),
              extra_parameters=parameters, skip=('teleop',), remaps=remaps,
              composed=composed)
    context = rclpy.Context()
    use_lab_transport()              # the runner's participant too (the nodes take their own)
    rclpy.init(context=context, domain_id=domain_id, args=[])
    recording_path = os.path.join(output_dir, 'recording')
    if os.path.exists(recording_path):
        import shutil
        shutil.rmtree(recording_path)
    runner = None
    if record:
        # the recorder's raw subscriptions lost messages under the EventsExecutor (seen
        # in test_scenarios_over_ros: periods missing from the recording)
        executor = SingleThreadedExecutor(context=context)
    else:
        # 3-5x less CPU per callback; only spin_once / spin_until_future_complete with
        # timeouts are used (its spin() hangs in this build, ROS_ON_PYPI.md)
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor(context=context)
    wall0 = time.perf_counter()
    try:
        lab.start()
        runner = _Runner(scenario, context, graph.namespace,
                         recording_path if record else None, progress)
        executor.add_node(runner.node)
        _wait_graph_up(runner, executor, graph.namespace, scenario.feedback,
                       startup_timeout_s, lab)
        # the recorder subscribes to every topic and matches its publishers before sample 0
        if runner.recorder is not None:
            _wait_recorder_matched(runner, executor, graph.namespace, startup_timeout_s)
        for k in range(LOOKAHEAD_PERIODS):
            runner.publish_for(k * scenario_defs.CONTROL_PERIOD_S)
        client = _parameter_client(runner.node, graph.namespace.rstrip('/') + '/plant')
        # sample 0 goes out once the plant's writers have matched every reader this node
        # sees (the plant's own graph view may lag: the chain then lost sample 0)
        # (set in this order, in one request)
        expected = _expected_readers(runner.node, graph.namespace)
        future = client.set_parameters([
            Parameter('lockstep_expected_readers', value=expected),
            Parameter('paused', value=False)])
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        if not future.done() or not all(r.successful for r in future.result().results):
            raise RuntimeError('could not start the plant (lockstep_expected_readers:=%s, '
                               'paused:=false): %s' % (expected, '; '.join(
                                   r.reason for r in future.result().results) if future.done()
                                   else 'no answer'))
        wall_start = time.perf_counter()
        if on_run_start is not None:
            on_run_start(lab)
        end_ns = int(round(scenario.duration_s * NS)) - int(round(
            scenario_defs.CONTROL_PERIOD_S * NS))
        last_progress_wall = time.monotonic()
        last_ns = -1
        while runner.sim_ns is None or runner.sim_ns < end_ns:
            executor.spin_once(timeout_sec=0.01 if runner.waiting else 0.05)
            runner.poll()
            if runner.sim_ns is not None and runner.sim_ns != last_ns:
                last_ns = runner.sim_ns
                last_progress_wall = time.monotonic()
            elif time.monotonic() - last_progress_wall > 20.0:
                dead = ', '.join(p.node.name for p in lab.dead()) or 'none'
                raise RuntimeError('simulation stalled at t = %.2f s (dead nodes: %s); see %s'
                                   % ((runner.sim_ns or 0) / NS, dead,
                                      os.path.join(output_dir, 'nodes.log')))
        run_wall = time.perf_counter() - wall_start
        if on_run_end is not None:
            on_run_end(lab)
        # drain what is in flight: the recorder may lag the plant by many periods on a
        # loaded host, so wait (up to DRAIN_TIMEOUT_S) until every per-period topic it
        # records has reached the last sample, then a short margin for the rest
        if runner.recorder is not None:
            _drain_recorder(runner.recorder, executor, graph.namespace, runner.sim_ns)
        drain = time.monotonic() + 0.2
        while time.monotonic() < drain:
            executor.spin_once(timeout_sec=0.02)
        goals = []
        for t_goal, fut in runner.goal_futures:
            handle = fut.result() if fut.done() else None
            goals.append((t_goal, bool(handle is not None and handle.accepted)))
    finally:
        stop_lab_then_ros(lab, executor, context, lease,
                          destroy=runner.destroy if runner is not None else None)
    if record:
        log = log_from_recording(recording_path, scenario, graph.namespace)
    else:
        log = ScenarioLog({}, scenario=scenario.name, preset=scenario.preset,
                          load_mass_kg=scenario.load_mass_kg, feedback=scenario.feedback,
                          duration_s=scenario.duration_s,
                          control_period_s=scenario_defs.CONTROL_PERIOD_S)
    log.wall_time_s = run_wall
    log.total_wall_time_s = time.perf_counter() - wall0
    log.run_wall_time_s = run_wall
    log.real_time_factor = scenario.duration_s / run_wall if run_wall > 0 else float('nan')
    log.seed = seed
    log.goals = goals
    log.backend = 'ros'
    return log


#: Topics published once per control period that a finished run's recording must hold up
#: to the last sample (relative to the graph's namespace).
PER_PERIOD_TOPICS = ('io/adc', 'io/winch', 'sim/joint_states', 'io/actuator_currents',
                     'io/winch_command', 'position_controller/status', 'winch/status')
#: Longest wall-clock wait for the recorder to catch up after the last sample [s].
DRAIN_TIMEOUT_S = 20.0


def _drain_recorder(recorder, executor, namespace, last_ns, timeout_s=DRAIN_TIMEOUT_S):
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


def _ns(stamp):
    return stamp.sec * NS + stamp.nanosec


def _by_name(names, values, order):
    index = {name: i for i, name in enumerate(names)}
    return [values[index[n]] if n in index and index[n] < len(values) else float('nan')
            for n in order]


#: The recorded topics (relative to the namespace) :func:`log_from_recording` reads.
LOG_TOPICS = ('sim/touchdown', 'sim/joint_states', 'joint_states', 'position_controller/status',
              'io/actuator_currents', 'io/winch', 'io/winch_command', 'winch/status',
              'sim/load', 'estimator/state', 'imu/lower_arm', 'imu/upper_arm', 'sim/gyro_bias')


def log_from_recording(path, scenario, namespace='/crane'):
    """Build a :class:`ScenarioLog` (rows = sample stamps) from a scenario recording."""
    from crane_bringup.recording import read_messages
    from crane_description.crane_model import CraneModel
    from crane_description.parameters import load_parameters

    ns = namespace.rstrip('/')
    joints = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
    nan = float('nan')
    per_topic = {}
    touchdowns = []
    wanted = [ns + '/' + topic for topic in LOG_TOPICS]
    # file order, only the topics the log is built from: every message is keyed by its
    # header stamp below, so the merge by log time is not needed (about half the time)
    for topic, _type, log_ns, msg in read_messages(path, topics=wanted, time_order=False):
        if topic == ns + '/sim/touchdown':
            touchdowns.append((log_ns, msg.data))
            continue
        header = getattr(msg, 'header', None)
        if header is None:
            continue
        per_topic.setdefault(topic[len(ns) + 1:] if topic.startswith(ns) else topic,
                             {})[_ns(header.stamp)] = msg
    touchdowns.sort()
    truth = per_topic.get('sim/joint_states', {})
    # the plant runs on while the runner drains and stops the graph: keep the scenario's span
    end_ns = int(round(scenario.duration_s * NS))
    stamps = sorted(stamp for stamp in truth if stamp < end_ns)
    model = CraneModel(load_parameters(scenario.preset))
    rows = {name: [] for name in SIGNALS}
    est = per_topic.get('joint_states', {})
    status = per_topic.get('position_controller/status', {})
    currents = per_topic.get('io/actuator_currents', {})
    winch = per_topic.get('io/winch', {})
    command = per_topic.get('io/winch_command', {})
    wstatus = per_topic.get('winch/status', {})
    load = per_topic.get('sim/load', {})
    estate = per_topic.get('estimator/state', {})
    imu_l = per_topic.get('imu/lower_arm', {})
    imu_u = per_topic.get('imu/upper_arm', {})
    gyro_bias = per_topic.get('sim/gyro_bias', {})
    touchdown = touchdowns[-1] if touchdowns else None
    for stamp in stamps:
        t = stamp / NS
        true = truth[stamp]
        q = _by_name(true.name, true.position, joints)
        rows['t'].append(t)
        rows['q_true'].append(q)
        rows['dq_true'].append(_by_name(true.name, true.velocity, joints))
        e = est.get(stamp)
        rows['q_est'].append(_by_name(e.name, e.position, joints) if e else [nan] * 3)
        rows['dq_est'].append(_by_name(e.name, e.velocity, joints) if e else [nan] * 3)
        s = status.get(stamp)
        if s is not None:
            rows['ref'].append(_by_name(s.joints, s.reference, joints))
            rows['ref_vel'].append(_by_name(s.joints, s.reference_velocity, joints))
            rows['z1'].append(_by_name(s.joints, s.z1, joints))
            rows['g_hat'].append(s.gravity_estimate)
            rows['holding'].append(bool(s.holding))
            rows['saturated'].append([bool(v) for v in _by_name(
                s.joints, [float(x) for x in s.saturated], joints)])
        else:
            for key in ('ref', 'ref_vel', 'z1'):
                rows[key].append([nan] * 3)
            rows['g_hat'].append(nan)
            rows['holding'].append(True)
            rows['saturated'].append([False] * 3)
        c = currents.get(stamp)
        rows['currents'].append(_by_name(c.joints, c.current, joints) if c else [nan] * 3)
        rows['tip'].append(list(model.tip_position(np.asarray(q))))
        w = winch.get(stamp)
        rows['wire_on_reel'].append(w.wire_on_reel if w else nan)
        rows['wire_speed'].append(w.wire_speed if w else nan)
        rows['motor_current'].append(w.motor_current if w else nan)
        cmd = command.get(stamp)
        rows['voltage'].append(cmd.voltage if cmd is not None and cmd.mode == 1 else 0.0)
        rows['winch_mode'].append(cmd.mode if cmd is not None else 0)
        ws = wstatus.get(stamp)
        landing = ws is not None and ws.mode == 2
        rows['path_ref'].append(ws.path_reference if landing else nan)
        rows['speed_ref'].append(ws.speed_reference if landing else nan)
        rows['path_error'].append(ws.path_error if landing else nan)
        rows['speed_error'].append(ws.speed_error if landing else nan)
        point = load.get(stamp)
        rows['load_z'].append(point.point.z if point else nan)
        rows['landed'].append(bool(touchdowns) and stamp >= touchdowns[0][0])
        st = estate.get(stamp)
        if st is not None and len(st.accel_angle) >= 2:
            rows['raw_tilt'].append(list(st.accel_angle[:2]))
            rows['rate_lowpass'].append(list(st.rate[:2]))
            rows['bias_est'].append(list(st.gyro_bias[:2]))
        else:
            rows['raw_tilt'].append([nan, nan])
            rows['rate_lowpass'].append([nan, nan])
            rows['bias_est'].append([nan, nan])
        gl, gu = imu_l.get(stamp), imu_u.get(stamp)
        rows['raw_gyro'].append([_imu_rate(gl), _imu_rate(gu)])
        bias = gyro_bias.get(stamp)
        rows['bias_true'].append([bias.vector.x, bias.vector.y] if bias else [nan, nan])
        rows['segment'].append(scenario.segment_at(t))
    arrays = signal_arrays(rows)
    return ScenarioLog(
        arrays, touchdown_speed=None if touchdown is None else touchdown[1],
        touchdown_time=None if touchdown is None else touchdown[0] / NS,
        touchdowns=[(t_ns / NS, speed) for t_ns, speed in touchdowns], landing_results=[],
        wall_time_s=float('nan'), scenario=scenario.name,
        preset=scenario.preset, load_mass_kg=scenario.load_mass_kg, seed=None,
        feedback=scenario.feedback, duration_s=scenario.duration_s,
        control_period_s=scenario_defs.CONTROL_PERIOD_S)


def _imu_rate(msg):
    """Return the pitch rate of a sensor_msgs/Imu [rad/s] (NaN if missing/unavailable)."""
    if msg is None or msg.angular_velocity_covariance[0] == -1.0:
        return float('nan')
    # the sensor_driver reports the arm pitch rate on the y axis (crane_estimation README)
    return msg.angular_velocity.y


def print_progress(stream=sys.stderr):
    """Return a progress callback writing ``scenario t / T (ETA)`` on a terminal only."""
    if not stream.isatty():
        return None
    start = time.monotonic()

    def progress(t_s, duration_s):
        elapsed = time.monotonic() - start
        eta = elapsed / t_s * (duration_s - t_s) if t_s > 0 else float('nan')
        stream.write('\r  sim %6.1f / %.0f s   ETA %s   ' % (
            t_s, duration_s, '--' if math.isnan(eta) else '%.0f s' % eta))
        stream.flush()
        if t_s >= duration_s - 1.0:
            stream.write('\n')
    return progress
