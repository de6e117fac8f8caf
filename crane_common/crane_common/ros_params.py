"""ROS 2 plumbing shared by every crane lab node: QoS profiles and validated parameters.

It imports rclpy lazily, inside the functions, so importing it costs nothing until a
node uses it.

Parameters are declared from :class:`ParameterSpec` entries.  Each gets a
``ParameterDescriptor`` with its description, unit and range; an on-set
callback rejects wrong types, NaN/Inf, values outside the range and whatever the
spec's own ``check`` refuses, with a reason (the old value stays); a post-set
callback hands the accepted values to the node (``on_change``), so nodes never
validate and commit in the same place (ros2/demos ``set_parameters_callback``).
"""

import math

# the nodes not yet on a schema declare ParameterSpec lists
from crane_common.parameter_specs import (check_parameter_file, check_preset,  # noqa: F401
                                          declare_parameter_specs, ParameterSpec)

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


def estop_subscription_qos():
    """Return the QoS profiles of :func:`subscribe_estop`'s subscriptions (depth 1 each).

    DDS matches a reader only with writers that offer at least what it asks: a
    TRANSIENT_LOCAL reader only TRANSIENT_LOCAL writers, a RELIABLE reader only RELIABLE
    writers.  So:

    * RELIABLE, TRANSIENT_LOCAL: the project's latched writers (teleop, the scenario
      runner, the fault lab); a node started later gets their last value;
    * RELIABLE, VOLATILE: every RELIABLE writer, e.g. ``ros2 topic pub`` (VOLATILE);
    * BEST_EFFORT, VOLATILE: every writer, BEST_EFFORT ones included.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return [QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
                       durability=durability)
            for reliability, durability in (
                (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
                (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
                (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE))]


class EstopSampleOrder:
    """The rule of :func:`subscribe_estop` that passes each estop sample on once, in order.

    A sample is passed on only if its writer's source timestamp (integer ns, rclpy's
    ``MessageInfo['source_timestamp']``) is later than that of every sample passed on
    before: "the most recently published estop wins" (DDS's BY_SOURCE_TIMESTAMP
    destination order).  Equal stamps are copies of one sample that came over another
    subscription (the writer stamps a sample once, every reader gets that stamp), an
    older stamp is a sample overtaken by a newer one (a late copy of ``true`` after a
    ``false``, a late ``false`` after a newer ``true``): both are dropped, so a stale
    copy never undoes a newer value.  A sample without a source timestamp (0: an RMW
    that does not give one) is passed on as it comes.

    Writers on different machines need synchronised clocks (chrony / NTP, as every
    multi-machine ROS setup): a sample stamped earlier than the newest one passed on is
    dropped, so a writer whose clock is behind by ``d`` is not heard for ``d`` after
    another writer's sample (each such drop is counted in :attr:`stale` and logged).
    """

    def __init__(self):
        """Start with nothing passed on."""
        self.newest_ns = None     # source stamp of the newest sample passed on [ns]
        self.passed = 0           # samples passed on
        self.copies = 0           # dropped: the same stamp as one passed on
        self.stale = 0            # dropped: older than the newest passed on

    def take(self, source_ns):
        """Return ``'new'`` (pass it on), ``'copy'`` or ``'stale'`` for a sample stamp [ns]."""
        source_ns = int(source_ns)
        if source_ns <= 0:
            self.passed += 1
            return 'new'
        if self.newest_ns is not None and source_ns <= self.newest_ns:
            if source_ns == self.newest_ns:
                self.copies += 1
                return 'copy'
            self.stale += 1
            return 'stale'
        self.newest_ns = source_ns
        self.passed += 1
        return 'new'


class _WithMessageInfo:
    """A subscription callback that gets ``(msg, info)`` from both of rclpy's executors.

    rclpy hands the MessageInfo (a dict) to a callback whose signature takes two
    arguments.  The SingleThreadedExecutor then calls ``callback(msg, info)``, the
    EventsExecutor of rclpy 7.1.6 ``callback((msg, info))`` (one tuple: a plain
    two-argument function raised ``SystemError: null argument to internal routine``
    there).  The signature says two arguments, the call takes either form.
    """

    def __init__(self, function):
        import inspect
        self._function = function
        positional = inspect.Parameter.POSITIONAL_ONLY
        self.__signature__ = inspect.Signature([inspect.Parameter('msg', positional),
                                                inspect.Parameter('info', positional)])

    def __call__(self, *args):
        if len(args) == 1:
            args = tuple(args[0])
        return self._function(*args)


class EstopSubscription:
    """The subscriptions of :func:`subscribe_estop` and their :class:`EstopSampleOrder`."""

    def __init__(self, node, callback, topic='estop'):
        """Create one subscription per profile of :func:`estop_subscription_qos`."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        from std_msgs.msg import Bool
        self._node = node
        self._callback = callback
        self.order = EstopSampleOrder()
        on_sample = _WithMessageInfo(self._on_sample)
        # each writer is incompatible with some of the three readers by design: no WARN
        # "offering incompatible QoS" for that (rclpy's default incompatible_qos handler)
        self.subscriptions = [
            node.create_subscription(
                Bool, topic, on_sample, qos,
                event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._ignore))
            for qos in estop_subscription_qos()]

    @staticmethod
    def _ignore(_event):
        return None

    def _on_sample(self, msg, info):
        verdict = self.order.take(info.get('source_timestamp', 0) if info else 0)
        if verdict == 'new':
            self._callback(msg)
        elif verdict == 'stale':
            self._node.get_logger().warn(
                'estop: dropped a %s published %.6f s before the newest estop sample '
                '(delivered late; from another machine: its clock may be behind, '
                'synchronise the clocks)'
                % ('true' if msg.data else 'false',
                   (self.order.newest_ns - info['source_timestamp']) * 1e-9),
                throttle_duration_sec=5.0)

    def publisher_count(self):
        """Return the number of writers matched, summed over the subscriptions."""
        return sum(sub.get_publisher_count() for sub in self.subscriptions)


def subscribe_estop(node, callback, topic='estop'):
    """Subscribe ``node`` to ``estop`` (std_msgs/Bool) so that every writer reaches it.

    Every estop writer matches, whatever its QoS: RELIABLE or BEST_EFFORT, VOLATILE or
    TRANSIENT_LOCAL (:func:`estop_subscription_qos`: three subscriptions, depth 1); a
    latched (TRANSIENT_LOCAL) value published before the node started reaches it at
    start.  A sample matched by more than one subscription arrives once per
    subscription; ``callback(msg)`` gets each sample once, and never one older than a
    sample it already got (:class:`EstopSampleOrder`: the newest source timestamp wins).
    Returns the :class:`EstopSubscription` (keep it; ``.order`` has the counts).
    """
    return EstopSubscription(node, callback, topic)


def _descriptor(param):
    """Return the ``ParameterDescriptor`` of a schema :class:`Parameter`.

    The range is the one a set accepts (``ros2 param describe`` tells the truth); a rule
    a range cannot show (an exclusive or one-sided bound, a list length, a choice, a
    custom check) is the descriptor's ``additional_constraints``, as
    generate_parameter_library writes it.
    """
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                    ParameterDescriptor)
    low, high, text = param.numeric_range()
    descriptor = ParameterDescriptor(description=param.description, read_only=param.read_only,
                                     additional_constraints=text)
    if low is not None and high is not None:
        if param.element_type is float:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=low, to_value=high, step=0.0)]
        else:
            descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
    return descriptor


def _startup_value(node, param):
    """Declare ``param`` on ``node``; return its start-up value (StartupError if invalid)."""
    from rclpy.exceptions import ParameterException
    fix = ('give a valid value with -p %s:=VALUE or in the --params-file (ros2 param '
           'describe %s %s shows its type and range)' % (
               param.name, node.get_fully_qualified_name(), param.name))
    try:
        declared = node.declare_parameter(param.name, param.default, _descriptor(param))
        value = param.coerce(declared.value)
    except (ParameterException, ValueError) as error:
        raise StartupError('invalid start-up value of parameter %s: %s' % (
            param.name, error.args[0] if error.args else error), fix) from None
    reason = param.validate(value)
    if reason is not None:
        raise StartupError('invalid start-up value of parameter %s: %s' % (
            param.name, reason), fix)
    return value


def declare_parameters(node, schema, on_change=None, check_all=None):
    """Declare every parameter of ``schema`` on ``node``; return its :class:`Params`.

    :param schema: the node's :class:`crane_common.parameter_schema.Schema`.
    :param on_change: ``on_change(changed: dict)`` called after a set succeeded.
    :param check_all: optional ``check_all(proposed) -> reason or None`` for rules between
        parameters (the package's ``validators`` module); ``proposed`` is a
        :class:`Params` of the current values merged with the request.
    Values given at start-up (``--params-file``, ``-p``) are validated too; an invalid
    start-up value raises :class:`StartupError` (a ValueError) naming the parameter, the
    reason and the fix.  A set is validated (type, NaN/Inf, the schema's validation,
    ``check_all``) before it is accepted; a refused set keeps the old values and gives
    the reason.  The schema's parameters are kept in ``node.crane_parameter_specs``.
    """
    from rcl_interfaces.msg import SetParametersResult
    from crane_common.parameter_schema import Params
    if not hasattr(schema, 'parameters'):   # a ParameterSpec list (crane_common.parameter_specs)
        return declare_parameter_specs(node, schema, on_change, check_all)
    by_name = schema.by_name
    if getattr(node, 'crane_parameter_specs', None) is None:
        node.crane_parameter_specs = {}
    node.crane_parameter_specs.update(by_name)
    values = {param.name: _startup_value(node, param) for param in schema.parameters}
    params = Params(values)
    if check_all is not None:
        reason = check_all(Params(dict(values)))
        if reason is not None:
            raise StartupError('invalid start-up parameters: %s' % reason,
                               'correct the values (-p NAME:=VALUE or the --params-file) or '
                               'the file named')

    def refuse(what, reason):
        node.get_logger().warn('rejected parameter %s: %s' % (what, reason))
        return SetParametersResult(successful=False, reason=reason)

    def validate(requested):
        proposed = {}
        for request in requested:
            param = by_name.get(request.name)
            if param is None:
                continue
            try:
                value = param.coerce(request.value)
            except ValueError as error:
                return refuse('%s=%r' % (request.name, request.value), str(error))
            reason = param.validate(value)
            if reason is not None:
                return refuse('%s=%r' % (request.name, value), reason)
            proposed[request.name] = value
        if check_all is not None and proposed:
            merged = dict(values)
            merged.update(proposed)
            reason = check_all(Params(merged))
            if reason is not None:
                return refuse(', '.join(sorted(proposed)), reason)
        return SetParametersResult(successful=True)

    def commit(accepted):
        changed = {request.name: by_name[request.name].coerce(request.value)
                   for request in accepted if request.name in by_name}
        params.update(changed)
        if changed and on_change is not None:
            on_change(changed)

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(commit)
    return params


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


def stamp_to_ns(stamp):
    """Return a builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1000000000 + stamp.nanosec


class NodeTime:
    """A node's clock for timeouts that never goes back (:class:`~.stamps.MonotonicTime`).

    Registers a jump callback on the node clock (rclpy ``Clock.create_jump_callback``
    with a ``JumpThreshold`` for any backward jump): under ``use_sim_time`` a ``/clock``
    that jumps back (its publisher started again) is absorbed, so ages and timeouts on
    the node clock run on; a jump back by more than ``tolerance_s`` is logged once and
    counted as ``clock_jumps_back`` in the node's diagnostics (``node.diagnostics``).

    :param node: the rclpy node.
    :param tolerance_s: jumps back by more than this are logged and counted [s].
    """

    def __init__(self, node, tolerance_s=None):
        from crane_common.stamps import DEFAULT_RESTART_TOLERANCE_S, MonotonicTime
        from rclpy.clock import JumpThreshold
        from rclpy.duration import Duration
        self._node = node
        self._clock = node.get_clock()
        self.time = MonotonicTime(DEFAULT_RESTART_TOLERANCE_S if tolerance_s is None
                                  else tolerance_s)
        self._handle = self._clock.create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False), post_callback=self._on_jump)

    def _on_jump(self, jump):
        delta_s = jump.delta.nanoseconds * 1e-9
        jumps = self.time.jumps
        self.time.jumped(delta_s)
        if self.time.jumps != jumps:
            diagnostics = getattr(self._node, 'diagnostics', None)
            if diagnostics is not None:
                diagnostics.count('clock_jumps_back')
            self._node.get_logger().warn(
                'node clock jumped back by %.3f s (/clock restarted): timeouts on the node '
                'clock run on from the new time' % -delta_s)

    def now_s(self):
        """Return the node time [s]: the node clock plus every backward jump absorbed."""
        return self.time.now_s(self._clock.now().nanoseconds * 1e-9)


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
    """Return a node's executor: rclpy's EventsExecutor.

    It costs 3-5x less CPU per callback than the SingleThreadedExecutor; its ``spin()``
    without a timeout hangs in the PyPI build (ROS_ON_PYPI.md), so the nodes always run
    ``spin_once(timeout)`` loops.
    """
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def init_rclpy(args=None):
    """``rclpy.init`` without rclpy's signal handlers; return a :class:`StopRequest`.

    The process first takes the lab's Fast DDS settings (:mod:`crane_common.
    dds_transport`: UDP only, so a participant that joins stalls no publisher).
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from crane_common.dds_transport import apply_lab_transport
    apply_lab_transport()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return StopRequest()


DEBUG_ENV = 'CRANE_DEBUG'
"""Environment variable: ``1`` = a start-up error also prints its Python traceback."""


class StartupError(ValueError):
    """A start-up error the user can fix: the message is the cause, :attr:`fix` the remedy."""

    def __init__(self, cause, fix):
        """Keep ``cause`` (the message) and ``fix`` (what to do about it)."""
        super().__init__(cause)
        self.fix = fix


def startup_error_parts(error):
    """Return ``(cause, fix)`` of a start-up error, each one line.

    A :class:`StartupError` (or any error with a ``fix``) brings its fix; a ValueError
    (a model that rejects its parameters) or an OSError points at the parameters,
    anything else (a bug) at :data:`DEBUG_ENV` for the traceback.
    """
    cause = ' '.join(str(error).split()) or type(error).__name__
    fix = getattr(error, 'fix', None)
    if fix is None:
        if isinstance(error, (ValueError, OSError)):
            fix = ('correct the parameters (ros2 param describe shows them) or the file named; '
                   '%s=1 shows where it failed' % DEBUG_ENV)
        else:
            cause = '%s: %s' % (type(error).__name__, cause)
            fix = 'an unexpected error: run it with %s=1 for the traceback and report it' % (
                DEBUG_ENV)
    return cause, ' '.join(str(fix).split())


def startup_error_line(who, error):
    """Return the one line ``<who>: start-up failed: <cause>; fix: <fix>`` of ``error``."""
    return '%s: start-up failed: %s; fix: %s' % ((who,) + startup_error_parts(error))


def node_label(args=None):
    """Return the name a node process goes by in errors: ``/ns/name`` from its arguments.

    Taken from ``-r __node:=`` / ``-r __ns:=`` (``args``, else ``sys.argv``), else the
    executable's name.
    """
    import os
    import sys
    argv = list(sys.argv if args is None else args)
    name, namespace = os.path.basename(argv[0]) if argv else 'node', ''
    for text in argv:
        if text.startswith('__node:=') or text.startswith('__name:='):
            name = text.split(':=', 1)[1]
        elif text.startswith('__ns:='):
            namespace = text.split(':=', 1)[1].rstrip('/')
    return '%s/%s' % (namespace, name) if namespace else name


def exit_on_startup_error(who, error, code=1):
    """Print :func:`startup_error_line` on stderr (the traceback too with CRANE_DEBUG=1), exit.

    Raises ``SystemExit(code)``; call it from an ``except`` block.
    """
    import os
    import sys
    if os.environ.get(DEBUG_ENV, '') not in ('', '0'):
        import traceback
        traceback.print_exc()
    print(startup_error_line(who, error), file=sys.stderr, flush=True)
    raise SystemExit(code)


#: What to do about arguments rcl refuses.
ROS_ARGUMENTS_FIX = ('correct the --ros-args: -p NAME:=VALUE, -r FROM:=TO, --params-file '
                     'FILE (an existing YAML file of NODE: ros__parameters: NAME: VALUE)')


def ros_arguments_error(error):
    """Return the :class:`StartupError` of ``error``, raised by rcl on bad ``--ros-args``.

    Its cause is rcl's message without the C source locations.
    """
    import re
    cause = re.sub(r',? at /\S+:\d+', '', ' '.join(str(error).split()))
    return StartupError('rcl refused the ROS arguments: %s' % cause, ROS_ARGUMENTS_FIX)


def _init_rclpy_or_explain(args):
    """Return :func:`init_rclpy` ``(args)``; raise :class:`StartupError` if rcl refuses them.

    rcl also logs the failure itself ("[ERROR] [rcl]: Failed to parse global arguments"),
    which would make a second line: what rcl writes to stderr during the call is held
    back and written out only if the call succeeds.
    """
    import os
    import sys
    import tempfile
    sys.stderr.flush()
    saved = os.dup(2)
    ok = False
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            stop = init_rclpy(args)
            ok = True
            return stop
        except Exception as error:  # noqa: B902 - rcl's RCLError, bad arguments
            raise ros_arguments_error(error) from None
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if ok:
                held.seek(0)
                text = held.read()
                if text:
                    os.write(2, text)


def start_node(node_factory, args=None):
    """Return ``(init_rclpy(args), node_factory())``; a start-up error exits with one line.

    An error while starting (rclpy's arguments, the node's parameters or files) shuts
    rclpy down and ends the process with exit code 1 and :func:`startup_error_line` on
    stderr, no traceback (:data:`DEBUG_ENV` adds it).
    """
    try:
        stop = _init_rclpy_or_explain(args)
        return stop, node_factory()
    except Exception as error:  # noqa: B902 - one line naming node, cause and fix
        import rclpy
        rclpy.try_shutdown()
        exit_on_startup_error(node_label(args), error)


def run_node(node_factory, args=None):
    """Create the node and spin it until Ctrl-C / SIGTERM; shut down cleanly.

    The executor is :func:`make_executor`'s, spun in a ``spin_once(timeout)`` loop; a
    stop signal ends the loop between callbacks (:class:`StopRequest`).  A start-up
    error ends the process with one line (:func:`start_node`).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    stop, node = start_node(node_factory, args)
    try:
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not stop.requested:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
