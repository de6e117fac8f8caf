"""Test harness for multi-node tests: node processes, an isolated ROS domain, waits.

Every multi-node test of the workspace uses this module (the root ``conftest.py``
loads it as a pytest plugin, which provides the ``ros_graph`` fixture).  The tests of
the ``crane`` command itself (``crane up``, ``crane scenario``, the fault-injection lab)
start that command, which uses the same pieces: a leased domain
(:mod:`crane_bringup.domains`), :func:`crane_bringup.launcher.executable_path` and
:func:`crane_bringup.launcher.stop_process_group`.

* :class:`RosTestGraph` owns one ROS domain for one test.  The domain id is
  taken from a range that is locked with ``flock`` on a file in the temp
  directory, so concurrent test runs on a shared host never share a domain;
  discovery is restricted to ``LOCALHOST``.
* Node executables are started from their install prefix
  (``<prefix>/lib/<package>/<executable>``, as ``ros2 run`` finds them) in
  their own session / process group, with stdout and stderr in a log file.
* Everything is stopped by process group (SIGINT, then SIGTERM, then SIGKILL)
  when the test ends, also when it fails.  Nothing is ever killed by name.
  A test process that dies without its tear-down (SIGKILL) takes them with it
  (:mod:`crane_bringup.supervision`: the kernel's parent-death signal).
* Waits spin the test node until a condition holds or a deadline passes and
  then raise with the logs of the node processes.

The package holds the rest of the test support; only tests import it:

* :mod:`crane_bringup.testing.fuzzing` (output checks, discovery, parameter values) and
  :mod:`crane_bringup.testing.message_fuzzer` (``MessageFuzzer``): message and parameter
  fuzzing of the lab nodes;
* :mod:`crane_bringup.testing.faults`: the fault scenarios on the fault lab
  (:mod:`crane_bringup.testing.fault_lab`, ``FaultLab``, with the ``fault_relay`` test node
  :mod:`crane_bringup.test_nodes.fault_relay`), their window checks in
  :mod:`crane_bringup.testing.fault_checks`.
"""

import os
import signal
import subprocess
import tempfile
import time

from crane_bringup.domains import DomainLease, ros_environment  # noqa: F401 (re-export)
from crane_bringup.domains import use_lab_transport
from crane_bringup.launcher import (executable_path, stop_process_group,  # noqa: F401
                                    stop_process_groups, track_process_group)
from crane_bringup.supervision import popen
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
import yaml


class NodeProcess:
    """One process in its own process group, logging to a file."""

    def __init__(self, argv, env, log_path, label):
        self.argv = list(argv)
        self.label = label
        self.log_path = log_path
        self._log = open(log_path, 'wb')
        self.popen = popen(       # ends with the test process, however that ends
            self.argv, env=env, stdin=subprocess.DEVNULL, stdout=self._log,
            stderr=subprocess.STDOUT, start_new_session=True)
        self.pid = self.popen.pid
        self.pgid = os.getpgid(self.pid)
        track_process_group(self.pgid)

    def alive(self):
        """Return True while the process runs."""
        return self.popen.poll() is None

    @property
    def returncode(self):
        """Exit code, or None while running."""
        return self.popen.poll()

    def signal(self, signum):
        """Send ``signum`` to the whole process group."""
        try:
            os.killpg(self.pgid, signum)
        except ProcessLookupError:
            pass

    def stop(self, timeout=5.0):
        """Stop the process group: SIGINT, then SIGTERM, then SIGKILL; return the exit code."""
        code = stop_process_group(self.popen, self.pgid, timeout)
        self.close_log()
        return code

    def close_log(self):
        """Close the log file the process writes to (once it has stopped)."""
        self._log.close()

    def kill(self):
        """Kill the process group at once (fault injection)."""
        self.signal(signal.SIGKILL)
        try:
            self.popen.wait(5.0)
        except subprocess.TimeoutExpired:
            pass

    def log_text(self, tail_chars=None):
        """Return what the process printed so far."""
        self._log.flush()
        with open(self.log_path, 'rb') as stream:
            text = stream.read().decode('utf-8', 'replace')
        return text if tail_chars is None else text[-tail_chars:]


class Collector:
    """Messages received on one topic, in order, with their arrival times."""

    def __init__(self):
        self.messages = []
        self.arrival = []
        self.topic = None

    def __call__(self, msg):
        """Store one message."""
        self.messages.append(msg)
        self.arrival.append(time.monotonic())

    def __len__(self):
        """Return the number of messages received."""
        return len(self.messages)

    @property
    def last(self):
        """Return the newest message (None if none)."""
        return self.messages[-1] if self.messages else None

    def clear(self):
        """Forget what was received."""
        self.messages.clear()
        self.arrival.clear()


class RosTestGraph:
    """A private ROS domain with a test node, and the node processes started in it."""

    def __init__(self, log_dir=None, name='crane_test_probe'):
        self._lease = DomainLease()
        self.domain_id = self._lease.domain_id
        self.env = ros_environment(self.domain_id)
        self.log_dir = log_dir or tempfile.mkdtemp(prefix='crane_test_')
        self.processes = []
        self._collectors = []          # every collect(), for the timeout messages
        self.context = rclpy.Context()
        use_lab_transport()              # the test node's participant too
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._param_clients = {}

    # -- processes -----------------------------------------------------------------
    def start(self, package, executable, name=None, namespace=None, parameters=None,
              params_files=(), remaps=None, args=(), env=None):
        """Start ``ros2 run package executable`` (without the ros2 CLI) in this domain.

        :param parameters: dict of parameter name -> value for this node.
        :param params_files: YAML parameter files passed before ``parameters``.
        :param remaps: dict of topic remappings ``from -> to``.
        """
        argv = [executable_path(package, executable)] + list(args)
        argv += self.ros_args(name, namespace, parameters, params_files, remaps)
        return self.start_process(argv, label=name or executable, env=env)

    def ros_args(self, name=None, namespace=None, parameters=None, params_files=(),
                 remaps=None):
        """Return the ``--ros-args ...`` argument list for a node process."""
        ros_args = ['--ros-args']
        if name:
            ros_args += ['-r', '__node:=%s' % name]
        if namespace:
            ros_args += ['-r', '__ns:=%s' % namespace]
        for source, target in (remaps or {}).items():
            ros_args += ['-r', '%s:=%s' % (source, target)]
        for path in params_files:
            ros_args += ['--params-file', str(path)]
        if parameters:
            path = os.path.join(self.log_dir, 'params_%d.yaml' % len(self.processes))
            with open(path, 'w') as stream:
                yaml.safe_dump({'/**': {'ros__parameters': dict(parameters)}}, stream)
            ros_args += ['--params-file', path]
        return ros_args if len(ros_args) > 1 else []

    def start_process(self, argv, label, env=None):
        """Start any command in this domain, in its own process group."""
        log_path = os.path.join(self.log_dir, '%s_%d.log' % (label, len(self.processes)))
        process_env = dict(self.env)
        process_env.update(env or {})
        process = NodeProcess(argv, process_env, log_path, label)
        self.processes.append(process)
        return process

    def logs(self, tail_chars=3000):
        """Return the tails of every process log, labelled."""
        parts = []
        for process in self.processes:
            state = 'running' if process.alive() else 'exit %s' % process.returncode
            parts.append('----- %s (pid %d, %s) -----\n%s' % (
                process.label, process.pid, state, process.log_text(tail_chars)))
        return '\n'.join(parts)

    # -- waiting -------------------------------------------------------------------
    def spin_for(self, seconds):
        """Spin the test node for ``seconds`` (to let messages flow)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.02, max(0.0, deadline - time.monotonic())))

    def spin_until(self, predicate, timeout, what):
        """Spin until ``predicate()`` is true; raise AssertionError naming ``what`` on timeout."""
        deadline = time.monotonic() + timeout
        while True:
            if predicate():
                return
            if time.monotonic() > deadline:
                raise AssertionError('timed out after %.1f s waiting for %s\n'
                                     "the test node's subscriptions:\n%s\n%s" % (
                                         timeout, what, self.collectors_state(), self.logs()))
            for process in self.processes:
                if not process.alive() and not getattr(process, 'expected_exit', False):
                    raise AssertionError('%s exited (code %s) while waiting for %s\n%s' % (
                        process.label, process.returncode, what, self.logs()))
            self.executor.spin_once(timeout_sec=0.02)

    def spin_until_future(self, future, timeout, what):
        """Spin until an rclpy future is done and return its result."""
        self.spin_until(future.done, timeout, what)
        return future.result()

    # -- topics --------------------------------------------------------------------
    def collect(self, msg_type, topic, qos=10, raw=False):
        """Subscribe to ``topic`` and return a :class:`Collector` filled while spinning."""
        collector = Collector()
        collector.topic = topic
        collector.subscription = self.node.create_subscription(
            msg_type, topic, collector, qos, raw=raw)
        self._collectors.append(collector)
        return collector

    def collectors_state(self):
        """Return one line per collector: topic, messages received, publishers matched.

        Part of every timeout message: it tells "nothing was published" (a matched
        publisher, no message) from "this reader never matched the writer" (0 matched).
        """
        lines = []
        for collector in self._collectors:
            sub = collector.subscription
            try:
                matched = sub.get_publisher_count()
            except Exception:  # destroyed or the context is down
                matched = '?'
            # the topic as given: a destroyed subscription raises on topic_name too
            lines.append('  %s: %d message(s), %s publisher(s) matched' % (
                collector.topic, len(collector), matched))
        return '\n'.join(lines)

    def wait_for_messages(self, collector, count=1, timeout=10.0, what=None):
        """Spin until ``collector`` holds ``count`` messages; return the last."""
        self.spin_until(lambda: len(collector) >= count, timeout,
                        what or '%d message(s) on %s' % (
                            count, collector.subscription.topic_name))
        return collector.last

    def publisher(self, msg_type, topic, qos=10):
        """Create a publisher on the test node."""
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, publisher, count=1, timeout=10.0, count_own=False):
        """Spin until ``publisher`` is matched by ``count`` subscriptions of other nodes.

        The test node's own subscriptions on the topic (a test that also collects what it
        publishes) match at once; they are added to ``count``, so that they cannot make
        the node under test look matched before it is.  ``count_own=True``: they count
        (the subscriber under test is on the test node, e.g. a Recorder).
        """
        own = 0 if count_own else sum(1 for sub in self.node.subscriptions
                                      if sub.topic_name == publisher.topic_name)
        self.spin_until(lambda: publisher.get_subscription_count() >= count + own, timeout,
                        'a subscriber on %s' % publisher.topic_name)

    # -- services and parameters ---------------------------------------------------
    def call_service(self, srv_type, name, request, timeout=10.0):
        """Wait for service ``name`` and call it; return the response."""
        client = self.node.create_client(srv_type, name)
        try:
            self.spin_until(client.service_is_ready, timeout, 'service %s' % name)
            return self.spin_until_future(client.call_async(request), timeout,
                                          'response of %s' % name)
        finally:
            self.node.destroy_client(client)

    def _parameter_client(self, node_name):
        from rclpy.parameter_client import AsyncParameterClient
        if node_name not in self._param_clients:
            self._param_clients[node_name] = AsyncParameterClient(self.node, node_name)
        client = self._param_clients[node_name]
        return client

    def wait_for_node(self, node_name, timeout=15.0):
        """Spin until the parameter services of ``node_name`` are up (the node is ready)."""
        client = self._parameter_client(node_name)
        self.spin_until(lambda: client.services_are_ready(), timeout,
                        'parameter services of %s' % node_name)

    def _parameter_call(self, node_name, call, what, timeout):
        """Call a parameter service (``call(client)`` -> future) and return its response.

        A node can receive the request before its reply writer has matched this node's
        reply reader (DDS discovery is not symmetric in time); the server then drops the
        reply ("failed to send response (timeout)").  Parameter get/set requests are
        idempotent, so an unanswered one is sent again (every 2 s, until ``timeout``).
        """
        client = self._parameter_client(node_name)
        self.wait_for_node(node_name, timeout)
        deadline = time.monotonic() + timeout
        while True:
            future = call(client)
            attempt = min(2.0, max(0.1, deadline - time.monotonic()))
            try:
                return self.spin_until_future(future, attempt, '%s on %s' % (what, node_name))
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise

    def set_parameters(self, node_name, values, timeout=10.0):
        """Set parameters of a running node; return the list of SetParametersResult."""
        params = [Parameter(name, value=value) for name, value in values.items()]
        response = self._parameter_call(node_name, lambda c: c.set_parameters(params),
                                        'set_parameters', timeout)
        return list(response.results)

    def get_parameters(self, node_name, names, timeout=10.0):
        """Return a dict name -> python value of parameters of a running node."""
        from rclpy.parameter import parameter_value_to_python
        response = self._parameter_call(node_name, lambda c: c.get_parameters(list(names)),
                                        'get_parameters', timeout)
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, response.values)}

    # -- teardown ------------------------------------------------------------------
    def stop_all(self):
        """Stop every process this graph started (by process group), all at once."""
        stop_process_groups([(process.popen, process.pgid)
                             for process in reversed(self.processes)])
        for process in self.processes:
            process.close_log()

    def close(self):
        """Stop the processes, shut the test node down and release the domain."""
        try:
            self.stop_all()
        finally:
            for client in self._param_clients.values():
                client.destroy() if hasattr(client, 'destroy') else None
            self.executor.shutdown()
            self.node.destroy_node()
            rclpy.shutdown(context=self.context)
            self._lease.release()


def processes_with_environment(name, value):
    """Return the PIDs (other than this process) whose environment holds ``name=value``.

    For tests that check for orphans: give the processes a test starts a marker in their
    environment (inherited by every child), and only those are found.
    """
    needle = ('%s=%s' % (name, value)).encode()
    found = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open('/proc/%s/environ' % entry, 'rb') as stream:
                if needle in stream.read().split(b'\0'):
                    found.append(int(entry))
        except OSError:
            continue
    return found


def kill_process_groups_of(pids):
    """SIGKILL the process group of every PID in ``pids`` (a test's clean-up of orphans)."""
    for pid in pids:
        try:
            os.killpg(os.getpgid(pid), signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def pytest_configure(config):
    """SIGTERM (a CI time limit, ``timeout``) stops pytest as Ctrl-C does.

    pytest then tears the fixtures down, and every ``ros_graph`` stops the process groups
    it started; by Python's default a SIGTERM ended pytest at once and left them running.
    A tear-down that has not ended after 60 s is cut short: the process groups still
    running are SIGKILLed and pytest exits (``launcher.exit_on_sigterm``).
    """
    import threading
    if threading.current_thread() is threading.main_thread():
        from crane_bringup.launcher import exit_on_sigterm
        exit_on_sigterm(KeyboardInterrupt, cleanup_s=60.0)


@pytest.fixture
def ros_graph(tmp_path):
    """Yield a :class:`RosTestGraph` in a private domain; stop its processes afterwards."""
    graph = RosTestGraph(log_dir=str(tmp_path))
    try:
        yield graph
    finally:
        print(graph.logs())
        graph.close()
