"""The load of the plant: a point mass on the wire below the crane tip (ROS-free).

The thesis is silent beyond eq. 3.20 (the load as a mass at the tip).  Here the load
hangs vertically below the crane tip (eq. 3.21, frames of ERRATA 4, 6) on the paid-out
wire, without swing::

    hanging_length = wire_length - wire_on_reel       [m]
    load = tip - (0, 0, hanging_length)               (inertial frame 0, z up)

While it hangs, its mass loads the crane tip (tau_L, eq. 3.22) and the winch.  When
its z reaches ``ground_height`` it lands: it stays where it touched down, the wire goes
slack (load mass seen by crane and winch -> 0), and the touchdown speed (downward speed
of the load at contact [m/s], > 0) is recorded.  When the wire is reeled in until the
load would be above the ground it lifts off again.  The load is a separate state so
that a swinging pendulum can replace :meth:`HangingLoadMixin._update_load`.
"""

import math


class HangingLoadMixin:
    """Tip and load kinematics, touchdown and lift-off of :class:`crane_sim.plant.Plant`.

    Uses the plant's ``crane`` model, ``q``, ``dq``, ``wire_rate``, ``ground_height``,
    ``hanging_length()`` and ``_tip_geometry`` (h, L1, L2).
    """

    def _tip_height(self):
        """Return (tip z [m], tip z rate [m/s]) cheaply (eq. 3.21, frames of ERRATA 4, 6).

        z_tip = h + L1 sin(theta2) + L2 sin(theta2 + theta3); the unit tests check it
        against ``CraneModel.tip_position``.
        """
        h, arm1, arm2 = self._tip_geometry
        q2 = self.q[1]
        q23 = q2 + self.q[2]
        dq2 = self.dq[1]
        return (h + arm1 * math.sin(q2) + arm2 * math.sin(q23),
                arm1 * math.cos(q2) * dq2 + arm2 * math.cos(q23) * (dq2 + self.dq[2]))

    def _update_load(self, initial=False, tip=None):
        """Update the load after a step: hanging, touchdown, resting on the ground, lift-off.

        Per physics step only the height is checked (cheap); positions are computed on
        demand by :attr:`load_position`.  ``tip``: (z, z rate) of the tip if known (a
        frozen step: the crane at rest where the last step left it), else computed.
        """
        tip_z, tip_vz = self._tip_height() if tip is None else tip
        z = tip_z - self.hanging_length()
        if self.landed:
            if z > self.ground_height:
                self.landed = False         # the wire is taut again: lift-off
            return
        if z <= self.ground_height:
            tip = self.tip_position()
            self._landed_position = [tip[0], tip[1], self.ground_height]
            self.landed = True
            if not initial:
                self.touchdown_speed = max(0.0, -(tip_vz + self.wire_rate))
                self.touchdown_time = self.time
                self.touchdown_count += 1

    @property
    def load_position(self):
        """Return the load position in frame 0 [m] (on the ground where it landed)."""
        if self.landed:
            return list(self._landed_position)
        tip = self.tip_position()
        return [tip[0], tip[1], tip[2] - self.hanging_length()]

    @property
    def load_velocity(self):
        """Return the load velocity in frame 0 [m/s] (tip velocity + Ldot up; 0 landed)."""
        if self.landed:
            return [0.0, 0.0, 0.0]
        jacobian = self.crane.tip_jacobian(self.q)
        dq = self.dq
        v = [float(jacobian[i][0] * dq[0] + jacobian[i][1] * dq[1] + jacobian[i][2] * dq[2])
             for i in range(3)]
        v[2] += self.wire_rate
        return v

    def tip_position(self, q=None):
        """Return the crane tip in frame 0 [m] (eq. 3.21)."""
        p = self.crane.tip_position(self.q if q is None else q)
        return (float(p[0]), float(p[1]), float(p[2]))
