"""`crane up` starts every node of the graph and stops them all cleanly (issue 7)."""

import os
import signal
import subprocess
import sys
import time

from crane_bringup.domains import DomainLease, ros_environment
from crane_bringup.graph import load_graph
from crane_bringup.testing import kill_process_groups_of, processes_with_environment
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.realtime]


def _run_crane_up(*arguments, interrupt_after_s=None):
    """Run ``crane up ARGUMENTS`` in a leased domain; return its output (rc 0, no orphans).

    With ``interrupt_after_s`` it starts with SIGINT ignored, as a shell script's
    ``crane up &`` does, and gets a SIGINT (``kill -INT``) after that many seconds.
    """
    lease = DomainLease()
    try:
        env = ros_environment(lease.domain_id)
        crane = os.path.join(os.path.dirname(sys.executable), 'crane')
        if not os.access(crane, os.X_OK):
            from crane_bringup.launcher import executable_path
            crane = executable_path('crane_bringup', 'crane')
        ignore = None if interrupt_after_s is None else (
            lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
        process = subprocess.Popen([crane, 'up'] + list(arguments), env=env,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   start_new_session=True, preexec_fn=ignore)
        try:
            if interrupt_after_s is not None:
                try:
                    process.wait(timeout=interrupt_after_s)
                except subprocess.TimeoutExpired:
                    process.send_signal(signal.SIGINT)
            output, _ = process.communicate(timeout=90)
        finally:
            if process.poll() is None:
                os.killpg(process.pid, 9)
            orphans = processes_with_environment('ROS_DOMAIN_ID', lease.domain_id)
            kill_process_groups_of(orphans)
        text = output.decode('utf-8', 'replace')
        assert process.returncode == 0, text
        assert 'exited with code' not in text, text
        assert orphans == [], 'orphan node processes'
        return text
    finally:
        lease.release()


def _stopped_line(text):
    stopped = [line for line in text.splitlines() if line.startswith('[crane] stopped:')]
    assert stopped, text
    return stopped[0]


def test_crane_up_starts_all_nodes_and_leaves_no_orphans():
    """Every node starts; ``kill -INT`` stops them all (also with SIGINT ignored at start).

    A shell script's ``crane up &`` starts it with SIGINT ignored; it installs its own
    handler, so the SIGINT still stops the lab (``--duration 300`` would end it later).
    """
    started = time.monotonic()
    text = _run_crane_up('--duration', '300', interrupt_after_s=12)
    assert time.monotonic() - started < 45, 'SIGINT did not stop crane up:\n' + text
    names = [node.name for node in load_graph().select(simulation=True)]
    for name in names:
        assert ('[%s] ' % name) in text, 'no output of node %s:\n%s' % (name, text)
    stopped = _stopped_line(text)
    for name in names:
        assert '%s (0)' % name in stopped, stopped
    # the nodes stop together: stopped one after the other (controllers first), the plant
    # logged a command timeout on the way down
    assert 'command timeout' not in text, text


def test_crane_up_composed_hosts_every_node_in_one_process():
    """``crane up --composed``: one container process, every node up, a clean stop."""
    text = _run_crane_up('--composed', '--duration', '8')
    namespace = load_graph().namespace.strip('/')
    for node in load_graph().select(simulation=True):
        # each node's start-up line, from the one container process
        assert '[container] ' in text and '[%s.%s]: %s up' % (
            namespace, node.name, node.name) in text, 'node %s did not start:\n%s' % (
                node.name, text)
    assert _stopped_line(text) == '[crane] stopped: container (0)', text


def test_composed_nodes_look_the_same_from_outside(ros_graph):
    """The container's nodes: their names, topics and live parameter sets, over ROS.

    What a user does with ``ros2 node list``, ``ros2 topic echo`` and ``ros2 param set``:
    a gain set on the composed position controller takes effect, an invalid one is
    rejected with a reason and the old value stays.
    """
    from sensor_msgs.msg import JointState

    from crane_bringup.launcher import executable_path
    graph = load_graph()
    expected = [node.name for node in graph.select(simulation=True, skip=('teleop',))]
    ros_graph.start_process([executable_path('crane_bringup', 'container'), '--preset', 'lab',
                             '--skip', 'teleop'], label='container')
    joints = ros_graph.collect(JointState, graph.namespace + '/joint_states')
    # after the estimator's warm-up (0.5 s) both arm joints are in every message
    ros_graph.spin_until(
        lambda: joints.last is not None
        and {'lower_arm_joint', 'upper_arm_joint'} <= set(joints.last.name),
        30.0, 'arm joints on joint_states from the composed estimator')
    ros_graph.spin_until(
        lambda: set(expected) <= {name for name, namespace
                                  in ros_graph.node.get_node_names_and_namespaces()
                                  if namespace == graph.namespace},
        10.0, 'every composed node in the graph')
    controller = graph.namespace + '/position_controller'
    assert [r.successful for r in ros_graph.set_parameters(controller, {'gains.k_i': 40.0})] \
        == [True]
    rejected = ros_graph.set_parameters(controller, {'gains.k_i': -1.0})
    assert not rejected[0].successful and rejected[0].reason
    assert ros_graph.get_parameters(controller, ['gains.k_i']) == {'gains.k_i': 40.0}
    [process] = ros_graph.processes
    assert process.alive(), ros_graph.logs()
