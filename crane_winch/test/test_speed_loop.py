"""Tests of the manual-mode wire-speed loop on the winch model."""

import pytest

from crane_description.parameters import load_parameters
from crane_description.winch_model import WinchModel
from crane_winch.speed_loop import SpeedLoop


def run(model, loop, reference, mass, duration, length=50.0, state=None):
    if state is None:
        state = (length, 0.0, model.holding_current(length, mass))
        loop.reset(state[2])
    length, rate, current = state
    peak = 0.0
    for _ in range(int(round(duration / 1e-3))):
        voltage = loop.step(1e-3, reference, length, rate, current)
        peak = max(peak, abs(voltage))
        for _ in range(3):
            length, rate, current = model.step(length, rate, current, voltage, mass, 1e-3 / 3)
    return (length, rate, current), peak


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
@pytest.mark.parametrize('reference', [0.1, 0.05, 0.01, -0.05])
@pytest.mark.parametrize('mass', [0.0, 16.0])
def test_steady_speed_within_10_percent(preset, reference, mass):
    model = WinchModel(load_parameters(preset))
    loop = SpeedLoop(model)
    (_, rate, _), peak = run(model, loop, reference, mass, 2.0)
    assert -rate == pytest.approx(reference, rel=0.10)   # message convention: paying out > 0
    assert peak <= 24.0


def test_saturation_and_anti_windup_lab():
    model = WinchModel(load_parameters('lab'))
    loop = SpeedLoop(model)
    state, peak = run(model, loop, 0.3, 16.0, 2.0)        # infeasible: capped at ~0.16 m/s
    assert loop.saturated and peak == 24.0
    assert 0.13 < -state[1] < 0.17
    assert abs(loop.integrator_v) <= 24.0
    state, _ = run(model, loop, 0.05, 16.0, 0.3, state=state)   # recovers without windup
    assert -state[1] == pytest.approx(0.05, rel=0.10)


@pytest.mark.parametrize('kwargs, match', [
    (dict(kp_v_per_m_s=-1.0), 'kp_v_per_m_s'), (dict(ki_v_per_m=float('nan')), 'ki_v_per_m'),
    (dict(voltage_limit_v=0.0), 'voltage_limit_v'), (dict(bogus=1.0), 'unknown')])
def test_set_gains_validation(kwargs, match):
    loop = SpeedLoop(WinchModel(load_parameters('lab')))
    with pytest.raises(ValueError, match=match):
        loop.set_gains(**kwargs)
    assert loop.kp_v_per_m_s == 20.0


def test_step_validation():
    loop = SpeedLoop(WinchModel(load_parameters('lab')))
    with pytest.raises(ValueError, match='dt'):
        loop.step(0.0, 0.1, 50.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='speed_reference_m_s'):
        loop.step(1e-3, float('inf'), 50.0, 0.0, 0.0)
