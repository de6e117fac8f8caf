"""Rigid-body model of the knuckleboom crane (thesis Sec. 3.1, App. A.1, ERRATA A).

Equation of motion (3.19) with the load (3.22) and actuators (3.27)::

    D(q) q'' + C(q, q') q' + G(q) = tau_L(q, m_L) + Q(q) u

* q = [theta1, theta2, theta3] [rad]: base slew, lower arm above the
  horizontal, upper arm relative to the lower arm (joint names
  ``base_joint``, ``lower_arm_joint``, ``upper_arm_joint``).
* u = [tau_base (N m), F_lower (N), F_upper (N)]; F > 0 extends an actuator.
  Q = diag(1, dL_lower/dtheta2, dL_upper/dtheta3): the gradient of the
  actuator lengths (virtual work; ERRATA 12, 13).
* D from eq. 3.16 with the code's inertia axes (ERRATA 2) and, per
  ``crane.actuator_jacobians``, the exact or the code's welded actuator-body
  Jacobians (ERRATA 7).  D12 = D13 = 0 (the base row decouples).
* C from the standard Christoffel symbols (ERRATA 9), so D' - 2C is skew.
* G = dV/dq of the physical potential V = -sum m_i g_vec . r_i (ERRATA 10);
  tau_L = J_tip^T m_L g_vec (eq. 3.22).

Gravity is a vector in base coordinates (default [0, 0, -g]); a vessel
model may set another one (e.g. g_vec - a_base for a translating base) with
:meth:`CraneModel.set_gravity_vector`.  The closed-form expressions come from
``_generated_dynamics.py`` (sympy + CSE: ``codegen/generate_dynamics.py`` prints the
expressions of ``codegen/derivation.py`` and ``codegen/separated.py``).

Units: SI (m, kg, s, N, rad).
"""

import math

import numpy as np

from crane_description import _generated_dynamics
from crane_description import kinematics

BODY_KEYS = ('base', 'lower_arm', 'upper_arm', 'lower_actuator', 'upper_actuator')
JACOBIAN_VARIANTS = ('exact', 'welded')
JOINT_NAMES = ('base_joint', 'lower_arm_joint', 'upper_arm_joint')


def _finite_vector(name, value, size):
    """Return ``value`` as a finite float array of shape (size,) or raise ValueError."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError('%s must have shape (%d,), got %s' % (name, size, array.shape))
    if not np.all(np.isfinite(array)):
        raise ValueError('%s must be finite, got %s' % (name, array))
    return array


_array = np.array


def _load_mass(value):
    mass = float(value)
    if not math.isfinite(mass) or mass < 0.0:
        raise ValueError('load_mass_kg must be finite and >= 0, got %r' % (value,))
    return mass


def _positive(name, value):
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise ValueError('%s must be finite and > 0, got %r' % (name, value))
    return number


class CraneModel:
    """Crane dynamics, kinematics and end stops for one parameter set.

    :param params: dict from :func:`crane_description.parameters.load_parameters`
        (uses its ``crane`` section).
    :param gravity_vector: gravity in base coordinates [m/s^2]; default
        ``[0, 0, -crane.gravity_m_s2]``.
    :raises ValueError: missing or invalid parameters.

    ``forward_dynamics_scalar(q1, q2, q3, dq1, dq2, dq3, u1, u2, u3,
    load_mass_kg)`` -> (ddq1, ddq2, ddq3) and ``dynamics_terms_scalar(q1, q2,
    q3, dq1, dq2, dq3, load_mass_kg)`` -> (D11, D22, D23, D33, (Cq')1..3,
    G1..3, tau_L1..3, Q22, Q33) are the generated float-only functions
    (attributes, no numpy, no argument checks) for integrators and controllers.
    """

    def __init__(self, params, gravity_vector=None):
        try:
            crane = params['crane']
            geometry = crane['geometry']
            self.geometry = {key: float(geometry[key]) for key in kinematics.GEOMETRY_KEYS}
            self.masses = np.array([float(crane['masses_kg'][k]) for k in BODY_KEYS])
            self.inertias = np.array([[float(v) for v in crane['inertias_kg_m2'][k]]
                                      for k in BODY_KEYS])
            self.g = _positive('crane.gravity_m_s2', crane['gravity_m_s2'])
            variant = crane['actuator_jacobians']
            lower_deg = crane['joint_lower_limits_deg']
            upper_deg = crane['joint_upper_limits_deg']
            stops = crane['end_stops']
            stiffness = stops['stiffness_n_m_per_rad']
            damping = stops['damping_n_m_s_per_rad']
            sensor_deg = stops['sensor_distance_deg']
        except (KeyError, TypeError) as error:
            raise ValueError('crane parameters incomplete: missing %s' % error) from None
        if variant not in JACOBIAN_VARIANTS:
            raise ValueError('crane.actuator_jacobians must be one of %s, got %r'
                             % (JACOBIAN_VARIANTS, variant))
        self.actuator_jacobians = variant
        for key, value in self.geometry.items():
            if not math.isfinite(value) or (key != 'zcm1' and value < 0.0):
                raise ValueError('crane.geometry.%s must be finite and >= 0, got %r'
                                 % (key, value))
        if self.inertias.shape != (5, 3):
            raise ValueError('crane.inertias_kg_m2 entries must be [Ix, Iy, Iz]')
        if np.any(~np.isfinite(self.masses)) or np.any(self.masses <= 0.0):
            raise ValueError('crane.masses_kg must be finite and > 0, got %s' % self.masses)
        if np.any(~np.isfinite(self.inertias)) or np.any(self.inertias < 0.0):
            raise ValueError('crane.inertias_kg_m2 must be finite and >= 0')
        self.joint_lower_limits = np.radians(_finite_vector('joint_lower_limits_deg',
                                                            lower_deg, 3))
        self.joint_upper_limits = np.radians(_finite_vector('joint_upper_limits_deg',
                                                            upper_deg, 3))
        if np.any(self.joint_lower_limits >= self.joint_upper_limits):
            raise ValueError('joint lower limits must be below the upper limits')
        self.end_stop_stiffness = _finite_vector('end_stops.stiffness_n_m_per_rad', stiffness, 3)
        self.end_stop_damping = _finite_vector('end_stops.damping_n_m_s_per_rad', damping, 3)
        self.stop_sensor_distance = np.radians(
            _finite_vector('end_stops.sensor_distance_deg', sensor_deg, 3))
        if (np.any(self.end_stop_stiffness < 0) or np.any(self.end_stop_damping < 0)
                or np.any(self.stop_sensor_distance < 0)):
            raise ValueError('end stop stiffness, damping and sensor distance must be >= 0')
        self._stop_tuple = tuple(zip(self.joint_lower_limits.tolist(),
                                     self.joint_upper_limits.tolist(),
                                     self.end_stop_stiffness.tolist(),
                                     self.end_stop_damping.tolist()))
        self.set_gravity_vector([0.0, 0.0, -self.g] if gravity_vector is None
                                else gravity_vector)

    # ------------------------------------------------------------------ set-up
    def set_gravity_vector(self, gravity_vector):
        """Set the gravity vector in base coordinates [m/s^2] and rebuild the functions.

        A translating base (vessel heave/surge/sway) is covered by passing
        ``g_vec - a_base`` (the apparent gravity in base axes); base rotation
        rates are not modelled.
        """
        vector = _finite_vector('gravity_vector', gravity_vector, 3)
        self.gravity_vector = vector
        values = dict(self.geometry)
        for i in range(5):
            values['m%d' % (i + 1)] = self.masses[i]
            for j, axis in enumerate('xyz'):
                values['I%d%s' % (i + 1, axis)] = self.inertias[i, j]
        values.update(gx=vector[0], gy=vector[1], gz=vector[2])
        functions = _generated_dynamics.build(values)
        gravity = 'vertical' if vector[0] == 0.0 and vector[1] == 0.0 else 'general'
        self._kinematics = functions['kinematics']
        self._inertia = functions['inertia_%s' % self.actuator_jacobians]
        self.forward_dynamics_scalar = functions['forward_dynamics_%s_%s'
                                                 % (self.actuator_jacobians, gravity)]
        self.dynamics_terms_scalar = functions['terms_%s_%s' % (self.actuator_jacobians, gravity)]

    # ---------------------------------------------------------------- checks
    @staticmethod
    def _q(q):
        return _finite_vector('q', q, 3)

    @staticmethod
    def _dq(dq):
        return _finite_vector('dq', dq, 3)

    # ------------------------------------------------------------- dynamics
    def mass_matrix(self, q):
        """Return the generalized inertia matrix D(q) (3, 3) [kg m^2] (eq. 3.16)."""
        q = self._q(q)
        d11, d22, d23, d33 = self._inertia(q[1], q[2])[:4]
        return np.array([[d11, 0.0, 0.0], [0.0, d22, d23], [0.0, d23, d33]])

    def mass_matrix_derivatives(self, q):
        """Return dD/dq_i as an array (3, 3, 3) [kg m^2/rad]; index [i] is dD/dq_i."""
        q = self._q(q)
        values = self._inertia(q[1], q[2])
        derivatives = np.zeros((3, 3, 3))
        for i, offset in ((1, 4), (2, 8)):
            d11, d22, d23, d33 = values[offset:offset + 4]
            derivatives[i] = [[d11, 0.0, 0.0], [0.0, d22, d23], [0.0, d23, d33]]
        return derivatives

    def coriolis_matrix(self, q, dq):
        """Return C(q, q') (3, 3) [kg m^2/s] from the standard Christoffel symbols.

        c_kj = sum_i 1/2 (dd_kj/dq_i + dd_ki/dq_j - dd_ij/dq_k) q'_i (ERRATA 9:
        eqs. 2.22/3.17 print dd_kj/dq_j in the first term).
        """
        dq = self._dq(dq)
        dd = self.mass_matrix_derivatives(q)
        # gamma[k, i, j] = 1/2 (dd[i][k, j] + dd[j][k, i] - dd[k][i, j])
        gamma = 0.5 * (np.transpose(dd, (1, 0, 2)) + np.transpose(dd, (1, 2, 0)) - dd)
        return np.einsum('kij,i->kj', gamma, dq)

    def gravity(self, q):
        """Return G(q) (3,) [N m] = dV/dq of the arms' and actuators' weight (ERRATA 10)."""
        q = self._q(q)
        return np.array(self.dynamics_terms_scalar(q[0], q[1], q[2], 0.0, 0.0, 0.0, 0.0)[7:10])

    def load_force(self, q, load_mass_kg):
        """Return tau_L (3,) [N m], the generalized force of the load weight at the tip (3.22)."""
        q = self._q(q)
        mass = _load_mass(load_mass_kg)
        return np.array(self.dynamics_terms_scalar(q[0], q[1], q[2], 0.0, 0.0, 0.0, mass)[10:13])

    def actuator_matrix(self, q):
        """Return Q(q) (3, 3) [m or 1] mapping u = [tau_base, F_lower, F_upper] (3.26-3.27)."""
        q = self._q(q)
        kin = self._kinematics(q[1], q[2])
        return np.diag([1.0, kin[8], kin[9]])

    def dynamics_terms(self, q, dq, load_mass_kg):
        """Return (D, C q', G, tau_L, Q) in one evaluation (for the backstepping controller).

        :returns: D (3, 3), C q' (3,), G (3,), tau_L (3,), Q (3, 3); units as above.
        """
        q = self._q(q)
        dq = self._dq(dq)
        mass = _load_mass(load_mass_kg)
        t = self.dynamics_terms_scalar(q[0], q[1], q[2], dq[0], dq[1], dq[2], mass)
        d_matrix = np.array([[t[0], 0.0, 0.0], [0.0, t[1], t[2]], [0.0, t[2], t[3]]])
        return (d_matrix, np.array(t[4:7]), np.array(t[7:10]), np.array(t[10:13]),
                np.diag([1.0, t[13], t[14]]))

    def forward_dynamics(self, q, dq, u, load_mass_kg):
        """Return q'' (3,) [rad/s^2] from eq. 3.19 for inputs u and a tip load [kg]."""
        # Hot path (~4000 calls per simulated second): three arrays of 3 floats, checked
        # by one isfinite of the sum (~0.7 us; np.asarray + np.isfinite cost ~3 us per
        # vector).  Anything else (lists, a wrong shape: a 2-D array's rows make the sum
        # fail) or a failed check takes the named checks of _finite_vector, which raise.
        try:
            q1, q2, q3 = q.tolist()
            dq1, dq2, dq3 = dq.tolist()
            u1, u2, u3 = u.tolist()
            mass = float(load_mass_kg)
            fast = (math.isfinite(q1 + q2 + q3 + dq1 + dq2 + dq3 + u1 + u2 + u3)
                    and 0.0 <= mass < math.inf)
        except (AttributeError, TypeError, ValueError):
            fast = False
        if not fast:
            q1, q2, q3 = _finite_vector('q', q, 3).tolist()
            dq1, dq2, dq3 = _finite_vector('dq', dq, 3).tolist()
            u1, u2, u3 = _finite_vector('u', u, 3).tolist()
            mass = _load_mass(load_mass_kg)
        return _array(self.forward_dynamics_scalar(q1, q2, q3, dq1, dq2, dq3,
                                                   u1, u2, u3, mass))

    def actuator_axial_loads(self, q, dq, load_mass_kg):
        """Return the external loads along the actuator axes (3,) [N m, N, N].

        ``Q^-1 (tau_L - C q' - G)``: the force each actuator sees from gravity,
        the load and the motion (negative = pushes it shorter).  ``u + loads``
        is the net axial force of a held actuator (exact while both arm
        actuators are held; Q is diagonal), the ``applied_force`` and
        ``axial_load`` of :func:`crane_description.actuators.friction_force`.
        """
        q = self._q(q)
        dq = self._dq(dq)
        mass = _load_mass(load_mass_kg)
        t = self.dynamics_terms_scalar(q[0], q[1], q[2], dq[0], dq[1], dq[2], mass)
        return np.array([t[10] - t[4] - t[7], (t[11] - t[5] - t[8]) / t[13],
                         (t[12] - t[6] - t[9]) / t[14]])

    # --------------------------------------------------------------- energy
    def kinetic_energy(self, q, dq):
        """Return T = 1/2 q'^T D q' [J] (eq. 3.13)."""
        dq = self._dq(dq)
        return 0.5 * float(dq @ self.mass_matrix(q) @ dq)

    def potential_energy(self, q, load_mass_kg):
        """Return V = -sum m_i g_vec . r_i - m_L g_vec . r_tip [J] (physical, ERRATA 10).

        Zero at the base origin; includes the base body and the load.
        """
        q = self._q(q)
        mass = _load_mass(load_mass_kg)
        kin = self._kinematics(q[1], q[2])
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        first_moment = np.array([c1 * kin[10], -s1 * kin[10], kin[11]])
        tip = np.array([c1 * kin[0], -s1 * kin[0], kin[1]])
        return -float(self.gravity_vector @ (first_moment + mass * tip))

    # ----------------------------------------------------------- kinematics
    def tip_position(self, q):
        """Return the tip position (3,) [m] in base coordinates (eq. 3.21, ERRATA 6)."""
        q = self._q(q)
        kin = self._kinematics(q[1], q[2])
        return np.array([math.cos(q[0]) * kin[0], -math.sin(q[0]) * kin[0], kin[1]])

    def tip_jacobian(self, q):
        """Return d tip / dq (3, 3) [m/rad]."""
        q = self._q(q)
        kin = self._kinematics(q[1], q[2])
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        x, dx2, dx3, dz2, dz3 = kin[0], kin[2], kin[3], kin[4], kin[5]
        return np.array([[-s1 * x, c1 * dx2, c1 * dx3],
                         [-c1 * x, -s1 * dx2, -s1 * dx3],
                         [0.0, dz2, dz3]])

    def actuator_lengths(self, q):
        """Return [L_lower, L_upper] (2,) [m], distances between the attachment points."""
        q = self._q(q)
        kin = self._kinematics(q[1], q[2])
        return np.array([kin[6], kin[7]])

    def actuator_rates(self, q, dq):
        """Return [L_lower', L_upper'] (2,) [m/s] (= Q^T q' of the arm actuators)."""
        q = self._q(q)
        dq = self._dq(dq)
        kin = self._kinematics(q[1], q[2])
        return np.array([kin[8] * dq[1], kin[9] * dq[2]])

    def actuator_angles(self, q):
        """Return [delta1, delta2] (2,) [rad] above the horizontal (eqs. 3.1, 3.2, ERRATA 13)."""
        q = self._q(q)
        return np.array(kinematics.actuator_angles(q[1], q[2], self.geometry))

    def actuator_joint_positions(self, q):
        """Return the URDF's passive joint values [delta1, delta2 - theta2] (2,) [rad].

        ``lower_actuator_joint`` (on the base column) and ``upper_actuator_joint``
        (on the lower arm) of ``urdf/crane.urdf``.
        """
        delta = self.actuator_angles(q)
        return np.array([delta[0], delta[1] - float(np.asarray(q, dtype=float)[1])])

    def body_poses(self, q):
        """Return {body: (R, com)} for every body.

        R (3, 3) maps body-frame to base coordinates (body x along the arm or
        actuator, y along the joint axis); com (3,) is the body's CoM [m] in base
        coordinates.  Keys: 'base', 'lower_arm', 'upper_arm', 'lower_actuator',
        'upper_actuator' (the arm sensors sit at the arm mass centres).
        """
        q = self._q(q)
        pts = kinematics.planar_points(math.cos(q[1]), math.sin(q[1]), math.cos(q[2]),
                                       math.sin(q[2]), self.geometry)
        poses = {}
        for key, cg, direction in (('base', 'cg1', (1.0, 0.0)),
                                   ('lower_arm', 'cg2', pts['e2']),
                                   ('upper_arm', 'cg3', pts['e3']),
                                   ('lower_actuator', 'cg4', pts['e4']),
                                   ('upper_actuator', 'cg5', pts['e5'])):
            rotation = np.array(kinematics.body_rotation(q[0], direction[0], direction[1]))
            com = np.array(kinematics.planar_to_inertial(pts[cg], q[0]))
            poses[key] = (rotation, com)
        return poses

    # ------------------------------------------------------------ end stops
    def end_stop_torques_scalar(self, q1, q2, q3, dq1, dq2, dq3):
        """Return the hard-stop generalized torques (3 floats) [N m].

        One-sided spring-damper at each joint limit: active only past the limit
        and only pushing back into the range (never pulling).
        """
        out = []
        for (low, high, stiff, damp), pos, vel in zip(self._stop_tuple, (q1, q2, q3),
                                                      (dq1, dq2, dq3)):
            if pos > high:
                out.append(min(0.0, -stiff * (pos - high) - damp * vel))
            elif pos < low:
                out.append(max(0.0, -stiff * (pos - low) - damp * vel))
            else:
                out.append(0.0)
        return tuple(out)

    def end_stop_torques(self, q, dq):
        """Return the hard-stop torques (3,) [N m] (see :meth:`end_stop_torques_scalar`)."""
        q = self._q(q)
        dq = self._dq(dq)
        return np.array(self.end_stop_torques_scalar(*q, *dq))

    def stop_sensor_states(self, q):
        """Return (at_lower (3,) bool, at_upper (3,) bool): stop sensors switched.

        A sensor switches when the joint is within ``end_stops.sensor_distance``
        of (or past) its stop.
        """
        q = self._q(q)
        return (q <= self.joint_lower_limits + self.stop_sensor_distance,
                q >= self.joint_upper_limits - self.stop_sensor_distance)

    def within_limits(self, q):
        """Return True if every joint lies inside its [lower, upper] limit."""
        q = self._q(q)
        return bool(np.all(q >= self.joint_lower_limits) and np.all(q <= self.joint_upper_limits))
