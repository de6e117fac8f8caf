"""Parameter fuzzing: every declared parameter of every lab node, over the ROS services.

All lab nodes run in one graph (real time, as bringup starts them).  For each node
the test lists its parameters (rcl_interfaces ListParameters), describes them
(DescribeParameters) and reads them (GetParameters) through rclpy's
``AsyncParameterClient``, then for every parameter that is not read-only (and not
``use_sim_time`` / rclpy's own ``qos_overrides.*`` / ``start_type_description_service``):

* every invalid value from :func:`crane_bringup.testing.fuzzing.invalid_parameter_values`
  (wrong type, array for scalar and back, NaN/+-Inf, just outside the descriptor's
  range) is rejected with a non-empty reason and the value read back is the old one;
* random valid values (:func:`~crane_bringup.testing.fuzzing.valid_parameter_values`: same
  type, within the range) are tried; at least one must be accepted (a value may be
  refused with a reason by a cross-parameter constraint, e.g. the plant's
  frequency / physics_dt) and every accepted one reads back; then the original
  value is restored (must be accepted).

``preset`` and ``crane_parameters`` restart models: they get invalid values only
(an unknown preset, a missing file, wrong types).
"""

import random
import time
import zlib

from crane_bringup.testing import RosTestGraph
from crane_bringup.testing.fuzzing import (invalid_parameter_values, lab_entries,
                                           LAB_NODES, start_entry, valid_parameter_values,
                                           values_equal)
import pytest
from rclpy.parameter import Parameter, parameter_value_to_python

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.realtime]

NAMESPACE = '/crane'
SEED = 7
VALID_TRIES = 4
SKIP = ('use_sim_time', 'start_type_description_service')
INVALID_ONLY = {
    'preset': [('unknown preset', 'moon'), ('empty preset', ''), ('double for string', 1.0)],
    'crane_parameters': [('missing file', '/nonexistent/crane.yaml'),
                         ('bool for string', True)],
}


@pytest.fixture(scope='module')
def lab_graph(tmp_path_factory):
    """All installed lab nodes in one private domain (module scope: started once)."""
    graph = RosTestGraph(log_dir=str(tmp_path_factory.mktemp('parameter_fuzzing')))
    try:
        entries = lab_entries()
        for entry in entries.values():
            start_entry(graph, entry, NAMESPACE)
        graph.entries = entries
        yield graph
    finally:
        print(graph.logs())
        graph.close()


class ParameterSession:
    """Blocking wrappers of an AsyncParameterClient on the graph's test node."""

    def __init__(self, graph, fqn):
        from rclpy.parameter_client import AsyncParameterClient
        self.graph = graph
        self.fqn = fqn
        self.client = AsyncParameterClient(graph.node, fqn)
        graph.spin_until(lambda: self.client.services_are_ready(), 20.0,
                         'parameter services of %s' % fqn)

    def _call(self, call, what, timeout=10.0):
        """Send ``call()``'s request; re-send an unanswered one every 2 s until ``timeout``.

        The server can drop a reply whose writer has not matched our reply reader yet
        ("failed to send response (timeout)", seen in CI on a loaded host); these
        requests are idempotent (RosTestGraph._parameter_call does the same).
        """
        deadline = time.monotonic() + timeout
        while True:
            attempt = min(2.0, max(0.1, deadline - time.monotonic()))
            try:
                return self.graph.spin_until_future(call(), attempt,
                                                    '%s on %s' % (what, self.fqn))
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise

    def names(self):
        """Return every parameter name (ListParameters, recursive)."""
        return sorted(self._call(self.client.list_parameters, 'list_parameters').result.names)

    def describe(self, names):
        """Return {name: ParameterDescriptor}."""
        response = self._call(lambda: self.client.describe_parameters(names),
                              'describe_parameters')
        return dict(zip(names, response.descriptors))

    def get(self, names):
        """Return {name: python value}."""
        response = self._call(lambda: self.client.get_parameters(names), 'get_parameters')
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}

    def set(self, name, value):
        """Set one parameter; return its SetParametersResult."""
        response = self._call(
            lambda: self.client.set_parameters([Parameter(name, value=value)]),
            'set_parameters')
        return response.results[0]


@pytest.mark.parametrize('node_name', [name for name, _ in LAB_NODES])
def test_parameters_reject_invalid_and_accept_valid_values(lab_graph, node_name):
    if node_name not in lab_graph.entries:
        pytest.skip('%s is not installed' % node_name)
    for process in lab_graph.processes:     # a node that died is reported by its own test
        if not process.alive():
            process.expected_exit = True
    fqn = '%s/%s' % (NAMESPACE, node_name)
    session = ParameterSession(lab_graph, fqn)
    names = [n for n in session.names()
             if n not in SKIP and not n.startswith('qos_overrides.')]
    descriptors = session.describe(names)
    values = session.get(names)
    rng = random.Random(SEED + zlib.crc32(node_name.encode()))
    failures = []
    counts = {'parameters': 0, 'read_only': 0, 'invalid': 0, 'accepted': 0, 'refused': 0}
    for name in names:
        descriptor = descriptors[name]
        old = values[name]
        if descriptor.read_only:
            counts['read_only'] += 1
            continue
        counts['parameters'] += 1
        cases = INVALID_ONLY.get(name) or invalid_parameter_values(descriptor, old)
        for label, bad in cases:
            counts['invalid'] += 1
            result = session.set(name, bad)
            now = session.get([name])[name]
            if result.successful:
                failures.append('%s: %s=%r (%s) was accepted' % (name, name, bad, label))
                session.set(name, old)
            elif not result.reason.strip():
                failures.append('%s: %s=%r (%s) rejected without a reason' % (
                    name, name, bad, label))
            if not values_equal(now, old):
                failures.append('%s: after rejecting %r (%s) the value is %r, was %r' % (
                    name, bad, label, now, old))
        if name in INVALID_ONLY:
            continue
        accepted, refusals = 0, []
        current = old
        for good in valid_parameter_values(descriptor, old, rng, VALID_TRIES):
            result = session.set(name, good)
            now = session.get([name])[name]
            if result.successful:
                accepted += 1
                if not values_equal(now, good):
                    failures.append('%s: %r accepted but reads back %r' % (name, good, now))
                current = now
            else:
                refusals.append('%r: %s' % (good, result.reason))
                if not result.reason.strip():
                    failures.append('%s: valid %r refused without a reason' % (name, good))
                if not values_equal(now, current):
                    failures.append('%s: refused %r but the value changed from %r to %r' % (
                        name, good, current, now))
        counts['accepted'] += accepted
        counts['refused'] += len(refusals)
        if accepted == 0:
            failures.append('%s (%s): no valid value accepted; refusals: %s' % (
                name, descriptor.description, '; '.join(refusals) or 'no candidates'))
        restore = session.set(name, old)
        if not restore.successful or not values_equal(session.get([name])[name], old):
            failures.append('%s: could not restore %r: %s' % (name, old, restore.reason))
    process = [p for p in lab_graph.processes if p.label == node_name][0]
    if not process.alive():
        failures.append('%s died (exit %s):\n%s' % (
            node_name, process.returncode, process.log_text(3000)))
        process.expected_exit = True
    print('%s: %s' % (node_name, counts))
    assert counts['parameters'] > 0, '%s declares no settable parameter' % node_name
    assert not failures, '\n'.join(failures)
