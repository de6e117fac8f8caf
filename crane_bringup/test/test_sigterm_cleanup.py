"""The clean-up after a SIGTERM is bounded in time, and it leaves no node process behind.

``launcher.exit_on_sigterm`` turns SIGTERM into an exception so that the owner of node
processes stops them on its way out.  A clean-up that never ends (a lock left held by
the exception, native code blocking) left the process running with SIGTERM ignored: a
CI run's ``crane scenario`` with two loads never ended after its SIGTERM.  These tests
hang a clean-up on purpose and check that the process still ends, and its nodes with it.
"""

import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from crane_bringup import cli

#: A process that starts one "node" (``sleep``) as the lab does, prints its pid, waits
#: for SIGTERM and then hangs in its clean-up (argument ``lock`` or ``gil``: how).
SCRIPT = textwrap.dedent('''
    import os, sys, threading, time, types
    from crane_bringup import launcher
    launcher.exit_on_sigterm(cleanup_s=1.0)
    node = launcher.LabProcess(types.SimpleNamespace(name='sleeper'), ['sleep', '300'],
                               dict(os.environ), output=None)
    print(node.pid, flush=True)
    try:
        time.sleep(300)
    finally:
        if sys.argv[1] == 'lock':       # a lock that is never released (GIL released)
            lock = threading.Lock()
            lock.acquire()
            lock.acquire()
        else:                           # native code that holds the GIL
            import ctypes
            ctypes.PyDLL(None).sleep(300)
''')


def _alive(pid):
    """Return True if ``pid`` runs (a zombie does not)."""
    try:
        with open('/proc/%d/stat' % pid) as stream:
            stat = stream.read()
    except OSError:
        return False
    return stat[stat.rindex(')') + 2] != 'Z'


def _start(hang):
    proc = subprocess.Popen([sys.executable, '-c', SCRIPT, hang], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    node_pid = int(proc.stdout.readline())
    assert _alive(node_pid)
    time.sleep(0.3)                     # in its time.sleep
    return proc, node_pid


def _kill(proc, node_pid):
    for pgid in (proc.pid, node_pid):
        try:
            os.killpg(pgid, signal.SIGKILL)
        except OSError:
            pass
    proc.wait()


def test_a_hung_clean_up_ends_after_its_bound_with_its_nodes_killed():
    proc, node_pid = _start('lock')
    try:
        start = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=30)
        elapsed = time.monotonic() - start
        assert proc.returncode == 128 + signal.SIGTERM, stderr
        assert 'did not end within 1 s' in stderr and str(node_pid) in stderr, stderr
        assert 'File "<string>", line' in stderr, stderr   # the stack where it hung
        assert elapsed >= 1.0           # the clean-up had its time
        deadline = time.monotonic() + 5.0
        while _alive(node_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(node_pid), 'the node process outlived its owner'
    finally:
        _kill(proc, node_pid)


def test_a_clean_up_stuck_holding_the_gil_is_ended_by_faulthandler():
    proc, node_pid = _start('gil')
    try:
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=30)
        # the watchdog thread cannot run; faulthandler's thread ends it 1 s + 5 s later,
        # with the stack of the stuck thread
        assert proc.returncode == 1, stderr
        assert 'Timeout (0:00:06)!' in stderr and 'most recent call first' in stderr, stderr
    finally:
        _kill(proc, node_pid)


def _stuck_worker(pid_path):
    """Act as a run process whose clean-up hangs: start a node, ignore SIGTERM, never end."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    node = subprocess.Popen(['sleep', '300'], start_new_session=True)
    with open(pid_path + '.tmp', 'w') as stream:
        stream.write(str(node.pid))
    os.rename(pid_path + '.tmp', pid_path)
    time.sleep(300)


@pytest.mark.skipif(not os.path.isdir('/proc'), reason='child_process_groups reads /proc')
def test_a_stuck_run_process_is_killed_with_its_node_groups(tmp_path):
    pid_path = str(tmp_path / 'node.pid')
    worker = multiprocessing.get_context('fork').Process(target=_stuck_worker,
                                                         args=(pid_path,))
    worker.start()
    node_pid = None
    try:
        deadline = time.monotonic() + 20.0
        while not os.path.exists(pid_path) and time.monotonic() < deadline:
            time.sleep(0.05)
        with open(pid_path) as stream:
            node_pid = int(stream.read())
        worker.terminate()              # ignored, as by a clean-up that hangs
        start = time.monotonic()
        assert cli.join_or_kill([worker], 1.0) == [worker]
        assert time.monotonic() - start < 10.0
        assert not worker.is_alive() and worker.exitcode == -signal.SIGKILL
        deadline = time.monotonic() + 5.0
        while _alive(node_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(node_pid), 'the node process outlived its run process'
    finally:
        if worker.is_alive():
            worker.kill()
        worker.join(5.0)
        if node_pid is not None:
            try:
                os.killpg(node_pid, signal.SIGKILL)
            except OSError:
                pass


def test_join_or_kill_leaves_workers_that_end_alone():
    worker = multiprocessing.get_context('fork').Process(target=time.sleep, args=(0.2,))
    worker.start()
    assert cli.join_or_kill([worker], 10.0) == []
    assert worker.exitcode == 0
