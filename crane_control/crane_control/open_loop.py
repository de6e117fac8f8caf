"""Open-loop rate drive of a joint without feedback (ROS-free; crane_control README).

A joint whose state the samples do not contain (the lab's base, Sec. 5.1.3) cannot take
a position reference; :class:`crane_control.position_control.PositionControlCore` drives
it with :class:`OpenLoopDrive` instead: a rate request becomes a current through the
model's inverse dynamics of the slew, ``tau_1 = D11(q) theta1'' + (C q')_1`` (eq. 3.19;
D is block diagonal, so the base row needs no arm acceleration), with the rate shaped by
the joint's speed and acceleration limits and braked to rest when the request is older
than the stream timeout.
"""

import math

from crane_control.joint_state import NUM_JOINTS
import numpy as np


class OpenLoopDrive:
    """Rate requests ({joint: (t, rad/s)}) and the shaped rates they drive (rad/s)."""

    def __init__(self):
        self.requests = {}
        self.rates = [0.0] * NUM_JOINTS

    def request(self, t, rates_rad_s):
        """Hold the requests ({joint index: rad/s}) given at time ``t`` until the next."""
        for i, rate in rates_rad_s.items():
            self.requests[i] = (t, rate)

    def active(self, now, timeout_s):
        """Return True while an open-loop joint moves or a fresh request asks it to."""
        return any(self.rates) or any(
            rate != 0.0 and now - t <= timeout_s for t, rate in self.requests.values())

    def drop(self):
        """Forget the requests and stop the shaped rates (a hold, a re-hold)."""
        self.requests = {}
        self.rates = [0.0] * NUM_JOINTS

    def current(self, t, dt, q, dq, controller, generator, i=0):
        """Return (current [A], effort, saturated, rate, acceleration) of joint ``i`` open loop.

        The requested rate (zero once older than the stream timeout) is approached at the
        joint's acceleration limit and capped at its speed limit; the effort is the
        model's inverse dynamics of that motion, D_ii theta_i'' + (C q')_i (eq. 3.19, the
        base row: D is block diagonal), with the shaped rate in q'.
        """
        request = self.requests.get(i)
        target = 0.0
        if request is not None and t - request[0] <= generator.stream_timeout_s:
            vmax = generator.max_velocity_rad_s[i]
            target = min(max(request[1], -vmax), vmax)
        rate = self.rates[i]
        step = generator.max_acceleration_rad_s2[i] * dt
        new_rate = rate + min(max(target - rate, -step), step)
        accel = (new_rate - rate) / dt
        self.rates[i] = new_rate
        if rate == 0.0 and new_rate == 0.0:
            return 0.0, 0.0, False, 0.0, 0.0
        state_rate = list(dq)
        state_rate[i] = rate
        dyn = controller.model.dynamics_terms(q, state_rate, controller.load_mass_kg)
        effort = float(dyn[0][i][i]) * accel + float(dyn[1][i])
        efforts = [0.0] * NUM_JOINTS
        efforts[i] = effort
        current = float(controller.actuators.force_to_current(np.array(efforts))[i])
        limit = controller.current_limit_a
        saturated = abs(current) > limit
        if saturated:
            current = math.copysign(limit, current)
            efforts = [0.0] * NUM_JOINTS
            efforts[i] = current
            effort = float(controller.actuators.current_to_force(np.array(efforts))[i])
        return current, effort, saturated, new_rate, accel
