"""One step of the backstepping law as its vector equations (Sec. 4.1, App. A.1) - ROS-free.

:func:`vector_law` writes the law of :mod:`crane_control.backstepping` (ERRATA 14-20)
on numpy 3-vectors and 3x3 matrices, one block per equation.  It is the reference form:
``crane_control.codegen.generate_backstepping`` prints the same equations, unrolled per
joint for the structure of ``CraneModel.dynamics_terms_scalar`` (D block diagonal, Q
diagonal with Q11 = 1), into ``crane_control/_generated_backstepping.py``, which
:class:`~crane_control.backstepping.BacksteppingController` runs for a CraneModel with
linear actuators (numpy on 3-vectors costs several times the scalar floats, bench/README);
any other model or actuator model runs this form.  test_backstepping_law checks that the
two agree to rounding at random states, gains and references, with and without the
current limit, the anti-windup rules and a held integral.

Both forms take and return the same values (:func:`vector_law`); ``z1 = q - x_d``
(eq. 4.4a) comes from the caller, which needs it first for the crossing reset.
"""

import math

import numpy as np


def vector_law(terms, z1, dq, xd_dot, xd_ddot, gains, g, g_hat, dt, feedforward, saturate,
               anti_windup, hold_integral, limit, actuators, amps_per_force):
    """Return one step of the law, or None if its forces are not finite.

    :param terms: ``(D, C q', G, tau_L, Q)`` of eq. 3.19 (``dynamics_terms``).
    :param z1: position error q - x_d (3,) [rad] (eq. 4.4a); ``dq`` rates (3,) [rad/s];
        ``xd_dot``, ``xd_ddot`` reference velocity and acceleration (3,).
    :param gains: :class:`~crane_control.backstepping_gains.BacksteppingGains`.
    :param g: the model's g; ``g_hat`` = K_i xi at the start of the step [m/s^2].
    :param dt: integration step of xi [s].
    :param feedforward: use x_d', x_d'' (ERRATA 16).
    :param saturate: limit the currents to +-``limit`` [A]; ``anti_windup``: conditional
        integration and the integral clamp; ``hold_integral``: xi' = 0.
    :param actuators: ``force_to_current`` / ``current_to_force`` (ActuatorModel).
    :param amps_per_force: |current per unit force| of each actuator (3,) [A/N].
    :returns: ``(currents, forces, forces_requested, saturated, z2, new_g_hat,
        integral_frozen, lyapunov)``: tuples of 3 floats (bools for ``saturated``),
        floats, a bool.
    """
    d, c_dq, grav, tau_l, qmat = (np.asarray(x, dtype=float) for x in terms)
    p1, p2, a1, a2 = (np.diag(x) for x in (gains.p1, gains.p2, gains.a1, gains.a2))
    z1, dq = np.asarray(z1, dtype=float), np.asarray(dq, dtype=float)
    xd_dot, xd_ddot = np.asarray(xd_dot, dtype=float), np.asarray(xd_ddot, dtype=float)
    # (4.8), (4.9): the virtual control alpha1 and its time derivative
    if feedforward:
        alpha1 = a1 @ z1 + xd_dot
        alpha1_dot = a1 @ (dq - xd_dot) + xd_ddot
    else:
        alpha1 = a1 @ z1
        alpha1_dot = a1 @ dq
    z2 = dq - alpha1                                                        # (4.4b)
    # (4.13a, App. A.1 u_0): u0 = D^-1 C q' + alpha1' - P2^-1 P1 z1 + A2 z2; the law
    # needs D u0 = C q' + D (alpha1' - P2^-1 P1 z1 + A2 z2)
    d_u0 = c_dq + d @ (alpha1_dot - _solve(p2, p1 @ z1) + a2 @ z2)
    # ERRATA 14: gravity regressor per unit g; ERRATA 19: u = Q^-1 (D u0 - Phi K_i xi)
    phi = (tau_l - grav) / g
    per_g = _solve(qmat, phi)                          # -d u / d g_hat
    forces_req = _solve(qmat, d_u0) - per_g * g_hat
    if not np.all(np.isfinite(forces_req)):
        return None
    # Current limit (Table 4.2, ERRATA 21); a limited joint reports the force it gets.
    currents = np.asarray(actuators.force_to_current(forces_req), dtype=float)
    saturated = np.zeros(3, dtype=bool)
    if saturate:
        saturated = np.abs(currents) > limit
        currents = np.clip(currents, -limit, limit)
    forces = forces_req.copy()
    if saturated.any():
        forces[saturated] = np.asarray(actuators.current_to_force(currents))[saturated]
    # ERRATA 18: xi' = (D^-1 Phi)^T P2 z2, integrated as g_hat' = K_i xi' (forward Euler)
    g_hat_dot = gains.k_i * float(_solve(d, phi) @ (p2 @ z2))
    frozen = False
    # Conditional integration (Sec. 6.2): no g_hat' that drives a limited joint further out.
    if anti_windup and np.any(saturated & ((-per_g * g_hat_dot) * forces_req > 0.0)):
        g_hat_dot, frozen = 0.0, True
    new_g_hat = g_hat + g_hat_dot * dt
    # Integral clamp: the term Q^-1 Phi g_hat alone stays within the current limit.
    amps = np.abs(per_g) * np.asarray(amps_per_force, dtype=float)
    if anti_windup and amps.max() > 0.0 and abs(new_g_hat) * amps.max() > limit:
        new_g_hat, frozen = math.copysign(limit / amps.max(), new_g_hat), True
    if hold_integral:
        new_g_hat, frozen = g_hat, True
    # ERRATA 19: V = 1/2 z1' P1 z1 + 1/2 z2' P2 z2 + (g - K_i xi)^2 / (2 K_i)
    lyapunov = 0.5 * float(z1 @ p1 @ z1 + z2 @ p2 @ z2)
    if gains.k_i > 0.0:
        lyapunov += (g - g_hat) ** 2 / (2.0 * gains.k_i)
    return (tuple(currents.tolist()), tuple(forces.tolist()), tuple(forces_req.tolist()),
            tuple(saturated.tolist()), tuple(z2.tolist()), float(new_g_hat), frozen,
            float(lyapunov))


def _solve(matrix, vector):
    """Return matrix^-1 vector; ValueError for a singular matrix (as the scalar form)."""
    try:
        return np.linalg.solve(matrix, vector)
    except np.linalg.LinAlgError:
        raise ValueError('singular 3x3 matrix in the control law') from None
