"""The lab's node graph, read from ``config/nodes.yaml`` (one source of truth).

Both the ROS launch files (``launch/*.launch.py``) and the plain-machine
launcher (``crane up``) build their node list from :func:`load_graph`, so they
cannot drift apart.
"""

import os

import yaml

PRESETS = ('lab', 'thesis')


def share_directory():
    """Return crane_bringup's share directory (installed), or the source tree's package dir."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory('crane_bringup')
    except Exception:  # noqa: BLE001 - not on an ament index (plain source tree)
        return os.path.normpath(os.path.join(os.path.dirname(__file__), '..'))


class NodeEntry:
    """One node of the graph and how to start it."""

    def __init__(self, entry, config_dir):
        self.name = entry['name']
        self.package = entry['package']
        self.executable = entry['executable']
        self.plugin = entry.get('plugin')  # 'module:Class' of the node (container.py)
        self.config = entry.get('config')
        self.model = bool(entry.get('model', False))
        self.simulation_only = bool(entry.get('simulation_only', False))
        self.optional = bool(entry.get('optional', False))
        self._config_dir = config_dir

    def parameter_files(self, preset):
        """Return the parameter files for ``preset``, in the order they are applied."""
        files = []
        if self.config:
            files.append(os.path.join(self._config_dir, self.config))
        preset_file = os.path.join(self._config_dir, 'presets', '%s.yaml' % preset)
        if os.path.isfile(preset_file):
            files.append(preset_file)
        return files

    def parameter_overrides(self, preset, use_sim_time, extra=None):
        """Return the ``name -> value`` parameters set on the command line."""
        values = {}
        if self.model:
            values['preset'] = preset
        if use_sim_time and not self.simulation_only:
            values['use_sim_time'] = True
        if self.simulation_only and use_sim_time:
            values['lockstep'] = True
        values.update(extra or {})
        return values

    def __repr__(self):
        """Return a readable form."""
        return 'NodeEntry(%s/%s as %s)' % (self.package, self.executable, self.name)


FEEDBACKS = ('estimator', 'true_state')
"""What the position controller closes its loop on: the estimator's joint_states, or the
plant's ground truth sim/joint_states (simulation only)."""

TRUE_STATE_REMAPS = {'position_controller': {'joint_states': 'sim/joint_states'}}
"""The remapping that gives the position controller the plant's true state."""


class Graph:
    """The node list and namespace of the lab, and each preset's default feedback."""

    def __init__(self, namespace, nodes, config_dir, feedback=None):
        self.namespace = namespace
        self.nodes = nodes
        self.config_dir = config_dir
        self.feedback = dict(feedback or {})
        for preset, value in self.feedback.items():
            if value not in FEEDBACKS:
                raise ValueError('nodes.yaml feedback of %s must be one of %s, got %r'
                                 % (preset, FEEDBACKS, value))

    def feedback_remaps(self, preset, simulation=True, feedback=None):
        """Return ``(feedback, remaps)`` for a lab started with ``preset``.

        ``feedback`` None: the preset's default from nodes.yaml (estimator if it names
        none); without the plant (the hardware) always the estimator.  ``remaps``:
        ``{node: {from: to}}`` for :func:`ros_arguments`.
        :raises ValueError: true-state feedback without the plant, or an unknown value.
        """
        if feedback is None:
            feedback = self.feedback.get(preset, 'estimator') if simulation else 'estimator'
        if feedback not in FEEDBACKS:
            raise ValueError('feedback must be one of %s, got %r' % (FEEDBACKS, feedback))
        if feedback == 'true_state' and not simulation:
            raise ValueError('true-state feedback needs the simulated plant (sim/joint_states)'
                             '; on the hardware the position controller uses the estimator')
        remaps = {name: dict(m) for name, m in TRUE_STATE_REMAPS.items()} \
            if feedback == 'true_state' else {}
        return feedback, remaps

    def select(self, simulation=True, skip=()):
        """Return the nodes to start: all, or all but the plant (``simulation=False``)."""
        return [node for node in self.nodes
                if (simulation or not node.simulation_only) and node.name not in skip]


def load_graph(path=None):
    """Read ``nodes.yaml`` (default: the installed one) into a :class:`Graph`."""
    config_dir = os.path.join(share_directory(), 'config')
    path = path or os.path.join(config_dir, 'nodes.yaml')
    with open(path) as stream:
        data = yaml.safe_load(stream)
    nodes = [NodeEntry(entry, os.path.dirname(os.path.abspath(path)))
             for entry in data['nodes']]
    return Graph(data.get('namespace', '/crane'), nodes, config_dir, data.get('feedback'))


def format_parameter(value):
    """Return ``value`` as the YAML text of a ``-p name:=value`` argument."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(format_parameter(v) for v in value) + ']'
    return str(value)


def ros_arguments(node, namespace, preset, use_sim_time, extra=None, remaps=None):
    """Return the ``--ros-args`` list that starts ``node`` as the launch files do.

    :param extra: parameters set after the files (``name -> value``).
    :param remaps: topic remappings ``from -> to`` (e.g. true-state feedback).
    """
    args = ['--ros-args', '-r', '__node:=%s' % node.name, '-r', '__ns:=%s' % namespace]
    for source, target in (remaps or {}).items():
        args += ['-r', '%s:=%s' % (source, target)]
    for path in node.parameter_files(preset):
        args += ['--params-file', path]
    for name, value in node.parameter_overrides(preset, use_sim_time, extra).items():
        args += ['-p', '%s:=%s' % (name, format_parameter(value))]
    return args
