"""Benchmark of the plant: CPU share of the node at 100 Hz real time, in-process speed.

1. Starts the ``plant`` node (real time, 100 Hz, 1 ms physics) as a subprocess in its own
   ROS domain (crane_bringup.domains.DomainLease / ros_environment) and process group,
   lets it settle, then measures its CPU time (utime + stime of /proc/<pid>/stat) over
   ``--duration`` seconds of wall time and prints the share of one core.
2. Runs :class:`crane_sim.plant.Plant` in-process and prints the real-time factor of
   ``step(0.01) + sample_io()`` (one PLC cycle) for a held crane and a moving crane with
   the winch in speed mode, for both presets.

Usage (after ``source env.sh``)::

    python bench/bench_plant_cpu.py [--duration 10] [--sim-seconds 5]
"""

import argparse
import os
import signal
import subprocess
import sys
import time

from crane_bringup.domains import DomainLease, ros_environment
from crane_bringup.launcher import executable_path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_json_argument, figure  # noqa: E402


def cpu_seconds(pid):
    """Return utime + stime of process ``pid`` [s] from /proc/<pid>/stat."""
    with open('/proc/%d/stat' % pid) as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    ticks = int(fields[11]) + int(fields[12])      # utime, stime (fields 14, 15)
    return ticks / os.sysconf('SC_CLK_TCK')


def node_cpu_share(duration_s, settle_s=3.0, extra_args=()):
    """Return (cpu share of one core, samples) of the plant node over ``duration_s``."""
    lease = DomainLease()
    env = ros_environment(lease.domain_id)
    argv = [executable_path('crane_sim', 'plant'), '--ros-args',
            '-p', 'frequency:=100.0', '-p', 'physics_dt:=0.001'] + list(extra_args)
    log = open(os.devnull, 'wb')
    process = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                               stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        time.sleep(settle_s)
        if process.poll() is not None:
            raise RuntimeError('plant exited with code %s' % process.returncode)
        cpu0, wall0 = cpu_seconds(process.pid), time.monotonic()
        time.sleep(duration_s)
        cpu1, wall1 = cpu_seconds(process.pid), time.monotonic()
        return (cpu1 - cpu0) / (wall1 - wall0)
    finally:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(5.0)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(5.0)
        log.close()
        lease.release()


def in_process_rtf(preset, moving, sim_seconds):
    """Return the real-time factor of Plant.step(0.01) + sample_io() (one PLC cycle).

    Held: 6 kg load, zero currents, brake.  Moving: no load, the lower/upper currents
    switch every 0.5 s between lifting and lowering (lab: beyond the breakaway currents;
    thesis: holding current +- 0.3 A), the winch pays out at 0.05 m/s in speed mode.
    """
    from crane_sim.plant import Plant
    plant = Plant(preset, load_mass_kg=0.0 if moving else 6.0)
    if preset == 'lab':
        lift, lower = [0.0, 6.5, 1.5], [0.0, -4.0, -1.2]
    else:
        lift, lower = [0.0, 1.17, 0.53], [0.0, 0.57, -0.07]
    if moving:
        plant.set_winch_command(2, speed=0.05)
    cycles = int(round(sim_seconds / 0.01))
    start = time.perf_counter()
    for cycle in range(cycles):
        if moving and cycle % 50 == 0:
            plant.set_actuator_currents(lift if (cycle // 50) % 2 == 0 else lower)
        plant.step(0.01)
        plant.sample_io()
    return sim_seconds / (time.perf_counter() - start)


def main(argv=None):
    """Run both benchmarks and print the results."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=10.0, help='node run [s wall]')
    parser.add_argument('--sim-seconds', type=float, default=5.0,
                        help='in-process run [s sim]')
    add_json_argument(parser)
    args = parser.parse_args(argv)
    share = node_cpu_share(args.duration)
    print('plant node, real time 100 Hz, physics 1 ms, idle crane: CPU %.1f %% of one core '
          '(over %.0f s)' % (100.0 * share, args.duration))
    figure('plant_cpu_percent', 'plant node CPU at 100 Hz real time (idle crane)',
           100.0 * share, '% core', detail='over %.0f s of wall time; no target of its own '
           '(the lab-wide CPU target is bench_latency_cpu)' % args.duration,
           json_path=args.json)
    for preset in ('lab', 'thesis'):
        for moving in (False, True):
            rtf = in_process_rtf(preset, moving, args.sim_seconds)
            print('in-process Plant, %-6s %-34s real-time factor %6.1f x' % (
                preset, 'moving arms + winch speed mode:' if moving else 'held crane, brake:',
                rtf))
    return 0


if __name__ == '__main__':
    from crane_bringup.launcher import exit_on_sigterm
    exit_on_sigterm()      # a SIGTERM stops the node processes this bench started
    sys.exit(main())
