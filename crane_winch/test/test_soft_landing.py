"""Tests of the soft-landing controller (thesis Sec. 4.2, ERRATA 20, 36-44).

Closed-loop runs use crane_winch.simulate (WinchModel plant, exponential integrator,
zero-order hold of the controller's voltage, ground contact -> slack wire).
"""

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from crane_description.parameters import load_parameters
from crane_description.winch_model import WinchModel
from crane_winch.simulate import simulate_landing
from crane_winch.soft_landing import (SoftLandingController, gains_from_lyapunov,
                                      preset_defaults)

LAB = WinchModel(load_parameters('lab'))
THESIS = WinchModel(load_parameters('thesis'))


def lab_controller(model=LAB, mass=16.0, **kw):
    return SoftLandingController(model, law='derived', load_mass_kg=mass,
                                 profile=dict(u_max=0.1, end_speed=0.01), **kw)


def scaled_reel_inertia(factor):
    """Lab model whose reel inertia I(L) is factor x the true one (all its masses scaled)."""
    params = load_parameters('lab')
    for key in ('reel_mass_kg', 'flange_mass_kg', 'wire_linear_density_kg_per_m'):
        params['winch'][key] *= factor
    return WinchModel(params)


# ----------------------------------------------------------------- gains, ERRATA 20
def test_gains_from_lyapunov_table_4_5():
    np.testing.assert_allclose(gains_from_lyapunov((0.01, 0.1, 0.0001)), (-50, -5, -5000))
    # the pitfall the helper avoids: scipy with +Q returns the unstable +50
    assert solve_continuous_lyapunov([[0.01]], [[1.0]])[0][0] == pytest.approx(50.0)
    # the closed form -q / (2 p) is scipy's solve_continuous_lyapunov([[p]], [[-q]])
    rng = np.random.default_rng(45)
    for _ in range(20):
        p, q = rng.uniform(1e-5, 10.0, 3), rng.uniform(1e-3, 10.0, 3)
        expected = [solve_continuous_lyapunov([[a]], [[-b]])[0][0] for a, b in zip(p, q)]
        np.testing.assert_allclose(gains_from_lyapunov(tuple(p), tuple(q)), expected,
                                   rtol=1e-12, atol=0.0)


def test_default_gains_are_table_4_5():
    ctl = lab_controller()
    assert (ctl.p1, ctl.p2, ctl.p3) == (0.01, 0.1, 0.0001)
    np.testing.assert_allclose((ctl.a1, ctl.a2, ctl.a3), (-50, -5, -5000))


@pytest.mark.parametrize('gains, match', [
    (dict(p1=0.0), 'p1 must be > 0'), (dict(a2=5.0), 'a2 must be < 0'),
    (dict(a3=float('nan')), 'a3'), (dict(p9=1.0), 'unknown gain'), (dict(p2='x'), 'number')])
def test_set_gains_validation_keeps_old_values(gains, match):
    ctl = lab_controller()
    with pytest.raises(ValueError, match=match):
        ctl.set_gains(a1=-10.0, **gains)
    assert ctl.a1 == -50.0


def test_set_gains_runtime():
    ctl = lab_controller()
    ctl.set_gains(p1=0.02)
    assert ctl.a1 == pytest.approx(-25.0)
    ctl.set_gains(a2=-7.0)
    assert ctl.a2 == -7.0


@pytest.mark.parametrize('settings, match', [
    (dict(u_max=0.0), 'u_max'), (dict(f=1.0), 'f must'), (dict(f=0.0), 'f must'),
    (dict(f=-0.1), 'f must'), (dict(end_speed=0.5), 'end_speed'),
    (dict(distance_m=-1.0), 'distance_m'), (dict(bogus=1), 'unknown')])
def test_set_profile_validation(settings, match):
    ctl = lab_controller()
    with pytest.raises(ValueError, match=match):
        ctl.set_profile(**settings)
    assert ctl.profile_settings['u_max'] == 0.1


def test_detector_validation():
    ctl = lab_controller()
    with pytest.raises(ValueError, match='touchdown_fraction'):
        ctl.set_detector(touchdown_fraction=1.5)
    with pytest.raises(ValueError, match='must be < touchdown_arm_fraction'):
        ctl.set_detector(touchdown_fraction=0.8)


def test_reset_refuses_to_empty_the_reel():
    ctl = lab_controller()
    with pytest.raises(ValueError, match='3-wrap reserve'):
        ctl.reset(5.0, 0.0, distance_m=4.9)


def test_idle_and_step_validation():
    ctl = lab_controller()
    assert ctl.step(1e-3, 50.0, 0.0, 0.0) == 0.0 and ctl.phase == 'idle'
    ctl.reset(50.0)
    with pytest.raises(ValueError, match='dt'):
        ctl.step(0.0, 50.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='current_a'):
        ctl.step(1e-3, 50.0, 0.0, float('nan'))


# ----------------------------------------------------------------- Lyapunov check of the law
def _vdot3(ctl, plant, mass, length, rate, current, s, h=1e-7):
    prof = ctl.profile

    def zs(length, rate, current, s):
        v, vp, vpp = prof.evaluate(s)
        ctl._law(1e-3, length, rate, current, s, v, vp, vpp)
        return np.array([ctl.z1, ctl.z2, ctl.z3])

    v, vp, vpp = prof.evaluate(s)
    voltage = ctl._law(1e-3, length, rate, current, s, v, vp, vpp)
    z = np.array([ctl.z1, ctl.z2, ctl.z3])
    f = plant.derivatives_scalar(length, rate, current, voltage, mass)
    plus = zs(length + h * f[0], rate + h * f[1], current + h * f[2], s + h * v)
    minus = zs(length - h * f[0], rate - h * f[1], current - h * f[2], s - h * v)
    zdot = (plus - minus) / (2 * h)
    p = np.array([ctl.p1, ctl.p2, ctl.p3])
    a = np.array([ctl.a1, ctl.a2, ctl.a3])
    return (float(np.sum(p * z * zdot)), float(np.sum(p * a * z * z)),
            float(np.sum(np.abs(p * z * zdot))))


@pytest.mark.parametrize('preset, mass', [('lab', 16.0), ('lab', 0.0), ('thesis', 16.0)])
def test_derived_law_makes_vdot3_negative_definite(preset, mass):
    """dV3/dt = p1 a1 z1^2 + p2 a2 z2^2 + p3 a3 z3^2 along the model (ERRATA 41-43)."""
    model = WinchModel(load_parameters(preset))
    ctl = SoftLandingController(model, law='derived', load_mass_kg=mass, current_loop='continuous',
                                profile=dict(u_max=0.1, end_speed=0.01))
    ctl.reset(100.0, 0.0, distance_m=12.0)
    rng = np.random.default_rng(11)
    for _ in range(25):
        s = rng.uniform(0.0, 12.0)
        length = ctl.profile.path(s) + rng.normal(0, 0.01)
        rate = -ctl.profile.wire_speed(s) + rng.normal(0, 0.02)
        current = model.holding_current(length, mass) + rng.normal(0, 0.5)
        vdot, expected, scale = _vdot3(ctl, model, mass, length, rate, current, s)
        assert expected < 0.0
        np.testing.assert_allclose(vdot, expected, rtol=1e-4, atol=1e-6 * scale)


def test_thesis_law_vdot3_is_not_negative_definite():
    """ERRATA 41: the appendix law converges only thanks to high gains; V3 can grow."""
    ctl = SoftLandingController(THESIS, law='thesis', load_mass_kg=16.0, current_loop='continuous',
                                profile=dict(u_max=0.5, distance_m=3.0, ends='thesis'))
    ctl.reset(100.0)
    rng = np.random.default_rng(12)
    growing = 0
    for _ in range(25):
        s = rng.uniform(0.0, 3.0)
        length = ctl.profile.path(s) + rng.normal(0, 0.01)
        rate = -ctl.profile.wire_speed(s) + rng.normal(0, 0.02)
        v, vp, vpp = ctl.profile.evaluate(s)
        ctl._law(1e-3, length, rate, 0.0, s, v, vp, vpp)
        current = ctl.alpha2                     # z3 = 0: only steps 1-2 matter
        vdot, expected, _ = _vdot3(ctl, THESIS, 16.0, length, rate, current, s)
        growing += vdot > 0.0
    assert growing > 0


# ----------------------------------------------------------------- thesis reproduction
@pytest.fixture(scope='module')
def thesis_run():
    settings = preset_defaults('thesis')
    ctl = SoftLandingController(THESIS, law=settings['law'], load_mass_kg=16.0,
                                current_loop=settings['current_loop'],
                                touchdown_detection=settings['touchdown_detection'],
                                profile=dict(u_max=settings['u_max'],
                                             distance_m=settings['distance_m'],
                                             ends=settings['ends'],
                                             thesis_derivatives=settings['thesis_derivatives']))
    ctl.reset(100.0)
    res = simulate_landing(THESIS, ctl, 16.0, 100.0, 21.0, dt_s=1e-4, plant_substeps=1,
                           initial_current_a=0.0, record_every=10)
    return ctl, res


def test_thesis_reproduction_path_and_speed(thesis_run):
    """Sec. 4.2.5 / Fig. 4.7 with the appendix plant and law (16 kg, u_max 0.5, s in [0, 3])."""
    ctl, res = thesis_run
    running = res.s < 3.0 - 1e-9
    late = (res.t > 0.5) & running
    assert np.max(np.abs(res.z1)) < 6e-3                       # ref 5.84 mm
    assert res.t[np.argmax(np.abs(res.z1))] < 0.5              # ... at the start
    assert np.max(np.abs(res.z1[late])) < 1.5e-3               # ref 1.16 mm
    assert np.max(np.abs(res.speed_error[late])) < 0.02        # ref 0.0188 m/s
    assert res.V[0] == -24.0                                   # saturates at t = 0 (ERRATA 39)
    assert np.all(np.abs(res.V) <= 24.0)
    assert res.t[np.searchsorted(res.s, 2.4)] == pytest.approx(4.89, abs=0.02)   # ERRATA 36


def test_thesis_reproduction_end_errata_44(thesis_run):
    """At the end s saturates at s2 and v(s2) = 7.95 mm/s is still fed: constant deviation."""
    ctl, res = thesis_run
    assert ctl.s == 3.0
    assert ctl.s_dot * 1.0 == pytest.approx(7.95e-3, abs=1e-4)          # profile's end value
    assert res.speed_error[-1] == pytest.approx(7.95e-3, abs=3e-4)
    assert res.z1[-1] == pytest.approx(-1.7e-3, abs=1e-4)


# ----------------------------------------------------------------- lab landings
# the lab acceptance grid: surfaces 12 m and 1 m below the start, loads 0, 6 and 16 kg, and
# the controller's model nominal or off by +-20 % in load mass or in reel inertia (a mass
# error means nothing for the empty hook: no such case for 0 kg)
MODEL_ERRORS = [
    # (controller mass factor, controller reel-inertia factor)
    (1.0, 1.0), (0.8, 1.0), (1.2, 1.0), (1.0, 0.8), (1.0, 1.2)]
LANDING_CASES = [
    # (true load kg, distance m, controller mass factor, controller reel-inertia factor)
    (mass, distance, mass_factor, inertia_factor)
    for distance in (12.0, 1.0) for mass in (0.0, 6.0, 16.0)
    for mass_factor, inertia_factor in MODEL_ERRORS
    if mass > 0.0 or mass_factor == 1.0
] + [
    # beyond the grid: both errors at once
    (6.0, 1.0, 1.2, 0.8), (6.0, 1.0, 0.8, 1.2),
]


def test_landing_cases_cover_the_acceptance_grid():
    grid = {(m, d, mf, jf) for d in (12.0, 1.0) for m in (0.0, 6.0, 16.0)
            for mf, jf in MODEL_ERRORS if m > 0.0 or mf == 1.0}
    assert len(grid) == 26 and grid <= set(LANDING_CASES)
    assert len(set(LANDING_CASES)) == len(LANDING_CASES)


@pytest.mark.parametrize('mass, distance, mass_factor, inertia_factor', LANDING_CASES)
def test_lab_soft_landing(mass, distance, mass_factor, inertia_factor):
    """Touchdown <= 0.02 m/s, path error <= 5 mm, |V| <= 24 V, winch stops after touchdown."""
    model = LAB if inertia_factor == 1.0 else scaled_reel_inertia(inertia_factor)
    ctl = lab_controller(model, mass * mass_factor)
    ctl.reset(100.0, 0.0, distance_m=distance)
    res = simulate_landing(LAB, ctl, mass, 100.0, 200.0, dt_s=1e-3, plant_substeps=3,
                           ground_distance_m=distance)
    assert res.touchdown_time_s is not None
    assert 0.0 < res.touchdown_speed_m_s <= 0.02
    before = res.t <= res.touchdown_time_s
    assert np.max(np.abs(res.z1[before])) <= 5e-3
    assert np.max(np.abs(res.V)) < 24.0                    # never even saturates (peak ~14.9 V)
    assert ctl.phase == 'landed' and ctl.brake_requested
    assert abs(res.Ldot[-1]) < 2e-3
    contact = 100.0 - distance
    assert contact - 0.06 < res.L[-1] < contact            # slack wire, bounded overrun
    if mass > 0.0:
        assert ctl.touchdown_detected
        assert res.detected_time_s - res.touchdown_time_s < 0.1
        assert contact - 0.01 < res.L[-1]                  # ~5 mm of slack paid out
        after = res.t > res.detected_time_s
        assert np.all(res.L[after] <= contact + 1e-4)      # never lifts the load again
    else:
        assert not ctl.touchdown_detected                  # no tension signature: path end


def test_lab_speed_follows_profile_and_starts_from_current_speed():
    ctl = lab_controller()
    ctl.reset(100.0, 0.05, distance_m=1.0)
    assert ctl.profile.wire_speed(0.0) == pytest.approx(0.05)
    res = simulate_landing(LAB, ctl, 16.0, 100.0, 60.0, dt_s=1e-3, plant_substeps=3,
                           ground_distance_m=1.0, initial_rate_m_s=-0.05)
    before = res.t <= res.touchdown_time_s
    assert np.max(np.abs(res.speed_error[before])) < 2e-3
    assert res.touchdown_speed_m_s == pytest.approx(0.01, abs=1e-3)


def test_no_false_touchdown_while_lowering():
    """A hanging load that never lands: the detector must not fire; the winch stops at the end."""
    ctl = lab_controller()
    ctl.reset(100.0, 0.0, distance_m=1.0)
    simulate_landing(LAB, ctl, 16.0, 100.0, 60.0, dt_s=1e-3, plant_substeps=3)
    assert not ctl.touchdown_detected and ctl.phase == 'landed'
    assert ctl.tension_estimate_n == pytest.approx(16 * 9.81, rel=0.02)


def test_preset_defaults():
    assert preset_defaults('lab')['law'] == 'derived'
    assert preset_defaults('thesis')['u_max'] == 0.5
    with pytest.raises(ValueError, match='preset'):
        preset_defaults('x')
    assert math.isfinite(LAB.minimum_wire_on_reel_m)
