"""Joint names and the plausibility checks of a joint state sample (ROS-free).

The three joints of the crane (CONTRIBUTING, "Names and units"), the bounds a
``joint_states`` sample and a reference must stay within, and
:func:`parse_joint_state`, which maps a named sample (sensor_msgs/JointState layout)
to the joint order of the cores.  Used by the position control core
(:mod:`crane_control.position_control`), its safety supervisor and the nodes.
"""

import math

JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')
NUM_JOINTS = 3

#: Largest |angle| [rad] and |rate| [rad/s] a joint_states sample may report: every joint
#: range lies within +-pi (crane.yaml); 1000 rad/s is far beyond any motion of the crane
#: (the plant's true state reaches ~12 rad/s when an arm without friction hits its end
#: stop) and keeps the law's squares far from overflow.  A sample beyond is rejected.
MAX_STATE_ANGLE_RAD = 2.0 * math.pi
MAX_STATE_RATE_RAD_S = 1000.0

#: Plausibility bounds of a joint state sample and of a reference (target or stream
#: sample): beyond them it is rejected, not used (input fuzzing, test_input_fuzzing: a 1e300
#: rad angle overflows the law's Lyapunov term, and a stream sample with v = -1e308 rad/s,
#: a = 1e308 rad/s^2 extrapolates to inf - inf = NaN).  The
#: acceleration bound is ours: the lab's references need < 1 rad/s^2 (eq. 6.1: 0.86).
MAX_ABS_POSITION_RAD = 2.0 * math.pi
MAX_ABS_VELOCITY_RAD_S = 20.0
MAX_ABS_ACCELERATION_RAD_S2 = 100.0


class NoFeedbackError(ValueError):
    """A reference names a joint whose state the samples do not contain."""


def parse_joint_state(names, positions, velocities, joint_names=JOINT_NAMES,
                      required=('lower_arm_joint', 'upper_arm_joint')):
    """Map a named joint state (sensor_msgs/JointState layout) to the three joints.

    :param names: joint names; each must be one of ``joint_names``, no duplicates.
    :param positions: one position [rad] per name; ``velocities`` one rate [rad/s]
        per name (the law needs both).
    :param required: joints that must be present.
    :returns: ``(q, dq, present)``: tuples of 3 (absent joints 0.0 / False).
    :raises ValueError: unknown or duplicate names, wrong lengths, missing required
        joints, NaN / Inf, |position| > 2 pi or |velocity| > 20 rad/s.
    """
    names = list(names)
    positions = list(positions)
    velocities = list(velocities)
    if len(positions) != len(names):
        raise ValueError('%d names but %d positions' % (len(names), len(positions)))
    if len(velocities) != len(names):
        raise ValueError('%d names but %d velocities (the controller needs both)'
                         % (len(names), len(velocities)))
    if len(set(names)) != len(names):
        raise ValueError('duplicate joint names %s' % names)
    q = [0.0] * NUM_JOINTS
    dq = [0.0] * NUM_JOINTS
    present = [False] * NUM_JOINTS
    for name, p, v in zip(names, positions, velocities):
        if name not in joint_names:
            raise ValueError('unknown joint %r (known: %s)' % (name, ', '.join(joint_names)))
        p = float(p)
        v = float(v)
        if not (math.isfinite(p) and math.isfinite(v)):
            raise ValueError('%s: position %r / velocity %r not finite' % (name, p, v))
        if abs(p) > MAX_ABS_POSITION_RAD or abs(v) > MAX_ABS_VELOCITY_RAD_S:
            raise ValueError('%s: position %r rad / velocity %r rad/s out of range (|q| <= %g, '
                             '|dq| <= %g)' % (name, p, v, MAX_ABS_POSITION_RAD,
                                              MAX_ABS_VELOCITY_RAD_S))
        i = joint_names.index(name)
        q[i], dq[i], present[i] = p, v, True
    missing = [name for name in required if not present[joint_names.index(name)]]
    if missing:
        raise ValueError('missing joint(s) %s' % ', '.join(missing))
    return tuple(q), tuple(dq), tuple(present)


def reference_message_problem(names, positions, velocities, accelerations,
                              joint_names=JOINT_NAMES):
    """Return why a JointReference message's fields are unusable, or None.

    A message names its joints once each (known ones) with as many positions, and
    optionally velocities (+ accelerations, only with velocities); velocity only is an
    open-loop rate command for joints without feedback and takes no acceleration.
    """
    open_loop = bool(names) and not positions and bool(velocities)
    if not names:
        return 'no joint names'
    if len(set(names)) != len(names):
        return 'duplicate joint names %s' % names
    if open_loop and accelerations:
        return 'a velocity-only (open-loop) reference takes no acceleration'
    if len(positions) != len(names) and not open_loop:
        return '%d names but %d positions' % (len(names), len(positions))
    if velocities and len(velocities) != len(names):
        return '%d names but %d velocities' % (len(names), len(velocities))
    if accelerations and len(accelerations) != len(names):
        return '%d names but %d accelerations' % (len(names), len(accelerations))
    if accelerations and not velocities:
        return 'acceleration given without velocity'
    unknown = [n for n in names if n not in joint_names]
    if unknown:
        return 'unknown joint(s) %s' % unknown
    if not all(math.isfinite(v) for v in list(positions) + list(velocities)
               + list(accelerations)):
        return 'non-finite values'
    return None
