"""The simulated winch drive: brake, voltage and speed modes on the winch model (ROS-free).

Thesis §3.2, eq. 3.42: the armature current and the reel speed of the DC winch motor
(:class:`crane_description.winch_model.WinchModel`), stepped by ``WinchModel.step``, the
exact exponential of the stiff current/speed pair, with the wire on the reel kept in
[0, wire_length].  The modes are those of crane_msgs/WinchCommand:

* 0 **brake**: the reel is locked and the motor off; without back-EMF (Ldot = 0) the
  armature current decays.
* 1 **voltage**: the commanded motor voltage, clamped to +-``voltage_limit_v``.
* 2 **speed**: the speed loop of the DEC 50/5 motor controller (§5.1.2),
  :class:`WinchSpeedLoop`: back-EMF feed-forward plus a PI on the wire rate with
  anti-windup.

The feedback (:meth:`WinchDriveMixin.winch_feedback`) reports the wire tension
``T = m_L (g + kappa Lddot) / capstan factor`` of the winch model and the slack flag of
crane_msgs/WinchFeedback.

Signs: ``wire_on_reel`` L, ``Ldot`` > 0 reels in, a positive voltage reels in,
``wire_speed`` = -Ldot (> 0 pays out).  Units: SI.
"""

from crane_sim.conventions import (finite, WINCH_MODE_BRAKE, WINCH_MODE_SPEED,
                                   WINCH_MODE_VOLTAGE, WINCH_MODES)


class WinchSpeedLoop:
    """The winch motor controller's speed mode (DEC 50/5, §5.1.2): feed-forward + PI.

    ``V = k_e(L) Ldot_ref + R_a i_hold(L, m) + kp (Ldot_ref - Ldot) + xi``,
    ``xi' = ki (Ldot_ref - Ldot)``, V clamped to +-voltage_limit; xi stops integrating
    while V is clamped in the direction of the error (anti-windup).  The feed-forward
    uses the model's back-EMF gain and holding current (the real controller is tuned
    to its motor the same way).  ``Ldot_ref = -speed`` (speed > 0 pays out).

    :param winch: WinchModel.
    :param kp_v_per_m_s: proportional gain [V/(m/s)], >= 0.
    :param ki_v_per_m: integral gain [V/m], >= 0.
    """

    def __init__(self, winch, kp_v_per_m_s=40.0, ki_v_per_m=800.0):
        self.winch = winch
        self.kp = finite('speed loop kp', kp_v_per_m_s)
        self.ki = finite('speed loop ki', ki_v_per_m)
        if self.kp < 0.0 or self.ki < 0.0:
            raise ValueError('speed loop gains must be >= 0, got kp=%r ki=%r' % (self.kp, self.ki))
        self.integral_v = 0.0

    def reset(self):
        """Clear the integral state (on entering speed mode)."""
        self.integral_v = 0.0

    def voltage(self, wire_rate_ref_m_s, wire_on_reel_m, wire_rate_m_s, load_mass_kg, dt):
        """Return the motor voltage [V] for one step of ``dt`` [s]."""
        winch = self.winch
        limit = winch.voltage_limit_v
        error = wire_rate_ref_m_s - wire_rate_m_s
        feed_forward = (winch.back_emf_gain(wire_on_reel_m) * wire_rate_ref_m_s
                        + winch.armature_resistance
                        * winch.holding_current(wire_on_reel_m, load_mass_kg))
        unclamped = feed_forward + self.kp * error + self.integral_v
        if unclamped > limit:
            if error < 0.0:
                self.integral_v += self.ki * error * dt
            return limit
        if unclamped < -limit:
            if error > 0.0:
                self.integral_v += self.ki * error * dt
            return -limit
        self.integral_v += self.ki * error * dt
        return unclamped


class WinchDriveMixin:
    """The winch part of :class:`crane_sim.plant.Plant`: command, step and feedback.

    Uses the plant's ``winch`` (WinchModel), ``speed_loop`` (WinchSpeedLoop), the winch
    state (``wire_on_reel``, ``wire_rate``, ``wire_accel``, ``motor_current``,
    ``motor_voltage``, ``winch_mode``, ``winch_voltage_cmd``, ``winch_speed_cmd``) and
    ``landed`` / ``load_mass_kg`` of the load.
    """

    def set_winch_command(self, mode, voltage=0.0, speed=0.0):
        """Set the winch command (crane_msgs/WinchCommand semantics).

        :param mode: 0 brake, 1 voltage, 2 speed.
        :param voltage: motor voltage [V] for mode 1 (> 0 reels in), clamped to the limit.
        :param speed: wire speed setpoint [m/s] for mode 2 (> 0 pays out).
        :raises ValueError: unknown mode or non-finite values (the previous command stays).
        """
        if isinstance(mode, bool) or int(mode) != mode or int(mode) not in WINCH_MODES:
            raise ValueError('winch mode must be one of %s (brake, voltage, speed), got %r'
                             % (WINCH_MODES, mode))
        voltage = finite('winch voltage', voltage)
        speed = finite('winch speed', speed)
        mode = int(mode)
        if mode == WINCH_MODE_SPEED and self.winch_mode != WINCH_MODE_SPEED:
            self.speed_loop.reset()
        limit = self.winch.voltage_limit_v
        self.winch_mode = mode
        self.winch_voltage_cmd = min(max(voltage, -limit), limit)
        self.winch_speed_cmd = speed

    def _winch_step(self, dt):
        mass = 0.0 if self.landed else self.load_mass_kg
        mode = self.winch_mode
        winch = self.winch
        if mode == WINCH_MODE_BRAKE:
            # reel locked, motor off: no back-EMF (Ldot = 0), the current decays.
            self.motor_voltage = 0.0
            self.motor_current = winch.step_current(self.motor_current, self.wire_on_reel,
                                                    0.0, 0.0, dt)
            self.wire_accel = 0.0     # the brake's stopping impulse is not reported
            self.wire_rate = 0.0
            return
        if mode == WINCH_MODE_VOLTAGE:
            voltage = self.winch_voltage_cmd
        else:
            voltage = self.speed_loop.voltage(-self.winch_speed_cmd, self.wire_on_reel,
                                              self.wire_rate, mass, dt)
        self.motor_voltage = voltage
        rate0 = self.wire_rate
        self.wire_on_reel, self.wire_rate, self.motor_current = winch.step(
            self.wire_on_reel, self.wire_rate, self.motor_current, voltage, mass, dt)
        self.wire_accel = (self.wire_rate - rate0) / dt

    def hanging_length(self):
        """Return the wire below the tip, wire_length - wire_on_reel [m]."""
        return self.winch.wire_length_m - self.wire_on_reel

    def winch_feedback(self):
        """Return the winch feedback as a dict (crane_msgs/WinchFeedback fields, SI)."""
        # slack = the load (or the empty hook) rests on the ground (WinchFeedback.msg), not
        # "no pull": an empty hook hanging on the wire is no touchdown, and a winch that
        # lowers it sees its touchdown as the flag rising (crane_winch README)
        slack = self.landed
        mass = 0.0 if self.landed else self.load_mass_kg
        # T = m_L (g + kappa Lddot) at the load (winch_model.py), / capstan factor at the reel
        kappa = 1.0 if self.winch.include_load_inertia else 0.0
        tension = max(0.0, mass * (self.winch.gravity + kappa * self.wire_accel)
                      / self.winch.capstan_factor)
        return {
            'wire_on_reel': self.wire_on_reel,
            'wire_speed': -self.wire_rate,
            'motor_current': self.motor_current,
            'motor_voltage': self.motor_voltage,
            'wire_tension': tension,
            'slack_wire': bool(slack),
            'brake_engaged': self.winch_mode == WINCH_MODE_BRAKE,
        }
