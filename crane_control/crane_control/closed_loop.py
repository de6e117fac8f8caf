"""In-process closed-loop simulation: crane model plant + position controller (ROS-free).

Used by the acceptance tests (test_closed_loop.py), benchmarks and batch
scenarios.  The plant is the crane model ``D q'' + C q' + G = tau_L + Q u``
integrated with classical RK4 on ``CraneModel.forward_dynamics_scalar`` at
``physics_dt_s`` (1 ms); the controller runs every ``control_dt_s`` (10 ms)
on the true state (no sensors, no estimator) and its efforts are held
constant in between (zero-order hold).

An optional ``effort_fn(q, dq, u) -> u_effective`` (3 floats each) is
evaluated at every RK4 stage: the place for actuator friction (the
``ActuatorModel`` friction law of the ``lab`` preset).

Units: SI, rad.
"""

import math

import numpy as np


class ClosedLoopLog:
    """Samples at the control instants (arrays, first axis = time).

    Attributes: ``t`` (N,) s; ``q``, ``dq`` (N, 3) true state;
    ``ref_position``, ``ref_velocity``, ``ref_acceleration`` (N, 3);
    ``currents_a``, ``forces``, ``forces_requested``, ``z1``, ``z2`` (N, 3);
    ``saturated`` (N, 3) bool; ``gravity_estimate_m_s2``, ``xi``,
    ``lyapunov`` (N,); ``integral_frozen`` (N,) bool; ``wall_time_s`` float.
    """

    FIELDS_3 = ('q', 'dq', 'ref_position', 'ref_velocity', 'ref_acceleration', 'currents_a',
                'forces', 'forces_requested', 'z1', 'z2', 'saturated')
    FIELDS_1 = ('t', 'gravity_estimate_m_s2', 'xi', 'lyapunov', 'integral_frozen')

    def __init__(self, rows):
        """Build arrays from a dict of lists."""
        for key, values in rows.items():
            setattr(self, key, np.asarray(values))
        self.wall_time_s = float('nan')

    def window(self, t_from, t_to=math.inf):
        """Return a boolean mask of the samples with ``t_from <= t <= t_to``."""
        return (self.t >= t_from) & (self.t <= t_to)

    def tracking_error(self):
        """Return q - x_d (N, 3) [rad]."""
        return self.q - self.ref_position


def _sample_reference(reference, t):
    if hasattr(reference, 'sample'):
        return reference.sample(t)
    return reference(t)


_RESULT_FIELDS = ('currents_a', 'forces', 'forces_requested', 'z1', 'z2', 'saturated',
                  'gravity_estimate_m_s2', 'xi', 'lyapunov', 'integral_frozen')


def _record(rows, t, q, dq, ref, res):
    """Append one control instant (state, reference, controller result) to ``rows``."""
    rows['t'].append(t)
    rows['q'].append(q)
    rows['dq'].append(dq)
    rows['ref_position'].append(tuple(ref[0]))
    rows['ref_velocity'].append(tuple(ref[1]) if ref[1] is not None else (0.0,) * 3)
    rows['ref_acceleration'].append(tuple(ref[2]) if ref[2] is not None else (0.0,) * 3)
    for key in _RESULT_FIELDS:
        rows[key].append(getattr(res, key))


def simulate(model, controller, reference, duration_s, q0, dq0=None, load_mass_kg=0.0,
             physics_dt_s=1e-3, control_dt_s=1e-2, effort_fn=None, t0=0.0):
    """Run plant + controller for ``duration_s`` and return a :class:`ClosedLoopLog`.

    :param model: ``CraneModel`` (uses ``forward_dynamics_scalar``).
    :param controller: anything with ``step(dt, q, dq, ref) -> ControlResult``
        (e.g. :class:`crane_control.backstepping.BacksteppingController`).
    :param reference: callable ``t -> JointReference`` or an object with
        ``sample(t)`` (``SineReference``, ``RampReference``,
        ``ReferenceGenerator``).
    :param q0: initial joint positions (3,) [rad]; ``dq0`` velocities (default 0).
    :param load_mass_kg: the plant's true load [kg].
    :param physics_dt_s: RK4 step [s]; ``control_dt_s`` must be an integer
        multiple of it.
    :param effort_fn: optional ``(q, dq, u) -> u_effective`` at each RK4 stage.
    """
    import time
    n_sub = int(round(control_dt_s / physics_dt_s))
    if n_sub < 1 or abs(n_sub * physics_dt_s - control_dt_s) > 1e-12:
        raise ValueError('control_dt_s (%g) must be an integer multiple of physics_dt_s (%g)'
                         % (control_dt_s, physics_dt_s))
    n_steps = int(round(duration_s / control_dt_s))
    q1, q2, q3 = (float(v) for v in q0)
    w1, w2, w3 = (0.0, 0.0, 0.0) if dq0 is None else (float(v) for v in dq0)
    mass = float(load_mass_kg)
    fd = model.forward_dynamics_scalar
    h = float(physics_dt_s)
    h2 = 0.5 * h
    h6 = h / 6.0
    rows = {key: [] for key in ClosedLoopLog.FIELDS_3 + ClosedLoopLog.FIELDS_1}
    start = time.perf_counter()
    t = float(t0)
    for k in range(n_steps + 1):
        t = t0 + k * control_dt_s
        ref = _sample_reference(reference, t)
        res = controller.step(control_dt_s, (q1, q2, q3), (w1, w2, w3), ref)
        _record(rows, t, (q1, q2, q3), (w1, w2, w3), ref, res)
        if k == n_steps:
            break
        u1, u2, u3 = res.forces
        for _ in range(n_sub):
            if effort_fn is None:
                a = fd(q1, q2, q3, w1, w2, w3, u1, u2, u3, mass)
                b = fd(q1 + h2 * w1, q2 + h2 * w2, q3 + h2 * w3,
                       w1 + h2 * a[0], w2 + h2 * a[1], w3 + h2 * a[2], u1, u2, u3, mass)
                c = fd(q1 + h2 * (w1 + h2 * a[0]), q2 + h2 * (w2 + h2 * a[1]),
                       q3 + h2 * (w3 + h2 * a[2]),
                       w1 + h2 * b[0], w2 + h2 * b[1], w3 + h2 * b[2], u1, u2, u3, mass)
                d = fd(q1 + h * (w1 + h2 * b[0]), q2 + h * (w2 + h2 * b[1]),
                       q3 + h * (w3 + h2 * b[2]),
                       w1 + h * c[0], w2 + h * c[1], w3 + h * c[2], u1, u2, u3, mass)
            else:
                a = _stage(fd, effort_fn, mass, res.forces, q1, q2, q3, w1, w2, w3)
                b = _stage(fd, effort_fn, mass, res.forces, q1 + h2 * w1, q2 + h2 * w2,
                           q3 + h2 * w3, w1 + h2 * a[0], w2 + h2 * a[1], w3 + h2 * a[2])
                c = _stage(fd, effort_fn, mass, res.forces, q1 + h2 * (w1 + h2 * a[0]),
                           q2 + h2 * (w2 + h2 * a[1]), q3 + h2 * (w3 + h2 * a[2]),
                           w1 + h2 * b[0], w2 + h2 * b[1], w3 + h2 * b[2])
                d = _stage(fd, effort_fn, mass, res.forces, q1 + h * (w1 + h2 * b[0]),
                           q2 + h * (w2 + h2 * b[1]), q3 + h * (w3 + h2 * b[2]),
                           w1 + h * c[0], w2 + h * c[1], w3 + h * c[2])
            # RK4: q_{n+1} = q + h/6 (k1 + 2k2 + 2k3 + k4) with k_i the stage velocities.
            q1 += h6 * (w1 + 2.0 * (w1 + h2 * a[0]) + 2.0 * (w1 + h2 * b[0]) + w1 + h * c[0])
            q2 += h6 * (w2 + 2.0 * (w2 + h2 * a[1]) + 2.0 * (w2 + h2 * b[1]) + w2 + h * c[1])
            q3 += h6 * (w3 + 2.0 * (w3 + h2 * a[2]) + 2.0 * (w3 + h2 * b[2]) + w3 + h * c[2])
            w1 += h6 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0])
            w2 += h6 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1])
            w3 += h6 * (a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2])
            if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(q3)):
                raise FloatingPointError('plant state diverged at t = %.3f s' % t)
    log = ClosedLoopLog(rows)
    log.wall_time_s = time.perf_counter() - start
    return log


def _stage(fd, effort_fn, mass, forces, q1, q2, q3, w1, w2, w3):
    u = effort_fn((q1, q2, q3), (w1, w2, w3), forces)
    return fd(q1, q2, q3, w1, w2, w3, u[0], u[1], u[2], mass)


def actuator_friction_effort_fn(model, actuators, load_mass_kg):
    """Return an ``effort_fn`` adding the ``ActuatorModel`` lead-screw friction (Sec. 6.2).

    At every RK4 stage: actuator speeds ``[q1', Q22 q2', Q33 q3']`` and the
    external axial loads ``Q^-1 (tau_L - C q' - G)`` (as
    ``CraneModel.actuator_axial_loads``; Q is diagonal) feed
    ``ActuatorModel.friction_force_scalar(i, speed, u_i + load_i, load_i)``;
    the returned efforts are ``u_i + friction_i``.  With friction disabled in
    the parameters the efforts are returned unchanged.
    """
    terms = model.dynamics_terms_scalar
    friction = actuators.friction_force_scalar
    mass = float(load_mass_kg)

    def effort_fn(q, dq, u):
        t = terms(q[0], q[1], q[2], dq[0], dq[1], dq[2], mass)
        loads = (t[10] - t[4] - t[7], (t[11] - t[5] - t[8]) / t[13],
                 (t[12] - t[6] - t[9]) / t[14])
        speeds = (dq[0], t[13] * dq[1], t[14] * dq[2])
        return tuple(u[i] + friction(i, speeds[i], u[i] + loads[i], loads[i]) for i in range(3))

    return effort_fn
