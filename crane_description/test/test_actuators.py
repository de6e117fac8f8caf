"""Tests of crane_description.actuators (Table 4.2, App. A.2, Sec. 6.2)."""

import math

import numpy as np
import pytest

from crane_description.actuators import ActuatorModel, friction_force
from crane_description.crane_model import CraneModel
from crane_description.parameters import load_parameters

Q0 = np.radians([0.0, 45.0, -45.0])
LAW = dict(static_extend=100.0, static_retract=60.0, kinetic_extend=80.0, kinetic_retract=40.0,
           viscous=5.0, stick_speed=1e-3, stick_damping=1e4)


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
def test_current_force_conversion_a2(preset):
    drives = ActuatorModel(load_parameters(preset))
    eta = [(13 / 74) / (186 * 0.86), 0.01 / (2 * math.pi) / (26 * 0.83),
           1 / (15.7 * 0.83) * 0.01 / (2 * math.pi)]
    np.testing.assert_allclose(drives.eta, eta, rtol=1e-12)
    np.testing.assert_allclose(drives.eta[0], 1.0983e-3, rtol=1e-4)        # ERRATA 21
    np.testing.assert_allclose(drives.current_to_force([1.0, 1.0, 1.0]), 0.0604 / np.array(eta))
    current = np.array([0.3, -2.0, 1.665])
    np.testing.assert_allclose(drives.force_to_current(drives.current_to_force(current)), current)
    assert drives.current_limit_a == 7.0
    assert drives.hardware_current_sign == -1.0


def test_friction_presets():
    assert ActuatorModel(load_parameters('lab')).friction_enabled
    thesis = ActuatorModel(load_parameters('thesis'))
    assert not thesis.friction_enabled
    np.testing.assert_array_equal(
        thesis.friction_force([0.01, -0.01, 0.0], [100.0, 5.0, 9.0], [700.0, 700.0, 100.0]), 0.0)


def test_slip_opposes_motion_with_direction_dependent_values():
    assert friction_force(0.01, 0.0, **LAW) == pytest.approx(-(80.0 + 5.0 * 0.01))
    assert friction_force(-0.01, 0.0, **LAW) == pytest.approx(40.0 + 5.0 * 0.01)


@pytest.mark.parametrize('applied', [-59.0, -10.0, 0.0, 30.0, 99.0])
def test_stick_cancels_applied_force_below_breakaway(applied):
    assert friction_force(0.0, applied, **LAW) == pytest.approx(-applied)


@pytest.mark.parametrize('applied, expected', [(150.0, -100.0), (-75.0, 60.0)])
def test_breakaway_limits_per_direction(applied, expected):
    assert friction_force(0.0, applied, **LAW) == expected


def test_stick_band_damps_residual_speed():
    assert friction_force(5e-4, 10.0, **LAW) == pytest.approx(-10.0 - 1e4 * 5e-4)


def simulate(applied_of_t, mass=430.0, dt=1e-3, duration=2.0, speed0=0.0):
    """Explicit-Euler run of one actuator of effective mass ``mass`` [kg]."""
    position, speed, speeds = 0.0, speed0, []
    for step in range(int(duration / dt)):
        applied = applied_of_t(step * dt)
        force = applied + friction_force(speed, applied, **LAW)
        speed += dt * force / mass
        position += dt * speed
        speeds.append(speed)
    return position, np.array(speeds)


def test_fixed_step_stick_without_chattering():
    """Below breakaway a moving actuator stops and stays stopped (no sign flipping)."""
    position, speeds = simulate(lambda t: 50.0, speed0=0.02)
    assert abs(speeds[-1]) < 1e-9
    tail = speeds[len(speeds) // 2:]
    assert np.count_nonzero(np.diff(np.sign(tail[np.abs(tail) > 1e-12]))) == 0
    assert 0.0 < position < 0.01


def test_fixed_step_breakaway_and_reversal():
    # Above the static limit it accelerates at (applied - kinetic - viscous v)/m.
    _, speeds = simulate(lambda t: 120.0, duration=1.0)
    assert speeds[-1] > 0.05
    # A slow force reversal: stuck while |applied| is below the limits, then slips backwards.
    _, speeds = simulate(lambda t: 120.0 - 150.0 * t, duration=2.0)
    assert speeds.min() < -1e-3
    moving_forward = speeds > LAW['stick_speed']
    sign_changes = np.count_nonzero(np.diff(moving_forward.astype(int)))
    assert sign_changes <= 2


def test_lab_friction_reproduces_section_6_2_breakaway_currents():
    """Lower actuator at q0, no load: lift starts at 5.5 A, lowering at -3 A (model sign)."""
    params = load_parameters('lab')
    model, drives = CraneModel(params), ActuatorModel(params)
    load = model.actuator_axial_loads(Q0, np.zeros(3), 0.0)[1]
    limits = drives.friction_limits(1, load)
    lift_current = (limits[0] - load) / drives.force_per_ampere[1]
    lower_current = (-limits[1] - load) / drives.force_per_ampere[1]
    np.testing.assert_allclose([lift_current, lower_current], [5.5, -3.0], atol=0.01)
    # Self-locking: with zero current the arm does not sink.
    assert drives.friction_force_scalar(1, 0.0, load, load) == pytest.approx(-load)
    # 6 kg: 7 A cannot break it loose (Sec. 6.2.2) nor keep it moving (kinetic).
    load6 = model.actuator_axial_loads(Q0, np.zeros(3), 6.0)[1]
    limits6 = drives.friction_limits(1, load6)
    max_force = drives.force_limit[1]
    assert max_force + load6 < limits6[0]
    assert max_force + load6 < limits6[2]


@pytest.mark.parametrize('call, match', [
    (lambda d: d.current_to_force([1.0, 2.0]), r'current_a must have shape \(3,\)'),
    (lambda d: d.force_to_current([1.0, np.nan, 2.0]), 'force must be finite'),
])
def test_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call(ActuatorModel(load_parameters('lab')))


def test_bad_parameters():
    params = load_parameters('lab', overrides={'actuators': {'eta': [1e-3, 0.0, 1e-4]}})
    with pytest.raises(ValueError, match='eta must be > 0'):
        ActuatorModel(params)
