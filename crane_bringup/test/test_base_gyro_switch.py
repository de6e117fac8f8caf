"""The one base-gyro switch: ``crane up --base-gyro``, ``base_gyro:=true``, the container.

Each sets the plant's ``base_gyro`` (simulation only) and the driver's
``channels.base_gyro`` together (crane_bringup.graph.BASE_GYRO_PARAMETERS); the
behaviour it switches on is tested over ROS in crane_control/test/test_base_joint_over_ros.py.
"""

from crane_bringup import cli
from crane_bringup.container import graph_specs
from crane_bringup.graph import base_gyro_parameters, load_graph
import pytest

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


@pytest.mark.parametrize('launch_file', ['sim.launch.py', 'hardware.launch.py'])
def test_launch_argument_base_gyro(fake_launch, launch_file):
    simulation = launch_file == 'sim.launch.py'
    for value in ('true', 'false'):
        nodes = {n.kwargs['name']: n.kwargs['parameters'][-1]
                 for n in fake_launch(launch_file, base_gyro=value)}
        expected = base_gyro_parameters(value == 'true', simulation)
        for name, overrides in nodes.items():
            for key, want in expected.get(name, {}).items():
                assert overrides[key] == want
            assert 'base_gyro' not in overrides or name in expected
            assert 'channels.base_gyro' not in overrides or name in expected
    composed = fake_launch(launch_file, base_gyro='true', composed='true')
    assert '--base-gyro' in composed[0].kwargs['arguments']
