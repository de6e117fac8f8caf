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


@pytest.mark.parametrize('preset, composed', [
    ('thesis', False), ('thesis', True), ('lab', False), ('lab', True)])
def test_in_process_and_ros_runs_agree(tmp_path, preset, composed):
    """The same run in-process and over ROS: one process per node, or all composed.

    The thesis sine has true-state feedback; in the lab preset the sensor chain and the
    estimator close the loop (same seed: the same sensor noise in both runs), and the
    run starts under the estop for 3 s: its release has no stamp, so the runner holds
    the plant until the controllers answered the sample before it (sent ahead with the
    stream it acted 1-4 periods early: currents 10-40 ms early, 2 A apart).
    """
    # 0 kg in the lab preset: with a load its friction holds the lower arm (Sec. 6.2.2)
    load = 0.0 if preset == 'lab' else 16.0
    scenario = scenarios.build('sine', preset, load, periods=0.5)
    assert (scenario.estop_until_s > 0.0) == (preset == 'lab')
    local = InProcessLab(preset, seed=5).run(scenario)
    remote = run_on_ros(scenario, str(tmp_path), seed=5, composed=composed)
    assert len(remote.t) == len(local.t) == scenario.steps
    np.testing.assert_allclose(remote.t, local.t, atol=1e-9)
    assert not np.isnan(remote.currents).any(), 'every control period must be recorded'
    q_error = np.abs(remote.q_true - local.q_true).max()
    current_error = np.abs(remote.currents - local.currents).max()
    assert q_error < Q_TOLERANCE_RAD, q_error
    assert current_error < CURRENT_TOLERANCE_A, current_error
    # and the runs did something: the arms followed a 5 deg sine
    assert np.ptp(remote.q_true[:, 1]) > np.radians(3.0)
    assert np.ptp(remote.q_true[:, 2]) > np.radians(4.0)


@pytest.mark.parametrize('preset, name', [
    ('thesis', 'lift'), ('lab', 'lower'), ('lab', 'lab_day')])
def test_scenarios_complete_over_ros_with_their_metrics(tmp_path, preset, name):
    """Each scenario over ROS: its metrics as documented (pass, or the known misses).

    Every scenario runs over ROS in the lab preset (estimator in the loop): ``lab_day``
    (6 kg, 151 s simulated) runs filters, soft_landing, sine, heave, lower and lift one
    after another with each part's metrics (its soft landing is the lab landing that once
    failed in CI, one contact at 0.10 m/s), and lower (the friction-on ramp that passes
    with a load) runs on its own too; plus the thesis lift.  The other thesis runs are
    elsewhere: the sine in crane_control/test/test_control_over_ros.py, the soft
    landing (with its metrics) in the winch-action test below; every scenario runs on
    its own in-process in test_inprocess.py, and ROS and in-process runs agree (the
    tests in this file).
    The lab_day run with 16 kg runs over ROS in the README run command (scripts/run).

    ``filters`` runs in the lab preset: there the estimator closes the loop, so the lockstep
    plant waits for it; with the thesis preset's true-state feedback nothing waits for the
    estimator and it can fall behind (its numbers then depend on the host's load).
    """
    scenario = scenarios.build(name, preset)
    log = run_on_ros(scenario, str(tmp_path), seed=0)
    results = metrics.evaluate(scenario, log)
    assert results, 'the scenario defines metrics'
    assert metrics.all_ok(results), metrics.table(results)
    if name == 'lab_day':
        # and it is the in-process run, float for float: every event at its sample
        # (estop release, goal, winch speed and brake wait for the answers before their
        # time), the stream sampled at k * period by both, and the in-process lab reads
        # the sample times as the nodes do from the stamps.  Before the last two: 4.6e-5
        # to 4.2e-3 rad apart (rounding of the sample times grown by stick-slip); before
        # the winch actions waited: 1e-2 rad, wire 1e-3 m
        local = InProcessLab(preset, seed=0).run(scenario)
        assert len(local.t) == len(log.t)
        for signal in ('q_true', 'dq_true', 'currents', 'saturated', 'holding',
                       'wire_on_reel', 'wire_speed', 'motor_current', 'voltage',
                       'winch_mode', 'bias_est'):
            ros, here = getattr(log, signal), getattr(local, signal)
            apart = np.abs(ros.astype(float) - here.astype(float))
            apart = apart.reshape(len(apart), -1).max(axis=1)
            assert np.array_equal(ros, here), '%s %.3g apart, first at %s s' % (
                signal, apart.max(), float(log.t[np.argmax(apart > 0.0)]))


def test_winch_actions_over_ros_follow_the_in_process_run(tmp_path):
    """A SoftLand goal starts at its event's sample; a 'speed' action is a stream.

    The runner published winch/speed_reference once per action; the winch controller
    stops a reference older than manual.reference_timeout (0.5 s), so over ROS the
    reel-in of lab_day stopped after 5 cm instead of 1.2 m and the load was left low
    enough for the later arm moves to drag it over the ground.
    """
    scenario = scenarios.build('soft_landing', 'thesis', 16.0, reel_in=True)
    local = InProcessLab('thesis', seed=0).run(scenario)
    remote = run_on_ros(scenario, str(tmp_path), seed=0)
    results = metrics.evaluate(scenario, remote)       # the Fig. 4.7 metrics, over ROS
    assert results and metrics.all_ok(results), metrics.table(results)
    start, _ = scenario.phases['reel in']
    before = np.searchsorted(remote.t, start)
    # the thesis landing is still running at the action (it ends ~28 s): the reel-in then
    # follows at 0.1 m/s until the brake action - in both runs
    reeled = remote.wire_on_reel[-1] - np.min(remote.wire_on_reel[before:])
    assert reeled > 1.0, reeled
    # the landing starts at the event's sample over ROS as in-process (the runner holds
    # the plant until the goal is accepted; before, it started 30 ms early and the wire
    # differed by 15 mm), and the landing gives the same floats in both runs (sample times
    # read from the stamps in-process too; before that the +-24 V chattering of the thesis
    # law, ERRATA 44, grew 1e-6 m differences from 5 s on to a few 0.1 mm)
    first = [log.t[np.argmax(log.winch_mode == 1)] for log in (local, remote)]
    assert first[0] == pytest.approx(scenario.winch_actions[0].time_s)
    assert first[1] == pytest.approx(first[0]), first
    landing = remote.t < start
    for signal in ('wire_on_reel', 'wire_speed', 'motor_current', 'voltage', 'winch_mode'):
        assert np.array_equal(getattr(remote, signal)[landing],
                              getattr(local, signal)[landing]), signal
    for signal in ('q_true', 'currents'):       # the arms hold still, in both runs
        assert np.array_equal(getattr(remote, signal), getattr(local, signal)), signal
    # Not float for float after the landing ends (~28 s, inside the reel-in stream): seen
    # once in 3 runs, the winch took up the stream one sample apart (3 mm of wire).  While
    # the landing runs, speed references are ignored; the first one after its end switches
    # to manual mode, and a winch/speed_reference (std_msgs/Float64, DESIGN.md) has no
    # stamp: whether it arrives before or after that io/winch sample is up to DDS.
    diff = np.max(np.abs(remote.wire_on_reel - local.wire_on_reel))
    print("max |wire_on_reel ROS - in-process| = %.3g m" % diff)
    assert diff < 0.02
