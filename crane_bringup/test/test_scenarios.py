"""Scenario definitions: timelines, events, metric specs (no simulation, fast)."""

import math

import pytest

from crane_bringup import metrics, scenarios
from crane_bringup.scenarios import DEG

ALL = sorted(scenarios.SCENARIOS)


@pytest.mark.parametrize('preset', scenarios.PRESETS)
@pytest.mark.parametrize('name', ALL)
def test_every_scenario_builds_with_known_metric_functions(name, preset):
    scenario = scenarios.build(name, preset)
    assert scenario.name == name and scenario.preset == preset
    assert scenario.duration_s > 0.0 and scenario.steps == round(scenario.duration_s / 0.01)
    assert scenario.segments[0].start_s == 0.0
    assert scenario.metrics, 'a scenario without metrics cannot pass or fail'
    for spec in scenario.metrics:
        assert hasattr(metrics, spec.function), spec.function
        low, high = spec.bound
        assert low is not None or high is not None
        assert spec.source, 'every bound names its source: %s' % spec.name
    for t, kind, payload in scenario.events():
        assert 0.0 <= t < scenario.duration_s
    # the start pose is inside the joint limits
    low, high = scenarios.ramp_end_points(preset, margin_rad=0.0)
    for j in (1, 2):
        assert low[j] <= scenario.initial_positions[j] <= high[j]


def test_ramp_end_points_are_table_4_3_minus_the_margin():
    low, high = scenarios.ramp_end_points('lab')
    assert low[1] == pytest.approx((30.2 + 2.0) * DEG)
    assert high[1] == pytest.approx((86.0 - 2.0) * DEG)
    assert low[2] == pytest.approx((-90.5 + 2.0) * DEG)
    assert high[2] == pytest.approx((-24.4 - 2.0) * DEG)


@pytest.mark.parametrize('name', ['lift', 'lower'])
def test_ramp_timeline_starts_at_rest_at_the_ramp_start(name):
    """ERRATA 23: start at rest at the ramp start; 7 s ramp; lab waits for the estimator."""
    for preset in scenarios.PRESETS:
        scenario = scenarios.build(name, preset)
        settle = scenario.estop_until_s
        assert settle == (scenarios.LAB_SETTLE_S if preset == 'lab' else 0.0)
        start = scenario.stream_sample(0.0)
        assert start.position == pytest.approx(scenario.initial_positions)
        mid = scenario.stream_sample(settle + 3.5)
        end = scenario.stream_sample(settle + 7.0)
        low, high = scenarios.ramp_end_points(preset)
        target = high if name == 'lift' else low
        assert end.position == pytest.approx(target)
        assert mid.position[1] == pytest.approx(0.5 * (low[1] + high[1]))
        assert abs(mid.velocity[1]) == pytest.approx((high[1] - low[1]) / 7.0)


def test_sine_is_about_the_start_pose():
    """ERRATA 22 / eq. 4.17: theta_d = q0 + 5 deg sin(pi t / 4), both arms."""
    scenario = scenarios.build('sine', 'thesis')
    for t in (0.0, 1.0, 2.0, 6.0):
        ref = scenario.stream_sample(t)
        for j in (1, 2):
            expected = scenarios.A2_POSE[j] + 5.0 * DEG * math.sin(math.pi * t / 4.0)
            assert ref.position[j] == pytest.approx(expected)
            assert ref.velocity[j] == pytest.approx(
                5.0 * DEG * math.pi / 4.0 * math.cos(math.pi * t / 4.0))
        assert ref.position[0] == 0.0


def test_heave_moves_only_the_upper_arm():
    """Eq. 6.1: theta3_d = -55 deg + 5 deg sin(pi t), lower arm held."""
    scenario = scenarios.build('heave', 'lab')
    settle = scenario.estop_until_s
    ref = scenario.stream_sample(settle + 0.5)
    assert ref.position[2] == pytest.approx(-50.0 * DEG)
    assert ref.position[1] == pytest.approx(45.0 * DEG)
    assert ref.velocity[1] == 0.0


@pytest.mark.parametrize('preset, u_max', [('lab', 0.1), ('thesis', 0.5)])
def test_soft_landing_goal(preset, u_max):
    scenario = scenarios.build('soft_landing', preset)
    (action,) = scenario.winch_actions
    assert action.kind == 'soft_land' and action.u_max_m_s == 0.0   # the preset's u_max
    drop = scenarios.load_height(preset, scenarios.A2_POSE) - scenario.ground_height
    if preset == 'lab':
        assert action.distance_m == pytest.approx(drop)
        assert 1.0 < drop < 2.0                            # keep the lab run short
    else:
        assert action.distance_m == 3.0                    # ERRATA 36: s in [0, 3]
        assert drop > 3.0 + 0.1                            # no touchdown in the thesis run


def test_lab_day_is_one_timeline_with_every_part():
    scenario = scenarios.build('lab_day', 'lab', 16.0)
    for part in ('filters', 'soft_landing', 'sine', 'heave', 'lower', 'lift'):
        assert part in scenario.phases
        assert any(m.name.startswith(part + ': ') for m in scenario.metrics)
    starts = [s.start_s for s in scenario.segments]
    assert starts == sorted(starts)
    kinds = [kind for _, kind, _ in scenario.events()]
    assert kinds[0] == 'estop_release'
    assert kinds.count('target') == 2      # shaped moves to the heave and lower start poses
    winch = [p.kind for _, kind, p in scenario.events() if kind == 'winch']
    assert winch == ['soft_land', 'speed', 'brake']          # land, reel back in, brake
    # every metric window lies inside its part
    for metric in scenario.metrics:
        part = metric.name.split(': ')[0]
        start, end = scenario.phases[part]
        for key in ('t_from', 't_to', 't_at'):
            if metric.kwargs.get(key) is not None:
                assert start - 1e-9 <= metric.kwargs[key] <= end + 1e-9, metric.name
    # the ground lies below every load position of the arm parts (lowest at the low ramp end)
    low, _ = scenarios.ramp_end_points('lab')
    assert scenarios.load_height('lab', low) > scenario.ground_height + 0.1


def test_shifted_parts_keep_their_reference():
    part = scenarios.build('sine', 'lab')
    segment = part.segments[-1].shifted(100.0)
    assert segment.start_s == part.segments[-1].start_s + 100.0
    a = part.segments[-1].source.sample(5.0)
    b = segment.source.sample(105.0)
    assert a == b


@pytest.mark.parametrize('kwargs, match', [
    (dict(name='x', preset='ship'), 'preset'),
    (dict(name='x', preset='lab', load_mass_kg=-1.0), 'load_mass_kg'),
    (dict(name='x', preset='lab', duration_s=0.0), 'duration_s'),
])
def test_scenario_validation(kwargs, match):
    args = dict(load_mass_kg=0.0, duration_s=1.0, initial_positions=scenarios.A2_POSE,
                segments=[scenarios.ReferenceSegment(0.0, 'stream',
                                                     scenarios.HoldReference(scenarios.A2_POSE))])
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        scenarios.Scenario(**args)


def test_bad_definitions_are_rejected():
    with pytest.raises(ValueError, match='unknown scenario'):
        scenarios.build('swim')
    with pytest.raises(ValueError, match='segment kind'):
        scenarios.ReferenceSegment(0.0, 'jump')
    with pytest.raises(ValueError, match='distance_m'):
        scenarios.WinchAction(1.0, 'soft_land', distance_m=0.0)
    hold = scenarios.ReferenceSegment(0.0, 'stream', scenarios.HoldReference(scenarios.A2_POSE))
    with pytest.raises(ValueError, match='winch actions need a feedback sample'):
        scenarios.Scenario('x', 'lab', 0.0, 5.0, scenarios.A2_POSE, [hold],
                           winch_actions=[scenarios.WinchAction(0.0, 'brake')])
    with pytest.raises(ValueError, match='first reference segment'):
        scenarios.Scenario('x', 'lab', 0.0, 5.0, scenarios.A2_POSE,
                           [scenarios.ReferenceSegment(1.0, 'target',
                                                       position=scenarios.A2_POSE)])


def test_touchdown_metrics_first_and_hardest_contact():
    """The first contact can be soft and a later one hard: both metrics see their own."""
    class Log:
        touchdowns = [(10.0, 0.01), (10.5, 0.004), (12.0, 0.37), (30.0, 0.9)]
    assert metrics.touchdown_speed(Log(), t_from=5.0, t_to=20.0) == 0.01
    assert metrics.max_touchdown_speed(Log(), t_from=5.0, t_to=20.0) == 0.37
    assert metrics.max_touchdown_speed(Log(), t_from=10.2, t_to=11.0) == 0.004
    assert metrics.max_touchdown_speed(Log(), t_from=40.0) == 0.0
