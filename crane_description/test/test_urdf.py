"""Tests of the generated URDF (crane_description.urdf, urdf/crane.urdf)."""

import os
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from crane_description import urdf
from crane_description.crane_model import CraneModel
from crane_description.parameters import load_parameters

URDF_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'urdf', 'crane.urdf')


def _vector(text):
    return np.array([float(v) for v in text.split()])


def _axis_rotation(axis, angle):
    """Rodrigues rotation about a unit axis (active)."""
    axis = axis / np.linalg.norm(axis)
    skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * skew @ skew


@pytest.fixture(scope='module')
def robot():
    with open(URDF_PATH) as stream:
        return ElementTree.fromstring(stream.read())


def forward_kinematics(robot, positions):
    """Return {link: (R, p)} in base_link coordinates from joint origins and axes."""
    joints = {j.find('child').get('link'): j for j in robot.findall('joint')}
    poses = {'base_link': (np.eye(3), np.zeros(3))}

    def pose(link):
        if link not in poses:
            joint = joints[link]
            parent_rot, parent_pos = pose(joint.find('parent').get('link'))
            origin = joint.find('origin')
            assert _vector(origin.get('rpy')).tolist() == [0.0, 0.0, 0.0]
            rotation = parent_rot
            if joint.get('type') != 'fixed':
                axis = _vector(joint.find('axis').get('xyz'))
                rotation = parent_rot @ _axis_rotation(axis, positions[joint.get('name')])
            poses[link] = (rotation, parent_pos + parent_rot @ _vector(origin.get('xyz')))
        return poses[link]
    for link in joints:
        pose(link)
    return poses


def test_urdf_fk_equals_model(robot):
    model = CraneModel(load_parameters('lab'))
    rng = np.random.default_rng(4)
    for q in rng.uniform(model.joint_lower_limits, model.joint_upper_limits, size=(25, 3)):
        passive = model.actuator_joint_positions(q)
        positions = {'base_joint': q[0], 'lower_arm_joint': q[1], 'upper_arm_joint': q[2],
                     'lower_actuator_joint': passive[0], 'upper_actuator_joint': passive[1]}
        poses = forward_kinematics(robot, positions)
        np.testing.assert_allclose(poses['tip'][1], model.tip_position(q), atol=1e-9)
        body = model.body_poses(q)
        links = {link.get('name'): link for link in robot.findall('link')}
        for name in ('base_column', 'lower_arm', 'upper_arm', 'lower_actuator', 'upper_actuator'):
            rotation, position = poses[name]
            com_local = _vector(links[name].find('inertial/origin').get('xyz'))
            key = 'base' if name == 'base_column' else name
            np.testing.assert_allclose(rotation, body[key][0], atol=1e-9)
            np.testing.assert_allclose(position + rotation @ com_local, body[key][1], atol=1e-9)
        # The upper actuator's far end meets the upper arm attachment [c, 0, -s] (eq. 3.25).
        rot5, pos5 = poses['upper_actuator']
        far_end = pos5 + rot5 @ [model.actuator_lengths(q)[1], 0.0, 0.0]
        rot3, pos3 = poses['upper_arm']
        np.testing.assert_allclose(far_end, pos3 + rot3 @ [model.geometry['c'], 0.0,
                                                           -model.geometry['s']], atol=1e-9)


def test_urdf_joints_limits_and_masses(robot):
    model = CraneModel(load_parameters('lab'))
    joints = {j.get('name'): j for j in robot.findall('joint')}
    for i, name in enumerate(('base_joint', 'lower_arm_joint', 'upper_arm_joint')):
        assert joints[name].get('type') == 'revolute'
        limit = joints[name].find('limit')
        np.testing.assert_allclose([float(limit.get('lower')), float(limit.get('upper'))],
                                   [model.joint_lower_limits[i], model.joint_upper_limits[i]],
                                   atol=1e-9)
    np.testing.assert_allclose(np.degrees(float(joints['lower_arm_joint'].find('limit')
                                                .get('lower'))), 30.2)   # Table 4.3
    masses = [float(link.find('inertial/mass').get('value'))
              for link in robot.findall('link') if link.find('inertial') is not None]
    np.testing.assert_allclose(sorted(masses), sorted(model.masses))


def test_committed_urdf_is_regenerated(tmp_path):
    out = tmp_path / 'crane.urdf'
    assert urdf.main([str(out)]) == 0
    with open(URDF_PATH) as stream:
        assert out.read_text() == stream.read(), 'run python -m crane_description.urdf'
