"""Host several of the lab's nodes in one process (``crane up --composed``).

What a component container is to rclcpp nodes: every node keeps its name, namespace,
parameters, topics and services, so nothing outside can tell the difference, but all of
them are created from their classes (``plugin: module:Class`` in ``config/nodes.yaml``)
in one Python process and spun by one EventsExecutor.  Messages between them then take
Fast DDS's intra-process path (one participant per process) instead of a UDP hop, a
process wake-up and a copy each: the measured CPU and latency are in bench/README.md.

The price is the one of every container: the nodes share one thread and one GIL (a slow
callback delays the others; the lab's own work is about 1 ms per 10 ms period), a crash
takes every node of the process with it, and a node cannot be restarted alone
(``crane up --restart`` restarts the whole container).

Usage::

    ros2 run crane_bringup container [--preset lab|thesis] [--hardware] [--lockstep]
                                     [--load KG] [--namespace NS] [--skip NAME ...]
    crane up --composed              # the same, with crane up's log prefix and Ctrl-C

``--spec JSON`` (used by :class:`crane_bringup.launcher.Lab`) gives the nodes directly as
``[[name, plugin, [ros arguments...]], ...]``, the arguments being exactly the ones
``crane up`` gives the node's own process.
"""

import argparse
import gc
import importlib
import json
import sys

from crane_bringup.graph import FEEDBACKS, load_graph, PRESETS, ros_arguments


def load_plugin(plugin):
    """Return the node class named by ``'module:Class'``; ValueError says what is wrong."""
    module_name, _, class_name = str(plugin).partition(':')
    if not module_name or not class_name:
        raise ValueError("plugin %r is not of the form 'module:Class'" % (plugin,))
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError('plugin %s: cannot import %s (%s); is its package built and '
                         'sourced?' % (plugin, module_name, exc)) from None
    try:
        return getattr(module, class_name)
    except AttributeError:
        raise ValueError('plugin %s: module %s has no %s' % (
            plugin, module_name, class_name)) from None


def graph_specs(graph, preset='lab', simulation=True, lockstep=False, skip=(),
                extra_parameters=None, remaps=None):
    """Return ``[(name, plugin, ros_args)]`` for the nodes ``crane up`` would start."""
    extra_parameters = extra_parameters or {}
    remaps = remaps or {}
    specs = []
    for node in graph.select(simulation=simulation, skip=skip):
        if not node.plugin:
            raise ValueError('node %s has no plugin in nodes.yaml: it cannot be composed'
                             % node.name)
        specs.append((node.name, node.plugin, ros_arguments(
            node, graph.namespace, preset, lockstep, extra_parameters.get(node.name),
            remaps.get(node.name))))
    return specs


class Container:
    """The nodes of ``specs``, created in order in the current rclpy context."""

    def __init__(self, specs):
        """Create every node; if one fails, destroy the ones made and re-raise, naming it."""
        self.nodes = []
        for name, plugin, ros_args in specs:
            try:
                node_class = load_plugin(plugin)
                self.nodes.append(node_class(cli_args=list(ros_args)))
            except BaseException as exc:
                from crane_common.node_run import startup_error_parts
                self.destroy()
                raise RuntimeError('container: node %s (%s) failed to start: %s; fix: %s' % (
                    (name, plugin) + startup_error_parts(exc))) from exc
        # the plant in lockstep waits for its answers between callbacks (plant_node.main)
        self.lockstep_nodes = [node for node in self.nodes
                               if getattr(node, 'lockstep', False)
                               and hasattr(node, 'lockstep_poll')]

    def spin_timeout(self, default=0.1):
        """Return how long one ``spin_once`` may block [s]."""
        timeout = default
        for node in self.lockstep_nodes:
            timeout = min(timeout, node.lockstep_spin_timeout())
        return timeout

    def spin(self, executor, keep_going):
        """Spin every node on ``executor`` while ``keep_going()`` is True."""
        for node in self.nodes:
            executor.add_node(node)
        while keep_going():
            executor.spin_once(timeout_sec=self.spin_timeout())
            for node in self.lockstep_nodes:
                node.lockstep_poll()

    def destroy(self):
        """Destroy the nodes (reverse creation order)."""
        while self.nodes:
            self.nodes.pop().destroy_node()


def _parser():
    parser = argparse.ArgumentParser(
        prog='container', description='Run several crane lab nodes in one process (as a '
        'component container does): same names, parameters and topics as crane up.')
    parser.add_argument('--preset', choices=PRESETS, default='lab',
                        help='physical parameter preset (default lab)')
    parser.add_argument('--hardware', action='store_true',
                        help='leave the plant out (a hardware driver serves io/*)')
    parser.add_argument('--lockstep', action='store_true',
                        help='the plant in lockstep, every other node on /clock')
    parser.add_argument('--skip', nargs='*', default=[], metavar='NAME',
                        help='nodes of nodes.yaml to leave out')
    parser.add_argument('--graph', default=None, help='another nodes.yaml')
    parser.add_argument('--feedback', choices=FEEDBACKS, default=None,
                        help="the position controller's feedback (default: the preset's, "
                             'nodes.yaml)')
    parser.add_argument('--load', default=None, metavar='KG',
                        help="load on the wire [kg]: the plant's true load and every "
                             "controller's assumption (default: the preset's)")
    parser.add_argument('--namespace', default=None, metavar='NS',
                        help="namespace of every node (default: nodes.yaml's /crane)")
    parser.add_argument('--base-gyro', action='store_true',
                        help='fit the base gyro (plant) and wire it (sensor_driver)')
    parser.add_argument('--spec', default=None,
                        help='JSON [[name, plugin, [ros args]], ...] instead of the graph')
    return parser


def main(argv=None):
    """Create the nodes, spin them until Ctrl-C / SIGTERM, shut down cleanly."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.utilities import remove_ros_args

    from crane_common.node_run import make_executor, start_node

    argv = sys.argv if argv is None else argv
    try:
        plain_argv = remove_ros_args(argv)
    except Exception as exc:  # noqa: B902 - rcl refuses the --ros-args: one line, exit 1
        from crane_common.node_run import exit_on_startup_error, ros_arguments_error
        exit_on_startup_error('container', ros_arguments_error(exc))
    options = _parser().parse_args(plain_argv[1:])
    if options.spec is not None:
        try:
            specs = [(str(name), str(plugin), [str(a) for a in args])
                     for name, plugin, args in json.loads(options.spec)]
        except (ValueError, TypeError) as exc:
            print('container: --spec is not [[name, plugin, [args]], ...]: %s' % exc,
                  file=sys.stderr)
            return 2
    else:
        try:
            graph = load_graph(options.graph, namespace=options.namespace)
            _, remaps = graph.feedback_remaps(options.preset, not options.hardware,
                                              options.feedback)
            specs = graph_specs(graph, options.preset,
                                simulation=not options.hardware, lockstep=options.lockstep,
                                skip=options.skip, remaps=remaps,
                                extra_parameters=graph.switch_parameters(
                                    options.load, options.base_gyro, not options.hardware))
        except ValueError as exc:
            print('container: %s' % exc, file=sys.stderr)
            return 2
    # global ROS arguments (e.g. --log-level) apply to every node; per-node ones are in specs
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    # (rclpy only: the nodes come below; arguments rcl refuses end it with one line)
    stop, _ = start_node(lambda: None, [argv[0]] + ros_args)
    container = None
    code = 0
    try:
        container = Container(specs)
        # Everything made so far (modules, models, nodes) lives as long as the process:
        # out of the collector's sight, a full collection does not walk it (a gen-2
        # collection over all of it lasts longer than a control period)
        gc.collect()
        gc.freeze()
        executor = make_executor()
        container.spin(executor, lambda: rclpy.ok() and not stop.requested)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        print(str(exc), file=sys.stderr)
        code = 1
    finally:
        if container is not None:
            container.destroy()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
