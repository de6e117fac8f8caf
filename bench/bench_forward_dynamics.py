"""Benchmark CraneModel.forward_dynamics (scalar and numpy paths).

Prints microseconds per call, min and median over repeats, for the welded and
the exact actuator Jacobians (ERRATA 7).  Target: <= 8 us per call, for the numpy
API (validated arrays in, an array out) and for the float entry point the
simulation's RK4 uses.

Usage: python bench/bench_forward_dynamics.py [--number N] [--repeat R]
(with crane_description importable, e.g. PYTHONPATH=crane_description).
"""

import argparse
import os
import statistics
import sys
import timeit

import numpy as np

from crane_description.crane_model import CraneModel
from crane_description.parameters import load_parameters

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_json_argument, figure  # noqa: E402


def bench(label, func, number, repeat):
    """Time ``func``; print min and median microseconds per call; return (min, median)."""
    times = [t / number * 1e6 for t in timeit.repeat(func, number=number, repeat=repeat)]
    print('%-44s min %6.2f us   median %6.2f us' % (label, min(times), statistics.median(times)))
    return min(times), statistics.median(times)


def main():
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--number', type=int, default=20000, help='calls per repeat')
    parser.add_argument('--repeat', type=int, default=7, help='repeats')
    add_json_argument(parser)
    args = parser.parse_args()
    q = np.radians([10.0, 45.0, -45.0])
    dq = np.array([0.1, 0.2, -0.3])
    u = np.array([1.0, 1700.0, 820.0])
    default = load_parameters('lab')['crane']['actuator_jacobians']
    result = {}
    api = {}
    for variant in ('welded', 'exact'):
        params = load_parameters('lab', overrides={'crane': {'actuator_jacobians': variant}})
        model = CraneModel(params)
        fd = model.forward_dynamics_scalar
        args_scalar = (*q.tolist(), *dq.tolist(), *u.tolist(), 16.0)
        result[variant] = bench('forward_dynamics_scalar (%s)' % variant,
                                lambda: fd(*args_scalar), args.number, args.repeat)
        api[variant] = bench('forward_dynamics numpy API (%s)' % variant,
                             lambda: model.forward_dynamics(q, dq, u, 16.0), args.number,
                             args.repeat)
        terms = model.dynamics_terms_scalar
        bench('dynamics_terms_scalar (%s)' % variant, lambda: terms(*args_scalar[:6], 16.0),
              args.number, args.repeat)
        tilted = CraneModel(params, gravity_vector=[0.3, -0.2, -9.8]).forward_dynamics_scalar
        bench('forward_dynamics_scalar, tilted g (%s)' % variant, lambda: tilted(*args_scalar),
              args.number, args.repeat)
    other = 'welded' if default == 'exact' else 'exact'
    best, median = api[default]
    figure('forward_dynamics_us', 'CraneModel.forward_dynamics per call (numpy in/out, lab: %s)'
           % default, best, 'us', 8.0, '<=',
           'min of %d x %d calls; median %.2f us; the other Jacobian variant: min %.2f us'
           % (args.repeat, args.number, median, api[other][0]), args.json)
    best, median = result[default]
    figure('forward_dynamics_scalar_us', 'CraneModel.forward_dynamics_scalar per call (floats, '
           'lab: %s)' % default, best, 'us', 8.0, '<=',
           'min of %d x %d calls; median %.2f us; the other Jacobian variant: min %.2f us'
           % (args.repeat, args.number, median, result[other][0]), args.json)


if __name__ == '__main__':
    main()
