"""ROS 2 plumbing shared by every crane lab node: QoS profiles and validated parameters.

This is the one module of ``crane_description`` that imports rclpy (lazily,
inside the functions); the model modules stay ROS-free.

Parameters are declared from :class:`ParameterSpec` entries.  Each gets a
``ParameterDescriptor`` with its description, unit and range; an on-set
callback rejects wrong types, NaN/Inf, values outside the range and whatever the
spec's own ``check`` refuses, with a reason (the old value stays); a post-set
callback hands the accepted values to the node (``on_change``), so nodes never
validate and commit in the same place (ros2/demos ``set_parameters_callback``).
"""

import array
import math

#: Project-wide QoS (DESIGN.md).  Sensor streams are RELIABLE, depth 5, so that
#: lockstep simulation never loses a sample; a BEST_EFFORT subscriber (rqt,
#: PlotJuggler with sensor-data QoS) still matches a RELIABLE publisher.
SENSOR_DEPTH = 5


def sensor_qos():
    """Return the QoS of the sensor / io streams (RELIABLE, KEEP_LAST 5, VOLATILE)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=SENSOR_DEPTH, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def command_qos():
    """Return the QoS of command topics (RELIABLE, KEEP_LAST 1)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def command_publisher_qos():
    """Return the QoS of command *publishers*: :func:`publisher_qos`.

    Subscribers keep ``command_qos()`` (depth 1: the newest command counts).  A writer
    history of 1 dropped commands that a slower reader - a recorder - had not yet
    acknowledged, so recordings had holes.
    """
    return publisher_qos()


#: Writer history of every stream and command publisher: a slow reader (a recorder in
#: a fast lockstep run) must not lose samples the writer already dropped.
PUBLISHER_DEPTH = 50


def publisher_qos():
    """Return the QoS of stream / command *publishers* (RELIABLE, KEEP_LAST 50).

    Compatible with every subscriber profile here; subscribers keep their own depth
    (5 for streams, 1 for commands).
    """
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=PUBLISHER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def latched_qos():
    """Return the QoS of latched state such as ``estop`` (RELIABLE, TRANSIENT_LOCAL, 1)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


PRESETS = ('lab', 'thesis')


def check_preset(value):
    """Return why ``value`` is no model preset, or None (ERRATA.md: 'lab' or 'thesis')."""
    if value not in PRESETS:
        return "preset must be 'lab' or 'thesis', got %r" % (value,)
    return None


def check_parameter_file(value):
    """Return why ``value`` is no existing crane-parameter YAML ('' = none), or None."""
    import os
    if value and not os.path.isfile(value):
        return 'crane_parameters file %r does not exist' % (value,)
    return None


class ParameterSpec:
    """Declaration of one node parameter.

    :param name: parameter name (dots allowed for groups, e.g. ``gains.p1``).
    :param default: default value; its Python type fixes the ROS type
        (float, int, bool, str, or a list of one of them).
    :param description: meaning, ending with the unit in brackets, e.g. ``'... [s]'``.
    :param low, high: inclusive range for numbers (each element of a list).
    :param check: optional ``check(value) -> str or None``: a reason to reject.
    :param length: required list length (None = any).
    :param read_only: cannot change after start-up.
    """

    def __init__(self, name, default, description, low=None, high=None, check=None,
                 length=None, read_only=False):
        self.name = name
        self.default = default
        self.description = description
        self.low = low
        self.high = high
        self.check = check
        self.length = length
        self.read_only = read_only

    def validate(self, value):
        """Return None if ``value`` is acceptable, else the reason it is not."""
        # rclpy hands array parameters over as list or array.array
        is_array = isinstance(value, (list, tuple, array.array))
        values = list(value) if is_array else [value]
        if self.length is not None and is_array and len(values) != self.length:
            return '%s needs %d elements, got %d' % (self.name, self.length, len(values))
        for element in values:
            if isinstance(element, bool) or not isinstance(element, (int, float)):
                continue
            if not math.isfinite(element):
                return '%s must be finite, got %r' % (self.name, element)
            if self.low is not None and element < self.low:
                return '%s must be >= %g, got %r' % (self.name, self.low, element)
            if self.high is not None and element > self.high:
                return '%s must be <= %g, got %r' % (self.name, self.high, element)
        if self.check is not None:
            return self.check(value)
        return None


def _descriptor(spec):
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                    ParameterDescriptor)
    descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    scalar = spec.default[0] if isinstance(spec.default, (list, tuple)) and spec.default \
        else spec.default
    if spec.low is not None and spec.high is not None and not isinstance(scalar, bool):
        if isinstance(scalar, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
        elif isinstance(scalar, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return descriptor


def declare_parameters(node, specs, on_change=None, check_all=None):
    """Declare ``specs`` on ``node`` and install validation; return dict name -> value.

    :param on_change: ``on_change(changed: dict)`` called after a set succeeded.
    :param check_all: optional ``check_all(proposed: dict of all values) -> reason or
        None`` for constraints between parameters (the proposal merges the request
        into the current values).
    Values given at start-up (``--params-file``, ``-p``) are validated too; an invalid
    start-up value raises ValueError naming the parameter and the reason.
    """
    from rcl_interfaces.msg import SetParametersResult
    by_name = {spec.name: spec for spec in specs}
    values = {}
    for spec in specs:
        param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        value = param.value
        if isinstance(spec.default, float) and isinstance(value, int):
            value = float(value)
        if isinstance(value, array.array):
            value = list(value)
        reason = spec.validate(value)
        if reason is not None:
            raise ValueError('invalid start-up value of parameter %s: %s' % (spec.name, reason))
        values[spec.name] = value
    if check_all is not None:
        reason = check_all(dict(values))
        if reason is not None:
            raise ValueError('invalid start-up parameters: %s' % reason)

    def validate(params):
        proposed = {}
        for param in params:
            spec = by_name.get(param.name)
            if spec is None:
                continue
            value = param.value
            reason = spec.validate(value)
            if reason is not None:
                node.get_logger().warn('rejected parameter %s=%r: %s' % (
                    param.name, value, reason))
                return SetParametersResult(successful=False, reason=reason)
            proposed[param.name] = value
        if check_all is not None and proposed:
            merged = dict(values)
            merged.update(proposed)
            reason = check_all(merged)
            if reason is not None:
                node.get_logger().warn('rejected parameters %s: %s' % (sorted(proposed), reason))
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def commit(params):
        changed = {}
        for param in params:
            if param.name in by_name:
                value = param.value
                if isinstance(by_name[param.name].default, float) and isinstance(value, int):
                    value = float(value)
                if isinstance(value, array.array):
                    value = list(value)
                values[param.name] = value
                changed[param.name] = value
        if changed and on_change is not None:
            on_change(changed)

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(commit)
    return values


def stamp_to_seconds(stamp):
    """Return a builtin_interfaces/Time as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_ns_to_seconds(stamp_ns):
    """Return :func:`stamp_to_seconds` of the Time of ``stamp_ns`` (integer ns), same float.

    For code that runs a node's core without messages (the in-process lab): the core then
    gets the very sample time the node computes from the stamp.
    """
    sec, nanosec = divmod(stamp_ns, 1000000000)
    return sec + nanosec * 1e-9


def all_finite(values):
    """Return True if every element of ``values`` is a finite number."""
    return all(math.isfinite(v) for v in values)


EXECUTOR_ENV = 'CRANE_EXECUTOR'
"""Environment variable choosing the node executor: ``events`` (default) or ``single``."""

PROFILE_ENV = 'CRANE_PROFILE_DIR'
"""Environment variable: a directory; every node then runs under cProfile (bench/)."""


class NodeProfiler:
    """cProfile of a node process while ``CRANE_PROFILE_DIR`` is set, else a no-op.

    ``start()`` before the spin loop, ``stop(name)`` after it writes
    ``$CRANE_PROFILE_DIR/<name>-<pid>.prof`` (read with ``python -m pstats``).
    """

    def __init__(self):
        import os
        self.directory = os.environ.get(PROFILE_ENV) or None
        self._profile = None

    def start(self):
        """Start profiling (no-op without ``CRANE_PROFILE_DIR``)."""
        if self.directory is not None:
            import cProfile
            self._profile = cProfile.Profile()
            self._profile.enable()

    def stop(self, name):
        """Stop profiling and write the statistics file."""
        if self._profile is None:
            return
        import os
        self._profile.disable()
        os.makedirs(self.directory, exist_ok=True)
        self._profile.dump_stats(os.path.join(self.directory, '%s-%d.prof' % (
            name, os.getpid())))
        self._profile = None


class StopRequest:
    """Ctrl-C / SIGTERM set :attr:`requested`; spin loops check it between callbacks.

    The signal neither raises KeyboardInterrupt nor shuts rclpy down inside a running
    callback: a KeyboardInterrupt raised in a callback of the PyPI build's
    EventsExecutor hits that executor's broken error path ("RuntimeError: Unable to
    convert call argument '0' to Python object", rclpy #1641 / #1718) and a shutdown
    from the handler makes the callback's next publish fail ("publisher's context is
    invalid"); both exited nodes with code 1 on a normal stop (`crane up`, CI).
    """

    def __init__(self):
        """Install the SIGINT and SIGTERM handlers."""
        import signal
        self.requested = False
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)

    def _on_signal(self, *_):
        self.requested = True


def make_executor():
    """Return a node's executor: rclpy's EventsExecutor, or SingleThreadedExecutor.

    The EventsExecutor costs 3-5x less CPU per callback (bench/); its ``spin()``
    without a timeout hangs in the PyPI build (ROS_ON_PYPI.md), so the nodes always run
    ``spin_once(timeout)`` loops.  ``CRANE_EXECUTOR=single`` selects the
    SingleThreadedExecutor (for comparisons).
    """
    import os
    if os.environ.get(EXECUTOR_ENV, 'events') == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def init_rclpy(args=None):
    """``rclpy.init`` without rclpy's signal handlers; return a :class:`StopRequest`."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return StopRequest()


def run_node(node_factory, args=None):
    """Create the node and spin it until Ctrl-C / SIGTERM; shut down cleanly.

    The executor is :func:`make_executor`'s, spun in a ``spin_once(timeout)`` loop; a
    stop signal ends the loop between callbacks (:class:`StopRequest`).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    stop = init_rclpy(args)
    node = None
    profiler = NodeProfiler()
    try:
        node = node_factory()
        profiler.start()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not stop.requested:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            profiler.stop(node.get_name())
            node.destroy_node()
        rclpy.try_shutdown()
