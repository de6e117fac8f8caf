"""The lab's node graph, read from ``config/nodes.yaml`` (one source of truth).

Both the ROS launch files (``launch/*.launch.py``) and the plain-machine
launcher (``crane up``) build their node list from :func:`load_graph`, so they
cannot drift apart.
"""

import math
import os
import re

import yaml

PRESETS = ('lab', 'thesis')

MAX_LOAD_MASS_KG = 200.0
"""Largest ``load_mass`` the nodes accept [kg] (their parameter range)."""

_NAMESPACE_TOKEN = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')


def check_namespace(text):
    """Return ``text`` as an absolute ROS namespace (``crane_a`` -> ``/crane_a``).

    The lab's node and topic names are relative, so every one of them moves with it.
    :raises ValueError: not a valid ROS namespace (tokens of letters, digits and ``_``,
        not starting with a digit, separated by ``/``; ``~`` and ``{}`` are not allowed).
    """
    text = str(text).strip()
    tokens = text.strip('/').split('/')
    if not text.strip('/') or '//' in text or not all(_NAMESPACE_TOKEN.match(t) for t in tokens):
        raise ValueError('namespace must be a ROS namespace such as /crane or /crane_a '
                         '(letters, digits, _ and /; a token does not start with a '
                         'digit), got %r' % (text,))
    return '/' + '/'.join(tokens)


def check_load_mass(value):
    """Return ``value`` [kg] as a float in [0, :data:`MAX_LOAD_MASS_KG`].

    :raises ValueError: not a number, not finite, or out of range.
    """
    try:
        mass = float(value)
    except (TypeError, ValueError):
        raise ValueError('load mass must be a number of kg, got %r' % (value,)) from None
    if not (math.isfinite(mass) and 0.0 <= mass <= MAX_LOAD_MASS_KG):
        raise ValueError('load mass must be in [0, %g] kg, got %r' % (MAX_LOAD_MASS_KG, value))
    return mass


def share_directory():
    """Return crane_bringup's share directory (installed), or the source tree's package dir."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory('crane_bringup')
    except Exception:  # noqa: BLE001 - not on an ament index (plain source tree)
        return os.path.normpath(os.path.join(os.path.dirname(__file__), '..'))


class NodeEntry:
    """One node of the graph and how to start it."""

    def __init__(self, entry):
        self.name = entry['name']
        self.package = entry['package']
        self.executable = entry['executable']
        self.plugin = entry.get('plugin')  # 'module:Class' of the node (container.py)
        self.model = bool(entry.get('model', False))
        self.simulation_only = bool(entry.get('simulation_only', False))
        self.optional = bool(entry.get('optional', False))
        # the node has a `load_mass` parameter: the true load (plant) or the assumed one
        self.load_mass = bool(entry.get('load_mass', False))

    def parameter_files(self, preset):
        """Return the parameter files for ``preset``, in the order they are applied.

        The node's schema holds its lab defaults; a preset's overrides are
        ``<node>_<preset>.yaml`` next to the schema in the node's package
        (:func:`crane_common.parameter_schema.preset_file`).
        """
        from crane_common.parameter_schema import preset_file
        path = preset_file(self.package, self.name, preset)
        return [path] if path else []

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

BASE_GYRO_PARAMETERS = {'plant': {'base_gyro': True},
                        'sensor_driver': {'channels.base_gyro': 'gyro_base'}}
"""The base gyro the thesis planned (Sec. 5.1.3), switched on as one: the plant emulates it
on io/adc channel gyro_base, the driver wires that channel to imu/base.  The estimator
publishes base_joint whenever imu/base reports, and the position controller then controls
the base in closed loop (crane_control README, "Joints without feedback")."""


def base_gyro_parameters(base_gyro, simulation=True):
    """Return ``{node: {parameter: value}}`` of the base gyro switch (``{}`` when off)."""
    if not base_gyro:
        return {}
    return {node: dict(values) for node, values in BASE_GYRO_PARAMETERS.items()
            if simulation or node != 'plant'}


class Graph:
    """The node list and namespace of the lab, and each preset's default feedback."""

    def __init__(self, namespace, nodes, feedback=None):
        self.namespace = namespace
        self.nodes = nodes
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

    def load_mass_parameters(self, load_mass_kg, simulation=True):
        """Return ``{node: {'load_mass': kg}}`` for every node with a load (nodes.yaml).

        One value for the plant's true load and each controller's assumption (None: {},
        every node keeps its preset default, which agree).
        """
        if load_mass_kg is None:
            return {}
        mass = check_load_mass(load_mass_kg)
        return {node.name: {'load_mass': mass} for node in self.select(simulation)
                if node.load_mass}

    def switch_parameters(self, load_mass_kg=None, base_gyro=False, simulation=True):
        """Return ``{node: {parameter: value}}`` of the lab-wide switches, merged.

        ``load_mass:=`` / ``--load`` (:meth:`load_mass_parameters`) and ``base_gyro:=`` /
        ``--base-gyro`` (:func:`base_gyro_parameters`): what the launch files, ``crane up``,
        ``crane nodes`` and the container set on top of each node's parameter files.
        """
        return merge_parameters(self.load_mass_parameters(load_mass_kg, simulation),
                                base_gyro_parameters(base_gyro, simulation))

    def preset_files(self, name, preset):
        """Return the parameter files bringup gives node ``name`` for ``preset``."""
        [entry] = [e for e in self.nodes if e.name == name]
        return entry.parameter_files(preset)

    def select(self, simulation=True, skip=()):
        """Return the nodes to start: all, or all but the plant (``simulation=False``)."""
        return [node for node in self.nodes
                if (simulation or not node.simulation_only) and node.name not in skip]


def merge_parameters(*layers):
    """Return the ``{node: {parameter: value}}`` dicts of ``layers`` merged, later ones win."""
    merged = {}
    for layer in layers:
        for node, values in (layer or {}).items():
            merged[node] = dict(merged.get(node, {}), **values)
    return merged


def load_graph(path=None, namespace=None):
    """Read ``nodes.yaml`` (default: the installed one) into a :class:`Graph`.

    ``namespace``: the lab's namespace instead of the file's (:func:`check_namespace`).
    """
    path = path or os.path.join(share_directory(), 'config', 'nodes.yaml')
    with open(path) as stream:
        data = yaml.safe_load(stream)
    nodes = [NodeEntry(entry) for entry in data['nodes']]
    namespace = check_namespace(namespace or data.get('namespace', '/crane'))
    return Graph(namespace, nodes, data.get('feedback'))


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
