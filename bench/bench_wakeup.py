"""CPU of a node callback back to back and after a 10 ms sleep: what waking up costs here.

A node of the real-time lab sleeps between its samples: it wakes up every 10 ms, runs
a callback of some tens of microseconds and sleeps again.  On this host (a shared VM)
such a callback takes several times the CPU it takes in a loop: the same calls, the same
bytecodes (cProfile counts the same function calls), each of them slower - the caches and
TLB that the interpreter needs are cold after 10 ms.  This bench measures the factor
with the lab's own code: the real ``sensor_driver`` and ``estimator`` nodes (built in
this process, in a private domain, no readers) fed serialized ``io/adc`` / ``imu/*``
samples through their subscription callbacks, each timed by its thread CPU time:

* back to back (warm),
* one call per 10 ms with ``time.sleep`` in between (as in the lab),
* one call per 10 ms with a busy wait in between: the CPU stays with this thread, so a
  slowdown here too comes from the time between the calls (other work on the host's
  cores), not from the sleep itself.

Rounds are interleaved; the figure is the median over rounds of the per-call median
(thread CPU time).  No targets: the ratio sleep / back to back explains why the lab's
nodes cost more CPU per period over ROS than their cores in-process.

Usage: python bench/bench_wakeup.py [--rounds 5] [--calls 200] [--json PATH]
"""

import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_json_argument, figure, load_average  # noqa: E402
from graph_skeleton import sample_templates, pack_stamp, with_stamp  # noqa: E402

PERIOD_S = 0.01
PACINGS = ('back to back', 'after a 10 ms sleep', 'after a 10 ms busy wait')


def _stamped(data, k):
    """``data`` (serialized, header first) with the stamp of sample ``k`` (10 ms apart)."""
    return with_stamp(data, pack_stamp(*divmod(10 ** 9 + k * 10 ** 7, 10 ** 9)))


def _cpu_per_call(call, start, calls, pacing):
    """Return the thread CPU time [us] of each of ``calls`` calls, paced as ``pacing``."""
    out = []
    for k in range(start, start + calls):
        if pacing == PACINGS[1]:
            time.sleep(PERIOD_S)
        elif pacing == PACINGS[2]:
            end = time.perf_counter() + PERIOD_S
            while time.perf_counter() < end:
                pass
        t = time.thread_time()
        call(k)
        out.append((time.thread_time() - t) * 1e6)
    return out


def main(argv=None):
    """Run the rounds and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rounds', type=int, default=5, help='interleaved rounds')
    parser.add_argument('--calls', type=int, default=200, help='calls per round and pacing')
    add_json_argument(parser)
    args = parser.parse_args(argv)

    import rclpy
    from crane_bringup.domains import DomainLease
    lease = DomainLease()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id,
               args=['bench_wakeup', '--ros-args', '-p', 'preset:=lab', '--log-level',
                     'error'])
    nodes = []
    try:
        from crane_estimation.estimator_node import EstimatorNode
        from crane_estimation.sensor_driver_node import SensorDriverNode
        templates = sample_templates()
        adc = templates['io/adc'][1]
        lower, upper = templates['imu/lower_arm'][1], templates['imu/upper_arm'][1]
        driver = SensorDriverNode(context=context)
        estimator = EstimatorNode(context=context)
        nodes = [driver, estimator]
        on_lower, on_upper = estimator.subs[0].callback, estimator.subs[1].callback

        def estimator_sample(k):
            on_lower(_stamped(lower, k))
            on_upper(_stamped(upper, k))

        cases = (('sensor_driver io/adc callback', 'driver',
                  lambda k: driver.sub_adc.callback(_stamped(adc, k))),
                 ('estimator imu/lower_arm + imu/upper_arm callbacks', 'estimator',
                  estimator_sample))
        results = {(name, pacing): [] for name, _, _ in cases for pacing in PACINGS}
        k = 0
        for call in (case[2] for case in cases):      # warm-up, past the filters' start-up
            _cpu_per_call(call, k, 100, PACINGS[0])
        k += 100
        for _ in range(max(1, args.rounds)):
            for name, _, call in cases:
                for pacing in PACINGS:
                    per_call = _cpu_per_call(call, k, args.calls, pacing)
                    k += args.calls
                    results[(name, pacing)].append(statistics.median(per_call))
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)
        lease.release()
    for name, key, _ in cases:
        medians = {pacing: statistics.median(results[(name, pacing)]) for pacing in PACINGS}
        for index, pacing in enumerate(PACINGS):
            runs = results[(name, pacing)]
            detail = 'median over %d rounds of the per-call median (thread CPU, %d calls); ' \
                     'rounds: %s' % (len(runs), args.calls, ' '.join('%.1f' % r for r in runs))
            if index:
                detail += '; %.1fx back to back' % (medians[pacing] / medians[PACINGS[0]])
            figure('wakeup_%s_%s_us' % (key, ('warm', 'sleep', 'busy')[index]),
                   'CPU of one %s, %s' % (name, pacing), medians[pacing], 'us',
                   detail=detail + ('; host load average %s' % load_average()
                                    if index == 2 else ''), json_path=args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
