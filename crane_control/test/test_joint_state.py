"""The checks of joint_states and reference messages (crane_control.joint_state)."""

import math

from crane_control.joint_state import reference_message_problem
import pytest

ARMS = ['lower_arm_joint', 'upper_arm_joint']


@pytest.mark.parametrize('fields', [
    (ARMS, [0.1, 0.2], [], []),                      # position-only target
    (ARMS, [0.1, 0.2], [0.0, 0.1], [0.0, 0.0]),      # stream sample
    (['base_joint'], [], [0.05], []),                # open-loop rate
])
def test_usable_references_pass(fields):
    assert reference_message_problem(*fields) is None


@pytest.mark.parametrize('fields, reason', [
    (([], [], [], []), 'no joint names'),
    ((ARMS * 2, [0.0] * 4, [], []), 'duplicate'),
    ((['base_joint'], [], [0.1], [0.1]), 'takes no acceleration'),
    ((ARMS, [0.1], [], []), '2 names but 1 positions'),
    ((ARMS, [0.1, 0.2], [0.0], []), '2 names but 1 velocities'),
    ((ARMS, [0.1, 0.2], [0.0, 0.0], [0.0]), '2 names but 1 accelerations'),
    ((ARMS, [0.1, 0.2], [], [0.0, 0.0]), 'without velocity'),
    ((['wrist_joint'], [0.1], [], []), 'unknown joint'),
    ((ARMS, [0.1, math.nan], [], []), 'non-finite'),
    ((ARMS, [0.1, 0.2], [math.inf, 0.0], []), 'non-finite'),
])
def test_unusable_references_say_why(fields, reason):
    assert reason in reference_message_problem(*fields)
