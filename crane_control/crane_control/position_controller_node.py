"""The ``position_controller`` node: backstepping joint control with integral action.

A thin ROS wrapper around :class:`crane_control.position_control.PositionControlCore`
(law: Sec. 4.1 / App. A.1 with ERRATA 14-20, reference feed-forward on in ``lab``,
off in ``thesis``, ERRATA 16).  Event driven: each ``joint_states`` message runs one
cycle and publishes ``io/actuator_currents`` stamped with the joint_states stamp
(the lockstep contract) and ``position_controller/status``.  A watchdog timer on
the node clock detects stale joint_states; ``estop`` (Bool, any publisher QoS:
:func:`crane_common.estop.subscribe_estop`) and stale
input give zero current (the self-locking actuators hold the arms), and so does a stall
(``stall_timeout``: an arm at the current limit that does not move).

Parameters, topics and the safety behaviour: crane_control/README.md.
"""

from array import array
import math

from crane_common.cdr_views import create_view_subscription
from crane_common.parameter_schema import package_schema
from crane_common.ros_diagnostics import NodeDiagnostics, OK, WARN
from crane_common.estop import subscribe_estop
from crane_common.node_run import NodeTime, run_node
from crane_common.qos import command_publisher_qos, publisher_qos, sensor_qos
from crane_common.ros_params import declare_parameters
from crane_common.stamps import stamp_to_seconds
from crane_common.stamps import IN_ORDER, RESTART, SourceRestartDetector
from crane_control import validators
from crane_control.joint_state import (JOINT_NAMES, NoFeedbackError, parse_joint_state,
                                       reference_message_problem)
from crane_control.position_control import core_settings, PositionControlCore
from crane_control.safety import HOLD_PARKED
from crane_description.parameters import load_parameters
from crane_msgs.msg import (ActuatorCurrents, ControllerStatus, DigitalInputs, JointReference,
                            WinchFeedback)
from rclpy.node import Node
from sensor_msgs.msg import JointState


#: Reference samples for future control instants the node keeps at most.
MAX_PENDING_REFERENCES = 200
#: A reference stamped at most this far after the last joint_states sample waits for the
#: sample of its instant [s]; one stamped further ahead (another clock, e.g. a teleop
#: node's wall time against a plant behind real time) is applied at once.
MAX_REFERENCE_LOOKAHEAD_S = 0.2


class PositionControllerNode(Node):
    """ROS node ``position_controller`` (see module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('position_controller', **kwargs)
        self.diagnostics = NodeDiagnostics(self)
        self._time = NodeTime(self)
        # a jump back of the joint_states / io/winch stamps: the source restarted
        self._joint_stamps = SourceRestartDetector()
        self._winch_stamps = SourceRestartDetector()
        self.params = declare_parameters(
            self, package_schema('crane_control', 'position_controller'),
            on_change=self._on_change, check_all=validators.position_controller)
        p = self.params
        self.preset = p['preset']
        source = p['crane_parameters'] or self.preset
        for detector in (self._joint_stamps, self._winch_stamps):
            detector.tolerance_s = p['restart_tolerance']
        gains = validators.gains_from_params(p)
        self.core = PositionControlCore.from_settings(self.preset, load_parameters(source),
                                                      **core_settings(p))
        self.core.load_transition_s = float(p['load_transition'])
        self.controller = self.core.controller
        self._sample_since_tick = False
        self._last_answer_stamp = None
        self._early_stream_logged = False
        self._reported_without_feedback = 0   # core.references_without_feedback reported
        # reference samples stamped for later control instants, sorted by stamp
        self._pending_references = []
        self._saturated = (False,) * 3
        self._stalled = False
        self._parked = False             # the stall-type hold is the park rule's
        self._stop_limited = False       # the last output cut a current at a stop
        self._reported_gravity = None
        self._msg_currents = ActuatorCurrents(joints=list(JOINT_NAMES))
        self._msg_status = ControllerStatus(joints=list(JOINT_NAMES))

        self.pub_currents = self.create_publisher(ActuatorCurrents, 'io/actuator_currents',
                                                  command_publisher_qos())
        self.pub_status = self.create_publisher(ControllerStatus, 'position_controller/status',
                                                publisher_qos())
        reject = self.diagnostics.reject
        create_view_subscription(self, JointState, 'joint_states', self._on_joint_states,
                                 sensor_qos(), on_undecodable=reject)
        create_view_subscription(self, JointReference, 'position_controller/reference',
                                 self._on_reference, sensor_qos(), on_undecodable=reject)
        create_view_subscription(self, DigitalInputs, 'io/digital', self._on_digital,
                                 sensor_qos(), on_undecodable=reject)
        # every estop writer reaches it, whatever its QoS (ros2 topic pub included)
        self.estop_subscription = subscribe_estop(self, self._on_estop)
        create_view_subscription(self, WinchFeedback, 'io/winch', self._on_winch,
                                 sensor_qos(), on_undecodable=reject)
        self._last_winch_s = None
        self._watchdog = None
        self._start_watchdog()
        self.diagnostics.set_status(WARN, 'holding: %s' % self.core.hold_reason)
        self.get_logger().info(
            'position_controller up: preset %s, load %.3g kg, A1 %s, A2 %s, K_i %g, '
            'feed-forward %s' % (self.preset, p['load_mass'], _fmt(gains.a1), _fmt(gains.a2),
                                 gains.k_i, p['reference_feedforward']))

    # ------------------------------------------------------------------ parameters
    def _start_watchdog(self):
        if self._watchdog is not None:
            self.destroy_timer(self._watchdog)
        period = min(0.05, self.params['state_timeout'] / 4.0)
        self._watchdog = self.create_timer(period, self._on_watchdog)

    def _on_change(self, changed):
        p = self.params
        controller = self.controller
        try:
            if any(key.startswith('gains.') for key in changed):
                gains = validators.gains_from_params(p)
                controller.set_gains(p1=gains.p1, p2=gains.p2, a1=gains.a1, a2=gains.a2,
                                     k_i=gains.k_i)
                self.get_logger().info('new gains: A1 %s, A2 %s, K_i %g (blended over %g s)'
                                       % (_fmt(gains.a1), _fmt(gains.a2), gains.k_i,
                                          controller.gain_transition_s))
            if 'control_period' in changed:
                controller.control_period_s = p['control_period']
                self.core.control_period_s = p['control_period']
                self.core.max_step_s = max(0.1, p['control_period'])
            if 'load_mass' in changed:
                self.core.set_assumed_load_mass(p['load_mass'])
            if 'load_transition' in changed:
                self.core.load_transition_s = float(p['load_transition'])
            if 'load_follows_slack_wire' in changed and not p['load_follows_slack_wire']:
                self._set_load_resting(False, 'load_follows_slack_wire off')
            if 'reference_feedforward' in changed:
                controller.feedforward = bool(p['reference_feedforward'])
            if 'anti_windup' in changed:
                controller.anti_windup = bool(p['anti_windup'])
            if 'integral_reset_on_crossing' in changed:
                controller.integral_reset_on_crossing = bool(p['integral_reset_on_crossing'])
            if 'gain_transition' in changed:
                controller.gain_transition_s = float(p['gain_transition'])
            reference_keys = ('limit_margin', 'max_joint_speed', 'max_joint_acceleration',
                              'stream_timeout')
            if any(key in changed for key in reference_keys):
                self.core.configure_reference(p['limit_margin'], p['max_joint_speed'],
                                              p['max_joint_acceleration'], p['stream_timeout'])
            if 'resume_ramp' in changed:
                self.core.resume_ramp_s = p['resume_ramp']
            if 'stall_timeout' in changed:
                self.core.stall_timeout_s = p['stall_timeout']
            if 'stall_travel' in changed:
                self.core.stall_travel_rad = p['stall_travel']
            if 'stall_error' in changed:
                self.core.stall_error_rad = p['stall_error']
            if 'park_timeout' in changed:
                self.core.park_timeout_s = p['park_timeout']
            if 'park_band' in changed:
                self.core.park_band_rad = p['park_band']
            if 'limit_current_at_stops' in changed:
                self.core.limit_current_at_stops = bool(p['limit_current_at_stops'])
            if 'state_timeout' in changed:
                self.core.state_timeout_s = p['state_timeout']
                self._start_watchdog()
            if 'restart_tolerance' in changed:
                for detector in (self._joint_stamps, self._winch_stamps):
                    detector.tolerance_s = p['restart_tolerance']
        except ValueError as error:  # validated before; never raise out of a callback
            self.get_logger().error('could not apply parameters %s: %s' % (sorted(changed),
                                                                           error))

    # ------------------------------------------------------------------ inputs
    def _now_s(self):
        # never goes back, also when /clock does (use_sim_time): timeouts run on
        return self._time.now_s()

    def _restart_source(self):
        """Start a new time base: the joint_states source started again (core.restart)."""
        self.core.restart()
        self._last_answer_stamp = None
        self._pending_references = []       # stamped on the old time base
        self.diagnostics.count('source_restarts')
        self.get_logger().warn(self._joint_stamps.describe_restart('joint_states') +
                               ' (zero current until the next valid sample; then the '
                               'measured position is held and the currents fade in over '
                               'resume_ramp)')

    def _on_joint_states(self, msg):
        now = self._now_s()
        stamp_s = stamp_to_seconds(msg.header.stamp)
        t = stamp_s if stamp_s > 0.0 else now
        if stamp_s > 0.0 and self._joint_stamps.classify_s(stamp_s) == RESTART:
            self._restart_source()
        if not msg.name and not msg.position and not msg.velocity:
            # an empty sample: the estimator has no valid joint (warmup, sensor timeout);
            # not bad input - answer it with the hold command (lockstep) and let the
            # state timeout do its work
            self._answer_rejected(msg.header.stamp, t)
            return
        try:
            q, dq, present = parse_joint_state(msg.name, msg.position, msg.velocity)
            # the references due now are judged against this sample's joints
            self.core.set_feedback(present)
            self._apply_due_references(t)
            out = self.core.update(t, q, dq, present, now_s=now)
        except (ValueError, ArithmeticError) as error:
            # ArithmeticError: a last guard (the core's range checks keep the law finite)
            self.diagnostics.reject('joint_states', str(error))
            self._answer_rejected(msg.header.stamp, t)
            return
        self._report_without_feedback()     # a target kept from before the first sample
        self._sample_since_tick = True
        self._last_answer_stamp = t
        self._publish(out, msg.header.stamp)

    def _answer_rejected(self, stamp, t):
        """Answer a rejected sample (lockstep) with the last command held, or zero current."""
        if self._last_answer_stamp is not None and not t > self._last_answer_stamp:
            return
        last = self.core.last_output
        if last is None or self.core.holding:
            if not self.core.started:
                # no valid sample yet: zero current (the self-locking actuators hold)
                self._last_answer_stamp = t
                self._publish_currents((0.0, 0.0, 0.0), stamp)
                return
            out = self.core.hold_output(t)
        else:
            out = last
        self._last_answer_stamp = t
        self._publish_currents(out.currents_a, stamp)

    def _on_reference(self, msg):
        names = list(msg.name)
        positions = list(msg.position)
        velocities = list(msg.velocity)
        accelerations = list(msg.acceleration)
        reason = reference_message_problem(names, positions, velocities, accelerations)
        if reason is not None:
            self.diagnostics.reject('position_controller/reference', reason)
            return
        index = [JOINT_NAMES.index(n) for n in names]
        stamp_s = stamp_to_seconds(msg.header.stamp)
        item = (stamp_s, index, positions, velocities, accelerations)
        ahead = None if self._last_answer_stamp is None else stamp_s - self._last_answer_stamp
        if ahead is None or 1e-9 < ahead <= MAX_REFERENCE_LOOKAHEAD_S:
            # A sample for a later control instant (a scenario publishes ahead), or one
            # that came before the first joint_states: apply it with the joint_states of
            # its instant, not before.
            if len(self._pending_references) >= MAX_PENDING_REFERENCES:
                self.diagnostics.reject('position_controller/reference',
                                        'more than %d future reference samples queued'
                                        % MAX_PENDING_REFERENCES)
                return
            self._pending_references.append(item)
            self._pending_references.sort(key=lambda entry: entry[0])
            return
        self._apply_reference(*item)

    def _apply_due_references(self, t):
        """Apply the queued reference samples stamped at or before control time ``t``."""
        pending = self._pending_references
        while pending and pending[0][0] <= t + 1e-9:
            self._apply_reference(*pending.pop(0))

    def _report_without_feedback(self):
        """Count and warn (throttled) for references the core refused: joint without feedback."""
        refused = self.core.references_without_feedback - self._reported_without_feedback
        if refused > 0:
            self._reported_without_feedback = self.core.references_without_feedback
            self.diagnostics.count('references_without_feedback', refused)
            self.diagnostics.reject('position_controller/reference',
                                    self.core.last_without_feedback)

    def _apply_reference(self, stamp_s, index, positions, velocities, accelerations):
        try:
            if not positions:
                if not self.core.set_open_loop_rate(stamp_s if stamp_s > 0.0 else None,
                                                    dict(zip(index, velocities))):
                    self.diagnostics.count('stream_samples_before_first_state')
            elif not velocities:
                self.core.set_target(dict(zip(index, positions)))
            else:
                accepted = self.core.set_stream(
                    stamp_s if stamp_s > 0.0 else None, dict(zip(index, positions)),
                    dict(zip(index, velocities)),
                    dict(zip(index, accelerations)) if accelerations else None)
                if not accepted:
                    # the core holds the measured pose for its first period (a stream
                    # sample needs the state it starts from): expected at start-up, not
                    # bad input - counted, logged once
                    self.diagnostics.count('stream_samples_before_first_state')
                    if not self._early_stream_logged:
                        self._early_stream_logged = True
                        self.get_logger().info(
                            'stream samples before the first joint_states are dropped: the '
                            'first control period holds the measured pose')
        except NoFeedbackError:
            self._report_without_feedback()
        except ValueError as error:
            self.diagnostics.reject('position_controller/reference', str(error))

    def _on_digital(self, msg):
        channels = list(msg.channels)
        states = list(msg.state)
        if len(channels) != len(states):
            self.diagnostics.reject('io/digital', '%d channels but %d states'
                                    % (len(channels), len(states)))
            return
        lower = list(self.core.lower_stop)
        upper = list(self.core.upper_stop)
        unknown = []
        for name, state in zip(channels, states):
            joint, _, which = name.rpartition('/')
            if joint in JOINT_NAMES and which in ('lower_stop', 'upper_stop'):
                target = lower if which == 'lower_stop' else upper
                target[JOINT_NAMES.index(joint)] = bool(state)
            else:
                unknown.append(name)
        if unknown:
            # a driver may serve more inputs than the stop sensors: the known channels
            # still apply; the others are counted and named (throttled)
            total = self.diagnostics.count('unknown_io_digital_channels', len(unknown))
            self.diagnostics.warn_throttled(
                'unknown_io_digital_channels', lambda: 'io/digital: ignored unknown '
                'channel(s) %s (expected <joint>/lower_stop or <joint>/upper_stop; %d ignored '
                'so far)' % (', '.join(map(repr, unknown[:4])), total), 5.0)
        self.core.set_stop_sensors(lower, upper)

    def _on_estop(self, msg):
        active = bool(msg.data)
        if active != self.core.estop:
            self.get_logger().warn('estop %s' % ('ENGAGED: zero current' if active else
                                                 'released: re-holding the measured position'))
        self.core.set_estop(active)
        if active and self.core.started:
            self._publish(self.core.hold_output(self._now_s()), None)
        self._update_status()

    def _on_winch(self, msg):
        values = (msg.wire_on_reel, msg.wire_speed, msg.motor_current, msg.motor_voltage,
                  msg.wire_tension)
        stamp_s = stamp_to_seconds(msg.header.stamp)
        if not all(math.isfinite(v) for v in values):
            # a corrupt sample: its slack flag is not trusted either (stale -> load_mass)
            self.diagnostics.reject('io/winch', 'non-finite value(s) %s' % (values,))
            return
        if stamp_s > 0.0:
            previous_ns = self._winch_stamps.last_ns
            kind = self._winch_stamps.classify_s(stamp_s)
            if kind == RESTART:
                # the io/winch source started again: its stamps are the new time base
                self.diagnostics.count('source_restarts_io_winch')
                self.get_logger().warn(self._winch_stamps.describe_restart('io/winch'))
            elif kind != IN_ORDER:
                self.diagnostics.reject('io/winch', 'stamp %.9f s not after the previous '
                                        '%.9f s' % (stamp_s, previous_ns * 1e-9))
                return
        self._last_winch_s = self._now_s()
        if self.params['load_follows_slack_wire']:
            # the hang confirmation runs on the sample times (as in-process), not on the
            # node clock: with use_sim_time that is /clock, whose arrival before or after
            # this sample is up to DDS (lockstep runs drifted 3e-3 rad from in-process)
            self._set_load_resting(bool(msg.slack_wire), 'io/winch slack_wire %s'
                                   % ('true' if msg.slack_wire else 'false'),
                                   stamp_s if stamp_s > 0.0 else self._now_s())

    def _set_load_resting(self, resting, why, t_s=None):
        """Tell the core; ``t_s`` = time of the flag's sample [s] (None: at once)."""
        if self.core.set_load_resting(resting, t_s):
            self.diagnostics.count('load_resting_changes')
            if resting:
                self.get_logger().info('load rests on the ground (%s): assuming no load' % why,
                                       throttle_duration_sec=1.0)
            else:
                self.get_logger().info('load hangs (%s): assuming %.3g kg'
                                       % (why, self.core.assumed_load_mass_kg),
                                       throttle_duration_sec=1.0)

    def _on_watchdog(self):
        if self.core.load_resting and (
                self._last_winch_s is None
                or self._now_s() - self._last_winch_s > self.core.state_timeout_s):
            self._set_load_resting(False, 'io/winch stale (> %g s)' % self.core.state_timeout_s)
        was_stale = self.core.stale
        self.core.watchdog(self._now_s())
        if self.core.stale and not was_stale:
            self.diagnostics.count('timeouts')
            self.get_logger().warn('joint_states stale (> %g s): zero current, holding'
                                   % self.core.state_timeout_s)
        if self.core.holding and self.core.started and not self._sample_since_tick:
            self._publish(self.core.hold_output(self._now_s()), None)
        self._sample_since_tick = False
        self._update_status()

    def _update_status(self):
        reason = self.core.hold_reason
        if reason:
            # a park is normal operation (arms in position, the actuators self-lock): OK;
            # every other hold (estop, no / stale joint_states, a stall) is a WARN
            self.diagnostics.set_status(OK if reason.startswith(HOLD_PARKED) else WARN,
                                        'holding: %s' % reason)
        else:
            self.diagnostics.set_status(OK, 'controlling')

    # ------------------------------------------------------------------ outputs
    # The output messages are created once and reused (publish serialises at once);
    # float arrays go in as array.array, which the generated setters take without a
    # per-element check, and the joint names are set only once.
    def _publish_currents(self, currents, stamp):
        msg = self._msg_currents
        if stamp is None:
            msg.header.stamp = self.get_clock().now().to_msg()
        else:
            msg.header.stamp = stamp
        msg.current = array('d', currents)
        self.pub_currents.publish(msg)
        return msg.header.stamp

    def _publish(self, out, stamp):
        stamp = self._publish_currents(out.currents_a, stamp)
        saturated = out.saturated
        if saturated != self._saturated:
            if any(s and not p for s, p in zip(saturated, self._saturated)):
                self.diagnostics.count('saturations')
            self._saturated = tuple(saturated)
        if out.integral_reset:
            self.diagnostics.count('integral_resets')
        if out.stop_limited and not self._stop_limited:     # a new episode at a stop
            self.diagnostics.count('stop_limits')
            self.diagnostics.warn_throttled(
                'stop_limits', 'an arm is at its stop sensor and the law pushes on: its '
                'current towards the stop is cut to the holding current '
                '(limit_current_at_stops)', throttle_s=5.0)
        self._stop_limited = out.stop_limited
        stalled = self.core.stalled
        if stalled != self._stalled:
            self._stalled = stalled
            parked = self.core.parked
            if stalled and parked:
                self.diagnostics.count('parks')
                self.get_logger().info(self.core.hold_reason)
            elif stalled:
                self.diagnostics.count('stalls')
                self.get_logger().warn(self.core.hold_reason)
            else:
                self.get_logger().info('%s ended: the reference or an arm moved; control '
                                       'resumes' % ('park' if self._parked else 'stall'))
            self._parked = parked
        # nobody listening (a VOLATILE reader not yet matched would miss it as well):
        # skip building the status
        if self.pub_status.get_subscription_count():
            status = self._msg_status
            status.header.stamp = stamp
            status.reference = array('d', out.reference.position)
            status.reference_velocity = array('d', out.reference.velocity)
            status.z1 = array('d', out.z1)
            status.z2 = array('d', out.z2)
            status.force = array('d', out.forces)
            status.current = self._msg_currents.current
            status.saturated = [bool(v) for v in saturated]
            # xi = g_hat / K_i is undefined for K_i = 0: publish 0 then, never NaN
            status.xi = float(out.xi) if math.isfinite(out.xi) else 0.0
            status.gravity_estimate = float(out.gravity_estimate_m_s2)
            status.holding = bool(out.holding)
            status.hold_reason = out.hold_reason
            self.pub_status.publish(status)
        gravity = out.gravity_estimate_m_s2
        if gravity != self._reported_gravity:
            self._reported_gravity = gravity
            self.diagnostics.set_value('gravity_estimate_m_s2', round(gravity, 4))
        self._update_status()


def _fmt(values):
    return '[%s]' % ', '.join('%.4g' % v for v in values)


def main(args=None):
    """Run the position_controller node."""
    run_node(lambda: PositionControllerNode(), args=args)


if __name__ == '__main__':
    main()
