"""What the lab PLC and the tests read from the plant: ADC frame, stop sensors, truth.

* **Inertial sensors** (Tables 5.1, 5.2, eq. 5.1): the accelerometers sit at the arm
  CoMs.  Their accelerations come in closed form (:meth:`LabReadoutsMixin._com_accelerations`,
  eq. 3.8 with ERRATA 4, 5, 6, the base slew included) and go with the body rotations
  and pitch rates to :class:`crane_sim.sensor_emulation.SensorEmulator`, which adds
  bias and noise and converts to int16 ADC counts.
* **Stop sensors** (§5.1.3): ``<joint>/lower_stop`` / ``<joint>/upper_stop`` of the two
  linear actuators switch on ``stop_sensor_distance_rad`` before the hard stop (the
  inductive sensors see the actuator approaching its end); the base drive has none.
* **Ground truth** for tests and plots, and the joint efforts ``Q u`` of
  ``sim/joint_states``.

Units: SI, radians; ADC counts are int16.
"""

import math

from crane_description.kinematics import body_rotation

from crane_sim.conventions import JOINT_NAMES


class LabReadoutsMixin:
    """Sensor frames, stop sensors and ground truth of :class:`crane_sim.plant.Plant`."""

    def _init_stop_sensors(self):
        """Name the stop-sensor channels of the two linear actuators (§5.1.3)."""
        self.digital_channels = []
        self._stop_checks = []
        for j in (1, 2):
            for side, name in ((-1, 'lower_stop'), (+1, 'upper_stop')):
                self.digital_channels.append('%s/%s' % (JOINT_NAMES[j], name))
                self._stop_checks.append((j, side))

    def _com_accelerations(self):
        """Return {body: (R, com accel (3,))} for the two arms, in closed form.

        Arm CoMs in planar frame-1 coordinates (eq. 3.8, ERRATA 4, 5): lower
        ``(k c2, h + k s2)``, upper ``(L1 c2 + n c23, h + L1 s2 + n s23)``; inertial
        ``p = (c1 x, -s1 x, z)`` (ERRATA 6) differentiated twice with the base slew
        (centripetal and Coriolis terms of theta1).  R = kinematics.body_rotation.
        The unit tests check it against :meth:`_com_accelerations_numeric`.
        """
        q1, q2, q3 = self.q
        dq1, dq2, dq3 = self.dq
        a1, a2, a3 = self.ddq
        arm1, k, n = self._com_geometry
        c1, s1 = math.cos(q1), math.sin(q1)
        c2, s2 = math.cos(q2), math.sin(q2)
        q23 = q2 + q3
        c23, s23 = math.cos(q23), math.sin(q23)
        w23 = dq2 + dq3
        b23 = a2 + a3
        out = {}
        for body, x, dx, ddx, ddz, cos_pitch, sin_pitch in (
                ('lower_arm', k * c2, -k * s2 * dq2, -k * (s2 * a2 + c2 * dq2 * dq2),
                 k * (c2 * a2 - s2 * dq2 * dq2), c2, s2),
                ('upper_arm', arm1 * c2 + n * c23, -arm1 * s2 * dq2 - n * s23 * w23,
                 -arm1 * (s2 * a2 + c2 * dq2 * dq2) - n * (s23 * b23 + c23 * w23 * w23),
                 arm1 * (c2 * a2 - s2 * dq2 * dq2) + n * (c23 * b23 - s23 * w23 * w23),
                 c23, s23)):
            centripetal = dq1 * dq1 * x
            accel = (c1 * ddx - 2.0 * s1 * dq1 * dx - c1 * centripetal - s1 * a1 * x,
                     -(s1 * ddx + 2.0 * c1 * dq1 * dx - s1 * centripetal + c1 * a1 * x),
                     ddz)
            out[body] = (body_rotation(q1, cos_pitch, sin_pitch), accel)
        return out

    def _com_accelerations_numeric(self, h=1e-3):
        """Return {body: (R, com accel (3,))} for the two arms (reference for tests).

        a = d2/dt2 com(q(t)) by the central difference of com along the local Taylor
        path q(t +- h) = q +- h dq + h^2/2 ddq (exact J ddq + dq' H dq to O(h^2)).
        """
        q, dq, ddq = self.q, self.dq, self.ddq
        centre = self.crane.body_poses(q)
        plus = self.crane.body_poses([q[i] + h * dq[i] + 0.5 * h * h * ddq[i] for i in range(3)])
        minus = self.crane.body_poses([q[i] - h * dq[i] + 0.5 * h * h * ddq[i]
                                       for i in range(3)])
        out = {}
        inv = 1.0 / (h * h)
        for body in ('lower_arm', 'upper_arm'):
            rotation, com = centre[body]
            cp = plus[body][1]
            cm = minus[body][1]
            out[body] = (rotation, [float((cp[i] - 2.0 * com[i] + cm[i]) * inv)
                                    for i in range(3)])
        return out

    def sample_io(self):
        """Return one ADC frame of the current state: (channel names, int16 counts)."""
        now = self.time
        dt = 0.0 if self._last_sample_time is None else now - self._last_sample_time
        self._last_sample_time = now
        arms = self._com_accelerations()
        dq = self.dq
        return self.sensors.sample(
            dt, arms['lower_arm'][0], arms['lower_arm'][1], dq[1],
            arms['upper_arm'][0], arms['upper_arm'][1], dq[1] + dq[2], base_rate_rad_s=dq[0])

    def digital_inputs(self):
        """Return (channel names, states): the stop sensors (§5.1.3)."""
        distance = self.stop_sensor_distance_rad
        states = []
        for j, side in self._stop_checks:
            if side < 0:
                states.append(self.q[j] <= self.lower_limits[j] + distance[j])
            else:
                states.append(self.q[j] >= self.upper_limits[j] - distance[j])
        return list(self.digital_channels), states

    def generalized_actuator_force(self):
        """Return Q u_motor [N m] per joint: the motor force of each drive on its joint.

        Friction is not included (it is internal to the actuator and reported by
        :meth:`ground_truth`), so zero current gives zero effort.
        """
        q = self.q
        terms = self._terms(q[0], q[1], q[2], 0.0, 0.0, 0.0, 0.0)
        force = self.actuator_force
        return [force[0], terms[13] * force[1], terms[14] * force[2]]

    def ground_truth(self):
        """Return a dict of true state: q, dq, ddq, tip, load position/velocity, touchdown."""
        return {
            'time': self.time,
            'q': list(self.q),
            'dq': list(self.dq),
            'ddq': list(self.ddq),
            'tip_position': list(self.tip_position()),
            'load_position': list(self.load_position),
            'load_velocity': list(self.load_velocity),
            'landed': self.landed,
            'touchdown_speed': self.touchdown_speed,
            'touchdown_time': self.touchdown_time,
            'actuator_force': list(self.actuator_force),
            'friction_force': list(self.friction),
            'currents': list(self.currents_cmd),
        }
