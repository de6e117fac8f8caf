"""The fault report's current-step check (ROS-free): a hold is not a jump, a resume step is."""

from types import SimpleNamespace

from crane_bringup.testing import fault_checks, fault_lab


def _currents(*values):
    return SimpleNamespace(current=list(values))


def _status(holding, reason=''):
    return SimpleNamespace(holding=holding, hold_reason=reason)


def test_a_drop_into_a_reported_hold_is_not_a_jump():
    window = [(0.00, _currents(0.0, 2.0, 1.5)), (0.01, _currents(0.0, 2.05, 1.5)),
              (0.02, _currents(0.0, 0.0, 0.0))]
    statuses = [(0.021, _status(True, 'joint_states stale (> 0.1 s)'))]
    largest, drops, unexplained = fault_checks.steps_outside_holds(window, statuses)
    assert (drops, unexplained) == (1, 0)
    assert abs(largest - 0.05) < 1e-12          # only the step before the hold counts


def test_a_drop_without_a_holding_status_counts_as_a_jump():
    window = [(0.00, _currents(0.0, 2.0, 1.5)), (0.02, _currents(0.0, 0.0, 0.0))]
    far = [(0.02 + fault_checks.HOLD_STATUS_WINDOW_S + 0.05, _status(True, 'estop'))]
    for statuses in ([], [(0.02, _status(True, ''))], [(0.02, _status(False))], far):
        largest, drops, unexplained = fault_checks.steps_outside_holds(window, statuses)
        assert (drops, unexplained) == (1, 1)
        assert largest == 2.0


def test_a_resume_out_of_a_hold_must_fade_in():
    faded = [(0.00, _currents(0.0, 0.0, 0.0)), (0.01, _currents(0.0, 0.4, 0.3)),
             (0.02, _currents(0.0, 0.8, 0.6))]
    stepped = [(0.00, _currents(0.0, 0.0, 0.0)), (0.01, _currents(0.0, 2.4, 0.3))]
    holds = [(0.0, _status(True, 'joint_states stale'))]
    assert fault_checks.steps_outside_holds(faded, holds)[0] <= fault_lab.RESUME_JUMP_LIMIT_A
    assert fault_checks.steps_outside_holds(stepped, holds)[0] > fault_lab.RESUME_JUMP_LIMIT_A
