"""Fault injection on the full simulated lab (the ``crane up`` graph), with reaction times.

Test support (:mod:`crane_bringup.testing`), used by ``test_fault_injection.py``,
``test_fault_checks.py`` and ``test_bare_joins.py``.

:class:`FaultLab` starts the lab as ``crane up`` does (:class:`crane_bringup.launcher.Lab`
on :func:`crane_bringup.graph.load_graph`, real time, a leased private ROS domain)
with one difference at the hardware boundary: the plant publishes ``io/adc`` and
``io/digital`` on ``io/adc_raw`` / ``io/digital_raw`` (remapped), and the
man-in-the-middle node ``fault_relay`` (:mod:`crane_bringup.test_nodes.fault_relay`, its own
process and process group in the lab's domain, EventsExecutor) forwards every frame
to ``io/adc`` / ``io/digital``, corrupting it while a fault is set (a stuck ADC
channel, a stuck stop sensor): the fault model of a broken sensor or wire at the PLC
input.  Faults are the relay's runtime parameters ``stuck_adc`` / ``stuck_digital``,
set from this process with the SetParameters service (:meth:`FaultLab.set_faults`).
The plant exposes no fault-injection interface of its own; its ``ground_height``
parameter (settable at runtime) models a load landing early.  Processes are killed /
restarted by process group (SIGKILL of the one node's group; never by name).

Every scenario returns a :class:`FaultResult`: the fault, the expected reaction,
its deadline, the measured reaction time and pass/fail.

A participant that joins while the lab runs - the restarted plant, or a plain
``ros2 topic echo`` - must not stall the lab.  With Fast DDS's shared-memory transport in
a node's participant it did: every ``publish()`` of that participant waited in
``RTPSWriter::send_nts`` for the send-resources mutex, held while the shared-memory
channel to the newcomer was set up (0.30-0.36 s), and the controller held on stale
joint_states.  Every lab process therefore runs UDPv4 only
(``crane_common.dds_transport``, applied by each node at start-up; this module's
own participant through ``domains.use_lab_transport``); ``test_bare_joins.py`` and
``bench/bench_join_stall.py`` measure joins by bare participants.  The plant-restart check
still tells a drop into a reported hold (the designed reaction to stale data) from a jump.

What is measured: the time from the injection to the *reception in this process* of
the first message that shows the reaction.  The injection time is taken (system
clock, :func:`now`) just before the kill signal, the estop publish, or the
SetParameters request (so the service round trip counts).  The reception time is
the middleware's reception timestamp of that message in this process (rmw
``received_timestamp``, the same system clock; :class:`Recorder`), i.e. the time DDS
delivered it here: it includes the node's own reaction, its publish and one DDS hop
(two on the ADC / digital paths, through the relay), but not the queueing of this
busy Python process' executor (the arrival time in the callback would add the test
process' own scheduling).

Script mode (writes the report from a real run)::

    python -m crane_bringup.testing.faults --report output/reliability.md
"""

import argparse
import bisect
import math
import os
import signal
import sys
import tempfile
import threading
import time

from crane_bringup.domains import DomainLease, ros_environment, use_lab_transport
from crane_bringup.graph import load_graph
from crane_bringup.launcher import executable_path, Lab, LabProcess

NAMESPACE = '/crane'
JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
ADC_RAIL = 32767
#: Slack for one DDS hop + this process' scheduling on a loaded 2-core host [s].
TRANSPORT_MARGIN_S = 0.05
#: Largest step of a current setpoint between two control periods on resuming [A].
RESUME_JUMP_LIMIT_A = 1.0
#: A drop to zero current counts as a hold when a holding status with a reason is
#: received this close to it (status and command leave the controller in one cycle) [s].
HOLD_STATUS_WINDOW_S = 0.2
#: A restarted node must be up and the loop closed again within this time [s].
RESTART_DEADLINE_S = 15.0
#: Reader depth of the recorders (the lab's publishers keep 50 samples) [messages].
RECORDER_DEPTH = 1000


class FaultResult:
    """Outcome of one fault scenario (one row of the report)."""

    def __init__(self, fault, expected, deadline_s, measured_s, passed, detail='',
                 unit='s', at_least=False):
        self.fault = fault
        self.expected = expected
        self.deadline_s = deadline_s
        self.measured_s = measured_s
        self.passed = bool(passed)
        self.detail = detail
        self.unit = unit
        self.at_least = at_least

    def row(self):
        """Return the markdown table row."""
        def fmt(value):
            if value is None:
                return 'not observed'
            if self.unit == 's':
                return '%.3f s' % value
            return '%.3g %s' % (value, self.unit)
        bound = ('>= ' if self.at_least else '<= ') + fmt(self.deadline_s)
        return '| %s | %s | %s | %s | %s | %s |' % (
            self.fault, self.expected, bound, fmt(self.measured_s),
            'PASS' if self.passed else 'FAIL', self.detail.replace('|', '/'))

    def __repr__(self):
        """Return a readable one-liner."""
        return 'FaultResult(%s: %s, measured %s, deadline %s)' % (
            self.fault, 'PASS' if self.passed else 'FAIL', self.measured_s, self.deadline_s)


def report_markdown(results, header=''):
    """Return the report table (markdown) of a list of :class:`FaultResult`."""
    lines = [header] if header else []
    lines += ['| fault | expected reaction | deadline / bound | measured | result | detail |',
              '|---|---|---|---|---|---|']
    lines += [r.row() for r in results]
    return '\n'.join(lines) + '\n'


# ----------------------------------------------------------------------------- ROS side
def now():
    """Return the event clock of this module: system time [s] (CLOCK_REALTIME).

    The same clock as DDS reception timestamps (:class:`Recorder`) and the nodes'
    ROS clocks (no sim time in the fault lab), so an injection time and a message's
    reception time can be subtracted.
    """
    return time.time()


class Recorder:
    """(reception time, message) of every message on one topic.

    The time is the middleware's reception timestamp of the sample in this process
    (rmw ``received_timestamp``, system clock): when DDS delivered it here, not when
    this process' Python executor got round to the callback (which on a loaded
    2-core host lags by tens of ms).  Falls back to :func:`now` when the rmw gives none.
    """

    def __init__(self, node, msg_type, topic, qos):
        self.items = []
        self.times = []
        self.max_lag_s = 0.0
        self._lock = threading.Lock()
        self.subscription = node.create_subscription(msg_type, topic, self._on, qos)

    def _on(self, msg, info):
        received_ns = info.get('received_timestamp') if isinstance(info, dict) else None
        t_callback = now()
        t = received_ns * 1e-9 if received_ns else t_callback
        with self._lock:
            self.max_lag_s = max(self.max_lag_s, t_callback - t)
            if self.times and t < self.times[-1]:
                t = self.times[-1]           # keep the list sorted (bisect below)
            self.times.append(t)
            self.items.append((t, msg))

    def since(self, t):
        """Return [(time, msg)] received after ``t``."""
        with self._lock:
            return self.items[bisect.bisect_right(self.times, t):]

    @property
    def last(self):
        """Return the newest message (None if none)."""
        with self._lock:
            return self.items[-1][1] if self.items else None

    def first_after(self, t, predicate):
        """Return the reception time of the first message after ``t`` matching, or None."""
        for arrival, msg in self.since(t):
            if predicate(msg):
                return arrival
        return None


class _Entry:
    """A process description for :class:`crane_bringup.launcher.LabProcess`."""

    def __init__(self, name, package, executable):
        self.name = name
        self.package = package
        self.executable = executable


class _RemappedLab(Lab):
    """A :class:`Lab` whose nodes get extra ``-r from:=to`` remappings."""

    def __init__(self, *args, remaps=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.remaps = remaps or {}

    def command(self, node):
        """Return the argv of ``node`` with its remappings appended (inside --ros-args)."""
        argv = super().command(node)
        for source, target in self.remaps.get(node.name, {}).items():
            argv += ['-r', '%s:=%s' % (source, target)]
        return argv


class FaultLab:
    """The simulated lab with a fault-injecting relay and recorders (see module doc)."""

    def __init__(self, preset='lab', load_mass_kg=6.0, log_dir=None, output=None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.log_dir = log_dir or tempfile.mkdtemp(prefix='crane_faults_')
        self._lease = DomainLease()
        self.domain_id = self._lease.domain_id
        env = ros_environment(self.domain_id)
        extra = {'plant': {'load_mass': load_mass_kg},
                 'position_controller': {'load_mass': load_mass_kg},
                 'winch_controller': {'load_mass': load_mass_kg}}
        self.lab = _RemappedLab(
            load_graph(), preset=preset, lockstep=False, env=env, output=output,
            log_path=os.path.join(self.log_dir, 'lab.log'), extra_parameters=extra,
            remaps={'plant': {'io/adc': 'io/adc_raw', 'io/digital': 'io/digital_raw'}})
        self.node_names = [node.name for node in self.lab.nodes]
        self.relay_process = None
        self.context = rclpy.Context()
        use_lab_transport()              # this process's participant too
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node('crane_fault_injector', context=self.context)
        # one spin thread; the Python executor (not the EventsExecutor) because the
        # recorders take the rmw reception timestamp (message info), which the
        # EventsExecutor of this rclpy build cannot hand over (SystemError)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._make_endpoints()
        self._spin_thread = threading.Thread(target=self._spin, daemon=True)
        self._spin_thread.start()

    # -- setup ---------------------------------------------------------------------
    def _spin(self):
        import rclpy
        try:
            while rclpy.ok(context=self.context):
                self.executor.spin_once(timeout_sec=0.1)
        except Exception:  # noqa: BLE001 - context shut down
            pass

    def topic(self, relative):
        """Return the absolute name of a lab topic."""
        return '%s/%s' % (NAMESPACE, relative)

    def _make_endpoints(self):
        from crane_common.ros_params import command_qos, latched_qos
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from crane_msgs.action import SoftLand
        from crane_msgs.msg import (ActuatorCurrents, ControllerStatus, EstimatorState,
                                    WinchCommand, WinchFeedback, WinchStatus)
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped
        from rclpy.action import ActionClient
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import Bool
        from crane_msgs.msg import JointReference
        node, t = self.node, self.topic
        rec = {}
        # Deep RELIABLE readers (the publishers keep 50 samples): a recorder that lags
        # behind must not lose samples, else a command missing from the record turns
        # two small steps into one large one (the command topics' depth 1 did that).
        deep = QoSProfile(depth=RECORDER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE)
        for name, msg_type in (
                ('io/actuator_currents', ActuatorCurrents),
                ('io/winch_command', WinchCommand),
                ('io/winch', WinchFeedback),
                ('joint_states', JointState),
                ('sim/joint_states', JointState),
                ('sim/load', PointStamped),
                ('imu/lower_arm', Imu),
                ('estimator/state', EstimatorState),
                ('position_controller/status', ControllerStatus),
                ('winch/status', WinchStatus)):
            rec[name] = Recorder(node, msg_type, t(name), deep)
        rec['/diagnostics'] = Recorder(node, DiagnosticArray, '/diagnostics', deep)
        self.rec = rec
        self.pub_reference = node.create_publisher(JointReference,
                                                   t('position_controller/reference'),
                                                   command_qos())
        self.pub_estop = node.create_publisher(Bool, t('estop'), latched_qos())
        self.soft_land = ActionClient(node, SoftLand, t('winch/soft_land'))
        self._param_clients = {}

    # -- processes -----------------------------------------------------------------
    def start(self, timeout=60.0):
        """Start the relay and the lab; wait until the loop is closed (controller not holding)."""
        relay = _Entry('fault_relay', 'crane_bringup', 'fault_relay')
        argv = [executable_path(relay.package, relay.executable), '--ros-args',
                '-r', '__node:=%s' % relay.name, '-r', '__ns:=%s' % NAMESPACE]
        self.relay_process = LabProcess(relay, argv, self.lab.env, self.lab.output,
                                        self.lab.log_file)
        self.lab.start()
        self.wait_for(lambda: self.rec['joint_states'].last is not None, timeout,
                      'joint_states from the estimator')
        self.wait_for(self.controlling, timeout, 'the position controller controlling')
        self.wait_for(lambda: self.rec['io/winch_command'].last is not None, timeout,
                      'io/winch_command from the winch controller')
        self._client('fault_relay')
        self.publish_estop(False)
        time.sleep(1.0)                  # past the start-up transients of every node
        return self

    def processes(self):
        """Return every LabProcess (the lab's nodes and the relay)."""
        return list(self.lab.processes) + ([self.relay_process] if self.relay_process else [])

    def process(self, name):
        """Return the LabProcess of node ``name``."""
        return [p for p in self.processes() if p.node.name == name][0]

    def kill(self, name):
        """SIGKILL node ``name``'s process group; return the (:func:`now`) time of the kill."""
        process = self.process(name)
        t = now()
        try:
            os.killpg(os.getpgid(process.pid), signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.popen.wait(5.0)
        return t

    def restart(self, name):
        """Start node ``name`` again; return the (:func:`now`) start time."""
        process = self.process(name)
        process.restarts += 1
        t = now()
        process.start()
        return t

    def dead(self):
        """Return the names of lab nodes (and the relay) that are not running."""
        return [p.node.name for p in self.processes() if not p.alive()]

    def set_faults(self, stuck_adc=None, stuck_digital=None):
        """Set the relay's faults (``fault_relay`` parameters); return the injection time.

        ``stuck_adc`` {channel: counts} and ``stuck_digital`` {input: bool}; None leaves
        that fault as it is, {} clears it.  The returned time (:func:`now`) is taken
        before the SetParameters request is sent, so the service round trip counts
        into every reaction time measured from it.  Raises RuntimeError if the relay
        rejects the set (with its reason).
        """
        from crane_bringup.test_nodes.fault_relay import format_stuck
        values = {}
        if stuck_adc is not None:
            values['stuck_adc'] = format_stuck(stuck_adc)
        if stuck_digital is not None:
            values['stuck_digital'] = format_stuck(
                {name: bool(state) for name, state in stuck_digital.items()})
        t = now()
        results = self.set_parameters('fault_relay', values)
        rejected = [r.reason for r in results if not r.successful]
        if rejected:
            raise RuntimeError('fault_relay rejected %s: %s' % (values, '; '.join(rejected)))
        return t

    def close(self):
        """Stop the lab, the relay process and the test node; release the domain."""
        import rclpy
        try:
            if self.relay_process is not None:
                self.relay_process.stop()    # first: it logs into the lab's log file
            self.lab.stop()
        finally:
            self.executor.shutdown(timeout_sec=2.0)
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)
            self._spin_thread.join(2.0)
            self._lease.release()

    # -- waiting -------------------------------------------------------------------
    def wait_for(self, predicate, timeout, what=None):
        """Poll ``predicate`` until true; return the (:func:`now`) time, or raise / None.

        Raises TimeoutError naming ``what`` on timeout if ``what`` is given, else
        returns None.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return now()
            time.sleep(0.005)
        if what is not None:
            raise TimeoutError('timed out after %.1f s waiting for %s (dead nodes: %s)' % (
                timeout, what, self.dead() or 'none'))
        return None

    def wait_future(self, future, timeout, what):
        """Wait for an rclpy future (spun by the background executor); return its result."""
        self.wait_for(future.done, timeout, what)
        return future.result()

    # -- state ---------------------------------------------------------------------
    def controlling(self):
        """Return True if the newest controller status says it does not hold."""
        status = self.rec['position_controller/status'].last
        return status is not None and not status.holding

    def joint(self, name, truth=False):
        """Return the newest (estimated or true) position of joint ``name`` [rad]."""
        msg = self.rec['sim/joint_states' if truth else 'joint_states'].last
        return dict(zip(msg.name, msg.position)).get(name) if msg is not None else None

    def parameters(self, node_name, names):
        """Return {name: value} of a lab node's parameters."""
        from rclpy.parameter import parameter_value_to_python
        client = self._client(node_name)
        response = self.wait_future(client.get_parameters(list(names)), 10.0,
                                    'get_parameters of %s' % node_name)
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}

    def set_parameters(self, node_name, values):
        """Set parameters of a lab node; return the results."""
        from rclpy.parameter import Parameter
        client = self._client(node_name)
        response = self.wait_future(client.set_parameters(
            [Parameter(k, value=v) for k, v in values.items()]), 10.0,
            'set_parameters of %s' % node_name)
        return list(response.results)

    def _client(self, node_name):
        from rclpy.parameter_client import AsyncParameterClient
        if node_name not in self._param_clients:
            client = AsyncParameterClient(self.node, '%s/%s' % (NAMESPACE, node_name))
            self.wait_for(client.services_are_ready, 15.0,
                          'parameter services of %s' % node_name)
            self._param_clients[node_name] = client
        return self._param_clients[node_name]

    # -- commands ------------------------------------------------------------------
    def publish_estop(self, active):
        """Publish the latched estop."""
        from std_msgs.msg import Bool
        t = now()
        self.pub_estop.publish(Bool(data=bool(active)))
        return t

    def send_reference(self, positions):
        """Send a position-only reference {joint: rad} (shaped by the controller)."""
        from crane_msgs.msg import JointReference
        msg = JointReference(name=list(positions), position=[float(v) for v in
                                                             positions.values()])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub_reference.publish(msg)
        return now()

    def start_soft_landing(self, distance_m, timeout=10.0):
        """Send a SoftLand goal; return the accepted goal handle."""
        from crane_msgs.action import SoftLand
        self.wait_for(lambda: self.soft_land.server_is_ready(), timeout,
                      'the winch/soft_land action server')
        handle = self.wait_future(self.soft_land.send_goal_async(
            SoftLand.Goal(distance=float(distance_m))), timeout, 'the SoftLand goal response')
        if not handle.accepted:
            raise RuntimeError('SoftLand goal of %.3g m rejected' % distance_m)
        return handle


def _zero_currents(msg):
    return len(msg.current) > 0 and all(c == 0.0 for c in msg.current)


def _braking(msg):
    return msg.mode == 0


def _max_step(values):
    return max((abs(b - a) for a, b in zip(values, values[1:])), default=0.0)


def _stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _steps_outside_holds(window, statuses, joints=3):
    """Return (largest current step that is not a drop into a hold, drops, unexplained drops).

    ``window``: [(time, ActuatorCurrents)], ``statuses``: [(time, ControllerStatus)] (both
    reception times).  A step down to zero current on every joint is the controller's
    hold (stale joint_states, estop: issue 5's safe action), not a jump, when a status
    that reports holding with a reason arrives within HOLD_STATUS_WINDOW_S of it; every
    other step - above all the one out of a hold, which must fade in - counts.
    """
    largest, drops, unexplained = 0.0, 0, 0
    holds = [t for t, m in statuses if m.holding and m.hold_reason]
    for (_, a), (t_b, b) in zip(window, window[1:]):
        if _zero_currents(b) and not _zero_currents(a):
            drops += 1
            if any(t_b - HOLD_STATUS_WINDOW_S <= t <= t_b + HOLD_STATUS_WINDOW_S
                   for t in holds):
                continue
            unexplained += 1
        for j in range(min(joints, len(a.current), len(b.current))):
            largest = max(largest, abs(b.current[j] - a.current[j]))
    return largest, drops, unexplained


def _resume_diagnosis(window, statuses=()):
    """Return a text on why currents stepped after a resume (re-holds, command gaps).

    ``window``: [(time, ActuatorCurrents)].  Counts the drops back to zero current
    (the loop opened again: joint_states stale) and the largest gap between the
    stamps of consecutive commands (a stalled estimator / controller process: the
    resume ramp, which runs on sample stamps, jumps over such a gap).  ``statuses``:
    [(time, ControllerStatus)] of the same window; the hold reasons that came after the
    first controlling status are named, with their time after it.
    """
    rehold = sum(1 for (_, a), (_, b) in zip(window, window[1:])
                 if _zero_currents(b) and not _zero_currents(a))
    gaps = [_stamp_s(b) - _stamp_s(a) for (_, a), (_, b) in zip(window, window[1:])]
    text = '%d drop(s) back to zero current (loop opened again); largest gap between ' \
        'command stamps %.3f s' % (rehold, max(gaps, default=0.0))
    controlling = [t for t, m in statuses if not m.holding]
    if controlling:
        reasons = []
        for t, m in statuses:
            if t > controlling[0] and m.holding and (not reasons or
                                                     reasons[-1][1] != m.hold_reason):
                reasons.append((t - controlling[0], m.hold_reason))
        if reasons:
            text += '; held again after resuming: %s' % ', '.join(
                '%.2f s %s' % item for item in reasons[:4])
    return text


def _chain_gaps(lab, since):
    """Return the largest stamp gap of each stage's output after ``since`` (which stutters).

    sim/joint_states is the plant's, imu/lower_arm the sensor driver's (behind the fault
    relay), joint_states the estimator's; a gap first seen downstream was made there.
    """
    parts = []
    for topic in ('sim/joint_states', 'imu/lower_arm', 'joint_states'):
        stamps = [_stamp_s(m) for _, m in lab.rec[topic].since(since)]
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        parts.append('%s %s' % (topic, '%.3f s' % max(gaps) if gaps else 'no samples'))
    return 'largest stamp gap after the restart: ' + ', '.join(parts)


# ----------------------------------------------------------------------------- scenarios
def scenario_estimator_kill_and_restart(lab):
    """Kill the estimator during a lift; restart it.  Returns two results."""
    params = lab.parameters('position_controller', ['state_timeout'])
    state_timeout = params['state_timeout']
    watchdog = min(0.05, state_timeout / 4.0)
    q = lab.joint('lower_arm_joint')
    lab.send_reference({'lower_arm_joint': q + math.radians(8.0)})
    time.sleep(0.6)                                    # lifting (ramp at <= 8 deg/s)

    def recent_currents():
        return [max(abs(c) for c in m.current)
                for _, m in lab.rec['io/actuator_currents'].since(now() - 0.2)]
    # the lift is the precondition, not what is measured: a parked arm resumes once the
    # reference has moved park_band and fades in over resume_ramp, in the lab's time,
    # which on a loaded host runs behind the wall clock (seen in a CI clone: 0 A after
    # 0.6 s).  Kill once the currents are non-zero (at most 3 s more); else the result
    # fails with 'lifting at up to 0.00 A'.
    lab.wait_for(lambda: max(recent_currents() or [0.0]) > 0.0, 3.0)
    lifting = recent_currents()
    q_true_before = lab.joint('lower_arm_joint', truth=True)
    t_kill = lab.kill('estimator')
    deadline = state_timeout + watchdog + TRANSPORT_MARGIN_S
    t_hold = lab.wait_for(lambda: lab.rec['io/actuator_currents'].first_after(
        t_kill, _zero_currents) is not None, 2.0)
    t_hold = lab.rec['io/actuator_currents'].first_after(t_kill, _zero_currents) \
        if t_hold else None
    time.sleep(1.0)
    between = [t for t, m in lab.rec['io/actuator_currents'].since(t_kill)
               if t_hold is None or t < t_hold]
    after = [m for t, m in lab.rec['io/actuator_currents'].since(t_hold or t_kill)]
    nonzero_after = sum(1 for m in after if not _zero_currents(m))
    sag = abs(lab.joint('lower_arm_joint', truth=True) - q_true_before)
    measured = None if t_hold is None else t_hold - t_kill
    hold = FaultResult(
        'estimator killed (SIGKILL) during a lift',
        'position_controller holds: zero current (self-locking actuators) within '
        'state_timeout %.3g s + watchdog %.3g s' % (state_timeout, watchdog),
        deadline, measured,
        measured is not None and measured <= deadline and nonzero_after == 0
        and max(lifting or [0.0]) > 0.0 and sag < math.radians(1.0),
        'lifting at up to %.2f A before; %d commands between the kill and the first zero '
        'one (last %s s after the kill); %d non-zero commands after the hold; arm moved '
        '%.3f deg in the 1 s after the kill' % (
            max(lifting or [0.0]), len(between),
            '%.3f' % (between[-1] - t_kill) if between else '-', nonzero_after,
            math.degrees(sag)))

    t_restart = lab.restart('estimator')
    t_js = lab.wait_for(lambda: lab.rec['joint_states'].first_after(
        t_restart, lambda m: True) is not None, RESTART_DEADLINE_S)
    t_js = lab.rec['joint_states'].first_after(t_restart, lambda m: True) if t_js else None
    t_resume = lab.wait_for(lambda: lab.rec['position_controller/status'].first_after(
        t_restart, lambda m: not m.holding) is not None, RESTART_DEADLINE_S)
    if t_resume is not None:
        t_resume = lab.rec['position_controller/status'].first_after(
            t_restart, lambda m: not m.holding)
        time.sleep(1.0)
    since = (t_resume or t_restart) - 0.05
    window = lab.rec['io/actuator_currents'].since(since)
    steps = [_max_step([m.current[j] for _, m in window]) for j in range(3)] \
        if window else [float('inf')]
    worst = steps.index(max(steps)) if window else 0
    first = ', '.join('%.2f' % m.current[worst] for _, m in window[:8])
    measured = None if t_resume is None else t_resume - t_restart
    resume = FaultResult(
        'estimator restarted after the kill',
        'control resumes (controller not holding) without a jump in current '
        '(<= %.2g A per period)' % RESUME_JUMP_LIMIT_A,
        RESTART_DEADLINE_S, measured,
        measured is not None and max(steps) <= RESUME_JUMP_LIMIT_A,
        'first joint_states %s s after the restart; largest current step in the first '
        '1 s: %.3f A (base, lower, upper: %s); %s currents on resuming: %s A; %s' % (
            '%.2f' % (t_js - t_restart) if t_js else 'never', max(steps),
            ', '.join('%.3f' % s for s in steps), JOINT_NAMES[worst], first,
            _resume_diagnosis(window, lab.rec['position_controller/status'].since(since))))
    lab.wait_for(lab.controlling, 5.0)
    return [hold, resume]


def scenario_adc_stuck_at_rail(lab, channel='accel_lower_arm'):
    """Force one ADC channel to the rail; returns three results (flag, predict, hold)."""
    est = lab.parameters('estimator', ['sensor_timeout'])['sensor_timeout']
    state_timeout = lab.parameters('position_controller', ['state_timeout'])['state_timeout']
    lab.wait_for(lab.controlling, 5.0)
    t0 = lab.set_faults(stuck_adc={channel: ADC_RAIL})
    arm = 'lower_arm' if 'lower' in channel else 'upper_arm'
    joint = arm + '_joint'

    def flagged(msg):
        cov = msg.linear_acceleration_covariance if channel.startswith('accel') \
            else msg.angular_velocity_covariance
        return cov[0] == -1.0

    def predict_only(msg):
        names = list(msg.joints)
        if joint not in names:
            return False
        i = names.index(joint)
        return msg.innovation[i] == 0.0

    time.sleep(est + state_timeout + 1.0)
    t_flag = lab.rec['imu/' + arm].first_after(t0, flagged) if arm == 'lower_arm' else None
    t_predict = lab.rec['estimator/state'].first_after(t0, predict_only)
    t_hold = lab.rec['io/actuator_currents'].first_after(t0, _zero_currents)
    saturations = 0
    for _, array in lab.rec['/diagnostics'].since(t0):
        for status in array.status:
            if status.name == NAMESPACE + '/sensor_driver':
                for kv in status.values:
                    if kv.key == 'saturations':
                        saturations = int(kv.value)
    lab.set_faults(stuck_adc={})
    period = 0.01
    results = [
        FaultResult('ADC channel %s stuck at the rail (%d counts)' % (channel, ADC_RAIL),
                    'sensor_driver flags it saturated (imu covariance[0] = -1, '
                    'diagnostics saturations counter)', period + TRANSPORT_MARGIN_S,
                    None if t_flag is None else t_flag - t0,
                    t_flag is not None and t_flag - t0 <= period + TRANSPORT_MARGIN_S
                    and saturations > 0,
                    'sensor_driver saturations counter: %d' % saturations),
        FaultResult('  (same fault)', 'estimator predicts only for %s (innovation 0)' % joint,
                    period + TRANSPORT_MARGIN_S, None if t_predict is None else t_predict - t0,
                    t_predict is not None and t_predict - t0 <= period + TRANSPORT_MARGIN_S),
        FaultResult('  (same fault)', 'position_controller holds (zero current) after the '
                    'estimator sensor_timeout %.3g s + state_timeout %.3g s' % (
                        est, state_timeout),
                    est + state_timeout + 0.05 + TRANSPORT_MARGIN_S,
                    None if t_hold is None else t_hold - t0,
                    t_hold is not None and t_hold - t0 <= est + state_timeout + 0.05
                    + TRANSPORT_MARGIN_S),
    ]
    t_clear = now()
    t_back = lab.wait_for(lambda: lab.rec['position_controller/status'].first_after(
        t_clear, lambda m: not m.holding) is not None, 5.0)
    results[-1].detail = 'control resumed %s after the channel recovered' % (
        '%.3f s' % (t_back - t_clear) if t_back else 'NOT within 5 s')
    return results


def scenario_estop_during_soft_landing(lab, distance_m=0.3):
    """Estop while the winch pays out in a soft landing."""
    from action_msgs.msg import GoalStatus
    lab.publish_estop(False)
    handle = lab.start_soft_landing(distance_m)
    lab.wait_for(lambda: (lab.rec['io/winch'].last is not None
                          and lab.rec['io/winch'].last.wire_speed > 0.01), 5.0)
    paying = lab.rec['io/winch'].last.wire_speed
    t_estop = lab.publish_estop(True)
    t_brake = lab.wait_for(lambda: lab.rec['io/winch_command'].first_after(
        t_estop, _braking) is not None, 2.0)
    t_brake = lab.rec['io/winch_command'].first_after(t_estop, _braking) if t_brake else None
    result = lab.wait_future(handle.get_result_async(), 10.0, 'the SoftLand result')
    later = [m for _, m in lab.rec['io/winch_command'].since(t_brake or t_estop)]
    released_after = sum(1 for m in later if m.mode != 0)
    period = 0.01
    deadline = period + TRANSPORT_MARGIN_S
    measured = None if t_brake is None else t_brake - t_estop
    aborted = result.status == GoalStatus.STATUS_ABORTED and bool(result.result.message)
    lab.publish_estop(False)
    time.sleep(0.3)
    return [FaultResult(
        'estop during a soft landing (paying out at %.3f m/s)' % paying,
        'winch brakes within one control period (%.3g s); the action aborts with a reason'
        % period, deadline, measured,
        measured is not None and measured <= deadline and aborted and released_after == 0,
        'action status %d, message %r; %d non-brake commands after' % (
            result.status, result.result.message, released_after))]


def scenario_early_touchdown(lab, distance_m=2.0):
    """Raise the ground under the load during a soft landing: slack wire -> stop paying out.

    The winch controller pays out ``touchdown.landing_slack`` after a detected touchdown
    (a design choice of crane_winch) and then brakes: the bound is on the wire paid out
    after the slack flag (<= that slack + 2 mm) and the brake must be on; the time to
    the stop is reported.
    """
    slack_m = lab.parameters('winch_controller', ['touchdown.landing_slack'])[
        'touchdown.landing_slack']
    handle = lab.start_soft_landing(distance_m)
    lab.wait_for(lambda: (lab.rec['io/winch'].last is not None
                          and lab.rec['io/winch'].last.wire_speed > 0.01), 5.0,
                 'the winch paying out')
    time.sleep(0.3)
    load_z = lab.rec['sim/load'].last.point.z
    t_inject = now()
    lab.set_parameters('plant', {'ground_height': load_z - 0.005})
    lab.wait_for(lambda: lab.rec['io/winch'].first_after(
        t_inject, lambda m: m.slack_wire) is not None, 3.0)
    slack = [(t, m) for t, m in lab.rec['io/winch'].since(t_inject) if m.slack_wire]
    t_slack, at_slack = slack[0] if slack else (None, None)

    def stopped(msg):
        return msg.brake_engaged or abs(msg.wire_speed) <= 0.001
    t_stop = lab.wait_for(lambda: t_slack is not None and lab.rec['io/winch'].first_after(
        t_slack, stopped) is not None, 5.0)
    t_stop = lab.rec['io/winch'].first_after(t_slack, stopped) if t_stop else None
    try:
        result = lab.wait_future(handle.get_result_async(), 10.0, 'the SoftLand result')
        outcome = 'action status %d, landed %s, %r' % (
            result.status, result.result.landed, result.result.message)
    except TimeoutError:
        outcome = 'no action result within 10 s'
    time.sleep(0.5)
    last = lab.rec['io/winch'].last
    paid = None if at_slack is None else at_slack.wire_on_reel - last.wire_on_reel
    lab.set_parameters('plant', {'ground_height': 0.0})
    limit = slack_m + 0.002
    brake_after = None if t_stop is None or t_slack is None else t_stop - t_slack
    return [FaultResult(
        'load lands early (ground raised under it) during a soft landing of %.1f m'
        % distance_m,
        'winch stops paying out after the slack-wire flag: at most landing_slack %.3g m '
        '(+ 2 mm) more wire, then brake' % slack_m,
        limit, paid,
        paid is not None and paid <= limit and last.brake_engaged,
        'slack flagged %s after the injection; reel stopped / brake %s after the flag; '
        'brake engaged %s; %s' % ('%.3f s' % (t_slack - t_inject) if t_slack else 'never',
                                  '%.3f s' % brake_after if brake_after is not None
                                  else 'never', last.brake_engaged, outcome),
        unit='m')]


def scenario_stop_sensor_stuck_off(lab, joint='lower_arm_joint', which='lower'):
    """Stick a stop sensor 'off' while the reference drives past the joint's end stop."""
    from crane_description.parameters import load_parameters
    crane = load_parameters('lab')['crane']
    index = JOINT_NAMES.index(joint)
    limits = crane['joint_%s_limits_deg' % which]
    hard_stop = math.radians(limits[index])
    margin = lab.parameters('position_controller', ['limit_margin'])['limit_margin'][index]
    channel = '%s/%s_stop' % (joint, which)
    lab.set_faults(stuck_digital={channel: False})
    q_start = lab.joint(joint)
    beyond = hard_stop + (-1 if which == 'lower' else 1) * math.radians(10.0)
    t0 = lab.send_reference({joint: beyond})
    travel = abs(q_start - hard_stop) / math.radians(8.0) + 2.0
    time.sleep(travel)

    def settled():
        status = lab.rec['position_controller/status'].last
        q = lab.joint(joint)
        return (status is not None and q is not None
                and abs(abs(status.reference[index] - hard_stop) - margin) < math.radians(0.05)
                and abs(status.reference[index] - q) < math.radians(0.3)
                and abs(status.reference_velocity[index]) < 1e-3)
    t_settled = lab.wait_for(settled, 20.0)
    time.sleep(0.5)
    travel = now() - t0
    positions = [dict(zip(m.name, m.position))[joint]
                 for _, m in lab.rec['sim/joint_states'].since(t0)]
    closest = min(abs(p - hard_stop) for p in positions) if positions else None
    estimated = [dict(zip(m.name, m.position)).get(joint)
                 for _, m in lab.rec['joint_states'].since(t0)]
    estimated = [p for p in estimated if p is not None]
    closest_estimate = min(abs(p - hard_stop) for p in estimated) if estimated else None
    references = [m.reference[index] for _, m in lab.rec['position_controller/status'].since(t0)]
    closest_reference = min(abs(r - hard_stop) for r in references) if references else None
    lab.set_faults(stuck_digital={})
    lab.send_reference({joint: q_start})
    time.sleep(abs(q_start - hard_stop) / math.radians(8.0) + 1.5)
    # The case must have driven towards the stop: the reference reached its clamp and the
    # joint covered most of the way there (with the lab's self-locking friction it may
    # stop short of the clamped reference, which is fine for this check).
    drove = (closest_reference is not None and closest is not None
             and abs(closest_reference - margin) < math.radians(0.05)
             and abs(q_start - hard_stop) - closest >= 0.5 * (abs(q_start - hard_stop)
                                                              - margin))
    return [FaultResult(
        'stop sensor %s stuck off while the reference drives %.0f deg past the end stop'
        % (channel, 10.0),
        'software joint limits keep the joint >= limit_margin %.2f deg from the hard stop '
        '(%.1f deg)' % (math.degrees(margin), limits[index]),
        math.degrees(margin) * 0.95, None if closest is None else math.degrees(closest),
        closest is not None and closest >= 0.95 * margin and drove,
        'closest approach to the hard stop: true %s deg, estimated %s deg, controller '
        'reference %s deg (%.1f s of driving%s%s)' % tuple(
            ['%.2f' % math.degrees(v) if v is not None else '?'
             for v in (closest, closest_estimate, closest_reference)] + [
                travel, '' if t_settled else '; stopped short of the clamped reference',
                '' if drove else '; DID NOT drive towards the stop']),
        unit='deg', at_least=True)]


def scenario_plant_kill_and_restart(lab):
    """Kill the plant (the lab I/O vanishes), then restart it."""
    state_timeout = lab.parameters('position_controller', ['state_timeout'])['state_timeout']
    feedback_timeout = lab.parameters('winch_controller', ['feedback_timeout'])[
        'feedback_timeout']
    watchdog = min(0.05, state_timeout / 4.0)
    lab.wait_for(lab.controlling, 5.0)
    before = lab.rec['io/winch_command'].last
    already = before is not None and _braking(before)
    t_kill = lab.kill('plant')
    time.sleep(max(state_timeout, feedback_timeout) + 0.5)
    t_hold = lab.rec['io/actuator_currents'].first_after(t_kill, _zero_currents)
    t_brake = lab.rec['io/winch_command'].first_after(t_kill, _braking)
    hold_deadline = state_timeout + watchdog + TRANSPORT_MARGIN_S
    brake_deadline = feedback_timeout + 0.05 + TRANSPORT_MARGIN_S
    results = [FaultResult(
        'plant killed (SIGKILL): no io/* any more',
        'position_controller holds (zero current) within state_timeout; winch_controller '
        'brakes within feedback_timeout %.3g s' % feedback_timeout, hold_deadline,
        None if t_hold is None else t_hold - t_kill,
        t_hold is not None and t_hold - t_kill <= hold_deadline and t_brake is not None
        and t_brake - t_kill <= brake_deadline,
        'winch brake command after %s (deadline %.3f s%s)' % (
            '%.3f s' % (t_brake - t_kill) if t_brake else 'never', brake_deadline,
            '; the winch was already braking before the kill, so this only shows it '
            'stayed braked' if already else ''))]
    # the hardware does not teleport: restart the simulated crane where it stopped
    pose = list(lab.rec['sim/joint_states'].last.position)
    wire = lab.rec['io/winch'].last.wire_on_reel
    process = lab.process('plant')
    argv = list(process.argv)
    process.argv = argv + ['-p', 'initial_positions:=[%s]' % ','.join(repr(float(v))
                                                                      for v in pose),
                           '-p', 'initial_wire_on_reel:=%r' % float(wire)]
    t_restart = lab.restart('plant')
    process.argv = argv
    t_resume = lab.wait_for(lambda: lab.rec['position_controller/status'].first_after(
        t_restart, lambda m: not m.holding) is not None, RESTART_DEADLINE_S)
    t_resume = lab.rec['position_controller/status'].first_after(
        t_restart, lambda m: not m.holding) if t_resume else None
    if t_resume:
        time.sleep(1.0)
    since = (t_resume or t_restart) - 0.05
    window = lab.rec['io/actuator_currents'].since(since)
    statuses = lab.rec['position_controller/status'].since(since)
    largest, drops, unexplained = _steps_outside_holds(window, statuses) if window \
        else (float('inf'), 0, 0)
    results.append(FaultResult(
        'plant restarted (at the pose where it stopped)',
        'the loop closes again (io/* -> joint_states -> controller not holding); no '
        'current jump: every resume fades in (<= %.2g A per period), a drop to zero only '
        'as a hold reported with its reason' % RESUME_JUMP_LIMIT_A,
        RESTART_DEADLINE_S, None if t_resume is None else t_resume - t_restart,
        t_resume is not None and largest <= RESUME_JUMP_LIMIT_A and unexplained == 0,
        'largest current step in the first 1 s outside holds: %.3f A; %d drop(s) into a '
        'hold, %d without a holding status; %s; %s' % (
            largest, drops, unexplained, _resume_diagnosis(window, statuses),
            _chain_gaps(lab, t_restart))))
    return results


SCENARIOS = (scenario_estimator_kill_and_restart, scenario_adc_stuck_at_rail,
             scenario_estop_during_soft_landing, scenario_early_touchdown,
             scenario_stop_sensor_stuck_off, scenario_plant_kill_and_restart)


def run_scenarios(scenarios=SCENARIOS, log_dir=None, output=None, lags=None):
    """Start a :class:`FaultLab`, run ``scenarios`` in order; return [FaultResult].

    ``lags`` (a list) receives each recorder's largest callback lag behind the DDS
    reception [s].
    """
    missing = [name for name in ('plant', 'sensor_driver', 'estimator', 'position_controller',
                                 'winch_controller')
               if name not in [node.name for node in load_graph().nodes]]
    if missing:
        raise RuntimeError('nodes.yaml lacks %s: the fault scenarios need the whole lab'
                           % ', '.join(missing))
    lab = FaultLab(log_dir=log_dir, output=output)
    results = []
    try:
        lab.start()
        for scenario in scenarios:
            try:
                results.extend(scenario(lab))
            except Exception as error:  # noqa: BLE001 - report it as a failed scenario
                results.append(FaultResult(scenario.__name__, 'scenario runs', None, None,
                                           False, '%s: %s' % (type(error).__name__, error)))
            dead = [n for n in lab.dead()]
            if dead:
                results.append(FaultResult('after %s' % scenario.__name__,
                                           'every node alive', None, None, False,
                                           'dead: %s' % ', '.join(dead)))
                for name in dead:
                    lab.restart(name)
                lab.wait_for(lab.controlling, RESTART_DEADLINE_S)
    finally:
        if lags is not None:
            lags.extend(recorder.max_lag_s for recorder in lab.rec.values())
        lab.close()
    return results


def main(argv=None):
    """``python -m crane_bringup.testing.faults [--report PATH]``: run and print every scenario."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--report', help='write the markdown report to this file')
    args = parser.parse_args(argv)
    started = time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime())
    t0 = time.monotonic()
    lags = []
    results = run_scenarios(lags=lags)
    table = report_markdown(results)
    print(table)
    if args.report:
        with open(args.report, 'w') as stream:
            stream.write(REPORT_TEMPLATE % {
                'date': started, 'duration': time.monotonic() - t0, 'table': table,
                'lag': 1000.0 * max(lags, default=0.0),
                'passed': sum(r.passed for r in results), 'total': len(results)})
    return 0 if all(r.passed for r in results) else 1


REPORT_TEMPLATE = """# Reliability report: fault injection on the simulated lab

Generated by `python -m crane_bringup.testing.faults --report output/reliability.md`
(crane_bringup/crane_bringup/testing/faults.py) on %(date)s UTC; run time %(duration).0f s.
%(passed)d of %(total)d checks passed.

Setup: the `crane up` graph (crane_bringup/config/nodes.yaml, preset `lab`, real time,
6 kg load) in a private ROS domain; the plant's `io/adc` and `io/digital` pass through
the man-in-the-middle node `fault_relay`
(crane_bringup/crane_bringup/test_nodes/fault_relay.py, a process of its own), which
corrupts frames while a fault is set through its parameters `stuck_adc` /
`stuck_digital` (SetParameters from the test process).  Middleware:
rmw_fastrtps with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`; every node takes the lab's
Fast DDS settings at start-up (crane_common/dds_transport.py: UDPv4 only, as with
the shared-memory transport a joining participant - the restarted plant - stalled every
publisher for ~0.33 s; module doc of faults.py).

What is measured: the time from the injection (kill signal, estop publish, the
SetParameters request to the relay or the plant) to the DDS reception, in the test
process, of the first message that shows the reaction. The reception time is the
middleware's `received_timestamp` of the sample (system clock, as the injection time),
not the moment the busy test process' Python executor ran the callback (which lagged by
up to %(lag).0f ms in this run); it includes the node's own reaction, its publish and one
DDS hop (two through the relay). TRANSPORT_MARGIN_S = 50 ms is granted on top of each
node's own deadline. Deadlines come from the nodes' parameters (position_controller
`state_timeout`, estimator `sensor_timeout`, winch_controller `feedback_timeout`) read
at run time. Current steps are between consecutive recorded commands (recorders are
RELIABLE with depth 1000, so none is lost).

%(table)s
The same scenarios run in the test suite (crane_bringup/test/test_fault_injection.py),
each case asserting its reaction and deadline.
"""


if __name__ == '__main__':
    sys.exit(main())
