"""Shared body of sim.launch.py and hardware.launch.py (not a launch file itself).

Builds the launch description from crane_bringup's config/nodes.yaml through
crane_bringup.graph, the same source `crane up` reads.
"""

from crane_bringup.graph import load_graph, PRESETS
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context, simulation):
    # namespace:= moves every node (their topic names are relative); raises on a bad name
    graph = load_graph(namespace=LaunchConfiguration('namespace').perform(context) or None)
    load_text = LaunchConfiguration('load_mass').perform(context).strip()
    base_gyro = LaunchConfiguration('base_gyro').perform(context).lower() in ('true', '1')
    # load_mass:= sets the plant's true load and every controller's assumption at once;
    # base_gyro:=true fits the base gyro in the plant and wires it in the driver at once
    switches = graph.switch_parameters(load_text or None, base_gyro, simulation)
    preset = LaunchConfiguration('preset').perform(context)
    if preset not in PRESETS:
        raise RuntimeError('preset must be one of %s, got %r' % (PRESETS, preset))
    lockstep = LaunchConfiguration('lockstep').perform(context).lower() in ('true', '1')
    composed = LaunchConfiguration('composed').perform(context).lower() in ('true', '1')
    feedback = LaunchConfiguration('feedback').perform(context) or None
    # the preset's default feedback (nodes.yaml), or the argument; raises on a bad value
    feedback, remaps = graph.feedback_remaps(preset, simulation, feedback)
    if composed:
        # one process hosts every node with the arguments below (crane_bringup.container);
        # no name / namespace here: those would remap every node of the process
        arguments = ['--preset', preset, '--feedback', feedback,
                     '--namespace', graph.namespace] \
            + (['--load', load_text] if load_text else []) \
            + (['--base-gyro'] if base_gyro else []) \
            + (['--lockstep'] if lockstep and simulation else []) \
            + ([] if simulation else ['--hardware'])
        return [Node(package='crane_bringup', executable='container', arguments=arguments,
                     output='screen', emulate_tty=True)]
    actions = []
    for entry in graph.select(simulation=simulation):
        parameters = entry.parameter_files(preset)
        parameters.append(entry.parameter_overrides(preset, lockstep and simulation,
                                                    switches.get(entry.name)))
        actions.append(Node(package=entry.package, executable=entry.executable,
                            name=entry.name, namespace=graph.namespace,
                            parameters=parameters,
                            remappings=list(remaps.get(entry.name, {}).items()),
                            output='screen', emulate_tty=True))
    return actions


def generate(simulation):
    """Return the LaunchDescription of the lab, with or without the plant."""
    return LaunchDescription([
        DeclareLaunchArgument('preset', default_value='lab',
                              description='physical parameter preset: lab | thesis'),
        DeclareLaunchArgument('lockstep', default_value='false',
                              description='simulation only: lockstep sim time (/clock)'),
        DeclareLaunchArgument('composed', default_value='false',
                              description='host every node in one process (container)'),
        DeclareLaunchArgument('feedback', default_value='',
                              description="the position controller's feedback: estimator | "
                                          "true_state (simulation only); default: the "
                                          "preset's (nodes.yaml)"),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node and topic, e.g. /crane_a '
                                          '(two labs in one domain); default: nodes.yaml\'s '
                                          '/crane'),
        DeclareLaunchArgument('base_gyro', default_value='false',
                              description='fit the base gyro the thesis planned (Sec. 5.1.3) '
                                          'in the plant and the driver: the base is then '
                                          'controlled in closed loop'),
        DeclareLaunchArgument('load_mass', default_value='',
                              description='load on the wire [kg], 0..200: the plant\'s true '
                                          'load and the assumption of every controller (on '
                                          'the hardware: the controllers\'); default: the '
                                          "preset's (lab 0, thesis 16)"),
        OpaqueFunction(function=_nodes, args=[simulation]),
    ])
