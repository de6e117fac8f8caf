"""Tests of the ROS-free position control cycle (crane_control.position_control)."""

import math

from crane_control.backstepping import BacksteppingController
from crane_control.closed_loop import simulate
from crane_control.position_control import (HOLD_ESTOP, HOLD_NO_DATA, HOLD_STALE,
                                            parse_joint_state, PositionControlCore)
from crane_control.reference import SineReference
import numpy as np
import pytest

DEG = math.pi / 180.0
Q0 = (0.0, 45.0 * DEG, -45.0 * DEG)
NAMES = ['base_joint', 'lower_arm_joint', 'upper_arm_joint']


class StreamedCore:
    """Adapter: the core fed by a stream, with the controller's step() signature."""

    def __init__(self, core):
        self.core = core
        self.t = 0.0

    def step(self, dt, q, dq, ref):
        if self.core.started:
            self.core.set_stream(self.t, dict(enumerate(ref.position)),
                                 dict(enumerate(ref.velocity)),
                                 dict(enumerate(ref.acceleration)))
        out = self.core.update(self.t, q, dq)
        if self.t == 0.0:  # first sample: initial hold, then the stream from t = 0
            self.core.set_stream(0.0, dict(enumerate(ref.position)),
                                 dict(enumerate(ref.velocity)),
                                 dict(enumerate(ref.acceleration)))
        self.t += dt
        return out


def test_core_gives_the_same_numbers_as_the_bare_controller():
    """In-process lab and node share the core: the sine run matches the bare law."""
    sine = SineReference(Q0, (0.0, 5 * DEG, 5 * DEG), math.pi / 4)
    bare = BacksteppingController.from_preset('thesis', load_mass_kg=16.0,
                                              control_period_s=0.01)
    log_bare = simulate(bare.model, bare, sine, 3.0, Q0, load_mass_kg=16.0)
    core = PositionControlCore.from_preset('thesis', load_mass_kg=16.0,
                                           limit_margin_rad=0.0)
    adapter = StreamedCore(core)
    log_core = simulate(core.controller.model, adapter, sine, 3.0, Q0, load_mass_kg=16.0)
    # the first sample holds the measured position (= q0 = the sine at t = 0)
    np.testing.assert_allclose(log_core.currents_a[1:], log_bare.currents_a[1:], atol=1e-9)
    np.testing.assert_allclose(log_core.q, log_bare.q, atol=1e-9)


def make_core(**kwargs):
    return PositionControlCore.from_preset('lab', load_mass_kg=0.0, **kwargs)


def test_holds_before_data_estop_and_stale_and_recovers_without_reference_jump():
    core = make_core(state_timeout_s=0.1)
    assert core.hold_reason == HOLD_NO_DATA
    first = core.update(1.0, Q0, (0.0,) * 3, now_s=1.0)
    assert not first.holding and first.reference.position == pytest.approx(Q0)
    core.set_estop(True)
    held = core.update(1.01, Q0, (0.0,) * 3, now_s=1.01)
    assert held.holding and held.hold_reason == HOLD_ESTOP and held.currents_a == (0.0,) * 3
    g_hat = held.gravity_estimate_m_s2
    core.set_estop(False)
    moved = (0.0, Q0[1] + 1 * DEG, Q0[2])
    out = core.update(1.02, moved, (0.0,) * 3, now_s=1.02)
    assert out.reference.position == pytest.approx(moved)  # re-held at the measured pose
    assert out.gravity_estimate_m_s2 == g_hat              # integral state kept
    assert core.watchdog(1.1) == ''
    assert core.watchdog(1.13) == HOLD_STALE and core.holding
    out = core.update(1.5, Q0, (0.0,) * 3, now_s=1.5)
    assert not out.holding and out.z1 == pytest.approx((0.0,) * 3)


def test_unmeasured_base_gets_zero_current_and_pending_target_applies():
    core = make_core()
    core.set_target({1: Q0[1] + 5 * DEG})
    out = core.update(0.0, (0.3,) + Q0[1:], (0.0,) * 3, present=(False, True, True))
    assert out.currents_a[0] == 0.0 and out.z1[0] == 0.0
    for k in range(1, 200):
        out = core.update(0.01 * k, (0.0,) + Q0[1:], (0.0,) * 3, present=(False, True, True))
    assert out.reference.position[1] > Q0[1] + 4 * DEG
    assert out.reference.velocity[1] <= math.radians(8.0) + 1e-12


def test_upper_stop_freezes_the_reference():
    core = make_core()
    core.update(0.0, Q0, (0.0,) * 3)
    core.set_target({1: Q0[1] + 5 * DEG})
    core.set_stop_sensors((False,) * 3, (False, True, False))
    for k in range(1, 100):
        out = core.update(0.01 * k, Q0, (0.0,) * 3)
        assert out.reference.position[1] <= Q0[1]


@pytest.mark.parametrize('names, positions, velocities, match', [
    (NAMES, [0.0, 1.0], [0.0, 0.0, 0.0], 'positions'),
    (NAMES, [0.0, 1.0, 0.0], [], 'velocities'),
    (['base_joint', 'elbow', 'upper_arm_joint'], [0.0] * 3, [0.0] * 3, 'unknown joint'),
    (NAMES[:2], [0.0] * 2, [0.0] * 2, 'missing joint'),
    (NAMES, [0.0, float('nan'), 0.0], [0.0] * 3, 'not finite'),
    (['lower_arm_joint'] * 2, [0.0] * 2, [0.0] * 2, 'duplicate'),
    # regression: 1e300 rad overflowed the law and killed the node (input fuzzing)
    (NAMES, [0.0, 1e300, 0.0], [0.0] * 3, 'out of range'),
    (NAMES, [0.0, 0.5, 0.0], [0.0, -1e6, 0.0], 'out of range'),
])
def test_parse_joint_state_rejects(names, positions, velocities, match):
    with pytest.raises(ValueError, match=match):
        parse_joint_state(names, positions, velocities)


def test_parse_joint_state_maps_by_name():
    q, dq, present = parse_joint_state(['upper_arm_joint', 'lower_arm_joint'], [-0.5, 0.7],
                                       [0.1, 0.2])
    assert q == (0.0, 0.7, -0.5) and dq == (0.0, 0.2, 0.1) and present == (False, True, True)


def test_sample_time_must_increase():
    core = make_core()
    core.update(1.0, Q0, (0.0,) * 3)
    with pytest.raises(ValueError, match='not after'):
        core.update(1.0, Q0, (0.0,) * 3)


@pytest.mark.parametrize('hold', ['stale', 'estop'])
def test_currents_fade_in_after_a_hold(hold):
    """Recovery without a jump: after a hold the currents ramp over resume_ramp_s."""
    # lab: the gravity estimate starts at g, so holding needs current at once
    core = PositionControlCore.from_preset('lab', load_mass_kg=16.0, resume_ramp_s=0.5)
    q = (0.0, math.radians(45.0), math.radians(-45.0))
    for k in range(50):
        steady = core.update(0.01 * k, q, (0.0,) * 3)
    assert not steady.holding and abs(steady.currents_a[1]) > 1.0
    if hold == 'stale':
        assert core.watchdog(0.49 + 0.2) == 'joint_states stale'
    else:
        core.set_estop(True)
        held = [core.update(0.5 + 0.01 * k, q, (0.0,) * 3) for k in range(20)]
        assert all(out.holding and out.currents_a == (0.0,) * 3 for out in held)
        core.set_estop(False)
    resumed = [core.update(0.7 + 0.01 * k, q, (0.0,) * 3) for k in range(60)]
    lower = [out.currents_a[1] for out in resumed]
    steps = [abs(b - a) for a, b in zip([0.0] + lower, lower)]
    assert max(steps) <= abs(steady.currents_a[1]) * 0.03, 'the current must not jump'
    assert lower[-1] == pytest.approx(steady.currents_a[1], rel=0.05)


def test_fade_in_advances_per_command_not_over_a_gap_in_the_stamps():
    """Regression (fault injection): a 0.33 s stall after resuming skipped most of the fade."""
    core = PositionControlCore.from_preset('lab', load_mass_kg=16.0, resume_ramp_s=0.5)
    q = (0.0, math.radians(45.0), math.radians(-45.0))
    for k in range(50):
        steady = core.update(0.01 * k, q, (0.0,) * 3)
    assert core.watchdog(0.49 + 0.2) == 'joint_states stale'
    first = core.update(0.70, q, (0.0,) * 3)
    after_gap = core.update(1.03, q, (0.0,) * 3)     # the next sample 0.33 s later
    full = abs(steady.currents_a[1])
    assert abs(first.currents_a[1]) == pytest.approx(full * 0.02, rel=0.1)
    assert abs(after_gap.currents_a[1] - first.currents_a[1]) <= full * 0.03
    rest = [core.update(1.04 + 0.01 * k, q, (0.0,) * 3) for k in range(60)]
    assert rest[-1].currents_a[1] == pytest.approx(steady.currents_a[1], rel=0.05)


def test_target_sent_while_holding_survives_the_rehold():
    """Regression (fault injection): a target sent during a stale hold was lost on resume."""
    core = PositionControlCore.from_preset('lab', load_mass_kg=0.0)
    q = (0.0, math.radians(45.0), math.radians(-45.0))
    for k in range(10):
        core.update(0.01 * k, q, (0.0,) * 3)
    assert core.watchdog(0.5) == 'joint_states stale'
    core.set_target({1: math.radians(40.0)})
    out = None
    for k in range(200):
        out = core.update(0.6 + 0.01 * k, q, (0.0,) * 3)
    assert out.reference.position[1] < math.radians(44.0), 'the target must be followed'


def test_load_resting_ramps_the_mass_and_confirms_a_taut_wire():
    """Slack wire: the law's load ramps to 0 over load_transition_s; taut: after 0.5 s."""
    core = PositionControlCore.from_preset('lab', load_mass_kg=6.0)
    q, dq = [0.0, math.radians(45.0), math.radians(-45.0)], [0.0, 0.0, 0.0]
    t = 0.0
    core.update(t, q, dq, (True, True, True))
    assert core.controller.load_mass_kg == 6.0
    assert core.set_load_resting(True, t)
    masses = []
    for _ in range(120):
        t += 0.01
        core.update(t, q, dq, (True, True, True))
        masses.append(core.controller.load_mass_kg)
    assert masses[0] == pytest.approx(6.0 - 6.0 * 0.01 / core.load_transition_s)
    assert masses[49] == pytest.approx(3.0, abs=1e-9)          # half-way after 0.5 s
    assert masses[-1] == 0.0 and np.all(np.diff(masses) <= 0.0)
    # a taut wire for less than load_hang_confirm_s changes nothing
    assert not core.set_load_resting(False, t)
    assert not core.set_load_resting(False, t + 0.4)
    assert core.set_load_resting(True, t + 0.45) is False      # still resting
    assert not core.set_load_resting(False, t + 0.5)           # the taut time restarts
    assert core.set_load_resting(False, t + 1.01)
    assert not core.load_resting
    core.set_assumed_load_mass(8.0)                            # parameter: at once
    assert core.controller.load_mass_kg == 8.0
