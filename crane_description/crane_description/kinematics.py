"""Kinematics of the knuckleboom crane (thesis Sec. 3.1.2-3.1.3, App. A.1).

Frames and signs follow the Appendix A.1 code (ERRATA items 3-6, 8):

* inertial frame 0 at the foot of the base column, z up along the column;
* frame 1 turns with the base by -theta1 about z (the code's ``R0_1 = Rz^T``),
  so the tip is at ``[cos(theta1) x, -sin(theta1) x, z]`` (ERRATA 6);
* all arm points lie in the x-z plane of frame 1 ("planar coordinates"
  ``(x, z)``: x radial, z up);
* frame 2 sits on the column at height h; its x axis runs along the lower arm
  at the angle theta2 above the horizontal (theta2 > 0 raises the arm);
* frame 3 sits at the lower arm's tip ``[L1, 0, 0]`` in frame 2 (ERRATA 4); its
  x axis runs along the upper arm at theta3 relative to the lower arm;
* the actuator bodies 4 and 5 pivot at their lower attachment points, at the
  angles delta1 and delta2 above the horizontal (eqs. 3.1, 3.2).

A body-local point ``(bx, bz)`` of frame 2 lies at ``r2 + bx e2 + bz n2`` with
``e2 = (cos theta2, sin theta2)`` and ``n2 = (-sin theta2, cos theta2)``: the
code's ``R0_2 [bx; 0; bz]``.

The functions here take ``cos``/``sin`` of the joint angles and a ``sqrt``
function, so the same formulas serve numeric evaluation (``math``) and the
symbolic derivation in :mod:`crane_description.codegen.derivation`
(``sympy``): one source of truth for the geometry.

Units: m, rad.
"""

import math

#: Geometry keys of ``crane.geometry`` in ``crane.yaml`` (Table 3.2, A.1).
GEOMETRY_KEYS = ('h', 'L1', 'L2', 'a', 'b', 'c', 'u', 'r', 's', 'w', 'k', 'n', 'o', 'p',
                 'zcm1')


def _local(origin, cos_angle, sin_angle, bx, bz):
    """Return ``origin + bx e + bz n`` for the frame at angle (cos, sin) (planar)."""
    return (origin[0] + bx * cos_angle - bz * sin_angle,
            origin[1] + bx * sin_angle + bz * cos_angle)


def upper_actuator_vector_frame2(c3, s3, geom):
    """Return the upper actuator's vector in frame-2 planar coordinates.

    From its lower attachment ``r_a21 = [w, 0, -r]`` (frame 2, eq. 3.25) to its
    upper attachment ``r_a22 = [L1, 0, 0] + R_y(theta3) [c, 0, -s]``.  It depends
    on theta3 only, so the upper actuator length L2 does too.

    :param c3: cos(theta3).
    :param s3: sin(theta3).
    :param geom: mapping with the keys of :data:`GEOMETRY_KEYS` [m].
    :returns: (dx, dz) [m].
    """
    up_x = geom['L1'] + geom['c'] * c3 + geom['s'] * s3
    up_z = geom['c'] * s3 - geom['s'] * c3
    return (up_x - geom['w'], up_z + geom['r'])


def planar_points(c2, s2, c3, s3, geom, sqrt=math.sqrt):
    """Return every relevant point of the crane in planar frame-1 coordinates.

    Implements eqs. 3.6-3.9 (with ERRATA 4, 5), 3.21, 3.24 and 3.25 in the
    plane of the arms.  The actuator directions are the unit vectors between
    their attachment points; inside the joint range (ERRATA 13) their angles
    equal eqs. 3.1 and 3.2.

    :param c2: cos(theta2).
    :param s2: sin(theta2).
    :param c3: cos(theta3).
    :param s3: sin(theta3).
    :param geom: mapping with the keys of :data:`GEOMETRY_KEYS` [m].
    :param sqrt: square-root function (``math.sqrt`` or ``sympy.sqrt``).
    :returns: dict of name -> value; points are (x, z) tuples [m]:
        ``r2, r3, tip, cg1 .. cg5, a11, a12, a21, a22``; directions
        ``e2, e3, e4, e5`` as (cos, sin) of the body angle above the
        horizontal (lower arm, upper arm, lower and upper actuator);
        ``length_lower, length_upper`` actuator lengths [m].
    """
    c23 = c2 * c3 - s2 * s3
    s23 = s2 * c3 + c2 * s3
    r2 = (0, geom['h'])
    r3 = _local(r2, c2, s2, geom['L1'], 0)
    tip = _local(r3, c23, s23, geom['L2'], 0)
    cg1 = (0, geom['zcm1'])
    cg2 = _local(r2, c2, s2, geom['k'], 0)
    cg3 = _local(r3, c23, s23, geom['n'], 0)
    # Lower actuator (eq. 3.24): base point [a, 0, 0] to the lower-arm point [b, 0, -u].
    a11 = (geom['a'], 0)
    a12 = _local(r2, c2, s2, geom['b'], -geom['u'])
    dx1 = a12[0] - a11[0]
    dz1 = a12[1] - a11[1]
    length_lower = sqrt(dx1 * dx1 + dz1 * dz1)
    e4 = (dx1 / length_lower, dz1 / length_lower)
    cg4 = (a11[0] + geom['p'] * e4[0], a11[1] + geom['p'] * e4[1])
    # Upper actuator (eq. 3.25): lower-arm point [w, 0, -r] to upper-arm point [c, 0, -s].
    a21 = _local(r2, c2, s2, geom['w'], -geom['r'])
    a22 = _local(r3, c23, s23, geom['c'], -geom['s'])
    dx2_f2, dz2_f2 = upper_actuator_vector_frame2(c3, s3, geom)
    length_upper = sqrt(dx2_f2 * dx2_f2 + dz2_f2 * dz2_f2)
    e5_f2 = (dx2_f2 / length_upper, dz2_f2 / length_upper)
    e5 = (e5_f2[0] * c2 - e5_f2[1] * s2, e5_f2[0] * s2 + e5_f2[1] * c2)
    cg5 = (a21[0] + geom['o'] * e5[0], a21[1] + geom['o'] * e5[1])
    return {
        'r2': r2, 'r3': r3, 'tip': tip,
        'cg1': cg1, 'cg2': cg2, 'cg3': cg3, 'cg4': cg4, 'cg5': cg5,
        'a11': a11, 'a12': a12, 'a21': a21, 'a22': a22,
        'e2': (c2, s2), 'e3': (c23, s23), 'e4': e4, 'e5': e5,
        'length_lower': length_lower, 'length_upper': length_upper,
    }


def planar_to_inertial(point_xz, theta1):
    """Map a planar frame-1 point (x, z) to inertial coordinates (ERRATA 6).

    :returns: (x0, y0, z0) = (cos(theta1) x, -sin(theta1) x, z) [m].
    """
    x, z = point_xz
    return (math.cos(theta1) * x, -math.sin(theta1) * x, z)


def body_rotation(theta1, cos_pitch, sin_pitch):
    """Return the rotation (3x3 nested tuples) from a body frame to inertial axes.

    The code's ``R0_i = Rz(theta1)^T Ry(pitch)^T`` (ERRATA 6): body x along the
    body at ``pitch`` above the horizontal, body y along the joint axis.
    """
    c1 = math.cos(theta1)
    s1 = math.sin(theta1)
    # Rz^T = [[c1, s1, 0], [-s1, c1, 0], [0, 0, 1]]; Ry^T = [[c, 0, -s], [0, 1, 0], [s, 0, c]]
    return ((c1 * cos_pitch, s1, -c1 * sin_pitch),
            (-s1 * cos_pitch, c1, s1 * sin_pitch),
            (sin_pitch, 0.0, cos_pitch))


def actuator_angles_thesis(theta2, theta3, geom):
    """Return (delta1, delta2) by the printed eqs. 3.1 and 3.2 [rad].

    Valid only inside the fold lines of ERRATA 13 (q2 in (-61.1, 94.9) deg,
    q3 in (-138.1, 41.9) deg with the thesis geometry); used to check the
    geometric (atan2) angles of :func:`actuator_angles`.
    """
    h, a, b, u = geom['h'], geom['a'], geom['b'], geom['u']
    c, s, r, w, arm1 = geom['c'], geom['s'], geom['r'], geom['w'], geom['L1']
    num = h + math.sin(theta2) * b - math.cos(theta2) * u
    den = math.sqrt((math.cos(theta2) * b + math.sin(theta2) * u - a) ** 2 + num ** 2)
    delta1 = math.asin(num / den)
    c_prime = math.sqrt(c * c + s * s)
    v = math.sqrt(r * r + (arm1 - w) ** 2)
    mu2 = math.pi + theta3 - math.asin(s / c_prime) - math.asin(r / v)
    delta2 = (math.pi + theta2 + theta3 - math.asin(s / c_prime)
              - math.acos((math.cos(mu2) * v - c_prime)
                          / math.sqrt(v * v + c_prime * c_prime - 2 * v * c_prime
                                      * math.cos(mu2))))
    return delta1, delta2


def actuator_angles(theta2, theta3, geom):
    """Return (delta1, delta2), the actuator angles above the horizontal [rad].

    Geometric form (atan2 of the vector between the attachment points); equals
    eqs. 3.1/3.2 inside the joint range (ERRATA 13) and stays smooth outside.
    """
    pts = planar_points(math.cos(theta2), math.sin(theta2), math.cos(theta3),
                        math.sin(theta3), geom)
    return (math.atan2(pts['e4'][1], pts['e4'][0]), math.atan2(pts['e5'][1], pts['e5'][0]))
