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
also pulls out negations and repeated factors): the exact forward dynamics take 1395
bytecode instructions instead of 1648, 8.3 against 12.4 us per call on the 2026-12-23
host (bench/README.md).  Numbers print as float literals (``2.0*x``: CPython's mixed
int * float path is slower).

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

    def dot(u, v):
        return u[0] * v[0] + u[1] * v[1]

    def sub(u, v):
        return (u[0] - v[0], u[1] - v[1])

    m2_, m3_, m4_, m5_ = MASS[1:]
    iy2, iy3, iy4, iy5 = (INERTIA[i][1] for i in range(1, 5))
    rel2_cg2 = sub(p2['cg2'], p2['r2'])
    rel2_cg3, rel3_cg3 = sub(p2['cg3'], p2['r2']), sub(p2['cg3'], p2['r3'])
    rel2_cg5, rel3_cg5 = sub(p2['cg5'], p2['r2']), sub(p2['cg5'], p2['r3'])
    # Arms (bodies 2, 3): rigid rotations about joints 2 and 3 (eqs. 3.11b, c).
    arm22 = m2_ * dot(rel2_cg2, rel2_cg2) + iy2 + m3_ * dot(rel2_cg3, rel2_cg3) + iy3
    arm23 = m3_ * dot(rel2_cg3, rel3_cg3) + iy3
    arm33 = m3_ * dot(rel3_cg3, rel3_cg3) + iy3
    # Lower actuator pitch rate delta1'(q2) = (dx dz' - dz dx') / |d|^2.
    d1 = sub(pts['a12'], pts['a11'])
    delta1_rate = (d1[0] * d_dq(d1[1], 2) - d1[1] * d_dq(d1[0], 2)) / dot(d1, d1)
    # Upper actuator angle in frame 2, psi(q3); delta2 = q2 + psi.
    d2 = kinematics.upper_actuator_vector_frame2(C3, S3, GEOM)
    psi_rate = (d2[0] * d_dq(d2[1], 3) - d2[1] * d_dq(d2[0], 3)) / dot(d2, d2)
    e5 = p2['e5']
    o_ = GEOM['o']
    rel2_cg4 = sub(pts['cg4'], pts['r2'])
    variants = {
        # Exact (ERRATA 7): body 4 turns about its fixed pivot a11 at delta1';
        # body 5's pivot a21 moves with the lower arm and it turns at 1 + psi' q3dot.
        'exact': {
            'd22_q2': (m4_ * GEOM['p'] ** 2 + iy4) * delta1_rate ** 2,
            'd22_q3': arm22 + m5_ * dot(rel2_cg5, rel2_cg5) + iy5,
            'd23': arm23 + psi_rate * (m5_ * o_ * dot(rel2_cg5, e5) + iy5),
            'd33': arm33 + psi_rate ** 2 * (m5_ * o_ ** 2 + iy5),
        },
        # Welded (the code's J4, J5): body 4 rigid with the lower arm, body 5
        # rigid with the upper arm.
        'welded': {
            'd22_q2': m4_ * dot(rel2_cg4, rel2_cg4) + iy4,
            'd22_q3': arm22 + m5_ * dot(rel2_cg5, rel2_cg5) + iy5,
            'd23': arm23 + m5_ * dot(rel2_cg5, rel3_cg5) + iy5,
            'd33': arm33 + m5_ * dot(rel3_cg5, rel3_cg5) + iy5,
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


def _split_cse(names, exprs, prefix):
    """CSE ``exprs``; split replacements into parameter-only and q-dependent ones."""
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), order='canonical',
                                   optimizations='basic')
    q_symbols = {C2, S2, C3, S3}
    depends = {}
    hoisted, local = [], []
    for sym, expr in replacements:
        dep = any(s in q_symbols or depends.get(s, False) for s in expr.free_symbols)
        depends[sym] = dep
        (local if dep else hoisted).append((sym, expr))
    outputs = list(zip(names, reduced))
    return hoisted, local, outputs


def _emit_lines(pairs, indent):
    return ['%s%s = %s' % (indent, sym, _code(expr)) for sym, expr in pairs]


def _block(exprs_by_name, prefix):
    names = list(exprs_by_name)
    return _split_cse(names, [exprs_by_name[n] for n in names], prefix)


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

    for variant in ('exact', 'welded'):
        block = derived[variant]
        prefix = 'e' if variant == 'exact' else 'w'
        hoisted, local, outputs = _block({n: block[n] for n in INERTIA_NAMES}, prefix + 'i')
        lines += _emit_lines(hoisted, '    ')
        lines += ['', '    def inertia_%s(q2, q3):' % variant,
                  '        """Return %s (%s actuator Jacobians, ERRATA 7)."""'
                  % (', '.join(INERTIA_NAMES), variant),
                  '        c2 = cos(q2)', '        s2 = sin(q2)', '        c3 = cos(q3)',
                  '        s3 = sin(q3)']
        lines += _emit_lines(local, '        ')
        lines.append('        return (%s,)' % ', '.join(_code(e) for _, e in outputs))
        lines.append('')
        functions.append('inertia_%s' % variant)

        for gravity, tail in (('vertical', _GRAVITY_VERTICAL), ('general', _GRAVITY_GENERAL)):
            # One CSE over everything the dynamics need.
            needed = {n: block[n] for n in DYN_INERTIA_NAMES}
            needed.update({n: kin[n] for n in DYN_KIN_NAMES[gravity]})
            hoisted, local, outputs = _block(needed, prefix + gravity[0] + 'f')
            lines += _emit_lines(hoisted, '    ')
            body = ['        c2 = cos(q2)', '        s2 = sin(q2)', '        c3 = cos(q3)',
                    '        s3 = sin(q3)']
            body += _emit_lines(local, '        ')
            body += ['        %s = %s' % (name, _code(e)) for name, e in outputs]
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
