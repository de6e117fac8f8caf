"""The one base-gyro switch: ``crane up --base-gyro``, ``base_gyro:=true``, the container.

Each sets the plant's ``base_gyro`` (simulation only) and the driver's
``channels.base_gyro`` together (crane_bringup.graph.BASE_GYRO_PARAMETERS); the
behaviour it switches on is tested over ROS in crane_control/test/test_base_joint_over_ros.py.
"""

import os
import runpy
import sys
import types

from crane_bringup import cli
from crane_bringup.container import graph_specs
from crane_bringup.graph import base_gyro_parameters, load_graph, share_directory
import pytest

LAUNCH_DIR = os.path.join(share_directory(), 'launch')
SWITCHED = {'plant': {'base_gyro': True}, 'sensor_driver': {'channels.base_gyro': 'gyro_base'}}


def test_base_gyro_parameters():
    assert base_gyro_parameters(False) == {}
    assert base_gyro_parameters(True) == SWITCHED
    assert base_gyro_parameters(True, simulation=False) == {
        'sensor_driver': {'channels.base_gyro': 'gyro_base'}}


def test_crane_nodes_and_the_container_take_the_switch(capsys):
    assert cli.main(['nodes', '--base-gyro']) == 0
    lines = {line.split(':')[0]: line for line in capsys.readouterr().out.splitlines()}
    assert '-p base_gyro:=true' in lines['plant']
    assert '-p channels.base_gyro:=gyro_base' in lines['sensor_driver']
    assert 'base_gyro' not in lines['estimator'] + lines['position_controller']
    assert cli.main(['nodes']) == 0
    assert 'base_gyro' not in capsys.readouterr().out
    specs = {name: args for name, _, args in graph_specs(
        load_graph(), extra_parameters=base_gyro_parameters(True))}
    assert 'base_gyro:=true' in specs['plant']


class _Recorder:
    def __init__(self, *args, **kwargs):
        self.args = args
        self.kwargs = kwargs


@pytest.fixture
def fake_launch(monkeypatch):
    """Minimal `launch` / `launch_ros` stand-ins (not on PyPI) for the launch files."""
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
    ros_actions = types.ModuleType('launch_ros.actions')
    ros_actions.Node = _Recorder
    for name, module in [('launch', launch), ('launch.actions', actions),
                         ('launch.substitutions', substitutions),
                         ('launch_ros', types.ModuleType('launch_ros')),
                         ('launch_ros.actions', ros_actions)]:
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.delitem(sys.modules, 'lab_launch_common', raising=False)


def _launch_nodes(launch_file, **values):
    module = runpy.run_path(os.path.join(LAUNCH_DIR, launch_file))
    description = module['generate_launch_description']()
    context = {action.args[0]: action.kwargs['default_value']
               for action in description.args[0] if action.args}
    context.update(values)
    opaque = [a for a in description.args[0] if 'function' in a.kwargs][0]
    return opaque.kwargs['function'](context, *opaque.kwargs['args'])


@pytest.mark.parametrize('launch_file', ['sim.launch.py', 'hardware.launch.py'])
def test_launch_argument_base_gyro(fake_launch, launch_file):
    simulation = launch_file == 'sim.launch.py'
    for value in ('true', 'false'):
        nodes = {n.kwargs['name']: n.kwargs['parameters'][-1]
                 for n in _launch_nodes(launch_file, base_gyro=value)}
        expected = base_gyro_parameters(value == 'true', simulation)
        for name, overrides in nodes.items():
            for key, want in expected.get(name, {}).items():
                assert overrides[key] == want
            assert 'base_gyro' not in overrides or name in expected
            assert 'channels.base_gyro' not in overrides or name in expected
    composed = _launch_nodes(launch_file, base_gyro='true', composed='true')
    assert '--base-gyro' in composed[0].kwargs['arguments']
