"""The plant's time stepping: RK4 on the crane, the winch and the load per physics step.

Thesis §3.1, eq. 3.19: the crane state (q, q') is integrated with classical RK4 at
``physics_dt`` (1 ms), the actuator force ``u`` held over the step; each stage evaluates
friction and end stops (:mod:`crane_sim.contact`).  Each physics step then advances the
winch (:mod:`crane_sim.winch_drive`, eq. 3.42) and updates the load
(:mod:`crane_sim.load`).

A step that finds the crane at rest and held (``_stage_held``: self-locking or balanced
drives, or |q'| and |q''| below 1e-12) sets ``_frozen``; while its forces, its state
and its load mass stay those the rest was found for, the crane is not integrated again
and only the winch and the load advance.  A new force on a crane at rest re-evaluates
only the friction, with the model terms of the rest.  Both shortcuts give the floats of
the full step (``test_plant.py::test_rest_shortcut_gives_the_floats_of_the_full_step``).

Units: SI, radians.  Hot path: scalar Python on floats.
"""

import math

from crane_sim.conventions import finite


class IntegratorMixin:
    """Simulated time and the physics step of :class:`crane_sim.plant.Plant`."""

    _quiet = 1e-12
    """|dq| [rad/s] and |ddq| [rad/s^2] below which a crane counts as at rest."""
    _held_quiet = 1e-6
    """|dq| [rad/s] below which a crane whose drives all stick counts as at rest.

    In the stick band a held drive's speed decays as exp(-c t / m) (c the stick
    damping, c/m 196-462 1/s in the lab preset): from 1e-6 rad/s on it would still
    travel about 5e-9 rad, and take 30-70 RK4 steps to get to 1e-12."""

    @staticmethod
    def _check_dt(physics_dt):
        """Return ``physics_dt`` [s] if in (0, 0.01], else raise ``ValueError``."""
        dt = finite('physics_dt', physics_dt)
        if not 0.0 < dt <= 0.01:
            raise ValueError('physics_dt must be in (0, 0.01] s, got %r' % dt)
        return dt

    @property
    def time(self):
        """Return the simulated time [s] (whole physics steps since the start).

        Steps taken before a change of :attr:`physics_dt` keep their old length: the time
        at the change is kept as an offset, so the clock never jumps and the sensor
        emulation never sees a negative sample interval.
        """
        return self._time_offset_s + (self.step_count - self._step_offset) * self._physics_dt

    @property
    def physics_dt(self):
        """Return the physics step [s]."""
        return self._physics_dt

    @physics_dt.setter
    def physics_dt(self, value):
        dt = self._check_dt(value)
        if getattr(self, '_physics_dt', None) is not None:
            self._time_offset_s = self.time
            self._step_offset = self.step_count
        self._physics_dt = dt

    def steps_per_period(self, period_s):
        """Return the whole number of physics steps in ``period_s`` [s].

        :raises ValueError: period not a positive multiple of physics_dt (to 1e-9).
        """
        period = finite('period', period_s)
        steps = int(round(period / self.physics_dt))
        if steps < 1 or abs(steps * self.physics_dt - period) > 1e-9 * max(1.0, period):
            raise ValueError('period %r s is not a positive whole multiple of physics_dt %r s'
                             % (period, self.physics_dt))
        return steps

    def step(self, period_s):
        """Advance by ``period_s`` [s] (a whole number of physics steps).

        A crane that a step found at rest and held (``_physics_step``) is not integrated
        again while its forces, its state and its load mass stay those the rest was
        found for: such a step advances only the winch and the load.  Within a period
        only a touchdown or a lift-off (the load mass) can end that; a new force comes
        with the next period.
        """
        steps = self.steps_per_period(period_s)
        crane_mass = self._crane_mass
        winch_step = self._winch_step
        update_load = self._update_load
        k = 0
        while k < steps:
            frozen = self._frozen
            if not (frozen is not None and frozen[0] == self.actuator_force
                    and frozen[1] == crane_mass() and frozen[2] == self.q
                    and self.dq == [0.0, 0.0, 0.0]):
                self._physics_step()
                k += 1
                frozen = self._frozen
                if frozen is None:
                    continue
            # at rest and held: the tip has not moved either
            dt = self.physics_dt
            mass, tip = frozen[1], frozen[3]
            while k < steps and crane_mass() == mass:
                winch_step(dt)
                self.step_count += 1
                update_load(tip=tip)
                k += 1

    def _crane_mass(self):
        return 0.0 if self.landed else self.load_mass_kg

    def _physics_step(self):
        """Advance one physics step: actuators, crane (RK4), winch, load.

        A crane at rest with its old force is the caller's (``step``); a new force on a
        crane at rest re-evaluates only the friction, with the model terms of the rest.
        """
        dt = self.physics_dt
        q1, q2, q3 = self.q
        dq1, dq2, dq3 = self.dq
        mass = self._crane_mass()
        frozen = self._frozen
        at_rest = dq1 == 0.0 and dq2 == 0.0 and dq3 == 0.0
        rest_terms = rest_tip = None
        if frozen is not None and at_rest and frozen[1] == mass and frozen[2] == self.q:
            # a new force on the crane at rest: same model terms, new friction
            rest_terms, rest_tip = frozen[4], frozen[3]
        self._frozen = None
        acc = self._accelerations
        a1 = acc(q1, q2, q3, dq1, dq2, dq3, mass, rest_terms)
        self.friction = list(self._stage_friction)
        t = self._stage_terms
        self.axial_load = [t[10] - t[4] - t[7], (t[11] - t[5] - t[8]) / t[13],
                           (t[12] - t[6] - t[9]) / t[14]]
        quiet = self._quiet
        held_quiet = self._held_quiet
        if ((abs(dq1) < quiet and abs(dq2) < quiet and abs(dq3) < quiet
                and abs(a1[0]) < quiet and abs(a1[1]) < quiet and abs(a1[2]) < quiet)
                or (self._stage_held and abs(dq1) < held_quiet and abs(dq2) < held_quiet
                    and abs(dq3) < held_quiet)):
            # at rest and held (self-locking / balanced): nothing moves this step
            self.dq = [0.0, 0.0, 0.0]
            self.ddq = [0.0, 0.0, 0.0]
            # (force, mass, q, tip, the terms if evaluated at dq = 0 exactly: reusable)
            if rest_tip is None:
                rest_tip = (self._tip_height()[0], 0.0)
            self._frozen = (list(self.actuator_force), mass, list(self.q), rest_tip,
                            t if at_rest else None)
        else:
            # ---- classical RK4 on the crane, u held over the step
            h = 0.5 * dt
            v1, v2, v3 = dq1 + h * a1[0], dq2 + h * a1[1], dq3 + h * a1[2]
            b1 = acc(q1 + h * dq1, q2 + h * dq2, q3 + h * dq3, v1, v2, v3, mass)
            w1, w2, w3 = dq1 + h * b1[0], dq2 + h * b1[1], dq3 + h * b1[2]
            c1 = acc(q1 + h * v1, q2 + h * v2, q3 + h * v3, w1, w2, w3, mass)
            x1, x2, x3 = dq1 + dt * c1[0], dq2 + dt * c1[1], dq3 + dt * c1[2]
            d1 = acc(q1 + dt * w1, q2 + dt * w2, q3 + dt * w3, x1, x2, x3, mass)
            s = dt / 6.0
            nq = [q1 + s * (dq1 + 2.0 * v1 + 2.0 * w1 + x1),
                  q2 + s * (dq2 + 2.0 * v2 + 2.0 * w2 + x2),
                  q3 + s * (dq3 + 2.0 * v3 + 2.0 * w3 + x3)]
            ndq = [dq1 + s * (a1[0] + 2.0 * b1[0] + 2.0 * c1[0] + d1[0]),
                   dq2 + s * (a1[1] + 2.0 * b1[1] + 2.0 * c1[1] + d1[1]),
                   dq3 + s * (a1[2] + 2.0 * b1[2] + 2.0 * c1[2] + d1[2])]
            self._limit_penetration(nq, ndq)
            if not all(map(math.isfinite, nq + ndq)):
                raise FloatingPointError(
                    'crane state not finite at t = %.6f s (q = %s, dq = %s, force = %s)'
                    % (self.time, nq, ndq, self.actuator_force))
            self.ddq = [(ndq[0] - dq1) / dt, (ndq[1] - dq2) / dt, (ndq[2] - dq3) / dt]
            self.q = nq
            self.dq = ndq
        # ---- winch
        self._winch_step(dt)
        self.step_count += 1
        self._update_load()
