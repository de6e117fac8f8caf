"""In-process lab: every scenario runs with its metrics as documented; determinism; wiring.

"As documented" = each metric passes its bound, or it is a documented known miss
(metric_specs.py: MetricSpec.known_miss / KNOWN_MISSES) and misses, asserted with the value
it misses by: a KNOWN_MISSES entry, and every other known miss whose numbers were measured,
has its measured value in data/known_misses.yaml.
Each scenario and load is run at full length once.
"""

import math
import os

import numpy as np
import pytest
import yaml

from crane_bringup import metric_specs, metrics, scenarios
from crane_bringup.inprocess import InProcessLab
from crane_bringup.sweep import sweep_soft_landing

DEG = math.pi / 180.0
KNOWN_MISS_DATA = os.path.join(os.path.dirname(__file__), 'data', 'known_misses.yaml')


def measured_known_misses():
    """Return (preset, scenario, load kg, metric) -> measured value (seed 0, in-process)."""
    with open(KNOWN_MISS_DATA) as stream:
        entries = yaml.safe_load(stream)
    return {(e['preset'], e['scenario'], float(e['load_kg']), e['metric']): float(e['value'])
            for e in entries}


MEASURED = measured_known_misses()


def run(name, preset, load=None, **kwargs):
    scenario = scenarios.build(name, preset, load)
    log = InProcessLab(preset, **kwargs).run(scenario)
    return scenario, log, {r.name: r for r in metrics.evaluate(scenario, log)}


def assert_as_documented(results, scenario):
    bad = ['%s: %s (%s, bound %s)' % (r.name, r.status, r.value, r.bound)
           for r in results.values() if not r.ok]
    assert not bad, 'metrics not as documented:\n' + '\n'.join(bad)
    # a known miss with a measured value misses (or passes) by that value (seed 0)
    for name, result in results.items():
        key = (scenario.preset, scenario.name, scenario.load_mass_kg, name)
        if key in MEASURED:
            assert result.value == pytest.approx(MEASURED[key], rel=1e-3), key


def test_every_known_miss_has_its_measured_value():
    assert set(metric_specs.KNOWN_MISSES) <= set(MEASURED)
    # the other measured entries are known misses of their scenario (MetricSpec.known_miss)
    for key in set(MEASURED) - set(metric_specs.KNOWN_MISSES):
        preset, name, load, metric = key
        specs = {m.name: m for m in scenarios.build(name, preset, load).metrics}
        assert metric in specs and specs[metric].known_miss, key


@pytest.fixture(scope='module')
def thesis_runs():
    return {name: run(name, 'thesis')
            for name in ('lift', 'lower', 'sine', 'heave', 'soft_landing', 'filters')}


@pytest.fixture(scope='module')
def lab_runs():
    return {name: run(name, 'lab')
            for name in ('lift', 'lower', 'sine', 'heave', 'soft_landing', 'filters')}


@pytest.mark.parametrize('name', ['lift', 'lower', 'sine', 'heave', 'soft_landing', 'filters'])
def test_thesis_scenarios_as_documented(thesis_runs, name):
    assert_as_documented(thesis_runs[name][2], thesis_runs[name][0])


@pytest.mark.parametrize('name', ['lift', 'lower', 'sine', 'heave', 'soft_landing', 'filters'])
def test_lab_scenarios_as_documented(lab_runs, name):
    assert_as_documented(lab_runs[name][2], lab_runs[name][0])


def test_thesis_sine_reproduces_the_thesis_numbers(thesis_runs):
    """Sec. 4.1.4 / ERRATA 22: 2.1 A / 1.7 A, tip x 1.749-1.904, z 1.131-1.621 (reference)."""
    _, _, r = thesis_runs['sine']
    assert r['mean |current| lower'].value == pytest.approx(2.1, rel=0.1)
    assert r['mean |current| upper'].value == pytest.approx(1.7, rel=0.1)
    assert r['tip x min'].value == pytest.approx(1.749, abs=0.005)
    assert r['tip z max'].value == pytest.approx(1.621, abs=0.005)


def test_thesis_lift_known_miss_is_the_documented_one(thesis_runs):
    """Peaks 1.1-1.2e-2 rad (ERRATA 16, 23; crane_control test_closed_loop): not loosened."""
    _, _, r = thesis_runs['lift']
    miss = r['max tracking error']
    assert miss.status == 'KNOWN MISS'
    assert 1.0e-2 < miss.value < 1.2e-2
    assert r['max error from 5 s after the ramp'].value < 1e-3


def test_thesis_soft_landing_known_miss_is_the_100_hz_chattering(thesis_runs):
    """At 100 Hz the appendix law saturates most of the time; path error ~10 mm."""
    _, log, r = thesis_runs['soft_landing']
    assert r['max |path error| after 1 s'].status == 'KNOWN MISS'
    assert 5e-3 < r['max |path error| after 1 s'].value < 2e-2
    landing = np.isfinite(log.path_error) & (log.t > 1.0)
    saturated = np.mean(np.abs(log.voltage[landing]) >= 24.0 - 1e-9)
    assert saturated > 0.5


def test_thesis_soft_landing_at_1_ms_meets_the_bounds():
    """The same law and plant with a 1 ms control period: a few mm (ERRATA 41, 44)."""
    scenario = scenarios.build('soft_landing', 'thesis')
    log = InProcessLab('thesis', control_period_s=0.001).run(scenario, duration_s=10.0)
    assert metrics.max_abs_path_error(log, t_from=1.0) < 3e-3
    assert metrics.max_abs_speed_error(log, t_from=1.0) < 0.025


def test_lab_lift_with_a_load_fails_like_the_thesis_lab(lab_runs):
    """Sec. 6.2.2 / Fig. 6.5: 6 kg, the lower actuator saturates at 7 A and stays low."""
    _, log, r = lab_runs['lift']
    assert r['final error by 10 s after the ramp'].status == 'KNOWN MISS'
    assert r['peak |current| lower'].value == pytest.approx(7.0)
    assert np.max(log.q_true[:, 1]) < 60.0 * DEG


def test_lab_soft_landing_touches_down_softly(lab_runs):
    scenario, log, r = lab_runs['soft_landing']
    assert r['touchdown speed'].value == pytest.approx(0.01, abs=2e-3)
    assert log.touchdowns and log.landed[-1]
    (result,) = log.landing_results
    assert result['landed'] and result['success']
    # the winch braked after the touchdown
    assert log.winch_mode[-1] == 0


@pytest.mark.parametrize('seed', [0, 2])
def test_lab_soft_landing_law_drops_the_load_after_the_touchdown(seed):
    """After the touchdown the law's load mass ramps to 0 (io/winch slack_wire).

    Compensating the 6 kg that no longer hangs pushes both arms up until they break
    loose from stiction and lift the load off again (over ROS once 0.10 m/s, CI); the
    assumed mass follows the slack wire over load_transition (1 s, crane_control README).
    """
    scenario = scenarios.build('soft_landing', 'lab')
    log = InProcessLab('lab', seed=seed).run(scenario)
    assert max(speed for _, speed in log.touchdowns) < 0.02
    assert log.landed[-1]
    after = log.t >= log.touchdowns[0][0]
    # a step of the assumed mass: 1.8 A from one period to the next (seed 0); ramped: 0.47
    assert np.max(np.abs(np.diff(log.currents[after, 1:], axis=0))) < 1.0


def test_filters_compare_raw_and_filtered(lab_runs):
    _, log, r = lab_runs['filters']
    assert r['raw tilt / filtered RMS ratio'].value > 3.0
    standstill = log.window(5.0, 15.0)
    raw_noise = np.std(log.raw_tilt[standstill, 0])
    assert 0.5 * DEG < raw_noise < 3.0 * DEG        # ~1.3 deg tilt noise (crane.yaml)
    # the gyro reads the rate + ~0.5 deg/s bias (Fig. 6.1c/d)
    assert np.mean(log.raw_gyro[standstill, 0]) == pytest.approx(0.5 * DEG, abs=0.2 * DEG)


def test_lab_day_16kg_as_documented():
    scenario, log, r = run('lab_day', 'lab', 16.0)
    assert log.duration_s == pytest.approx(scenario.duration_s)
    assert_as_documented(r, scenario)
    # one bring-up: the soft landing touched down softly and the load was reeled back in
    # by the landed (planned) distance; the winch pays out a few cm more than that while
    # the load is lifted off again (the hardest-touchdown known miss), hence 0.1 m
    assert r['soft_landing: touchdown speed'].value < 0.02
    (reel,) = [a for a in scenario.winch_actions if a.kind == 'speed' and a.speed_m_s < 0]
    (brake,) = [a for a in scenario.winch_actions if a.kind == 'brake' and a.time_s > reel.time_s]
    before = log.wire_on_reel[log.t <= reel.time_s + 1e-9][-1]
    reeled = -reel.speed_m_s * (brake.time_s - reel.time_s)
    assert log.wire_on_reel[-1] - before == pytest.approx(reeled, abs=0.01)
    assert log.wire_on_reel[-1] == pytest.approx(log.wire_on_reel[0], abs=0.1)


@pytest.mark.parametrize('name', ['lift', 'lower', 'sine', 'heave', 'soft_landing', 'filters'])
@pytest.mark.parametrize('load', [0.0, 16.0])
def test_lab_scenarios_at_the_other_loads_as_documented(name, load):
    """The lab preset without a load (Sec. 6.2.1) and with the thesis' 16 kg."""
    scenario, _, r = run(name, 'lab', load)
    assert_as_documented(r, scenario)
    misses = {m.name for m in scenario.metrics if m.known_miss}
    if (name, load) == ('soft_landing', 16.0):
        # parked arms (position_control park rule): one soft contact.  Without the park
        # the integral wound up on the estimate's noise while stiction held the arms, and
        # the upper arm broke loose when the load landed: a second contact at 0.26 m/s
        assert r['hardest touchdown'].value < 0.02
        assert not misses
    if (name, load) == ('lower', 16.0):
        # stuck short by about the 1 deg bar: a known miss that may pass
        assert 0.5 * DEG < r['final error by 10 s after the ramp'].value < 1.5 * DEG
    if name in ('lift', 'lower', 'heave', 'filters') and load == 0.0:
        # the thesis' no-load lab runs: only the documented estimator miss of the lift
        assert misses <= {'max estimator error'}


def test_lab_day_without_a_load_as_documented():
    scenario, _, r = run('lab_day', 'lab', 0.0)
    assert_as_documented(r, scenario)
    assert 1.0 * DEG < r['heave: lower arm excursion'].value < 2.0 * DEG


def test_lab_day_6kg_as_documented():
    """`crane scenario lab_day --inprocess --load 6` (README): every row as documented."""
    scenario, _, r = run('lab_day', 'lab', 6.0)
    assert_as_documented(r, scenario)


@pytest.fixture(scope='module')
def thesis_lab_days():
    return {load: run('lab_day', 'thesis', load) for load in (16.0, 6.0)}


@pytest.mark.parametrize('load', [16.0, 6.0])
def test_thesis_lab_day_as_documented(thesis_lab_days, load):
    """`crane scenario lab_day --preset thesis`: every row as documented, both loads."""
    scenario, _, r = thesis_lab_days[load]
    assert_as_documented(r, scenario)
    currents = [name for name in r if 'current' in name]
    assert len(currents) == 6                      # sine mean, lower and lift peaks
    if load == 16.0:
        # the thesis' 16 kg currents are judged; the misses of the ramps that start with
        # the gravity estimate of the previous part, by the measured amount
        assert all(r[name].status == 'pass' for name in currents)
        assert 1e-3 < r['lower: max error from 5 s after the ramp'].value < 1.2e-3
        assert 5.0 < r['lower: settling time (1e-3 rad)'].value < 7.0
        assert 1e-2 < r['lift: max tracking error'].value < 1.5e-2
    else:
        # a 16 kg figure is no bound for 6 kg: reported; the currents below the 16 kg
        # run's, the integral action slower (metric_specs.INTEGRATOR_SPEED)
        heavy = thesis_lab_days[16.0][2]
        for name in currents:
            assert r[name].status == 'reported' and r[name].bound == (None, None)
            assert 0.3 < r[name].value < heavy[name].value
        for name in ('sine: max error after 3 s', 'heave: lower arm excursion',
                     'lower: max error from 5 s after the ramp',
                     'lower: settling time (1e-3 rad)'):
            assert r[name].status == 'reported' and r[name].bound == (None, None)
        assert r['lift: max tracking error'].bound == (None, 1e-2)   # still judged


def test_same_seed_gives_identical_trajectories():
    scenario = scenarios.build('sine', 'lab')
    a = InProcessLab('lab', seed=3).run(scenario, duration_s=5.0)
    b = InProcessLab('lab', seed=3).run(scenario, duration_s=5.0)
    c = InProcessLab('lab', seed=4).run(scenario, duration_s=5.0)
    for name in a.signals:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert not np.array_equal(a.q_est, c.q_est)


def test_controller_sees_the_reference_of_its_own_period():
    """Timing contract: the reference used at t_k is reference(t_k) (stream segments)."""
    scenario = scenarios.build('sine', 'thesis')
    log = InProcessLab('thesis').run(scenario, duration_s=2.0)
    for k in (1, 50, 199):
        expected = scenario.stream_sample(log.t[k]).position
        np.testing.assert_allclose(log.ref[k], expected, atol=1e-12)
    # true-state feedback: z1 = q - x_d of the plant state at t_k
    np.testing.assert_allclose(log.z1[1:, 1:], (log.q_true - log.ref)[1:, 1:], atol=1e-12)


def test_tip_log_matches_the_crane_model():
    from crane_description.crane_model import CraneModel
    from crane_description.parameters import load_parameters
    scenario = scenarios.build('sine', 'thesis')
    log = InProcessLab('thesis').run(scenario, duration_s=1.0)
    model = CraneModel(load_parameters('thesis'))
    for k in (0, 57, 99):
        np.testing.assert_allclose(log.tip[k], model.tip_position(log.q_true[k]), atol=1e-12)


def test_the_run_pauses_the_cyclic_collector_and_restores_it():
    """The loop runs with gc disabled; afterwards gc is as it was, also after an error."""
    import gc
    seen = []

    def progress(t_s, duration_s):
        seen.append(gc.isenabled())
        if t_s >= 1.0:
            raise RuntimeError('stop here')
    assert gc.isenabled()
    with pytest.raises(RuntimeError, match='stop here'):
        InProcessLab('lab').run('sine', progress=progress, duration_s=3.0)
    assert seen == [False, False] and gc.isenabled()
    gc.disable()
    try:
        log = InProcessLab('lab').run('sine', duration_s=0.5)
        assert not gc.isenabled()
    finally:
        gc.enable()
    assert len(log.t) == 50 and log.q_true.shape == (50, 3)


def test_bad_arguments():
    with pytest.raises(ValueError, match='preset'):
        InProcessLab('ship')
    with pytest.raises(ValueError, match='feedback'):
        InProcessLab('lab', feedback='guess')
    with pytest.raises(ValueError, match='control_period_s'):
        InProcessLab('lab', control_period_s=0.0)
    with pytest.raises(ValueError, match='defined for preset'):
        InProcessLab('lab').run(scenarios.build('sine', 'thesis'))


def test_sweep_soft_landing_prints_throughput():
    lines = []
    rows = sweep_soft_landing('lab', [2.0, 16.0], processes=2, out=lines.append)
    assert [row['mass_kg'] for row in rows] == [2.0, 16.0]
    for row in rows:
        assert 0.0 < row['touchdown_speed_m_s'] < 0.02
    assert 'scenarios/s' in lines[-1] and 'core' in lines[-1]
