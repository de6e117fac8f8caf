"""The full simulated lab with a fault relay at its hardware boundary (test support).

Used by :mod:`crane_bringup.testing.faults` and ``test_bare_joins.py``.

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
"""

import bisect
import os
import signal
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
        from crane_common.qos import command_qos, latched_qos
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
