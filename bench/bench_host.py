"""Host speed reference: a fixed pure-Python workload, to compare tables of other days.

A shared VM's speed changes from hour to hour, and with it every figure of a table.  This
prints
the time of one fixed workload (integer and float arithmetic, attribute and dict access,
a function call per iteration: the kind of code the cores and the node plumbing run),
min and median of repeats, and the host's load average.  No target: divide a figure of
another table by the ratio of the two references to compare them.

Usage: python bench/bench_host.py [--repeat R] [--json PATH]
"""

import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_json_argument, figure, load_average  # noqa: E402

ITERATIONS = 200000


class _State:
    __slots__ = ('x', 'v')

    def __init__(self):
        self.x = 0.0
        self.v = 1.0


def _step(state, table, k):
    state.v += 1e-3 * (table[k & 7] - state.x)
    state.x += 1e-3 * state.v
    return state.x


def workload(iterations=ITERATIONS):
    """Run the fixed workload once; return its result (so nothing is optimised away)."""
    state = _State()
    table = {i: float(i) for i in range(8)}
    total = 0
    for k in range(iterations):
        total += k & 3
        _step(state, table, k)
    return total + state.x


def main():
    """Time the workload; print the figure."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=9, help='repeats')
    add_json_argument(parser)
    args = parser.parse_args()
    times = []
    for _ in range(max(1, args.repeat)):
        start = time.perf_counter()
        workload()
        times.append((time.perf_counter() - start) * 1e3)
    figure('host_reference_ms', 'host reference: fixed pure-Python workload', min(times),
           'ms', detail='min of %d runs of %d iterations; median %.1f ms; lower is faster; '
           'host load average %s' % (len(times), ITERATIONS, statistics.median(times),
                                     load_average()), json_path=args.json)


if __name__ == '__main__':
    main()
