"""Unit tests of the backstepping law (Sec. 4.1, App. A.1, ERRATA 14-20).

The law's structure is checked against a small stand-in crane model defined
here (a two-link arm on a rotating base with a tip load and a
configuration-dependent actuator matrix), so these tests do not depend on
crane_description.  Closed-loop acceptance tests with the real model are in
test_closed_loop.py.
"""

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from crane_control.backstepping import BacksteppingController
from crane_control.backstepping_gains import (
    BacksteppingGains, default_gains, lyapunov_gain, sampled_spectral_radius,
    TABLE_6_3_GAINS)
from crane_control.closed_loop import simulate
from crane_control.reference import JointReference

LAB_GAINS = default_gains('lab')          # the node schema's defaults
THESIS_GAINS = default_gains('thesis')    # Table 4.1 (position_controller_thesis.yaml)


class StandInModel:
    """Two-link arm (q2, q3) in a vertical plane on a slewing base (q1), tip load.

    Same interface and sign convention as crane_description.crane_model:
    D q'' + C q' + G = tau_L + Q u, G and tau_L linear in g.
    """

    g = 9.81
    m2, m3, l1, l2, c2, c3, i2, i3 = 20.0, 6.0, 1.25, 0.96, 0.5, 0.4, 2.0, 0.5

    def _terms(self, q1, q2, q3, w1, w2, w3, mass):
        m2, m3, l1, l2, c2, c3 = self.m2, self.m3, self.l1, self.l2, self.c2, self.c3
        cq3, sq3 = math.cos(q3), math.sin(q3)
        d11 = 25.0 + 3.0 * math.cos(q2) ** 2
        d22 = self.i2 + self.i3 + m2 * c2 ** 2 + m3 * (l1 ** 2 + c3 ** 2 + 2 * l1 * c3 * cq3)
        d23 = self.i3 + m3 * (c3 ** 2 + l1 * c3 * cq3)
        d33 = self.i3 + m3 * c3 ** 2
        dmat = np.array([[d11, 0.0, 0.0], [0.0, d22, d23], [0.0, d23, d33]])
        h = m3 * l1 * c3 * sq3
        e = -3.0 * math.sin(2.0 * q2)  # d d11 / d q2
        cmat = np.array([[0.5 * e * w2, 0.5 * e * w1, 0.0],
                         [-0.5 * e * w1, -h * w3, -h * (w2 + w3)],
                         [0.0, h * w2, 0.0]])
        cq2, cq23 = math.cos(q2), math.cos(q2 + q3)
        grav = self.g * np.array([0.0, (m2 * c2 + m3 * l1) * cq2 + m3 * c3 * cq23,
                                  m3 * c3 * cq23])
        tau_l = -self.g * mass * np.array([0.0, l1 * cq2 + l2 * cq23, l2 * cq23])
        qmat = np.array([[1.0, 0.0, 0.0], [0.0, 0.35 + 0.05 * math.sin(q2), 0.0],
                         [0.0, 0.03 * cq3, 0.2 + 0.02 * cq3]])
        return dmat, cmat @ np.array([w1, w2, w3]), grav, tau_l, qmat

    def dynamics_terms(self, q, dq, load_mass_kg):
        return self._terms(*q, *dq, load_mass_kg)

    def forward_dynamics_scalar(self, q1, q2, q3, w1, w2, w3, u1, u2, u3, mass):
        dmat, cdq, grav, tau_l, qmat = self._terms(q1, q2, q3, w1, w2, w3, mass)
        acc = np.linalg.solve(dmat, qmat @ np.array([u1, u2, u3]) + tau_l - grav - cdq)
        return float(acc[0]), float(acc[1]), float(acc[2])


class StandInActuators:
    """Linear force <-> current map (Table 4.2 / A.2 eta, K_t), 7 A limit."""

    current_limit_a = 7.0
    amps_per_n = np.array([1.0983e-3, 7.3751e-5, 1.2214e-4]) / 60.4e-3

    def force_to_current(self, force):
        return np.asarray(force, dtype=float) * self.amps_per_n

    def current_to_force(self, current):
        return np.asarray(current, dtype=float) / self.amps_per_n


Q0 = (0.0, math.radians(45.0), math.radians(-45.0))


def make_controller(**kwargs):
    kwargs.setdefault('gains', THESIS_GAINS)
    kwargs.setdefault('saturate', False)
    return BacksteppingController(StandInModel(), StandInActuators(), **kwargs)


def reference_law(model, gains, q, dq, ref, mass, g_hat, feedforward):
    """Independent numpy transcription of App. A.1 (u_0, u, xi_dot)."""
    dmat, cdq, grav, tau_l, qmat = model.dynamics_terms(q, dq, mass)
    q, dq = np.asarray(q), np.asarray(dq)
    xd, vd, ad = (np.asarray(x) for x in ref)
    p1, p2, a1, a2 = (np.diag(x) for x in (gains.p1, gains.p2, gains.a1, gains.a2))
    z1 = q - xd
    alpha1 = a1 @ z1 + (vd if feedforward else 0.0)
    z2 = dq - alpha1
    alpha1_dot = a1 @ (dq - vd) + ad if feedforward else a1 @ dq
    d_inv = np.linalg.inv(dmat)
    u0 = d_inv @ cdq + alpha1_dot - np.linalg.inv(p2) @ p1 @ z1 + a2 @ z2
    phi = (tau_l - grav) / model.g
    u = np.linalg.inv(qmat) @ (dmat @ u0 - phi * g_hat)
    xi_dot = (d_inv @ phi) @ (p2 @ z2)
    return u, xi_dot, z1, z2


def random_case(rng):
    q = np.array(Q0) + rng.uniform(-0.3, 0.3, 3)
    dq = rng.uniform(-0.3, 0.3, 3)
    ref = JointReference(tuple(np.array(Q0) + rng.uniform(-0.2, 0.2, 3)),
                         tuple(rng.uniform(-0.2, 0.2, 3)), tuple(rng.uniform(-0.5, 0.5, 3)))
    return q, dq, ref


# ------------------------------------------------------------------ gains

def test_lyapunov_gain_table_4_1_and_scipy_pitfall():
    """ERRATA 20: lyap(0.01 I, I) = -50 I; scipy(P, +I) gives the unstable +50 I."""
    np.testing.assert_allclose(lyapunov_gain((0.01,) * 3, (1.0,) * 3), (-50.0,) * 3)
    wrong = solve_continuous_lyapunov(0.01 * np.eye(3), np.eye(3))
    np.testing.assert_allclose(np.diag(wrong), (50.0,) * 3)
    # the closed form is scipy's solve_continuous_lyapunov(P, -Q) for diagonal weights
    rng = np.random.default_rng(20)
    for _ in range(20):
        p, q = rng.uniform(1e-4, 10.0, 3), rng.uniform(1e-3, 10.0, 3)
        expected = solve_continuous_lyapunov(np.diag(p), -np.diag(q))
        np.testing.assert_allclose(np.diag(lyapunov_gain(p, q)), expected, rtol=1e-12,
                                   atol=0.0)


def test_lyapunov_gain_table_6_3():
    np.testing.assert_allclose(lyapunov_gain(TABLE_6_3_GAINS['p1'], (1.0,) * 3),
                               (-5.0, -50.0, -500.0))
    np.testing.assert_allclose(lyapunov_gain(TABLE_6_3_GAINS['p2'], (1.0,) * 3), (-5.0,) * 3)


def test_default_gains_match_tables():
    thesis = BacksteppingGains.from_values(**default_gains('thesis'))
    assert thesis.a1 == (-50.0,) * 3 and thesis.a2 == (-50.0,) * 3 and thesis.k_i == 400.0
    lab = BacksteppingGains.from_values(**default_gains('lab'))
    np.testing.assert_allclose(lab.a1, (-5.0, -50.0, -50.0))
    np.testing.assert_allclose(lab.a2, (-5.0, -20.0, -50.0))
    table = BacksteppingGains.from_values(**TABLE_6_3_GAINS)
    # stiffness kp = A1 A2 + P1/P2: Table 6.3's on the base and the upper arm; the lower
    # arm is 4x stiffer against its self-locking friction (position_controller_parameters.yaml)

    def stiffness(g):
        return [a1 * a2 + p1 / p2 for a1, a2, p1, p2 in zip(g.a1, g.a2, g.p1, g.p2)]
    lab_kp, table_kp = stiffness(lab), stiffness(table)
    np.testing.assert_allclose([lab_kp[0], lab_kp[2]], [table_kp[0], table_kp[2]])
    assert lab_kp[1] == pytest.approx(1000.1)
    assert lab.p1 == table.p1 and lab.p2 == table.p2
    assert lab.k_i == 50.0
    with pytest.raises(ValueError, match='preset'):
        default_gains('sim')


@pytest.mark.parametrize('changes, message', [
    ({'p1': (0.01, 0.0, 0.01)}, 'P1 must be positive'),
    ({'p2': -0.1}, 'P2 must be positive'),
    ({'q1': (1.0, -1.0, 1.0)}, 'Q1 must be positive'),
    ({'q2': (1.0, float('nan'), 1.0)}, 'Q2 must be finite'),
    ({'p1': (0.01, float('nan'), 0.01)}, 'P1 must be finite'),
    ({'k_i': -1.0}, 'K_i must be finite and >= 0'),
    ({'k_i': float('nan')}, 'K_i must be finite'),
    ({'a1': (-5.0, 5.0, -5.0)}, 'A1 must be Hurwitz'),
    ({'a2': (-5.0, -5.0)}, 'A2 must be a scalar'),
    ({'p1': [[0.1, 0.01, 0], [0, 0.1, 0], [0, 0, 0.1]]}, 'P1 must be diagonal'),
    ({'q1': 1.0, 'a1': -7.0}, 'does not solve the Lyapunov equation'),
])
def test_invalid_gains_rejected(changes, message):
    values = dict(THESIS_GAINS)
    values.update(changes)
    with pytest.raises(ValueError, match=message):
        BacksteppingGains.from_values(**values)
    controller = make_controller()
    before = controller.target_gains.as_dict()
    with pytest.raises(ValueError, match=message):
        controller.set_gains(**changes)
    assert controller.target_gains.as_dict() == before


def test_set_gains_unknown_key():
    with pytest.raises(ValueError, match='unknown gain'):
        make_controller().set_gains(kp=3.0)


def test_direct_a_and_consistent_q_accepted():
    gains = BacksteppingGains.from_values(p1=0.01, p2=0.01, k_i=1.0, a1=-50.0, q1=1.0, a2=-7.0)
    np.testing.assert_allclose(gains.q2, (2 * 0.01 * 7.0,) * 3)


def test_sampled_stability_of_the_tables_at_100_hz():
    """Table 6.3's upper arm (A1 = -500) is unstable with a 10 ms hold; the defaults are not."""
    table = sampled_spectral_radius(BacksteppingGains.from_values(**TABLE_6_3_GAINS), 0.01)
    assert table[2] > 1.0 and table[0] < 1.0 and table[1] < 1.0
    assert max(sampled_spectral_radius(BacksteppingGains.from_values(**LAB_GAINS), 0.01)) < 1.0
    thesis = sampled_spectral_radius(BacksteppingGains.from_values(**THESIS_GAINS), 0.01)
    # kd = 100, kp = 2501: z^2 - 0.875 z + 0.125 -> roots 0.695 and 0.180
    np.testing.assert_allclose(thesis, (0.6951,) * 3, atol=1e-4)
    with pytest.raises(ValueError, match='unstable at a control period of 0.01 s'):
        make_controller(gains=TABLE_6_3_GAINS, control_period_s=0.01)
    controller = make_controller(control_period_s=0.01)
    with pytest.raises(ValueError, match=r'joint\(s\) \[2\]'):
        controller.set_gains(p1=TABLE_6_3_GAINS['p1'], p2=0.1, q1=1.0, q2=1.0)
    make_controller(gains=TABLE_6_3_GAINS, control_period_s=0.001)


@pytest.mark.parametrize('gains, control_dt_s, diverges', [
    (TABLE_6_3_GAINS, 1e-2, True), (TABLE_6_3_GAINS, 1e-3, False), (LAB_GAINS, 1e-2, False)])
def test_sampled_stability_prediction_holds_in_closed_loop(gains, control_dt_s, diverges):
    model = StandInModel()
    controller = make_controller(gains=gains, load_mass_kg=16.0,
                                 initial_gravity_estimate_m_s2=9.81)
    target = JointReference((0.0, math.radians(47.0), math.radians(-43.0)), None, None)
    if diverges:
        with pytest.raises(FloatingPointError, match='diverged'):
            with np.errstate(all='ignore'):
                simulate(model, controller, lambda t: target, 1.0, Q0, load_mass_kg=16.0,
                         control_dt_s=control_dt_s)
    else:
        log = simulate(model, controller, lambda t: target, 1.0, Q0, load_mass_kg=16.0,
                       control_dt_s=control_dt_s)
        assert np.max(np.abs(log.z1[-1, 1:])) < np.max(np.abs(log.z1[0, 1:]))


# ------------------------------------------------------------ the law

@pytest.mark.parametrize('feedforward', [True, False])
def test_law_matches_appendix_transcription(feedforward):
    rng = np.random.default_rng(1)
    model = StandInModel()
    for _ in range(20):
        q, dq, ref = random_case(rng)
        g_hat = rng.uniform(0.0, 12.0)
        controller = make_controller(feedforward=feedforward, load_mass_kg=16.0,
                                     initial_gravity_estimate_m_s2=g_hat)
        res = controller.step(0.01, q, dq, ref)
        u, xi_dot, z1, z2 = reference_law(model, controller.gains, q, dq, ref, 16.0, g_hat,
                                          feedforward)
        np.testing.assert_allclose(res.forces, u, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(res.z1, z1, atol=1e-14)
        np.testing.assert_allclose(res.z2, z2, atol=1e-12)
        assert res.gravity_estimate_m_s2 == g_hat
        assert res.xi == pytest.approx(g_hat / 400.0)
        np.testing.assert_allclose(controller.gravity_estimate_m_s2,
                                   g_hat + 400.0 * xi_dot * 0.01, rtol=1e-12, atol=1e-12)


def lyapunov_rate(model, controller, q, dq, ref, mass, feedforward):
    """V' along the true closed loop at one instant, and -1/2(z1'Q1z1 + z2'Q2z2)."""
    gains = controller.gains
    g_hat = controller.gravity_estimate_m_s2
    res = controller.step(1e-6, q, dq, ref)
    xi_dot = (controller.gravity_estimate_m_s2 - g_hat) / (gains.k_i * 1e-6)
    ddq = np.array(model.forward_dynamics_scalar(*q, *dq, *res.forces, mass))
    xd, vd, ad = (np.asarray(x) for x in ref)
    a1 = np.asarray(gains.a1)
    z1, z2 = np.asarray(res.z1), np.asarray(res.z2)
    z1_dot = dq - vd
    alpha1_dot_true = a1 * z1_dot + ad if feedforward else a1 * z1_dot
    z2_dot = ddq - alpha1_dot_true
    g_tilde = model.g - g_hat
    v_dot = (z1 @ (np.asarray(gains.p1) * z1_dot) + z2 @ (np.asarray(gains.p2) * z2_dot)
             - g_tilde * xi_dot)
    bound = -0.5 * (z1 @ (np.asarray(gains.q1) * z1) + z2 @ (np.asarray(gains.q2) * z2))
    return v_dot, bound


@pytest.mark.parametrize('gains', [THESIS_GAINS, LAB_GAINS])
def test_lyapunov_derivative_identity(gains):
    """V' = -1/2 (z1'Q1z1 + z2'Q2z2) with feed-forward and the right load (ERRATA 17, 19)."""
    rng = np.random.default_rng(7)
    model = StandInModel()
    for _ in range(20):
        q, dq, ref = random_case(rng)
        controller = make_controller(gains=gains, feedforward=True, load_mass_kg=16.0,
                                     initial_gravity_estimate_m_s2=rng.uniform(0.0, 15.0))
        v_dot, bound = lyapunov_rate(model, controller, q, dq, ref, 16.0, True)
        assert v_dot == pytest.approx(bound, rel=1e-6, abs=1e-9)
        assert v_dot < 0.0


def test_lyapunov_identity_needs_feedforward_for_moving_reference():
    """Without feed-forward (thesis, ERRATA 16) the identity holds only for constant x_d."""
    rng = np.random.default_rng(3)
    model = StandInModel()
    q, dq, ref = random_case(rng)
    controller = make_controller(feedforward=False, load_mass_kg=16.0)
    v_dot, bound = lyapunov_rate(model, controller, q, dq, ref, 16.0, False)
    assert abs(v_dot - bound) > 1e-3
    constant = JointReference(ref.position, (0.0,) * 3, (0.0,) * 3)
    controller = make_controller(feedforward=False, load_mass_kg=16.0)
    v_dot, bound = lyapunov_rate(model, controller, q, dq, constant, 16.0, False)
    assert v_dot == pytest.approx(bound, rel=1e-6, abs=1e-9)


def test_wrong_load_model_breaks_identity():
    """A load the controller does not know leaves an unmatched term in V'."""
    rng = np.random.default_rng(5)
    q, dq, ref = random_case(rng)
    controller = make_controller(load_mass_kg=0.0)
    v_dot, bound = lyapunov_rate(StandInModel(), controller, q, dq, ref, 16.0, True)
    assert abs(v_dot - bound) > 1e-3


@pytest.mark.parametrize('kwargs, message', [
    ({'dt': 0.0}, 'dt must be finite and > 0'),
    ({'dt': float('nan')}, 'dt must be finite'),
    ({'q': (0.0, 0.1)}, 'q and dq must have 3 entries'),
    ({'dq': (0.0, float('nan'), 0.0)}, 'dq must be finite'),
    ({'ref': JointReference((0.0, 0.1, 0.2), (0.0, 0.0), None)}, 'ref.velocity must have 3'),
    ({'ref': JointReference((0.0, float('inf'), 0.2), None, None)}, 'ref.position must be'),
])
def test_step_validation(kwargs, message):
    args = {'dt': 0.01, 'q': Q0, 'dq': (0.0, 0.0, 0.0),
            'ref': JointReference(Q0, None, None)}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        make_controller().step(args['dt'], args['q'], args['dq'], args['ref'])


def test_constructor_validation():
    with pytest.raises(ValueError, match='load_mass_kg'):
        make_controller(load_mass_kg=-1.0)
    with pytest.raises(ValueError, match='current_limit_a'):
        make_controller(current_limit_a=0.0)
    with pytest.raises(ValueError, match='reset_joints'):
        make_controller(reset_joints=(3,))
    with pytest.raises(ValueError, match='gain_transition_s'):
        make_controller(gain_transition_s=-0.1)


def test_reference_tuple_and_defaults():
    """A (position,) tuple means zero velocity and acceleration."""
    a = make_controller().step(0.01, Q0, (0.0, 0.1, 0.0), (Q0,))
    b = make_controller().step(0.01, Q0, (0.0, 0.1, 0.0), JointReference(Q0, None, None))
    assert a.forces == b.forces


# ------------------------------------------------------- gain changes

def state_with_zero_z2(controller, ref):
    """Return a state with z1 != 0 and z2 = 0, so xi does not move during a step."""
    q = np.array(ref.position) + np.array([0.01, -0.02, 0.03])
    a1 = np.asarray(controller.gains.a1)
    dq = np.asarray(ref.velocity) + a1 * (q - np.asarray(ref.position))
    return q, dq


def test_changing_ki_keeps_command_continuous():
    """Re-scaling xi: K_i xi (the gravity estimate) and the command do not change."""
    controller = make_controller(gain_transition_s=0.0, load_mass_kg=16.0,
                                 initial_gravity_estimate_m_s2=9.0)
    ref = JointReference(Q0, (0.0, 0.05, -0.05), (0.0, 0.0, 0.0))
    q, dq = state_with_zero_z2(controller, ref)
    first = controller.step(0.01, q, dq, ref)
    controller.set_gains(k_i=25.0)
    second = controller.step(0.01, q, dq, ref)
    np.testing.assert_allclose(second.forces, first.forces, rtol=1e-12)
    assert second.gravity_estimate_m_s2 == pytest.approx(9.0)
    assert second.xi == pytest.approx(9.0 / 25.0)
    assert first.xi == pytest.approx(9.0 / 400.0)


def test_ki_zero_freezes_estimate():
    controller = make_controller(gain_transition_s=0.0, initial_gravity_estimate_m_s2=5.0)
    controller.set_gains(k_i=0.0)
    res = controller.step(0.01, Q0, (0.0, 0.2, 0.1), JointReference(Q0, None, None))
    assert math.isnan(res.xi)
    assert controller.gravity_estimate_m_s2 == 5.0


def test_gain_change_is_blended_without_jump():
    """set_gains acts from the next step, blended; an immediate switch would jump."""
    ref = JointReference(Q0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    q = np.array(Q0) + np.array([0.0, 0.05, -0.04])
    dq = np.array([0.0, -0.1, 0.1])
    jumps = {}
    for transition in (0.0, 0.5):
        # K_i = 0 freezes g_hat, so only the gains change the command here.
        controller = make_controller(gains=dict(THESIS_GAINS, k_i=0.0),
                                     gain_transition_s=transition, load_mass_kg=16.0,
                                     initial_gravity_estimate_m_s2=9.81)
        before = np.array(controller.step(0.01, q, dq, ref).forces)
        controller.set_gains(p1=(0.1, 0.01, 0.001), p2=0.1, q1=1.0, q2=1.0)
        steps = [np.array(controller.step(0.01, q, dq, ref).forces) for _ in range(60)]
        jumps[transition] = np.max(np.abs(np.diff([before] + steps, axis=0)))
        np.testing.assert_allclose(controller.gains.a1, (-5.0, -50.0, -500.0))
        np.testing.assert_allclose(steps[-1], steps[-2])
    assert jumps[0.5] < jumps[0.0] / 20.0


def test_set_gains_q_recomputes_a_and_p_keeps_a():
    controller = make_controller(gain_transition_s=0.0)
    controller.set_gains(q1=(4.0, 4.0, 4.0))
    np.testing.assert_allclose(controller.gains.a1, (-200.0,) * 3)
    controller.set_gains(p2=0.02)
    np.testing.assert_allclose(controller.gains.a2, (-50.0,) * 3)
    np.testing.assert_allclose(controller.gains.q2, (2.0,) * 3)


# ----------------------------------------------- saturation, anti-windup

def test_saturation_limits_currents_and_flags():
    controller = make_controller(saturate=True, initial_gravity_estimate_m_s2=9.81)
    ref = JointReference((0.0, math.radians(80.0), math.radians(-30.0)), None, None)
    res = controller.step(0.01, Q0, (0.0, 0.0, 0.0), ref)
    assert res.saturated[1] and res.saturated[2]
    np.testing.assert_allclose(np.abs(res.currents_a[1:]), 7.0)
    np.testing.assert_allclose(res.forces[1:], StandInActuators().current_to_force(
        res.currents_a)[1:])
    assert abs(res.forces_requested[1]) > abs(res.forces[1])


def test_anti_windup_stops_integration_into_the_limit():
    """Held far from the reference while saturated, g_hat does not run away."""
    ref = JointReference((0.0, math.radians(80.0), math.radians(-30.0)), None, None)
    results = {}
    for anti_windup in (True, False):
        controller = make_controller(saturate=True, anti_windup=anti_windup,
                                     initial_gravity_estimate_m_s2=9.81)
        for _ in range(300):
            res = controller.step(0.01, Q0, (0.0, 0.0, 0.0), ref)
        results[anti_windup] = controller.gravity_estimate_m_s2
        if anti_windup:
            assert res.integral_frozen
    assert abs(results[True] - 9.81) < 1e-9
    assert abs(results[False] - 9.81) > 1.0


def test_integral_term_current_clamped_to_limit():
    controller = make_controller(saturate=True, initial_gravity_estimate_m_s2=500.0)
    controller.step(0.01, Q0, (0.0, 0.0, 0.0), JointReference(Q0, None, None))
    model = StandInModel()
    dmat, _, grav, tau_l, qmat = model.dynamics_terms(Q0, (0, 0, 0), 0.0)
    per_g = np.linalg.solve(qmat, (tau_l - grav) / model.g)
    integral_amps = np.abs(per_g * controller.gravity_estimate_m_s2
                           * StandInActuators.amps_per_n)
    assert np.max(integral_amps) == pytest.approx(7.0)


def test_integral_reset_on_crossing():
    controller = make_controller(integral_reset_on_crossing=True,
                                 initial_gravity_estimate_m_s2=20.0)
    ref = JointReference(Q0, None, None)
    above = np.array(Q0) + np.array([0.0, 0.01, 0.0])
    below = np.array(Q0) + np.array([0.0, -0.01, 0.0])
    first = controller.step(0.01, above, (0.0, 0.0, 0.0), ref)
    assert not first.integral_reset
    second = controller.step(0.01, below, (0.0, 0.0, 0.0), ref)
    assert second.integral_reset
    assert second.gravity_estimate_m_s2 == pytest.approx(9.81)
    off = make_controller(initial_gravity_estimate_m_s2=20.0)
    off.step(0.01, above, (0.0, 0.0, 0.0), ref)
    assert not off.step(0.01, below, (0.0, 0.0, 0.0), ref).integral_reset


# --------------------------------------------------- closed loop (stand-in)

@pytest.mark.parametrize('control_dt_s', [1e-3, 1e-2])
def test_stand_in_closed_loop_converges_and_v_decreases(control_dt_s):
    """Constant reference, xi(0) = 0, correct load: z -> 0, K_i xi -> g, V decreasing.

    V' <= 0 is a continuous-time statement: with the law evaluated every 1 ms
    V is non-increasing sample by sample; with a 10 ms zero-order hold it may
    rise by a few percent within one fast transient, but never over 0.1 s.
    """
    model = StandInModel()
    controller = make_controller(load_mass_kg=16.0)
    target = (0.1, math.radians(50.0), math.radians(-40.0))
    log = simulate(model, controller, lambda t: JointReference(target, None, None), 4.0, Q0,
                   load_mass_kg=16.0, control_dt_s=control_dt_s)
    assert np.max(np.abs(log.z1[-1])) < 1e-5
    assert log.gravity_estimate_m_s2[-1] == pytest.approx(9.81, abs=1e-3)
    v = log.lyapunov
    lag = 1 if control_dt_s == 1e-3 else int(round(0.1 / control_dt_s))
    assert np.all(v[lag:] - v[:-lag] <= 1e-12 * v[0])
    assert v[-1] < 1e-6 * v[0]
