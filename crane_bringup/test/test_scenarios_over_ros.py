"""Scenarios on the live node graph in lockstep (issue 7 acceptance).

* the same scenario in-process and over ROS (same cores, same seed) gives the same
  trajectory to a stated tolerance;
* thesis scenarios complete over ROS with their metrics as documented.
"""

import numpy as np
import pytest

from crane_bringup import metrics, scenarios
from crane_bringup.inprocess import InProcessLab
from crane_bringup.ros_scenario import run_on_ros

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: Agreement of in-process and ROS runs of the thesis sine.  Both run the same cores on
#: the same inputs; what differs is float formatting of nothing (CDR carries float64)
#: and the order of events within a period, measured 1.6e-6 rad.
Q_TOLERANCE_RAD = 1e-4
CURRENT_TOLERANCE_A = 0.05


def test_in_process_and_ros_runs_agree(tmp_path):
    scenario = scenarios.build('sine', 'thesis', 16.0, periods=0.5)
    local = InProcessLab('thesis', seed=5).run(scenario)
    remote = run_on_ros(scenario, str(tmp_path), seed=5)
    assert len(remote.t) == len(local.t) == scenario.steps
    np.testing.assert_allclose(remote.t, local.t, atol=1e-9)
    assert not np.isnan(remote.currents).any(), 'every control period must be recorded'
    q_error = np.abs(remote.q_true - local.q_true).max()
    current_error = np.abs(remote.currents - local.currents).max()
    assert q_error < Q_TOLERANCE_RAD, q_error
    assert current_error < CURRENT_TOLERANCE_A, current_error
    # and the runs did something: the arms followed a 5 deg sine
    assert np.ptp(remote.q_true[:, 1]) > np.radians(4.0)


@pytest.mark.parametrize('preset, name', [
    ('thesis', 'lift'), ('thesis', 'lower'), ('thesis', 'sine'), ('thesis', 'heave'),
    ('thesis', 'soft_landing'), ('lab', 'filters'), ('lab', 'soft_landing'),
    ('lab', 'lower'), ('lab', 'lift'), ('lab', 'sine'), ('lab', 'heave')])
def test_scenarios_complete_over_ros_with_their_metrics(tmp_path, preset, name):
    """Each scenario over ROS: its metrics as documented (pass, or the known misses).

    ``filters`` runs in the lab preset: there the estimator closes the loop, so the lockstep
    plant waits for it; with the thesis preset's true-state feedback nothing waits for the
    estimator and it can fall behind (its numbers then depend on the host's load).
    """
    scenario = scenarios.build(name, preset)
    log = run_on_ros(scenario, str(tmp_path), seed=0)
    results = metrics.evaluate(scenario, log)
    assert results, 'the scenario defines metrics'
    assert metrics.all_ok(results), metrics.table(results)


def test_manual_reel_in_over_ros_follows_the_in_process_run(tmp_path):
    """A 'speed' winch action is a stream over ROS too (regression).

    The runner published winch/speed_reference once per action; the winch controller
    stops a reference older than manual.reference_timeout (0.5 s), so over ROS the
    reel-in of lab_day stopped after 5 cm instead of 1.2 m and the load was left low
    enough for the later arm moves to drag it over the ground.
    """
    scenario = scenarios.build('soft_landing', 'thesis', 16.0, reel_in=True)
    local = InProcessLab('thesis', seed=0).run(scenario)
    remote = run_on_ros(scenario, str(tmp_path), seed=0)
    start, _ = scenario.phases['reel in']
    before = np.searchsorted(remote.t, start)
    # the thesis landing is still running at the action (it ends ~28 s): the reel-in then
    # follows at 0.1 m/s until the brake action - in both runs
    reeled = remote.wire_on_reel[-1] - np.min(remote.wire_on_reel[before:])
    assert reeled > 1.0, reeled
    assert np.max(np.abs(remote.wire_on_reel - local.wire_on_reel)) < 0.02
