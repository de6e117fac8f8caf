"""Physics checks of CraneModel (issue acceptance; thesis Sec. 3.1, ERRATA A)."""

import math

import numpy as np
import pytest

from crane_description.actuators import ActuatorModel
from crane_description.crane_model import CraneModel
from crane_description.parameters import load_parameters

Q0 = np.radians([0.0, 45.0, -45.0])
# (preset, actuator_jacobians): each preset with both Jacobian variants.
CASES = [('lab', 'exact'), ('lab', 'welded'), ('thesis', 'welded'), ('thesis', 'exact')]


def make_model(preset, variant, gravity_vector=None):
    params = load_parameters(preset, overrides={'crane': {'actuator_jacobians': variant}})
    return CraneModel(params, gravity_vector=gravity_vector)


@pytest.fixture(params=CASES, ids=['%s-%s' % c for c in CASES])
def model(request):
    return make_model(*request.param)


def grid(model, count=7):
    """Yield joint positions on a grid over Table 4.3 (arms) and three base angles."""
    for q1 in (-2.0, 0.0, 1.0):
        for q2 in np.linspace(model.joint_lower_limits[1], model.joint_upper_limits[1], count):
            for q3 in np.linspace(model.joint_lower_limits[2], model.joint_upper_limits[2], count):
                yield np.array([q1, q2, q3])


def fd_gradient(func, q, step=1e-6):
    grad = np.zeros(3)
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = step
        grad[i] = (func(q + dq) - func(q - dq)) / (2 * step)
    return grad


# ----------------------------------------------------------------- inertia
@pytest.mark.parametrize('variant, expected', [
    ('exact', (25.47, 37.47, 4.85, 2.58)),     # ERRATA 7 (true Jacobians), ERRATA 2
    ('welded', (25.47, 39.60, 3.42, 5.35)),    # ERRATA 7 (the code's J4/J5)
])
@pytest.mark.parametrize('preset', ['lab', 'thesis'])
def test_mass_matrix_at_q0_matches_errata(preset, variant, expected):
    d_matrix = make_model(preset, variant).mass_matrix(Q0)
    np.testing.assert_allclose([d_matrix[0, 0], d_matrix[1, 1], d_matrix[1, 2], d_matrix[2, 2]],
                               expected, atol=0.006)
    assert d_matrix[0, 1] == d_matrix[0, 2] == 0.0


def test_presets_select_the_errata_7_variant():
    assert CraneModel(load_parameters('lab')).actuator_jacobians == 'exact'
    assert CraneModel(load_parameters('thesis')).actuator_jacobians == 'welded'


def test_mass_matrix_symmetric_positive_definite(model):
    for q in grid(model):
        d_matrix = model.mass_matrix(q)
        np.testing.assert_array_equal(d_matrix, d_matrix.T)
        assert np.linalg.eigvalsh(d_matrix).min() > 0.5


def _a1_rotations(q, delta1, delta2):
    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    return [rz(q[0]).T, (ry(q[1]) @ rz(q[0])).T, (ry(q[2]) @ ry(q[1]) @ rz(q[0])).T,
            (ry(delta1) @ rz(q[0])).T, (ry(delta2) @ rz(q[0])).T]


def reference_mass_matrix(model, q):
    """D = sum J^T M J built independently of the generated code.

    welded: the A.1 code's Jacobians literally (w_i x (r - o_i)).  exact:
    linear Jacobians by central differences of the CoM positions and angular
    velocities -z q1' - y1 phi' with phi' by differences of the body angles.
    """
    def coms(qq):
        return np.array([pose[1] for pose in model.body_poses(qq).values()])

    def angles(qq):
        d1, d2 = model.actuator_angles(qq)
        return np.array([0.0, qq[1], qq[1] + qq[2], d1, d2])

    rotations = _a1_rotations(q, *model.actuator_angles(q))
    r_cg = coms(q)
    r2 = np.array([0.0, 0.0, model.geometry['h']])
    r3 = r2 + rotations[1] @ [model.geometry['L1'], 0.0, 0.0]
    w1 = rotations[0] @ [0.0, 0.0, 1.0]
    w2 = rotations[1] @ [0.0, 1.0, 0.0]
    w3 = rotations[2] @ [0.0, 1.0, 0.0]
    step = 1e-6
    jv_fd = np.zeros((5, 3, 3))
    dphi = np.zeros((5, 3))
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = step
        jv_fd[:, :, j] = (coms(q + dq) - coms(q - dq)) / (2 * step)
        dphi[:, j] = (angles(q + dq) - angles(q - dq)) / (2 * step)
    d_matrix = np.zeros((3, 3))
    for i in range(5):
        if model.actuator_jacobians == 'welded' or i < 3:
            zero = np.zeros(3)
            cols_v = [np.cross(w1, r_cg[i]),
                      np.cross(w2, r_cg[i] - r2) if i >= 1 else zero,
                      np.cross(w3, r_cg[i] - r3) if i in (2, 4) else zero]
            cols_w = [w1, w2 if i >= 1 else zero, w3 if i in (2, 4) else zero]
            jac = np.vstack([np.column_stack(cols_v), np.column_stack(cols_w)])
        else:
            jac_w = np.column_stack([-np.array([0.0, 0.0, 1.0])]
                                    + [-w2 * dphi[i, j] for j in (1, 2)])
            jac = np.vstack([jv_fd[i], jac_w])
        inertia = rotations[i] @ np.diag(model.inertias[i]) @ rotations[i].T
        mass_matrix = np.block([[model.masses[i] * np.eye(3), np.zeros((3, 3))],
                                [np.zeros((3, 3)), inertia]])
        d_matrix += jac.T @ mass_matrix @ jac
    return d_matrix


def test_mass_matrix_matches_independent_jacobians(model):
    rng = np.random.default_rng(11)
    qs = rng.uniform(model.joint_lower_limits, model.joint_upper_limits, size=(8, 3))
    for q in qs:
        np.testing.assert_allclose(model.mass_matrix(q), reference_mass_matrix(model, q),
                                   rtol=1e-7, atol=1e-7)


# ---------------------------------------------------------------- Coriolis
def test_ddot_minus_2c_is_skew(model):
    rng = np.random.default_rng(5)
    step = 1e-6
    for q in list(grid(model, 4)):
        dq = rng.normal(size=3)
        d_dot = (model.mass_matrix(q + step * dq) - model.mass_matrix(q - step * dq)) / (2 * step)
        n_matrix = d_dot - 2 * model.coriolis_matrix(q, dq)
        np.testing.assert_allclose(n_matrix + n_matrix.T, 0.0, atol=1e-6)


def test_coriolis_vector_is_lagrange_identity(model):
    """C q' = D' q' - 1/2 d(q'^T D q')/dq, and dynamics_terms gives the same C q'."""
    rng = np.random.default_rng(6)
    step = 1e-6
    for q in list(grid(model, 3)):
        dq = rng.normal(size=3)
        d_dot = (model.mass_matrix(q + step * dq) - model.mass_matrix(q - step * dq)) / (2 * step)
        grad = fd_gradient(lambda qq: dq @ model.mass_matrix(qq) @ dq, q)
        expected = d_dot @ dq - 0.5 * grad
        np.testing.assert_allclose(model.coriolis_matrix(q, dq) @ dq, expected, atol=1e-6)
        np.testing.assert_allclose(model.dynamics_terms(q, dq, 3.0)[1], expected, atol=1e-6)


# ------------------------------------------------------- gravity and load
@pytest.mark.parametrize('gravity_vector', [None, [0.8, -1.1, -9.7]])
def test_gravity_is_gradient_of_potential(gravity_vector):
    for preset, variant in CASES[:2]:
        model = make_model(preset, variant, gravity_vector)
        for q in grid(model, 4):
            expected = fd_gradient(lambda qq: model.potential_energy(qq, 0.0), q)
            np.testing.assert_allclose(model.gravity(q), expected, atol=2e-6)


@pytest.mark.parametrize('gravity_vector', [None, [0.5, 0.3, -9.8]])
def test_load_force_is_minus_gradient_of_load_potential(gravity_vector):
    model = make_model('lab', 'exact', gravity_vector)
    mass = 16.0
    for q in grid(model, 4):
        def load_potential(qq):
            return model.potential_energy(qq, mass) - model.potential_energy(qq, 0.0)
        np.testing.assert_allclose(model.load_force(q, mass), -fd_gradient(load_potential, q),
                                   atol=2e-6)
        # eq. 3.22 directly: J_tip^T F_L.
        np.testing.assert_allclose(model.load_force(q, mass),
                                   model.tip_jacobian(q).T @ (mass * model.gravity_vector),
                                   atol=1e-9)


def test_gravity_vertical_has_no_base_component(model):
    for q in grid(model, 3):
        assert model.gravity(q)[0] == 0.0
        assert model.load_force(q, 10.0)[0] == 0.0


# --------------------------------------------------------------- actuators
def test_actuator_matrix_is_gradient_of_lengths(model):
    for q in grid(model, 4):
        jac = np.column_stack([fd_gradient(lambda qq: model.actuator_lengths(qq)[i], q)
                               for i in range(2)])
        q_matrix = model.actuator_matrix(q)
        np.testing.assert_allclose(q_matrix[:, 1:], jac, atol=1e-8)
        np.testing.assert_allclose(q_matrix[:, 0], [1.0, 0.0, 0.0])
        dq = np.array([0.3, -0.2, 0.5])
        np.testing.assert_allclose(model.actuator_rates(q, dq), q_matrix[:, 1:].T @ dq,
                                   atol=1e-12)


def test_holding_forces_hand_check_thesis_preset():
    """Static holding at q0 = [0, 45, -45] deg, thesis preset, by hand statics.

    Table 3.1/3.2 values (c = 0.19, ERRATA 1), g = 9.81, the upper arm is
    horizontal (q2 + q3 = 0).  Moment arms of an actuator about a joint are the
    perpendicular distances from the joint to the actuator line, d x e.

    Upper actuator (moments about joint 3):
      a21 - r3 = R(45)(w - L1, -r) = (-0.45962, -0.65761); a22 - r3 = (c, -s);
      e5 = (a22 - a21)/|.| = (0.76924, 0.63897), L = 0.84450 m;
      Q33 = (a22 - r3) x e5 = 0.19*0.63897 + 0.118*0.76924 = 0.21217 m.
      Weights: upper arm m3 g n = 22.661 N m; actuator body: transverse pin
      force at a22, P5 = m5 g o cos(d2)/L = 19.688 N, moment P5 (a22 - r3).e5
      = 1.393 N m; load mL g L2 = 150.682 N m (16 kg).
      F3 = (22.661 + 1.393 + 150.682)/0.21217 = 823.6 N -> i = F3 eta3/Kt = 1.665 A.
    Lower actuator (moments about joint 2 of everything above it):
      lower arm m2 g k cos45 = 86.147; upper arm m3 g (L1 cos45 + n) = 70.389;
      upper actuator m5 g (a21_x + o cos d2) = 44.975; lower actuator body: P4 =
      m4 g p cos(d1)/L1 = 19.019 N at a12, arm (a12 - r2).e4 = 0.38141 -> 7.254;
      load mL g (L1 cos45 + L2) = 289.527 N m.
      Q22 = (a12 - r2) x e4 = 0.29437 m; F2 = 208.765/Q22 = 709.2 N (0 kg),
      498.292/Q22 = 1692.8 N (16 kg) -> i = 2.067 A (thesis: ~2.1 A).
    """
    params = load_parameters('thesis')
    model = CraneModel(params)
    drives = ActuatorModel(params)
    geo, g = model.geometry, 9.81
    m1, m2, m3, m4, m5 = model.masses
    c45 = math.sqrt(0.5)

    def rot45(x, z):
        return np.array([c45 * x - c45 * z, c45 * x + c45 * z])

    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]
    # Upper actuator about joint 3 (r3 at the origin).
    a21 = rot45(geo['w'] - geo['L1'], -geo['r'])
    a22 = np.array([geo['c'], -geo['s']])
    length5 = np.linalg.norm(a22 - a21)
    e5 = (a22 - a21) / length5
    q33 = cross(a22, e5)
    pin5 = m5 * g * geo['o'] * e5[0] / length5
    g3 = m3 * g * geo['n'] + pin5 * (a22 @ e5)
    # Lower actuator about joint 2 (r2 at the origin).
    a11 = np.array([geo['a'], -geo['h']])
    a12 = rot45(geo['b'], -geo['u'])
    length4 = np.linalg.norm(a12 - a11)
    e4 = (a12 - a11) / length4
    q22 = cross(a12, e4)
    pin4 = m4 * g * geo['p'] * e4[0] / length4
    a21_2 = rot45(geo['w'], -geo['r'])
    g2 = (m2 * g * geo['k'] * c45 + m3 * g * (geo['L1'] * c45 + geo['n'])
          + m5 * g * (a21_2[0] + geo['o'] * e5[0]) + pin4 * (a12 @ e4))
    np.testing.assert_allclose([q22, q33], [0.29437, 0.21217], atol=1e-5)
    np.testing.assert_allclose([g2, g3], [208.765, 24.054], atol=1e-3)
    for load, lever2 in ((0.0, 0.0), (16.0, geo['L1'] * c45 + geo['L2'])):
        hand_force = np.array([(g2 + load * g * lever2) / q22,
                               (g3 + load * g * geo['L2']) / q33])
        d_matrix, c_dq, gravity, tau_load, q_matrix = model.dynamics_terms(Q0, np.zeros(3), load)
        model_force = np.linalg.solve(q_matrix, gravity - tau_load)
        np.testing.assert_allclose(model_force[1:], hand_force, rtol=1e-9)
        assert model_force[0] == 0.0
        np.testing.assert_allclose(model.forward_dynamics(Q0, np.zeros(3), model_force, load),
                                   0.0, atol=1e-10)
        currents = drives.force_to_current(model_force)
        if load == 16.0:
            np.testing.assert_allclose(currents[1:], [2.067, 1.665], atol=1e-3)  # ERRATA 1
            np.testing.assert_allclose(q_matrix[2, 2], 0.2122, atol=1e-4)
        else:
            np.testing.assert_allclose(model_force[1:], [709.2, 113.4], atol=0.1)


# ------------------------------------------------------------------ energy
def rk4_energy_drift(model, q, dq, duration=10.0, dt=1e-3):
    """Integrate the unforced, stop-free model with RK4; return (E0, max |E - E0|)."""
    fd = model.forward_dynamics_scalar
    state = list(q) + list(dq)

    def deriv(x):
        acc = fd(x[0], x[1], x[2], x[3], x[4], x[5], 0.0, 0.0, 0.0, 0.0)
        return (x[3], x[4], x[5], acc[0], acc[1], acc[2])

    def energy(x):
        return model.kinetic_energy(x[:3], x[3:]) + model.potential_energy(x[:3], 0.0)
    e0 = energy(state)
    drift = 0.0
    for step in range(int(round(duration / dt))):
        k1 = deriv(state)
        k2 = deriv([s + 0.5 * dt * k for s, k in zip(state, k1)])
        k3 = deriv([s + 0.5 * dt * k for s, k in zip(state, k2)])
        k4 = deriv([s + dt * k for s, k in zip(state, k3)])
        state = [s + dt / 6.0 * (a + 2 * b + 2 * c + d)
                 for s, a, b, c, d in zip(state, k1, k2, k3, k4)]
        if step % 50 == 0:
            drift = max(drift, abs(energy(state) - e0))
    return e0, drift


@pytest.mark.parametrize('preset, variant', [('lab', 'exact'), ('thesis', 'welded')])
def test_unforced_energy_drift(preset, variant):
    """Fig. 3.4 run: start at rest at q0 (inside the range), no forces, no stops, 10 s.

    The arms swing far outside Table 4.3; the geometric (atan2) actuator
    angles stay smooth there (ERRATA 13), so energy is conserved.
    """
    model = make_model(preset, variant)
    e0, drift = rk4_energy_drift(model, Q0, [0.4, 0.0, 0.0])
    assert drift / abs(e0) < 1e-6


# --------------------------------------------------------- other API bits
def test_forward_dynamics_matches_terms(model):
    rng = np.random.default_rng(8)
    for q in list(grid(model, 3)):
        dq = rng.normal(size=3)
        u = rng.normal(size=3) * [10.0, 1000.0, 500.0]
        d_matrix, c_dq, gravity, tau_load, q_matrix = model.dynamics_terms(q, dq, 7.0)
        expected = np.linalg.solve(d_matrix, tau_load + q_matrix @ u - c_dq - gravity)
        np.testing.assert_allclose(model.forward_dynamics(q, dq, u, 7.0), expected, rtol=1e-10,
                                   atol=1e-10)
        assert isinstance(model.forward_dynamics_scalar(*q, *dq, *u, 7.0)[0], float)


def test_actuator_axial_loads_hold_the_crane():
    model = CraneModel(load_parameters('lab'))
    loads = model.actuator_axial_loads(Q0, np.zeros(3), 16.0)
    np.testing.assert_allclose(model.forward_dynamics(Q0, np.zeros(3), -loads, 16.0), 0.0,
                               atol=1e-10)


def test_end_stops_and_sensors():
    model = CraneModel(load_parameters('lab'))
    high = model.joint_upper_limits
    low = model.joint_lower_limits
    inside = 0.5 * (high + low)
    np.testing.assert_array_equal(model.end_stop_torques(inside, [1.0, 1.0, 1.0]), 0.0)
    past = high + 0.01
    torque = model.end_stop_torques(past, np.zeros(3))
    np.testing.assert_allclose(torque, -model.end_stop_stiffness * 0.01)
    # Leaving the stop fast: the damper may not pull the joint back into the stop.
    assert np.all(model.end_stop_torques(past, [-100.0, -100.0, -100.0]) == 0.0)
    assert np.all(model.end_stop_torques(low - 0.01, np.zeros(3)) > 0.0)
    at_low, at_high = model.stop_sensor_states(high - 0.5 * model.stop_sensor_distance)
    assert not at_low.any() and at_high.all()
    at_low, at_high = model.stop_sensor_states(inside)
    assert not at_low.any() and not at_high.any()
    assert model.within_limits(inside) and not model.within_limits(past)


def test_joint_limits_table_4_3():
    model = CraneModel(load_parameters('thesis'))
    np.testing.assert_allclose(np.degrees(model.joint_lower_limits[1:]), [30.2, -90.5])
    np.testing.assert_allclose(np.degrees(model.joint_upper_limits[1:]), [86.0, -24.4])
    assert model.g == 9.81


@pytest.mark.parametrize('override, match', [
    ({'crane': {'actuator_jacobians': 'glued'}}, 'actuator_jacobians must be one of'),
    ({'crane': {'masses_kg': {'base': -1.0}}}, 'masses_kg must be finite and > 0'),
    ({'crane': {'joint_lower_limits_deg': [0.0, 90.0, -90.0]}}, 'lower limits must be below'),
])
def test_bad_parameters_rejected(override, match):
    with pytest.raises(ValueError, match=match):
        CraneModel(load_parameters('lab', overrides=override))


@pytest.mark.parametrize('call, match', [
    (lambda m: m.forward_dynamics(Q0, np.zeros(3), np.zeros(2), 0.0), r'u must have shape'),
    (lambda m: m.forward_dynamics(Q0, np.zeros(3), np.zeros(3), -1.0), 'load_mass_kg'),
    (lambda m: m.coriolis_matrix(Q0, [0.0, np.inf, 0.0]), 'dq must be finite'),
    (lambda m: m.set_gravity_vector([0.0, 0.0]), 'gravity_vector must have shape'),
])
def test_bad_arguments_rejected(call, match):
    with pytest.raises(ValueError, match=match):
        call(CraneModel(load_parameters('lab')))


# ----------------------------------------------------------------------------- parameters
def _strings_that_look_like_numbers(value, path=''):
    if isinstance(value, dict):
        return [p for k, v in value.items()
                for p in _strings_that_look_like_numbers(v, '%s/%s' % (path, k))]
    if isinstance(value, list):
        return [p for i, v in enumerate(value)
                for p in _strings_that_look_like_numbers(v, '%s[%d]' % (path, i))]
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return []
        return [path]
    return []


@pytest.mark.parametrize('preset', ['lab', 'thesis'])
def test_no_parameter_is_a_number_read_as_a_string(preset):
    """YAML 1.1 reads ``2.0e5`` (no exponent sign) as a string; crane.yaml writes ``2.0e+5``."""
    assert _strings_that_look_like_numbers(load_parameters(preset)) == []
    assert _strings_that_look_like_numbers({'a': [1.0, '2.0e5']}) == ['/a[1]']


def test_parameter_file_with_a_base_preset_and_overrides(tmp_path):
    path = tmp_path / 'my_crane.yaml'
    path.write_text('base_preset: thesis\nwinch:\n  reel_mass_kg: 1.5\n')
    params = load_parameters(str(path))
    thesis = load_parameters('thesis')
    assert params['preset'] == 'thesis' and params['source_file'] == str(path)
    assert params['winch']['reel_mass_kg'] == 1.5 != thesis['winch']['reel_mass_kg']
    assert params['crane'] == thesis['crane']
    assert params['winch']['wire_length_m'] == thesis['winch']['wire_length_m']
    with pytest.raises(ValueError, match='existing YAML file'):
        load_parameters(str(tmp_path / 'missing.yaml'))


def test_forward_dynamics_fast_and_checked_paths_agree(model):
    """Arrays take the hot path, lists and tuples the checked one: same numbers, same checks."""
    q, dq, u = np.radians([10.0, 45.0, -45.0]), np.array([0.1, 0.2, -0.3]), np.array(
        [1.0, 1700.0, 820.0])
    fast = model.forward_dynamics(q, dq, u, 16.0)
    np.testing.assert_array_equal(model.forward_dynamics(list(q), tuple(dq), list(u), 16), fast)
    np.testing.assert_array_equal(fast, model.forward_dynamics_scalar(
        *q.tolist(), *dq.tolist(), *u.tolist(), 16.0))
    for bad, match in ((np.zeros((3, 3)), 'shape'), (np.zeros((3, 1)), 'shape'),
                       (np.array([0.0, np.nan, 0.0]), 'finite')):
        with pytest.raises(ValueError, match='q must .*' + match):
            model.forward_dynamics(bad, dq, u, 16.0)
    with pytest.raises(ValueError, match='u must be finite'):
        model.forward_dynamics(q, dq, np.array([0.0, np.inf, 0.0]), 16.0)
    with pytest.raises(ValueError, match='load_mass_kg'):
        model.forward_dynamics(q, dq, u, np.nan)
