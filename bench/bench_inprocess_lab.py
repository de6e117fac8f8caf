"""Benchmark the in-process lab: real-time factor of the full loop vs bare physics.

Full lab = plant (crane at 1 ms + actuators/friction + winch + sensor emulation) +
sensor driver + estimator + position controller + winch controller at 10 ms, running
the first ``--seconds`` of ``lab_day`` (issue target: RTF >= 50, i.e. 60 s of lab_day in
< 1.2 s wall).  Bare physics = the same Plant (same scenario set-up) replaying the very
commands the full run sent, period by period (``step(0.01)`` only, and ``step`` +
``sample_io``), so the overhead of the cores is the difference of the two on the same
trajectory.  The RTF is that of the closed loop (``ScenarioLog.wall_time_s``, what
``crane scenario`` prints); the RTF including the construction of the cores is printed
beside it.  Every variant is repeated, interleaved; min and median are printed, and the
figure is the best run (the least disturbed by other load on the shared host), with the
median beside it.

The position controller's zero-current holds, the stall guard and the park rule, are off
in the measured runs (``NO_ZERO_CURRENT_HOLDS``): with 16 kg the guard holds the stalled
arms at 0 A from 28 s on, the plant then integrates arms stuck in their stick band, and
the RTF rose from ~50 to ~67 without any core getting faster (the park rule holds arms in
position the same way).  Off, the arms push against friction for the whole 60 s, the
workload of the tables before the guard (bench/README).  The RTF with both (the lab
defaults) is printed beside it.

``--profile`` prints the cProfile top functions of one full-lab run.

Usage: python bench/bench_inprocess_lab.py [--seconds 60] [--repeat 3] [--preset lab]
       [--profile] [--json PATH]   (with the workspace environment: source env.sh)
"""

import argparse
import cProfile
import os
import pstats
import statistics
import sys
import time

from crane_bringup import scenarios
from crane_bringup.inprocess import InProcessLab
from crane_sim.plant import Plant

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from benchlib import add_json_argument, describe, figure  # noqa: E402


NO_ZERO_CURRENT_HOLDS = {'stall_timeout_s': 0.0, 'park_timeout_s': 0.0}
"""PositionControlCore settings of the measured runs (module docstring)."""


class RecordingLab(InProcessLab):
    """InProcessLab that records the commands handed to the plant (for the replay)."""

    def build(self, scenario):
        """Build the cores and wrap the plant's command setters."""
        cores = super().build(scenario)
        plant = cores['plant']
        self.commands = commands = []
        set_currents, set_winch = plant.set_actuator_currents, plant.set_winch_command

        def currents(values):
            commands.append([list(values), None])
            set_currents(values)

        def winch(mode, voltage=0.0, speed=0.0):
            commands[-1][1] = (mode, voltage, speed)
            set_winch(mode, voltage, speed)

        plant.set_actuator_currents = currents
        plant.set_winch_command = winch
        return cores


def full_lab(preset, seconds, load, with_setup=False, stall_guard=False):
    """Return the RTF of ``seconds`` of lab_day through the whole in-process lab.

    RTF of the closed loop (``log.wall_time_s``, as ``crane scenario`` prints it), or with
    ``with_setup`` of the whole ``run`` call (building the cores included).  The stall
    guard and the park rule are off unless ``stall_guard`` (module docstring).
    """
    scenario = scenarios.build('lab_day', preset, load)
    start = time.perf_counter()
    lab = InProcessLab(preset, position_control=None if stall_guard else NO_ZERO_CURRENT_HOLDS)
    log = lab.run(scenario, duration_s=seconds)
    total = time.perf_counter() - start
    return log.duration_s / (total if with_setup else log.wall_time_s)


def record_commands(preset, seconds, load):
    """Run the full lab once and return (scenario, the per-period plant commands)."""
    scenario = scenarios.build('lab_day', preset, load)
    lab = RecordingLab(preset, position_control=NO_ZERO_CURRENT_HOLDS)
    lab.run(scenario, duration_s=seconds)
    return scenario, lab.commands


def bare_physics(preset, scenario, commands, sample):
    """Return the RTF of the plant alone replaying ``commands`` (optionally + sample_io)."""
    plant = Plant(preset, load_mass_kg=scenario.load_mass_kg,
                  initial_positions=scenario.initial_positions,
                  initial_wire_on_reel=scenario.initial_wire_on_reel,
                  ground_height=scenario.ground_height, seed=0)
    period = scenarios.CONTROL_PERIOD_S
    start = time.perf_counter()
    for currents, winch in commands:
        if sample:
            plant.sample_io()
        plant.set_actuator_currents(currents)
        plant.set_winch_command(*winch)
        plant.step(period)
    return len(commands) * period / (time.perf_counter() - start)


def report(label, values):
    """Print every value, min and median."""
    print('%-50s %s   min %6.1f   median %6.1f' % (
        label, ' '.join('%6.1f' % v for v in values), min(values), statistics.median(values)))


def measure(preset, seconds, load, repeat):
    """Return {variant: [RTF per repeat]} (interleaved, so all see the same host load)."""
    scenario, commands = record_commands(preset, seconds, load)
    out = {'full': [], 'full_setup': [], 'bare': [], 'bare_io': [], 'full_guard': []}
    for _ in range(repeat):
        out['full'].append(full_lab(preset, seconds, load))
        out['full_guard'].append(full_lab(preset, seconds, load, stall_guard=True))
        out['full_setup'].append(full_lab(preset, seconds, load, with_setup=True))
        out['bare'].append(bare_physics(preset, scenario, commands, False))
        out['bare_io'].append(bare_physics(preset, scenario, commands, True))
    return out


def main(argv=None):
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='simulated seconds')
    parser.add_argument('--repeat', type=int, default=3, help='repeats')
    parser.add_argument('--preset', default='lab', choices=scenarios.PRESETS,
                        help='preset with the target (the other is printed too, '
                             'unless --only)')
    parser.add_argument('--only', action='store_true', help='only --preset')
    parser.add_argument('--load', type=float, default=16.0, help='load [kg]')
    parser.add_argument('--profile', action='store_true', help='cProfile one full-lab run')
    add_json_argument(parser)
    args = parser.parse_args(argv)
    presets = [args.preset] if args.only else [args.preset] + [
        p for p in scenarios.PRESETS if p != args.preset]
    for preset in presets:
        print('real-time factor (simulated s / wall s), first %g s of lab_day, preset %s, '
              '%g kg' % (args.seconds, preset, args.load))
        runs = measure(preset, args.seconds, args.load, args.repeat)
        report('full in-process lab (lab_day), closed loop', runs['full'])
        report('full in-process lab incl. building the cores', runs['full_setup'])
        report('bare physics: Plant.step, same commands', runs['bare'])
        report('bare physics + sample_io (sensor emulation)', runs['bare_io'])
        report('full lab with the stall guard and park rule (lab defaults)', runs['full_guard'])
        ratio = [b / f for b, f in zip(runs['bare'], runs['full'])]
        best = max(runs['full'])
        target = (50.0, '>=') if preset == args.preset else (None, None)
        figure('inprocess_rtf_%s' % preset,
               'in-process full lab, %g s lab_day (%s): RTF' % (args.seconds, preset),
               best, 'x', target[0], target[1],
               'closed loop, stall guard and park rule off %s; incl. building the cores %s; '
               'bare physics (same commands) %s; bare + sensor emulation %s; bare/full %s; '
               'closed loop with the stall guard and park rule %s' % (
                   describe(runs['full']), describe(runs['full_setup']),
                   describe(runs['bare']), describe(runs['bare_io']),
                   describe(ratio, '%.2f'), describe(runs['full_guard'])),
               args.json)
        figure('inprocess_bare_rtf_%s' % preset,
               'bare physics of the same run (%s, Plant.step only): RTF' % preset,
               max(runs['bare']), 'x', json_path=args.json)
    if args.profile:
        profiler = cProfile.Profile()
        profiler.enable()
        full_lab(args.preset, args.seconds, args.load)
        profiler.disable()
        pstats.Stats(profiler).sort_stats('tottime').print_stats(25)
    return 0


if __name__ == '__main__':
    sys.exit(main())
