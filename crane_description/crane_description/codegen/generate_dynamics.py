"""Generate ``_generated_dynamics.py``: closed-form crane dynamics with sympy + CSE.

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

Common subexpressions are shared with ``sympy.cse(..., optimizations='basic')`` (it
also pulls out negations and repeated factors).  Numbers print as float literals
(``2.0*x``: CPython's mixed int * float path is slower).

The hot functions (``forward_dynamics_*``, ``terms_*``, ``inertia_*``) are not
printed from the expressions above but from a *separated form* that equals them
(``check_separated`` compares the two at random points on every generation): every
quantity is a short combination, in cos q2, sin q2 and cos 2q2, sin 2q2, of a few
functions of q3 alone (bodies 2, 3, 5 in frame 2) and of q2 alone (body 4); those
are polynomials in the joint trigonometry and each actuator's unit vector e, turn
rate w and dw/dq, differentiated by the chain rule (e' = w n).  Exact Jacobians,
vertical gravity: 949 bytecode instructions (326 arithmetic) instead of 1395 (524)
for the direct form; 5.4 against 8.9 us per call on the 2026-12-23 host, best of
three interleaved rounds.  Parameter-only terms of a sum are hoisted into ``build``.

Parameters stay symbolic; ``build(p)`` in the generated module evaluates the
parameter-only subexpressions once and returns closures over them, so one
generated file serves every preset and parameter file.

Run ``python -m crane_description.codegen.generate_dynamics [OUTPUT]``; the
default output is ``crane_description/_generated_dynamics.py`` next to this
package.  The output is deterministic (test_codegen checks it byte for byte).
"""

import os
import sys

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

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


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1]


def _sub(u, v):
    return (u[0] - v[0], u[1] - v[1])


def _turn_rate(d, joint):
    """Return (dx dz' - dz dx') / |d|^2, the rate of the angle of vector d(q_joint)."""
    return (d[0] * d_dq(d[1], joint) - d[1] * d_dq(d[0], joint)) / _dot(d, d)


def derive():
    """Derive every q-dependent quantity symbolically; returns a dict of expressions."""
    pts = kinematics.planar_points(C2, S2, C3, S3, GEOM, sqrt=sp.sqrt)
    out = {}
    # Tip (3.21) and its planar Jacobian.
    tip_x, tip_z = pts['tip']
    out['kin'] = {'tip_x': tip_x, 'tip_z': tip_z}
    for j in (2, 3):
        out['kin']['dtip_x_%d' % j] = d_dq(tip_x, j)
        out['kin']['dtip_z_%d' % j] = d_dq(tip_z, j)
    # Actuator lengths and Q (gradient of the lengths).
    out['kin']['length_lower'] = pts['length_lower']
    out['kin']['length_upper'] = pts['length_upper']
    out['kin']['dlength_lower_2'] = d_dq(pts['length_lower'], 2)
    out['kin']['dlength_upper_3'] = d_dq(pts['length_upper'], 3)
    # First mass moment in planar coordinates (bodies 2-5; body 1 is on the axis).
    cgs = [pts['cg%d' % i] for i in range(1, 6)]
    s0x = sum(MASS[i] * cgs[i][0] for i in range(1, 5))
    s0z = sum(MASS[i] * cgs[i][1] for i in range(5))
    out['kin']['s0x'] = s0x
    out['kin']['s0z'] = s0z
    for j in (2, 3):
        out['kin']['ds0x_%d' % j] = d_dq(s0x, j)
        out['kin']['ds0z_%d' % j] = d_dq(s0z, j)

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
    rel2_cg2 = _sub(p2['cg2'], p2['r2'])
    rel2_cg3, rel3_cg3 = _sub(p2['cg3'], p2['r2']), _sub(p2['cg3'], p2['r3'])
    rel2_cg5, rel3_cg5 = _sub(p2['cg5'], p2['r2']), _sub(p2['cg5'], p2['r3'])
    # Arms (bodies 2, 3): rigid rotations about joints 2 and 3 (eqs. 3.11b, c).
    arm22 = m2_ * _dot(rel2_cg2, rel2_cg2) + iy2 + m3_ * _dot(rel2_cg3, rel2_cg3) + iy3
    arm23 = m3_ * _dot(rel2_cg3, rel3_cg3) + iy3
    arm33 = m3_ * _dot(rel3_cg3, rel3_cg3) + iy3
    # Lower actuator pitch rate delta1'(q2) = (dx dz' - dz dx') / |d|^2.
    d1 = _sub(pts['a12'], pts['a11'])
    delta1_rate = _turn_rate(d1, 2)
    # Upper actuator angle in frame 2, psi(q3); delta2 = q2 + psi.
    d2 = kinematics.upper_actuator_vector_frame2(C3, S3, GEOM)
    psi_rate = _turn_rate(d2, 3)
    e5 = p2['e5']
    o_ = GEOM['o']
    rel2_cg4 = _sub(pts['cg4'], pts['r2'])
    variants = {
        # Exact (ERRATA 7): body 4 turns about its fixed pivot a11 at delta1';
        # body 5's pivot a21 moves with the lower arm and it turns at 1 + psi' q3dot.
        'exact': {
            'd22_q2': (m4_ * GEOM['p'] ** 2 + iy4) * delta1_rate ** 2,
            'd22_q3': arm22 + m5_ * _dot(rel2_cg5, rel2_cg5) + iy5,
            'd23': arm23 + psi_rate * (m5_ * o_ * _dot(rel2_cg5, e5) + iy5),
            'd33': arm33 + psi_rate ** 2 * (m5_ * o_ ** 2 + iy5),
        },
        # Welded (the code's J4, J5): body 4 rigid with the lower arm, body 5
        # rigid with the upper arm.
        'welded': {
            'd22_q2': m4_ * _dot(rel2_cg4, rel2_cg4) + iy4,
            'd22_q3': arm22 + m5_ * _dot(rel2_cg5, rel2_cg5) + iy5,
            'd23': arm23 + m5_ * _dot(rel2_cg5, rel3_cg5) + iy5,
            'd33': arm33 + m5_ * _dot(rel3_cg5, rel3_cg5) + iy5,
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


# ---------------------------------------------------------------------------
# Separated form of the hot functions (forward dynamics, terms, inertia).
#
# Bodies 2, 3 and 5 move rigidly with frame 2 apart from their own q3
# dependence, and body 4 depends on q2 only.  With (xi_i, zeta_i)(q3) the CoM
# of body i in frame 2 (relative to joint 2) and psi_i(q3) its pitch relative
# to the lower arm, the planar x of the CoM is c2 xi - s2 zeta and the pitch is
# q2 + psi.  Then, with C = cos 2q2 and S = sin 2q2,
#
#   sum_i m_i x_i^2 + Ix_i sin^2(phi_i) + Iz_i cos^2(phi_i)
#       = alpha(q3) + C beta(q3) - S gamma(q3),
#   alpha = sum m (xi^2 + zeta^2)/2 + (Ix + Iz)/2,
#   beta = sum m (xi^2 - zeta^2)/2 + (Iz - Ix)/2 cos 2psi,
#   gamma = sum m xi zeta + (Iz - Ix)/2 sin 2psi,
#
# and the first mass moment is S0 = (c2 X - s2 Z, h M + s2 X + c2 Z) with
# X = sum m xi, Z = sum m zeta, plus body 4's own terms in q2.  The arm block
# already splits into q2-only and q3-only parts (``derive``).  So every hot
# quantity is a small expression in c2, s2 of a few functions of q3 and a few
# of q2: one CSE block per joint and a short combination, and the derivatives
# follow by the chain rule on the combination.  ``check_separated`` compares
# the result with the direct expressions of ``derive`` at random points.

#: Functions of q3 only (frame 2) and of q2 only (lower actuator); the
#: combination refers to them by these symbols, their derivatives by NAME_3 / NAME_2.
Q3_NAMES = ('alpha', 'beta', 'gamma', 'mxi', 'mzeta', 'tipx2', 'tipz2', 'd22b', 'd23',
            'd33', 'dlength_upper_3')
Q2_NAMES = ('f4', 'x4', 'z4', 'd22a', 'dlength_lower_2')
COS2, SIN2 = sp.symbols('cos2q2 sin2q2', real=True)


#: Intermediate symbols of the two actuators: unit vector (ex, ez) of the
#: actuator, its turn rate w = d(angle)/dq, wd = dw/dq and its length gradient
#: dl = dL/dq (Q of eq. 3.27, ERRATA 13); upper actuator in q3, lower in q2.
EX5, EZ5, W5, WD5, DL5 = sp.symbols('ex5 ez5 w5 wd5 dl5', real=True)
EX4, EZ4, W4, WD4, DL4 = sp.symbols('ex4 ez4 w4 wd4 dl4', real=True)


def _chain(expr, rules):
    """Differentiate ``expr`` by the chain rule over ``rules`` (symbol -> its derivative)."""
    return sum((sp.diff(expr, s) * ds for s, ds in rules.items()), sp.Integer(0))


def separated_parts(variant):
    """Return (pre3, q3, pre2, q2) of the separated form.

    ``pre3`` / ``pre2``: the actuator intermediates (``ex5, ez5, w5, wd5`` of the
    upper actuator in frame 2, functions of q3; ``ex4, ez4, w4, wd4`` of the lower
    one, functions of q2) as expressions of the joint trigonometry.  ``q3`` / ``q2``:
    the parts named in Q3_NAMES / Q2_NAMES and their derivatives NAME_3 / NAME_2, as
    polynomials in the trigonometry and the intermediates (e' = w n for a unit
    vector turning at w, so the chain rule keeps them polynomial).
    """
    m2, m3, m4, m5 = MASS[1:]
    (ix2, iy2, iz2), (ix3, iy3, iz3), (ix4, iy4, iz4), (ix5, iy5, iz5) = INERTIA[1:]
    geom = GEOM
    # Upper actuator in frame 2 (q3 only) and lower actuator in frame 1 (q2 only).
    d5 = kinematics.upper_actuator_vector_frame2(C3, S3, geom)
    pts = kinematics.planar_points(C2, S2, C3, S3, geom, sqrt=sp.sqrt)
    d4 = (pts['a12'][0] - pts['a11'][0], pts['a12'][1] - pts['a11'][1])
    pre3, pre2 = {}, {}
    actuators = ((pre3, d5, (EX5, EZ5, W5, WD5, DL5), 3),
                 (pre2, d4, (EX4, EZ4, W4, WD4, DL4), 2))
    for pre, d, (ex, ez, w, wd, dl), joint in actuators:
        # psi' = (d x d') / |d|^2 and psi'' = (d x d'' - 2 psi' d . d') / |d|^2
        length2 = d[0] ** 2 + d[1] ** 2
        rate = _turn_rate(d, joint)
        dd = (d_dq(d[0], joint), d_dq(d[1], joint))
        ddd = (d_dq(dd[0], joint), d_dq(dd[1], joint))
        pre[ex] = d[0] / sp.sqrt(length2)
        pre[ez] = d[1] / sp.sqrt(length2)
        pre[w] = rate
        along = d[0] * dd[0] + d[1] * dd[1]
        pre[wd] = (d[0] * ddd[1] - d[1] * ddd[0] - 2 * rate * along) / length2
        # dL/dq = d . d' / |d| (virtual work of the axial force, ERRATA 13)
        pre[dl] = along / sp.sqrt(length2)
    rules3 = {C3: -S3, S3: C3, EX5: -W5 * EZ5, EZ5: W5 * EX5, W5: WD5}
    rules2 = {C2: -S2, S2: C2, EX4: -W4 * EZ4, EZ4: W4 * EX4, W4: WD4}

    # Frame 2, relative to joint 2: CoMs of bodies 2, 3, 5 and joint 3 (App. A.1).
    o = geom['o']
    joint3 = (geom['L1'], sp.Integer(0))
    rel = {2: (geom['k'], sp.Integer(0)),
           3: (geom['L1'] + geom['n'] * C3, geom['n'] * S3),
           5: (geom['w'] + o * EX5, -geom['r'] + o * EZ5)}
    pitch = {2: (sp.Integer(1), sp.Integer(0)), 3: (C3, S3), 5: (EX5, EZ5)}
    alpha = beta = gamma = mxi = mzeta = sp.Integer(0)
    for i in (2, 3, 5):
        mass = MASS[i - 1]
        ix, iz = INERTIA[i - 1][0], INERTIA[i - 1][2]
        xi, zeta = rel[i]
        cos_p, sin_p = pitch[i]
        alpha += mass * (xi ** 2 + zeta ** 2) / 2 + (ix + iz) / 2
        beta += mass * (xi ** 2 - zeta ** 2) / 2 + (iz - ix) / 2 * (cos_p ** 2 - sin_p ** 2)
        gamma += mass * xi * zeta + (iz - ix) * cos_p * sin_p
        mxi += mass * xi
        mzeta += mass * zeta
    rel3 = {i: (rel[i][0] - joint3[0], rel[i][1] - joint3[1]) for i in (3, 5)}
    arm22 = m2 * _dot(rel[2], rel[2]) + iy2 + m3 * _dot(rel[3], rel[3]) + iy3
    arm23 = m3 * _dot(rel[3], rel3[3]) + iy3
    arm33 = m3 * _dot(rel3[3], rel3[3]) + iy3
    d22b = arm22 + m5 * _dot(rel[5], rel[5]) + iy5
    if variant == 'exact':
        # Body 5 turns at psi' = w5 about its pivot on the lower arm (ERRATA 7).
        d23 = arm23 + W5 * (m5 * o * _dot(rel[5], (EX5, EZ5)) + iy5)
        d33 = arm33 + W5 ** 2 * (m5 * o ** 2 + iy5)
        d22a = (m4 * geom['p'] ** 2 + iy4) * W4 ** 2
    else:
        d23 = arm23 + m5 * _dot(rel[5], rel3[5]) + iy5
        d33 = arm33 + m5 * _dot(rel3[5], rel3[5]) + iy5
        cg4_rel2 = (geom['a'] + geom['p'] * EX4, geom['p'] * EZ4 - geom['h'])
        d22a = m4 * _dot(cg4_rel2, cg4_rel2) + iy4
    q3 = {'alpha': alpha, 'beta': beta, 'gamma': gamma, 'mxi': mxi, 'mzeta': mzeta,
          'tipx2': geom['L1'] + geom['L2'] * C3, 'tipz2': geom['L2'] * S3,
          'd22b': d22b, 'd23': d23, 'd33': d33,
          'dlength_upper_3': DL5}
    # Lower actuator body 4 (frame 1): CoM a11 + p e4, pitch delta1.
    x4, z4 = geom['a'] + geom['p'] * EX4, geom['p'] * EZ4
    q2 = {'f4': m4 * x4 ** 2 + ix4 * EZ4 ** 2 + iz4 * EX4 ** 2, 'x4': x4, 'z4': z4,
          'd22a': d22a,
          'dlength_lower_2': DL4}
    # Derivatives of every part but the actuator lengths' gradients (not needed).
    for name, expr in list(q3.items()):
        if name != 'dlength_upper_3':
            q3[name + '_3'] = _chain(expr, rules3)
    for name, expr in list(q2.items()):
        if name != 'dlength_lower_2':
            q2[name + '_2'] = _chain(expr, rules2)
    return pre3, q3, pre2, q2


def separated_combination():
    """Return the hot quantities as expressions of c2, s2, cos 2q2, sin 2q2 and the parts."""
    sym = {name: sp.Symbol(name, real=True) for name in Q3_NAMES + Q2_NAMES}
    dsym = {name: sp.Symbol(name + '_3', real=True) for name in Q3_NAMES}
    dsym.update({name: sp.Symbol(name + '_2', real=True) for name in Q2_NAMES})
    m1, m2, m3, m4, m5 = MASS
    base = {
        'd11': INERTIA[0][2] + sym['alpha'] + COS2 * sym['beta'] - SIN2 * sym['gamma']
        + sym['f4'],
        'd22': sym['d22a'] + sym['d22b'], 'd23': sym['d23'], 'd33': sym['d33'],
        's0x': C2 * sym['mxi'] - S2 * sym['mzeta'] + m4 * sym['x4'],
        's0z': (m1 * GEOM['zcm1'] + (m2 + m3 + m5) * GEOM['h'] + S2 * sym['mxi']
                + C2 * sym['mzeta'] + m4 * sym['z4']),
        'tip_x': C2 * sym['tipx2'] - S2 * sym['tipz2'],
        'tip_z': GEOM['h'] + S2 * sym['tipx2'] + C2 * sym['tipz2'],
        'dlength_lower_2': sym['dlength_lower_2'],
        'dlength_upper_3': sym['dlength_upper_3'],
    }

    rules = {2: {C2: -S2, S2: C2, COS2: -2 * SIN2, SIN2: 2 * COS2},
             3: {sym[n]: dsym[n] for n in Q3_NAMES}}
    rules[2].update({sym[n]: dsym[n] for n in Q2_NAMES})
    combined = dict(base)
    for name in ('d11', 'd22', 'd23', 'd33', 'tip_x', 'tip_z', 's0x', 's0z'):
        # d11 -> d11_2, d11_3; tip_x -> dtip_x_2, dtip_x_3 (the KIN_NAMES)
        stem = name if name.startswith('d') else 'd' + name
        for joint in (2, 3):
            combined['%s_%d' % (stem, joint)] = _chain(base[name], rules[joint])
    return combined


def check_separated(derived, variant, names, samples=5):
    """Raise AssertionError unless the separated form equals ``derive`` at random points.

    Floats at random parameters and angles; a wrong formula is off by O(1), rounding
    by ~1e-15 relative.
    """
    import math
    import random
    rng = random.Random(20261223)
    pre3, q3, pre2, q2 = separated_parts(variant)
    q3 = {n: e.xreplace(pre3) for n, e in q3.items()}
    q2 = {n: e.xreplace(pre2) for n, e in q2.items()}
    combined = separated_combination()
    direct = dict(derived['kin'])
    direct.update(derived[variant])
    params = list(GEOM.values()) + list(MASS) + [i for row in INERTIA for i in row]
    angles = [C2, S2, C3, S3]
    part_syms = [sp.Symbol(n, real=True) for n in list(q3) + list(q2)]
    part_fn = sp.lambdify(params + angles, [q3[n] for n in q3] + [q2[n] for n in q2], 'math')
    comb_fn = sp.lambdify(params + angles + [COS2, SIN2] + part_syms,
                          [combined[n] for n in names], 'math')
    direct_fn = sp.lambdify(params + angles, [direct[n] for n in names], 'math')
    for _ in range(samples):
        values = [rng.uniform(0.2, 1.5) for _ in params]
        t2, t3 = rng.uniform(-1.0, 1.5), rng.uniform(-2.0, 0.5)
        trig = [math.cos(t2), math.sin(t2), math.cos(t3), math.sin(t3)]
        parts = part_fn(*values, *trig)
        got = comb_fn(*values, *trig, math.cos(2 * t2), math.sin(2 * t2), *parts)
        want = direct_fn(*values, *trig)
        for name, a, b in zip(names, got, want):
            assert abs(a - b) <= 1e-9 * (1.0 + abs(b)), (variant, name, a, b)


class _Printer(PythonCodePrinter):
    """Python printer for float-only hot code: x*x instead of x**2, bare sqrt."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.base, expr.exp
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE['Mul'] + 1)
        # Every result is parenthesised: the Mul printer puts powers into
        # denominators ('a/x**2' must not become 'a/x*x').
        if exp == 2:
            return '(%s*%s)' % (b, b)
        if exp == 3:
            return '(%s*%s*%s)' % (b, b, b)
        if exp == -1:
            return '(1/%s)' % b
        if exp == -2:
            return '(1/(%s*%s))' % (b, b)
        if exp == sp.Rational(1, 2):
            return 'sqrt(%s)' % self._print(base)
        if exp == -sp.Rational(1, 2):
            return '(1/sqrt(%s))' % self._print(base)
        if exp == sp.Rational(3, 2):
            return '(%s*sqrt(%s))' % (b, self._print(base))
        if exp == -sp.Rational(3, 2):
            return '(1/(%s*sqrt(%s)))' % (b, self._print(base))
        return super()._print_Pow(expr, rational)

    def _print_Integer(self, expr):
        # float literals: int * float takes CPython's slower mixed-type path
        return repr(float(expr))

    def _print_Rational(self, expr):
        return repr(float(expr))

    def _print_Float(self, expr):
        return repr(float(expr))


_PRINTER = _Printer({'fully_qualified_modules': False, 'standard': 'python3'})


def _code(expr):
    return _PRINTER.doprint(expr)


def _split_cse(names, exprs, prefix, q_symbols=frozenset((C2, S2, C3, S3)),
               hoist_sums=False):
    """CSE ``exprs``; split replacements into parameter-only and q-dependent ones.

    ``q_symbols`` are the symbols that vary from call to call (default: the joint
    trigonometry); replacements free of them are hoisted into ``build``.  With
    ``hoist_sums`` the parameter-only terms of a sum are hoisted too, as one constant.
    """
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), order='canonical',
                                   optimizations='basic')
    depends = {}
    hoisted, local = [], []
    for sym, expr in replacements:
        dep = any(s in q_symbols or depends.get(s, False) for s in expr.free_symbols)
        depends[sym] = dep
        (local if dep else hoisted).append((sym, expr))
    outputs = list(zip(names, reduced))
    if hoist_sums:
        # Parameter-only terms of a sum (``0.5*I2x + ... + x``) become one hoisted constant.
        constants = sp.numbered_symbols(prefix + 'k')

        def varies(term):
            return any(s in q_symbols or depends.get(s, False) for s in term.free_symbols)

        def hoist(expr):
            if not isinstance(expr, sp.Add):
                return expr
            fixed = [term for term in expr.args if not varies(term)]
            if not fixed or (len(fixed) == 1 and (fixed[0].is_Symbol or fixed[0].is_Number)):
                return expr
            sym = next(constants)
            hoisted.append((sym, sp.Add(*fixed)))
            return sp.Add(*[term for term in expr.args if varies(term)]) + sym

        local = [(sym, hoist(expr)) for sym, expr in local]
        outputs = [(name, hoist(expr)) for name, expr in outputs]
    return hoisted, local, outputs


def _emit_lines(pairs, indent):
    return ['%s%s = %s' % (indent, sym, _code(expr)) for sym, expr in pairs]


def _block(exprs_by_name, prefix):
    names = list(exprs_by_name)
    return _split_cse(names, [exprs_by_name[n] for n in names], prefix)


def _separated_body(parts, combined, names, prefix):
    """Return (hoisted lines, body lines) computing ``names`` by the separated form.

    ``parts`` is ``separated_parts(variant)``, ``combined`` ``separated_combination()``.
    Three CSE blocks: the functions of q3, the functions of q2, and their
    combination; only the parts the names need are computed.  ``generate_source``
    checks the form (``check_separated``).
    """
    pre3, q3, pre2, q2 = parts
    wanted = {n: combined[n] for n in names}
    used = set()
    for expr in wanted.values():
        used |= {str(s) for s in expr.free_symbols}
    hoisted, body = [], []
    for joint, pre, parts in ((3, pre3, q3), (2, pre2, q2)):
        trig = (C3, S3) if joint == 3 else (C2, S2)
        body += ['        c%d = cos(q%d)' % (joint, joint),
                 '        s%d = sin(q%d)' % (joint, joint)]
        block = {n: e for n, e in parts.items() if n in used}
        needed = set().union(*(e.free_symbols for e in block.values())) & set(pre)
        # intermediates first (only those the parts use), then the parts
        inter = {str(s): pre[s] for s in pre if s in needed}
        h, local, outputs = _split_cse(list(inter), list(inter.values()),
                                       '%s%dx' % (prefix, joint), frozenset(trig))
        hoisted += _emit_lines(h, '    ')
        body += _emit_lines(local, '        ')
        body += ['        %s = %s' % (n, _code(e)) for n, e in outputs]
        h, local, outputs = _split_cse(list(block), list(block.values()),
                                       '%s%d' % (prefix, joint), frozenset(trig) | set(pre),
                                       hoist_sums=True)
        hoisted += _emit_lines(h, '    ')
        body += _emit_lines(local, '        ')
        body += ['        %s = %s' % (n, _code(e)) for n, e in outputs]
    if 'cos2q2' in used:
        body.append('        cos2q2 = c2*c2 - s2*s2')
    if 'sin2q2' in used:
        body.append('        sin2q2 = 2.0*c2*s2')
    varying = {C2, S2, COS2, SIN2} | {sp.Symbol(n, real=True) for n in list(q3) + list(q2)}
    h, local, outputs = _split_cse(list(wanted), list(wanted.values()), prefix + 'c', varying,
                                   hoist_sums=True)
    hoisted += _emit_lines(h, '    ')
    body += _emit_lines(local, '        ')
    for name, expr in outputs:
        if expr != sp.Symbol(name, real=True):
            body.append('        %s = %s' % (name, _code(expr)))
    return hoisted, body


KIN_NAMES = ('tip_x', 'tip_z', 'dtip_x_2', 'dtip_x_3', 'dtip_z_2', 'dtip_z_3',
             'length_lower', 'length_upper', 'dlength_lower_2', 'dlength_upper_3',
             's0x', 's0z', 'ds0x_2', 'ds0x_3', 'ds0z_2', 'ds0z_3')
INERTIA_NAMES = ('d11', 'd22', 'd23', 'd33', 'd11_2', 'd22_2', 'd23_2', 'd33_2',
                 'd11_3', 'd22_3', 'd23_3', 'd33_3')
# Quantities the forward dynamics and dynamics terms need from the kinematics,
# for vertical gravity and for a general gravity vector.
DYN_KIN_NAMES = {
    'vertical': ('dtip_z_2', 'dtip_z_3', 'dlength_lower_2', 'dlength_upper_3', 'ds0z_2',
                 'ds0z_3'),
    'general': ('dtip_x_2', 'dtip_x_3', 'dtip_z_2', 'dtip_z_3', 'tip_x',
                'dlength_lower_2', 'dlength_upper_3', 's0x', 'ds0x_2', 'ds0x_3',
                'ds0z_2', 'ds0z_3'),
}
# dD23/dq2 = dD33/dq2 = 0 structurally (bodies 2, 3, 5 are invariant under q2).
DYN_INERTIA_NAMES = tuple(n for n in INERTIA_NAMES if n not in ('d23_2', 'd33_2'))

_DYNAMICS_TAIL = '''\
        # Coriolis vector, standard Christoffel symbols (ERRATA 9); dD/dq1 = 0.
        dd11 = d11_2*dq2 + d11_3*dq3
        dd22 = d22_2*dq2 + d22_3*dq3
        dd23 = d23_3*dq3
        dd33 = d33_3*dq3
        w1 = dq1*dq1
        cq1 = dd11*dq1
        cq2 = dd22*dq2 + dd23*dq3 - 0.5*(d11_2*w1 + d22_2*dq2*dq2)
        cq3 = (dd23*dq2 + dd33*dq3
               - 0.5*(d11_3*w1 + d22_3*dq2*dq2 + 2.0*d23_3*dq2*dq3 + d33_3*dq3*dq3))
'''

_GRAVITY_VERTICAL = '''\
        # Gravity (ERRATA 10) and load (3.22) for gravity (0, 0, gz) in base axes.
        g1 = 0.0
        g2 = -gz*ds0z_2
        g3 = -gz*ds0z_3
        tl1 = 0.0
        tl2 = load_mass*gz*dtip_z_2
        tl3 = load_mass*gz*dtip_z_3
'''

_GRAVITY_GENERAL = '''\
        # Gravity (ERRATA 10) and load (3.22) for gravity (gx, gy, gz) in base axes;
        # S = (c1 s0x, -s1 s0x, s0z), tip = (c1 tip_x, -s1 tip_x, tip_z) (ERRATA 6).
        c1 = cos(q1)
        s1 = sin(q1)
        hx = gx*c1 - gy*s1
        hy = gx*s1 + gy*c1
        g1 = s0x*hy
        g2 = -hx*ds0x_2 - gz*ds0z_2
        g3 = -hx*ds0x_3 - gz*ds0z_3
        tl1 = -load_mass*tip_x*hy
        tl2 = load_mass*(hx*dtip_x_2 + gz*dtip_z_2)
        tl3 = load_mass*(hx*dtip_x_3 + gz*dtip_z_3)
'''

_SOLVE = '''\
        # D qdd = tau_L + Q u - C qdot - G; base row decoupled, 2x2 arm block.
        r1 = u1 + tl1 - cq1 - g1
        r2 = dlength_lower_2*u2 + tl2 - cq2 - g2
        r3 = dlength_upper_3*u3 + tl3 - cq3 - g3
        inv_det = 1.0/(d22*d33 - d23*d23)
        return (r1/d11, (d33*r2 - d23*r3)*inv_det, (d22*r3 - d23*r2)*inv_det)
'''


def generate_source():
    """Return the text of ``_generated_dynamics.py``."""
    derived = derive()
    kin = derived['kin']
    lines = [
        '"""Closed-form crane dynamics: GENERATED, do not edit.',
        '',
        'Generated by ``python -m crane_description.codegen.generate_dynamics`` (sympy)',
        'from :mod:`crane_description.kinematics`; see the generator for the derivation.',
        '``build(params)`` takes a mapping with the parameter names of ``PARAMETER_NAMES``',
        'plus ``gx``, ``gy``, ``gz`` (gravity in base axes, m/s^2) and returns a dict of',
        'scalar functions (floats in, tuples of floats out).',
        '"""',
        '',
        '# flake8: noqa',
        'from math import cos, sin, sqrt',
        '',
        'PARAMETER_NAMES = %r' % (tuple(PARAMETER_NAMES),),
        'KINEMATICS_NAMES = %r' % (KIN_NAMES,),
        'INERTIA_NAMES = %r' % (INERTIA_NAMES,),
        '',
        '',
        'def build(params):',
        '    """Return the dict of scalar model functions for parameters ``p``."""',
    ]
    for name in PARAMETER_NAMES:
        lines.append('    %s = float(params[%r])' % (name, name))
    lines += ['    %s = float(params[%r])' % (name, name) for name in ('gx', 'gy', 'gz')]
    lines.append('')

    functions = []
    # Kinematics.
    hoisted, local, outputs = _block({n: kin[n] for n in KIN_NAMES}, 'kn')
    lines += _emit_lines(hoisted, '    ')
    lines += ['', '    def kinematics(q2, q3):',
              '        """Return %s (planar frame 1, eqs. 3.21, 3.24-3.25)."""'
              % ', '.join(KIN_NAMES),
              '        c2 = cos(q2)', '        s2 = sin(q2)', '        c3 = cos(q3)',
              '        s3 = sin(q3)']
    lines += _emit_lines(local, '        ')
    lines.append('        return (%s,)' % ', '.join(_code(e) for _, e in outputs))
    lines.append('')
    functions.append('kinematics')

    combined = separated_combination()
    for variant in ('exact', 'welded'):
        prefix = 'e' if variant == 'exact' else 'w'
        parts = separated_parts(variant)
        # every quantity the separated functions print, against the direct derivation
        check_separated(derived, variant, sorted(set(INERTIA_NAMES).union(
            *DYN_KIN_NAMES.values())))
        # The same separated form as the dynamics below (the same floats).
        hoisted, body = _separated_body(parts, combined, INERTIA_NAMES, prefix + 'i')
        lines += hoisted
        lines += ['', '    def inertia_%s(q2, q3):' % variant,
                  '        """Return %s (%s actuator Jacobians, ERRATA 7)."""'
                  % (', '.join(INERTIA_NAMES), variant)]
        lines += body
        lines.append('        return (%s,)' % ', '.join(INERTIA_NAMES))
        lines.append('')
        functions.append('inertia_%s' % variant)

        for gravity, tail in (('vertical', _GRAVITY_VERTICAL), ('general', _GRAVITY_GENERAL)):
            # Separated form: functions of q3, of q2, and their combination.
            hoisted, body = _separated_body(parts, combined,
                                            DYN_INERTIA_NAMES + DYN_KIN_NAMES[gravity],
                                            prefix + gravity[0])
            lines += hoisted
            lines += ['', '    def forward_dynamics_%s_%s(q1, q2, q3, dq1, dq2, dq3, u1, u2, u3, '
                      'load_mass):' % (variant, gravity),
                      '        """Return (ddq1, ddq2, ddq3) [rad/s^2] '
                      '(eq. 3.19 with 3.22, 3.27)."""']
            lines += body
            lines += _DYNAMICS_TAIL.rstrip('\n').split('\n')
            lines += tail.rstrip('\n').split('\n')
            lines += _SOLVE.rstrip('\n').split('\n')
            functions.append('forward_dynamics_%s_%s' % (variant, gravity))
            lines += ['', '    def terms_%s_%s(q1, q2, q3, dq1, dq2, dq3, load_mass):'
                      % (variant, gravity),
                      '        """Return (d11, d22, d23, d33, cq1, cq2, cq3, g1, g2, g3, '
                      'tl1, tl2, tl3, q22, q33)."""']
            lines += body
            lines += _DYNAMICS_TAIL.rstrip('\n').split('\n')
            lines += tail.rstrip('\n').split('\n')
            lines += ['        return (d11, d22, d23, d33, cq1, cq2, cq3, g1, g2, g3, tl1, tl2, '
                      'tl3, dlength_lower_2, dlength_upper_3)']
            functions.append('terms_%s_%s' % (variant, gravity))
        lines.append('')
    lines.append('    return {%s}' % ', '.join('%r: %s' % (f, f) for f in functions))
    return '\n'.join(lines) + '\n'


def default_output_path():
    """Return the path of the committed generated module."""
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        '_generated_dynamics.py')


def main(argv=None):
    """Write the generated module (to argv[0] or the default path)."""
    argv = sys.argv[1:] if argv is None else argv
    path = argv[0] if argv else default_output_path()
    source = generate_source()
    with open(path, 'w') as stream:
        stream.write(source)
    print('wrote %s (%d lines)' % (path, source.count('\n')))
    return 0


if __name__ == '__main__':
    sys.exit(main())
