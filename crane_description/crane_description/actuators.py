"""Actuator drive model: current <-> force and lead-screw friction.

Three drives, always in the order [base drive, lower actuator, upper actuator]
with u = [tau_base (N m), F_lower (N), F_upper (N)]:

* Motor torque K_t i drives the output through eta (Table 4.2 / App. A.2,
  ERRATA 21): ``u = K_t i / eta``.  eta is the motor torque per unit output:
  for the linear actuators eta = lead/(2 pi) / (gear ratio * efficiency) [m];
  for the base it is (13/74)/(186*0.86) = 1.0983e-3 [N m per N m] (Table 4.2
  prints 0.011).
* Sign: positive current gives positive u; a positive linear-actuator force
  extends the actuator, which lifts its arm.  The thesis' simulations use this
  sign (holding currents +2.1 A / +1.7 A); the lab's current set-points in
  Sec. 6.2 have the opposite sign (lifting needs about -5.5 A), recorded as
  ``actuators.hardware_current_sign = -1`` for a hardware driver.
* Friction (Sec. 6.2): the lower actuator needed about -5.5 A (lab sign) to
  start lifting and about 3 A to start lowering; it could not lift 6 kg at
  -7 A, and once moving (dynamic friction) it slowed down again.  All three
  observations fit lead-screw friction that scales with the axial load the
  screw carries, with different values per direction (see ``crane.yaml``).
  Limits larger than the load make the actuator self-locking: the arm does not
  sink at zero current and must be driven down (Sec. 6.2, "the current must
  be reversed").

The friction law :func:`friction_force` is a regularised Karnopp model that a
fixed-step integrator can use without chattering.
"""

import math

import numpy as np


def friction_force(speed, applied_force, static_extend, static_retract, kinetic_extend,
                   kinetic_retract, viscous, stick_speed, stick_damping):
    """Return the friction force of one actuator (regularised Karnopp model).

    Positive forces and speeds point in the extending direction.

    * Slip, ``|speed| > stick_speed``: ``-(kinetic + viscous |speed|)``
      against the motion, with the kinetic value of the direction of motion.
    * Stick, ``|speed| <= stick_speed``: the force that cancels the applied
      force and damps the residual speed, ``-(applied_force + stick_damping
      speed)``, limited to ``[-static_extend, +static_retract]``.  Below the
      breakaway limit the net force is ``-stick_damping speed``, so the speed
      decays to zero instead of chattering around it; above it the actuator
      accelerates out of the band and slips.

    A fixed step dt is stable if ``stick_damping dt / m_eff < 1`` (explicit
    Euler; RK4 tolerates up to about 2.7), with m_eff the effective mass at
    the actuator, and ``stick_speed`` should exceed the speed change of one
    step at the largest net force.

    :param speed: actuator speed [m/s] (base: rad/s).
    :param applied_force: net force without friction [N] (base: N m): motor
        force plus the external axial load
        (:meth:`crane_description.crane_model.CraneModel.actuator_axial_loads`).
    :param static_extend: breakaway limit against extension [N] (>= 0).
    :param static_retract: breakaway limit against retraction [N] (>= 0).
    :param kinetic_extend: sliding friction while extending [N] (>= 0).
    :param kinetic_retract: sliding friction while retracting [N] (>= 0).
    :param viscous: viscous coefficient [N s/m] (>= 0).
    :param stick_speed: half width of the stick band [m/s] (> 0).
    :param stick_damping: damping inside the stick band [N s/m] (>= 0).
    :returns: friction force [N] (base: N m).
    """
    if speed > stick_speed:
        return -(kinetic_extend + viscous * speed)
    if speed < -stick_speed:
        return kinetic_retract - viscous * speed
    hold = -(applied_force + stick_damping * speed)
    if hold < -static_extend:
        return -static_extend
    if hold > static_retract:
        return static_retract
    return hold


def _vector3(name, value):
    array = np.asarray(value, dtype=float)
    if array.shape != (3,):
        raise ValueError('%s must have shape (3,), got %s' % (name, array.shape))
    if not np.all(np.isfinite(array)):
        raise ValueError('%s must be finite, got %s' % (name, array))
    return array


class ActuatorModel:
    """Current/force conversion and friction of the three drives.

    :param params: dict from :func:`crane_description.parameters.load_parameters`
        (uses its ``actuators`` section).
    :raises ValueError: missing or invalid parameters.
    """

    FRICTION_KEYS = ('static_load_coefficient_extend', 'static_load_coefficient_retract',
                     'kinetic_load_coefficient_extend', 'kinetic_load_coefficient_retract',
                     'static_force', 'kinetic_force', 'viscous', 'stick_speed', 'stick_damping')

    def __init__(self, params):
        try:
            section = params['actuators']
            self.torque_constant = _vector3('actuators.torque_constant_n_m_per_a',
                                            section['torque_constant_n_m_per_a'])
            self.eta = _vector3('actuators.eta', section['eta'])
            self.current_limit_a = float(section['current_limit_a'])
            self.hardware_current_sign = float(section['hardware_current_sign'])
            friction = section['friction']
            self.friction_enabled = bool(friction['enabled'])
            self.friction = {key: _vector3('actuators.friction.%s' % key, friction[key])
                             for key in self.FRICTION_KEYS}
        except (KeyError, TypeError) as error:
            raise ValueError('actuator parameters incomplete: missing %s' % error) from None
        if np.any(self.torque_constant <= 0) or np.any(self.eta <= 0):
            raise ValueError('torque constants and eta must be > 0')
        if not math.isfinite(self.current_limit_a) or self.current_limit_a <= 0:
            raise ValueError('current_limit_a must be finite and > 0, got %r'
                             % self.current_limit_a)
        if self.hardware_current_sign not in (-1.0, 1.0):
            raise ValueError('hardware_current_sign must be +1 or -1')
        for key, values in self.friction.items():
            if np.any(values < 0):
                raise ValueError('actuators.friction.%s must be >= 0, got %s' % (key, values))
        if np.any(self.friction['stick_speed'] <= 0):
            raise ValueError('actuators.friction.stick_speed must be > 0')
        #: output per ampere [N m/A, N/A, N/A] = K_t / eta
        self.force_per_ampere = self.torque_constant / self.eta
        self.force_limit = self.force_per_ampere * self.current_limit_a
        self._friction_rows = tuple(
            tuple(float(self.friction[key][i]) for key in self.FRICTION_KEYS) for i in range(3))

    def current_to_force(self, current_a):
        """Return u (3,) [N m, N, N] produced by motor currents (3,) [A] (u = K_t i / eta)."""
        return self.force_per_ampere * _vector3('current_a', current_a)

    def force_to_current(self, force):
        """Return the motor currents (3,) [A] that produce u (3,) [N m, N, N]."""
        return _vector3('force', force) / self.force_per_ampere

    def friction_limits(self, index, axial_load):
        """Return (static_extend, static_retract, kinetic_extend, kinetic_retract) [N].

        Limits = load-independent part + coefficient * |axial_load|, zero if
        friction is disabled.
        """
        if not self.friction_enabled:
            return (0.0, 0.0, 0.0, 0.0)
        (s_ext, s_ret, k_ext, k_ret, s_force, k_force, _, _, _) = self._friction_rows[index]
        load = abs(axial_load)
        return (s_force + s_ext * load, s_force + s_ret * load,
                k_force + k_ext * load, k_force + k_ret * load)

    def friction_force_scalar(self, index, speed, applied_force, axial_load):
        """Return the friction force of drive ``index`` (0 base, 1 lower, 2 upper).

        Float-only hot path for the plant; see :func:`friction_force`.

        :param speed: actuator speed [m/s] (base: rad/s), e.g. from
            ``CraneModel.actuator_rates``.
        :param applied_force: motor force + external axial load [N] (base: N m).
        :param axial_load: external axial load the screw carries [N] (base: N m).
        """
        if not self.friction_enabled:
            return 0.0
        (s_ext, s_ret, k_ext, k_ret, s_force, k_force, viscous, stick_speed,
         stick_damping) = self._friction_rows[index]
        load = abs(axial_load)
        return friction_force(speed, applied_force, s_force + s_ext * load,
                              s_force + s_ret * load, k_force + k_ext * load,
                              k_force + k_ret * load, viscous, stick_speed, stick_damping)

    def friction_force(self, actuator_speed, applied_force, axial_load):
        """Return the friction of all drives (3,) [N m, N, N].

        :param actuator_speed: (3,) [rad/s, m/s, m/s] = [q1', L_lower', L_upper'].
        :param applied_force: (3,) motor force + external axial load.
        :param axial_load: (3,) external axial loads
            (``CraneModel.actuator_axial_loads``).
        """
        speed = _vector3('actuator_speed', actuator_speed)
        applied = _vector3('applied_force', applied_force)
        load = _vector3('axial_load', axial_load)
        return np.array([self.friction_force_scalar(i, speed[i], applied[i], load[i])
                         for i in range(3)])
