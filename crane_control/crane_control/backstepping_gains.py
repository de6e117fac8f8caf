"""Gains of the backstepping law (Sec. 4.1, Tables 4.1 / 6.3; ERRATA 20) - ROS-free.

P1, P2 are diagonal and positive; A1, A2 solve A^T P + P A = -Q (eq. 2.30), which for
diagonal matrices is A = -Q / (2P) (ERRATA 20, :func:`lyapunov_gain`).  K_i scales the
scalar integral state (ERRATA 18).  :func:`sampled_spectral_radius` checks a gain set
against the zero-order hold of the control period; the lab gains are chosen with it
(position_controller_parameters.yaml).
:class:`crane_control.backstepping.BacksteppingController` uses them.
"""

import math

import numpy as np

NUM_JOINTS = 3

# Table 6.3 (lab tuning) verbatim: A1 = diag(-5, -50, -500), A2 = -5 I.  The lab preset
# departs from it (position_controller_parameters.yaml, the comment at ``gains``).
TABLE_6_3_GAINS = {'p1': (0.1, 0.01, 0.001), 'p2': (0.1, 0.1, 0.1),
                   'q1': (1.0, 1.0, 1.0), 'q2': (1.0, 1.0, 1.0), 'k_i': 50.0}
GAIN_KEYS = ('p1', 'p2', 'q1', 'q2', 'k_i')


def default_gains(preset):
    """Return the gain dict of ``preset``: the position controller's ``gains.*`` parameters.

    The lab's are the schema defaults; the thesis' (Table 4.1: P = 0.01 I, Q = I, K_i = 400,
    so A1 = A2 = -50 I) are position_controller_thesis.yaml.
    """
    from crane_common.parameter_schema import node_parameters
    params = node_parameters('crane_control', 'position_controller', preset)
    return {key: params['gains.' + key] if key == 'k_i' else tuple(params['gains.' + key])
            for key in GAIN_KEYS}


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
    not imported here: its import slows every node start).  Table 4.1: P = 0.01 I,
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
