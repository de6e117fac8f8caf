"""Benchmark the in-process lab: real-time factor of the full loop vs bare physics.

Full lab = plant (crane RK4 at 1 ms + actuators/friction + winch + sensor emulation) +
sensor driver + estimator + position controller + winch controller at 10 ms, running
``lab_day`` (issue target: RTF >= 50, i.e. 60 s of lab_day in < 1.2 s wall).  Bare
physics = the same Plant stepped 10 ms at a time with constant commands (no cores):
near-holding currents and a winch voltage, so in ``lab`` the self-locking arms rest (the
plant skips RK4 for a crane at rest) and in ``thesis`` they move (RK4 every step).

Prints the RTF of every repeat, min and median.  ``--profile`` prints the cProfile top
functions of one full-lab run.

Usage: python bench/bench_inprocess_lab.py [--seconds 60] [--repeat 3] [--preset lab]
       [--profile]   (with the workspace environment: source env.sh)
"""

import argparse
import cProfile
import pstats
import statistics
import time

from crane_bringup import scenarios
from crane_bringup.inprocess import InProcessLab
from crane_sim.plant import Plant


def full_lab(preset, seconds, load):
    """Return the RTF of ``seconds`` of lab_day through the whole in-process lab."""
    scenario = scenarios.build('lab_day', preset, load)
    start = time.perf_counter()
    log = InProcessLab(preset).run(scenario, duration_s=seconds)
    return log.duration_s / (time.perf_counter() - start)


def bare_physics(preset, seconds, load, sample):
    """Return the RTF of the plant alone (constant commands), optionally with sample_io."""
    plant = Plant(preset, load_mass_kg=load)
    plant.set_actuator_currents((0.0, 2.3, 1.7))
    plant.set_winch_command(1, -2.0)
    steps = int(round(seconds / 0.01))
    start = time.perf_counter()
    for _ in range(steps):
        if sample:
            plant.sample_io()
        plant.step(0.01)
    return seconds / (time.perf_counter() - start)


def report(label, values):
    """Print every value, min and median."""
    print('%-46s %s   min %6.1f   median %6.1f' % (
        label, ' '.join('%6.1f' % v for v in values), min(values), statistics.median(values)))


def main():
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='simulated seconds')
    parser.add_argument('--repeat', type=int, default=3, help='repeats')
    parser.add_argument('--preset', default='lab', choices=scenarios.PRESETS)
    parser.add_argument('--load', type=float, default=16.0, help='load [kg]')
    parser.add_argument('--profile', action='store_true', help='cProfile one full-lab run')
    args = parser.parse_args()
    print('real-time factor (simulated s / wall s), %g s, preset %s, %g kg; target >= 50'
          % (args.seconds, args.preset, args.load))
    report('full in-process lab (lab_day)',
           [full_lab(args.preset, args.seconds, args.load) for _ in range(args.repeat)])
    report('bare physics: Plant.step, constant commands',
           [bare_physics(args.preset, args.seconds, args.load, False)
            for _ in range(args.repeat)])
    report('bare physics + sample_io (sensor emulation)',
           [bare_physics(args.preset, args.seconds, args.load, True)
            for _ in range(args.repeat)])
    if args.profile:
        profiler = cProfile.Profile()
        profiler.enable()
        full_lab(args.preset, args.seconds, args.load)
        profiler.disable()
        pstats.Stats(profiler).sort_stats('tottime').print_stats(18)


if __name__ == '__main__':
    main()
