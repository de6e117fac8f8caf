"""Soft landings over a range of load masses, in parallel (``crane sweep``).

Each mass is one in-process ``soft_landing`` run (:class:`crane_bringup.inprocess.InProcessLab`)
in a worker process; the rows give the touchdown speed, the path error and the voltage.

Units: SI.
"""

import math
import time

from crane_bringup import arguments
from crane_bringup import scenarios as scenario_defs
from crane_bringup.inprocess import InProcessLab


def _landing_case(case):
    preset, mass, seed, kwargs = case
    from crane_bringup import metrics
    scenario = scenario_defs.soft_landing(preset, mass)
    log = InProcessLab(preset, seed=seed, **kwargs).run(scenario)
    results = {r.name: r.value for r in metrics.evaluate(scenario, log)}
    return dict(mass_kg=mass, touchdown_speed_m_s=metrics.touchdown_speed(log),
                max_path_error_m=results.get('max |path error|',
                                             results.get('max |path error| after 1 s')),
                max_abs_voltage_v=results.get('max |V|'), wall_time_s=log.wall_time_s)


def available_cores():
    """Return the number of CPU cores this process may use."""
    import os
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def sweep_soft_landing(preset='lab', masses=(0.0, 2.0, 6.0, 10.0, 16.0, 25.0), seed=0,
                       processes=None, out=print, **lab_kwargs):
    """Run the soft_landing scenario for every load mass, in parallel; return the rows.

    :param masses: true load masses [kg] (the controllers assume the same mass).
    :param processes: worker processes (None = the cores available, at most len(masses)).
    :param out: line printer (None = silent); prints one row per mass, then the
        throughput (scenarios/s) and the cores used.
    :returns: list of dicts (mass_kg, touchdown_speed_m_s, max_path_error_m,
        max_abs_voltage_v, wall_time_s), in the order of ``masses``.
    """
    import multiprocessing

    masses = [float(m) for m in masses]
    if not masses:
        raise ValueError('masses must not be empty')
    for mass in masses:
        if not (math.isfinite(mass) and mass >= 0.0):
            raise ValueError('load masses must be finite and >= 0, got %r' % mass)
    cores = available_cores()
    processes = min(cores, len(masses)) if processes is None else int(processes)
    if processes < 1:
        raise ValueError('processes must be >= 1, got %r' % processes)
    cases = [(preset, mass, seed, lab_kwargs) for mass in masses]
    start = time.perf_counter()
    if processes == 1:
        rows = [_landing_case(case) for case in cases]
    else:
        # forkserver: forking a process that holds DDS threads (a test process, a node)
        # can crash the children; the fork server is a fresh process
        # (a worker ends with this process, however it ends: supervision module)
        from crane_bringup.supervision import bind_worker_to_supervisor
        with multiprocessing.get_context('forkserver').Pool(
                processes, initializer=bind_worker_to_supervisor) as pool:
            rows = pool.map(_landing_case, cases)
    wall = time.perf_counter() - start
    if out is not None:
        out('%8s  %14s  %14s  %8s' % ('load kg', 'touchdown m/s', 'max |z1| mm', 'max |V|'))
        for row in rows:
            out('%8.2f  %14.5f  %14.4f  %8.2f' % (row['mass_kg'], row['touchdown_speed_m_s'],
                                                  1e3 * row['max_path_error_m'],
                                                  row['max_abs_voltage_v']))
        out('%d soft landings (%s) in %.2f s: %.2f scenarios/s on %d process(es), %d core(s) '
            'available' % (len(rows), preset, wall, len(rows) / wall, processes, cores))
    return rows


def add_sweep_arguments(parser):
    """Add the ``crane sweep`` options to ``parser``."""
    parser.add_argument('--preset', choices=scenario_defs.PRESETS, default='lab',
                        help='parameter preset; default lab')
    parser.add_argument('--masses', type=arguments.non_negative_float, nargs='+',
                        default=[0.0, 2.0, 6.0, 10.0, 16.0, 25.0],
                        help='load masses [kg] of the soft landings')
    parser.add_argument('--processes', type=arguments.positive_int, default=None,
                        help='worker processes (default: the cores available)')
    parser.add_argument('--seed', type=arguments.non_negative_int, default=0,
                        help='sensor noise seed')


def run_sweep(args):
    """Run ``crane sweep``: soft landings over the load masses; return 0."""
    sweep_soft_landing(args.preset, args.masses, seed=args.seed, processes=args.processes)
    return 0
