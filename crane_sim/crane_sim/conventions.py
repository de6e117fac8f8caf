"""Joint order, winch command modes and the argument checks shared by the plant modules.

The joint names and their order are those of DESIGN.md; the winch modes are the
crane_msgs/WinchCommand ``MODE_*`` constants.  A bad argument raises ``ValueError``
with the name of the argument and the value (CONTRIBUTING.md).
"""

import math

JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
"""Joint names (DESIGN.md), the order of every 3-vector of the plant."""

WINCH_MODE_BRAKE = 0
WINCH_MODE_VOLTAGE = 1
WINCH_MODE_SPEED = 2
WINCH_MODES = (WINCH_MODE_BRAKE, WINCH_MODE_VOLTAGE, WINCH_MODE_SPEED)
"""Winch command modes, the crane_msgs/WinchCommand MODE_* constants."""


def finite(name, value):
    """Return ``value`` as a finite float; ``ValueError`` naming ``name`` otherwise."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError('%s must be a number, got %r' % (name, value)) from None
    if not math.isfinite(value):
        raise ValueError('%s must be finite, got %r' % (name, value))
    return value


def vector3(name, values):
    """Return ``values`` as a list of 3 finite floats in :data:`JOINT_NAMES` order."""
    try:
        values = list(map(float, values))
    except (TypeError, ValueError):
        raise ValueError('%s must be 3 numbers, got %r' % (name, values)) from None
    if len(values) != 3:
        raise ValueError('%s must have 3 elements (%s), got %d'
                         % (name, ', '.join(JOINT_NAMES), len(values)))
    if not math.isfinite(values[0] + values[1] + values[2]):   # one of them, or overflow
        for joint, value in zip(JOINT_NAMES, values):
            if not math.isfinite(value):
                raise ValueError('%s[%s] must be finite, got %r' % (name, joint, value))
    return values
