"""Accuracy table of the estimation chain (thesis §6.1 targets), in-process, several seeds.

Runs :func:`crane_bringup.plot_filters.simulate` (plant -> SensorDriverCore ->
EstimatorCore, the numbers of the sensor_driver + estimator nodes) per seed: 30 s at
rest, then both joints ramp at 8 deg/s (lower up, upper folding) for 3 s.  Prints per
seed the standstill RMS angle error (5-10 s), the gyro bias error at 30 s and the max
angle error during the ramp, against the acceptance bounds 0.5 deg, 0.05 deg/s, 2 deg.

``--ros``: the same protocol over ROS, as ``crane_estimation/test/test_estimation_over_ros.py``
runs it (its :func:`run_lab` and :func:`figures` are used): plant (lab preset, default
noise, seeded, lockstep with ``/clock``), sensor_driver and estimator as processes from
install/, in a leased private ROS domain; the probe
node answers every ``estimator/state`` with the currents of that stamp (zero at rest, a
velocity PI on ``sim/joint_states`` in the ramp); windows relative to the start of the
lockstep phase t0.  Prints the same table and then each figure with its bound and
pass/miss.  Default seed over ROS: the test's (11).

Usage: ``source env.sh && python bench/estimator_accuracy.py [--seeds 0 1 2 ...] [--ros]``.
"""

import argparse
import importlib.util
import math
import os
import tempfile
import time

import numpy as np

from crane_bringup.plot_filters import simulate

DEG = math.pi / 180.0
BOUNDS = {'rms': 0.5, 'bias': 0.05, 'ramp': 2.0}
OVER_ROS_TEST = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                             'crane_estimation', 'test', 'test_estimation_over_ros.py')


def over_ros_module():
    """Import the over-ROS accuracy test module (its protocol: run_lab, figures, SEED)."""
    spec = importlib.util.spec_from_file_location('estimation_over_ros', OVER_ROS_TEST)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def evaluate_over_ros(module, seed):
    """Return the accuracy figures of one seeded run over ROS, and the run's details."""
    with tempfile.TemporaryDirectory(prefix='estimator_accuracy_ros_') as log_dir:
        run = module.run_lab(log_dir, seed=seed, print_logs=False)
    return module.figures(run), run


def evaluate(seed):
    """Return the accuracy figures of one seeded run (deg, deg/s)."""
    run = simulate(seed=seed, rest_s=30.0, ramp_s=3.0, after_s=0.5)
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
    parser.add_argument('--seeds', type=int, nargs='+', default=None,
                        help='seeds (default: 0-4 in-process, the test seed 11 with --ros)')
    parser.add_argument('--ros', action='store_true',
                        help='over ROS: plant, sensor_driver, estimator as processes')
    args = parser.parse_args(argv)
    module = over_ros_module() if args.ros else None
    seeds = args.seeds if args.seeds is not None else (
        [module.SEED] if args.ros else list(range(5)))
    header = ('seed', 'RMS q2 [deg]', 'RMS q3 [deg]', 'bias err lower [deg/s]',
              'bias err upper [deg/s]', 'ramp max q2 [deg]', 'ramp max q3 [deg]')
    print('| ' + ' | '.join(header) + ' |')
    print('|' + '---|' * len(header))
    worst = {'rms': 0.0, 'bias': 0.0, 'ramp': 0.0}
    details = []
    start = time.perf_counter()
    for seed in seeds:
        if args.ros:
            r, run = evaluate_over_ros(module, seed)
            details.append('seed %d: ROS_DOMAIN_ID %d, lockstep from t0 = %.2f s of plant '
                           'time, %.1f s wall' % (
                               seed, run['domain_id'], run['t0'], run['wall_s']))
        else:
            r = evaluate(seed)
        print('| %d | %.3f | %.3f | %+.4f | %+.4f | %.3f | %.3f |' % (
            seed, r['q2_rms'], r['q3_rms'], r['b2_err'], r['b3_err'], r['q2_ramp'],
            r['q3_ramp']))
        worst['rms'] = max(worst['rms'], r['q2_rms'], r['q3_rms'])
        worst['bias'] = max(worst['bias'], abs(r['b2_err']), abs(r['b3_err']))
        worst['ramp'] = max(worst['ramp'], r['q2_ramp'], r['q3_ramp'])
    print('| worst | %.3f (<= %.1f) | | %.4f (<= %.2f) | | %.3f (<= %.1f) | |' % (
        worst['rms'], BOUNDS['rms'], worst['bias'], BOUNDS['bias'], worst['ramp'],
        BOUNDS['ramp']))
    if args.ros:
        print('%d runs of %.1f s simulated over ROS (plant lockstep + sensor_driver + '
              'estimator processes) in %.1f s wall' % (
                  len(seeds), module.END_S, time.perf_counter() - start))
        for line in details:
            print('  ' + line)
        print()
        print('| figure | value | bound | mark |')
        print('|---|---|---|---|')
        for key, label, unit in (
                ('rms', 'standstill RMS angle error 5-10 s, worst joint', 'deg'),
                ('bias', 'gyro bias error at 30 s, worst arm', 'deg/s'),
                ('ramp', 'max angle error during the 8 deg/s ramp, worst joint', 'deg')):
            print('| %s | %.4f %s | <= %g | %s |' % (
                label, worst[key], unit, BOUNDS[key],
                'pass' if worst[key] <= BOUNDS[key] else 'MISS'))
    else:
        print('%d runs of 33.5 s simulated in %.1f s wall' % (
            len(seeds), time.perf_counter() - start))
    return 0 if all(worst[k] <= BOUNDS[k] for k in BOUNDS) else 1


if __name__ == '__main__':
    from crane_bringup.launcher import exit_on_sigterm
    exit_on_sigterm()      # a SIGTERM stops the node processes this bench started
    raise SystemExit(main())
