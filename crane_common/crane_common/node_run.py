"""How a crane lab node runs: rclpy start-up, the spin loop, signals, start-up errors.

:func:`run_node` / :func:`start_node` call :func:`init_rclpy` (the lab transport, rclpy
without its own signal handlers; Ctrl-C and SIGTERM set :class:`StopRequest`) and spin a
single-threaded executor; a start-up error is one line on stderr
(:class:`StartupError`, ``CRANE_DEBUG=1`` adds the traceback).  :class:`NodeTime` is the
node clock that never goes back.  rclpy is imported inside the functions.
"""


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

    The executor is :func:`make_executor`'s, spun in a ``spin_once(0.1)`` loop (a node with
    a ``spin_step(executor)`` method, the lockstep plant, runs that per step instead); a
    stop signal ends the loop between callbacks (:class:`StopRequest`).  A start-up
    error ends the process with one line (:func:`start_node`).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    stop, node = start_node(node_factory, args)
    try:
        executor = make_executor()
        executor.add_node(node)
        # a node with its own wait per step (the lockstep plant) defines spin_step
        step = getattr(node, 'spin_step', None)
        while rclpy.ok() and not stop.requested:
            if step is None:
                executor.spin_once(timeout_sec=0.1)
            else:
                step(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
