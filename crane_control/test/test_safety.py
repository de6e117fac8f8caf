"""Tests of the safety supervisor of the position control cycle (crane_control.safety).

Direct unit tests of :class:`SafetySupervisor` and :class:`LoadResting` first, then the
rules as the position control core applies them (estop, stale input, fade-in after a
hold, load resting, stall guard, park rule, stop-sensor current cap, source restart).
"""

import math

from crane_control.backstepping import BacksteppingController
from crane_control.load_resting import LoadResting
from crane_control.position_control import PositionControlCore
from crane_control.reference import JointReference
from crane_control.safety import (HOLD_ESTOP, HOLD_NO_DATA, HOLD_PARKED, HOLD_STALE,
                                  HOLD_STALLED, SafetySupervisor)
import numpy as np
import pytest

DEG = math.pi / 180.0
Q0 = (0.0, 45.0 * DEG, -45.0 * DEG)
STILL = (0.0, 0.0, 0.0)


def never():
    return False


def make_supervisor(**kwargs):
    controller = BacksteppingController.from_preset('lab', load_mass_kg=16.0)
    return SafetySupervisor(controller, **kwargs), controller


def test_hold_reasons_in_their_priority_and_stale_input():
    safety, _ = make_supervisor(state_timeout_s=0.1)
    assert safety.hold_reason == HOLD_NO_DATA and safety.holding
    assert safety.sample_arrived(1.0) is True         # the first sample
    assert safety.sample_arrived(1.01) is False and safety.hold_reason == ''
    assert not safety.input_went_stale(1.1)
    assert safety.input_went_stale(1.12) and safety.hold_reason == HOLD_STALE
    assert not safety.input_went_stale(1.5)           # entered once
    safety.set_estop(True)
    assert safety.hold_reason == HOLD_ESTOP           # estop first
    safety.sample_arrived(1.6)
    assert safety.hold_reason == HOLD_ESTOP and not safety.stale
    safety.restart()
    assert safety.hold_reason == HOLD_ESTOP
    safety.set_estop(False)
    assert safety.hold_reason == HOLD_NO_DATA


def test_estop_release_resets_g_hat_and_holds_xi_through_the_fade():
    safety, controller = make_supervisor(resume_ramp_s=0.1, control_period_s=0.01)
    safety.set_estop(True)
    safety.set_estop(False)
    controller.gravity_estimate_m_s2 = 30.0
    safety.resume(after_hold=True)        # never controlled: the start keeps its state
    assert controller.gravity_estimate_m_s2 == 30.0 and not safety.integral_held
    safety.controlling()
    safety.set_estop(True)
    safety.set_estop(False)
    safety.resume(after_hold=True)
    assert controller.gravity_estimate_m_s2 == controller.g and safety.integral_held
    weights = []
    for _ in range(12):
        currents, _ = safety.fade([1.0, 2.0, 4.0], [1.0, 1.0, 1.0])
        weights.append(currents[0])
        assert currents[2] == pytest.approx(4.0 * currents[0])
    assert weights[:3] == pytest.approx([0.1, 0.2, 0.3])
    # the weight grows by control_period / resume_ramp per command, then the fade ends
    assert weights[9] == pytest.approx(1.0) and weights[10:] == [1.0, 1.0]
    assert not safety.integral_held


def test_stall_trips_after_the_timeout_and_ends_when_the_reference_moves():
    safety, controller = make_supervisor(stall_timeout_s=0.05)
    safety.sample_arrived(0.0)
    controller.gravity_estimate_m_s2 = 25.0
    ref = JointReference(Q0, STILL, STILL)
    z1 = (0.0, -2.0 * DEG, 0.0)                     # lower arm 2 deg short, at the limit
    reasons = [safety.trip(0.01 * k, Q0, z1, (False, True, False), ref, False, never)
               for k in range(7)]
    assert reasons[:5] == [None] * 5 and reasons[5].startswith(HOLD_STALLED)
    assert safety.stalled and not safety.parked and safety.hold_reason == reasons[5]
    assert controller.gravity_estimate_m_s2 == controller.g   # the wind-up dropped
    near = JointReference((Q0[0], Q0[1] + 0.4 * DEG, Q0[2]), STILL, STILL)
    assert safety.stall_hold_continues(Q0, near, (True,) * 3, False, never)
    away = JointReference((Q0[0], Q0[1] + 0.6 * DEG, Q0[2]), STILL, STILL)
    assert not safety.stall_hold_continues(Q0, away, (True,) * 3, False, never)
    assert not safety.stalled and safety.hold_reason == ''
    # not saturated, or in position: no stall candidate
    assert all(safety.trip(1.0 + 0.01 * k, Q0, z1, (False,) * 3, ref, False, never) is None
               for k in range(10))


def test_park_trips_for_a_resting_reference_and_ends_on_arm_drift():
    safety, _ = make_supervisor(park_timeout_s=0.05)
    safety.sample_arrived(0.0)
    ref = JointReference(Q0, STILL, STILL)
    z1 = (0.0, 0.1 * DEG, -0.1 * DEG)
    reasons = [safety.trip(0.01 * k, Q0, z1, (False,) * 3, ref, False, never)
               for k in range(7)]
    assert reasons[5].startswith(HOLD_PARKED) and safety.parked
    drifted = (Q0[0], Q0[1] + 1.1 * DEG, Q0[2])
    assert safety.stall_hold_continues(Q0, ref, (True,) * 3, False, never)
    assert not safety.stall_hold_continues(drifted, ref, (True,) * 3, False, never)
    # an open-loop base that moves keeps the arms from parking
    moving = [safety.trip(1.0 + 0.01 * k, Q0, z1, (False,) * 3, ref, False, lambda: True)
              for k in range(10)]
    assert moving == [None] * 10


def test_stop_sensor_cap_only_with_an_active_sensor():
    safety, controller = make_supervisor()
    currents, forces, saturated = [0.0, 7.0, 7.0], [0.0, 1.0, 1.0], [False] * 3
    assert not safety.limit_at_stops(Q0, currents, forces, saturated)
    assert currents == [0.0, 7.0, 7.0]
    hold, lift = controller.holding_currents(Q0)
    safety.set_stop_sensors((False,) * 3, (False, False, True))
    into = [0.0, 7.0, 7.0 * lift[2]]
    assert safety.limit_at_stops(Q0, into, forces, saturated)
    assert into[2] == pytest.approx(lift[2] * max(0.0, lift[2] * hold[2]))
    assert saturated == [False, False, True] and safety.stop_limited_cycles == 1
    safety.limit_current_at_stops = False
    assert not safety.limit_at_stops(Q0, [0.0, 7.0, 7.0 * lift[2]], forces, saturated)


def test_load_resting_sets_no_load_at_once_and_the_assumed_one_after_confirmation():
    controller = BacksteppingController.from_preset('lab', load_mass_kg=16.0)
    load = LoadResting(controller)
    load.load_transition_s = 0.0
    assert load.set_load_resting(True, 0.0) and load.load_resting
    load.advance_load_mass(0.01)
    assert controller.load_mass_kg == 0.0
    assert not load.set_load_resting(False, 0.1)                 # taut: not yet
    assert not load.set_load_resting(False, 0.1 + load.load_hang_confirm_s / 2)
    assert load.set_load_resting(False, 0.1 + load.load_hang_confirm_s)
    load.advance_load_mass(0.01)
    assert controller.load_mass_kg == 16.0
    load.set_assumed_load_mass(6.0)
    assert controller.load_mass_kg == 6.0 and load.assumed_load_mass_kg == 6.0


# ------------------------------------------------------------ through the core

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


def _run_stuck(core, q, t_from, t_to, dt=0.01):
    """Feed a sample at q (the arms do not move) every dt in [t_from, t_to); return outputs."""
    outs = []
    for k in range(int(round((t_to - t_from) / dt))):
        outs.append(core.update(t_from + k * dt, q, (0.0, 0.0, 0.0)))
    return outs


def test_stall_guard_holds_a_stuck_arm_at_zero_and_resumes_on_a_new_reference():
    """Sec. 6.2.2 ('full current, but not able to move the arm'): lab stall guard."""
    core = make_core()
    assert core.stall_timeout_s == 5.0
    q = list(Q0)
    core.update(0.0, q, (0.0, 0.0, 0.0))
    core.set_target({2: Q0[2] + 20.0 * DEG})           # the upper arm will not follow
    outs = _run_stuck(core, q, 0.01, 12.0)
    saturated_from = next(o.stamp_s for o in outs if o.saturated[2])
    tripped = next(o for o in outs if o.holding)
    # tripped 5 s after the arm stood saturated and off its reference, not earlier
    assert tripped.stamp_s == pytest.approx(saturated_from + 5.0, abs=0.02)
    assert tripped.hold_reason.startswith('stalled') and 'upper_arm_joint' in tripped.hold_reason
    assert core.stalled and core.hold_reason == tripped.hold_reason
    assert all(o.currents_a == (0.0, 0.0, 0.0) for o in outs if o.stamp_s >= tripped.stamp_s)
    assert all(not o.holding for o in outs if o.stamp_s < tripped.stamp_s)
    # the wind-up against friction is gone: g_hat back to g
    assert core.controller.gravity_estimate_m_s2 == pytest.approx(core.controller.g)
    # a new target a little further than stall_error moves the reference: control, faded in
    core.set_target({2: Q0[2] + 10.0 * DEG})
    resumed = _run_stuck(core, q, 12.0, 14.0)
    assert not core.stalled
    # the shaped reference leaves the stalled one; control once it moved by stall_error
    first = next(o for o in resumed if not o.holding)
    moved = abs(first.reference.position[2] - tripped.reference.position[2])
    assert core.stall_error_rad < moved < core.stall_error_rad + 0.2 * DEG
    full = max(abs(o.currents_a[2]) for o in resumed)
    assert 0.0 < abs(first.currents_a[2]) < 0.1 * full    # resume_ramp fade-in


def test_stall_guard_is_not_tripped_by_an_arm_that_moves():
    core = make_core()
    core.update(0.0, Q0, (0.0, 0.0, 0.0))
    core.set_target({2: Q0[2] + 20.0 * DEG})
    saturated = False
    for k in range(1, 1200):                      # 12 s creeping at 1.5 deg/s
        q = (Q0[0], Q0[1], Q0[2] + 1.5 * DEG * k * 0.01)
        out = core.update(k * 0.01, q, (0.0, 0.0, 1.5 * DEG))
        saturated = saturated or out.saturated[2]
        assert not out.holding
    assert saturated                              # it was at the limit, and moving


def test_stall_guard_off_in_thesis_and_validated():
    core = PositionControlCore.from_preset('thesis', load_mass_kg=16.0)
    assert core.stall_timeout_s == 0.0            # no self-locking actuators there
    core.update(0.0, Q0, (0.0, 0.0, 0.0))
    core.set_target({2: Q0[2] + 20.0 * DEG})
    assert not any(o.holding for o in _run_stuck(core, list(Q0), 0.01, 12.0))
    lab = make_core()
    for name, bad in (('stall_timeout_s', -1.0), ('stall_timeout_s', float('nan')),
                      ('stall_travel_rad', 0.0), ('stall_error_rad', -0.1)):
        with pytest.raises(ValueError, match=name):
            setattr(lab, name, bad)
    assert lab.stall_timeout_s == 5.0


def test_park_rule_holds_arms_in_position_at_zero_and_resumes():
    """Lab park rule: a held reference, arms still within park_band -> 0 A, g_hat = g."""
    core = make_core()
    assert core.park_timeout_s == 5.0 and core.park_band_rad == pytest.approx(0.5 * DEG)
    # the arms stand (stiction) 0.3 deg off the held reference: the integral winds up
    core.update(0.0, Q0, (0.0, 0.0, 0.0))
    q = [Q0[0], Q0[1] + 0.3 * DEG, Q0[2] - 0.3 * DEG]
    outs = _run_stuck(core, q, 0.01, 8.0)
    parked = next(o for o in outs if o.holding)
    assert parked.stamp_s == pytest.approx(5.01, abs=0.02)   # 5 s after the first sample
    assert parked.hold_reason.startswith('parked') and core.parked and core.stalled
    before = [o for o in outs if o.stamp_s < parked.stamp_s]
    assert not any(o.holding for o in before)
    assert abs(before[-1].gravity_estimate_m_s2 - core.controller.g) > 0.5   # it wound up
    assert core.controller.gravity_estimate_m_s2 == pytest.approx(core.controller.g)
    assert all(o.currents_a == (0.0, 0.0, 0.0) for o in outs if o.stamp_s >= parked.stamp_s)
    # the estimate's noise does not end it; an arm that moves by stall_travel does
    wiggle = [q[0], q[1] + 0.9 * DEG, q[2]]
    assert all(o.holding for o in _run_stuck(core, wiggle, 8.0, 9.0))
    pushed = [q[0], q[1] + 1.1 * DEG, q[2]]
    first = core.update(9.0, pushed, (0.0, 0.0, 0.0))
    assert not first.holding and not core.parked
    full = max(abs(o.currents_a[1]) for o in _run_stuck(core, pushed, 9.01, 10.0))
    assert 0.0 < abs(first.currents_a[1]) < 0.1 * full       # resume_ramp fade-in
    # pushed 1.4 deg off the held reference: controlled, not parked
    assert not any(o.holding for o in _run_stuck(core, pushed, 10.0, 16.0))
    # back in the band (the law moved it): parked again after 5 s; a new target a little
    # further than park_band resumes control
    outs = _run_stuck(core, q, 16.0, 22.0)
    assert core.parked
    assert next(o for o in outs if o.holding).stamp_s == pytest.approx(21.0, abs=0.02)
    core.set_target({2: q[2] + 0.8 * DEG})
    resumed = _run_stuck(core, q, 22.0, 24.0)
    first = next(o for o in resumed if not o.holding)
    moved = abs(first.reference.position[2] - outs[-1].reference.position[2])
    assert core.park_band_rad < moved < core.park_band_rad + 0.2 * DEG


def test_park_rule_waits_for_a_resting_reference_and_arms_in_the_band():
    core = make_core()
    core.update(0.0, Q0, (0.0, 0.0, 0.0))
    # a slow stream (0.05 deg/s) stays inside the band, but the reference is not at rest
    for k in range(1, 800):
        t = k * 0.01
        core.set_stream(t, {2: Q0[2] + 0.05 * DEG * t}, {2: 0.05 * DEG})
        assert not core.update(t, Q0, (0.0, 0.0, 0.0)).holding
    # at rest, but an arm 0.6 deg off (outside the 0.5 deg band): no park either
    core = make_core()
    core.update(0.0, Q0, (0.0, 0.0, 0.0))
    off = [Q0[0], Q0[1], Q0[2] + 0.6 * DEG]
    assert not any(o.holding for o in _run_stuck(core, off, 0.01, 8.0))


def test_park_rule_off_in_thesis_and_validated():
    core = PositionControlCore.from_preset('thesis', load_mass_kg=16.0)
    assert core.park_timeout_s == 0.0             # no self-locking actuators there
    core.update(0.0, Q0, (0.0, 0.0, 0.0))
    assert not any(o.holding for o in _run_stuck(core, list(Q0), 0.01, 8.0))
    lab = make_core()
    for name, bad in (('park_timeout_s', -1.0), ('park_timeout_s', float('inf')),
                      ('park_band_rad', 0.0), ('park_band_rad', float('nan'))):
        with pytest.raises(ValueError, match=name):
            setattr(lab, name, bad)
    assert lab.park_timeout_s == 5.0


def _at_stop_core(flag, load=6.0):
    core = PositionControlCore.from_preset('lab', load_mass_kg=load,
                                           limit_current_at_stops=flag)
    core.stall_timeout_s = 0.0
    return core


@pytest.mark.parametrize('flag', [True, False])
def test_current_towards_an_active_stop_is_cut_to_the_holding_current(flag):
    """Issue 5, never drive further into an active stop sensor; lab_day 6 kg case.

    The lower arm stalled far below its target makes the law demand a large lower-arm
    acceleration, and the inertia coupling D23 hands the upper actuator a lifting
    current while the upper arm already is at its upper stop sensor.
    """
    core = _at_stop_core(flag)
    upper_limit = core.controller.model.joint_upper_limits[2]
    q = (0.0, 41.1 * DEG, upper_limit - 0.5 * DEG)     # inside the 1 deg sensor band
    core.update(0.0, q, (0.0, 0.0, 0.0))
    core.set_target({1: 84.0 * DEG})                   # the lower arm will not follow
    core.set_stop_sensors((False,) * 3, (False, False, True))
    outs = _run_stuck(core, list(q), 0.01, 2.0)
    hold, lift = core.controller.holding_currents(q)
    assert lift[2] == 1.0 and 0.5 < hold[2] < 1.5      # lifting current holds the arm
    upper = [o.currents_a[2] for o in outs[50:]]
    if flag:
        assert max(upper) == pytest.approx(hold[2])    # cut, never above holding
        assert all(o.saturated[2] for o in outs[50:] if o.currents_a[2] == hold[2])
        assert core.stop_limited_cycles >= 150
    else:
        assert max(upper) == pytest.approx(7.0)        # pressed into the stop at the limit
        assert core.stop_limited_cycles == 0
    # the lower arm is not at a stop: its law is untouched
    assert max(o.currents_a[1] for o in outs[50:]) == pytest.approx(7.0)


def test_at_a_lower_stop_no_current_pushes_down():
    core = _at_stop_core(True)
    lower_limit = core.controller.model.joint_lower_limits[2]
    q = (0.0, 60.0 * DEG, lower_limit + 0.5 * DEG)
    core.update(0.0, q, (0.0, 0.0, 0.0))
    core.set_stop_sensors((False, False, True), (False,) * 3)
    core.controller.reset(-3.0 * core.controller.g)    # a g_hat wound up against friction
    outs = _run_stuck(core, list(q), 0.01, 0.3)
    hold, lift = core.controller.holding_currents(q)
    assert hold[2] > 0.0                               # holding needs lift: cap down = 0
    assert min(o.currents_a[2] for o in outs) >= 0.0   # never towards the lower stop
    assert any(o.currents_a[2] == 0.0 and o.saturated[2] for o in outs)
    # with the sensor released the same law pushes down
    core.set_stop_sensors((False,) * 3, (False,) * 3)
    assert core.update(0.3, q, (0.0, 0.0, 0.0)).currents_a[2] < 0.0


def test_source_restart_rehold_and_fade_in_without_a_step():
    """Issue 24.8: the joint_states stamps start again from 0 (a replay played again).

    The old time base is dropped (a sample at t = 0 no longer raises "not after the
    previous"), the core holds at zero current until the next valid sample, re-holds the
    measured position there and fades the currents in over resume_ramp_s: no step.
    """
    core = PositionControlCore.from_preset('lab', load_mass_kg=16.0, resume_ramp_s=0.5)
    q = (0.0, math.radians(45.0), math.radians(-45.0))
    for k in range(200):
        steady = core.update(10.0 + 0.01 * k, q, (0.0,) * 3)
    assert not steady.holding and abs(steady.currents_a[1]) > 1.0
    core.set_target({1: math.radians(60.0)})          # a move in flight, on the old stamps
    core.update(12.0, q, (0.0,) * 3)
    with pytest.raises(ValueError, match='not after the previous'):
        core.update(0.0, q, (0.0,) * 3)               # without the restart: rejected
    core.restart()
    assert core.holding and core.hold_reason == HOLD_NO_DATA
    assert core.hold_output(0.0).currents_a == (0.0,) * 3
    q2 = (0.0, math.radians(40.0), math.radians(-40.0))   # the new source's pose
    resumed = [core.update(0.01 * k, q2, (0.0,) * 3) for k in range(80)]
    assert not any(out.holding for out in resumed)
    # re-held at the measured position: the move of the old source is gone
    assert resumed[-1].reference.position[1] == pytest.approx(q2[1], abs=1e-9)
    lower = [out.currents_a[1] for out in resumed]
    steps = [abs(b - a) for a, b in zip([0.0] + lower, lower)]
    full = abs(lower[-1])
    assert full > 1.0
    assert abs(lower[0]) <= 0.03 * full, 'the first command after the restart is faded in'
    assert max(steps) <= 0.03 * full, 'the current must not jump'
    # a sample out of order by 2 periods is still rejected after the restart
    with pytest.raises(ValueError, match='not after the previous'):
        core.update(0.01 * 77, q2, (0.0,) * 3)


def test_source_restart_resets_the_wound_up_integral():
    """After a restart g_hat starts again from g (the integral belongs to the old source)."""
    core = PositionControlCore.from_preset('lab', load_mass_kg=16.0, resume_ramp_s=0.5)
    q = (0.0, math.radians(45.0), math.radians(-45.0))
    core.update(0.0, q, (0.0,) * 3)
    off = (0.0, math.radians(44.0), math.radians(-46.0))   # 1 deg below: xi winds up
    for k in range(1, 300):
        out = core.update(0.01 * k, off, (0.0,) * 3)
    g = core.controller.g
    assert abs(out.gravity_estimate_m_s2 - g) > 0.05 * g
    core.restart()
    first = core.update(0.0, q, (0.0,) * 3)
    assert first.gravity_estimate_m_s2 == pytest.approx(g, rel=1e-3)


def test_constructor_defaults_are_the_node_schema_defaults():
    from crane_common.parameter_schema import package_schema
    from crane_control import safety
    defaults = package_schema('crane_control', 'position_controller').defaults()
    assert safety.DEFAULT_STALL_TRAVEL_RAD == defaults['stall_travel']
    assert safety.DEFAULT_STALL_ERROR_RAD == defaults['stall_error']
    assert safety.DEFAULT_PARK_BAND_RAD == defaults['park_band']
