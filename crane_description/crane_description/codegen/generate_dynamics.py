"""Generate ``_generated_dynamics.py``: closed-form crane dynamics with sympy + CSE.

The expressions come from :mod:`crane_description.codegen.derivation` (the direct
derivation, thesis Sec. 3.1.4-3.1.7, App. A.1, ERRATA A) and
:mod:`crane_description.codegen.separated` (the separated form the hot functions are
printed from); this module prints them as Python.

Common subexpressions are shared with ``sympy.cse(..., optimizations='basic')`` (it
also pulls out negations and repeated factors).  Numbers print as float literals
(``2.0*x``: CPython's mixed int * float path is slower).

The hot functions (``forward_dynamics_*``, ``terms_*``, ``inertia_*``) are not
printed from the direct expressions but from the separated form that equals them
(``check_separated`` compares the two at random points on every generation): every
quantity is a short combination, in cos q2, sin q2 and cos 2q2, sin 2q2, of a few
functions of q3 alone (bodies 2, 3, 5 in frame 2) and of q2 alone (body 4).  Exact
Jacobians, vertical gravity: 949 bytecode instructions (326 arithmetic) instead of
1395 (524) for the direct form.  Parameter-only terms of a sum are hoisted into
``build``.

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

from crane_description.codegen.derivation import C2, C3, derive, PARAMETER_NAMES, S2, S3
from crane_description.codegen.separated import (check_separated, COS2, separated_combination,
                                                 separated_parts, SIN2)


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


def _header_lines():
    """Return the module docstring, imports, name tuples and the head of ``build``."""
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
    return lines


def _kinematics_lines(kin):
    """Return the hoisted lines and the ``kinematics(q2, q3)`` function (direct form)."""
    hoisted, local, outputs = _block({n: kin[n] for n in KIN_NAMES}, 'kn')
    lines = _emit_lines(hoisted, '    ')
    lines += ['', '    def kinematics(q2, q3):',
              '        """Return %s (planar frame 1, eqs. 3.21, 3.24-3.25)."""'
              % ', '.join(KIN_NAMES),
              '        c2 = cos(q2)', '        s2 = sin(q2)', '        c3 = cos(q3)',
              '        s3 = sin(q3)']
    lines += _emit_lines(local, '        ')
    lines.append('        return (%s,)' % ', '.join(_code(e) for _, e in outputs))
    lines.append('')
    return lines


def _variant_lines(variant, derived, combined, functions):
    """Return the lines of ``inertia_<variant>``, ``forward_dynamics_*`` and ``terms_*``.

    Appends the names of the functions to ``functions``.
    """
    prefix = 'e' if variant == 'exact' else 'w'
    parts = separated_parts(variant)
    # every quantity the separated functions print, against the direct derivation
    check_separated(derived, variant, sorted(set(INERTIA_NAMES).union(
        *DYN_KIN_NAMES.values())))
    # The same separated form as the dynamics below (the same floats).
    hoisted, body = _separated_body(parts, combined, INERTIA_NAMES, prefix + 'i')
    lines = list(hoisted)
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
    return lines


def generate_source():
    """Return the text of ``_generated_dynamics.py``."""
    derived = derive()
    lines = _header_lines()
    functions = []
    lines += _kinematics_lines(derived['kin'])
    functions.append('kinematics')
    combined = separated_combination()
    for variant in ('exact', 'welded'):
        lines += _variant_lines(variant, derived, combined, functions)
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
