"""Closed-loop acceptance tests: crane model plant + backstepping controller, in process.

Plant: crane_description.crane_model.CraneModel, RK4 at 1 ms on
forward_dynamics_scalar; controller every 10 ms with a zero-order hold and
true-state feedback (crane_control.closed_loop.simulate).

Measures (the thesis reads values off plots; these are our definitions):

* "converged": |q - x_d| stays below the steady lag band for t >= 3 s.
* sine currents: mean |i| over one full sine period after convergence,
  t in [4, 12] s (the sine's period is 8 s); the current at the sine's
  mid-point t = 8 s (q = q0, the A.2 pose) is checked as well.
* tip range: min/max of the tip x and z over the same period.
"""

import math

from crane_control.backstepping import BacksteppingController
from crane_control.closed_loop import actuator_friction_effort_fn, simulate
from crane_control.reference import JointReference, RampReference, SineReference
import numpy as np
import pytest

DEG = math.pi / 180.0
Q0 = (0.0, 45.0 * DEG, -45.0 * DEG)  # App. A.2 q_0, ERRATA 22 sine offsets
AMPLITUDE = (0.0, 5.0 * DEG, 5.0 * DEG)  # eq. 4.17
OMEGA = math.pi / 4.0
LOAD_KG = 16.0


def joint_limits(controller):
    model = controller.model
    lower = np.asarray(model.joint_lower_limits, dtype=float)
    return lower, np.asarray(model.joint_upper_limits, dtype=float)


@pytest.fixture(scope='module')
def thesis_sine():
    """Thesis preset, 16 kg, sine about q0 for 12 s, xi(0) = 0, unlimited (ERRATA 22, 23)."""
    controller = BacksteppingController.from_preset('thesis', load_mass_kg=LOAD_KG,
                                                    saturate=False)
    sine = SineReference(Q0, AMPLITUDE, OMEGA)
    log = simulate(controller.model, controller, sine, 12.0, Q0, load_mass_kg=LOAD_KG)
    return controller, log


def test_thesis_sine_converges_within_3_s(thesis_sine):
    _, log = thesis_sine
    error = np.abs(log.tracking_error()[:, 1:])
    late = log.window(3.0)
    # ERRATA 16: without feed-forward the lag is about 0.04 x_d' = 2.7e-3 rad.
    assert np.max(error[late]) < 4e-3
    assert np.max(error[log.window(0.0, 1.0)]) > np.max(error[late])  # a transient existed


def test_thesis_sine_currents(thesis_sine):
    """Sec. 4.1.4: about 2.1 A (lower) and 1.7 A (upper), +-10 %."""
    _, log = thesis_sine
    period = log.window(4.0, 12.0)
    mean_abs = np.mean(np.abs(log.currents_a[period]), axis=0)
    assert mean_abs[1] == pytest.approx(2.1, rel=0.10)
    assert mean_abs[2] == pytest.approx(1.7, rel=0.10)
    mid = np.argmin(np.abs(log.t - 8.0))
    assert abs(log.currents_a[mid, 1]) == pytest.approx(2.1, rel=0.10)
    assert abs(log.currents_a[mid, 2]) == pytest.approx(1.7, rel=0.10)


def test_thesis_sine_tip_range(thesis_sine):
    """Tip x 1.74-1.90 m, z 1.1-1.6 m (thesis); reference x 1.749-1.904, z 1.131-1.621."""
    controller, log = thesis_sine
    period = log.window(4.0, 12.0)
    tips = np.array([controller.model.tip_position(q) for q in log.q[period]])
    assert tips[:, 0].min() == pytest.approx(1.749, abs=0.01)
    assert tips[:, 0].max() == pytest.approx(1.904, abs=0.01)
    assert tips[:, 2].min() == pytest.approx(1.131, abs=0.01)
    assert tips[:, 2].max() == pytest.approx(1.621, abs=0.01)


@pytest.mark.parametrize('direction', ['lift', 'lower'])
def test_thesis_ramp_between_joint_limits(direction):
    """Fig. 4.2 / 4.3: limits to limits in 7 s, 16 kg, start at rest, xi(0) = 0 (ERRATA 23)."""
    controller = BacksteppingController.from_preset('thesis', load_mass_kg=LOAD_KG,
                                                    saturate=False)
    lower, upper = joint_limits(controller)
    start = (0.0, lower[1], lower[2])
    end = (0.0, upper[1], upper[2])
    if direction == 'lower':
        start, end = end, start
    ramp = RampReference(start, end, 7.0)
    log = simulate(controller.model, controller, ramp, 13.0, start, load_mass_kg=LOAD_KG)
    error = np.abs(log.tracking_error()[:, 1:])
    # Deviation from the "below 1e-2 rad": lifting peaks at 1.15e-2 rad (upper arm,
    # t = 0.4 s) = the static sag of xi(0) = 0, D^-1 (tau_L - G) / (A1 A2 + P1/P2) = 4.9e-3,
    # plus the lag without feed-forward, 0.04 x_d' = 6.6e-3 (ERRATA 16); the same with a
    # 1 ms control period, so it is the law and the ERRATA 23 start, not the sampling.
    # The ERRATA 23 reference run is this one: it reports the excursions past the limits,
    # <= 0.13 deg (here 0.124 / 0.108 deg lifting, 0.128 / 0.120 lowering, 10 ms hold), and
    # its peak currents below; so its peak error is this 1.15e-2 rad as well, and ERRATA
    # 16's "ramp errors 4-8e-3 rad" is the lag alone.
    q = log.q[:, 1:]
    assert np.max(lower[1:] - q) <= np.radians(0.13)
    assert np.max(q - upper[1:]) <= np.radians(0.13)
    assert np.max(error) < 1.2e-2
    assert np.max(error[log.window(2.0)]) < 1e-2
    assert np.max(error[log.window(12.0)]) < 1e-3
    assert np.max(np.abs(log.currents_a[:, 1:])) < 7.0  # no saturation would have occurred
    # ERRATA 24/25 reference peaks of the upper arm: 1.59 A lifting, 1.58 A lowering.
    # (The lower arm's peak, 2.21 / 2.08 A in the reference, is the kick at the ramp
    # start: 2.23 / 2.08 A with a 1 ms loop, 2.51 / 2.17 A with the 10 ms hold.)
    peak_upper = np.max(np.abs(log.currents_a[:, 2]))
    assert peak_upper == pytest.approx(1.59 if direction == 'lift' else 1.58, rel=0.01)


def test_lab_feedforward_sine_without_friction():
    """ERRATA 16 'lab': with x_d', x_d'' fed forward the sine error is <= 1e-4 rad."""
    controller = BacksteppingController.from_preset('lab', load_mass_kg=LOAD_KG)
    sine = SineReference(Q0, AMPLITUDE, OMEGA)
    log = simulate(controller.model, controller, sine, 12.0, Q0, load_mass_kg=LOAD_KG)
    error = np.abs(log.tracking_error()[:, 1:])
    assert np.max(error[log.window(4.0)]) <= 1e-4
    assert not np.any(log.saturated)


@pytest.mark.parametrize('control_dt_s', [1e-3, 1e-2])
def test_lyapunov_function_decreases(control_dt_s):
    """Constant reference, controller load = plant load, xi(0) = 0: V decreases.

    With the law evaluated every 1 ms V is non-increasing sample by sample;
    with the 10 ms hold it is non-increasing over every 0.1 s.
    """
    controller = BacksteppingController.from_preset('thesis', load_mass_kg=LOAD_KG,
                                                    saturate=False)
    target = JointReference((0.0, 50.0 * DEG, -40.0 * DEG), None, None)
    log = simulate(controller.model, controller, lambda t: target, 6.0, Q0,
                   load_mass_kg=LOAD_KG, control_dt_s=control_dt_s)
    v = log.lyapunov
    lag = 1 if control_dt_s == 1e-3 else 10
    assert np.all(v[lag:] - v[:-lag] <= 1e-12 * v[0])
    # the slow mode is the gravity estimate (g - K_i xi)^2 / (2 K_i)
    assert v[-1] < 1e-3 * v[0]
    assert log.gravity_estimate_m_s2[-1] == pytest.approx(controller.model.g, abs=0.2)
    assert np.max(np.abs(log.z1[-1])) < 3e-4


def test_scalar_fast_path_equals_dynamics_terms_path():
    """The dynamics_terms_scalar hot path gives the same law as dynamics_terms."""

    class NumpyOnly:
        def __init__(self, model):
            self.g = model.g
            self.dynamics_terms = model.dynamics_terms

    rng = np.random.default_rng(11)
    fast = BacksteppingController.from_preset('lab', load_mass_kg=6.0)
    slow = BacksteppingController(NumpyOnly(fast.model), fast.actuators,
                                  load_mass_kg=6.0, initial_gravity_estimate_m_s2=9.81)
    for _ in range(10):
        q = np.array(Q0) + rng.uniform(-0.2, 0.2, 3)
        dq = rng.uniform(-0.2, 0.2, 3)
        ref = JointReference(tuple(np.array(Q0) + rng.uniform(-0.1, 0.1, 3)),
                             tuple(rng.uniform(-0.1, 0.1, 3)), tuple(rng.uniform(-0.1, 0.1, 3)))
        a, b = fast.step(0.01, q, dq, ref), slow.step(0.01, q, dq, ref)
        np.testing.assert_allclose(a.forces, b.forces, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(a.currents_a, b.currents_a, rtol=1e-12, atol=1e-12)
        assert a.gravity_estimate_m_s2 == pytest.approx(b.gravity_estimate_m_s2, rel=1e-12)


def integral_term_currents(controller, log):
    """Return |current| (N, 3) that the integral term alone demands: Q^-1 Phi K_i xi."""
    model = controller.model
    out = []
    for q, g_hat in zip(log.q, log.gravity_estimate_m_s2):
        _, _, grav, tau_l, qmat = model.dynamics_terms(q, (0.0, 0.0, 0.0),
                                                       controller.load_mass_kg)
        per_g = np.linalg.solve(qmat, (tau_l - grav) / model.g)
        out.append(np.abs(controller.actuators.force_to_current(per_g * g_hat)))
    return np.array(out)


@pytest.mark.parametrize('direction', ['lift', 'lower'])
def test_lab_ramp_with_actuator_friction(direction):
    """Lab preset, self-locking lead-screw friction on, no load (Sec. 6.2.1 tests).

    Ramp 2 deg inside the Table 4.3 limits in 7 s, start at rest.  Within 10 s
    after the ramp ends both arms are within 1 deg of the reference, they never
    overshoot it by more than 2.5 deg, and the integral term never asks more than
    the current limit.
    """
    controller = BacksteppingController.from_preset('lab', load_mass_kg=0.0,
                                                    control_period_s=0.01)
    assert controller.actuators.friction_enabled
    lower, upper = joint_limits(controller)
    start = (0.0, lower[1] + 2 * DEG, lower[2] + 2 * DEG)
    end = (0.0, upper[1] - 2 * DEG, upper[2] - 2 * DEG)
    if direction == 'lower':
        start, end = end, start
    ramp = RampReference(start, end, 7.0)
    friction = actuator_friction_effort_fn(controller.model, controller.actuators, 0.0)
    log = simulate(controller.model, controller, ramp, 17.0, start, load_mass_kg=0.0,
                   effort_fn=friction)
    error_deg = np.degrees(log.tracking_error()[:, 1:])
    settled = log.window(17.0)
    assert np.max(np.abs(error_deg[settled])) <= 1.0
    sign = 1.0 if direction == 'lift' else -1.0
    assert np.max(sign * error_deg[log.window(7.0)]) <= 2.5
    limit = controller.current_limit_a
    assert np.max(np.abs(log.currents_a)) <= limit + 1e-12
    assert np.max(integral_term_currents(controller, log)) <= limit + 1e-9
    # the friction really acts: breaking the lower actuator loose takes several amperes
    # (Sec. 6.2: about 5.5 A when lifting)
    if direction == 'lift':
        assert np.max(np.abs(log.currents_a[:, 1])) > 4.0
