"""Benchmark CraneModel.forward_dynamics (scalar and numpy paths).

Prints microseconds per call, min and median over interleaved rounds (every case
once per round), for the welded and the exact actuator Jacobians (ERRATA 7).
Target: <= 8 us per call, for the numpy API (validated arrays in, an array out)
and for the float entry point the simulation's RK4 uses.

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


def interleaved(cases, number, repeat):
    """Time every case once per round, ``repeat`` rounds; return label -> list of us/call.

    The host's speed changes within seconds (shared machine), so the cases take turns
    instead of running their repeats back to back: a slow spell then hits all of them.
    """
    times = {label: [] for label, _ in cases}
    for _ in range(repeat):
        for label, func in cases:
            times[label].append(timeit.timeit(func, number=number) / number * 1e6)
    for label, _ in cases:
        print('%-44s min %6.2f us   median %6.2f us'
              % (label, min(times[label]), statistics.median(times[label])))
    return {label: (min(t), statistics.median(t)) for label, t in times.items()}


def main():
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--number', type=int, default=20000, help='calls per repeat')
    parser.add_argument('--repeat', type=int, default=7, help='rounds')
    add_json_argument(parser)
    args = parser.parse_args()
    q = np.radians([10.0, 45.0, -45.0])
    dq = np.array([0.1, 0.2, -0.3])
    u = np.array([1.0, 1700.0, 820.0])
    default = load_parameters('lab')['crane']['actuator_jacobians']
    args_scalar = (*q.tolist(), *dq.tolist(), *u.tolist(), 16.0)
    cases = []
    for variant in ('welded', 'exact'):
        params = load_parameters('lab', overrides={'crane': {'actuator_jacobians': variant}})
        model = CraneModel(params)
        tilted = CraneModel(params, gravity_vector=[0.3, -0.2, -9.8])
        cases += [
            ('forward_dynamics_scalar (%s)' % variant,
             lambda fd=model.forward_dynamics_scalar: fd(*args_scalar)),
            ('forward_dynamics numpy API (%s)' % variant,
             lambda m=model: m.forward_dynamics(q, dq, u, 16.0)),
            ('dynamics_terms_scalar (%s)' % variant,
             lambda terms=model.dynamics_terms_scalar: terms(*args_scalar[:6], 16.0)),
            ('forward_dynamics_scalar, tilted g (%s)' % variant,
             lambda fd=tilted.forward_dynamics_scalar: fd(*args_scalar)),
        ]
    timed = interleaved(cases, args.number, args.repeat)
    result = {v: timed['forward_dynamics_scalar (%s)' % v] for v in ('welded', 'exact')}
    api = {v: timed['forward_dynamics numpy API (%s)' % v] for v in ('welded', 'exact')}
    other = 'welded' if default == 'exact' else 'exact'
    best, median = api[default]
    figure('forward_dynamics_us', 'CraneModel.forward_dynamics per call (numpy in/out, lab: %s)'
           % default, best, 'us', 8.0, '<=',
           'min of %d interleaved rounds of %d calls; median %.2f us; the other Jacobian variant: '
           'min %.2f us'
           % (args.repeat, args.number, median, api[other][0]), args.json)
    best, median = result[default]
    figure('forward_dynamics_scalar_us', 'CraneModel.forward_dynamics_scalar per call (floats, '
           'lab: %s)' % default, best, 'us', 8.0, '<=',
           'min of %d interleaved rounds of %d calls; median %.2f us; the other Jacobian variant: '
           'min %.2f us'
           % (args.repeat, args.number, median, result[other][0]), args.json)


if __name__ == '__main__':
    main()
