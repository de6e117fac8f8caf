"""Fixtures of the crane_bringup tests: the launch files evaluated without ROS launch."""

import os
import runpy
import sys
import types

from crane_bringup.graph import share_directory
import pytest

LAUNCH_DIR = os.path.join(share_directory(), 'launch')


class _Recorder:
    """Stand-in for launch / launch_ros classes: records its arguments."""

    def __init__(self, *args, **kwargs):
        self.args = args
        self.kwargs = kwargs


@pytest.fixture
def fake_launch(monkeypatch):
    """Return :func:`launch_actions` with minimal `launch` / `launch_ros` modules installed.

    Those packages are not on PyPI; the stand-ins record the arguments of the launch
    files' actions.
    """
    launch = types.ModuleType('launch')
    launch.LaunchDescription = _Recorder
    actions = types.ModuleType('launch.actions')
    actions.DeclareLaunchArgument = _Recorder
    actions.OpaqueFunction = _Recorder
    substitutions = types.ModuleType('launch.substitutions')

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context[self.name]

    substitutions.LaunchConfiguration = LaunchConfiguration
    launch_ros = types.ModuleType('launch_ros')
    ros_actions = types.ModuleType('launch_ros.actions')
    ros_actions.Node = _Recorder
    for name, module in [('launch', launch), ('launch.actions', actions),
                         ('launch.substitutions', substitutions), ('launch_ros', launch_ros),
                         ('launch_ros.actions', ros_actions)]:
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.delitem(sys.modules, 'lab_launch_common', raising=False)
    return launch_actions


def launch_actions(launch_file, **values):
    """Evaluate ``launch_file`` (fake launch modules) with ``values``; return its actions.

    Every declared argument not in ``values`` has its declared default, as in ros2 launch.
    """
    module = runpy.run_path(os.path.join(LAUNCH_DIR, launch_file))
    description = module['generate_launch_description']()
    context = {action.args[0]: action.kwargs['default_value']
               for action in description.args[0] if action.args}
    context.update(values)
    opaque = [a for a in description.args[0] if 'function' in a.kwargs][0]
    return opaque.kwargs['function'](context, *opaque.kwargs['args'])
