"""The ``plant`` node: the simulated lab hardware behind the ``io/*`` topics.

A thin ROS wrapper around :class:`crane_sim.plant.Plant` (all physics is there).  It
owns the parameters, converts messages, enforces the command timeout and the estop,
and keeps time:

* **Real time** (``lockstep: false``, default): a wall timer at ``frequency`` (100 Hz,
  the PLC's 10 ms cycle).  Each tick applies the newest valid commands (or the hold
  state), advances the plant by one period (``period / physics_dt`` physics steps) and
  publishes one sample.  Sample stamps are ``t_start + k * period`` (node clock at
  start plus simulated time), so they look like wall-clock stamps to nodes that do not
  use sim time.
* **Lockstep** (``lockstep: true``): as fast as possible, in step with ``/clock``.  The
  node publishes ``/clock = t_k`` and sample ``k`` stamped ``t_k`` (sim time, from 0),
  then waits until, for every command topic that has a publisher, a command stamped
  exactly ``t_k`` has arrived (the project convention: a controller stamps its command
  with the stamp of the sensor sample it was computed from), or until
  ``lockstep_timeout`` (wall) passes; then it advances one period.  The wait is a
  single-threaded ``spin_once(timeout)`` loop in :func:`main` (no busy spinning, no
  MultiThreadedExecutor).  A command that is rejected as invalid still counts as the
  answer for its stamp (the previous valid command is kept).

Commands older than ``command_timeout`` (simulated time) are replaced by the safe
state: zero actuator currents, winch brake on; ``estop`` (Bool, any publisher QoS:
``ros_params.subscribe_estop``) does the same
while true, as the lab PLC's hard estop does.

Units: SI, radians; see README.md for topics and parameters.
"""

from array import array
import math
import time

from builtin_interfaces.msg import Time as TimeMsg

from crane_common.cdr_views import create_view_subscription
from crane_common.ros_diagnostics import NodeDiagnostics, OK, WARN
from crane_common.parameter_schema import package_schema
from crane_common.ros_params import (command_qos, declare_parameters, latched_qos,
                                     make_executor, publisher_qos, sensor_qos, start_node,
                                     subscribe_estop)
from crane_description.parameters import load_parameters
from crane_msgs.msg import ActuatorCurrents, AdcFrame, DigitalInputs, WinchCommand, WinchFeedback
from geometry_msgs.msg import PointStamped, Vector3Stamped
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from crane_sim.plant import JOINT_NAMES, Plant
from crane_sim.sensor_emulation import with_base_gyro
from crane_sim.validators import parse_expected_readers, SAMPLE_TOPICS

NANOSECONDS = 1000000000
MAX_CATCH_UP_PERIODS = 50
"""Real time: a plant behind the clock by more periods re-bases its stamps [-]."""


COMMAND_TOPICS = ('io/actuator_currents', 'io/winch_command')


#: Sample 0 goes out once every expected reader has been matched by the plant's writer
#: for this long [s wall].  The writer's match can come before the reader has matched the
#: writer in turn, and a reader that has not yet discards the sample: a test reader lost
#: sample 0 in about 1 of 10 runs without it (its first io/adc came 1 s later), and with
#: 0.1 s still in 1 of 10 runs of test_plant_node.py on 2 pytest workers (2026-12-24).
READER_MATCH_SETTLE_S = 0.25


def _period_steps(frequency, physics_dt):
    """Return physics steps per period, or None if 1/frequency is no multiple of dt."""
    period = 1.0 / frequency
    steps = int(round(period / physics_dt))
    if steps < 1 or abs(steps * physics_dt - period) > 1e-9:
        return None
    return steps


def check_parameters(params):
    """Refuse a sample period that is no whole number of physics steps (validators rule)."""
    if _period_steps(params['frequency'], params['physics_dt']) is None:
        return ('1/frequency = %.9g s must be a whole multiple of physics_dt = %.9g s'
                % (1.0 / params['frequency'], params['physics_dt']))
    return None


def _stamp_ns(stamp):
    return stamp.sec * NANOSECONDS + stamp.nanosec


class PlantNode(Node):
    """ROS node ``plant``: publishes the lab I/O of a simulated crane (see module doc)."""

    def __init__(self, **kwargs):
        super().__init__('plant', **kwargs)
        self.params = declare_parameters(self, package_schema('crane_sim', 'plant'),
                                         on_change=self._on_change,
                                         check_all=check_parameters)
        p = self.params
        source = p['crane_parameters'] or p['preset']
        if p['base_gyro']:
            source = with_base_gyro(load_parameters(source))
        self.plant = Plant(
            source, load_mass_kg=p['load_mass'], initial_positions=p['initial_positions'],
            initial_wire_on_reel=p['initial_wire_on_reel'], ground_height=p['ground_height'],
            seed=p['seed'], physics_dt=p['physics_dt'], noise_scale=p['noise_scale'],
            winch_speed_kp=p['winch_speed_kp'],
            winch_speed_ki=p['winch_speed_ki'])
        self.lockstep = bool(p['lockstep'])
        self._set_period()

        # newest valid commands and when (sim time [ns]) they arrived
        self._currents = [0.0, 0.0, 0.0]
        self._currents_time_ns = None
        self._winch = (0, 0.0, 0.0)
        self._winch_time_ns = None
        self._estop = False
        self._holding_reason = None
        # lockstep bookkeeping: stamp [ns] of the last command per topic
        self._answer_ns = {'currents': None, 'winch': None}

        qos = publisher_qos()   # subscriptions below: sensor/command QoS
        self.pub_adc = self.create_publisher(AdcFrame, 'io/adc', qos)
        self.pub_digital = self.create_publisher(DigitalInputs, 'io/digital', qos)
        self.pub_winch = self.create_publisher(WinchFeedback, 'io/winch', qos)
        self.pub_joints = self.create_publisher(JointState, 'sim/joint_states', qos)
        self.pub_load = self.create_publisher(PointStamped, 'sim/load', qos)
        # true gyro biases (x lower arm, y upper arm, z base) [rad/s]: estimator checks
        self.pub_bias = self.create_publisher(Vector3Stamped, 'sim/gyro_bias', qos)
        self.pub_touchdown = self.create_publisher(Float64, 'sim/touchdown', latched_qos())
        self.pub_clock = (self.create_publisher(Clock, '/clock', qos)
                          if self.lockstep else None)
        self.sub_currents = create_view_subscription(
            self, ActuatorCurrents, 'io/actuator_currents', self._on_currents, command_qos(),
            on_undecodable=self._reject)
        self.sub_winch = create_view_subscription(
            self, WinchCommand, 'io/winch_command', self._on_winch, command_qos(),
            on_undecodable=self._reject)
        # every estop writer reaches it, whatever its QoS (ros2 topic pub included)
        self.sub_estop = subscribe_estop(self, self._on_estop)
        # (answer key, topic, subscription) of the command topics lockstep waits for
        self._command_streams = (('currents', COMMAND_TOPICS[0], self.sub_currents),
                                 ('winch', COMMAND_TOPICS[1], self.sub_winch))
        self._driver_ns = None
        if self.lockstep and p['lockstep_driver']:
            create_view_subscription(self, Clock, 'lockstep/driver_time',
                                     self._on_driver_time, sensor_qos(),
                                     on_undecodable=self._reject)

        self.diagnostics = NodeDiagnostics(self)
        self.diagnostics.set_status(OK, 'lockstep' if self.lockstep else 'real time')
        self._touchdowns_published = self.plant.touchdown_count
        # real time: the start state is held until a controller drives (lockstep runs start
        # paused until every node is up, and the commands of sample 0 act at once)
        self._held = bool(p['hold_until_commanded']) and not self.lockstep
        self._sim_ns = 0
        self._published_ns = None
        self._readers_matched_since = None   # monotonic time all sample readers matched
        self._ahead_ns = 0          # real time: stepped this far past the last sample [ns]
        self._init_messages()
        if self.lockstep:
            self._stamp_base_ns = 0
            self.timer = None
            self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
        else:
            self._stamp_base_ns = self.get_clock().now().nanoseconds
            self.timer = self.create_timer(self._period_s, self._on_timer)
        self.get_logger().info(
            'plant up: preset %s, load %.3g kg, %s at %.6g Hz, physics dt %.3g s' % (
                self.plant.params.get('preset'), self.plant.load_mass_kg,
                'lockstep' if self.lockstep else 'real time', p['frequency'], p['physics_dt']))

    # ------------------------------------------------------------------ parameters
    def _set_period(self):
        steps = _period_steps(self.params['frequency'], self.params['physics_dt'])
        self.plant.physics_dt = self.params['physics_dt']
        self._period_s = steps * self.params['physics_dt']
        self._period_ns = int(round(self._period_s * NANOSECONDS))

    def _on_change(self, changed):
        plant = self.plant
        self._filled_ns = None      # a sample filled in before the change is made anew
        if changed.get('paused') is False and self.lockstep and self._published_ns is None:
            # sample 0 of a run that started paused goes out from lockstep_poll once every
            # reader it must reach is matched (see _unmatched_readers)
            self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
        if 'load_mass' in changed:
            plant.set_load_mass(changed['load_mass'])
        if 'ground_height' in changed:
            plant.set_ground_height(changed['ground_height'])
        if 'winch_speed_kp' in changed:
            plant.speed_loop.kp = changed['winch_speed_kp']
        if 'winch_speed_ki' in changed:
            plant.speed_loop.ki = changed['winch_speed_ki']
        if 'frequency' in changed or 'physics_dt' in changed:
            self._set_period()
            if self.timer is not None:
                self.timer.cancel()
                self.destroy_timer(self.timer)
                self.timer = self.create_timer(self._period_s, self._on_timer)

    # ------------------------------------------------------------------ commands
    def _reject(self, what, reason):
        self.diagnostics.count('rejected_' + what.replace('/', '_'))
        self.diagnostics.warn_throttled(what, lambda: 'rejected %s: %s (keeping the last '
                                        'valid command)' % (what, reason))

    def _on_currents(self, msg):
        self._answer_ns['currents'] = _stamp_ns(msg.header.stamp)
        self._on_command_currents(msg)
        if self.timer is not None:
            self._step_ahead_if_answered()

    def _on_command_currents(self, msg):
        joints = list(msg.joints)
        values = list(msg.current)
        if len(joints) != len(values):
            return self._reject('io/actuator_currents', '%d joint names but %d currents'
                                % (len(joints), len(values)))
        if not joints:
            return self._reject('io/actuator_currents', 'no joints')
        if len(set(joints)) != len(joints):
            return self._reject('io/actuator_currents', 'duplicate joint names %s' % joints)
        currents = list(self._currents)
        for name, value in zip(joints, values):
            if name not in JOINT_NAMES:
                return self._reject('io/actuator_currents', 'unknown joint %r (known: %s)'
                                    % (name, ', '.join(JOINT_NAMES)))
            if not math.isfinite(value):
                return self._reject('io/actuator_currents', 'current of %s is %r'
                                    % (name, value))
            currents[JOINT_NAMES.index(name)] = float(value)
        self._currents = currents
        self._currents_time_ns = self._sim_ns
        if self._held:
            # the first command (the thesis law's first output is 0 A: at rest, xi(0) = 0)
            self._held = False
            self.get_logger().info('first actuator command: the simulation starts (held at '
                                   'its start state until now, hold_until_commanded)')

    def _on_winch(self, msg):
        self._answer_ns['winch'] = _stamp_ns(msg.header.stamp)
        self._on_command_winch(msg)
        if self.timer is not None:
            self._step_ahead_if_answered()

    def _on_command_winch(self, msg):
        if msg.mode not in (WinchCommand.MODE_BRAKE, WinchCommand.MODE_VOLTAGE,
                            WinchCommand.MODE_SPEED):
            return self._reject('io/winch_command', 'unknown mode %d' % msg.mode)
        if not (math.isfinite(msg.voltage) and math.isfinite(msg.speed)):
            return self._reject('io/winch_command', 'voltage %r / speed %r not finite'
                                % (msg.voltage, msg.speed))
        self._winch = (int(msg.mode), float(msg.voltage), float(msg.speed))
        self._winch_time_ns = self._sim_ns

    def _on_driver_time(self, msg):
        ns = _stamp_ns(msg.clock)
        if self._driver_ns is None or ns > self._driver_ns:
            self._driver_ns = ns

    def _on_estop(self, msg):
        if bool(msg.data) != self._estop:
            self.get_logger().warn('estop %s' % ('ENGAGED: zero currents, brake on'
                                                 if msg.data else 'released'))
        self._estop = bool(msg.data)

    def _fresh(self, arrival_ns):
        if arrival_ns is None:
            return False
        return (self._sim_ns - arrival_ns) <= self.params['command_timeout'] * NANOSECONDS

    def _apply_commands(self):
        """Hand the newest valid commands, or the hold state, to the plant."""
        plant = self.plant
        currents_ok = not self._estop and self._fresh(self._currents_time_ns)
        winch_ok = not self._estop and self._fresh(self._winch_time_ns)
        plant.set_actuator_currents(self._currents if currents_ok else (0.0, 0.0, 0.0))
        if winch_ok:
            plant.set_winch_command(*self._winch)
        else:
            plant.set_winch_command(0)
        if self._estop:
            reason = 'estop: zero currents, brake on'
        else:
            expired = []
            if not currents_ok and self._currents_time_ns is not None:
                expired.append('io/actuator_currents (currents zero)')
            if not winch_ok and self._winch_time_ns is not None:
                expired.append('io/winch_command (brake on)')
            reason = ('command timeout: ' + ', '.join(expired)) if expired else None
        if reason != self._holding_reason:
            self.diagnostics.set_status(WARN if reason else OK,
                                        ('holding, ' + reason) if reason else 'running')
            if reason:
                self.get_logger().warn('holding, %s' % reason)
            elif self._holding_reason:
                self.get_logger().info('commands fresh again, hold released')
            self._holding_reason = reason

    # ------------------------------------------------------------------ time
    def _advance(self, publish=True):
        self._apply_commands()
        if not self._held:
            self.plant.step(self._period_s)
        self._sim_ns += self._period_ns
        if publish:
            self._publish_sample()

    def _step_ahead_if_answered(self):
        """Real time: advance the period after the last sample once every command answered it.

        The commands that answer sample k are the ones the next tick would apply over
        [t_k, t_k+1]; stepping on their arrival instead of at the tick takes the physics
        (about 0.1-0.6 ms) off the path from the tick to the next io/adc.  The sample
        k+1 of that state is filled in here as well (sensor emulation, stop sensors,
        winch feedback: :meth:`_fill_sample`), so the tick only stamps and publishes.
        A command or estop that comes after the answers, before the tick, acts from the
        next period on (before: from t_k, back-dated) - either way within one period of
        its arrival; a parameter set in between makes the tick fill the sample anew.
        """
        if self._ahead_ns or self._published_ns is None or self.params['paused'] \
                or not self._answered(self._stamp_base_ns + self._sim_ns):
            return
        self._advance(publish=False)
        self._ahead_ns = self._period_ns
        # and the sample's values too: the tick then only stamps and publishes
        self._fill_sample()

    def _answered(self, stamp_ns):
        """Return True when every command topic with a publisher (or required) answered."""
        required = self.params['lockstep_required_commands']
        for key, topic, sub in self._command_streams:
            if self._answer_ns[key] != stamp_ns and (
                    topic in required or sub.get_publisher_count() > 0):
                return False
        return True

    def _on_timer(self):
        if self.params['paused']:
            return
        # Real time: the sample stamps are the node clock at the start plus simulated
        # time.  A tick that comes more than a period late (a busy host) is caught up,
        # so that simulated time keeps pace with the clock (the physics does not wait):
        # the periods missed are simulated with the commands at hand and not published
        # (the subscribers see the gap in the stamps).  Behind by more than
        # MAX_CATCH_UP_PERIODS (a stall, a pause), the stamps are re-based instead.
        # The period after the last sample may have been stepped already, when its
        # commands came (_step_ahead_if_answered).
        ahead_ns = self._ahead_ns
        self._ahead_ns = 0
        sim_ns = self._sim_ns - ahead_ns
        behind_ns = self.get_clock().now().nanoseconds - (
            self._stamp_base_ns + sim_ns + self._period_ns)
        missed = behind_ns // self._period_ns if behind_ns > 0 else 0
        if missed > MAX_CATCH_UP_PERIODS:
            self._stamp_base_ns += missed * self._period_ns
            missed = 0
        for _ in range(missed):
            self._advance(publish=False)
        if ahead_ns:
            self._publish_sample()
        else:
            self._advance()

    def lockstep_ready(self):
        """Return True when every command topic with a publisher (or required) answered k."""
        t_k = self._sim_ns
        if self.params['lockstep_driver'] and (
                self._driver_ns is None or self._driver_ns < t_k + self._period_ns):
            return False
        return self._answered(t_k)

    def _required_publishers_matched(self):
        """Return True when every required command topic has a matched publisher."""
        required = self.params['lockstep_required_commands']
        return all(sub.get_publisher_count() > 0 for _, topic, sub in self._command_streams
                   if topic in required)

    def _unmatched_readers(self):
        """Return ['topic matched/needed', ...] of the sample writers short of readers.

        A writer must reach the readers the plant's graph view shows, and at least the
        count of ``lockstep_expected_readers`` (set by a driver whose view may be ahead:
        seen, the sensor driver's io/adc subscription missing from the plant's view when
        sample 0 went out, so that the whole chain lost it and the run waited
        lockstep_timeout).
        """
        expected = parse_expected_readers(self.params['lockstep_expected_readers'])
        short = []
        for relative, pub in zip(SAMPLE_TOPICS, (self.pub_adc, self.pub_digital,
                                                 self.pub_winch, self.pub_joints,
                                                 self.pub_clock)):
            if pub is None:
                continue
            needed = max(self.count_subscribers(pub.topic_name), expected.get(relative, 0))
            matched = pub.get_subscription_count()
            if matched < needed:
                short.append('%s %d/%d' % (pub.topic_name, matched, needed))
        return short

    def lockstep_spin_timeout(self):
        """Return how long the executor may block before :meth:`lockstep_poll` [s]."""
        if self.params['paused']:
            return 0.05
        if self.lockstep_ready():
            return 0.0
        return min(0.05, max(0.0, self._wait_deadline - time.monotonic()))

    def lockstep_poll(self):
        """Advance one period if the commands of sample k arrived or the wait timed out."""
        if self.params['paused']:
            self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
            return False
        if self._published_ns is None:
            # Sample 0 is published once: a VOLATILE writer drops what it sends before it
            # has matched a reader, so wait until every discovered reader is matched.
            if not self._required_publishers_matched():
                # the controllers are not matched yet: never start without them
                self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
                return False
            short = self._unmatched_readers()
            now = time.monotonic()
            if short:
                self._readers_matched_since = None
            elif self._readers_matched_since is None:
                self._readers_matched_since = now
            settled = not short and now - self._readers_matched_since >= READER_MATCH_SETTLE_S
            if settled or (short and now >= self._wait_deadline):
                if short:
                    self.get_logger().warn(
                        'lockstep: sample 0 published after lockstep_timeout %.3g s with '
                        'readers still unmatched (matched/needed): %s'
                        % (self.params['lockstep_timeout'], ', '.join(short)))
                self._publish_sample()
                self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
                return True
            return False
        if self.lockstep_ready():
            pass
        elif time.monotonic() >= self._wait_deadline:
            self.get_logger().warn(
                'lockstep: no command stamped %.3f s within lockstep_timeout %.3g s; advancing'
                % (self._sim_ns * 1e-9, self.params['lockstep_timeout']),
                throttle_duration_sec=1.0)
        else:
            return False
        self._advance()
        self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
        return True

    # ------------------------------------------------------------------ output
    def _init_messages(self):
        """Create the sample messages once; each sample only updates their fields."""
        self._msg_adc = AdcFrame()
        self._adc_channels = None
        self._msg_digital = DigitalInputs()
        self._digital_channels = None
        self._msg_winch = WinchFeedback()
        self._msg_joints = JointState(name=list(JOINT_NAMES))
        self._msg_load = PointStamped()
        self._msg_load.header.frame_id = 'base_link'
        self._msg_bias = Vector3Stamped()
        self._filled_ns = None      # sim time whose values the io messages hold

    def _fill_sample(self):
        """Put the values of the sample at the current sim time into the io messages.

        The state now: sensor emulation (``sample_io``: one noise draw per sample), stop
        sensors and winch feedback, in that order; the stamps are set when published.
        """
        plant = self.plant
        channels, counts = plant.sample_io()
        adc = self._msg_adc
        if channels != self._adc_channels:
            adc.channels = self._adc_channels = list(channels)
        adc.counts = array('h', counts)
        names, states = plant.digital_inputs()
        digital = self._msg_digital
        if names != self._digital_channels:
            digital.channels = self._digital_channels = list(names)
        digital.state = states
        winch = self._msg_winch
        for key, value in plant.winch_feedback().items():
            setattr(winch, key, value)
        self._filled_ns = self._sim_ns

    def _publish_sample(self):
        # Messages are reused (publish serialises them at once) and array fields handed
        # over as array.array (the generated setters then skip their per-element checks).
        # The ground-truth streams sim/* are built only while someone subscribes (a
        # VOLATILE reader that is not matched would not get the sample anyway).
        plant = self.plant
        if self._filled_ns != self._sim_ns:     # not filled in ahead (_step_ahead_if_answered)
            self._fill_sample()
        self._filled_ns = None
        self._published_ns = self._sim_ns
        stamp_ns = self._stamp_base_ns + self._sim_ns
        stamp = TimeMsg(sec=stamp_ns // NANOSECONDS, nanosec=stamp_ns % NANOSECONDS)
        if self.pub_clock is not None and (
                self._sim_ns // self._period_ns) % self.params['lockstep_clock_period'] == 0:
            self.pub_clock.publish(Clock(clock=stamp))
        adc = self._msg_adc
        adc.header.stamp = stamp
        # Lockstep: io/digital and io/winch go out before io/adc.  The position controller
        # uses the stop sensors and the slack flag of sample k with the joint_states of k,
        # three hops after io/adc; published after io/adc, a preempted plant let
        # joint_states k win the race now and then (lockstep lab_day: 3e-3 rad from the
        # in-process run in 1 of 3 runs; in this order 4.6e-5 rad, the rounding of the
        # stream's sample times).  It costs the chain ~0.1 ms a period (lockstep RTF about
        # 5 % lower, measured), so real time, where a flag one period late is harmless,
        # keeps io/adc first for its latency.
        if not self.lockstep:
            self.pub_adc.publish(adc)
        digital = self._msg_digital
        digital.header.stamp = stamp
        self.pub_digital.publish(digital)
        winch = self._msg_winch
        winch.header.stamp = stamp
        self.pub_winch.publish(winch)
        if self.lockstep:
            self.pub_adc.publish(adc)
        if self.pub_joints.get_subscription_count():
            joints = self._msg_joints
            joints.position = array('d', plant.q)
            joints.velocity = array('d', plant.dq)
            joints.effort = array('d', plant.generalized_actuator_force())
            joints.header.stamp = stamp
            self.pub_joints.publish(joints)
        if self.pub_load.get_subscription_count():
            load = self._msg_load
            load.header.stamp = stamp
            load.point.x, load.point.y, load.point.z = plant.load_position
            self.pub_load.publish(load)
        if self.pub_bias.get_subscription_count():
            bias = plant.sensors.gyro_bias_rad_s
            truth = self._msg_bias
            truth.header.stamp = stamp
            truth.vector.x = float(bias.get('gyro_lower_arm', 0.0))
            truth.vector.y = float(bias.get('gyro_upper_arm', 0.0))
            truth.vector.z = float(bias.get('gyro_base', 0.0))
            self.pub_bias.publish(truth)
        if plant.touchdown_count != self._touchdowns_published:
            self._touchdowns_published = plant.touchdown_count
            self.pub_touchdown.publish(Float64(data=float(plant.touchdown_speed)))
            self.get_logger().info('load touched down at %.3f m/s (t = %.3f s)' % (
                plant.touchdown_speed, plant.touchdown_time))


def main(args=None):
    """Run the plant node: a single-threaded spin_once loop (lockstep or real time)."""
    # Ctrl-C / SIGTERM end the loop between callbacks; a start-up error exits with one line
    stop, node = start_node(PlantNode, args)
    try:
        executor = make_executor()
        executor.add_node(node)
        if node.lockstep:
            while rclpy.ok() and not stop.requested:
                executor.spin_once(timeout_sec=node.lockstep_spin_timeout())
                node.lockstep_poll()
        else:
            while rclpy.ok() and not stop.requested:
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
