"""The node graph (config/nodes.yaml) is the one source of launch files and `crane up`."""

import os
import runpy

from crane_bringup.graph import load_graph, ros_arguments, share_directory
from crane_bringup.launcher import executable_path
import pytest

LAUNCH_DIR = os.path.join(share_directory(), 'launch')


def test_every_executable_of_the_graph_is_installed():
    graph = load_graph()
    assert graph.nodes, 'nodes.yaml lists no node'
    for node in graph.nodes:
        path = executable_path(node.package, node.executable)
        assert os.access(path, os.X_OK), path
        for params_file in node.parameter_files('lab') + node.parameter_files('thesis'):
            assert os.path.isfile(params_file), params_file


def test_every_node_of_the_graph_names_its_class_for_the_container():
    """``plugin`` is the class ``ros2 run`` starts, so a composed lab runs the same nodes."""
    from rclpy.node import Node

    from crane_bringup.container import graph_specs, load_plugin
    graph = load_graph()
    executables = {}
    for node in graph.nodes:
        node_class = load_plugin(node.plugin)
        assert issubclass(node_class, Node), node.plugin
        # the executable's module defines (or imports) the same class
        module = node.plugin.split(':')[0]
        assert node_class.__module__ == module, node.plugin
        executables[node.name] = node.executable
    specs = graph_specs(graph, 'thesis', lockstep=True, skip=('teleop',),
                        extra_parameters={'plant': {'seed': 3}})
    by_name = {name: args for name, _, args in specs}
    assert 'teleop' not in by_name and set(by_name) == set(executables) - {'teleop'}
    plant = [n for n in graph.nodes if n.name == 'plant'][0]
    # exactly the arguments the node's own process gets
    assert by_name['plant'] == ros_arguments(plant, graph.namespace, 'thesis', True,
                                             {'seed': 3})


@pytest.mark.parametrize('plugin, message', [
    ('crane_sim.plant_node', "not of the form 'module:Class'"),
    ('crane_sim.no_such_module:Plant', 'cannot import'),
    ('crane_sim.plant_node:NoSuchNode', 'has no NoSuchNode'),
])
def test_a_bad_plugin_is_named_with_the_reason(plugin, message):
    from crane_bringup.container import load_plugin
    with pytest.raises(ValueError, match=message):
        load_plugin(plugin)


def test_hardware_graph_leaves_only_the_plant_out():
    graph = load_graph()
    sim = [n.name for n in graph.select(simulation=True)]
    hardware = [n.name for n in graph.select(simulation=False)]
    assert 'plant' in sim and 'plant' not in hardware
    assert sorted(set(sim) - set(hardware)) == ['plant']


def test_command_line_carries_namespace_preset_and_lockstep():
    graph = load_graph()
    plant = [n for n in graph.nodes if n.name == 'plant'][0]
    args = ros_arguments(plant, graph.namespace, 'thesis', True)
    assert args[:5] == ['--ros-args', '-r', '__node:=plant', '-r', '__ns:=/crane']
    assert 'preset:=thesis' in args and 'lockstep:=true' in args


@pytest.mark.parametrize('launch_file, simulation', [
    ('sim.launch.py', True), ('hardware.launch.py', False)])
def test_launch_files_start_the_graph_nodes(fake_launch, launch_file, simulation):
    """One Node action per graph node, with its files and overrides."""
    nodes = fake_launch(launch_file, preset='thesis', lockstep='true')
    expected = load_graph().select(simulation=simulation)
    assert [n.kwargs['name'] for n in nodes] == [e.name for e in expected]
    for node, entry in zip(nodes, expected):
        assert node.kwargs['package'] == entry.package
        assert node.kwargs['executable'] == entry.executable
        assert node.kwargs['namespace'] == '/crane'
        overrides = node.kwargs['parameters'][-1]
        if entry.model:
            assert overrides['preset'] == 'thesis'
        # the thesis preset's feedback is the true state, in simulation only
        truth = simulation and entry.name == 'position_controller'
        assert node.kwargs['remappings'] == (
            [('joint_states', 'sim/joint_states')] if truth else [])


@pytest.mark.parametrize('launch_file, simulation', [
    ('sim.launch.py', True), ('hardware.launch.py', False)])
def test_launch_files_composed_start_one_container(fake_launch, launch_file, simulation):
    """composed:=true: one container process with the preset, lockstep and hardware flags."""
    from crane_bringup.container import _parser
    module = runpy.run_path(os.path.join(LAUNCH_DIR, launch_file))
    description = module['generate_launch_description']()
    declared = [a.args[0] for a in description.args[0] if a.args]
    assert 'composed' in declared
    actions = fake_launch(launch_file, preset='thesis', lockstep='true', composed='true')
    assert len(actions) == 1
    container = actions[0].kwargs
    assert (container['package'], container['executable']) == ('crane_bringup', 'container')
    assert 'name' not in container and 'namespace' not in container
    options = _parser().parse_args(container['arguments'])
    assert options.preset == 'thesis'
    assert options.lockstep is simulation and options.hardware is not simulation
    assert options.feedback == ('true_state' if simulation else 'estimator')


def test_each_preset_has_its_feedback_and_the_hardware_the_estimator():
    """nodes.yaml: lab on the estimator, thesis on the plant's true state (its gains)."""
    graph = load_graph()
    assert graph.feedback_remaps('lab') == ('estimator', {})
    truth = {'position_controller': {'joint_states': 'sim/joint_states'}}
    assert graph.feedback_remaps('thesis') == ('true_state', truth)
    assert graph.feedback_remaps('thesis', simulation=False) == ('estimator', {})
    assert graph.feedback_remaps('lab', feedback='true_state') == ('true_state', truth)
    assert graph.feedback_remaps('thesis', feedback='estimator') == ('estimator', {})
    with pytest.raises(ValueError, match='needs the simulated plant'):
        graph.feedback_remaps('lab', simulation=False, feedback='true_state')
    with pytest.raises(ValueError, match='must be one of'):
        graph.feedback_remaps('lab', feedback='kalman')


def test_crane_nodes_shows_the_feedback_remap(capsys):
    from crane_bringup import cli
    assert cli.main(['nodes', '--preset', 'thesis']) == 0
    lines = capsys.readouterr().out.splitlines()
    controller = [line for line in lines if line.startswith('position_controller:')][0]
    assert '-r joint_states:=sim/joint_states' in controller
    assert not any('sim/joint_states' in line for line in lines if line != controller)
    assert cli.main(['nodes', '--preset', 'thesis', '--hardware']) == 0
    assert 'sim/joint_states' not in capsys.readouterr().out
    assert cli.main(['nodes', '--hardware', '--feedback', 'true_state']) == 2
    assert 'needs the simulated plant' in capsys.readouterr().err


@pytest.mark.parametrize('spec, code, message', [
    ('not json', 2, '--spec is not'),
    ('[["plant", "crane_sim.plant_node:NoSuchNode", []]]', 1,
     'node plant (crane_sim.plant_node:NoSuchNode) failed to start'),
    ('[["plant", "crane_sim.plant_node:PlantNode", ["--ros-args", "-p", "frequency:=-5.0"]]]',
     1, 'node plant (crane_sim.plant_node:PlantNode) failed to start'),
])
def test_container_names_the_node_that_cannot_start(spec, code, message):
    """A bad spec or a node that refuses its parameters: a clear line and an exit code."""
    import subprocess

    from crane_bringup.domains import DomainLease, ros_environment
    lease = DomainLease()
    try:
        result = subprocess.run([executable_path('crane_bringup', 'container'), '--spec', spec],
                                env=ros_environment(lease.domain_id), capture_output=True,
                                text=True, timeout=60, start_new_session=True)
    finally:
        lease.release()
    assert result.returncode == code, result.stdout + result.stderr
    assert message in result.stderr, result.stderr


def test_crane_up_says_what_the_controller_runs_on_and_warns_for_thesis_on_the_estimator():
    from crane_bringup import cli
    graph = load_graph()
    _, truth = graph.feedback_remaps('thesis')
    assert 'true state' in cli.feedback_lines('thesis', truth)[0]
    _, hardware = graph.feedback_remaps('thesis', simulation=False)
    assert 'WARNING' in cli.feedback_lines('thesis', hardware)[0]
    assert cli.feedback_lines('lab', graph.feedback_remaps('lab')[1]) == []


LOADED = ('plant', 'position_controller', 'winch_controller')
"""The nodes with a load_mass parameter: the plant's true load, the controllers' assumed."""


@pytest.mark.parametrize('launch_file, simulation', [
    ('sim.launch.py', True), ('hardware.launch.py', False)])
def test_launch_files_declare_load_mass_and_namespace(fake_launch, launch_file, simulation):
    module = runpy.run_path(os.path.join(LAUNCH_DIR, launch_file))
    declared = [a.args[0] for a in module['generate_launch_description']().args[0] if a.args]
    assert 'load_mass' in declared and 'namespace' in declared


@pytest.mark.parametrize('launch_file, simulation', [
    ('sim.launch.py', True), ('hardware.launch.py', False)])
def test_launch_load_mass_sets_the_true_load_and_every_assumption(
        fake_launch, launch_file, simulation):
    """load_mass:=6.5: the plant (simulation) and both controllers get 6.5 kg, last."""
    nodes = fake_launch(launch_file, load_mass='6.5')
    got = {n.kwargs['name']: n.kwargs['parameters'][-1].get('load_mass') for n in nodes}
    expected = {name: (6.5 if name in LOADED else None) for name in got}
    assert got == expected
    assert ('plant' in got) is simulation
    # without the argument no node is given one: each keeps its preset default
    nodes = fake_launch(launch_file)
    assert not any('load_mass' in n.kwargs['parameters'][-1] for n in nodes)


@pytest.mark.parametrize('launch_file, simulation', [
    ('sim.launch.py', True), ('hardware.launch.py', False)])
def test_launch_namespace_moves_every_node(fake_launch, launch_file, simulation):
    nodes = fake_launch(launch_file, namespace='crane_a')
    assert nodes and all(n.kwargs['namespace'] == '/crane_a' for n in nodes)
    nodes = fake_launch(launch_file, namespace='/ship/crane_b')
    assert all(n.kwargs['namespace'] == '/ship/crane_b' for n in nodes)


@pytest.mark.parametrize('values, message', [
    (dict(namespace='1crane'), 'namespace must be a ROS namespace'),
    (dict(namespace='/crane a'), 'namespace must be a ROS namespace'),
    (dict(load_mass='heavy'), 'load mass must be a number'),
    (dict(load_mass='-1'), r'load mass must be in \[0, 200\]'),
    (dict(load_mass='nan'), r'load mass must be in \[0, 200\]'),
])
def test_launch_rejects_a_bad_namespace_or_load(fake_launch, values, message):
    with pytest.raises(ValueError, match=message):
        fake_launch('sim.launch.py', **values)


@pytest.mark.parametrize('launch_file, simulation', [
    ('sim.launch.py', True), ('hardware.launch.py', False)])
def test_launch_composed_passes_load_and_namespace_to_the_container(
        fake_launch, launch_file, simulation):
    """The container's own graph branch gives the same nodes the same load and namespace."""
    from crane_bringup.container import _parser, graph_specs
    actions = fake_launch(launch_file, composed='true', load_mass='16',
                          namespace='/crane_b')
    options = _parser().parse_args(actions[0].kwargs['arguments'])
    assert options.namespace == '/crane_b' and float(options.load) == 16.0
    graph = load_graph(namespace=options.namespace)
    specs = graph_specs(graph, options.preset, simulation=not options.hardware,
                        extra_parameters=graph.load_mass_parameters(options.load,
                                                                    not options.hardware))
    for name, _, args in specs:
        assert '__ns:=/crane_b' in args
        assert ('load_mass:=16.0' in args) is (name in LOADED), (name, args)


def test_namespace_names_are_checked_and_made_absolute():
    from crane_bringup.graph import check_namespace
    assert check_namespace('crane_a') == '/crane_a'
    assert check_namespace('/ship/crane_b/') == '/ship/crane_b'
    for bad in ('', '/', '1crane', 'crane a', '/a//b', '~/crane', 'crane-a'):
        with pytest.raises(ValueError, match='namespace must be a ROS namespace'):
            check_namespace(bad)
    assert load_graph(namespace='crane_b').namespace == '/crane_b'
    assert load_graph().namespace == '/crane'


def test_replay_namespace_moves_each_chosen_topic_under_it():
    from crane_bringup.replay import DEFAULT_TOPICS, namespace_remap
    chosen = ['/crane/io/adc', '/crane/io/winch', '/crane/io/digital']
    assert namespace_remap(chosen, DEFAULT_TOPICS, 'crane_b') == {
        '/crane/io/adc': '/crane_b/io/adc', '/crane/io/winch': '/crane_b/io/winch',
        '/crane/io/digital': '/crane_b/io/digital'}
    assert namespace_remap(['/crane/sim/joint_states'], ['sim/joint_states'], '/b') == {
        '/crane/sim/joint_states': '/b/sim/joint_states'}
    assert namespace_remap(chosen, DEFAULT_TOPICS, None) == {}
