"""Tests of the soft-landing path and speed profile (eqs. 4.21, 4.22; ERRATA 36-39, 44)."""

import math

import numpy as np
import pytest

from crane_winch.speed_profile import SpeedProfile


def thesis_profile(**kw):
    return SpeedProfile(0.5, 3.0, ends='thesis', **kw)


def lab_profile(s_end=12.0, start=0.01, end=0.01):
    return SpeedProfile(0.1, s_end, start_speed=start, end_speed=end)


def test_thesis_profile_ends_errata_39():
    p = thesis_profile()
    assert p.speed(0.0) == pytest.approx(0.5 / 4)
    assert p.speed(3.0) == pytest.approx(0.5 * (0.5 - math.atan(0.2 / 0.01) / math.pi))
    assert p.end_speed == pytest.approx(7.95e-3, abs=1e-5)
    # 3.3 mm/s jump at the branch switch s = 2.4
    jump = p.speed(2.4 - 1e-9) - p.speed(2.4 + 1e-9)
    assert jump == pytest.approx(3.3e-3, abs=1e-4)


def test_thesis_derivatives_errata_38():
    code = thesis_profile(thesis_derivatives=True)
    exact = thesis_profile()
    assert code.dspeed_ds(0.0) == pytest.approx(0.0796, abs=1e-4)
    assert exact.dspeed_ds(0.0) == pytest.approx(7.96, abs=0.01)
    assert code.dspeed_ds(2.8) == pytest.approx(-0.159, abs=1e-3)
    assert exact.dspeed_ds(2.8) == pytest.approx(-15.9, abs=0.1)
    assert code.speed(1.3) == exact.speed(1.3)


def test_thesis_timing_errata_36():
    """ds/dt = v(s) from s = 0: s = 2.4 at 4.89 s, v = u_max/2 at 5.72 s."""
    p = thesis_profile()
    s, t, dt, t_switch, t_half = 0.0, 0.0, 1e-4, None, None
    while t < 8.0:
        k1 = p.speed(s)
        s += 0.5 * dt * (k1 + p.speed(s + dt * k1))
        t += dt
        if t_switch is None and s >= 2.4:
            t_switch = t
        if t_half is None and s > 2.5 and p.speed(s) <= 0.25:
            t_half = t
    assert t_switch == pytest.approx(4.89, abs=0.01)
    assert t_half == pytest.approx(5.72, abs=0.01)


@pytest.mark.parametrize('profile', [
    thesis_profile(), lab_profile(), lab_profile(1.0, 0.05, 0.02)],
    ids=['thesis', 'lab12', 'lab1'])
def test_exact_derivatives_match_finite_differences(profile):
    rng = np.random.default_rng(7)
    h = 1e-6
    for s in rng.uniform(profile.s_start, profile.s_end, 200):
        if profile.ends == 'thesis' and abs(s - profile.s_switch) < 1e-3:
            continue
        v, vp, vpp = profile.evaluate(s)
        fd1 = (profile.speed(s + h) - profile.speed(s - h)) / (2 * h)
        fd2 = (profile.dspeed_ds(s + h) - profile.dspeed_ds(s - h)) / (2 * h)
        np.testing.assert_allclose(vp, fd1, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(vpp, fd2, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize('start, end, s_end', [(0.01, 0.01, 12.0), (0.1, 0.02, 1.0),
                                               (0.03, 0.005, 3.0)])
def test_lab_profile_ends_errata_39_44(start, end, s_end):
    p = SpeedProfile(0.1, s_end, start_speed=start, end_speed=end)
    assert p.wire_speed(0.0) == pytest.approx(start, rel=1e-12)
    assert p.wire_speed(s_end) == pytest.approx(end, rel=1e-12)
    assert p.wire_speed(s_end + 1.0) == end and p.dspeed_ds(s_end + 1.0) == 0.0
    grid = np.linspace(0.0, s_end, 20001)
    speeds = np.array([p.wire_speed(s) for s in grid])
    assert np.all(speeds > 0.0) and np.all(speeds <= 0.1 + 1e-12)
    assert speeds.max() > 0.095                         # reaches the plateau
    for s in np.append(grid[::500], [p.s_switch, 0.8 * s_end]):   # continuous: no branch jump
        assert abs(p.wire_speed(s + 1e-9) - p.wire_speed(s - 1e-9)) < 1e-7


def test_path_eq_4_21():
    p = SpeedProfile(0.1, 12.0, start_speed=0.01, end_speed=0.01, initial_wire_m=80.0)
    assert p.path(0.0) == 80.0 and p.path(12.0) == 68.0 and p.path_ds(3.0) == -1.0


@pytest.mark.parametrize('kwargs, match', [
    (dict(u_max=0.0, s_end=3.0, ends='thesis'), 'u_max'),
    (dict(u_max=0.1, s_end=0.0, ends='thesis'), 's_end'),
    (dict(u_max=0.1, s_end=3.0, f=1.0, ends='thesis'), 'f must'),
    (dict(u_max=0.1, s_end=3.0, f=0.0, ends='thesis'), 'f must'),
    (dict(u_max=0.1, s_end=3.0, f=-0.5, ends='thesis'), 'f must'),
    (dict(u_max=0.1, s_end=3.0, shape_a2=0.0, ends='thesis'), 'shape_a2'),
    (dict(u_max=0.1, s_end=3.0, ends='nope'), 'ends'),
    (dict(u_max=0.1, s_end=3.0), 'start_speed'),
    (dict(u_max=0.1, s_end=3.0, start_speed=0.01, end_speed=0.2), 'end_speed'),
    (dict(u_max=0.1, s_end=3.0, start_speed=0.0, end_speed=0.01), 'start_speed'),
    (dict(u_max=float('nan'), s_end=3.0, ends='thesis'), 'finite'),
    (dict(u_max=0.1, s_end=3.0, path_slope=0.0, ends='thesis'), 'path_slope'),
])
def test_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SpeedProfile(**kwargs)
