"""Tests of the winch model (thesis Sec. 3.2, ERRATA 26-35)."""

import math

import numpy as np
import pytest

from crane_description.parameters import load_parameters
from crane_description.winch_model import WinchModel


@pytest.fixture(scope='module')
def lab():
    return WinchModel(load_parameters('lab'))


@pytest.fixture(scope='module')
def thesis():
    return WinchModel(load_parameters('thesis'))


def run(model, length, voltage, mass, duration, dt=1e-4):
    rate, current = 0.0, 0.0
    for _ in range(int(round(duration / dt))):
        length, rate, current = model.step(length, rate, current, voltage, mass, dt)
    return length, rate, current


# ----------------------------------------------------------------- geometry, ERRATA 30/33/34
def test_reel_diameter_errata_30(lab, thesis):
    np.testing.assert_allclose(thesis.reel_diameter(100.0), 0.063593, atol=1e-6)
    np.testing.assert_allclose(lab.reel_diameter(100.0), 0.063650, atol=1e-6)
    np.testing.assert_allclose(lab.reel_diameter(0.0), 0.04, rtol=1e-12)


def test_reel_inertia_errata_30_33(lab, thesis):
    np.testing.assert_allclose(thesis.reel_inertia(100.0), 3.0577, atol=1e-4)
    code_0p9069 = WinchModel(load_parameters(
        'thesis', overrides={'winch': {'packing_factor': 0.9069}}))
    np.testing.assert_allclose(code_0p9069.reel_inertia(100.0), 3.0668, atol=1e-4)
    # lab: 100 m of 1.7 mm steel wire (1.78 kg) adds ~1.3e-3 kg m^2 (ERRATA 33)
    wire_part = lab.reel_inertia(100.0) - lab.reel_inertia(0.0)
    np.testing.assert_allclose(wire_part, 1.3e-3, rtol=0.05)
    np.testing.assert_allclose(lab.reel_inertia(0.0), 0.5 * 1 * 0.04 ** 2 / 4 + 1 * 0.1 ** 2 / 4
                               + 0.0, rtol=1e-12)


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
@pytest.mark.parametrize('length', [0.5, 10.0, 50.0, 99.0])
def test_geometry_derivatives_match_finite_differences(preset, length):
    w = WinchModel(load_parameters(preset))
    h = 1e-4
    fd = (w.reel_diameter(length + h) - w.reel_diameter(length - h)) / (2 * h)
    np.testing.assert_allclose(w.reel_diameter_derivative(length), fd, rtol=1e-7)
    fd = (w.reel_inertia(length + h) - w.reel_inertia(length - h)) / (2 * h)
    np.testing.assert_allclose(w.reel_inertia_derivative(length), fd, rtol=1e-6)
    fd = (w.effective_inertia(length + h, 16.0) - w.effective_inertia(length - h, 16.0)) / (2 * h)
    np.testing.assert_allclose(w.effective_inertia_derivative(length, 16.0), fd, rtol=1e-6)


def test_wraps_and_attributes(lab):
    np.testing.assert_allclose(lab.wrap_length(0.0), math.pi * 0.04)
    np.testing.assert_allclose(lab.minimum_wire_on_reel_m, 3 * math.pi * 0.04)
    assert lab.wire_length_m == 100.0
    assert lab.voltage_limit_v == 24.0
    assert lab.motor_torque_constant == pytest.approx(0.0534)
    assert lab.torque_gain == pytest.approx(0.0534 * 86)
    # ERRATA 27: the physical K_v equals K_t in SI units
    assert lab.speed_constant == pytest.approx(lab.motor_torque_constant, rel=2e-3)


# ----------------------------------------------------------------- ERRATA 28, 31, 35
def test_holding_current_errata_31(lab, thesis):
    np.testing.assert_allclose(lab.holding_current(100.0, 16.0), 1.09, atol=0.005)
    np.testing.assert_allclose(thesis.holding_current(100.0, 16.0), 0.10, atol=0.005)


@pytest.mark.parametrize('voltage, length, expected', [
    (5.0, 50.0, 0.027), (-5.0, 50.0, -0.031), (24.0, 100.0, 0.164), (-24.0, 100.0, -0.169)])
def test_lab_steady_speeds_errata_28(lab, voltage, length, expected):
    """5 V gives +0.027 / -0.031 m/s; +-24 V caps the speed at 0.164-0.169 m/s (16 kg)."""
    assert lab.steady_speed(length, voltage, 16.0) == pytest.approx(expected, abs=5e-4)
    final_length, rate, current = run(lab, min(length, 99.0), voltage, 16.0, 0.2)
    np.testing.assert_allclose(rate, lab.steady_speed(final_length, voltage, 16.0), rtol=2e-3)
    np.testing.assert_allclose(current, lab.holding_current(final_length, 16.0), rtol=2e-3)


def test_thesis_code_motor_has_no_speed_limit_errata_28_35(thesis):
    """At +-5 V from L = 50 m: i -> V/R_a = 16.3 A; 1 s: +2.55 / -2.64 m/s; 5 s: +10.6 / -37.7."""
    up1 = run(thesis, 50.0, 5.0, 16.0, 1.0)
    down1 = run(thesis, 50.0, -5.0, 16.0, 1.0)
    assert up1[1] == pytest.approx(2.55, abs=0.01)
    assert down1[1] == pytest.approx(-2.64, abs=0.01)
    assert up1[2] == pytest.approx(16.3, abs=0.05)
    assert down1[2] == pytest.approx(-16.3, abs=0.05)
    assert abs(down1[1]) > abs(up1[1])          # lowering is slightly faster (Sec. 3.2.4)
    assert run(thesis, 50.0, 5.0, 16.0, 5.0)[1] == pytest.approx(10.6, abs=0.05)
    assert run(thesis, 50.0, -5.0, 16.0, 5.0)[1] == pytest.approx(-37.7, abs=0.05)
    with pytest.raises(ValueError, match='no speed limit'):
        thesis.steady_speed(50.0, 5.0, 16.0)


def test_thesis_preset_is_eq_3_42(thesis):
    """Thesis preset: Lddot = (D'/D) Ldot^2 + D/(2I) K_t eta_t i - D^2/(4I) m g / e^{3 pi/4}."""
    length, rate, current, mass = 60.0, -0.3, 2.0, 16.0
    d = thesis.reel_diameter(length)
    inertia = thesis.reel_inertia(length)
    expected = (thesis.reel_diameter_derivative(length) / d * rate ** 2
                + d / (2 * inertia) * 0.0534 * 86 * current
                - d ** 2 / (4 * inertia) * mass * 9.81 / math.exp(3 * math.pi / 4))
    di = -(1 / 86) * 5.850265649e-4 * d / 0.188e-3 * rate / 2 - 0.307 / 0.188e-3 * current \
        + 3.0 / 0.188e-3
    got = thesis.derivatives([length, rate, current], 3.0, mass)
    np.testing.assert_allclose(got, [rate, expected, di], rtol=1e-9)


def test_gravity_reduces_wire_on_reel_errata_32(lab, thesis):
    for w in (lab, thesis):
        assert w.derivatives([50.0, 0.0, 0.0], 0.0, 16.0)[1] < 0.0
        assert w.derivatives([50.0, 0.0, 0.0], 0.0, 0.0)[1] == 0.0


# ----------------------------------------------------------------- energy / power balance
@pytest.mark.parametrize('preset', ['lab', 'thesis'])
def test_power_balance_identity(preset):
    """V i = R i^2 + d(L_a i^2/2)/dt + d(KE)/dt + d(PE)/dt + the two documented residues."""
    w = WinchModel(load_parameters(preset))
    rng = np.random.default_rng(3)
    for _ in range(20):
        state = [rng.uniform(1, 99), rng.uniform(-0.2, 0.2), rng.uniform(-3, 3)]
        terms = w.electrical_power_terms(state, rng.uniform(-24, 24), rng.uniform(0, 16))
        rhs = sum(v for k, v in terms.items() if k != 'input')
        np.testing.assert_allclose(terms['input'], rhs, rtol=1e-9, atol=1e-9)


def test_lab_power_balance_residues_are_small(lab):
    """Lab preset: the model is (almost) conservative; residues < 0.2 % of the converted power."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        length = rng.uniform(1, 99)
        state = [length, rng.uniform(-0.15, 0.15), rng.uniform(0.5, 2.0)]
        terms = lab.electrical_power_terms(state, rng.uniform(-24, 24), 16.0)
        converted = abs(state[2] * lab.back_emf_gain(length) * state[1])
        assert abs(terms['emf_mismatch']) <= 2e-3 * converted
        assert abs(terms['variable_inertia']) <= 2e-3 * converted


def test_power_balance_over_a_simulated_run(lab):
    """Integrated energy: input = losses + stored + potential within 0.5 % (step integrator)."""
    length, rate, current, mass, dt = 50.0, 0.0, lab.holding_current(50.0, 16.0), 16.0, 1e-5
    e_in = e_res = 0.0

    def stored(length, rate, current):
        d = lab.reel_diameter(length)
        return (0.5 * lab.armature_inductance * current ** 2
                + 0.5 * lab.reel_inertia(length) * (2 * rate / d) ** 2
                + 0.5 * mass * rate ** 2 + mass * lab.gravity * length)
    e0 = stored(length, rate, current)
    for k in range(20000):
        voltage = -10.0 if k < 10000 else 3.0
        p = lab.electrical_power_terms([length, rate, current], voltage, mass)
        e_in += p['input'] * dt
        e_res += (p['resistive'] + p['emf_mismatch'] + p['variable_inertia']) * dt
        length, rate, current = lab.step(length, rate, current, voltage, mass, dt)
    balance = e_in - e_res - (stored(length, rate, current) - e0)
    assert abs(balance) < 5e-3 * abs(e_in) + 1e-4


# ----------------------------------------------------------------- stiffness and the integrator
def _rk4_reference(model, state, voltage, mass, duration, dt=2e-6):
    x = list(state)
    for _ in range(int(round(duration / dt))):
        k1 = model.derivatives_scalar(*x, voltage, mass)
        k2 = model.derivatives_scalar(*[a + 0.5 * dt * b for a, b in zip(x, k1)], voltage, mass)
        k3 = model.derivatives_scalar(*[a + 0.5 * dt * b for a, b in zip(x, k2)], voltage, mass)
        k4 = model.derivatives_scalar(*[a + dt * b for a, b in zip(x, k3)], voltage, mass)
        x = [a + dt / 6 * (p + 2 * q + 2 * r + s) for a, p, q, r, s in zip(x, k1, k2, k3, k4)]
    return x


@pytest.mark.parametrize('preset, mass', [('lab', 16.0), ('lab', 0.0), ('thesis', 16.0)])
def test_exponential_step_is_stable_and_accurate_at_1ms(preset, mass):
    w = WinchModel(load_parameters(preset))
    state0 = [60.0, 0.0, w.holding_current(60.0, mass)]
    ref = _rk4_reference(w, state0, -12.0, mass, 0.05)
    x = state0
    for _ in range(50):
        x = w.step(*x, -12.0, mass, 1e-3)
    np.testing.assert_allclose(x[0], ref[0], atol=2e-6)
    np.testing.assert_allclose(x[1], ref[1], rtol=2e-3, atol=1e-5)
    np.testing.assert_allclose(x[2], ref[2], rtol=2e-3, atol=2e-3)


@pytest.mark.parametrize('a12, a21, a22, rtol', [
    (0.8, -3.0e3, -1633.0, 1e-9),       # real eigenvalues (-1.5 and -1631.5)
    (0.8, -6.0e6, -1633.0, 1e-9),       # complex pair (lab winch with a load: -816 +- 2210j)
    # a repeated eigenvalue, separated by 1e-7 of the scale: the divided differences
    # cancel to ~2e-9
    (1.0, -0.25 * 1633.0 ** 2, -1633.0, 5e-9),
    (1e-6, -1e-6, -1e-7, 1e-9),         # both eigenvalues near 0 (the series branches)
])
def test_expm_coefficients_are_the_matrix_exponential(a12, a21, a22, rtol):
    """e^{Ah}, its integral and its ramp integral from the coefficients (Cayley-Hamilton)."""
    from scipy.linalg import expm

    from crane_description.winch_model import _expm_coefficients_2x2
    h = 1e-3
    a = np.array([[0.0, a12], [a21, a22]])
    e0, e1, g0, g1, k0, k1 = _expm_coefficients_2x2(a22, -a12 * a21, h)
    # the three integrals from one exponential of the augmented matrix (Van Loan)
    big = np.zeros((6, 6))
    big[0:2, 0:2] = a
    big[0:2, 2:4] = np.eye(2)
    big[2:4, 4:6] = np.eye(2)
    full = expm(big * h)
    eye = np.eye(2)
    scale = np.abs(full[0:2, 0:2]).max()
    np.testing.assert_allclose(e0 * eye + e1 * a, full[0:2, 0:2], rtol=rtol, atol=1e-12 * scale)
    np.testing.assert_allclose(g0 * eye + g1 * a, full[0:2, 2:4], rtol=rtol, atol=1e-15)
    np.testing.assert_allclose(k0 * eye + k1 * a, full[0:2, 4:6], rtol=rtol, atol=1e-18)


def test_lab_is_too_stiff_for_explicit_integration_at_1ms(lab):
    """The reason for step(): explicit Euler at 1 ms diverges on the lab winch."""
    x = [60.0, 0.0, lab.holding_current(60.0, 16.0)]
    for _ in range(50):
        dx = lab.derivatives_scalar(*x, -12.0, 16.0)
        x = [a + 1e-3 * b for a, b in zip(x, dx)]
        if not all(math.isfinite(v) for v in x) or abs(x[2]) > 1e6:
            break
    assert not (abs(x[2]) < 1e3)
    # eigenvalues of the (Ldot, i) pair: -816 +- 2210j (16 kg)
    d = lab.reel_diameter(100.0)
    a12 = 0.5 * d * lab.torque_gain / lab.effective_inertia(100.0, 16.0)
    a21 = -lab.back_emf_gain(100.0) / lab.armature_inductance
    a22 = -lab.armature_resistance / lab.armature_inductance
    eig = np.linalg.eigvals([[0.0, a12], [a21, a22]])
    np.testing.assert_allclose(sorted(eig.imag), [-2210, 2210], rtol=0.01)
    np.testing.assert_allclose(eig.real, [-816.5, -816.5], rtol=0.01)


def test_step_current_is_exact(lab, thesis):
    for w in (lab, thesis):
        i_inf = (5.0 - w.back_emf_gain(40.0) * -0.05) / w.armature_resistance
        dt = 1e-3
        decay = math.exp(-w.armature_resistance / w.armature_inductance * dt)
        expected = i_inf + (0.3 - i_inf) * decay
        assert w.step_current(0.3, 40.0, -0.05, 5.0, dt) == pytest.approx(expected, rel=1e-12)
        # stable for any step: tends to i_inf
        assert w.step_current(0.3, 40.0, -0.05, 5.0, 10.0) == pytest.approx(i_inf, rel=1e-12)


def test_step_limits_wire_on_reel(thesis):
    length, rate, current = 0.01, -1.0, 0.0
    length, rate, current = thesis.step(length, rate, current, 0.0, 16.0, 0.1)
    assert length == 0.0 and rate == 0.0
    length, rate, _ = thesis.step(99.99, 1.0, 0.0, 0.0, 0.0, 0.1)
    assert length == 100.0 and rate == 0.0


def test_wire_tension(lab, thesis):
    state = [50.0, -0.05, lab.holding_current(50.0, 16.0)]
    assert lab.wire_tension(state, 16.0) == pytest.approx(16 * 9.81, rel=1e-6)
    state_t = [50.0, 0.0, 0.0]
    assert thesis.wire_tension(state_t, 16.0) == pytest.approx(16 * 9.81)
    assert thesis.wire_tension(state_t, 16.0, side='reel') == pytest.approx(
        16 * 9.81 * math.exp(-3 * math.pi / 4))
    with pytest.raises(ValueError, match="side must be"):
        lab.wire_tension(state, 16.0, side='x')


def test_derivatives_array_equals_scalar(lab):
    got = lab.derivatives(np.array([30.0, -0.1, 1.0]), 4.0, 6.0)
    np.testing.assert_allclose(got, lab.derivatives_scalar(30.0, -0.1, 1.0, 4.0, 6.0), rtol=0)


@pytest.mark.parametrize('state, match', [
    ([1.0, 2.0], 'shape'), ([1.0, float('nan'), 0.0], 'finite'), ([-1.0, 0.0, 0.0], '>= 0')])
def test_derivatives_validation(lab, state, match):
    with pytest.raises(ValueError, match=match):
        lab.derivatives(state, 0.0, 0.0)


def test_invalid_parameters():
    with pytest.raises(ValueError, match='back_emf_model'):
        WinchModel(load_parameters('lab', overrides={'winch': {'back_emf_model': 'x'}}))
    with pytest.raises(ValueError, match='packing_factor'):
        WinchModel(load_parameters('lab', overrides={'winch': {'packing_factor': -1}}))
    with pytest.raises(ValueError, match='load_mass_kg'):
        WinchModel(load_parameters('lab')).derivatives([1, 0, 0], 0.0, -1.0)
    with pytest.raises(ValueError, match="'winch' section"):
        WinchModel({})
