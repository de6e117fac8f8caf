"""Benchmark the in-process soft-landing sweep: scenarios per second, and cores used.

Runs :func:`crane_bringup.sweep.sweep_soft_landing` (the ``soft_landing`` scenario,
lab preset, one in-process lab per load mass, ``crane sweep``) over ``--masses`` with one
worker process and with one worker per available core (fork pool), ``--repeat`` times
each, alternating, and prints scenarios per second (min and median) with the number of
cores used and the parallel speed-up measured in the same run.

Usage: python bench/bench_sweep.py [--masses 0 2 6 10 16 25] [--repeat 2] [--json PATH]
(after ``source env.sh``).
"""

import argparse
import os
import sys
import time

from crane_bringup.sweep import available_cores, sweep_soft_landing

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_json_argument, describe, figure, load_average  # noqa: E402


def throughput(masses, processes, preset):
    """Return scenarios per second of one sweep."""
    start = time.perf_counter()
    rows = sweep_soft_landing(preset, masses, processes=processes, out=None)
    return len(rows) / (time.perf_counter() - start)


def main(argv=None):
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--masses', type=float, nargs='+',
                        default=[0.0, 2.0, 6.0, 10.0, 16.0, 25.0], help='load masses [kg]')
    parser.add_argument('--repeat', type=int, default=2, help='repeats per variant')
    parser.add_argument('--preset', default='lab', choices=('lab', 'thesis'))
    add_json_argument(parser)
    args = parser.parse_args(argv)
    cores = available_cores()
    parallel = min(cores, len(args.masses))
    serial, multi = [], []
    for _ in range(args.repeat):
        serial.append(throughput(args.masses, 1, args.preset))
        if parallel > 1:
            multi.append(throughput(args.masses, parallel, args.preset))
    print('soft-landing sweep, %d scenarios (%s), 1 process: %s' % (
        len(args.masses), args.preset, describe(serial, '%.2f')))
    best = max(multi or serial)
    detail = '1 process %s scenarios/s' % describe(serial, '%.2f')
    if multi:
        print('soft-landing sweep, %d processes: %s' % (parallel, describe(multi, '%.2f')))
        detail += '; %d processes %s; speed-up %s; host load average %s' % (
            parallel, describe(multi, '%.2f'),
            describe([m / s for m, s in zip(multi, serial)], '%.2f'), load_average())
    figure('sweep_scenarios_per_s', 'soft-landing sweep in-process: scenarios/s on %d of %d '
           'cores' % (parallel, cores), best, '1/s', detail=detail, json_path=args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
