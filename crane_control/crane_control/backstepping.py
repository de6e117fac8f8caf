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
* The law of one step is written once as these vector equations,
  :func:`crane_control.backstepping_law.vector_law`; for a ``CraneModel`` with linear
  actuators the controller runs the same equations unrolled into floats,
  ``crane_control._generated_backstepping.law`` (printed by
  ``crane_control.codegen.generate_backstepping``; test_backstepping_law compares the
  two).
* the ``lab`` gains (``default_gains('lab')``, the node's schema) keep Table 6.3's P1,
  P2, K_i and the upper arm's stiffness A1 A2 + P1/P2 but give it A1 = A2 = -50 instead of
  -500, -5 (Table 6.3's upper arm is unstable with a 100 Hz zero-order hold,
  :func:`sampled_spectral_radius`), and the lower arm A2 = -20 instead of -5
  (stiffer against the actuator friction); see the comment at ``gains`` in
  position_controller_parameters.yaml.
  ``TABLE_6_3_GAINS`` keeps the table.
"""

import math

from crane_control import _generated_backstepping
from crane_control.backstepping_gains import (BacksteppingGains, check_sampled_stability,
                                              default_gains, NUM_JOINTS)
from crane_control.backstepping_law import vector_law
import numpy as np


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


class BacksteppingController:
    """Backstepping position controller with scalar integral action (module docstring).

    :param model: a ``CraneModel`` (or anything with ``g`` and
        ``dynamics_terms(q, dq, load_mass_kg) -> (D, C q', G, tau_L, Q)``).
        If it also has ``dynamics_terms_scalar`` (CraneModel), that float
        tuple is used instead (same single evaluation, no numpy).
    :param actuators: an ``ActuatorModel`` (``force_to_current``,
        ``current_to_force``, ``current_limit_a``).
    :param gains: :class:`BacksteppingGains` or a dict for
        :meth:`BacksteppingGains.from_values`; default ``default_gains('lab')``.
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
            gains = default_gains('lab')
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
        self._generated = self._terms_scalar is not None and self._linear_actuators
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

        Defaults per preset: the node parameters' gains (:func:`default_gains`) and
        ``reference_feedforward`` (ERRATA 16: on / off), initial g_hat = g / 0 (ERRATA
        23).  ``kwargs`` override.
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
        if 'feedforward' not in kwargs:
            from crane_common.parameter_schema import node_parameters
            kwargs['feedforward'] = node_parameters(
                'crane_control', 'position_controller', name)['reference_feedforward']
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
        q, dq, xd, xd_dot, xd_ddot = _checked_inputs(q, dq, ref)
        gains = self._advance_blend(dt)
        z1 = (q[0] - xd[0], q[1] - xd[1], q[2] - xd[2])                     # (4.4a)
        reset_fired = self._crossing_reset(z1)
        g_hat = self.gravity_estimate_m_s2
        args = (z1, dq, xd_dot, xd_ddot, gains, self.g, g_hat, dt, self.feedforward,
                self.saturate, self.anti_windup, hold_integral, self.current_limit_a)
        if self._generated:
            terms = self._terms_scalar(q[0], q[1], q[2], dq[0], dq[1], dq[2],
                                       self.load_mass_kg)
            out = _generated_backstepping.law(terms, *args, self._amps_per_force_signed,
                                              self._amps_per_force)
        else:
            terms = self.model.dynamics_terms(q, dq, self.load_mass_kg)
            out = vector_law(terms, *args, self.actuators, self._amps_per_force)
        if out is None:
            # e.g. a finite but absurd reference (1e308 rad/s): inf - inf; never a NaN command
            raise ValueError('the law gave non-finite forces for q %s, dq %s, reference '
                             '%s / %s / %s: not applied' % (q, dq, xd, xd_dot, xd_ddot))
        currents, forces, requested, saturated, z2, new_g_hat, frozen, value = out
        self.gravity_estimate_m_s2 = new_g_hat
        k_i = gains.k_i
        return ControlResult(
            currents_a=currents, forces=forces, forces_requested=requested,
            saturated=saturated, z1=z1, z2=z2, xi=g_hat / k_i if k_i > 0.0 else float('nan'),
            gravity_estimate_m_s2=g_hat, lyapunov=value, integral_frozen=frozen,
            integral_reset=reset_fired)

    def _advance_blend(self, dt):
        """Advance a gain transition (:meth:`set_gains`) by ``dt``; return the active gains."""
        if self._target_gains is not None:
            self._blend_elapsed += dt
            w = self._blend_elapsed / self.gain_transition_s
            if w >= 1.0:
                self._gains = self._target_gains
                self._target_gains = None
            else:
                self._gains = self._blend_start.blend(self._target_gains, w)
        return self._gains

    def _crossing_reset(self, z1):
        """Reset g_hat to g when a watched joint crosses its reference (Sec. 6.2).

        Returns True if the reset fired; remembers ``z1`` for the next step.
        """
        fired = False
        previous = self._previous_z1
        if self.integral_reset_on_crossing and previous is not None:
            fired = any(z1[j] * previous[j] < 0.0 or (z1[j] == 0.0 and previous[j] != 0.0)
                        for j in self.reset_joints)
            if fired:
                self.gravity_estimate_m_s2 = self.g
        self._previous_z1 = z1
        return fired


def _checked_inputs(q, dq, ref):
    """Return q, dq, x_d, x_d', x_d'' as lists of 3 floats; ValueError if bad or not finite."""
    q = list(map(float, q))
    dq = list(map(float, dq))
    if len(q) != NUM_JOINTS or len(dq) != NUM_JOINTS:
        raise ValueError('q and dq must have 3 entries, got %d and %d' % (len(q), len(dq)))
    xd, xd_dot, xd_ddot = _reference_triples(ref)
    # one sum of all inputs: finite unless one is not (or it overflows: then look)
    if not math.isfinite(sum(q) + sum(dq) + sum(xd) + sum(xd_dot) + sum(xd_ddot)):
        for name, vec in (('q', q), ('dq', dq), ('ref.position', xd),
                          ('ref.velocity', xd_dot), ('ref.acceleration', xd_ddot)):
            for v in vec:
                if not math.isfinite(v):
                    raise ValueError('%s must be finite, got %s' % (name, vec))
    return q, dq, xd, xd_dot, xd_ddot
