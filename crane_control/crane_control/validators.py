"""Rules between parameters of the crane_control nodes (the schemas hold the rest).

Each rule takes the proposed :class:`crane_common.parameter_schema.Params` (the current
values merged with the request) and returns the reason to refuse it, or None.
"""

from crane_control.backstepping_gains import BacksteppingGains, check_sampled_stability
from crane_control.teleop_mapping import TeleopMapping


def gains_from_params(params):
    """Return :class:`BacksteppingGains` from the node's parameters (ValueError if bad).

    A1, A2 solve the Lyapunov equation with P and Q (eq. 2.30, ERRATA 20).
    """
    return BacksteppingGains.from_values(
        p1=params['gains.p1'], p2=params['gains.p2'], k_i=params['gains.k_i'],
        q1=params['gains.q1'], q2=params['gains.q2'])


def position_controller(params):
    """Refuse gains whose closed loop is unstable when sampled at ``control_period``."""
    try:
        check_sampled_stability(gains_from_params(params), params['control_period'])
    except ValueError as error:
        return 'invalid gains: %s' % error
    return None


def teleop_mapping(params):
    """Return the :class:`TeleopMapping` of the teleop parameters (ValueError if bad)."""
    return TeleopMapping(
        axis={'base': params['axis_joint.base'], 'lower': params['axis_joint.lower'],
              'upper': params['axis_joint.upper'], 'winch': params['axis_winch']},
        scale={'base': params['scale_joint.base'], 'lower': params['scale_joint.lower'],
               'upper': params['scale_joint.upper'], 'winch': params['scale_winch']},
        enable_button=params['enable_button'], estop_button=params['estop_button'],
        soft_land_button=params['soft_land_button'], cancel_button=params['cancel_button'],
        deadzone=params['deadzone'])


def teleop(params):
    """Refuse a button / axis mapping that TeleopMapping refuses (e.g. a button used twice)."""
    try:
        teleop_mapping(params)
    except ValueError as error:
        return str(error)
    return None
