"""Tests of the joint reference generator (shaping, streams, clamps, stop sensors, hold)."""

import math

import numpy as np
import pytest

from crane_control.reference import (
    RampReference, ReferenceGenerator, SineReference, TrapezoidProfile)

LOWER = (-math.inf, math.radians(30.2), math.radians(-90.5))  # Table 4.3
UPPER = (math.inf, math.radians(86.0), math.radians(-24.4))
Q0 = (0.0, math.radians(45.0), math.radians(-45.0))


def make_generator(**kwargs):
    kwargs.setdefault('margin_rad', math.radians(1.0))
    kwargs.setdefault('max_velocity_rad_s', 0.2)
    kwargs.setdefault('max_acceleration_rad_s2', 0.5)
    gen = ReferenceGenerator(LOWER, UPPER, **kwargs)
    gen.hold(0.0, Q0)
    return gen


def sample_series(gen, t_end, dt=1e-3, **kwargs):
    times = np.arange(0.0, t_end + dt / 2, dt)
    refs = [gen.sample(t, **kwargs) for t in times]
    return (times, np.array([r.position for r in refs]), np.array([r.velocity for r in refs]),
            np.array([r.acceleration for r in refs]))


@pytest.mark.parametrize('p0, v0, target', [
    (0.0, 0.0, 1.0), (0.0, 0.0, 0.01), (0.0, 0.15, 1.0), (0.0, -0.18, 0.5),
    (0.0, 0.19, 0.01), (0.0, 0.19, -0.5), (0.3, 0.0, -1.0), (0.0, 0.0, 0.0),
])
def test_trapezoid_exact_derivatives_and_limits(p0, v0, target):
    """Velocity is the derivative of position, acceleration of velocity; limits hold."""
    prof = TrapezoidProfile(0.0, p0, v0, target, 0.2, 0.5)
    dt = 1e-4
    times = np.arange(0.0, prof.end_time + 0.5, dt)
    samples = np.array([prof.sample(t) for t in times])
    pos, vel, acc = samples.T
    np.testing.assert_allclose(pos[0], p0)
    np.testing.assert_allclose(vel[0], v0)
    np.testing.assert_allclose(np.gradient(pos, dt)[1:-1], vel[1:-1], atol=1e-4)
    # trapezoid integration of v and a reproduces p and v exactly (piecewise polynomials)
    np.testing.assert_allclose(pos[0] + np.concatenate([[0], np.cumsum(
        0.5 * (vel[1:] + vel[:-1]) * dt)]), pos, atol=1e-8)
    assert np.max(np.abs(vel)) <= 0.2 + 1e-12
    assert np.max(np.abs(acc)) <= 0.5 + 1e-12
    np.testing.assert_allclose(pos[-1], target, atol=1e-12)
    assert vel[-1] == 0.0


def test_trapezoid_is_time_optimal_for_a_rest_to_rest_move():
    prof = TrapezoidProfile(0.0, 0.0, 0.0, 1.0, 0.2, 0.5)
    # accelerate 0.4 s, cruise (1 - 0.08) / 0.2 = 4.6 s, decelerate 0.4 s
    assert prof.end_time == pytest.approx(5.4)
    short = TrapezoidProfile(0.0, 0.0, 0.0, 0.02, 0.2, 0.5)
    assert short.end_time == pytest.approx(2 * math.sqrt(0.02 / 0.5))


def test_set_target_shapes_and_clamps_to_limits_minus_margin():
    gen = make_generator()
    gen.set_target(0.0, (0.5, math.radians(120.0), math.radians(-60.0)))
    assert gen.active_target[1] == pytest.approx(math.radians(85.0))
    times, pos, vel, acc = sample_series(gen, 8.0)
    assert np.max(np.abs(vel)) <= 0.2 + 1e-12
    assert np.max(np.abs(acc)) <= 0.5 + 1e-12
    np.testing.assert_allclose(pos[-1], (0.5, math.radians(85.0), math.radians(-60.0)))
    assert np.max(pos[:, 1]) <= math.radians(85.0) + 1e-12


def test_retarget_while_moving_has_no_jump():
    gen = make_generator()
    gen.set_target(0.0, (0.0, math.radians(80.0), math.radians(-30.0)))
    before = gen.sample(1.0)
    gen.set_target(1.0, (0.0, math.radians(40.0), math.radians(-80.0)))
    after = gen.sample(1.0)
    np.testing.assert_allclose(after.position, before.position, atol=1e-12)
    np.testing.assert_allclose(after.velocity, before.velocity, atol=1e-12)
    times, pos, vel, _ = sample_series(gen, 12.0)
    assert np.max(np.abs(np.diff(pos, axis=0))) <= 0.2 * 1e-3 + 1e-9
    np.testing.assert_allclose(pos[-1], (0.0, math.radians(40.0), math.radians(-80.0)))


def test_stream_followed_as_given_and_extrapolated():
    gen = make_generator()
    gen.set_stream(2.0, (0.1, 0.9, -0.8), (0.01, 0.02, -0.03), (0.0, 0.1, 0.0))
    ref = gen.sample(2.0)
    np.testing.assert_allclose(ref.position, (0.1, 0.9, -0.8))
    np.testing.assert_allclose(ref.velocity, (0.01, 0.02, -0.03))
    ref = gen.sample(2.1)
    np.testing.assert_allclose(ref.position, (0.101, 0.9 + 0.002 + 0.0005, -0.803))
    np.testing.assert_allclose(ref.velocity, (0.01, 0.03, -0.03))


def test_stale_stream_brakes_to_rest():
    gen = make_generator(stream_timeout_s=0.2)
    gen.set_stream(0.0, Q0, (0.0, 0.1, -0.1), None)
    times, pos, vel, acc = sample_series(gen, 3.0)
    assert np.all(np.abs(vel[-1]) == 0.0)
    # continuous: no jump in position or velocity at the timeout
    assert np.max(np.abs(np.diff(vel, axis=0))) <= 0.5 * 1e-3 + 1e-9
    stop = Q0[1] + 0.1 * 0.2 + 0.1 ** 2 / (2 * 0.5)
    assert pos[-1, 1] == pytest.approx(stop)


def test_stream_clamped_at_limits():
    gen = make_generator()
    gen.set_stream(0.0, (0.0, math.radians(90.0), math.radians(-100.0)), (0.0, 0.1, -0.1))
    ref = gen.sample(0.0)
    assert ref.position[1] == pytest.approx(math.radians(85.0))
    assert ref.position[2] == pytest.approx(math.radians(-89.5))
    assert ref.velocity[1] == 0.0 and ref.velocity[2] == 0.0


def test_active_stop_sensor_blocks_motion_into_it():
    """Lower stop active: the reference may not go below the measured position."""
    gen = make_generator()
    gen.set_target(0.0, (0.0, math.radians(35.0), math.radians(-45.0)))
    q_meas = (0.0, math.radians(44.0), math.radians(-45.0))
    lower = (False, True, False)
    ref = gen.sample(0.5, measured_position_rad=q_meas, lower_stop_active=lower)
    assert ref.position[1] >= q_meas[1]
    assert ref.velocity[1] == 0.0
    later = gen.sample(2.0, measured_position_rad=q_meas, lower_stop_active=lower)
    assert later.position[1] == pytest.approx(ref.position[1])
    # released: no jump, and a move away from the stop is allowed
    released = gen.sample(2.01)
    assert released.position[1] == pytest.approx(ref.position[1])
    gen.set_target(2.01, (0.0, math.radians(60.0), math.radians(-45.0)))
    up = gen.sample(3.0, measured_position_rad=q_meas, lower_stop_active=lower)
    assert up.position[1] > ref.position[1] and up.velocity[1] > 0.0


def test_upper_stop_sensor_and_missing_measurement():
    gen = make_generator()
    gen.set_stream(0.0, (0.0, 1.2, -0.5), (0.0, 0.1, 0.0))
    q_meas = (0.0, 1.1, -0.5)
    ref = gen.sample(0.0, measured_position_rad=q_meas, upper_stop_active=(False, True, False))
    assert ref.position[1] == pytest.approx(1.1)
    assert ref.velocity[1] == 0.0
    with pytest.raises(ValueError, match='measured_position_rad is required'):
        gen.sample(0.1, upper_stop_active=(False, True, False))


def test_hold_at_measured_position():
    gen = make_generator()
    gen.set_target(0.0, (0.3, 1.2, -0.6))
    q_meas = (0.05, 0.9, -0.7)
    gen.hold(1.0, q_meas)
    ref = gen.sample(1.0)
    np.testing.assert_allclose(ref.position, q_meas)
    assert ref.velocity == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(gen.sample(5.0).position, q_meas)


@pytest.mark.parametrize('kwargs, message', [
    ({'margin_rad': -0.1}, 'margin_rad'),
    ({'margin_rad': 1.0}, 'exceeds upper limit'),
    ({'max_velocity_rad_s': 0.0}, 'max_velocity_rad_s'),
    ({'max_acceleration_rad_s2': (0.5, float('nan'), 0.5)}, 'max_acceleration_rad_s2'),
    ({'stream_timeout_s': 0.0}, 'stream_timeout_s'),
])
def test_constructor_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ReferenceGenerator(LOWER, UPPER, **kwargs)


def test_input_validation():
    gen = make_generator()
    with pytest.raises(ValueError, match='position_rad must have 3 entries'):
        gen.set_target(0.0, (0.1, 0.2))
    with pytest.raises(ValueError, match=r'position_rad\[1\] must be finite'):
        gen.set_stream(0.0, (0.1, float('nan'), 0.2))
    with pytest.raises(ValueError, match='lower_stop_active must have 3'):
        gen.sample(0.0, Q0, lower_stop_active=(True,))


def test_sine_and_ramp_references():
    sine = SineReference(Q0, (0.0, math.radians(5.0), math.radians(5.0)), math.pi / 4)
    ref = sine.sample(2.0)  # top of the sine
    np.testing.assert_allclose(ref.position[1], Q0[1] + math.radians(5.0))
    np.testing.assert_allclose(ref.velocity, (0.0, 0.0, 0.0), atol=1e-15)
    dt = 1e-6
    fd = (np.array(sine(1.0 + dt).position) - np.array(sine(1.0 - dt).position)) / (2 * dt)
    np.testing.assert_allclose(sine(1.0).velocity, fd, atol=1e-8)
    ramp = RampReference((0, LOWER[1], LOWER[2]), (0, UPPER[1], UPPER[2]), 7.0, t0=1.0)
    assert ramp(0.5).position[1] == LOWER[1]
    assert ramp(4.5).position[1] == pytest.approx(0.5 * (LOWER[1] + UPPER[1]))
    assert ramp(4.5).velocity[1] == pytest.approx((UPPER[1] - LOWER[1]) / 7.0)
    assert ramp(9.0).position[2] == UPPER[2] and ramp.end_time == 8.0
