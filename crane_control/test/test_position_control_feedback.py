"""Core rules for joints without feedback (crane_control.position_control, teleop_control).

ROS-free: :class:`PositionControlCore` fed samples without / with ``base_joint``, and
:class:`TeleopCore` with and without a measured base (crane_control README, "Joints
without feedback").
"""

import math

from crane_control.joint_state import NoFeedbackError
from crane_control.position_control import PositionControlCore
from crane_control.teleop_control import TeleopCore
import numpy as np
import pytest

DEG = math.pi / 180.0
Q = (0.0, 45.0 * DEG, -45.0 * DEG)
ARMS_ONLY = (False, True, True)
ALL = (True, True, True)
DT = 0.01


def make_core(**kwargs):
    kwargs.setdefault('park_timeout_s', 0.0)
    kwargs.setdefault('stall_timeout_s', 0.0)
    return PositionControlCore.from_preset('lab', **kwargs)


class Run:
    """Samples at 10 ms; the base either measured at ``base`` or not measured."""

    def __init__(self, core, present=ARMS_ONLY, base=0.0):
        self.core = core
        self.present = present
        self.base = base
        self.t = 0.0

    def step(self, n=1, dq=(0.0, 0.0, 0.0)):
        out = None
        for _ in range(n):
            self.t += DT
            out = self.core.update(self.t, (self.base, Q[1], Q[2]), dq, self.present)
        return out


def test_base_target_without_feedback_is_refused_the_arms_apply():
    core = make_core()
    run = Run(core)
    run.step()
    with pytest.raises(NoFeedbackError, match='no feedback for base_joint'):
        core.set_target({0: 20.0 * DEG, 1: Q[1] + 5.0 * DEG})
    assert core.references_without_feedback == 1
    out = run.step(100)
    assert out.reference.position[0] == 0.0 and out.currents_a[0] == 0.0
    assert out.reference.position[1] > Q[1] + 1.0 * DEG          # the arm moved on
    # the base at its held reference, at rest: no motion, not counted
    core.set_target({0: 0.0, 1: Q[1]})
    core.set_stream(None, {0: 0.0, 1: Q[1]}, {0: 0.0}, {0: 0.0})
    assert core.references_without_feedback == 1
    with pytest.raises(NoFeedbackError):
        core.set_stream(None, {0: 0.0, 1: Q[1]}, {0: 0.1})        # a rate is motion
    assert core.references_without_feedback == 2


def test_base_target_before_the_first_sample_is_judged_there():
    core = make_core()
    core.set_target({0: 20.0 * DEG, 1: Q[1] + 5.0 * DEG})         # kept: feedback unknown
    assert core.references_without_feedback == 0
    assert core.set_stream(None, {0: 0.1}) is False                # ignored before a sample
    run = Run(core)
    run.step()
    assert core.references_without_feedback == 1
    assert 'base_joint' in core.last_without_feedback
    out = run.step(100)
    assert out.reference.position[0] == 0.0
    assert out.reference.position[1] > Q[1] + 1.0 * DEG


def test_open_loop_rate_is_shaped_and_driven_by_the_slew_inverse_dynamics():
    core = make_core()
    run = Run(core)
    assert core.set_open_loop_rate(None, {0: 0.1}) is False       # before the first sample
    run.step()
    assert core.set_open_loop_rate(None, {0: 0.5}) is True        # above the speed limit
    with pytest.raises(ValueError, match='has feedback'):
        core.set_open_loop_rate(None, {1: 0.1})
    with pytest.raises(ValueError):
        core.set_open_loop_rate(None, {0: float('nan')})
    vmax = core.generator.max_velocity_rad_s[0]
    amax = core.generator.max_acceleration_rad_s2[0]
    rates, currents = [], []
    for _ in range(40):
        core.set_open_loop_rate(None, {0: 0.5})
        out = run.step()
        rates.append(out.reference.velocity[0])
        currents.append(out.currents_a[0])
    assert rates[0] == pytest.approx(amax * DT)
    assert max(rates) == pytest.approx(vmax)                        # capped at 8 deg/s
    n_acc = int(math.ceil(vmax / (amax * DT)))
    # accelerating: D11 * amax as a current (no Coriolis term with the arms at rest)
    model = core.controller.model
    d11 = model.dynamics_terms(Q, (0.0, 0.0, 0.0), 0.0)[0][0][0]
    expected = core.controller.actuators.force_to_current(np.array([d11 * amax, 0.0, 0.0]))[0]
    assert currents[0] == pytest.approx(expected, rel=1e-9)
    assert expected > 0.0
    assert all(c == pytest.approx(0.0, abs=1e-12) for c in currents[n_acc + 1:])  # coasting
    # no request for longer than the stream timeout: braked to rest at amax
    out = run.step(int(core.generator.stream_timeout_s / DT) + 1)
    braking = [run.step().currents_a[0] for _ in range(n_acc + 2)]
    assert braking[0] == pytest.approx(-expected, rel=1e-9)
    assert braking[-1] == 0.0 and run.step().reference.velocity[0] == 0.0


def test_open_loop_is_zeroed_and_dropped_by_the_estop():
    core = make_core()
    run = Run(core)
    run.step()
    core.set_open_loop_rate(None, {0: 0.1})
    assert run.step(3).currents_a[0] > 0.0
    core.set_estop(True)
    assert run.step().currents_a[0] == 0.0
    core.set_estop(False)
    out = run.step(5)
    assert out.currents_a[0] == 0.0 and out.reference.velocity[0] == 0.0   # not resumed


def test_measured_base_waits_for_a_reference_then_closed_loop():
    core = make_core()
    run = Run(core, present=ALL, base=0.3)
    out = run.step(20)
    assert out.currents_a[0] == 0.0 and out.reference.position[0] == pytest.approx(0.3)
    run.base = 0.25                                    # pushed: the reference follows
    assert run.step().reference.position[0] == pytest.approx(0.25)
    with pytest.raises(ValueError, match='has feedback'):
        core.set_open_loop_rate(None, {0: 0.1})
    core.set_target({0: 0.5})
    out = run.step(10)
    assert 0.25 < out.reference.position[0] < 0.5
    assert out.currents_a[0] > 0.0                     # controlled towards the target
    # losing the base's feedback: 0 A again, and a reference must take it over anew
    run.present = ARMS_ONLY
    assert run.step().currents_a[0] == 0.0
    run.present = ALL
    assert run.step(5).currents_a[0] == 0.0


def test_park_waits_for_an_open_loop_base_and_for_a_moving_closed_loop_base():
    core = make_core(park_timeout_s=0.5)
    run = Run(core)
    run.step()
    outs = []
    for _ in range(100):                               # 1 s of open-loop driving
        core.set_open_loop_rate(None, {0: 0.05})
        outs.append(run.step())
    assert not any(o.holding for o in outs)            # the arms still, in the band
    outs = [run.step() for _ in range(120)]            # braked after 0.5 s, then parked
    assert outs[-1].hold_reason.startswith('parked')
    core2 = make_core(park_timeout_s=0.5)
    run2 = Run(core2, present=ALL)
    run2.step()
    core2.set_target({0: 0.2})                         # 1.7 s of shaped base move
    outs = [run2.step() for _ in range(100)]
    assert not any(o.holding for o in outs)
    # the base at rest and in the band with the arms: then they park together
    run2.base = 0.2
    outs = [run2.step() for _ in range(300)]
    assert outs[-1].holding and outs[-1].hold_reason.startswith('parked')


def test_target_sent_while_parked_and_stale_is_applied_after_the_rehold():
    core = make_core(park_timeout_s=0.3)
    run = Run(core)
    out = run.step(60)
    assert out.hold_reason.startswith('parked')
    core.watchdog(run.t + 1.0)                         # data gap (an estimator reset)
    assert core.stale
    core.set_target({1: Q[1] + 5.0 * DEG})
    run.t += 1.0
    out = run.step(100)
    assert out.reference.position[1] > Q[1] + 1.0 * DEG and not out.holding


def test_target_sent_while_parked_survives_a_data_gap_before_the_next_sample():
    core = make_core(park_timeout_s=0.3)
    run = Run(core)
    assert run.step(60).hold_reason.startswith('parked')
    core.set_target({1: Q[1] + 5.0 * DEG})            # planned, the park not yet ended
    core.watchdog(run.t + 1.0)                         # then the data gap
    run.t += 1.0
    out = run.step(100)
    assert out.reference.position[1] > Q[1] + 1.0 * DEG and not out.holding


def test_teleop_drives_a_joint_without_feedback_open_loop():
    core = TeleopCore.from_limits([-math.pi, 0.5, -1.6], [math.pi, 1.5, -0.4],
                                  scale={'base': 0.2, 'lower': 0.1, 'upper': 0.1,
                                         'winch': 0.1})
    core.set_measured(Q, ARMS_ONLY)
    core.on_joy(0.0, [-0.5, 0.0, 0.0, 0.0, 0.0, 0.0], [0, 0, 0, 0, 1, 0, 0, 0])
    out = core.tick(0.0)
    assert out.open_loop.names == ['base_joint']
    assert out.open_loop.velocity == [pytest.approx(-0.1)]
    assert out.open_loop.position == [] and out.open_loop.acceleration == []
    assert out.reference.names == ['lower_arm_joint', 'upper_arm_joint']
    core.on_joy(0.02, [-0.5, 0.0, 0.0, 0.0, 0.0, 0.0], [0] * 8)   # deadman released
    out = core.tick(0.02)
    assert out.open_loop.velocity == [0.0] and out.reference.velocity == []
    assert core.tick(0.04).open_loop is None                        # once
    # with the base measured it is in the position stream, no open-loop command
    core.set_measured(Q, ALL)
    core.on_joy(0.06, [-0.5, 0.0, 0.0, 0.0, 0.0, 0.0], [0, 0, 0, 0, 1, 0, 0, 0])
    core.tick(0.06)
    out = core.tick(0.08)
    assert out.open_loop is None
    assert out.reference.names == ['base_joint', 'lower_arm_joint', 'upper_arm_joint']
    assert out.reference.velocity[0] < 0.0
