"""Joystick (sensor_msgs/Joy) to crane commands, teleop_twist_joy style (ROS-free).

The lab is driven "hands-on" with two joysticks (Sec. 1.1).  This module maps
the ``axes`` / ``buttons`` arrays of a Joy message to

* ``enabled``: the deadman (enable) button is held (or none is required);
* joint rates [rad/s] for base, lower arm, upper arm, and a winch wire speed
  [m/s] (positive = paying out, DESIGN.md ``winch/speed_reference``);
* rising edges of the estop-toggle, soft-land and cancel buttons.

Conventions copied from teleop_twist_joy: one axis index and one scale per
degree of freedom, ``-1`` disables a mapping, an ``enable_button`` (``-1`` =
always enabled), and a single zero command when the enable button is
released (``publish`` is True once with zero rates, then False until it is
pressed again).  A message that is too short for the configured indices or
holds a non-finite value on a used axis is rejected (``rejected`` is True,
``reason`` says why, all rates zero, button edge memory unchanged).

:class:`JointRateIntegrator` integrates the stick rates into position
references with clamping (optionally acceleration-limited, with the exact
velocity and acceleration of the resulting reference).
"""

import math
from collections import namedtuple

DOFS = ('base', 'lower', 'upper', 'winch')

TeleopCommand = namedtuple('TeleopCommand', [
    'enabled', 'publish', 'joint_rates_rad_s', 'winch_speed_m_s', 'estop_toggled',
    'estop_active', 'soft_land_pressed', 'cancel_pressed', 'rejected', 'reason'])
TeleopCommand.__doc__ = """Result of :meth:`TeleopMapping.map`.

``joint_rates_rad_s`` is a tuple (base, lower, upper) in rad/s,
``winch_speed_m_s`` a float in m/s; the ``*_pressed`` / ``estop_toggled``
flags are rising edges; ``estop_active`` is the toggled state.
"""


def _index(name, value):
    try:
        ivalue = int(value)
    except (TypeError, ValueError):
        raise ValueError('%s must be an integer index or -1, got %r' % (name, value)) from None
    if ivalue != value or ivalue < -1:
        raise ValueError('%s must be an integer index >= 0 or -1 (disabled), got %r'
                         % (name, value))
    return ivalue


class TeleopMapping:
    """Map Joy arrays to crane commands (see module docstring).

    :param axis: dict ``{'base'|'lower'|'upper'|'winch': axis index or -1}``.
        Defaults: base 0, lower 1, upper 4, winch 3 (two sticks of a
        gamepad); missing keys are disabled.
    :param scale: dict of the same keys: rad/s (joints) or m/s (winch) at
        full stick deflection (axis value 1).  Defaults 8 deg/s (the Fig. 4.2
        ramp speed) and 0.1 m/s (ERRATA 36, lab u_max).
    :param enable_button: deadman button index, -1 = always enabled.
    :param estop_button: button whose press toggles the estop, -1 = none.
    :param soft_land_button: button whose press requests a soft landing.
    :param cancel_button: button whose press cancels a soft landing.
    :param deadzone: stick values with magnitude below this read as 0 and
        the remainder is rescaled to reach 1 at full deflection; in [0, 1).
    """

    def __init__(self, axis=None, scale=None, enable_button=4, estop_button=0,
                 soft_land_button=1, cancel_button=2, deadzone=0.0):
        default_axis = {'base': 0, 'lower': 1, 'upper': 4, 'winch': 3}
        default_scale = {'base': math.radians(8.0), 'lower': math.radians(8.0),
                         'upper': math.radians(8.0), 'winch': 0.1}
        axis = default_axis if axis is None else dict(axis)
        scale = default_scale if scale is None else dict(default_scale, **scale)
        for key in list(axis) + list(scale):
            if key not in DOFS:
                raise ValueError('unknown degree of freedom %r (expected one of %s)'
                                 % (key, ', '.join(DOFS)))
        self.axis = {dof: _index('axis.%s' % dof, axis.get(dof, -1)) for dof in DOFS}
        self.scale = {}
        for dof in DOFS:
            value = float(scale[dof])
            if not math.isfinite(value):
                raise ValueError('scale.%s must be finite, got %r' % (dof, value))
            self.scale[dof] = value
        self.enable_button = _index('enable_button', enable_button)
        self.estop_button = _index('estop_button', estop_button)
        self.soft_land_button = _index('soft_land_button', soft_land_button)
        self.cancel_button = _index('cancel_button', cancel_button)
        deadzone = float(deadzone)
        if not 0.0 <= deadzone < 1.0:
            raise ValueError('deadzone must be in [0, 1), got %r' % deadzone)
        self.deadzone = deadzone
        self.estop_active = False
        self._previous_buttons = {}
        self._was_enabled = False

    def set_estop(self, active):
        """Synchronise the toggled estop state with the outside (e.g. the estop topic)."""
        self.estop_active = bool(active)

    def _shape(self, value):
        if self.deadzone == 0.0:
            return value
        magnitude = abs(value)
        if magnitude < self.deadzone:
            return 0.0
        return math.copysign(min((magnitude - self.deadzone) / (1.0 - self.deadzone), 1.0),
                             value)

    def _rejected(self, reason):
        return TeleopCommand(False, False, (0.0, 0.0, 0.0), 0.0, False, self.estop_active,
                             False, False, True, reason)

    def map(self, axes, buttons):
        """Map one Joy message (``axes`` floats, ``buttons`` ints) to a :data:`TeleopCommand`."""
        axes = list(axes)
        buttons = list(buttons)
        for dof in DOFS:
            index = self.axis[dof]
            if index >= 0:
                if index >= len(axes):
                    return self._rejected('axes has %d entries but axis.%s = %d'
                                          % (len(axes), dof, index))
                try:
                    value = float(axes[index])
                except (TypeError, ValueError):
                    return self._rejected('axes[%d] (axis.%s) is not a number: %r'
                                          % (index, dof, axes[index]))
                if not math.isfinite(value):
                    return self._rejected('axes[%d] (axis.%s) is not finite: %r'
                                          % (index, dof, value))
        named = (('enable_button', self.enable_button), ('estop_button', self.estop_button),
                 ('soft_land_button', self.soft_land_button),
                 ('cancel_button', self.cancel_button))
        pressed = {}
        for name, index in named:
            if index >= 0:
                if index >= len(buttons):
                    return self._rejected('buttons has %d entries but %s = %d'
                                          % (len(buttons), name, index))
                pressed[name] = bool(buttons[index])
            else:
                pressed[name] = False
        edges = {}
        for name in ('estop_button', 'soft_land_button', 'cancel_button'):
            edges[name] = pressed[name] and not self._previous_buttons.get(name, False)
            self._previous_buttons[name] = pressed[name]
        if edges['estop_button']:
            self.estop_active = not self.estop_active
        enabled = True if self.enable_button < 0 else pressed['enable_button']
        if enabled:
            values = {}
            for dof in DOFS:
                index = self.axis[dof]
                values[dof] = (self.scale[dof] * self._shape(float(axes[index]))
                               if index >= 0 else 0.0)
            rates = (values['base'], values['lower'], values['upper'])
            winch = values['winch']
            publish = True
        else:
            rates, winch = (0.0, 0.0, 0.0), 0.0
            publish = self._was_enabled  # one zero command after release
        self._was_enabled = enabled
        return TeleopCommand(enabled, publish, rates, winch, edges['estop_button'],
                             self.estop_active, edges['soft_land_button'],
                             edges['cancel_button'], False, '')


class JointRateIntegrator:
    """Integrate stick joint rates into a clamped position reference.

    :param lower_limits_rad: (3,) lower limits, ``-inf`` for none (Table 4.3).
    :param upper_limits_rad: (3,) upper limits.
    :param margin_rad: distance kept from finite limits (>= 0).
    :param max_acceleration_rad_s2: if given (> 0), the reference velocity
        slews towards the commanded rate at most this fast (so the reference
        acceleration is bounded and exact); ``None`` follows rates directly
        (acceleration reported 0).

    :meth:`update` returns ``(position, velocity, acceleration)`` tuples;
    a joint at a limit has its velocity and acceleration towards it zeroed.
    """

    def __init__(self, lower_limits_rad, upper_limits_rad, margin_rad=0.0,
                 max_acceleration_rad_s2=None):
        lower = [float(v) for v in lower_limits_rad]
        upper = [float(v) for v in upper_limits_rad]
        if len(lower) != 3 or len(upper) != 3:
            raise ValueError('limits must have 3 entries')
        margin = float(margin_rad)
        if not margin >= 0.0:
            raise ValueError('margin_rad must be >= 0, got %r' % margin_rad)
        self.lower_rad = tuple(v + margin for v in lower)
        self.upper_rad = tuple(v - margin for v in upper)
        for i in range(3):
            if math.isnan(self.lower_rad[i]) or math.isnan(self.upper_rad[i]) or (
                    self.lower_rad[i] > self.upper_rad[i]):
                raise ValueError('joint %d: empty range after margin' % i)
        if max_acceleration_rad_s2 is not None:
            max_acceleration_rad_s2 = float(max_acceleration_rad_s2)
            if not max_acceleration_rad_s2 > 0.0 or math.isinf(max_acceleration_rad_s2):
                raise ValueError('max_acceleration_rad_s2 must be finite and > 0 or None')
        self.max_acceleration_rad_s2 = max_acceleration_rad_s2
        self.position = None
        self.velocity = [0.0, 0.0, 0.0]

    def reset(self, position_rad):
        """Start (or restart after an estop) from the measured ``position_rad`` at rest."""
        p = [float(v) for v in position_rad]
        if len(p) != 3 or not all(math.isfinite(v) for v in p):
            raise ValueError('position_rad must be 3 finite numbers, got %r' % (position_rad,))
        self.position = [min(max(p[i], self.lower_rad[i]), self.upper_rad[i]) for i in range(3)]
        self.velocity = [0.0, 0.0, 0.0]

    def update(self, dt_s, rates_rad_s):
        """Advance by ``dt_s`` [s] with commanded ``rates_rad_s`` (3,) and return the reference."""
        if self.position is None:
            raise ValueError('reset(position) must be called before update()')
        dt = float(dt_s)
        if not dt > 0.0 or math.isinf(dt):
            raise ValueError('dt_s must be finite and > 0, got %r' % dt_s)
        rates = [float(v) for v in rates_rad_s]
        if len(rates) != 3 or not all(math.isfinite(v) for v in rates):
            raise ValueError('rates_rad_s must be 3 finite numbers, got %r' % (rates_rad_s,))
        acc = [0.0, 0.0, 0.0]
        for i in range(3):
            v0 = self.velocity[i]
            if self.max_acceleration_rad_s2 is None:
                v1 = rates[i]
                self.position[i] += v1 * dt
            else:
                dv = rates[i] - v0
                step = self.max_acceleration_rad_s2 * dt
                if dv > step:
                    a = self.max_acceleration_rad_s2
                elif dv < -step:
                    a = -self.max_acceleration_rad_s2
                else:
                    a = dv / dt
                v1 = v0 + a * dt
                self.position[i] += v0 * dt + 0.5 * a * dt * dt
                acc[i] = a
            if self.position[i] <= self.lower_rad[i]:
                self.position[i] = self.lower_rad[i]
                if v1 < 0.0:
                    v1 = 0.0
                    acc[i] = max(acc[i], 0.0)
            elif self.position[i] >= self.upper_rad[i]:
                self.position[i] = self.upper_rad[i]
                if v1 > 0.0:
                    v1 = 0.0
                    acc[i] = min(acc[i], 0.0)
            self.velocity[i] = v1
        return tuple(self.position), tuple(self.velocity), tuple(acc)
