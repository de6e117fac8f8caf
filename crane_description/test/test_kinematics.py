"""Tests of crane_description.kinematics against the Appendix A.1 formulas."""

import math

import numpy as np
import pytest

from crane_description import kinematics
from crane_description.crane_model import CraneModel
from crane_description.parameters import load_parameters

PRESETS = ('lab', 'thesis')


def _rz(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def a1_points(q, geom):
    """Positions of the A.1 code, transcribed literally (active R*, R0_i = R_i0^T)."""
    g = geom
    r0_1 = _rz(q[0]).T
    r0_2 = (_ry(q[1]) @ _rz(q[0])).T
    r0_3 = (_ry(q[2]) @ _ry(q[1]) @ _rz(q[0])).T
    r2 = r0_1 @ [0.0, 0.0, g['h']]
    r3 = r2 + r0_2 @ [g['L1'], 0.0, 0.0]
    return {
        'r2': r2, 'r3': r3,
        'tip': r3 + r0_3 @ [g['L2'], 0.0, 0.0],
        'cg2': r2 + r0_2 @ [g['k'], 0.0, 0.0],
        'cg3': r3 + r0_3 @ [g['n'], 0.0, 0.0],
        'a11': r0_1 @ [g['a'], 0.0, 0.0],
        'a12': r2 + r0_2 @ [g['b'], 0.0, -g['u']],
        'a21': r2 + r0_2 @ [g['w'], 0.0, -g['r']],
        'a22': r3 + r0_3 @ [g['c'], 0.0, -g['s']],
        'R0_2': r0_2, 'R0_3': r0_3,
    }


@pytest.fixture(params=PRESETS)
def model(request):
    return CraneModel(load_parameters(request.param))


def _random_q(rng, model, count):
    return rng.uniform(model.joint_lower_limits, model.joint_upper_limits, size=(count, 3))


def test_tip_matches_eq_3_21_and_code(model):
    rng = np.random.default_rng(1)
    g = model.geometry
    for q in _random_q(rng, model, 50):
        ref = a1_points(q, g)['tip']
        np.testing.assert_allclose(model.tip_position(q), ref, atol=1e-12)
        # Hand form of eq. 3.21 with ERRATA 6: [c1 x, -s1 x, z].
        x = g['L1'] * math.cos(q[1]) + g['L2'] * math.cos(q[1] + q[2])
        z = g['h'] + g['L1'] * math.sin(q[1]) + g['L2'] * math.sin(q[1] + q[2])
        np.testing.assert_allclose(ref, [math.cos(q[0]) * x, -math.sin(q[0]) * x, z], atol=1e-12)


def test_tip_at_q0_and_positive_q1_moves_towards_minus_y(model):
    q0 = np.radians([0.0, 45.0, -45.0])
    np.testing.assert_allclose(model.tip_position(q0),
                               [1.251 * math.sqrt(0.5) + 0.96, 0.0,
                                0.495 + 1.251 * math.sqrt(0.5)],
                               atol=1e-12)
    assert model.tip_position(q0 + [0.1, 0.0, 0.0])[1] < 0.0   # ERRATA 6
    assert model.tip_position(q0 + [0.0, 0.1, 0.0])[2] > model.tip_position(q0)[2]


def test_actuator_lengths_are_attachment_distances(model):
    rng = np.random.default_rng(2)
    for q in _random_q(rng, model, 30):
        ref = a1_points(q, model.geometry)
        np.testing.assert_allclose(
            model.actuator_lengths(q),
            [np.linalg.norm(ref['a12'] - ref['a11']), np.linalg.norm(ref['a22'] - ref['a21'])],
            atol=1e-12)


def test_actuator_angles_equal_eqs_3_1_3_2_inside_range(model):
    """ERRATA 13: the printed asin/acos forms are exact inside the joint range."""
    for q2 in np.linspace(model.joint_lower_limits[1], model.joint_upper_limits[1], 9):
        for q3 in np.linspace(model.joint_lower_limits[2], model.joint_upper_limits[2], 9):
            delta = model.actuator_angles([0.0, q2, q3])
            printed = kinematics.actuator_angles_thesis(q2, q3, model.geometry)
            np.testing.assert_allclose(delta, printed, atol=1e-12)


def test_actuator_direction_is_attachment_vector(model):
    q = np.radians([30.0, 60.0, -70.0])
    ref = a1_points(q, model.geometry)
    delta1, delta2 = model.actuator_angles(q)
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    for (low, high), delta in ((('a11', 'a12'), delta1), (('a21', 'a22'), delta2)):
        vec = ref[high] - ref[low]
        # F_a = R0_1 [cos d, 0, sin d] (A.1) is the unit vector along the actuator.
        direction = _rz(q[0]).T @ [math.cos(delta), 0.0, math.sin(delta)]
        np.testing.assert_allclose(direction, vec / np.linalg.norm(vec), atol=1e-12)
        assert abs(c1 * direction[1] + s1 * direction[0]) < 1e-12  # in the arm plane


def test_body_poses(model):
    rng = np.random.default_rng(3)
    for q in _random_q(rng, model, 10):
        ref = a1_points(q, model.geometry)
        poses = model.body_poses(q)
        for name, rot_key, com_key in (('lower_arm', 'R0_2', 'cg2'),
                                       ('upper_arm', 'R0_3', 'cg3')):
            rotation, com = poses[name]
            np.testing.assert_allclose(rotation, ref[rot_key], atol=1e-12)
            np.testing.assert_allclose(com, ref[com_key], atol=1e-12)
        for rotation, _ in poses.values():
            np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(rotation) == pytest.approx(1.0)
        # Upper-arm x axis points from joint 3 to the tip.
        along = ref['tip'] - ref['r3']
        np.testing.assert_allclose(poses['upper_arm'][0][:, 0], along / np.linalg.norm(along),
                                   atol=1e-12)


@pytest.mark.parametrize('bad, match', [([0.0, 1.0], r'q must have shape \(3,\)'),
                                        ([0.0, float('nan'), 0.0], 'q must be finite')])
def test_bad_q_rejected(model, bad, match):
    with pytest.raises(ValueError, match=match):
        model.tip_position(bad)
