"""Symbolic derivation of the crane dynamics (sympy), the direct form.

Derivation (thesis Sec. 3.1.4-3.1.7, App. A.1, with the ERRATA A readings):

* Positions come from :func:`crane_description.kinematics.planar_points`, the
  same formulas the numeric code uses, evaluated on sympy symbols.  Every arm
  point lies in the x-z plane of frame 1, so with planar coordinates (x, z)
  and pitch angle phi of body i the kinetic energy (3.13) is::

      2T = sum_i m_i (xdot^2 + zdot^2 + x^2 q1dot^2)
           + Ix_i sin^2(phi_i) q1dot^2 + Iy_i phidot_i^2 + Iz_i cos^2(phi_i) q1dot^2

  (body axes: x along the body, y the joint axis; ERRATA 2 takes the code's
  [Ix, Iy, Iz] labels).  Hence D12 = D13 = 0: the base row decouples.
* ``actuator_jacobians`` (ERRATA 7): ``exact`` differentiates the actuator
  centres of mass and angles delta1(q2), delta2(q2, q3); ``welded`` reproduces
  the code's J4/J5, where body 4 moves rigidly with the lower arm and body 5
  rigidly with the upper arm (but the inertia axes still turn with delta).
* Coriolis (ERRATA 9, standard Christoffel symbols) needs only dD/dq2 and
  dD/dq3 (D does not depend on q1):  C qdot = Ddot qdot - 1/2 d(qdot' D qdot)/dq.
* Gravity (ERRATA 10) and the load (3.22) come from the first mass moment
  S(q) = sum m_i r_i and the tip position for an arbitrary gravity vector
  (gx, gy, gz) given in base coordinates: G = -(dS/dq)' g, tau_L = m_L (dtip/dq)' g.
* The actuator matrix Q (3.26/3.27) equals the gradient of the actuator
  lengths (virtual work of an axial force, ERRATA 13): Q = diag(1, dL1/dq2, dL2/dq3)
  (L1 depends on q2 only, L2 on q3 only).

The generated hot functions are printed from the separated form
(:mod:`crane_description.codegen.separated`), which is checked against :func:`derive`;
:mod:`crane_description.codegen.generate_dynamics` prints the module.
"""

import sympy as sp

from crane_description import kinematics

BODY_NAMES = ('base', 'lower_arm', 'upper_arm', 'lower_actuator', 'upper_actuator')

C2, S2, C3, S3 = sp.symbols('c2 s2 c3 s3', real=True)
GEOM = {key: sp.Symbol(key, positive=True) for key in kinematics.GEOMETRY_KEYS}
GEOM['zcm1'] = sp.Symbol('zcm1', real=True)
MASS = [sp.Symbol('m%d' % i, positive=True) for i in range(1, 6)]
INERTIA = [[sp.Symbol('I%d%s' % (i, ax), nonnegative=True) for ax in 'xyz']
           for i in range(1, 6)]

#: Parameter names, in the order of the ``p`` tuple/dict given to ``build``.
PARAMETER_NAMES = (list(kinematics.GEOMETRY_KEYS) + [str(m) for m in MASS]
                   + [str(i) for row in INERTIA for i in row])


def d_dq(expr, joint):
    """Differentiate an expression of c2, s2, c3, s3 with respect to q2 or q3."""
    c, s = (C2, S2) if joint == 2 else (C3, S3)
    return sp.diff(expr, c) * (-s) + sp.diff(expr, s) * c


def planar_dot(u, v):
    """Return the dot product of two planar vectors (x, z)."""
    return u[0] * v[0] + u[1] * v[1]


def planar_sub(u, v):
    """Return the planar vector u - v."""
    return (u[0] - v[0], u[1] - v[1])


def turn_rate(d, joint):
    """Return (dx dz' - dz dx') / |d|^2, the rate of the angle of vector d(q_joint)."""
    return (d[0] * d_dq(d[1], joint) - d[1] * d_dq(d[0], joint)) / planar_dot(d, d)


def _kinematic_quantities(pts):
    """Return the tip, actuator lengths, first mass moment and their q2/q3 derivatives."""
    # Tip (3.21) and its planar Jacobian.
    tip_x, tip_z = pts['tip']
    kin = {'tip_x': tip_x, 'tip_z': tip_z}
    for j in (2, 3):
        kin['dtip_x_%d' % j] = d_dq(tip_x, j)
        kin['dtip_z_%d' % j] = d_dq(tip_z, j)
    # Actuator lengths and Q (gradient of the lengths).
    kin['length_lower'] = pts['length_lower']
    kin['length_upper'] = pts['length_upper']
    kin['dlength_lower_2'] = d_dq(pts['length_lower'], 2)
    kin['dlength_upper_3'] = d_dq(pts['length_upper'], 3)
    # First mass moment in planar coordinates (bodies 2-5; body 1 is on the axis).
    cgs = [pts['cg%d' % i] for i in range(1, 6)]
    s0x = sum(MASS[i] * cgs[i][0] for i in range(1, 5))
    s0z = sum(MASS[i] * cgs[i][1] for i in range(5))
    kin['s0x'] = s0x
    kin['s0z'] = s0z
    for j in (2, 3):
        kin['ds0x_%d' % j] = d_dq(s0x, j)
        kin['ds0z_%d' % j] = d_dq(s0z, j)
    return kin


def derive():
    """Derive every q-dependent quantity symbolically; returns a dict of expressions."""
    pts = kinematics.planar_points(C2, S2, C3, S3, GEOM, sqrt=sp.sqrt)
    out = {'kin': _kinematic_quantities(pts)}
    cgs = [pts['cg%d' % i] for i in range(1, 6)]

    # Inertia matrix.  D11 (base) from the planar x of every CoM and the body
    # pitch; the arm block uses the invariance of bodies 2, 3, 5 under rotation
    # about joint 2: their contributions are evaluated in frame-2 coordinates
    # (q2 = 0) and depend on q3 only; body 4 (lower actuator) depends on q2 only.
    dirs = [None, pts['e2'], pts['e3'], pts['e4'], pts['e5']]
    d11 = INERTIA[0][2]
    for i in range(1, 5):
        cos_p, sin_p = dirs[i]
        d11 += (MASS[i] * cgs[i][0] ** 2 + INERTIA[i][0] * sin_p ** 2
                + INERTIA[i][2] * cos_p ** 2)
    frame2 = {C2: 1, S2: 0}
    p2 = {name: (tuple(sp.sympify(v).subs(frame2) for v in val) if isinstance(val, tuple)
                 else sp.sympify(val).subs(frame2)) for name, val in pts.items()}

    m2_, m3_, m4_, m5_ = MASS[1:]
    iy2, iy3, iy4, iy5 = (INERTIA[i][1] for i in range(1, 5))
    rel2_cg2 = planar_sub(p2['cg2'], p2['r2'])
    rel2_cg3, rel3_cg3 = planar_sub(p2['cg3'], p2['r2']), planar_sub(p2['cg3'], p2['r3'])
    rel2_cg5, rel3_cg5 = planar_sub(p2['cg5'], p2['r2']), planar_sub(p2['cg5'], p2['r3'])
    # Arms (bodies 2, 3): rigid rotations about joints 2 and 3 (eqs. 3.11b, c).
    arm22 = (m2_ * planar_dot(rel2_cg2, rel2_cg2) + iy2
             + m3_ * planar_dot(rel2_cg3, rel2_cg3) + iy3)
    arm23 = m3_ * planar_dot(rel2_cg3, rel3_cg3) + iy3
    arm33 = m3_ * planar_dot(rel3_cg3, rel3_cg3) + iy3
    # Lower actuator pitch rate delta1'(q2) = (dx dz' - dz dx') / |d|^2.
    delta1_rate = turn_rate(planar_sub(pts['a12'], pts['a11']), 2)
    # Upper actuator angle in frame 2, psi(q3); delta2 = q2 + psi.
    psi_rate = turn_rate(kinematics.upper_actuator_vector_frame2(C3, S3, GEOM), 3)
    e5 = p2['e5']
    o_ = GEOM['o']
    rel2_cg4 = planar_sub(pts['cg4'], pts['r2'])
    variants = {
        # Exact (ERRATA 7): body 4 turns about its fixed pivot a11 at delta1';
        # body 5's pivot a21 moves with the lower arm and it turns at 1 + psi' q3dot.
        'exact': {
            'd22_q2': (m4_ * GEOM['p'] ** 2 + iy4) * delta1_rate ** 2,
            'd22_q3': arm22 + m5_ * planar_dot(rel2_cg5, rel2_cg5) + iy5,
            'd23': arm23 + psi_rate * (m5_ * o_ * planar_dot(rel2_cg5, e5) + iy5),
            'd33': arm33 + psi_rate ** 2 * (m5_ * o_ ** 2 + iy5),
        },
        # Welded (the code's J4, J5): body 4 rigid with the lower arm, body 5
        # rigid with the upper arm.
        'welded': {
            'd22_q2': m4_ * planar_dot(rel2_cg4, rel2_cg4) + iy4,
            'd22_q3': arm22 + m5_ * planar_dot(rel2_cg5, rel2_cg5) + iy5,
            'd23': arm23 + m5_ * planar_dot(rel2_cg5, rel3_cg5) + iy5,
            'd33': arm33 + m5_ * planar_dot(rel3_cg5, rel3_cg5) + iy5,
        },
    }
    for variant, parts in variants.items():
        zero = sp.Integer(0)
        out[variant] = {
            'd11': d11, 'd22': parts['d22_q2'] + parts['d22_q3'], 'd23': parts['d23'],
            'd33': parts['d33'],
            'd11_2': d_dq(d11, 2), 'd22_2': d_dq(parts['d22_q2'], 2), 'd23_2': zero,
            'd33_2': zero,
            'd11_3': d_dq(d11, 3), 'd22_3': d_dq(parts['d22_q3'], 3),
            'd23_3': d_dq(parts['d23'], 3), 'd33_3': d_dq(parts['d33'], 3),
        }
    return out
