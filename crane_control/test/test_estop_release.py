"""The estop release rule of PositionControlCore (ROS-free): no current step, no wind-up.

A standing arm is what the self-locking lab actuators leave after an estop: the joint
state does not change.  The rule (PositionControlCore.set_estop): the reference is re-held
at the measured position, g_hat = K_i xi goes back to the model's g and is held while the
currents fade in from 0 A over resume_ramp_s.
"""

import math

from crane_control.position_control import PositionControlCore
from crane_control.safety import HOLD_ESTOP

DEG = math.pi / 180.0
PERIOD = 0.01
#: a lab pose (inside the reference margins of the joint limits), the arm stuck there
Q_STUCK = (0.0, 40.0 * DEG, -70.0 * DEG)
STILL = (0.0, 0.0, 0.0)


def noise(k):
    """Return a deterministic, zero-mean estimate noise of the arm joints [rad] (< 0.05 deg)."""
    return (0.0, 0.03 * DEG * math.sin(0.7 * k), 0.03 * DEG * math.sin(1.3 * k + 1.0))


class Run:
    """Feeds a core samples every 10 ms."""

    def __init__(self, core):
        self.core = core
        self.k = 0
        self.outputs = []

    def sample(self, q=Q_STUCK, dq=STILL, noisy=True):
        self.k += 1
        n = noise(self.k) if noisy else (0.0, 0.0, 0.0)
        out = self.core.update(self.k * PERIOD, [q[i] + n[i] for i in range(3)], dq)
        self.outputs.append(out)
        return out

    def run(self, seconds, **kwargs):
        return [self.sample(**kwargs) for _ in range(int(round(seconds / PERIOD)))]


def wound_up_core(preset='lab', wound=True):
    """Return a core whose g_hat wound up against a stuck arm, then an estop engaged."""
    core = PositionControlCore.from_preset(preset, load_mass_kg=0.0)
    run = Run(core)
    run.run(0.5)
    # a target 2 deg above the stuck lower arm: the integral winds up for 4 s (< the 5 s
    # stall guard of the lab preset)
    core.set_target({1: Q_STUCK[1] + 2.0 * DEG, 2: Q_STUCK[2]})
    run.run(4.0)
    if wound:                           # the premise
        assert core.controller.gravity_estimate_m_s2 > 2.0 * core.controller.g
    core.set_estop(True)
    held = run.run(1.0)
    assert all(out.holding and out.hold_reason == HOLD_ESTOP for out in held)
    assert all(out.currents_a == (0.0, 0.0, 0.0) for out in held)
    return core, run


def test_release_into_a_standing_arm_has_no_current_step_and_no_wind_up():
    core, run = wound_up_core()
    wound = core.controller.gravity_estimate_m_s2
    g = core.controller.g
    holding, _ = core.controller.holding_currents(Q_STUCK)   # at g_hat = g, 0 kg
    # resuming the wound-up g_hat scales the holding current by g_hat / g (the law at
    # z = 0 is u = -Q^-1 Phi g_hat): the bound below is far under what that gives
    bound = 1.3 * abs(holding[1])
    assert abs(holding[1]) * wound / g > 1.5 * bound
    core.set_estop(False)
    after = run.run(4.0)          # below the park rule's 5 s: the arm is controlled
    assert not any(out.holding for out in after)
    lower = [out.currents_a[1] for out in after]
    # no step: the first command is the first step of the 0.5 s fade from 0 A
    fade_step = abs(holding[1]) * PERIOD / core.resume_ramp_s
    assert abs(lower[0]) <= 1.5 * fade_step
    # and none later (what changes from sample to sample is the law's answer to the noise)
    steps = [abs(b - a) for a, b in zip([0.0] + lower, lower)]
    assert max(steps) <= 0.2 * abs(holding[1]), max(steps)
    # no wind-up into the standing arm over 4 s
    assert max(abs(c) for c in lower) <= bound, (max(abs(c) for c in lower), holding[1])
    assert max(abs(out.currents_a[2]) for out in after) <= 1.3 * abs(holding[2]) + 0.05
    assert 0.8 * g <= core.controller.gravity_estimate_m_s2 <= 1.2 * g
    # the fade: g_hat held at g (xi' = 0) until the currents are fully faded in
    fade = after[:int(round(core.resume_ramp_s / PERIOD)) - 1]
    assert all(out.gravity_estimate_m_s2 == g and out.integral_frozen for out in fade)


def test_the_integral_is_held_through_the_fade_of_a_sagging_arm():
    """In thesis (no self-locking) the arm sags while the currents fade in: xi ignores it."""
    core, run = wound_up_core('thesis', wound=False)
    assert core.controller.gravity_estimate_m_s2 != core.controller.g
    g = core.controller.g
    core.set_estop(False)
    fade_samples = int(round(core.resume_ramp_s / PERIOD))
    q = list(Q_STUCK)
    fade = []
    for _ in range(fade_samples - 1):
        q[1] -= 0.02 * DEG                  # sagging 2 deg/s under the faded-in current
        fade.append(run.sample(q=tuple(q), dq=(0.0, -2.0 * DEG, 0.0), noisy=False))
    assert max(abs(out.z1[1]) for out in fade) > 0.5 * DEG       # an error to learn from
    assert all(out.gravity_estimate_m_s2 == g for out in fade)
    assert all(out.integral_frozen for out in fade)
    # after the fade the integral adapts again
    later = [run.sample(q=tuple(q), dq=STILL, noisy=False) for _ in range(20)]
    assert any(not out.integral_frozen for out in later)
    assert later[-1].gravity_estimate_m_s2 != g


def test_the_first_release_keeps_the_initial_state():
    """Scenarios start with an estop released before any control: nothing is reset."""
    for preset in ('lab', 'thesis'):
        core = PositionControlCore.from_preset(preset, load_mass_kg=16.0)
        fresh = PositionControlCore.from_preset(preset, load_mass_kg=16.0)
        initial = core.controller.gravity_estimate_m_s2
        core.set_estop(True)
        run = Run(core)
        run.run(0.5, noisy=False)
        core.set_estop(False)
        out = run.sample(noisy=False)
        assert not out.holding
        # no fade at the first start, the integral from its initial value (0 in thesis):
        # the same command as a core that never had an estop
        assert out.gravity_estimate_m_s2 == initial
        assert not out.integral_frozen
        expected = fresh.update(out.stamp_s, Q_STUCK, STILL)
        assert out.currents_a == expected.currents_a
        assert preset == 'thesis' or out.currents_a[1] != 0.0     # thesis: g_hat 0


def test_a_release_during_the_fade_of_a_stale_hold_and_a_second_estop():
    """Engaging again before the release was applied, then releasing: one rule, no step."""
    core, run = wound_up_core()
    core.set_estop(False)
    core.set_estop(True)             # before any sample: still engaged
    assert run.sample().currents_a == (0.0, 0.0, 0.0)
    core.set_estop(False)
    first = run.sample(noisy=False)
    assert core.controller.gravity_estimate_m_s2 == core.controller.g
    holding, _ = core.controller.holding_currents(Q_STUCK)
    assert abs(first.currents_a[1]) <= 1.5 * abs(holding[1]) * PERIOD / core.resume_ramp_s
