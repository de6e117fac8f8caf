"""Separated form of the hot functions (forward dynamics, terms, inertia).

Bodies 2, 3 and 5 move rigidly with frame 2 apart from their own q3
dependence, and body 4 depends on q2 only.  With (xi_i, zeta_i)(q3) the CoM
of body i in frame 2 (relative to joint 2) and psi_i(q3) its pitch relative
to the lower arm, the planar x of the CoM is c2 xi - s2 zeta and the pitch is
q2 + psi.  Then, with C = cos 2q2 and S = sin 2q2::

  sum_i m_i x_i^2 + Ix_i sin^2(phi_i) + Iz_i cos^2(phi_i)
      = alpha(q3) + C beta(q3) - S gamma(q3),
  alpha = sum m (xi^2 + zeta^2)/2 + (Ix + Iz)/2,
  beta = sum m (xi^2 - zeta^2)/2 + (Iz - Ix)/2 cos 2psi,
  gamma = sum m xi zeta + (Iz - Ix)/2 sin 2psi,

and the first mass moment is S0 = (c2 X - s2 Z, h M + s2 X + c2 Z) with
X = sum m xi, Z = sum m zeta, plus body 4's own terms in q2.  The arm block
already splits into q2-only and q3-only parts (``derivation.derive``).  So every
hot quantity is a small expression in c2, s2 of a few functions of q3 and a few
of q2: one CSE block per joint and a short combination, and the derivatives
follow by the chain rule on the combination.  Those functions are polynomials in
the joint trigonometry and each actuator's unit vector e, turn rate w and dw/dq,
differentiated by the chain rule (e' = w n).  :func:`check_separated` compares the
result with the direct expressions of :func:`~.derivation.derive` at random points.
"""

import sympy as sp

from crane_description import kinematics
from crane_description.codegen.derivation import (C2, C3, d_dq, GEOM, INERTIA, MASS,
                                                  planar_dot, S2, S3, turn_rate)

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


def actuator_intermediates():
    """Return (pre3, pre2): the actuator intermediates as expressions of the trigonometry.

    ``pre3``: ``ex5, ez5, w5, wd5, dl5`` of the upper actuator in frame 2 (functions
    of q3); ``pre2``: ``ex4, ez4, w4, wd4, dl4`` of the lower one (functions of q2).
    """
    # Upper actuator in frame 2 (q3 only) and lower actuator in frame 1 (q2 only).
    d5 = kinematics.upper_actuator_vector_frame2(C3, S3, GEOM)
    pts = kinematics.planar_points(C2, S2, C3, S3, GEOM, sqrt=sp.sqrt)
    d4 = (pts['a12'][0] - pts['a11'][0], pts['a12'][1] - pts['a11'][1])
    pre3, pre2 = {}, {}
    actuators = ((pre3, d5, (EX5, EZ5, W5, WD5, DL5), 3),
                 (pre2, d4, (EX4, EZ4, W4, WD4, DL4), 2))
    for pre, d, (ex, ez, w, wd, dl), joint in actuators:
        # psi' = (d x d') / |d|^2 and psi'' = (d x d'' - 2 psi' d . d') / |d|^2
        length2 = d[0] ** 2 + d[1] ** 2
        rate = turn_rate(d, joint)
        dd = (d_dq(d[0], joint), d_dq(d[1], joint))
        ddd = (d_dq(dd[0], joint), d_dq(dd[1], joint))
        pre[ex] = d[0] / sp.sqrt(length2)
        pre[ez] = d[1] / sp.sqrt(length2)
        pre[w] = rate
        along = d[0] * dd[0] + d[1] * dd[1]
        pre[wd] = (d[0] * ddd[1] - d[1] * ddd[0] - 2 * rate * along) / length2
        # dL/dq = d . d' / |d| (virtual work of the axial force, ERRATA 13)
        pre[dl] = along / sp.sqrt(length2)
    return pre3, pre2


def separated_parts(variant):
    """Return (pre3, q3, pre2, q2) of the separated form.

    ``pre3`` / ``pre2``: the actuator intermediates (:func:`actuator_intermediates`).
    ``q3`` / ``q2``: the parts named in Q3_NAMES / Q2_NAMES and their derivatives
    NAME_3 / NAME_2, as polynomials in the trigonometry and the intermediates (e' = w n
    for a unit vector turning at w, so the chain rule keeps them polynomial).
    """
    m2, m3, m4, m5 = MASS[1:]
    (ix2, iy2, iz2), (ix3, iy3, iz3), (ix4, iy4, iz4), (ix5, iy5, iz5) = INERTIA[1:]
    geom = GEOM
    pre3, pre2 = actuator_intermediates()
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
    arm22 = m2 * planar_dot(rel[2], rel[2]) + iy2 + m3 * planar_dot(rel[3], rel[3]) + iy3
    arm23 = m3 * planar_dot(rel[3], rel3[3]) + iy3
    arm33 = m3 * planar_dot(rel3[3], rel3[3]) + iy3
    d22b = arm22 + m5 * planar_dot(rel[5], rel[5]) + iy5
    if variant == 'exact':
        # Body 5 turns at psi' = w5 about its pivot on the lower arm (ERRATA 7).
        d23 = arm23 + W5 * (m5 * o * planar_dot(rel[5], (EX5, EZ5)) + iy5)
        d33 = arm33 + W5 ** 2 * (m5 * o ** 2 + iy5)
        d22a = (m4 * geom['p'] ** 2 + iy4) * W4 ** 2
    else:
        d23 = arm23 + m5 * planar_dot(rel[5], rel3[5]) + iy5
        d33 = arm33 + m5 * planar_dot(rel3[5], rel3[5]) + iy5
        cg4_rel2 = (geom['a'] + geom['p'] * EX4, geom['p'] * EZ4 - geom['h'])
        d22a = m4 * planar_dot(cg4_rel2, cg4_rel2) + iy4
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
