"""Every lab node reports its health on /diagnostics within 3 s of its start.

The graph is the one of ``crane up`` (``nodes.yaml``, plus lab nodes installed but
not yet listed); each node is started in turn in a private domain, and its first
``diagnostic_msgs/DiagnosticStatus`` must arrive within
:data:`DIAGNOSTICS_DEADLINE_S` of the start, named after the node's fully-qualified
name, with a valid level and the ``crane_lab`` hardware id.  When DDS discovery of
the node takes longer than that (a loaded host), the node gets one diagnostics
period plus margin (:data:`DISCOVERY_GRACE_S`) from the moment the test node
discovers its /diagnostics publisher: a publication nobody has matched yet cannot
be observed; a node must be up (discovered) within :data:`STARTUP_LIMIT_S`.
"""

import time

from crane_bringup.testing.fuzzing import DiagnosticsMonitor, LAB_NODES, lab_entries, start_entry
from diagnostic_msgs.msg import DiagnosticArray
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

NAMESPACE = '/crane'
DIAGNOSTICS_DEADLINE_S = 3.0
DISCOVERY_GRACE_S = 1.5     # NodeDiagnostics period (1 s) + margin after DDS discovery
STARTUP_LIMIT_S = 10.0      # a node must at least be up (discovered) within this time


def _publishes_diagnostics(node, name):
    return any(info.node_name == name and info.node_namespace == NAMESPACE
               for info in node.get_publishers_info_by_topic('/diagnostics'))


def test_every_node_publishes_diagnostics_within_3_s_of_start(ros_graph):
    entries = lab_entries()
    assert 'plant' in entries, 'the plant is not installed'
    monitor = DiagnosticsMonitor(time.monotonic)
    ros_graph.collect(DiagnosticArray, '/diagnostics', 50).subscription.callback = monitor
    failures = []
    report = []
    for name, entry in entries.items():
        fqn = '%s/%s' % (NAMESPACE, name)
        started = time.monotonic()
        process = start_entry(ros_graph, entry, NAMESPACE)
        discovered = None
        while fqn not in monitor.first_seen and process.alive():
            now = time.monotonic()
            if discovered is None and _publishes_diagnostics(ros_graph.node, name):
                discovered = now
            if discovered is None:
                # not even discovered: the process is still starting (a loaded host)
                deadline = started + STARTUP_LIMIT_S
            else:
                # a publication nobody matched yet cannot be observed: after a late
                # discovery the node gets one diagnostics period plus margin
                deadline = max(started + DIAGNOSTICS_DEADLINE_S, discovered + DISCOVERY_GRACE_S)
            if now > deadline:
                break
            ros_graph.executor.spin_once(timeout_sec=0.02)
        if fqn not in monitor.first_seen:
            process.expected_exit = True   # reported here; do not abort the other waits
            state = 'running' if process.alive() else 'exited with code %s' % (
                process.returncode,)
            failures.append('%s (%s, %s): no /diagnostics status named %s within %.1f s of '
                            'start (names seen: %s)\n%s' % (
                                name, state, 'no /diagnostics publisher' if discovered is None
                                else '/diagnostics publisher seen after %.2f s' % (
                                    discovered - started),
                                fqn, DIAGNOSTICS_DEADLINE_S, sorted(monitor.first_seen),
                                process.log_text(1500)))
            continue
        delay = monitor.first_seen[fqn] - started
        status = monitor.latest[fqn]
        report.append('%s: first status after %.2f s (discovered after %s s): level %d %r'
                      % (name, delay, '%.2f' % (discovered - started) if discovered else '-',
                         status.level[0], status.message))
        if status.level[0] not in (0, 1, 2, 3):
            failures.append('%s: invalid level %r' % (name, status.level))
        if status.hardware_id != 'crane_lab':
            failures.append('%s: hardware_id %r, expected crane_lab' % (name,
                                                                        status.hardware_id))
    print('\n'.join(report))
    missing = [name for name, _ in LAB_NODES if name not in entries]
    if missing:
        print('not installed (not tested): %s' % ', '.join(missing))
    assert not failures, '\n'.join(failures)
