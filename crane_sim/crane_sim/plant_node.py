"""The ``plant`` node: the simulated lab hardware behind the ``io/*`` topics.

A thin ROS wrapper around :class:`crane_sim.plant.Plant` (all physics is there).  It
owns the parameters and the timers, converts messages and keeps time; the command
checks, the hold on command timeout or estop, the lockstep answers, the sample-0 gate
and the real-time catch-up are the ROS-free rules of :mod:`crane_sim.plant_io`.

* **Real time** (``lockstep: false``, default): a wall timer at ``frequency`` (100 Hz,
  the PLC's 10 ms cycle) advances the plant one period per tick and publishes one
  sample, stamped ``t_start + k * period``.
* **Lockstep** (``lockstep: true``): as fast as possible, in step with ``/clock``: sample
  ``k`` goes out stamped ``t_k`` (sim time, from 0), and the plant advances once every
  command topic with a publisher has answered ``t_k`` (a controller stamps its command
  with the stamp of its sample) or ``lockstep_timeout`` (wall) has passed.  The wait is
  a single-threaded ``spin_once(timeout)`` loop in :func:`main`.

README.md "Time" gives the whole protocol; topics and parameters are there too.
Units: SI, radians.
"""

from array import array
import time

from builtin_interfaces.msg import Time as TimeMsg

from crane_common.cdr_views import create_view_subscription
from crane_common.ros_diagnostics import NodeDiagnostics, OK, WARN
from crane_common.parameter_schema import package_schema
from crane_common.estop import subscribe_estop
from crane_common.node_run import run_node
from crane_common.qos import command_qos, latched_qos, publisher_qos, sensor_qos
from crane_common.ros_params import declare_parameters
from crane_msgs.msg import ActuatorCurrents, AdcFrame, DigitalInputs, WinchCommand, WinchFeedback
from geometry_msgs.msg import PointStamped, Vector3Stamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from crane_sim.plant import JOINT_NAMES
from crane_sim.plant_io import apply_plant_parameters, catch_up, CommandHold, \
    COMMAND_TOPICS, currents_from_command, LockstepAnswers, NANOSECONDS, \
    parse_expected_readers, period_steps, plant_from_parameters, SAMPLE_TOPICS, \
    SampleZeroGate, short_writers, stamp_ns, winch_from_command
from crane_sim.plant_io import check_all as check_parameters


class PlantNode(Node):
    """ROS node ``plant``: publishes the lab I/O of a simulated crane (see module doc)."""

    def __init__(self, **kwargs):
        super().__init__('plant', **kwargs)
        self.params = declare_parameters(self, package_schema('crane_sim', 'plant'),
                                         on_change=self._on_change,
                                         check_all=check_parameters)
        p = self.params
        self.plant = plant_from_parameters(p)
        self.lockstep = bool(p['lockstep'])
        self._set_period()

        # newest valid commands, when (sim time [ns]) they arrived, and the estop
        self.commands = CommandHold()
        self._holding_reason = None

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
        # the command topics lockstep (and the real-time step-ahead) waits for
        self._answers = LockstepAnswers((
            ('currents', COMMAND_TOPICS[0], self.sub_currents.get_publisher_count),
            ('winch', COMMAND_TOPICS[1], self.sub_winch.get_publisher_count)))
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
        self._sample_zero = SampleZeroGate()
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
        steps = period_steps(self.params['frequency'], self.params['physics_dt'])
        self.plant.physics_dt = self.params['physics_dt']
        self._period_s = steps * self.params['physics_dt']
        self._period_ns = int(round(self._period_s * NANOSECONDS))

    def _on_change(self, changed):
        self._filled_ns = None      # a sample filled in before the change is made anew
        if changed.get('paused') is False and self.lockstep and self._published_ns is None:
            # sample 0 of a run that started paused goes out from lockstep_poll once every
            # reader it must reach is matched (see _unmatched_readers)
            self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
        apply_plant_parameters(self.plant, changed)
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
        self._answers.record('currents', stamp_ns(msg.header.stamp))
        self._on_command_currents(msg)
        if self.timer is not None:
            self._step_ahead_if_answered()

    def _on_command_currents(self, msg):
        try:
            currents = currents_from_command(msg.joints, msg.current, self.commands.currents)
        except ValueError as error:
            return self._reject('io/actuator_currents', str(error))
        self.commands.set_currents(currents, self._sim_ns)
        if self._held:
            # the first command (the thesis law's first output is 0 A: at rest, xi(0) = 0)
            self._held = False
            self.get_logger().info('first actuator command: the simulation starts (held at '
                                   'its start state until now, hold_until_commanded)')

    def _on_winch(self, msg):
        self._answers.record('winch', stamp_ns(msg.header.stamp))
        self._on_command_winch(msg)
        if self.timer is not None:
            self._step_ahead_if_answered()

    def _on_command_winch(self, msg):
        try:
            command = winch_from_command(msg.mode, msg.voltage, msg.speed)
        except ValueError as error:
            return self._reject('io/winch_command', str(error))
        self.commands.set_winch(command, self._sim_ns)

    def _on_driver_time(self, msg):
        self._answers.record_driver(stamp_ns(msg.clock))

    def _on_estop(self, msg):
        if bool(msg.data) != self.commands.estop:
            self.get_logger().warn('estop %s' % ('ENGAGED: zero currents, brake on'
                                                 if msg.data else 'released'))
        self.commands.estop = bool(msg.data)

    def _apply_commands(self):
        """Hand the newest valid commands, or the hold state, to the plant."""
        reason = self.commands.apply(self.plant, self._sim_ns, self.params['command_timeout'])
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

        This takes the physics off the path from the tick to the next io/adc: sample k+1
        is filled in here too (:meth:`_fill_sample`), and the tick only stamps and
        publishes.  A command that comes later acts from the next period on; a parameter
        set in between makes the tick fill the sample anew.
        """
        if self._ahead_ns or self._published_ns is None or self.params['paused'] \
                or not self._answers.answered(self._stamp_base_ns + self._sim_ns,
                                              self.params['lockstep_required_commands']):
            return
        self._advance(publish=False)
        self._ahead_ns = self._period_ns
        # and the sample's values too: the tick then only stamps and publishes
        self._fill_sample()

    def _on_timer(self):
        if self.params['paused']:
            return
        # Real time: a late tick is caught up (plant_io.catch_up); the period after the
        # last sample may have been stepped already (_step_ahead_if_answered).
        ahead_ns = self._ahead_ns
        self._ahead_ns = 0
        sim_ns = self._sim_ns - ahead_ns
        behind_ns = self.get_clock().now().nanoseconds - (
            self._stamp_base_ns + sim_ns + self._period_ns)
        missed, rebase_ns = catch_up(behind_ns, self._period_ns)
        self._stamp_base_ns += rebase_ns
        for _ in range(missed):
            self._advance(publish=False)
        if ahead_ns:
            self._publish_sample()
        else:
            self._advance()

    def lockstep_ready(self):
        """Return True when every command topic with a publisher (or required) answered k."""
        return self._answers.ready(self._sim_ns, self._period_ns,
                                   self.params['lockstep_required_commands'],
                                   self.params['lockstep_driver'])

    def _unmatched_readers(self):
        """Return ['topic matched/needed', ...] of the sample writers short of readers.

        A writer must reach the readers the plant's graph view shows, and at least the
        count of ``lockstep_expected_readers``, set by a driver whose view of the graph
        may be ahead of the plant's (a reader missing from the plant's view would lose
        sample 0, and the whole chain would wait lockstep_timeout).
        """
        writers = zip(SAMPLE_TOPICS, (self.pub_adc, self.pub_digital, self.pub_winch,
                                      self.pub_joints, self.pub_clock))
        return short_writers(
            [(relative, pub.topic_name, self.count_subscribers(pub.topic_name),
              pub.get_subscription_count()) for relative, pub in writers if pub is not None],
            parse_expected_readers(self.params['lockstep_expected_readers']))

    def spin_step(self, executor):
        """One step of the spin loop: lockstep waits for the commands, real time for 0.1 s."""
        if self.lockstep:
            executor.spin_once(timeout_sec=self.lockstep_spin_timeout())
            self.lockstep_poll()
        else:
            executor.spin_once(timeout_sec=0.1)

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
            if not self._answers.required_matched(self.params['lockstep_required_commands']):
                # the controllers are not matched yet: never start without them
                self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
                return False
            short = self._unmatched_readers()
            if self._sample_zero.ready(short, time.monotonic(), self._wait_deadline):
                if short:
                    self.get_logger().warn(
                        'lockstep: sample 0 published after lockstep_timeout %.3g s with '
                        'readers still unmatched (matched/needed): %s'
                        % (self.params['lockstep_timeout'], ', '.join(short)))
                self._publish_sample()
                self._wait_deadline = time.monotonic() + self.params['lockstep_timeout']
                return True
            return False
        if not self.lockstep_ready():
            if time.monotonic() < self._wait_deadline:
                return False
            self.get_logger().warn(
                'lockstep: no command stamped %.3f s within lockstep_timeout %.3g s; advancing'
                % (self._sim_ns * 1e-9, self.params['lockstep_timeout']),
                throttle_duration_sec=1.0)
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
        # Messages are reused (publish serialises them at once), array fields go as
        # array.array (the generated setters then skip their per-element checks), and
        # sim/* is built only while subscribed (VOLATILE: no one else would get it).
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
        # Lockstep: io/digital and io/winch go out before io/adc, so that the position
        # controller has the stop sensors and slack flag of sample k with joint_states k
        # (three hops after io/adc) as in the in-process lab.  Real time, where a flag one
        # period late is harmless, keeps io/adc first for its latency.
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
    """Run the plant node (``node_run.run_node``; :meth:`PlantNode.spin_step` per step)."""
    run_node(PlantNode, args)


if __name__ == '__main__':
    main()
