"""Tests of the winch controller core (modes, limits, estop, staleness, goals, results).

The soft-landing law itself is tested in test_soft_landing.py; these tests drive the
node-level core (WinchControlCore) the way the node does: one update per feedback
sample of a simulated winch (WinchModel, exact exponential step, 10 ms samples with
1 ms physics, brake = reel locked, ground contact -> slack wire flag).
"""

import math
import re

import numpy as np
import pytest

from crane_description.parameters import load_parameters
from crane_description.winch_model import WinchModel
from crane_winch.commands import (BRAKE, COMMAND_BRAKE, COMMAND_SPEED, COMMAND_VOLTAGE,
                                  MODE_BRAKE, MODE_MANUAL, MODE_SOFT_LANDING)
from crane_common.parameter_schema import node_parameters
from crane_winch.settings import check_settings, default_settings
from crane_winch.winch_control import WinchControlCore

LAB = WinchModel(load_parameters('lab'))
THESIS = WinchModel(load_parameters('thesis'))


class WinchSim:
    """A winch on WinchModel: brake locks the reel, a load lands ``ground_distance_m`` below."""

    def __init__(self, model, load_mass_kg, wire_on_reel_m, ground_distance_m=None,
                 current_a=0.0, physics_dt=1e-3, period=0.01):
        self.model = model
        self.mass = load_mass_kg
        self.L, self.rate, self.i = wire_on_reel_m, 0.0, current_a
        self.contact = None if ground_distance_m is None else wire_on_reel_m - ground_distance_m
        self.landed = False
        self.touchdown_speed = None
        self.h = physics_dt
        self.substeps = int(round(period / physics_dt))
        self.t = 0.0
        self.period = period
        self.braked = True

    def feedback(self):
        return dict(wire_on_reel=self.L, wire_speed=-self.rate, motor_current=self.i,
                    slack_wire=self.landed, brake_engaged=self.braked)

    def apply(self, command):
        self.braked = command.mode == COMMAND_BRAKE
        for _ in range(self.substeps):
            if self.braked:
                self.rate = 0.0
                self.i = self.model.step_current(self.i, self.L, 0.0, 0.0, self.h)
                continue
            assert command.mode == COMMAND_VOLTAGE
            assert abs(command.voltage) <= 24.0
            mass = 0.0 if self.landed else self.mass
            L0, r0 = self.L, self.rate
            self.L, self.rate, self.i = self.model.step(self.L, self.rate, self.i,
                                                        command.voltage, mass, self.h)
            if self.contact is not None and not self.landed and self.L <= self.contact:
                self.landed = True
                frac = (L0 - self.contact) / (L0 - self.L)
                self.touchdown_speed = -(r0 + frac * (self.rate - r0))
        self.t += self.period


def step(core, sim):
    """One sample: feedback -> core -> command -> plant; return the command."""
    command = core.update(sim.t, sim.t, **sim.feedback())
    assert math.isfinite(command.voltage) and math.isfinite(command.speed)
    sim.apply(command)
    return command


def run_landing(core, sim, distance, duration, **goal):
    step(core, sim)
    assert core.start_landing(distance, now_s=sim.t, **goal) is None
    log = []
    while sim.t < duration and core.landing_active:
        command = step(core, sim)
        if core.landing_active:
            log.append((sim.t, command.voltage, core.status['path_error'],
                        core.status['speed_error'], core.status['speed_reference'],
                        core.landing.s))
    result = core.pop_landing_result()
    assert result is not None and not core.landing_active
    return result, np.array(log)


# ----------------------------------------------------------------- settings and config
def preset_settings(preset):
    """Return the settings of ``preset``: the schema defaults, then the preset's file."""
    return node_parameters('crane_winch', 'winch_controller', preset).as_dict()


def test_the_thesis_preset_is_the_appendix_soft_landing():
    """ERRATA D decision table: A.3 law, u_max 0.5 m/s, A.5 ends and derivatives."""
    lab, thesis = preset_settings('lab'), preset_settings('thesis')
    assert lab == dict(default_settings(), preset='lab')
    changed = {k: (lab[k], thesis[k]) for k in lab if lab[k] != thesis[k]}
    assert changed == {'preset': ('lab', 'thesis'), 'load_mass': (0.0, 16.0),
                       'soft_landing_law': ('derived', 'thesis'),
                       'profile.max_speed': (0.1, 0.5), 'profile.ends': ('lab', 'thesis'),
                       'profile.thesis_derivatives': (False, True),
                       'touchdown.detector': (True, False)}


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
def test_defaults_are_valid(preset):
    assert check_settings(preset_settings(preset)) is None


@pytest.mark.parametrize('changes, match', [
    ({'gains.p1': 0.0}, r'gains.p1 must be in'),
    ({'gains.a2': 5.0}, r'gains.a2 must be in'),
    ({'profile.f': 1.0}, r'profile.f must be in'),         # 0 < f < 1 (eq. 4.22)
    ({'profile.f': 1.5}, r'profile.f must be in'),
    ({'profile.f': 0.0}, r'profile.f must be in'),
    ({'profile.f': -0.2}, r'profile.f must be in'),
    ({'profile.f': float('nan')}, r'profile.f must be finite'),
    ({'profile.max_speed': 0.0}, r'profile.max_speed must be in'),
    ({'voltage_limit': 30.0}, r'voltage_limit must be in'),
    ({'gains.a3': float('nan')}, r'gains.a3 must be finite'),
    ({'soft_landing_law': 'magic'}, r'soft_landing_law must be one of'),
    ({'touchdown.fraction': 0.8}, r'touchdown.fraction must be < touchdown.arm_fraction'),
    ({'profile.touchdown_speed': 0.2}, r'touchdown_speed must be <= profile.max_speed'),
    ({'profile.a2': 1e-7}, r'profile.a2 must be in'),
])
def test_invalid_settings_rejected_with_reason_old_values_stay(changes, match):
    core = WinchControlCore()
    before = dict(core.settings)
    with pytest.raises(ValueError, match=match):
        core.apply_settings(changes)
    assert core.settings == before
    with pytest.raises(ValueError, match=match):
        WinchControlCore(changes)


def test_runtime_gain_change_reaches_active_landing():
    core = WinchControlCore({'load_mass': 16.0})
    sim = WinchSim(LAB, 16.0, 90.0)
    step(core, sim)
    assert core.start_landing(1.0, now_s=sim.t) is None
    core.apply_settings({'gains.a1': -20.0})
    assert core.landing.a1 == -20.0


# ----------------------------------------------------------------- brake, staleness
def test_starts_braked_and_brakes_without_or_with_stale_feedback():
    core = WinchControlCore()
    assert core.mode == MODE_BRAKE
    assert core.watchdog(0.0) is BRAKE                      # no feedback yet
    core.update(1.0, 1.0, 90.0, 0.0, 0.0)
    assert core.watchdog(1.05) is None
    core.set_speed_reference(0.05, 1.05)
    assert core.mode == MODE_MANUAL
    assert core.watchdog(1.2).mode == COMMAND_BRAKE          # 0.2 s > feedback_timeout 0.1
    assert core.mode == MODE_BRAKE and 'stale' in core.message


def test_rejected_samples():
    core = WinchControlCore()
    core.update(0.0, 1.0, 90.0, 0.0, 0.0)
    core.set_speed_reference(0.05, 0.0)
    command = core.update(0.01, 1.01, 90.0, 0.0, 0.0)
    assert command.mode == COMMAND_VOLTAGE
    for args, match in (((0.02, 1.02, float('nan'), 0.0, 0.0), 'wire_on_reel is not finite'),
                        ((0.02, 1.02, 90.0, float('inf'), 0.0), 'wire_speed is not finite'),
                        ((0.02, 1.0, 90.0, 0.0, 0.0), 'older than the previous'),
                        ((0.02, 1.02, 500.0, 0.0, 0.0), 'outside')):
        with pytest.raises(ValueError, match=match):
            core.update(*args)
    # fresh: the last command is repeated; stale: brake
    assert core.command_for_rejected_sample(0.05) is command
    assert core.command_for_rejected_sample(0.5).mode == COMMAND_BRAKE


def test_nan_speed_reference_stops():
    core = WinchControlCore()
    core.update(0.0, 0.0, 90.0, 0.0, 0.0)
    assert core.set_speed_reference(0.05, 0.0) is None
    assert 'not finite' in core.set_speed_reference(float('nan'), 0.01)
    assert core.speed_reference == 0.0
    assert 'clipped' in core.set_speed_reference(5.0, 0.02)
    assert core.speed_reference == pytest.approx(0.15)


# ----------------------------------------------------------------- manual mode
@pytest.mark.parametrize('mass, reference', [(0.0, 0.1), (16.0, 0.1), (16.0, -0.08),
                                             (6.0, 0.03)])
def test_manual_speed_followed_then_brake_within_half_a_second(mass, reference):
    core = WinchControlCore({'load_mass': mass})
    sim = WinchSim(LAB, mass, 80.0)
    step(core, sim)
    core.set_speed_reference(reference, sim.t)
    assert core.mode == MODE_MANUAL
    while sim.t < 3.0:
        core.set_speed_reference(reference, sim.t)     # teleop streams its reference
        step(core, sim)
    assert -sim.rate == pytest.approx(reference, rel=0.1)
    assert core.status['mode_name'] == 'manual'
    stop = sim.t
    core.set_speed_reference(0.0, sim.t)
    while core.mode != MODE_BRAKE:
        step(core, sim)
        assert sim.t - stop < 0.5
    assert step(core, sim).mode == COMMAND_BRAKE and sim.braked


def test_manual_reference_timeout_stops():
    core = WinchControlCore()
    sim = WinchSim(LAB, 0.0, 80.0)
    step(core, sim)
    core.set_speed_reference(0.05, sim.t)
    while sim.t < 1.2 and core.mode == MODE_MANUAL:
        step(core, sim)
    assert core.mode == MODE_BRAKE and 'stopping' not in core.message
    assert 0.5 < sim.t < 1.0


def test_manual_speed_mode_hands_reference_to_motor_controller():
    core = WinchControlCore({'manual.command_mode': 'speed'})
    core.update(0.0, 0.0, 80.0, 0.0, 0.0)
    core.set_speed_reference(0.07, 0.0)
    command = core.update(0.01, 0.01, 80.0, 0.0, 0.0)
    assert (command.mode, command.speed) == (COMMAND_SPEED, 0.07)


@pytest.mark.parametrize('reference, start', [(0.12, None), (-0.12, None)])
def test_manual_never_passes_the_wire_limits(reference, start):
    core = WinchControlCore({'load_mass': 16.0})
    low, high = core.min_wire_on_reel, core.max_wire_on_reel
    assert low == pytest.approx(3 * math.pi * LAB.empty_reel_diameter)    # 3 wraps
    sim = WinchSim(LAB, 16.0, low + 0.3 if reference > 0 else high - 0.3)
    step(core, sim)
    for _ in range(800):
        core.set_speed_reference(reference, sim.t)
        step(core, sim)
        assert low - 1e-4 <= sim.L <= high + 1e-4
    assert core.mode == MODE_BRAKE and 'limit' in core.message
    assert abs(sim.L - (low if reference > 0 else high)) < 0.01


# ----------------------------------------------------------------- goals
@pytest.mark.parametrize('goal, match', [
    (dict(distance=-1.0), 'distance must be > 0'),
    (dict(distance=0.0), 'distance must be > 0'),
    (dict(distance=float('nan')), 'distance must be finite'),
    (dict(distance=95.0), 'beyond the wire'),
    (dict(distance=1.0, max_speed=-0.1), 'max_speed must be >= 0'),
    (dict(distance=1.0, max_speed=float('inf')), 'max_speed must be finite'),
    (dict(distance=1.0, profile_a2=-0.5), 'shape_a2 must be > 0'),
    (dict(distance=1.0, max_speed=0.005), r'end_speed must be in \(0, u_max'),
])
def test_bad_goals_rejected_with_reason(goal, match):
    core = WinchControlCore()
    core.update(0.0, 0.0, 90.0, 0.0, 0.0)
    reason = core.check_goal(now_s=0.0, **goal)
    assert reason is not None and re.search(match, reason), reason
    assert core.start_landing(now_s=0.0, **goal) == reason
    assert core.mode == MODE_BRAKE


def test_goals_rejected_without_feedback_during_estop_and_while_running():
    core = WinchControlCore()
    assert 'no io/winch feedback' in core.check_goal(1.0)
    core.update(0.0, 0.0, 90.0, 0.0, 0.0)
    assert 'stale' in core.check_goal(1.0, now_s=1.0)
    core.set_estop(True)
    assert 'estop' in core.check_goal(1.0, now_s=0.0)
    core.set_estop(False)
    assert core.start_landing(1.0, now_s=0.0) is None
    assert core.mode == MODE_SOFT_LANDING
    assert 'already running' in core.check_goal(1.0, now_s=0.0)


# ----------------------------------------------------------------- soft landing, lab preset
@pytest.mark.parametrize('mass, distance, mass_factor', [
    (16.0, 1.0, 1.0), (16.0, 12.0, 1.0), (6.0, 1.0, 1.0), (0.0, 1.0, 1.0),
    (16.0, 1.0, 1.2), (16.0, 1.0, 0.8)])
def test_lab_soft_landing_from_the_brake(mass, distance, mass_factor):
    """Touchdown <= 0.02 m/s, path error <= 5 mm, |V| <= 24 V, then brake (10 ms samples)."""
    core = WinchControlCore({'load_mass': mass * mass_factor})
    sim = WinchSim(LAB, mass, 99.0, ground_distance_m=distance)   # current 0: from the brake
    result, log = run_landing(core, sim, distance, 200.0)
    assert sim.touchdown_speed is not None and sim.touchdown_speed <= 0.02
    assert np.max(np.abs(log[:, 1])) <= 24.0
    assert result.state == 'succeeded' and result.success
    assert result.max_path_error <= 5e-3
    # the result's maxima: over the lowering, from the landing's first sample to touchdown
    # (log rows are stamped at the end of their sample, t = stamp + period)
    lowering = log[:, 0] < log[0, 0] + result.duration - 1e-9
    assert result.max_path_error == pytest.approx(np.max(np.abs(log[lowering, 2])), rel=1e-12)
    assert result.max_speed_error == pytest.approx(np.max(np.abs(log[lowering, 3])), rel=1e-12)
    # from the brake the profile starts at the 0.01 m/s touchdown speed: the first sample's
    # speed error is that (README), and the speed error stays <= 0.02 m/s
    assert math.isfinite(result.max_speed_error)
    assert abs(log[0, 3]) == pytest.approx(0.01, abs=1e-9)
    assert 0.01 - 1e-9 <= result.max_speed_error <= 0.02
    assert core.mode == MODE_BRAKE and sim.braked
    # every load lands on the slack flag, the empty hook (0 kg: no tension to lose) too
    assert result.landed and 'slack wire' in result.message
    assert result.touchdown_speed == pytest.approx(sim.touchdown_speed, abs=1e-3)
    slack = default_settings()['touchdown.landing_slack']
    assert result.distance_lowered == pytest.approx(distance + slack, abs=0.002)
    # the result's duration ends at touchdown; the run goes on while the slack pays out
    assert sim.t - result.duration == pytest.approx(slack / 0.01, abs=0.6)
    contact = 99.0 - distance
    assert contact - slack - 0.002 < sim.L < contact - slack + 0.001  # slack, not lifted


def test_touchdown_by_the_tension_detector_without_slack_flag():
    core = WinchControlCore({'load_mass': 16.0, 'touchdown.use_slack_flag': False})
    sim = WinchSim(LAB, 16.0, 95.0, ground_distance_m=1.0)
    result, _ = run_landing(core, sim, 1.0, 60.0)
    assert result.landed and 'tension detector' in result.message
    assert result.touchdown_speed == pytest.approx(sim.touchdown_speed, abs=2e-3)
    slack = default_settings()['touchdown.landing_slack']
    assert 95.0 - 1.0 - slack - 0.01 < sim.L < 95.0 - 1.0   # the landing slack, then brake


def test_goal_profile_overrides():
    core = WinchControlCore({'load_mass': 16.0})
    sim = WinchSim(LAB, 16.0, 95.0)
    step(core, sim)
    assert core.start_landing(0.5, max_speed=0.05, profile_a3=0.1, now_s=sim.t) is None
    profile = core.landing.profile
    assert (profile.u_max, profile.shape_a1, profile.shape_a3) == (0.05, 0.01, 0.1)
    core.cancel_landing()
    core.pop_landing_result()
    sim = WinchSim(LAB, 16.0, 95.0, ground_distance_m=1.5)
    result, log = run_landing(core, sim, 1.5, 60.0, max_speed=0.05)
    assert np.max(log[:, 4]) == pytest.approx(0.05, abs=1e-3)
    assert result.landed


def test_estop_during_landing_brakes_at_once_and_aborts():
    core = WinchControlCore({'load_mass': 16.0})
    sim = WinchSim(LAB, 16.0, 95.0, ground_distance_m=1.0)
    step(core, sim)
    core.start_landing(1.0, now_s=sim.t)
    while sim.t < 3.0:
        step(core, sim)
    assert core.set_estop(True, sim.t).mode == COMMAND_BRAKE
    result = core.pop_landing_result()
    assert result.state == 'aborted' and not result.success and 'estop' in result.message
    assert step(core, sim).mode == COMMAND_BRAKE
    core.set_speed_reference(0.05, sim.t)                    # ignored while estop
    assert step(core, sim).mode == COMMAND_BRAKE and core.status['estop']


def test_stale_feedback_during_landing_aborts():
    core = WinchControlCore({'load_mass': 16.0})
    sim = WinchSim(LAB, 16.0, 95.0)
    step(core, sim)
    core.start_landing(1.0, now_s=sim.t)
    step(core, sim)
    assert core.watchdog(sim.t + 0.2).mode == COMMAND_BRAKE
    result = core.pop_landing_result()
    assert result.state == 'aborted' and 'stale' in result.message


def test_cancel_decelerates_then_brakes():
    core = WinchControlCore({'load_mass': 16.0})
    sim = WinchSim(LAB, 16.0, 95.0)
    step(core, sim)
    core.start_landing(5.0, now_s=sim.t)
    while sim.t < 8.0:
        step(core, sim)
    assert -sim.rate == pytest.approx(0.1, abs=0.005)
    core.cancel_landing()
    cancel = sim.t
    speeds = []
    while core.landing_active:
        step(core, sim)
        speeds.append(-sim.rate)
    result = core.pop_landing_result()
    assert result.state == 'canceled' and 'canceled' in result.message
    assert 0.15 < sim.t - cancel < 0.6                      # 0.1 m/s at 0.5 m/s^2
    assert max(abs(np.diff(speeds))) < 0.02                  # no jerk to the brake
    assert sim.braked


# ----------------------------------------------------------------- thesis preset (ERRATA 36-44)
def test_thesis_preset_reproduces_sec_4_2_5():
    """Appendix plant and law, 16 kg, u_max 0.5 m/s, s in [0, 3], i(0) = 0 (1e-4 s samples)."""
    core = WinchControlCore(dict(preset_settings('thesis'), control_period=1e-4,
                                 path_end_timeout=1.0))
    assert core.settings['soft_landing_law'] == 'thesis'
    sim = WinchSim(THESIS, 16.0, 100.0, physics_dt=1e-4, period=1e-4)
    result, log = run_landing(core, sim, 3.0, 40.0)
    t, voltage, path_error, speed_error, speed_reference, s = log.T
    running = s < 3.0 - 1e-9                                  # before s saturates at s2
    late = (t > 0.5) & running
    assert np.max(np.abs(path_error)) < 6e-3                  # ref 5.84 mm ...
    assert t[np.argmax(np.abs(path_error))] < 0.5             # ... at the start
    assert np.max(np.abs(path_error[late])) < 1.5e-3          # ref 1.16 mm
    assert np.max(np.abs(speed_error[late])) < 0.02           # ref 0.0189 m/s
    assert np.all(np.abs(voltage) <= 24.0)
    assert speed_reference[-1] == pytest.approx(7.95e-3, abs=1e-4)   # v(s2) still fed
    assert speed_error[-1] == pytest.approx(-7.95e-3, abs=3e-4)      # wire stopped (ERRATA 44)
    assert path_error[-1] == pytest.approx(-1.7e-3, abs=2e-4)
    assert result.success and not result.landed and 'without touchdown' in result.message


def test_source_restart_during_landing_aborts_safely_and_carries_on():
    """Issue 24.8: io/winch stamps start again from 0 in a landing (a replay, a driver restart).

    The landing is aborted with a result naming the restart, the winch brakes, and the
    new source's samples are taken (before: every one was 'older than the previous').
    """
    core = WinchControlCore({'load_mass': 16.0})
    sim = WinchSim(LAB, 16.0, 95.0, ground_distance_m=1.0)
    sim.t = 50.0
    step(core, sim)
    core.start_landing(1.0, now_s=sim.t)
    while sim.t < 53.0:
        step(core, sim)
    assert core.landing_active and core.status['wire_speed'] > 0.0
    feedback = sim.feedback()
    with pytest.raises(ValueError, match='older than the previous'):
        core.update(sim.t, 0.0, **feedback)          # without the restart: rejected
    assert core.restart_source().mode == COMMAND_BRAKE
    result = core.pop_landing_result()
    assert result.state == 'aborted' and not result.success and not result.landed
    assert 'source restarted' in result.message
    assert result.duration == pytest.approx(3.0, abs=0.02)   # on the old stamps
    # the new source from 0: taken, braked, the sample period is the nominal one
    for k in range(5):
        command = core.update(sim.t, 0.01 * k, **feedback)
        assert command.mode == COMMAND_BRAKE
    assert core.sample_period == pytest.approx(0.01)
    assert core.mode == MODE_BRAKE and 'source restarted' in core.message
    # a new goal starts from here on the new stamps
    assert core.start_landing(0.5, now_s=sim.t) is None


def test_source_restart_in_manual_mode_brakes_then_manual_again():
    core = WinchControlCore({'load_mass': 16.0})
    sim = WinchSim(LAB, 16.0, 95.0)
    step(core, sim)
    for _ in range(100):
        core.set_speed_reference(0.05, sim.t)       # the teleop's stream
        command = step(core, sim)
    assert core.mode == MODE_MANUAL and command.mode == COMMAND_VOLTAGE
    core.restart_source()
    assert core.mode == MODE_BRAKE and core.speed_loop.integrator_v == 0.0
    sim.t = 0.0
    assert step(core, sim).mode == COMMAND_BRAKE
    voltages = []
    for _ in range(100):
        core.set_speed_reference(0.05, sim.t)
        assert core.mode == MODE_MANUAL
        voltages.append(step(core, sim).voltage)
    assert all(abs(v) <= 24.0 for v in voltages) and sim.rate < 0.0   # paying out again
