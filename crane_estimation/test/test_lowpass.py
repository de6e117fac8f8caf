"""Tests of the first-order low-pass filter (eq. 5.5, ERRATA 47)."""

import math

import numpy as np
import pytest

from crane_estimation.lowpass import LowPassFilter


@pytest.mark.parametrize('tau_s, dt_s, gain', [(0.1, 0.01, 1.0), (0.05, 0.01, 2.0),
                                               (1.0, 0.002, 0.5)])
def test_euler_step_response_matches_its_discretization(tau_s, dt_s, gain):
    # y_{k+1} = y_k + (K - y_k) dt/tau from y_0 = 0  =>  y_n = K (1 - (1 - dt/tau)^n).
    lp = LowPassFilter(tau_s, gain, initial_value=0.0)
    n = np.arange(1, 301)
    y = np.array([lp.step(1.0, dt_s) for _ in n])
    np.testing.assert_allclose(y, gain * (1.0 - (1.0 - dt_s / tau_s) ** n), rtol=1e-12,
                               atol=1e-14)
    # ... which approximates the continuous response K (1 - exp(-t/tau)) to O(dt/tau).
    np.testing.assert_allclose(y, gain * (1.0 - np.exp(-n * dt_s / tau_s)),
                               atol=0.5 * gain * dt_s / tau_s)


def test_thesis_pole_and_cutoff():
    # ERRATA 47: tau = 0.1 s -> pole 0.9 at 10 ms, cutoff 1/(2 pi tau) = 1.59 Hz.
    lp = LowPassFilter(0.1)
    assert lp.pole(0.01) == pytest.approx(0.9)
    assert 1.0 / (2.0 * math.pi * lp.tau_s) == pytest.approx(1.5915, abs=1e-4)


def test_exact_discretization_samples_the_continuous_response():
    lp = LowPassFilter(0.1, discretization='exact', initial_value=0.0)
    y = [lp.step(1.0, 0.01) for _ in range(100)]
    t = 0.01 * np.arange(1, 101)
    np.testing.assert_allclose(y, 1.0 - np.exp(-t / 0.1), rtol=1e-12)


def test_first_sample_initialises_the_state():
    lp = LowPassFilter(0.1, gain=2.0)
    assert lp.value is None
    assert lp.step(3.0, 0.01) == 6.0
    assert lp.step(3.0, 0.01) == 6.0


def test_runtime_tau_change_keeps_state():
    lp = LowPassFilter(0.1, initial_value=0.0)
    for _ in range(10):
        lp.step(1.0, 0.01)
    y10 = lp.value
    lp.tau_s = 0.2
    assert lp.value == y10          # no reset
    np.testing.assert_allclose(lp.step(1.0, 0.01), y10 + (1.0 - y10) * 0.05)


def test_long_step_is_capped_instead_of_overshooting():
    lp = LowPassFilter(0.1, initial_value=0.0)
    assert lp.step(1.0, 0.5) == 1.0   # Euler with dt/tau = 5 would give 5.0


def test_constant_bias_passes_unchanged():
    # §5.2.3: the low-pass does not remove a constant gyro bias.
    lp = LowPassFilter(0.1, initial_value=0.0)
    for _ in range(500):
        y = lp.step(0.5, 0.01)
    assert y == pytest.approx(0.5, rel=1e-9)


@pytest.mark.parametrize('tau', [0.0, -0.1, float('nan'), float('inf')])
def test_rejects_bad_tau(tau):
    with pytest.raises(ValueError, match='tau_s must be finite and > 0'):
        LowPassFilter(tau)
    lp = LowPassFilter(0.1)
    with pytest.raises(ValueError, match='tau_s must be finite and > 0'):
        lp.tau_s = tau
    assert lp.tau_s == 0.1           # old value kept


@pytest.mark.parametrize('call, match', [
    (lambda lp: lp.step(float('nan'), 0.01), 'input must be finite'),
    (lambda lp: lp.step(1.0, 0.0), 'dt_s must be finite and > 0'),
    (lambda lp: lp.step(1.0, -0.01), 'dt_s must be finite and > 0'),
    (lambda lp: setattr(lp, 'gain', float('nan')), 'gain K must be finite'),
    (lambda lp: lp.reset(float('inf')), 'initial_value must be finite'),
])
def test_rejects_bad_calls(call, match):
    with pytest.raises(ValueError, match=match):
        call(LowPassFilter(0.1))


def test_rejects_unknown_discretization():
    with pytest.raises(ValueError, match='discretization must be one of'):
        LowPassFilter(0.1, discretization='tustin')
