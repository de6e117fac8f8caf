"""No node outlives its supervisor, however the supervisor died (issue 24, item 6).

``kill -9`` of a ``crane scenario`` run left its node processes running: each is in its
own session, and a SIGKILLed supervisor stops nothing.  Every process a supervisor starts
now asks the kernel for SIGKILL when its parent dies (:mod:`crane_bringup.supervision`).
Each test SIGKILLs a supervisor (``crane scenario`` with one load and with two loads at
once, ``crane up`` with one process per node and composed, ``crane sweep``, a process
holding a harness ``RosTestGraph``) and then checks, by PID, that every node process it
had started is gone within 1 s.  The processes are found by a marker in the environment
(inherited by every child), so only the ones a test started are looked at, and only
those are killed when a test fails.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid

from crane_bringup.domains import DomainLease, ros_environment
from crane_bringup.graph import load_graph
from crane_bringup.testing import kill_process_groups_of, processes_with_environment
import pytest

MARKER = 'CRANE_SUPERVISOR_TEST'

#: The time every node of a SIGKILLed supervisor has to end in [s] (the issue's bound).
DEADLINE_S = 1.0


def _start_time(pid):
    """Return the start time of ``pid`` (/proc stat field 22), None if it is not running.

    A zombie (dead, not yet reaped) counts as not running; the start time tells a PID
    reused by another process from the one recorded.
    """
    try:
        with open('/proc/%d/stat' % pid) as stream:
            stat = stream.read()
    except OSError:
        return None
    fields = stat[stat.rindex(')') + 2:].split()
    if fields[0] in ('Z', 'X'):
        return None
    return fields[19]


def _command_line(pid):
    try:
        with open('/proc/%d/cmdline' % pid, 'rb') as stream:
            return stream.read().decode('utf-8', 'replace').split('\0')
    except OSError:
        return []


def _is_node(pid):
    """Return True if ``pid`` runs a node executable (``<prefix>/lib/crane_<pkg>/...``)."""
    return any('/lib/crane_' in argument for argument in _command_line(pid)[:2])


class Supervisor:
    """A supervising command started with a marker of its own in the environment."""

    def __init__(self, argv, tmp_path, env=None):
        self.value = uuid.uuid4().hex
        environment = dict(os.environ if env is None else env, **{MARKER: self.value})
        if env is None:
            environment.pop('ROS_DOMAIN_ID', None)     # every run leases its own domain
        self.log_path = str(tmp_path / 'supervisor.log')
        self._log = open(self.log_path, 'wb')
        self.proc = subprocess.Popen(argv, env=environment, stdin=subprocess.DEVNULL,
                                     stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def descendants(self):
        """Return the running processes started under this supervisor (not itself)."""
        return [pid for pid in processes_with_environment(MARKER, self.value)
                if pid != self.proc.pid]

    def output(self):
        """Return the tail of what the supervisor printed."""
        with open(self.log_path, 'rb') as stream:
            return stream.read().decode('utf-8', 'replace')[-6000:]

    def wait_for_nodes(self, count, settle_s=2.0, timeout_s=90.0):
        """Wait until ``count`` node processes run (then ``settle_s`` more); return them.

        Returns {pid: start time} of every process under the supervisor (nodes, run
        processes, the fork server).
        """
        deadline = time.monotonic() + timeout_s
        while True:
            assert self.proc.poll() is None, 'the supervisor ended early:\n' + self.output()
            nodes = [pid for pid in self.descendants() if _is_node(pid)]
            if len(nodes) >= count:
                break
            assert time.monotonic() < deadline, '%d of %d node processes after %g s:\n%s' % (
                len(nodes), count, timeout_s, self.output())
            time.sleep(0.1)
        time.sleep(settle_s)                  # under way (past the bootstrapper's re-exec)
        assert self.proc.poll() is None, 'the supervisor ended early:\n' + self.output()
        processes = {pid: _start_time(pid) for pid in self.descendants()}
        assert len([pid for pid in processes if _is_node(pid)]) >= count, self.output()
        return processes

    def kill_and_time(self, processes):
        """SIGKILL the supervisor alone; return (seconds until all ``processes`` ended, left).

        Waits at most 5 s; ``left`` lists the PIDs still running then.
        """
        os.kill(self.proc.pid, signal.SIGKILL)
        start = time.monotonic()
        while True:
            left = [pid for pid, started in processes.items()
                    if started is not None and _start_time(pid) == started]
            elapsed = time.monotonic() - start
            if not left or elapsed > 5.0:
                return elapsed, left
            time.sleep(0.01)

    def close(self):
        """Kill what is left (ours only, by process group) and reap the supervisor."""
        kill_process_groups_of(processes_with_environment(MARKER, self.value))
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait()
        self._log.close()


def _crane(*arguments):
    return [sys.executable, '-m', 'crane_bringup.cli'] + list(arguments)


def _assert_all_end_with(supervisor, node_count):
    processes = supervisor.wait_for_nodes(node_count)
    elapsed, left = supervisor.kill_and_time(processes)
    described = ['%d %s' % (pid, ' '.join(_command_line(pid))[:120]) for pid in left]
    assert not left and elapsed <= DEADLINE_S, (
        '%d of %d processes still ran %.2f s after the SIGKILL of their supervisor:\n%s'
        % (len(left), len(processes), elapsed, '\n'.join(described)))


def _lab_node_count():
    return len(load_graph().select(simulation=True))


@pytest.mark.ros
@pytest.mark.realtime
@pytest.mark.parametrize('loads', [['6'], ['16', '6']], ids=['one_load', 'jobs_2'])
def test_sigkill_of_crane_scenario_ends_every_node(tmp_path, loads):
    """``kill -9`` of ``crane scenario`` (one load, or two run at once by ``--jobs 2``)."""
    argv = _crane('scenario', 'lab_day', '--quiet', '--output', str(tmp_path / 'out'),
                  '--jobs', str(len(loads)))
    for load in loads:
        argv += ['--load', load]
    supervisor = Supervisor(argv, tmp_path)
    try:
        # five node processes per lockstep run (no teleop); the --jobs 2 run also has its
        # run processes and the fork server, which must end too
        _assert_all_end_with(supervisor, 5 * len(loads))
    finally:
        supervisor.close()


@pytest.mark.ros
@pytest.mark.realtime
@pytest.mark.parametrize('composed', [False, True], ids=['processes', 'composed'])
def test_sigkill_of_crane_up_ends_every_node(tmp_path, composed):
    """``kill -9`` of ``crane up`` (one process per node, or the composed container)."""
    lease = DomainLease()
    try:
        argv = _crane('up', '--duration', '300') + (['--composed'] if composed else [])
        supervisor = Supervisor(argv, tmp_path, env=ros_environment(lease.domain_id))
        try:
            _assert_all_end_with(supervisor, 1 if composed else _lab_node_count())
        finally:
            supervisor.close()
    finally:
        lease.release()


#: A process that holds a test harness graph with three nodes, as a test does.
HARNESS = textwrap.dedent('''
    import threading, time
    from crane_bringup.testing import RosTestGraph
    graph = RosTestGraph()
    graph.start('crane_sim', 'plant', namespace='/crane')
    graph.start('crane_estimation', 'sensor_driver', namespace='/crane')
    # a node started from a short-lived thread (a test's helper thread) ends with the
    # process too, not with that thread
    thread = threading.Thread(target=graph.start, args=('crane_estimation', 'estimator'),
                              kwargs=dict(namespace='/crane'))
    thread.start()
    thread.join()
    time.sleep(300)
''')


@pytest.mark.ros
@pytest.mark.realtime
def test_sigkill_of_a_harness_process_ends_its_nodes(tmp_path):
    """``kill -9`` of a process holding a ``RosTestGraph`` (pytest killed by a CI limit)."""
    supervisor = Supervisor([sys.executable, '-c', HARNESS], tmp_path)
    try:
        _assert_all_end_with(supervisor, 3)
    finally:
        supervisor.close()


@pytest.mark.realtime
def test_sigkill_of_crane_sweep_ends_its_workers(tmp_path):
    """``kill -9`` of ``crane sweep``: its pool workers (and the fork server) end too."""
    supervisor = Supervisor(_crane('sweep', '--processes', '2', '--masses') + [
        '0', '2', '6', '10', '16', '25', '0.5', '1', '3', '4'], tmp_path)
    try:
        deadline = time.monotonic() + 60.0
        while len(supervisor.descendants()) < 3:      # the fork server and two workers
            assert supervisor.proc.poll() is None and time.monotonic() < deadline, \
                supervisor.output()
            time.sleep(0.1)
        time.sleep(1.0)
        processes = {pid: _start_time(pid) for pid in supervisor.descendants()}
        assert supervisor.proc.poll() is None, 'crane sweep ended early:\n' + supervisor.output()
        elapsed, left = supervisor.kill_and_time(processes)
        assert not left and elapsed <= DEADLINE_S, (
            '%s still ran %.2f s after the SIGKILL of crane sweep' % (
                ['%d %s' % (pid, ' '.join(_command_line(pid))[:100]) for pid in left],
                elapsed))
    finally:
        supervisor.close()


@pytest.mark.ros
def test_a_node_started_from_a_shell_outlives_the_shell(tmp_path):
    """The death signal is the supervisor's, not the node's: ``ros2 run`` nodes keep theirs.

    A node started in the background of a shell that then exits (``plant &``) keeps
    running, as ROS users expect; only its starter's own kill stops it.
    """
    from crane_bringup.launcher import executable_path
    lease = DomainLease()
    env = dict(ros_environment(lease.domain_id), **{MARKER: uuid.uuid4().hex})
    try:
        shell = subprocess.run(
            ['sh', '-c', '"$0" --ros-args -r __ns:=/crane >/dev/null 2>&1 & echo $!',
             executable_path('crane_sim', 'plant')],
            env=env, capture_output=True, text=True, timeout=30, start_new_session=True)
        node = int(shell.stdout.split()[-1])
        started = _start_time(node)
        time.sleep(2.0)                        # the shell is long gone
        assert started is not None and _start_time(node) == started, \
            'the node started from a shell ended with the shell'
    finally:
        kill_process_groups_of(processes_with_environment(MARKER, env[MARKER]))
        lease.release()


#: Workers of a ``multiprocessing`` forkserver context, as ``crane scenario --jobs`` and
#: ``crane sweep`` start them (a module: the fork server imports the targets).
WORKERS = textwrap.dedent('''
    import time
    from crane_bringup import supervision


    def run_with_a_node():
        supervision.bind_worker_to_supervisor()
        print('node', supervision.popen(['sleep', '300'], start_new_session=True).pid,
              flush=True)
        time.sleep(300)
''')

MULTIPROCESSING = textwrap.dedent('''
    import multiprocessing, time
    import workers
    from crane_bringup import supervision
    context = multiprocessing.get_context('forkserver')
    runs = [context.Process(target=workers.run_with_a_node) for _ in range(2)]
    for run in runs:
        run.start()
    pool = context.Pool(2, initializer=supervision.bind_worker_to_supervisor)
    pool.map_async(time.sleep, [300, 300], chunksize=1)
    time.sleep(300)
''')


@pytest.mark.realtime
def test_multiprocessing_workers_and_their_children_end_with_the_supervisor(tmp_path):
    """Forkserver workers (a Process with a node child, a Pool) end with the supervisor.

    The workers are children of the fork server, which by itself lives as long as any
    worker holds its "alive" pipe: without ``bind_worker_to_supervisor`` all of them,
    the fork server and the workers' children outlived a SIGKILLed supervisor.
    """
    (tmp_path / 'workers.py').write_text(WORKERS)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(tmp_path)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    supervisor = Supervisor([sys.executable, '-c', MULTIPROCESSING], tmp_path, env=env)
    try:
        deadline = time.monotonic() + 60.0
        # the fork server, 2 run processes, their 2 children, 2 pool workers (and the
        # resource tracker)
        while len(supervisor.descendants()) < 7:
            assert supervisor.proc.poll() is None and time.monotonic() < deadline, \
                supervisor.output()
            time.sleep(0.05)
        time.sleep(0.5)
        processes = {pid: _start_time(pid) for pid in supervisor.descendants()}
        assert supervisor.proc.poll() is None, supervisor.output()
        elapsed, left = supervisor.kill_and_time(processes)
        assert not left and elapsed <= DEADLINE_S, (
            '%s still ran %.2f s after the SIGKILL of their supervisor' % (
                ['%d %s' % (pid, ' '.join(_command_line(pid))[:100]) for pid in left],
                elapsed))
    finally:
        supervisor.close()


CHILD = textwrap.dedent('''
    import sys, threading, time
    from crane_bringup import supervision
    def start():
        print(supervision.popen(['sleep', '300'], start_new_session=True).pid, flush=True)
    if sys.argv[1] == 'thread':          # from a thread that ends at once
        thread = threading.Thread(target=start)
        thread.start()
        thread.join()
    else:
        start()
    time.sleep(300)
''')


@pytest.mark.realtime
@pytest.mark.parametrize('where', ['main', 'thread'])
def test_a_child_of_supervision_popen_ends_with_its_parent(tmp_path, where):
    """The primitive: a child ends with its parent's SIGKILL, not with the forking thread."""
    supervisor = Supervisor([sys.executable, '-c', CHILD, where], tmp_path)
    try:
        deadline = time.monotonic() + 30.0
        while not supervisor.descendants():
            assert supervisor.proc.poll() is None and time.monotonic() < deadline, \
                supervisor.output()
            time.sleep(0.05)
        time.sleep(0.5)                        # the starting thread has ended
        processes = {pid: _start_time(pid) for pid in supervisor.descendants()}
        assert all(processes.values()), 'the child ended with the thread that started it'
        elapsed, left = supervisor.kill_and_time(processes)
        assert not left and elapsed <= DEADLINE_S, (left, elapsed)
    finally:
        supervisor.close()


def test_a_child_whose_parent_already_died_ends_at_once():
    """A parent gone before the child set its death signal sends none: the child ends."""
    script = ('import os; from crane_bringup import supervision; '
              'supervision.end_with_parent(os.getppid() + 1 if os.getppid() > 1 else 2); '
              'print("still running")')
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == -signal.SIGKILL, (result.returncode, result.stdout,
                                                  result.stderr)
    assert 'still running' not in result.stdout
