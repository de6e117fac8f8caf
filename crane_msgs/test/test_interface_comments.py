"""Every field and constant of every interface file is documented (unit and meaning).

A field counts as documented when a comment is on its line or in the comment block
directly above it (a block may document several fields in a row, e.g. ``z1`` and
``z2``); the file starts with a comment saying what it is and on which topic.
"""

import glob
import os

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
FILES = sorted(glob.glob(os.path.join(ROOT, 'msg', '*.msg'))
               + glob.glob(os.path.join(ROOT, 'action', '*.action')))


def undocumented_fields(lines):
    """Return the field lines without a comment on them or in the block above."""
    missing = []
    documented = False
    for line in lines:
        text = line.strip()
        if not text or text == '---':
            documented = False             # a blank line or section break ends a block
            continue
        if text.startswith('#'):
            documented = True
            continue
        if '#' not in text and not documented:
            missing.append(text)
    return missing


def test_every_interface_is_checked():
    names = {os.path.basename(path) for path in FILES}
    assert {'AdcFrame.msg', 'DigitalInputs.msg', 'WinchFeedback.msg', 'ActuatorCurrents.msg',
            'WinchCommand.msg', 'EstimatorState.msg', 'JointReference.msg',
            'ControllerStatus.msg', 'WinchStatus.msg', 'SoftLand.action'} <= names


@pytest.mark.parametrize('path', FILES, ids=os.path.basename)
def test_fields_are_documented(path):
    with open(path) as stream:
        lines = stream.read().splitlines()
    assert lines and lines[0].startswith('#'), 'no header comment'
    assert undocumented_fields(lines) == []


def test_the_check_finds_an_undocumented_field():
    assert undocumented_fields(['# what', '', 'float64 x', '# y [m]', 'float64 y']) == [
        'float64 x']
