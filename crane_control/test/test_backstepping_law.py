"""The generated scalar law equals the vector equations (backstepping_law, ERRATA 14-20).

``_generated_backstepping.law`` (printed by crane_control.codegen.generate_backstepping)
runs in the controller for a CraneModel with linear actuators; ``vector_law`` is the same
step as numpy vector equations.  They are compared here at random states, gains,
references and load masses, with and without feed-forward, current limit, anti-windup
and a held integral; the test counts that every branch (limited joint, frozen and
clamped integral, hold) was taken.
"""

import numpy as np
import pytest

from crane_control import _generated_backstepping
from crane_control.backstepping import BacksteppingController
from crane_control.backstepping_gains import BacksteppingGains
from crane_control.backstepping_law import vector_law


def random_gains(rng):
    return BacksteppingGains.from_values(
        p1=rng.uniform(0.001, 0.2, 3), p2=rng.uniform(0.01, 0.2, 3),
        q1=rng.uniform(0.1, 2.0, 3), q2=rng.uniform(0.1, 10.0, 3),
        k_i=float(rng.choice([0.0, 50.0, 400.0])))


def both_laws(controller, rng, options):
    """Return (generated, vector) results of one random case, and the case's g_hat."""
    model = controller.model
    scale = float(rng.choice([0.01, 0.3, 3.0]))
    q = np.array([0.0, 0.8, -0.8]) + rng.uniform(-0.5, 0.5, 3)
    dq = rng.uniform(-1.0, 1.0, 3) * scale
    z1 = tuple(rng.uniform(-0.2, 0.2, 3) * scale)
    xd_dot = tuple(rng.uniform(-0.3, 0.3, 3) * scale)
    xd_ddot = tuple(rng.uniform(-1.0, 1.0, 3) * scale)
    mass = float(rng.choice([0.0, 6.0, 16.0]))
    gains = random_gains(rng) if rng.integers(2) else controller.gains
    g_hat = float(rng.uniform(-5.0, 30.0))
    limit = float(rng.choice([0.5, 7.0]))
    args = (z1, tuple(dq), xd_dot, xd_ddot, gains, model.g, g_hat, 0.01) + options + (limit,)
    generated = _generated_backstepping.law(
        model.dynamics_terms_scalar(*q, *dq, mass), *args,
        controller._amps_per_force_signed, controller._amps_per_force)
    vector = vector_law(model.dynamics_terms(q, dq, mass), *args, controller.actuators,
                        controller._amps_per_force)
    return generated, vector, g_hat


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
def test_generated_law_equals_the_vector_equations(preset):
    controller = BacksteppingController.from_preset(preset)
    assert controller._generated      # the runtime form for a CraneModel
    rng = np.random.default_rng(25)
    branches = {'saturated': 0, 'unsaturated': 0, 'frozen': 0, 'clamped': 0, 'held': 0}
    for _ in range(3000):
        options = tuple(bool(v) for v in rng.integers(2, size=4))
        generated, vector, g_hat = both_laws(controller, rng, options)
        assert generated is not None and vector is not None
        (currents, forces, requested, saturated, z2, new_g_hat, frozen, value) = generated
        scale = max(1.0, np.max(np.abs(requested)))
        np.testing.assert_allclose(requested, vector[2], rtol=1e-10, atol=1e-12 * scale)
        np.testing.assert_allclose(forces, vector[1], rtol=1e-10, atol=1e-12 * scale)
        np.testing.assert_allclose(currents, vector[0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(z2, vector[4], rtol=1e-12, atol=1e-15)
        assert saturated == vector[3]
        assert new_g_hat == pytest.approx(vector[5], rel=1e-9, abs=1e-12)
        assert frozen == vector[6]
        assert value == pytest.approx(vector[7], rel=1e-12)
        feedforward, saturate, anti_windup, hold = options
        branches['saturated' if any(saturated) else 'unsaturated'] += 1
        if frozen and not hold:
            # frozen by conditional integration: g_hat stays; clamped: it moved to the bound
            branches['frozen' if new_g_hat == g_hat else 'clamped'] += 1
        branches['held'] += hold
    assert min(branches.values()) >= 50, branches


def test_non_finite_forces_are_none_in_both_forms():
    controller = BacksteppingController.from_preset('lab')
    model = controller.model
    q, dq = (0.0, 0.8, -0.8), (0.0, 0.0, 0.0)
    args = ((0.0, 0.0, 0.0), dq, (0.0, 1e308, -1e308), (0.0, 1e308, 1e308),
            controller.gains, model.g, model.g, 0.01, True, True, True, False, 7.0)
    assert _generated_backstepping.law(model.dynamics_terms_scalar(*q, *dq, 0.0), *args,
                                       controller._amps_per_force_signed,
                                       controller._amps_per_force) is None
    with np.errstate(all='ignore'):
        assert vector_law(model.dynamics_terms(q, dq, 0.0), *args, controller.actuators,
                          controller._amps_per_force) is None
