"""Accuracy table of the estimation chain (thesis §6.1 targets), in-process, several seeds.

Runs :func:`crane_estimation.plot_filters.simulate` (plant -> SensorDriverCore ->
EstimatorCore, the numbers of the sensor_driver + estimator nodes) per seed: 30 s at
rest, then both joints ramp at 8 deg/s (lower up, upper folding) for 3 s.  Prints per
seed the standstill RMS angle error (5-10 s), the gyro bias error at 30 s and the max
angle error during the ramp, against the acceptance bounds 0.5 deg, 0.05 deg/s, 2 deg.

Usage: ``source env.sh && python bench/estimator_accuracy.py [--seeds 0 1 2 ...]``.
"""

import argparse
import math
import time

import numpy as np

from crane_estimation.plot_filters import simulate

DEG = math.pi / 180.0
BOUNDS = {'rms': 0.5, 'bias': 0.05, 'ramp': 2.0}


def evaluate(seed, backend='filterpy'):
    """Return the accuracy figures of one seeded run (deg, deg/s)."""
    run = simulate(seed=seed, rest_s=30.0, ramp_s=3.0, after_s=0.5,
                   estimator_overrides={'kalman_backend': backend})
    t = run['t']
    rest = (t >= 5.0) & (t < 10.0)
    ramp = (t >= 30.0) & (t < 33.0)
    i30 = int(np.argmin(np.abs(t - 30.0)))
    out = {}
    for joint, arm in (('q2', 'b2'), ('q3', 'b3')):
        error = (run[joint + '_est'] - run[joint]) / DEG
        out[joint + '_rms'] = float(np.sqrt(np.mean(error[rest] ** 2)))
        out[joint + '_ramp'] = float(np.max(np.abs(error[ramp])))
        out[arm + '_err'] = float((run[arm + '_est'][i30] - run[arm][i30]) / DEG)
    return out


def main(argv=None):
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, nargs='+', default=list(range(5)))
    parser.add_argument('--backend', default='filterpy', choices=('filterpy', 'scalar'))
    args = parser.parse_args(argv)
    header = ('seed', 'RMS q2 [deg]', 'RMS q3 [deg]', 'bias err lower [deg/s]',
              'bias err upper [deg/s]', 'ramp max q2 [deg]', 'ramp max q3 [deg]')
    print('| ' + ' | '.join(header) + ' |')
    print('|' + '---|' * len(header))
    worst = {'rms': 0.0, 'bias': 0.0, 'ramp': 0.0}
    start = time.perf_counter()
    for seed in args.seeds:
        r = evaluate(seed, args.backend)
        print('| %d | %.3f | %.3f | %+.4f | %+.4f | %.3f | %.3f |' % (
            seed, r['q2_rms'], r['q3_rms'], r['b2_err'], r['b3_err'], r['q2_ramp'],
            r['q3_ramp']))
        worst['rms'] = max(worst['rms'], r['q2_rms'], r['q3_rms'])
        worst['bias'] = max(worst['bias'], abs(r['b2_err']), abs(r['b3_err']))
        worst['ramp'] = max(worst['ramp'], r['q2_ramp'], r['q3_ramp'])
    print('| worst | %.3f (<= %.1f) | | %.4f (<= %.2f) | | %.3f (<= %.1f) | |' % (
        worst['rms'], BOUNDS['rms'], worst['bias'], BOUNDS['bias'], worst['ramp'],
        BOUNDS['ramp']))
    print('%d runs of 33.5 s simulated in %.1f s wall (%s backend)' % (
        len(args.seeds), time.perf_counter() - start, args.backend))
    return 0 if all(worst[k] <= BOUNDS[k] for k in BOUNDS) else 1


if __name__ == '__main__':
    raise SystemExit(main())
