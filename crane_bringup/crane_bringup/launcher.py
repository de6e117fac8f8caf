"""Start the lab's nodes as processes without ``ros2 launch`` (``crane up``).

Every node runs as its own process in its own process group, started from its
install prefix exactly as ``ros2 run`` would; its output is streamed with a
``[name]`` prefix; a node that dies is reported (and restarted on request);
:meth:`Lab.stop` stops every group (SIGINT, SIGTERM, SIGKILL) so that no
orphan is left.
"""

import faulthandler
import os
import signal
import subprocess
import sys
import threading
import time

from crane_bringup.graph import ros_arguments


def executable_path(package, executable):
    """Return ``<prefix>/lib/<package>/<executable>`` (what ``ros2 run`` starts)."""
    from ament_index_python.packages import get_package_prefix, PackageNotFoundError
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise FileNotFoundError(
            'package %s is not installed: run scripts/setup (or colcon build) and source '
            'env.sh / install/setup.bash' % package) from None
    path = os.path.join(prefix, 'lib', package, executable)
    if not os.access(path, os.X_OK):
        raise FileNotFoundError('%s has no executable %s (%s); rebuild the workspace' % (
            package, executable, path))
    return path


#: Longest wall time [s] the clean-up after a SIGTERM may take (:func:`exit_on_sigterm`):
#: then the process SIGKILLs the node process groups it started and exits.  A lab's stop
#: takes at most 9 s (:func:`stop_process_groups`: SIGINT 5 s, SIGTERM 2 s, SIGKILL 2 s).
SIGTERM_CLEANUP_S = 20.0

#: Process groups of the node processes this process started and has not stopped
#: (:func:`track_process_group`): what the SIGTERM watchdog kills when the clean-up
#: does not end.
_started_groups = set()
_watchdog = {}


def track_process_group(pgid):
    """Note that this process started the process group ``pgid`` (a node in its session).

    :func:`stop_process_groups` forgets it again; until then the SIGTERM watchdog of
    :func:`exit_on_sigterm` SIGKILLs it if the clean-up does not end.
    """
    _started_groups.add(pgid)


def kill_process_groups(pgids):
    """SIGKILL every process group of ``pgids`` (one that is gone is skipped); forget them.

    The last step of every stop: :func:`stop_process_groups`, the SIGTERM watchdog,
    ``cli.join_or_kill`` for the nodes of a stuck run process.
    """
    for pgid in pgids:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        _started_groups.discard(pgid)


def exit_on_sigterm(exception=SystemExit, cleanup_s=SIGTERM_CLEANUP_S):
    """Make SIGTERM raise ``exception`` in the main thread, so ``finally`` blocks run.

    Python's default SIGTERM action ends the process at once: a ``crane scenario``, a
    bench or a test run stopped by ``timeout``, a CI job limit or ``kill`` left its node
    processes running (they are in their own process groups, so no signal reaches them
    but the one their owner sends).  Raised instead, the owner stops them on its way
    out.  Later SIGTERMs are ignored: the clean-up runs to its end.  ``exception``:
    ``SystemExit`` (exit code 128 + 15) or ``KeyboardInterrupt`` (pytest then tears its
    fixtures down).

    An exception raised at an arbitrary point can leave a lock held (an ``__enter__``
    written in Python, such as ``multiprocessing``'s or ``threading.Condition``'s, is
    interrupted after it acquired), and native code can block for good (a DDS
    participant's deletion): the clean-up then never ends and, with SIGTERM ignored,
    neither does the process (a CI run's ``crane scenario`` with two loads did so once).
    So unless ``cleanup_s`` is None, the clean-up is bounded: a watchdog thread (started
    here, woken through a pipe: the handler takes no lock) prints the stack of every
    thread, SIGKILLs the process groups of :data:`_started_groups` after ``cleanup_s``
    [s] and exits with 128 + 15; if that thread cannot run (native code holding the
    GIL), ``faulthandler``'s own thread prints the stacks 5 s later and exits with 1.
    """
    if cleanup_s is not None and _watchdog.get('pid') != os.getpid():  # (a fork has none)
        read_fd, write_fd = os.pipe()
        _watchdog['pid'], _watchdog['pipe'] = os.getpid(), write_fd
        threading.Thread(target=_sigterm_watchdog, args=(read_fd,), name='sigterm-watchdog',
                         daemon=True).start()

    def handler(signum, _frame):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        code = 128 + signum
        if cleanup_s is not None:
            _watchdog['cleanup_s'], _watchdog['code'] = cleanup_s, code
            try:                     # (no stderr to write the stacks to: no fallback)
                faulthandler.dump_traceback_later(cleanup_s + 5.0, exit=True)
            except (AttributeError, ValueError, RuntimeError, OSError):
                pass
            try:
                os.write(_watchdog['pipe'], b'x')
            except OSError:
                pass
        if exception is SystemExit:
            raise SystemExit(code)
        raise exception()
    signal.signal(signal.SIGTERM, handler)


def _sigterm_watchdog(read_fd):
    """Wait for the SIGTERM handler's byte; after the clean-up time, end the process."""
    os.read(read_fd, 1)
    time.sleep(_watchdog['cleanup_s'])
    groups = sorted(_started_groups)
    try:
        os.write(2, ('[crane] the clean-up after SIGTERM did not end within %g s: SIGKILL to '
                     'its %d node process group(s) %s, exit code %d; its threads:\n' % (
                         _watchdog['cleanup_s'], len(groups), groups,
                         _watchdog['code'])).encode())
        faulthandler.dump_traceback(all_threads=True)
    except (OSError, ValueError):
        pass
    kill_process_groups(groups)
    os._exit(_watchdog['code'])


def child_process_groups(pid):
    """Return the process groups led by the children of ``pid`` (from /proc; Linux).

    The node processes a process started are its children, each leading its own group:
    a supervisor that has to SIGKILL a stuck process finds and stops them first (they
    would outlive it).  [] where there is no /proc.
    """
    groups = []
    try:
        entries = os.listdir('/proc')
    except OSError:
        return groups
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open('/proc/%s/stat' % entry) as stream:
                stat = stream.read()
        except OSError:
            continue
        # pid (comm) state ppid pgrp ...: comm may hold spaces and parentheses
        fields = stat[stat.rindex(')') + 2:].split()
        if int(fields[1]) == pid and int(fields[2]) == int(entry):
            groups.append(int(entry))
    return sorted(groups)


def stop_process_group(popen, pgid, timeout=5.0):
    """Stop the process group ``pgid`` led by ``popen``: SIGINT, SIGTERM, then SIGKILL.

    Waits ``timeout`` [s] after SIGINT and 2 s after SIGTERM for the leader; a final
    SIGKILL to the group takes children that outlived it.  Returns the exit code.
    """
    return stop_process_groups([(popen, pgid)], timeout)[0]


def stop_process_groups(groups, timeout=5.0):
    """Stop several process groups at once; return their exit codes (in order).

    ``groups``: ``(popen, pgid)`` pairs.  Every phase (SIGINT, then SIGTERM after
    ``timeout`` [s], then SIGKILL after 2 s more) signals every group whose leader still
    runs, and then waits for all of them, so the nodes of a lab stop together: one after
    the other, a plant outliving its controllers logged a command timeout, and the
    controllers outliving the plant would log stale joint_states.  A final SIGKILL to
    each group takes children that outlived their leader.
    """
    for signum, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0),
                         (signal.SIGKILL, 2.0)):
        running = [(popen, pgid) for popen, pgid in groups if popen.poll() is None]
        if not running:
            break
        for popen, pgid in running:
            try:
                os.killpg(pgid, signum)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        for popen, _ in running:
            try:
                popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    kill_process_groups([pgid for _, pgid in groups])
    return [popen.returncode for popen, _ in groups]


class LabProcess:
    """One node process with a log-streaming thread."""

    def __init__(self, node, argv, env, output, log_file=None):
        self.node = node
        self.argv = argv
        self.env = env
        self.output = output
        self.log_file = log_file
        self.restarts = 0
        self.popen = None
        self.start()

    def start(self):
        """(Re)start the process in a new process group; it ends when this process does."""
        if self.popen is not None and self.popen.poll() is not None:
            _started_groups.discard(self.popen.pid)
        from crane_bringup.supervision import popen   # ends with this process (SIGKILL too)
        self.popen = popen(
            self.argv, env=self.env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, start_new_session=True)
        track_process_group(self.popen.pid)   # its own session: its group id is its pid
        self.started = time.monotonic()
        thread = threading.Thread(target=self._stream, args=(self.popen,), daemon=True)
        thread.start()

    def _stream(self, popen):
        prefix = '[%s] ' % self.node.name
        for raw in iter(popen.stdout.readline, b''):
            line = prefix + raw.decode('utf-8', 'replace').rstrip('\n')
            if self.output is not None:
                self.output(line)
            if self.log_file is not None:
                self.log_file.write(line + '\n')
                self.log_file.flush()
        popen.stdout.close()

    @property
    def pid(self):
        """Process id of the node."""
        return self.popen.pid

    def alive(self):
        """Return True while the node process runs."""
        return self.popen.poll() is None

    @property
    def pgid(self):
        """Process group id of the node (its own session: the node's pid)."""
        try:
            return os.getpgid(self.popen.pid)
        except ProcessLookupError:
            return self.popen.pid

    def stop(self, timeout=5.0):
        """Stop the node's process group."""
        return stop_process_group(self.popen, self.pgid, timeout)


class _ContainerEntry:
    """What :class:`LabProcess` needs of a node entry, for the composed lab's process."""

    name = 'container'
    package = 'crane_bringup'
    executable = 'container'


CONTAINER = _ContainerEntry()


class Lab:
    """The set of node processes of one ``crane up``."""

    def __init__(self, graph, preset='lab', simulation=True, lockstep=False, env=None,
                 output=print, log_path=None, extra_parameters=None, skip=(), remaps=None,
                 composed=False):
        """Select the nodes; ``composed``: all of them in one ``container`` process."""
        self.graph = graph
        self.composed = composed
        self.preset = preset
        self.lockstep = lockstep
        from crane_bringup.domains import lab_child_environment
        self.env = lab_child_environment(os.environ if env is None else env)
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
        self.output = output
        self.log_file = open(log_path, 'a') if log_path else None
        self.extra_parameters = extra_parameters or {}
        self.remaps = remaps or {}
        self.processes = []
        self.nodes = graph.select(simulation=simulation, skip=skip)

    def command(self, node):
        """Return the argv that starts ``node``."""
        return [executable_path(node.package, node.executable)] + ros_arguments(
            node, self.graph.namespace, self.preset, self.lockstep,
            self.extra_parameters.get(node.name), self.remaps.get(node.name))

    def container_command(self):
        """Return the argv of the one process that hosts every node (``composed``)."""
        import json

        from crane_bringup.container import graph_specs
        from crane_bringup.graph import Graph
        graph = Graph(self.graph.namespace, self.nodes, self.graph.feedback)
        specs = graph_specs(graph, self.preset, lockstep=self.lockstep,
                            extra_parameters=self.extra_parameters, remaps=self.remaps)
        return [executable_path('crane_bringup', 'container'), '--spec', json.dumps(specs)]

    def start(self):
        """Start every node of the graph (the plant first, then the others)."""
        if self.composed:
            self.processes.append(LabProcess(CONTAINER, self.container_command(), self.env,
                                             self.output, self.log_file))
            return self
        for node in self.nodes:
            self.processes.append(LabProcess(node, self.command(node), self.env, self.output,
                                             self.log_file))
        return self

    def dead(self):
        """Return the processes that have exited."""
        return [p for p in self.processes if not p.alive()]

    def watch(self, restart=False, duration=None, poll=0.2):
        """Block until Ctrl-C / ``duration``; report (and optionally restart) dead nodes."""
        reported = set()
        deadline = None if duration is None else time.monotonic() + duration
        while deadline is None or time.monotonic() < deadline:
            for process in self.processes:
                if process.alive():
                    continue
                code = process.popen.returncode
                if restart:
                    self._say('node %s exited with code %s; restarting (restart %d)' % (
                        process.node.name, code, process.restarts + 1))
                    process.restarts += 1
                    process.start()
                elif process.node.name not in reported:
                    reported.add(process.node.name)
                    # (the container takes the lab's namespace as its option --namespace)
                    alone = ('%s --namespace %s' if process.node is CONTAINER
                             else '%s --ros-args -r __ns:=%s') % (
                                 process.node.executable, self.graph.namespace)
                    self._say('node %s exited with code %s (see its log lines above; start '
                              'it alone with: ros2 run %s %s, its full command line in '
                              'crane nodes; or crane up --restart)' % (
                                  process.node.name, code, process.node.package, alone))
            time.sleep(poll)

    def _say(self, text):
        line = '[crane] ' + text
        if self.output is not None:
            self.output(line)
        if self.log_file is not None:
            self.log_file.write(line + '\n')
            self.log_file.flush()

    def stop(self):
        """Stop every node at once (:func:`stop_process_groups`); return {name: exit code}."""
        processes = list(reversed(self.processes))
        codes = dict(zip((process.node.name for process in processes), stop_process_groups(
            [(process.popen, process.pgid) for process in processes])))
        if self.log_file is not None:
            self.log_file.close()
            self.log_file = None
        return codes

    def __enter__(self):
        """Start the lab."""
        return self.start()

    def __exit__(self, *exc):
        """Stop the lab."""
        self.stop()
        return False


def stop_lab_then_ros(lab, executor, context, lease=None, destroy=None):
    """Stop the lab's processes, then the caller's ROS side (also if the stop failed).

    ``destroy`` (callable or None) destroys the caller's own node(s) first; then
    ``executor`` and ``context`` are shut down and the domain ``lease`` (or None) released.
    """
    import rclpy
    try:
        lab.stop()
    finally:
        if destroy is not None:
            destroy()
        executor.shutdown()
        rclpy.shutdown(context=context)
        if lease is not None:
            lease.release()


def print_line(line):
    """Print one prefixed log line (flushes, for piping)."""
    sys.stdout.write(line + '\n')
    sys.stdout.flush()
