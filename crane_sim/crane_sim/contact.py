"""Crane accelerations with actuator friction and end stops (ROS-free part of the plant).

Eq. 3.19 with 3.22 and 3.27, ``D q'' + C q' + G = tau_L(m_L) + Q (u + f) + tau_stop``,
solved for ``q''`` in the closed form of its block structure (``D`` has the base entry
``d11`` and the arm block ``d22, d23, d33``), with the generated scalar terms of
``CraneModel.dynamics_terms_scalar``.

* **Friction** (Table 4.2, App. A.2, §6.2): ``ActuatorModel.friction_force_scalar``, the
  regularised Karnopp law of the lead screws (direction-dependent static and dynamic
  friction, self-locking in ``lab``; zero in ``thesis``), evaluated in every RK4 stage
  so that a held actuator also resists the end-stop reaction of the other arm.  It needs
  the force a held actuator must resist.  Its ``axial_load`` (the friction magnitude) is
  ``Q^-1 (tau_L - C q' - G)``; the ``applied_force`` is the motor force plus that load
  plus the end-stop reaction.  That is exact while both arm actuators are held.  When one
  arm slips and the other is held, the held one must also take the inertial coupling of
  the moving arm (D23): with ``ddq_j = 0``, row j of eq. 3.19 gives the generalized force
  on joint j as ``r_j - D_jk r_k / D_kk``, with r the generalized forces without the held
  joint's friction.  Without it the coupling would drag the held arm through its stick
  band (the upper arm would sink while the lower arm moves).  The held screw carries that
  coupled load, so it is also its ``axial_load``: a self-locking screw (friction
  coefficients > 1) is never back-driven by it.
* **End stops** (Table 4.3): a one-sided spring-damper (crane.yaml ``end_stops``
  stiffness and damping) acts only past a joint limit, inside the RK4 stages; an
  inelastic backstop (:meth:`ContactMixin._limit_penetration`) keeps a joint within
  ``max_stop_penetration_rad`` of its limit.

Units: SI, radians.  Hot path: scalar Python on floats.
"""


class ContactMixin:
    """Friction, end stops and eq. 3.19 of :class:`crane_sim.plant.Plant`.

    Uses the plant's ``crane`` and ``actuators`` models, ``actuator_force`` (the motor
    force, held over a step) and ``max_stop_penetration_rad``; each evaluation leaves
    ``_stage_friction``, ``_stage_terms`` and ``_stage_held`` for the integrator.
    """

    def _init_contact(self):
        """Cache the limits, stop and friction constants of the models as floats."""
        crane = self.crane
        actuators = self.actuators
        self.lower_limits = [float(v) for v in crane.joint_lower_limits]
        self.upper_limits = [float(v) for v in crane.joint_upper_limits]
        self.stop_sensor_distance_rad = [float(v) for v in crane.stop_sensor_distance]
        self._stops = tuple(zip(self.lower_limits, self.upper_limits,
                                [float(v) for v in crane.end_stop_stiffness],
                                [float(v) for v in crane.end_stop_damping]))
        self._limits_flat = (self.lower_limits[0], self.upper_limits[0], self.lower_limits[1],
                             self.upper_limits[1], self.lower_limits[2], self.upper_limits[2])
        self._terms = crane.dynamics_terms_scalar
        self._friction = actuators.friction_force_scalar
        self._friction_enabled = bool(actuators.friction_enabled)
        self._stick = tuple((float(actuators.friction['stick_speed'][j]),
                             float(actuators.friction['stick_damping'][j]))
                            for j in range(3))

    def _stop_torque(self, j, position, velocity):
        """Return the hard-stop torque of joint j [N m] (one-sided spring-damper)."""
        low, high, stiffness, damping = self._stops[j]
        if position > high:
            return min(0.0, -stiffness * (position - high) - damping * velocity)
        if position < low:
            return max(0.0, -stiffness * (position - low) - damping * velocity)
        return 0.0

    def _accelerations(self, q1, q2, q3, dq1, dq2, dq3, mass, terms=None):
        """Return (ddq1, ddq2, ddq3) [rad/s^2] of eq. 3.19 with friction and end stops.

        u = motor force (held over the step) + friction of the state (per RK4 stage, see
        the module docstring).  ``terms``: the model terms of this very state if known (a
        crane at rest where the last step left it), else evaluated.  A stop acts only
        past its limit (where ``_stop_torque`` is not 0).  Friction acts on the applied
        force of each drive (motor, load, gravity and, past a limit, the end stop); a held
        arm drive whose partner slips also takes the partner's inertial coupling (module
        docstring).  ``_stage_held``: every drive holds (in its stick band, its friction
        cancelling the applied force); the friction forces are kept in ``_stage_friction``.
        One function: it runs four times per physics step, and a call per stage costs.
        """
        if terms is None:
            terms = self._terms(q1, q2, q3, dq1, dq2, dq3, mass)
        d11, d22, d23, d33, cq1, cq2, cq3, g1, g2, g3, tl1, tl2, tl3, q22, q33 = terms
        force0, force1, force2 = self.actuator_force
        lim = self._limits_flat
        past1 = not (lim[0] <= q1 <= lim[1])
        past2 = not (lim[2] <= q2 <= lim[3])
        past3 = not (lim[4] <= q3 <= lim[5])
        stop1 = self._stop_torque(0, q1, dq1) if past1 else 0.0
        stop2 = self._stop_torque(1, q2, dq2) if past2 else 0.0
        stop3 = self._stop_torque(2, q3, dq3) if past3 else 0.0
        if self._friction_enabled:
            friction = self._friction
            axial1 = tl1 - cq1 - g1
            axial2 = (tl2 - cq2 - g2) / q22
            axial3 = (tl3 - cq3 - g3) / q33
            # generalized forces on the joints without friction (motor, load, gravity, stops)
            r1 = force0 + axial1
            r2 = q22 * (force1 + axial2)
            r3 = q33 * (force2 + axial3)
            if past1:
                r1 += stop1
            if past2:
                r2 += stop2
            if past3:
                r3 += stop3
            v2 = q22 * dq2
            v3 = q33 * dq3
            applied2 = r2 / q22
            applied3 = r3 / q33
            f1 = friction(0, dq1, r1, axial1)
            f2 = friction(1, v2, applied2, axial2)
            f3 = friction(2, v3, applied3, axial3)
            # held: in the stick band, the friction cancels the applied force (not at its
            # limit)
            (stick1, damping1), (stick2, damping2), (stick3, damping3) = self._stick
            held2 = (abs(v2) <= stick2 and abs(f2 + applied2 + damping2 * v2)
                     <= 1e-9 * (1.0 + abs(applied2)))
            held3 = (abs(v3) <= stick3 and abs(f3 + applied3 + damping3 * v3)
                     <= 1e-9 * (1.0 + abs(applied3)))
            if held2 and not held3:
                applied = (r2 - d23 * (r3 + q33 * f3) / d33) / q22
                f2 = friction(1, v2, applied, applied - force1)
                self._stage_held = False
            elif held3 and not held2:
                applied = (r3 - d23 * (r2 + q22 * f2) / d22) / q33
                f3 = friction(2, v3, applied, applied - force2)
                self._stage_held = False
            else:
                self._stage_held = held2 and held3 and abs(dq1) <= stick1 and abs(
                    f1 + r1 + damping1 * dq1) <= 1e-9 * (1.0 + abs(r1))
        else:
            f1 = f2 = f3 = 0.0
            self._stage_held = False
        self._stage_friction = (f1, f2, f3)
        self._stage_terms = terms
        r1 = force0 + f1 + tl1 - cq1 - g1
        r2 = q22 * (force1 + f2) + tl2 - cq2 - g2
        r3 = q33 * (force2 + f3) + tl3 - cq3 - g3
        if past1:
            r1 += stop1
        if past2:
            r2 += stop2
        if past3:
            r3 += stop3
        inv_det = 1.0 / (d22 * d33 - d23 * d23)
        return (r1 / d11, (d33 * r2 - d23 * r3) * inv_det, (d22 * r3 - d23 * r2) * inv_det)

    def _limit_penetration(self, q, dq):
        """Backstop of the spring-damper stops: never more than max_penetration past a limit.

        Inelastic clamp (position onto limit +- max_penetration, velocity into the
        stop removed); inactive in normal operation (the stops deflect ~0.1 deg).
        """
        margin = self.max_stop_penetration_rad
        for j in range(3):
            low = self.lower_limits[j] - margin
            high = self.upper_limits[j] + margin
            if q[j] < low:
                q[j] = low
                dq[j] = max(dq[j], 0.0)
            elif q[j] > high:
                q[j] = high
                dq[j] = min(dq[j], 0.0)
