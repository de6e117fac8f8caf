"""Tests of the ROS-free position control cycle (crane_control.position_control).

The hold, fade-in, stop-sensor and load rules of its safety supervisor: test_safety.py.
"""

import math

from crane_control.backstepping import BacksteppingController
from crane_control.closed_loop import simulate
from crane_control.joint_state import parse_joint_state
from crane_control.position_control import PositionControlCore
from crane_control.reference import SineReference
from crane_control.safety import HOLD_STALE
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


def _move_with_a_hold(hold):
    """Start a 10 deg move of the lower arm, interrupt it at 0.5 s; return the core."""
    core = make_core(state_timeout_s=0.1)
    core.update(0.0, Q0, (0.0,) * 3, now_s=0.0)
    target = Q0[1] + 10 * DEG
    core.set_target({1: target})
    q = Q0
    for k in range(1, 51):                      # 0.5 s of the move: the arm follows
        out = core.update(0.01 * k, q, (0.0,) * 3, now_s=0.01 * k)
        q = (0.0, out.reference.position[1], Q0[2])
    reached = out.reference.position[1]
    assert Q0[1] < reached < target - 5 * DEG
    if hold == 'stale':
        assert core.watchdog(0.65) == HOLD_STALE          # a data gap of 0.15 s
    else:
        core.set_estop(True)
        assert core.update(0.51, (0.0, reached, Q0[2]), (0.0,) * 3, now_s=0.51).holding
        core.set_estop(False)
    return core, reached, target


def test_a_data_gap_in_a_move_resumes_it_from_the_measured_position():
    """Stale joint_states mid-move: re-held at the measured pose, then on to the target."""
    core, reached, target = _move_with_a_hold('stale')
    out = core.update(0.7, (0.0, reached, Q0[2]), (0.0,) * 3, now_s=0.7)
    assert not out.holding
    assert out.reference.position[1] == pytest.approx(reached, abs=1e-3 * DEG)  # no jump
    positions = []
    for k in range(71, 400):
        out = core.update(0.01 * k, (0.0, out.reference.position[1], Q0[2]), (0.0,) * 3,
                          now_s=0.01 * k)
        positions.append(out.reference.position[1])
    assert positions[-1] == pytest.approx(target)          # the move went on to its target
    assert all(b >= a for a, b in zip(positions, positions[1:]))   # from rest, no jump back


def test_an_estop_in_a_move_drops_it():
    """Estop mid-move: released, the arm holds where it stopped (no motion of its own)."""
    core, reached, target = _move_with_a_hold('estop')
    for k in range(52, 300):
        out = core.update(0.01 * k, (0.0, reached, Q0[2]), (0.0,) * 3, now_s=0.01 * k)
    assert not out.holding and out.reference.position[1] == pytest.approx(reached)
    # and a gap during the estop does not bring the dropped move back
    core, reached, target = _move_with_a_hold('stale')
    core.set_estop(True)
    core.set_estop(False)
    for k in range(70, 300):
        out = core.update(0.01 * k, (0.0, reached, Q0[2]), (0.0,) * 3, now_s=0.01 * k)
    assert out.reference.position[1] == pytest.approx(reached)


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


def test_a_hold_before_any_control_reports_the_measured_joints_as_reference():
    """Estop from the start: the status reference is q, not the initial (clamped) target."""
    core = make_core()
    core.set_estop(True)
    q = (0.1, 45.0 * DEG, -45.0 * DEG)
    held = [core.update(k * 0.01, q, (0.0,) * 3) for k in range(3)]
    assert all(o.holding and o.reference.position == pytest.approx(q) for o in held)
    core.set_estop(False)
    first = core.update(0.03, q, (0.0,) * 3)
    assert not first.holding and first.reference.position == pytest.approx(q)


def test_absurd_references_are_rejected_and_the_law_never_commands_nan():
    """Input fuzzing found it: v = -1e308, a = 1e308 extrapolated to inf - inf = NaN currents."""
    core = make_core()
    core.update(0.0, Q0, (0.0, 0.0, 0.0))
    for kwargs, match in (
            (dict(velocities_rad_s={1: -1e308}, accelerations_rad_s2={1: 1e308}), 'velocities'),
            (dict(velocities_rad_s={1: 0.0}, accelerations_rad_s2={1: 1e3}), 'accelerations'),
            (dict(velocities_rad_s={1: 25.0}), 'velocities')):
        with pytest.raises(ValueError, match=match):
            core.set_stream(0.0, {1: Q0[1]}, **kwargs)
    with pytest.raises(ValueError, match='positions'):
        core.set_target({2: 7.0})
    core.set_stream(0.0, {1: Q0[1]}, {1: 20.0}, {1: 100.0})     # at the bounds: taken
    out = core.update(0.01, Q0, (0.0, 0.0, 0.0))
    assert all(math.isfinite(c) and abs(c) <= 7.0 for c in out.currents_a)
    # the law itself: a finite but absurd reference overflows -> ValueError, xi kept
    law = core.controller
    g_hat = law.gravity_estimate_m_s2
    with pytest.raises(ValueError, match='non-finite forces'):
        law.step(0.01, Q0, (0.0, 0.0, 0.0), (Q0, (0.0, -1e308, -1e308), (0.0, 1e308, 1e308)))
    assert law.gravity_estimate_m_s2 == g_hat


def test_a_finite_but_impossible_state_is_rejected_not_a_crash():
    """joint_states of 1e308 rad/s: a ValueError the node counts, never an OverflowError.

    The law squares the errors (backstepping.py); without the range check a forged finite
    sample raised OverflowError out of the node's callback.  Random samples mixing states
    inside the range with extreme ones: each extreme one is rejected, every output is
    finite and within the 7 A limit.
    """
    import random
    core = PositionControlCore.from_preset('lab')
    rng = random.Random(0)
    extreme = [1e308, -1e308, 1e200, 1e10, -1e10, 1e5]
    rejected = 0
    t = 0.0
    for _ in range(2000):
        t += 0.01
        q = [rng.choice(extreme + [rng.uniform(-1.0, 1.0)] * 6) for _ in range(3)]
        dq = [rng.choice(extreme + [rng.uniform(-1.0, 1.0)] * 6) for _ in range(3)]
        try:
            out = core.update(t, q, dq)
        except ValueError as error:
            assert 'beyond' in str(error)
            rejected += 1
            continue
        assert all(math.isfinite(c) and abs(c) <= 7.0 + 1e-9 for c in out.currents_a)
    assert rejected > 500
