"""Processes that end with their supervisor, however it died (Linux parent-death signal).

A supervisor (``crane up``, ``crane scenario``, ``crane sweep``, the test harness) stops
its node processes on its way out, also on SIGTERM (``launcher.exit_on_sigterm``).  A
supervisor killed with SIGKILL (``kill -9``, the OOM killer, a crash in native code)
has no way out: its nodes, each in its own session, kept running - in a private domain,
but burning CPU, and in real time a controller without a supervisor.  So every process a
supervisor starts asks the kernel for a signal when its parent dies
(``prctl(PR_SET_PDEATHSIG)``, set in the child between ``fork`` and ``exec``: ``exec``
keeps it, so the re-exec of the venv's ROS bootstrapper does too); the signal is SIGKILL,
as nothing is left that could finish a graceful stop and a node stuck in native code
must end too.

The kernel sends it when the *thread* that forked the child ends, not the process:
:func:`popen` therefore forks from the main thread, or from one long-lived spawner thread
when called from another thread.  ``fork`` clears the setting, so a node's own children,
and nodes started by ``ros2 run`` / ``ros2 launch`` or from a shell, are not affected.

Workers of ``multiprocessing`` (forkserver context) are children of the fork server,
which lives until every process holding its "alive" pipe has ended - the workers
included.  :func:`bind_worker_to_supervisor` (first call in a worker) sets the death
signal against the fork server and gives up the worker's end of that pipe, so that the
fork server ends with the supervisor and the worker with the fork server; the worker's
node processes then end with the worker.
"""

import ctypes
import functools
import os
import queue
import signal
import subprocess
import threading

#: ``prctl`` option: the signal this process gets when its parent (thread) ends.
PR_SET_PDEATHSIG = 1

#: The signal a supervised process gets when its supervisor ends.
PARENT_DEATH_SIGNAL = signal.SIGKILL


def _load_prctl():
    try:
        function = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):      # not Linux / no libc symbol
        return None
    function.argtypes = [ctypes.c_int] + [ctypes.c_ulong] * 4
    function.restype = ctypes.c_int
    return function


_prctl = _load_prctl()


def set_parent_death_signal(signum=PARENT_DEATH_SIGNAL):
    """Ask the kernel for ``signum`` when the thread that forked this process ends.

    Returns True if the kernel took it (False where there is no ``prctl``).
    """
    if _prctl is None:
        return False
    return _prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) == 0


def end_with_parent(parent_pid, signum=PARENT_DEATH_SIGNAL):
    """In a freshly forked child: die with the parent ``parent_pid``, which may be gone.

    Sets the parent-death signal; a parent that died before that (the child's parent is
    then a reaper: ``getppid() != parent_pid``) sends none, so the child ends at once.
    """
    if set_parent_death_signal(signum) and os.getppid() != parent_pid:
        os.kill(os.getpid(), signum)


class _Spawner:
    """One long-lived daemon thread that forks on behalf of short-lived threads."""

    def __init__(self):
        self._requests = queue.SimpleQueue()
        self.thread = threading.Thread(target=self._serve, name='crane-spawner', daemon=True)
        self.thread.start()

    def _serve(self):
        while True:
            function, args, kwargs, reply = self._requests.get()
            try:
                reply.put((True, function(*args, **kwargs)))
            except BaseException as error:  # noqa: B902 - raised again in the caller
                reply.put((False, error))

    def call(self, function, *args, **kwargs):
        """Run ``function(*args, **kwargs)`` in the spawner thread; return its result."""
        reply = queue.SimpleQueue()
        self._requests.put((function, args, kwargs, reply))
        ok, result = reply.get()
        if not ok:
            raise result
        return result


_spawner = {}
_spawner_lock = threading.Lock()


def _spawner_thread():
    with _spawner_lock:
        spawner = _spawner.get(os.getpid())   # (a forked child has no thread of its own)
        if spawner is None:
            spawner = _spawner[os.getpid()] = _Spawner()
        return spawner


def popen(argv, **kwargs):
    """Return ``subprocess.Popen(argv, **kwargs)`` of a child that ends with this process.

    The child gets :data:`PARENT_DEATH_SIGNAL` when this process ends, however it ends
    (:func:`end_with_parent`).  It is forked from the main thread, or from the spawner
    thread (which lives as long as the process) when called from another thread.
    """
    if kwargs.get('preexec_fn') is not None:
        raise ValueError('popen sets preexec_fn itself')
    kwargs['preexec_fn'] = functools.partial(end_with_parent, os.getpid())
    if threading.current_thread() is threading.main_thread():
        return subprocess.Popen(argv, **kwargs)
    return _spawner_thread().call(subprocess.Popen, argv, **kwargs)


def supervisor_alive():
    """Return False once the process that started this ``multiprocessing`` worker has ended.

    True in a process that is no ``multiprocessing`` child.
    """
    import multiprocessing
    import select
    parent = multiprocessing.parent_process()
    if parent is None or parent.sentinel is None:
        return True
    # the sentinel is the read end of a pipe only the supervisor writes: EOF = ended
    return not select.select([parent.sentinel], [], [], 0)[0]


def bind_worker_to_supervisor():
    """Make this ``multiprocessing`` worker end with the process that started it.

    Call first thing in the worker (a ``Process`` target, a ``Pool`` initializer).  The
    worker's parent is the fork server (forkserver context) or the supervisor itself
    (fork / spawn context); the death signal is set against it.  The worker's end of the
    fork server's "alive" pipe is closed, so the fork server ends (and with it this
    worker) as soon as the supervisor has.  A supervisor that has already ended ends the
    worker at once.
    """
    from multiprocessing import forkserver
    set_parent_death_signal()
    server = getattr(forkserver, '_forkserver', None)
    alive_fd = getattr(server, '_forkserver_alive_fd', None)
    if alive_fd is not None and getattr(server, '_forkserver_pid', None) is None:
        # this process is a child of the fork server (the supervisor knows the server's
        # pid; its children do not): the fd is the worker's copy of the alive pipe
        try:
            os.close(alive_fd)
        except OSError:
            pass
        server._forkserver_alive_fd = None
    if not supervisor_alive():
        os.kill(os.getpid(), PARENT_DEATH_SIGNAL)
