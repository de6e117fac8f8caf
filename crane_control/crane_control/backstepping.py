"""Backstepping joint position control with integral action (Sec. 4.1, App. A.1) - ROS-free.

Plant (crane_description.crane_model, ERRATA 14/15)::

    D(q) q'' + C(q, q') q' + G(q) = tau_L(q) + Q(q) u,    u = [tau_base N m, F_lower N, F_upper N]

G and tau_L are linear in g; ``Phi = d(tau_L - G)/dg = (tau_L - G)/g`` is the
gravity regressor "per unit g" (ERRATA 14).

The law is the one the Appendix A.1 code implements (ERRATA 14-20; the
printed eqs. 4.5b, 4.15, 4.16 differ)::

    z1 = q - x_d                                              (4.4a)
    alpha1 = A1 z1            [+ x_d'  with feed-forward]     (4.8)
    z2 = q' - alpha1                                          (4.4b)
    alpha1' = A1 q'           [A1 (q' - x_d') + x_d'' with feed-forward]   (4.9)
    u0 = D^-1 C q' + alpha1' - P2^-1 P1 z1 + A2 z2            (4.13a, App. A.1 u_0)
    u  = Q^-1 (D u0 - Phi K_i xi)                             (ERRATA 19)
    xi' = (D^-1 Phi)^T P2 z2      (scalar xi; K_i xi estimates g, ERRATA 18)

with diagonal P1, P2 > 0 and A1, A2 solving A^T P + P A = -Q (eq. 2.30,
ERRATA 20: A = -Q / (2P) for diagonal matrices, which :func:`lyapunov_gain`
computes in closed form and checks (residual, Hurwitz); scipy's
``solve_continuous_lyapunov(P, I)`` returns +50 I for P = 0.01 I, the unstable
sign; test_backstepping compares with ``solve_continuous_lyapunov(P, -Q)``).  With
the load mass the controller assumes equal to the true one, the Lyapunov function
(ERRATA 19)::

    V = 1/2 z1^T P1 z1 + 1/2 z2^T P2 z2 + (g - K_i xi)^2 / (2 K_i)

has V' = z1^T P1 A1 z1 + z2^T P2 A2 z2 = -1/2 (z1^T Q1 z1 + z2^T Q2 z2)
(ERRATA 17: the factor 1/2 is missing in eq. 4.14) when the reference
feed-forward is on, or the reference is constant.  Without feed-forward
(``thesis`` preset, ERRATA 16) a moving reference leaves a lag error of about
(A1 + A2)/(1 + A1 A2) x_d'.

Implementation choices (the thesis is silent; crane_control README, design notes):

* The integral state is stored as the gravity estimate g_hat = K_i xi [m/s^2];
  ``xi = g_hat / K_i`` is reported.  Changing K_i therefore keeps K_i xi (and
  the command) continuous.  K_i = 0 freezes the estimate.
* Gain changes (:meth:`BacksteppingController.set_gains`) are validated, then
  blended linearly into the active gains over ``gain_transition_s`` (P1, P2,
  A1, A2, K_i interpolated; the Q's follow from Q = -2 P A), so the command
  has no jump.
* Forces are converted to motor currents with
  ``crane_description.actuators.ActuatorModel`` (Table 4.2 / A.2, ERRATA 21),
  limited to +-``current_limit_a`` (7 A).  While a joint saturates, the
  integration is stopped if it would drive that joint further into the limit
  (conditional integration, Sec. 6.2), and g_hat is clamped so the integral
  term alone never demands more than the current limit on any arm joint.
* Optional integral reset when an arm joint crosses its reference (the remedy
  proposed in Sec. 6.2): g_hat is set back to the model's g (the wind-up is
  removed, the nominal gravity compensation stays).
* The integration of xi is forward Euler at the controller rate, the command
  uses the value at the start of the step.
* ``lab`` default gains (``LAB_GAINS``) keep Table 6.3's P1, P2, K_i and the
  upper arm's stiffness A1 A2 + P1/P2 but give it A1 = A2 = -50 instead of
  -500, -5 (Table 6.3's upper arm is unstable with a 100 Hz zero-order hold,
  :func:`sampled_spectral_radius`), and the lower arm A2 = -20 instead of -5
  (stiffer against the actuator friction); see the comment at ``LAB_GAINS``.
  ``TABLE_6_3_GAINS`` keeps the table.
"""

import math

import numpy as np

NUM_JOINTS = 3

# Table 4.1 (simulation, ``thesis`` preset): A1 = A2 = lyap(0.01 I, I) = -50 I.
THESIS_GAINS = {'p1': (0.01, 0.01, 0.01), 'p2': (0.01, 0.01, 0.01),
                'q1': (1.0, 1.0, 1.0), 'q2': (1.0, 1.0, 1.0), 'k_i': 400.0}
# Table 6.3 (lab tuning) verbatim: A1 = diag(-5, -50, -500), A2 = -5 I.
TABLE_6_3_GAINS = {'p1': (0.1, 0.01, 0.001), 'p2': (0.1, 0.1, 0.1),
                   'q1': (1.0, 1.0, 1.0), 'q2': (1.0, 1.0, 1.0), 'k_i': 50.0}
# ``lab`` default: Table 6.3's P1, P2 and K_i, with Q1 = diag(1, 1, 0.1), Q2 = diag(1, 4, 10),
# so A1 = diag(-5, -50, -50), A2 = diag(-5, -20, -50).  Each joint's error obeys
# e'' = (A1 + A2) e' - (A1 A2 + P1/P2) e (kd = -(A1 + A2), kp = A1 A2 + P1/P2):
# * upper arm: kp = 2500.01 1/s^2 as Table 6.3 (the stiffness that breaks the self-locking
#   upper actuator loose within about 1 deg: a scalar xi cannot remove both arms' stuck
#   offsets), kd = 100 1/s (Table 6.3: 505, unstable with a 10 ms zero-order hold, kd T < 2;
#   sampled_spectral_radius 4.13 there, 0.70 here).  The previous lab choice A1 = -100,
#   A2 = -25 (kd 125, radius 0.78) has the same stiffness, but in the loop with the
#   estimator its sampled damping is at most 0.35, and it was unstable with the Table 6.1
#   low-pass lag in the feedback (kd < tau kp,
#   crane_estimation.estimator_parameters.ESTIMATOR_DEFAULTS).
# * lower arm: A2 = -20 instead of -5 (kp 1000.1 instead of 250.1 1/s^2, kd 70): with
#   estimator feedback and friction the lower arm otherwise stays stuck 1.2 deg short after
#   the lift ramp (the scalar xi balances the upper arm's opposite offset).
# Closed-loop damping with the estimator (raw-gyro Kalman input, rate low-pass 0.02 s,
# crane_estimation.estimator_parameters.ESTIMATOR_DEFAULTS; per-joint linear model at
# 10 ms): lower 0.38, upper 0.25, both 1.0 with the rate low-pass off (tau <= dt).
# crane_control/test/test_lab_estimator_loop.py runs the lab with the estimator.
LAB_GAINS = {'p1': (0.1, 0.01, 0.001), 'p2': (0.1, 0.1, 0.1),
             'q1': (1.0, 1.0, 0.1), 'q2': (1.0, 4.0, 10.0), 'k_i': 50.0}


def default_gains(preset):
    """Return the default gain dict of a preset: ``LAB_GAINS`` or Table 4.1 ('thesis')."""
    if preset == 'lab':
        return dict(LAB_GAINS)
    if preset == 'thesis':
        return dict(THESIS_GAINS)
    raise ValueError("preset must be 'lab' or 'thesis', got %r" % (preset,))


def _diag3(name, value, positive=True, negative=False):
    """Validate a diagonal (scalar, (3,) sequence or (3, 3) diagonal matrix) -> 3 floats."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(NUM_JOINTS, float(arr))
    elif arr.shape == (NUM_JOINTS, NUM_JOINTS):
        if np.any(np.abs(arr - np.diag(np.diag(arr))) > 0.0):
            raise ValueError('%s must be diagonal' % name)
        arr = np.diag(arr).copy()
    elif arr.shape != (NUM_JOINTS,):
        raise ValueError('%s must be a scalar, 3 diagonal entries or a diagonal 3x3 '
                         'matrix, got shape %s' % (name, arr.shape))
    if not np.all(np.isfinite(arr)):
        raise ValueError('%s must be finite, got %s' % (name, arr.tolist()))
    if positive and not np.all(arr > 0.0):
        raise ValueError('%s must be positive definite (all diagonal entries > 0), got %s'
                         % (name, arr.tolist()))
    if negative and not np.all(arr < 0.0):
        raise ValueError('%s must be Hurwitz (all diagonal entries < 0), got %s'
                         % (name, arr.tolist()))
    return tuple(float(v) for v in arr)


def lyapunov_gain(p_diag, q_diag):
    """Solve A^T P + P A = -Q (eq. 2.30) for A, with diagonal P, Q > 0 (ERRATA 20).

    For diagonal P and Q the solution is diagonal, A_ii = -Q_ii / (2 P_ii): what
    Matlab ``lyap(P, Q)`` (P X + X P^T + Q = 0) and scipy's
    ``solve_continuous_lyapunov(P, -Q)`` return (test_backstepping compares; scipy is
    not imported here, it cost ~0.4 s at every node start).  Table 4.1: P = 0.01 I,
    Q = I gives A = -50 I.

    :returns: the 3 diagonal entries of A (all < 0).
    :raises ValueError: P or Q not positive, or a non-Hurwitz solution.
    """
    p = _diag3('P', p_diag)
    q = _diag3('Q', q_diag)
    a = np.diag([-q_i / (2.0 * p_i) for p_i, q_i in zip(p, q)])
    residual = a.T @ np.diag(p) + np.diag(p) @ a + np.diag(q)
    if np.max(np.abs(residual)) > 1e-9 * max(1.0, max(q)):
        raise ValueError('Lyapunov equation not solved (residual %g)'
                         % np.max(np.abs(residual)))
    if not np.all(np.linalg.eigvals(a).real < 0.0):
        raise ValueError('Lyapunov solution A is not Hurwitz: %s' % np.diag(a).tolist())
    return tuple(float(v) for v in np.diag(a))


def sampled_spectral_radius(gains, period_s):
    """Return per joint the spectral radius of the ideal error loop under a zero-order hold.

    With exact model cancellation each joint's error obeys
    e'' = (A1 + A2) e' - (A1 A2 + P1/P2) e (from eqs. 4.4-4.13, with or
    without feed-forward).  Sampling the law every ``period_s`` and holding
    the command gives x_{k+1} = M x_k with
    M = [[1 - kp T^2/2, T - kd T^2/2], [-kp T, 1 - kd T]],
    kd = -(A1 + A2), kp = A1 A2 + P1/P2.  A radius >= 1 means the loop is
    unstable at that rate (e.g. Table 6.3's upper arm at 10 ms: kd T = 5.05).
    """
    period_s = float(period_s)
    if not period_s > 0.0 or math.isinf(period_s):
        raise ValueError('period_s must be finite and > 0, got %r' % period_s)
    radii = []
    for p1, p2, a1, a2 in zip(gains.p1, gains.p2, gains.a1, gains.a2):
        kd = -(a1 + a2)
        kp = a1 * a2 + p1 / p2
        t = period_s
        m = np.array([[1.0 - 0.5 * kp * t * t, t - 0.5 * kd * t * t], [-kp * t, 1.0 - kd * t]])
        radii.append(float(np.max(np.abs(np.linalg.eigvals(m)))))
    return tuple(radii)


def check_sampled_stability(gains, period_s):
    """Raise ValueError if ``gains`` are unstable when sampled every ``period_s``."""
    radii = sampled_spectral_radius(gains, period_s)
    bad = [i for i, r in enumerate(radii) if not r < 1.0]
    if bad:
        raise ValueError('gains unstable at a control period of %g s: joint(s) %s have '
                         'sampled spectral radius %s >= 1 (need -(A1 + A2) T < 2)'
                         % (period_s, bad, [round(radii[i], 3) for i in bad]))


class BacksteppingGains:
    """Validated gains of the law: diagonals of P1, P2, A1, A2 (and Q1, Q2) and K_i.

    Build with :meth:`from_values`.  Units: A in 1/s, K_i in
    (m/s^2) per unit xi, P and Q dimensionless weights.
    """

    __slots__ = ('p1', 'p2', 'a1', 'a2', 'k_i')

    def __init__(self, p1, p2, a1, a2, k_i):
        """Store already validated diagonals (use :meth:`from_values`)."""
        self.p1, self.p2, self.a1, self.a2, self.k_i = p1, p2, a1, a2, k_i

    @property
    def q1(self):
        """Diagonal of Q1 = -2 P1 A1 (eq. 2.30)."""
        return tuple(-2.0 * p * a for p, a in zip(self.p1, self.a1))

    @property
    def q2(self):
        """Diagonal of Q2 = -2 P2 A2 (eq. 2.30)."""
        return tuple(-2.0 * p * a for p, a in zip(self.p2, self.a2))

    @classmethod
    def from_values(cls, p1, p2, k_i, q1=None, q2=None, a1=None, a2=None):
        """Validate gains; A_i from Lyapunov's equation with Q_i, or given directly.

        Give for each step either ``q`` (default identity) or ``a``; if both
        are given they must satisfy A^T P + P A = -Q.
        :raises ValueError: non-positive P or Q, non-Hurwitz A, NaN, K_i < 0.
        """
        p1 = _diag3('P1', p1)
        p2 = _diag3('P2', p2)
        k_i = float(k_i)
        if not math.isfinite(k_i) or k_i < 0.0:
            raise ValueError('K_i must be finite and >= 0, got %r' % k_i)
        steps = []
        for name, p, q, a in (('1', p1, q1, a1), ('2', p2, q2, a2)):
            if a is None:
                a = lyapunov_gain(p, (1.0, 1.0, 1.0) if q is None else _diag3('Q' + name, q))
            else:
                a = _diag3('A' + name, a, positive=False, negative=True)
                if q is not None:
                    q = _diag3('Q' + name, q)
                    expected = lyapunov_gain(p, q)
                    if any(abs(x - y) > 1e-9 * abs(y) for x, y in zip(a, expected)):
                        raise ValueError('A%s = %s does not solve the Lyapunov equation with '
                                         'P%s, Q%s (expected %s); give Q or A, not both'
                                         % (name, list(a), name, name, list(expected)))
            steps.append(a)
        return cls(p1, p2, steps[0], steps[1], k_i)

    def blend(self, other, w):
        """Return the gains ``(1 - w) self + w other`` (all diagonals, K_i)."""
        def mix(x, y):
            return tuple((1.0 - w) * a + w * b for a, b in zip(x, y))
        return BacksteppingGains(mix(self.p1, other.p1), mix(self.p2, other.p2),
                                 mix(self.a1, other.a1), mix(self.a2, other.a2),
                                 (1.0 - w) * self.k_i + w * other.k_i)

    def as_dict(self):
        """Return the gains as a plain dict (diagonals as tuples)."""
        return {'p1': self.p1, 'p2': self.p2, 'q1': self.q1, 'q2': self.q2,
                'a1': self.a1, 'a2': self.a2, 'k_i': self.k_i}


class ControlResult:
    """Output of one controller step (tuples of 3 floats unless stated).

    Fields:
        currents_a: motor current setpoints after limiting [A].
        forces: generalized actuator efforts actually commanded after
            limiting, ``u = [tau_base N m, F_lower N, F_upper N]``.
        forces_requested: the law's u before limiting.
        saturated: per joint, True if the current was limited.
        z1: position error q - x_d [rad].
        z2: velocity error q' - alpha1 [rad/s].
        xi: integral state (g_hat / K_i; NaN when K_i = 0).
        gravity_estimate_m_s2: K_i xi, the estimate of g used in this step.
        lyapunov: V of the (active) gains at this step.
        integral_frozen: True if anti-windup stopped the integration.
        integral_reset: True if the crossing reset fired in this step.
    """

    __slots__ = ('currents_a', 'forces', 'forces_requested', 'saturated', 'z1', 'z2', 'xi',
                 'gravity_estimate_m_s2', 'lyapunov', 'integral_frozen', 'integral_reset')

    def __init__(self, *, currents_a, forces, forces_requested, saturated, z1, z2, xi,
                 gravity_estimate_m_s2, lyapunov, integral_frozen, integral_reset):
        """Store the fields, all given as keywords."""
        self.currents_a = currents_a
        self.forces = forces
        self.forces_requested = forces_requested
        self.saturated = saturated
        self.z1 = z1
        self.z2 = z2
        self.xi = xi
        self.gravity_estimate_m_s2 = gravity_estimate_m_s2
        self.lyapunov = lyapunov
        self.integral_frozen = integral_frozen
        self.integral_reset = integral_reset


def _reference_triples(ref):
    """Split a reference into position, velocity, acceleration lists of 3 floats."""
    if hasattr(ref, 'position'):
        parts = (ref.position, getattr(ref, 'velocity', None), getattr(ref, 'acceleration', None))
    else:
        parts = tuple(ref) + (None,) * (3 - len(ref))
        if len(parts) != 3:
            raise ValueError('ref must be (position, velocity, acceleration), got %d parts'
                             % len(ref))
    out = []
    for name, part in zip(('position', 'velocity', 'acceleration'), parts):
        if part is None:
            if name == 'position':
                raise ValueError('ref.position is required')
            out.append([0.0, 0.0, 0.0])
            continue
        values = list(map(float, part))
        if len(values) != NUM_JOINTS:
            raise ValueError('ref.%s must have 3 entries, got %d' % (name, len(values)))
        out.append(values)
    return out


def _inverse3(m):
    """Inverse of a 3x3 nested list (adjugate / determinant); raises on singular."""
    (a, b, c), (d, e, f), (g, h, i) = m
    c00 = e * i - f * h
    c01 = f * g - d * i
    c02 = d * h - e * g
    det = a * c00 + b * c01 + c * c02
    if det == 0.0 or not math.isfinite(det):
        raise ValueError('singular 3x3 matrix in the control law')
    r = 1.0 / det
    return ((c00 * r, (c * h - b * i) * r, (b * f - c * e) * r),
            (c01 * r, (a * i - c * g) * r, (c * d - a * f) * r),
            (c02 * r, (b * g - a * h) * r, (a * e - b * d) * r))


class BacksteppingController:
    """Backstepping position controller with scalar integral action (module docstring).

    :param model: a ``CraneModel`` (or anything with ``g`` and
        ``dynamics_terms(q, dq, load_mass_kg) -> (D, C q', G, tau_L, Q)``).
        If it also has ``dynamics_terms_scalar`` (CraneModel), that float
        tuple is used instead (same single evaluation, no numpy).
    :param actuators: an ``ActuatorModel`` (``force_to_current``,
        ``current_to_force``, ``current_limit_a``).
    :param gains: :class:`BacksteppingGains` or a dict for
        :meth:`BacksteppingGains.from_values`; default ``LAB_GAINS``.
    :param feedforward: use x_d', x_d'' (ERRATA 16: True in ``lab``, False in
        ``thesis``).
    :param load_mass_kg: load mass the controller assumes [kg], >= 0.
    :param current_limit_a: +- limit of the current setpoints [A]; default
        ``actuators.current_limit_a`` (7 A).
    :param saturate: apply the current limit (False reproduces the unlimited
        appendix runs, ERRATA 23).
    :param anti_windup: conditional integration while saturated, and the
        integral term's current kept within the limit.
    :param integral_reset_on_crossing: reset g_hat to g when a joint in
        ``reset_joints`` crosses its reference (Sec. 6.2).
    :param reset_joints: joint indices watched for the crossing reset.
    :param initial_gravity_estimate_m_s2: g_hat = K_i xi at start/reset
        (0 in the thesis runs, ERRATA 23).
    :param gain_transition_s: blending time of :meth:`set_gains` [s], >= 0.
    :param control_period_s: if given, gains that are unstable when sampled
        at this period (:func:`sampled_spectral_radius`) are rejected.
    """

    def __init__(self, model, actuators, gains=None, feedforward=True, load_mass_kg=0.0,
                 current_limit_a=None, saturate=True, anti_windup=True,
                 integral_reset_on_crossing=False, reset_joints=(1, 2),
                 initial_gravity_estimate_m_s2=0.0, gain_transition_s=0.5,
                 control_period_s=None):
        self.model = model
        self.actuators = actuators
        self.g = float(model.g)
        if gains is None:
            gains = LAB_GAINS
        if isinstance(gains, dict):
            gains = BacksteppingGains.from_values(**gains)
        if not isinstance(gains, BacksteppingGains):
            raise ValueError('gains must be a BacksteppingGains or a dict')
        self.control_period_s = None if control_period_s is None else float(control_period_s)
        if self.control_period_s is not None:
            check_sampled_stability(gains, self.control_period_s)
        self._gains = gains
        self._target_gains = None
        self._blend_start = None
        self._blend_elapsed = 0.0
        self.feedforward = bool(feedforward)
        self.set_load_mass(load_mass_kg)
        if current_limit_a is None:
            current_limit_a = actuators.current_limit_a
        current_limit_a = float(current_limit_a)
        if not current_limit_a > 0.0 or math.isnan(current_limit_a):
            raise ValueError('current_limit_a must be > 0, got %r' % current_limit_a)
        self.current_limit_a = current_limit_a
        self.saturate = bool(saturate)
        self.anti_windup = bool(anti_windup)
        self.integral_reset_on_crossing = bool(integral_reset_on_crossing)
        reset_joints = tuple(int(j) for j in reset_joints)
        if any(j < 0 or j >= NUM_JOINTS for j in reset_joints):
            raise ValueError('reset_joints must be joint indices 0..2, got %r' % (reset_joints,))
        self.reset_joints = reset_joints
        self.gain_transition_s = self._check_nonneg('gain_transition_s', gain_transition_s)
        initial = float(initial_gravity_estimate_m_s2)
        if not math.isfinite(initial):
            raise ValueError('initial_gravity_estimate_m_s2 must be finite')
        self.initial_gravity_estimate_m_s2 = initial
        # Current per unit force of each actuator (integral clamp; scalar hot path if linear).
        unit = np.asarray(actuators.force_to_current(np.ones(NUM_JOINTS)), dtype=float)
        zero = np.asarray(actuators.force_to_current(np.zeros(NUM_JOINTS)), dtype=float)
        probe = np.array([3.0, -2.0, 5.0])
        self._linear_actuators = bool(
            np.all(zero == 0.0) and np.all(unit != 0.0) and np.allclose(
                actuators.force_to_current(probe), probe * unit, rtol=1e-12, atol=0.0))
        self._amps_per_force_signed = tuple(float(v) for v in unit)
        self._amps_per_force = tuple(float(v) for v in np.abs(unit - zero))
        self._current_per_force_sign = tuple(1.0 if v > 0.0 else -1.0 for v in unit - zero)
        # CraneModel.dynamics_terms_scalar: the float tuple dynamics_terms wraps
        # (D11, D22, D23, D33, C q' (3), G (3), tau_L (3), Q22, Q33).
        self._terms_scalar = getattr(model, 'dynamics_terms_scalar', None)
        self.reset()

    @staticmethod
    def _check_nonneg(name, value):
        value = float(value)
        if not value >= 0.0 or math.isinf(value):
            raise ValueError('%s must be finite and >= 0, got %r' % (name, value))
        return value

    @classmethod
    def from_preset(cls, preset='lab', load_mass_kg=0.0, params=None, **kwargs):
        """Build model, actuators and controller for ``'lab'`` or ``'thesis'``.

        Defaults per preset: gains ``LAB_GAINS`` / Table 4.1, feed-forward on / off
        (ERRATA 16), initial g_hat = g / 0 (ERRATA 23).  ``kwargs`` override.
        """
        from crane_description.actuators import ActuatorModel
        from crane_description.crane_model import CraneModel
        from crane_description.parameters import load_parameters
        if params is None:
            params = load_parameters(preset)
        name = params.get('preset', preset)
        model = CraneModel(params)
        actuators = ActuatorModel(params)
        kwargs.setdefault('gains', default_gains(name))
        kwargs.setdefault('feedforward', name == 'lab')
        kwargs.setdefault('initial_gravity_estimate_m_s2', model.g if name == 'lab' else 0.0)
        return cls(model, actuators, load_mass_kg=load_mass_kg, **kwargs)

    # ------------------------------------------------------------ settings
    @property
    def gains(self):
        """Return the active :class:`BacksteppingGains` (mid-blend during a transition)."""
        return self._gains

    @property
    def target_gains(self):
        """Return the gains being blended in (:attr:`gains` when no transition runs)."""
        return self._target_gains if self._target_gains is not None else self._gains

    def set_gains(self, **changes):
        """Validate and schedule new gains (keys of :meth:`BacksteppingGains.from_values`).

        Unnamed gains keep their target values.  A change of P keeps the
        given A unless a Q is given (then A follows from the Lyapunov
        equation); a change of Q recomputes A.  Takes effect from the next
        step, blended over ``gain_transition_s`` with g_hat = K_i xi kept
        continuous, so the command has no jump.
        :raises ValueError: invalid gains (nothing is changed).
        """
        allowed = {'p1', 'p2', 'q1', 'q2', 'a1', 'a2', 'k_i'}
        unknown = set(changes) - allowed
        if unknown:
            raise ValueError('unknown gain(s) %s (allowed: %s)'
                             % (sorted(unknown), sorted(allowed)))
        base = self.target_gains
        values = {'p1': base.p1, 'p2': base.p2, 'k_i': base.k_i}
        values.update({k: v for k, v in changes.items() if k in ('p1', 'p2', 'k_i')})
        for step in ('1', '2'):
            q_key, a_key = 'q' + step, 'a' + step
            if q_key in changes or a_key in changes:
                values[q_key] = changes.get(q_key)
                values[a_key] = changes.get(a_key)
            else:
                values[a_key] = getattr(base, a_key)
        new = BacksteppingGains.from_values(**values)
        if self.control_period_s is not None:
            check_sampled_stability(new, self.control_period_s)
        if self.gain_transition_s == 0.0:
            self._gains = new
            self._target_gains = None
        else:
            self._blend_start = self._gains
            self._target_gains = new
            self._blend_elapsed = 0.0

    def set_load_mass(self, load_mass_kg):
        """Set the load mass the controller assumes [kg] (>= 0), effective next step."""
        load_mass_kg = float(load_mass_kg)
        if not load_mass_kg >= 0.0 or math.isinf(load_mass_kg):
            raise ValueError('load_mass_kg must be finite and >= 0, got %r' % load_mass_kg)
        self.load_mass_kg = load_mass_kg

    def holding_currents(self, q):
        """Return (currents (3,) [A], lift signs (3,)) of holding the crane still at ``q``.

        The static law at rest with z = 0 and g_hat = g: u = Q^-1 (G - tau_L) g (eq. 4.16
        with the code's Phi, ERRATA 18/19), for the load mass this controller assumes,
        as motor currents.  ``lift signs``: the sign of the current that drives each joint
        towards larger q (+1 / -1; Q is diagonal, crane_model.dynamics_terms).
        """
        q = [float(v) for v in q]
        dyn = self.model.dynamics_terms(q, (0.0, 0.0, 0.0), self.load_mass_kg)
        grav, tau_l, qmat = dyn[2], dyn[3], dyn[4]
        forces = [float(grav[i] - tau_l[i]) / float(qmat[i][i]) for i in range(3)]
        currents = [float(v) for v in self.actuators.force_to_current(np.array(forces))]
        sign = self._current_per_force_sign
        return currents, [sign[i] if float(qmat[i][i]) > 0.0 else -sign[i] for i in range(3)]

    def reset(self, gravity_estimate_m_s2=None):
        """Reset the integral state to g_hat = K_i xi (default: the initial estimate)."""
        if gravity_estimate_m_s2 is None:
            gravity_estimate_m_s2 = self.initial_gravity_estimate_m_s2
        value = float(gravity_estimate_m_s2)
        if not math.isfinite(value):
            raise ValueError('gravity_estimate_m_s2 must be finite, got %r' % value)
        self.gravity_estimate_m_s2 = value
        self._previous_z1 = None

    @property
    def xi(self):
        """Return the integral state xi = g_hat / K_i (NaN when K_i = 0)."""
        k_i = self._gains.k_i
        return self.gravity_estimate_m_s2 / k_i if k_i > 0.0 else float('nan')

    def lyapunov(self, z1, z2, gravity_estimate_m_s2=None, gains=None):
        """Return V = 1/2 z1'P1z1 + 1/2 z2'P2z2 + (g - K_i xi)^2/(2 K_i) (ERRATA 19)."""
        gains = self._gains if gains is None else gains
        g_hat = self.gravity_estimate_m_s2 if gravity_estimate_m_s2 is None \
            else gravity_estimate_m_s2
        value = 0.5 * sum(p * z * z for p, z in zip(gains.p1, z1))
        value += 0.5 * sum(p * z * z for p, z in zip(gains.p2, z2))
        if gains.k_i > 0.0:
            value += (self.g - g_hat) ** 2 / (2.0 * gains.k_i)
        return value

    # ------------------------------------------------------------ the law
    def step(self, dt, q, dq, ref, hold_integral=False):
        """Compute the command for the state ``(q, dq)`` and advance xi by ``dt`` [s].

        :param q: joint positions (3,) [rad]; ``dq`` velocities (3,) [rad/s].
        :param ref: a ``JointReference`` (``position``, ``velocity``,
            ``acceleration``) or a (position, velocity, acceleration) tuple;
            velocity / acceleration may be None (zero).
        :param hold_integral: keep xi as it is (xi' = 0; ``integral_frozen`` True), e.g.
            while a caller fades the command in (PositionControlCore.set_estop).
        :returns: :class:`ControlResult`.
        :raises ValueError: non-finite or badly sized input, or a state / reference so
            large that the law's forces overflow to inf or NaN (xi is then not advanced).
        """
        dt = float(dt)
        if not dt > 0.0 or math.isinf(dt):
            raise ValueError('dt must be finite and > 0, got %r' % dt)
        q = list(map(float, q))
        dq = list(map(float, dq))
        if len(q) != NUM_JOINTS or len(dq) != NUM_JOINTS:
            raise ValueError('q and dq must have 3 entries, got %d and %d' % (len(q), len(dq)))
        xd, xd_dot, xd_ddot = _reference_triples(ref)
        q0, q1, q2 = q
        v0, v1, v2 = dq
        r0, r1, r2 = xd
        rv0, rv1, rv2 = xd_dot
        ra0, ra1, ra2 = xd_ddot
        # one sum of all inputs: finite unless one is not (or it overflows: then look)
        if not math.isfinite(q0 + q1 + q2 + v0 + v1 + v2 + r0 + r1 + r2 + rv0 + rv1 + rv2
                             + ra0 + ra1 + ra2):
            for name, vec in (('q', q), ('dq', dq), ('ref.position', xd),
                              ('ref.velocity', xd_dot), ('ref.acceleration', xd_ddot)):
                for v in vec:
                    if not math.isfinite(v):
                        raise ValueError('%s must be finite, got %s' % (name, vec))
        # Gain blending (set_gains): advance the active gains.
        if self._target_gains is not None:
            self._blend_elapsed += dt
            w = self._blend_elapsed / self.gain_transition_s
            if w >= 1.0:
                self._gains = self._target_gains
                self._target_gains = None
            else:
                self._gains = self._blend_start.blend(self._target_gains, w)
        gains = self._gains
        p1, p2, a1, a2, k_i = gains.p1, gains.p2, gains.a1, gains.a2, gains.k_i

        # D (3x3), C q', G, tau_L and Q (3x3) of eq. 3.19, entry by entry: the law below
        # is written out per joint (no per-step lists), in the order of eqs. 4.x so that
        # it gives the same floats as the vector form.
        if self._terms_scalar is not None:
            (m00, m11, m12, m22, c0, c1, c2, gr0, gr1, gr2, tl0, tl1, tl2, qq11, qq22) = \
                self._terms_scalar(q0, q1, q2, v0, v1, v2, self.load_mass_kg)
            m01 = m02 = m10 = m20 = 0.0
            m21 = m12
            qq00 = 1.0
            qq01 = qq02 = qq10 = qq12 = qq20 = qq21 = 0.0
        else:
            dyn = self.model.dynamics_terms(q, dq, self.load_mass_kg)
            (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = dyn[0].tolist()
            c0, c1, c2 = dyn[1].tolist()
            gr0, gr1, gr2 = dyn[2].tolist()
            tl0, tl1, tl2 = dyn[3].tolist()
            (qq00, qq01, qq02), (qq10, qq11, qq12), (qq20, qq21, qq22) = dyn[4].tolist()
        inv_g = 1.0 / self.g
        pa0, pa1, pa2 = p1
        pb0, pb1, pb2 = p2
        aa0, aa1, aa2 = a1
        ab0, ab1, ab2 = a2

        z10, z11, z12 = q0 - r0, q1 - r1, q2 - r2
        if self.feedforward:
            al0, al1, al2 = rv0 + aa0 * z10, rv1 + aa1 * z11, rv2 + aa2 * z12
            ald0 = ra0 + aa0 * (v0 - rv0)
            ald1 = ra1 + aa1 * (v1 - rv1)
            ald2 = ra2 + aa2 * (v2 - rv2)
        else:
            al0, al1, al2 = aa0 * z10, aa1 * z11, aa2 * z12
            ald0, ald1, ald2 = aa0 * v0, aa1 * v1, aa2 * v2
        z20, z21, z22 = v0 - al0, v1 - al1, v2 - al2
        # Commanded acceleration of u0 without the D^-1 C q' part.
        acc0 = ald0 - pa0 / pb0 * z10 + ab0 * z20
        acc1 = ald1 - pa1 / pb1 * z11 + ab1 * z21
        acc2 = ald2 - pa2 / pb2 * z12 + ab2 * z22
        phi0 = (tl0 - gr0) * inv_g
        phi1 = (tl1 - gr1) * inv_g
        phi2 = (tl2 - gr2) * inv_g
        du0 = c0 + m00 * acc0 + m01 * acc1 + m02 * acc2
        du1 = c1 + m10 * acc0 + m11 * acc1 + m12 * acc2
        du2 = c2 + m20 * acc0 + m21 * acc1 + m22 * acc2
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = _inverse3(
            ((qq00, qq01, qq02), (qq10, qq11, qq12), (qq20, qq21, qq22)))
        nominal0 = i00 * du0 + i01 * du1 + i02 * du2
        nominal1 = i10 * du0 + i11 * du1 + i12 * du2
        nominal2 = i20 * du0 + i21 * du1 + i22 * du2
        per_g = (i00 * phi0 + i01 * phi1 + i02 * phi2,
                 i10 * phi0 + i11 * phi1 + i12 * phi2,
                 i20 * phi0 + i21 * phi1 + i22 * phi2)
        z1 = (z10, z11, z12)

        # Optional integral reset when a watched joint crosses its reference (Sec. 6.2).
        reset_fired = False
        if self.integral_reset_on_crossing and self._previous_z1 is not None:
            for j in self.reset_joints:
                if z1[j] * self._previous_z1[j] < 0.0 or (
                        z1[j] == 0.0 and self._previous_z1[j] != 0.0):
                    reset_fired = True
            if reset_fired:
                self.gravity_estimate_m_s2 = self.g
        self._previous_z1 = z1

        g_hat = self.gravity_estimate_m_s2
        forces_req = [nominal0 - per_g[0] * g_hat, nominal1 - per_g[1] * g_hat,
                      nominal2 - per_g[2] * g_hat]
        if not math.isfinite(forces_req[0] + forces_req[1] + forces_req[2]) and not (
                math.isfinite(forces_req[0]) and math.isfinite(forces_req[1])
                and math.isfinite(forces_req[2])):
            # e.g. a finite but absurd reference (1e308 rad/s): inf - inf; never a NaN command
            raise ValueError('the law gave non-finite forces %s for q %s, dq %s, reference '
                             '%s / %s / %s: not applied'
                             % (forces_req, q, dq, xd, xd_dot, xd_ddot))
        if self._linear_actuators:
            k = self._amps_per_force_signed
            currents = [forces_req[0] * k[0], forces_req[1] * k[1], forces_req[2] * k[2]]
        else:
            currents = [float(v) for v in self.actuators.force_to_current(np.array(forces_req))]
        limit = self.current_limit_a
        saturated = [False, False, False]
        any_saturated = False
        if self.saturate:
            for i in range(3):
                if currents[i] > limit:
                    currents[i] = limit
                    saturated[i] = any_saturated = True
                elif currents[i] < -limit:
                    currents[i] = -limit
                    saturated[i] = any_saturated = True
        if any_saturated:
            if self._linear_actuators:
                k = self._amps_per_force_signed
                forces = [currents[0] / k[0], currents[1] / k[1], currents[2] / k[2]]
            else:
                forces = [float(v) for v in
                          self.actuators.current_to_force(np.array(currents))]
            for i in range(3):
                if not saturated[i]:
                    forces[i] = forces_req[i]
        else:
            forces = forces_req

        # Integral law xi' = (D^-1 Phi)^T P2 z2 (ERRATA 18), as g_hat' = K_i xi'.
        (n00, n01, n02), (n10, n11, n12), (n20, n21, n22) = _inverse3(
            ((m00, m01, m02), (m10, m11, m12), (m20, m21, m22)))
        d_phi0 = n00 * phi0 + n01 * phi1 + n02 * phi2
        d_phi1 = n10 * phi0 + n11 * phi1 + n12 * phi2
        d_phi2 = n20 * phi0 + n21 * phi1 + n22 * phi2
        xi_dot = d_phi0 * pb0 * z20 + d_phi1 * pb1 * z21 + d_phi2 * pb2 * z22
        g_hat_dot = k_i * xi_dot
        frozen = False
        if self.anti_windup and any_saturated:
            for i in range(3):
                # d(force_i)/d(g_hat) = -per_g[i]; stop if integrating pushes further out.
                if saturated[i] and (-per_g[i] * g_hat_dot) * forces_req[i] > 0.0:
                    frozen = True
            if frozen:
                g_hat_dot = 0.0
        new_g_hat = g_hat + g_hat_dot * dt
        if self.anti_windup:
            # The integral term alone may not demand more than the current limit.
            amps_per_force = self._amps_per_force
            for i in range(3):
                amps = abs(per_g[i]) * amps_per_force[i]
                if amps > 0.0 and abs(new_g_hat) * amps > limit:
                    new_g_hat = math.copysign(limit / amps, new_g_hat)
                    frozen = True
        if hold_integral:
            new_g_hat = g_hat
            frozen = True
        self.gravity_estimate_m_s2 = new_g_hat

        value = 0.5 * (pa0 * z10 ** 2 + pa1 * z11 ** 2 + pa2 * z12 ** 2
                       + pb0 * z20 ** 2 + pb1 * z21 ** 2 + pb2 * z22 ** 2)
        if k_i > 0.0:
            value += (self.g - g_hat) ** 2 / (2.0 * k_i)
        return ControlResult(
            currents_a=tuple(currents), forces=tuple(forces), forces_requested=tuple(forces_req),
            saturated=tuple(saturated), z1=z1, z2=(z20, z21, z22),
            xi=g_hat / k_i if k_i > 0.0 else float('nan'), gravity_estimate_m_s2=g_hat,
            lyapunov=value, integral_frozen=frozen, integral_reset=reset_fired)
