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
   recording (:mod:`crane_bringup.recorded_log`), so the metrics are computed from what a
   user could replay.
"""

import math
import os
import sys
import time

from crane_bringup import scenarios as scenario_defs
from crane_bringup.recorded_log import log_from_recording
from crane_bringup.scenario_log import ScenarioLog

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
        from crane_common.qos import command_qos, latched_qos, sensor_qos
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

    from crane_bringup import ros_scenario_sync as sync
    from crane_bringup.domains import use_lab_transport
    from crane_bringup.graph import load_graph
    from crane_bringup.launcher import stop_lab_then_ros

    os.makedirs(output_dir, exist_ok=True)
    graph = load_graph(namespace=namespace)
    lab, lease, domain_id = _make_lab(graph, scenario, seed, output_dir, isolated, output,
                                      node_parameters, composed)
    context = rclpy.Context()
    use_lab_transport()              # the runner's participant too (the nodes take their own)
    rclpy.init(context=context, domain_id=domain_id, args=[])
    recording_path = os.path.join(output_dir, 'recording')
    if os.path.exists(recording_path):
        import shutil
        shutil.rmtree(recording_path)
    runner = None
    executor = _executor(context, record)
    wall0 = time.perf_counter()
    try:
        lab.start()
        runner = _Runner(scenario, context, graph.namespace,
                         recording_path if record else None, progress)
        executor.add_node(runner.node)
        sync.wait_graph_up(runner, executor, graph.namespace, scenario.feedback,
                           startup_timeout_s, lab)
        # the recorder subscribes to every topic and matches its publishers before sample 0
        if runner.recorder is not None:
            sync.wait_recorder_matched(runner, executor, graph.namespace, startup_timeout_s)
        for k in range(LOOKAHEAD_PERIODS):
            runner.publish_for(k * scenario_defs.CONTROL_PERIOD_S)
        sync.release_plant(runner, executor, graph.namespace)
        run_wall = _run_to_end(runner, executor, lab, output_dir, on_run_start, on_run_end)
        # drain what is in flight: the recorder may lag the plant by many periods on a
        # loaded host, so wait (up to DRAIN_TIMEOUT_S) until every per-period topic it
        # records has reached the last sample, then a short margin for the rest
        if runner.recorder is not None:
            sync.drain_recorder(runner.recorder, executor, graph.namespace, runner.sim_ns)
        drain = time.monotonic() + 0.2
        while time.monotonic() < drain:
            executor.spin_once(timeout_sec=0.02)
        goals = _goal_results(runner)
    finally:
        stop_lab_then_ros(lab, executor, context, lease,
                          destroy=runner.destroy if runner is not None else None)
    log = log_from_recording(recording_path, scenario, graph.namespace) if record else \
        ScenarioLog({}, scenario=scenario.name, preset=scenario.preset,
                    load_mass_kg=scenario.load_mass_kg, feedback=scenario.feedback,
                    duration_s=scenario.duration_s,
                    control_period_s=scenario_defs.CONTROL_PERIOD_S)
    return _with_run_scalars(log, scenario, run_wall, time.perf_counter() - wall0, seed, goals)


def _with_run_scalars(log, scenario, run_wall, total_wall, seed, goals):
    """Set the scalars of the run over ROS on ``log`` (wall times, RTF, goals); return it."""
    log.wall_time_s = run_wall
    log.total_wall_time_s = total_wall
    log.run_wall_time_s = run_wall
    log.real_time_factor = scenario.duration_s / run_wall if run_wall > 0 else float('nan')
    log.seed = seed
    log.goals = goals
    log.backend = 'ros'
    return log


def _make_lab(graph, scenario, seed, output_dir, isolated, output, node_parameters, composed):
    """Return (Lab, DomainLease or None, domain id): the scenario's graph in lockstep."""
    from crane_bringup.domains import DomainLease, ros_environment
    from crane_bringup.launcher import Lab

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
    return lab, lease, domain_id


def _executor(context, record):
    """Return the runner's executor: single-threaded when it records, else events."""
    if record:
        # the recorder's raw subscriptions lost messages under the EventsExecutor (seen
        # in test_scenarios_over_ros: periods missing from the recording)
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    # 3-5x less CPU per callback; only spin_once / spin_until_future_complete with
    # timeouts are used (its spin() hangs in this build, ROS_ON_PYPI.md)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


def _run_to_end(runner, executor, lab, output_dir, on_run_start, on_run_end):
    """Spin until the plant has sent the scenario's last sample; return the wall time [s].

    Raises if the simulation stalls (no new sample for 20 s of wall time), naming the
    dead nodes.
    """
    wall_start = time.perf_counter()
    if on_run_start is not None:
        on_run_start(lab)
    end_ns = int(round(runner.scenario.duration_s * NS)) - int(round(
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
    return run_wall


def _goal_results(runner):
    """Return [(goal time [s], accepted)] of the SoftLand goals the runner sent."""
    goals = []
    for t_goal, fut in runner.goal_futures:
        handle = fut.result() if fut.done() else None
        goals.append((t_goal, bool(handle is not None and handle.accepted)))
    return goals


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
