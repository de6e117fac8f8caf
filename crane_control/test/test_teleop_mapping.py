"""Tests of the Joy -> crane command mapping (teleop_twist_joy conventions)."""

import math

import numpy as np
import pytest

from crane_control.teleop_mapping import JointRateIntegrator, TeleopMapping

AXES = [0.0] * 8
BUTTONS = [0] * 12


def joy(axes=None, buttons=None):
    a = list(AXES)
    b = list(BUTTONS)
    for i, v in (axes or {}).items():
        a[i] = v
    for i, v in (buttons or {}).items():
        b[i] = v
    return a, b


def test_rates_scaled_when_enabled():
    mapping = TeleopMapping(scale={'base': 0.1, 'lower': 0.2, 'upper': 0.3, 'winch': 0.05})
    cmd = mapping.map(*joy({0: 0.5, 1: -1.0, 4: 0.25, 3: 1.0}, {4: 1}))
    assert cmd.enabled and cmd.publish and not cmd.rejected
    np.testing.assert_allclose(cmd.joint_rates_rad_s, (0.05, -0.2, 0.075))
    assert cmd.winch_speed_m_s == pytest.approx(0.05)


def test_deadman_released_sends_one_zero_command():
    mapping = TeleopMapping()
    assert mapping.map(*joy({1: 1.0}, {4: 1})).publish
    released = mapping.map(*joy({1: 1.0}))
    assert not released.enabled and released.publish
    assert released.joint_rates_rad_s == (0.0, 0.0, 0.0) and released.winch_speed_m_s == 0.0
    again = mapping.map(*joy({1: 1.0}))
    assert not again.publish
    never = TeleopMapping().map(*joy({1: 1.0}))
    assert not never.publish


def test_enable_button_minus_one_means_always_enabled():
    cmd = TeleopMapping(enable_button=-1).map(*joy({1: 1.0}))
    assert cmd.enabled
    assert cmd.joint_rates_rad_s[1] == pytest.approx(math.radians(8.0))


def test_disabled_axis_mapping():
    mapping = TeleopMapping(axis={'base': -1, 'lower': 1, 'upper': 4, 'winch': -1})
    cmd = mapping.map(*joy({0: 1.0, 3: 1.0}, {4: 1}))
    assert cmd.joint_rates_rad_s[0] == 0.0 and cmd.winch_speed_m_s == 0.0


def test_button_edges_and_estop_toggle():
    mapping = TeleopMapping()
    first = mapping.map(*joy(buttons={0: 1, 1: 1}))
    assert first.estop_toggled and first.estop_active and first.soft_land_pressed
    held = mapping.map(*joy(buttons={0: 1, 1: 1}))
    assert not held.estop_toggled and held.estop_active and not held.soft_land_pressed
    mapping.map(*joy())
    second = mapping.map(*joy(buttons={0: 1, 2: 1}))
    assert second.estop_toggled and not second.estop_active and second.cancel_pressed
    mapping.set_estop(True)
    assert mapping.map(*joy()).estop_active


@pytest.mark.parametrize('axes, buttons, reason', [
    ([0.0] * 3, [0] * 12, 'axes has 3 entries but axis.upper = 4'),
    ([0.0] * 8, [0] * 3, 'buttons has 3 entries but enable_button = 4'),
    ([0.0, float('nan')] + [0.0] * 6, [0] * 12, r'axes\[1\] \(axis.lower\) is not finite'),
    ([0.0] * 3 + [float('inf')] + [0.0] * 4, [0] * 12, 'axis.winch'),
])
def test_bad_messages_rejected(axes, buttons, reason):
    mapping = TeleopMapping()
    mapping.map(*joy(buttons={0: 1}))
    cmd = mapping.map(axes, buttons)
    assert cmd.rejected and not cmd.enabled and not cmd.publish
    assert cmd.joint_rates_rad_s == (0.0, 0.0, 0.0)
    import re
    assert re.search(reason, cmd.reason)
    # button memory unchanged by the rejected message: still held -> no new edge
    assert not mapping.map(*joy(buttons={0: 1})).estop_toggled


def test_nan_on_unused_axis_is_ignored():
    cmd = TeleopMapping().map(*joy({7: float('nan')}, {4: 1}))
    assert not cmd.rejected


def test_deadzone_rescales():
    mapping = TeleopMapping(deadzone=0.2, scale={'lower': 1.0})
    assert mapping.map(*joy({1: 0.1}, {4: 1})).joint_rates_rad_s[1] == 0.0
    assert mapping.map(*joy({1: 0.6}, {4: 1})).joint_rates_rad_s[1] == pytest.approx(0.5)
    assert mapping.map(*joy({1: -1.0}, {4: 1})).joint_rates_rad_s[1] == pytest.approx(-1.0)


@pytest.mark.parametrize('kwargs, message', [
    ({'axis': {'boom': 1}}, 'unknown degree of freedom'),
    ({'axis': {'lower': -2}}, 'axis.lower must be an integer index'),
    ({'axis': {'lower': 1.5}}, 'axis.lower must be an integer'),
    ({'scale': {'winch': float('nan')}}, 'scale.winch must be finite'),
    ({'enable_button': 'x'}, 'enable_button must be an integer'),
    ({'deadzone': 1.0}, 'deadzone'),
])
def test_config_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TeleopMapping(**kwargs)


LOWER = (-math.inf, math.radians(30.2), math.radians(-90.5))
UPPER = (math.inf, math.radians(86.0), math.radians(-24.4))


def test_rate_integration_with_clamping():
    integ = JointRateIntegrator(LOWER, UPPER, margin_rad=math.radians(1.0))
    integ.reset((0.0, math.radians(84.0), math.radians(-45.0)))
    for _ in range(100):
        pos, vel, acc = integ.update(0.01, (0.1, 0.1, -0.1))
    assert pos[0] == pytest.approx(0.1)
    assert pos[1] == pytest.approx(math.radians(85.0)) and vel[1] == 0.0
    assert pos[2] == pytest.approx(math.radians(-45.0) - 0.1)
    assert vel[0] == pytest.approx(0.1)


def test_rate_integration_acceleration_limited_is_exact():
    integ = JointRateIntegrator(LOWER, UPPER, max_acceleration_rad_s2=0.5)
    integ.reset((0.0, 1.0, -1.0))
    pos, vel, acc = integ.update(0.01, (0.2, 0.0, 0.0))
    assert acc[0] == pytest.approx(0.5) and vel[0] == pytest.approx(0.005)
    assert pos[0] == pytest.approx(0.5 * 0.5 * 0.01 ** 2)
    for _ in range(100):
        pos, vel, acc = integ.update(0.01, (0.2, 0.0, 0.0))
    assert vel[0] == pytest.approx(0.2) and acc[0] == 0.0


def test_rate_integrator_validation():
    integ = JointRateIntegrator(LOWER, UPPER)
    with pytest.raises(ValueError, match='reset'):
        integ.update(0.01, (0, 0, 0))
    integ.reset((0.0, 1.0, -1.0))
    with pytest.raises(ValueError, match='dt_s'):
        integ.update(0.0, (0, 0, 0))
    with pytest.raises(ValueError, match='rates_rad_s'):
        integ.update(0.01, (0, float('nan'), 0))
    with pytest.raises(ValueError, match='position_rad'):
        integ.reset((0.0, 1.0))
