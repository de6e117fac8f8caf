"""Joystick teleoperation cycle: deadman, Joy timeout, rate integration, hold (ROS-free).

:class:`TeleopCore` is what the ``teleop`` node does apart from message
conversion.  It wraps :class:`crane_control.teleop_mapping.TeleopMapping` (Joy
arrays -> rates, button edges; teleop_twist_joy conventions) and
:class:`crane_control.teleop_mapping.JointRateIntegrator` (rates -> clamped
position references):

* :meth:`TeleopCore.on_joy` maps one Joy message; a rejected message (too short
  for the configured indices, NaN) counts as a release of the deadman.
* :meth:`TeleopCore.tick` (a timer, node clock) integrates the stick rates into a
  position + velocity + acceleration stream while *active*: the enable button is
  held, the last Joy message is younger than ``joy_timeout_s``, the estop is off and
  a measured joint state exists.  Activation starts the integration from the
  measured position (no jump).  When it stops being active, one *hold* is
  returned: a position-only reference at the measured position (the position
  controller shapes the stop) and winch speed 0, once.
* A joint that has a stick axis but no feedback (not in ``joint_states``: the lab's
  base without its gyro, Sec. 5.1.3) is driven open loop, as the lab's joysticks
  drive the motors: while active each tick also returns an *open-loop* command, a
  velocity-only reference with the stick rate, which the position controller turns
  into a current (crane_control README, "Joints without feedback"); when it stops
  being active, rate 0 once.  A joint with feedback is in the position stream.

Units: rad, rad/s, rad/s^2, m/s, s.
"""

import math
from collections import namedtuple

from crane_control.teleop_mapping import JointRateIntegrator, TeleopMapping

JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')

TeleopOutput = namedtuple('TeleopOutput', ['reference', 'winch_speed_m_s', 'reason',
                                           'open_loop'], defaults=(None,))
TeleopOutput.__doc__ = """Result of :meth:`TeleopCore.tick`.

``reference``: None (publish nothing) or a :data:`ReferenceCommand`;
``open_loop``: None or a velocity-only :data:`ReferenceCommand` for the joints with a
stick axis and no feedback;
``winch_speed_m_s``: None (publish nothing) or the wire speed [m/s, + = paying out];
``reason``: why nothing is commanded ('' when active), e.g. 'joy timeout'.
"""

ReferenceCommand = namedtuple('ReferenceCommand', ['names', 'position', 'velocity',
                                                   'acceleration'])
ReferenceCommand.__doc__ = """A JointReference to publish (lists per named joint).

``velocity`` / ``acceleration`` empty = position-only (the hold); ``position`` and
``acceleration`` empty = velocity-only (open loop, a joint without feedback).
"""

JoyEvents = namedtuple('JoyEvents', ['rejected', 'reason', 'estop_toggled', 'estop_active',
                                     'soft_land_pressed', 'cancel_pressed'])


class TeleopCore:
    """Deadman / timeout state machine around a mapping and an integrator.

    :param mapping: :class:`TeleopMapping`.
    :param integrator: :class:`JointRateIntegrator`.
    :param joy_timeout_s: Joy older than this -> hold [s], > 0.
    :param max_step_s: largest integration step [s] (a late tick is not integrated
        over the whole gap), > 0.
    """

    def __init__(self, mapping, integrator, joy_timeout_s=0.5, max_step_s=0.1):
        self.mapping = mapping
        self.integrator = integrator
        self.joy_timeout_s = _positive('joy_timeout_s', joy_timeout_s)
        self.max_step_s = _positive('max_step_s', max_step_s)
        self.command = None
        self.joy_time_s = None
        self.measured = None
        self.present = (False, False, False)
        self.active = False
        self._last_tick_s = None
        self._open_loop_names = []    # joints driven open loop while active

    @classmethod
    def from_limits(cls, lower_limits_rad, upper_limits_rad, margin_rad=0.0,
                    max_acceleration_rad_s2=None, joy_timeout_s=0.5, **mapping_kwargs):
        """Build mapping and integrator (``mapping_kwargs`` go to :class:`TeleopMapping`)."""
        return cls(TeleopMapping(**mapping_kwargs),
                   JointRateIntegrator(lower_limits_rad, upper_limits_rad, margin_rad,
                                       max_acceleration_rad_s2), joy_timeout_s)

    def set_estop(self, active):
        """Synchronise the estop state (e.g. from the latched ``estop`` topic)."""
        self.mapping.set_estop(active)

    def set_measured(self, position_rad, present):
        """Store the measured joint positions (3,) [rad] and which joints are measured."""
        position = [float(v) for v in position_rad]
        if len(position) != 3 or not all(math.isfinite(v) for v in position):
            raise ValueError('position_rad must be 3 finite numbers, got %r' % (position_rad,))
        self.measured = tuple(position)
        self.present = tuple(bool(v) for v in present)

    def on_joy(self, now_s, axes, buttons):
        """Map one Joy message received at ``now_s``; return :data:`JoyEvents`."""
        command = self.mapping.map(axes, buttons)
        if command.rejected:
            # Safe action: as if the deadman was released (hold at the next tick).
            self.command = None
            return JoyEvents(True, command.reason, False, self.mapping.estop_active,
                             False, False)
        self.command = command
        self.joy_time_s = float(now_s)
        return JoyEvents(False, '', command.estop_toggled, command.estop_active,
                         command.soft_land_pressed, command.cancel_pressed)

    def inactive_reason(self, now_s):
        """Return why teleop does not command now ('' = active)."""
        if self.command is None:
            return 'no valid joy message'
        if float(now_s) - self.joy_time_s > self.joy_timeout_s:
            return 'joy timeout'
        if not self.command.enabled:
            return 'deadman released'
        if self.mapping.estop_active:
            return 'estop'
        if self.measured is None:
            return 'no joint_states'
        return ''

    def tick(self, now_s):
        """Advance to ``now_s`` [s]; return a :data:`TeleopOutput`."""
        now_s = float(now_s)
        dt = None if self._last_tick_s is None else now_s - self._last_tick_s
        self._last_tick_s = now_s
        reason = self.inactive_reason(now_s)
        names = [n for n, p in zip(JOINT_NAMES, self.present) if p]
        if reason:
            if self.active:
                self.active = False
                hold = None
                if self.measured is not None and names:
                    hold = ReferenceCommand(names, [self.measured[JOINT_NAMES.index(n)]
                                                    for n in names], [], [])
                stop = None
                if self._open_loop_names:
                    stop = ReferenceCommand(list(self._open_loop_names), [],
                                            [0.0] * len(self._open_loop_names), [])
                    self._open_loop_names = []
                return TeleopOutput(hold, 0.0, reason, stop)
            return TeleopOutput(None, None, reason)
        if not self.active:
            self.integrator.reset(self.measured)
            self.active = True
            dt = None
        if dt is None or not dt > 0.0:
            position = tuple(self.integrator.position)
            velocity = tuple(self.integrator.velocity)
            acceleration = (0.0, 0.0, 0.0)
        else:
            rates = [r if p else 0.0 for r, p in zip(self.command.joint_rates_rad_s,
                                                     self.present)]
            position, velocity, acceleration = self.integrator.update(
                min(dt, self.max_step_s), rates)
        index = [JOINT_NAMES.index(n) for n in names]
        reference = ReferenceCommand(names, [position[i] for i in index],
                                     [velocity[i] for i in index],
                                     [acceleration[i] for i in index])
        # joints with a stick axis and no feedback: their stick rate, open loop
        axes = self.mapping.axis
        self._open_loop_names = [n for n, p, dof in zip(JOINT_NAMES, self.present,
                                                        ('base', 'lower', 'upper'))
                                 if not p and axes.get(dof, -1) >= 0]
        open_loop = None
        if self._open_loop_names:
            rates = self.command.joint_rates_rad_s
            open_loop = ReferenceCommand(
                list(self._open_loop_names), [],
                [float(rates[JOINT_NAMES.index(n)]) for n in self._open_loop_names], [])
        return TeleopOutput(reference, float(self.command.winch_speed_m_s), '', open_loop)


def _positive(name, value):
    value = float(value)
    if not value > 0.0 or math.isinf(value):
        raise ValueError('%s must be finite and > 0, got %r' % (name, value))
    return value
