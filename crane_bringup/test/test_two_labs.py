"""Two labs in one ROS domain under their own namespaces do not hear each other (issue 24.9).

Two ``crane up --composed --namespace NS`` (one with ``--load 6``) run in one leased
domain: every topic of a lab's nodes is under its namespace (but the ROS-wide ones), a
reference sent to one moves only that one, and an estop on ``/crane_a/estop`` holds
lab a only.
"""

import math
import os
import sys

from crane_bringup.graph import load_graph
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.realtime]

GLOBAL_TOPICS = {'/rosout', '/parameter_events', '/diagnostics', '/clock'}
"""Topics every ROS node has whatever its namespace (absolute names of rclpy / the lab)."""
LOWER = 1
"""Index of the lower arm joint in sim/joint_states (base, lower, upper)."""


def _crane():
    crane = os.path.join(os.path.dirname(sys.executable), 'crane')
    if not os.access(crane, os.X_OK):
        from crane_bringup.launcher import executable_path
        crane = executable_path('crane_bringup', 'crane')
    return crane


def _topics_of_node(graph_node, name, namespace):
    topics = set()
    for query in (graph_node.get_publisher_names_and_types_by_node,
                  graph_node.get_subscriber_names_and_types_by_node):
        topics.update(topic for topic, _ in query(name, namespace))
    return topics


def test_two_labs_in_one_domain_do_not_hear_each_other(ros_graph):
    from crane_msgs.msg import ActuatorCurrents, ControllerStatus, JointReference
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    from crane_common.qos import latched_qos
    names = [node.name for node in load_graph().select(simulation=True)]
    for namespace, extra in (('/crane_a', []), ('/crane_b', ['--load', '6'])):
        ros_graph.start_process([_crane(), 'up', '--composed', '--namespace', namespace]
                                + extra, label='crane_up_' + namespace.strip('/'))
    labs = ('/crane_a', '/crane_b')
    truth = {ns: ros_graph.collect(JointState, ns + '/sim/joint_states') for ns in labs}
    joints = {ns: ros_graph.collect(JointState, ns + '/joint_states') for ns in labs}
    currents = {ns: ros_graph.collect(ActuatorCurrents, ns + '/io/actuator_currents')
                for ns in labs}
    status = {ns: ros_graph.collect(ControllerStatus, ns + '/position_controller/status')
              for ns in labs}
    ros_graph.spin_until(lambda: all(len(c) > 20 for c in currents.values())
                         and all(s.last is not None for s in status.values()),
                         60.0, 'both labs up (io/actuator_currents, controller status)')

    # every topic of a lab's nodes is under its namespace: nothing of a reaches b
    seen = ros_graph.node.get_node_names_and_namespaces()
    for namespace in labs:
        present = {name for name, ns in seen if ns == namespace}
        assert set(names) <= present, (namespace, seen)
        for name in names:
            foreign = {topic for topic in _topics_of_node(ros_graph.node, name, namespace)
                       if not topic.startswith(namespace + '/')} - GLOBAL_TOPICS
            assert not foreign, '%s/%s: %s' % (namespace, name, sorted(foreign))
    # each lab's currents come from its own controller, which reads its own joint_states
    for namespace in labs:
        writers = ros_graph.node.get_publishers_info_by_topic(namespace + '/io/actuator_currents')
        assert {(w.node_namespace, w.node_name) for w in writers} == {
            (namespace, 'position_controller')}
        readers = ros_graph.node.get_subscriptions_info_by_topic(namespace + '/joint_states')
        assert {r.node_namespace for r in readers} <= {namespace, '/'}, readers

    # ... and answers its own samples: each command carries the stamp of the joint_states
    # sample it was computed from (the lab's lockstep contract), one of its own lab's
    stamp = (lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
    for namespace in labs:
        own = {stamp(m) for m in joints[namespace].messages}
        # (the two collectors matched at slightly different times: compare where both ran)
        answered = [stamp(m) for m in currents[namespace].messages
                    if min(own) <= stamp(m) <= max(own)]
        assert answered and all(s in own for s in answered), (
            namespace, len(answered), len([s for s in answered if s not in own]))

    # --load 6 reached the plant and both controllers of lab b only
    for namespace, mass in (('/crane_a', 0.0), ('/crane_b', 6.0)):
        for node in ('plant', 'position_controller', 'winch_controller'):
            assert ros_graph.get_parameters(namespace + '/' + node, ['load_mass']) == {
                'load_mass': mass}, (namespace, node)

    # a reference sent to lab a moves lab a only
    start = {ns: truth[ns].last.position[LOWER] for ns in labs}
    reference = ros_graph.publisher(JointReference, '/crane_a/position_controller/reference')
    ros_graph.wait_for_subscribers(reference)
    target = start['/crane_a'] + math.radians(3.0)
    upper = truth['/crane_a'].last.position[LOWER + 1]
    message = JointReference(name=['lower_arm_joint', 'upper_arm_joint'],
                             position=[target, upper])

    def moved():
        reference.publish(message)
        return abs(truth['/crane_a'].last.position[LOWER] - start['/crane_a']) > 0.01
    ros_graph.spin_until(moved, 30.0, 'lab a moving to its reference')
    assert abs(truth['/crane_b'].last.position[LOWER] - start['/crane_b']) < 1e-3

    # an estop on /crane_a/estop holds lab a only
    estop = ros_graph.publisher(Bool, '/crane_a/estop', latched_qos())
    estop.publish(Bool(data=True))
    ros_graph.spin_until(lambda: status['/crane_a'].last.hold_reason == 'estop', 5.0,
                         'lab a holding on its estop')
    ros_graph.spin_until(lambda: len(currents['/crane_a']) and all(
        c == 0.0 for c in currents['/crane_a'].last.current), 2.0, 'zero currents in lab a')
    status['/crane_b'].clear()
    ros_graph.spin_for(1.0)
    assert status['/crane_b'].messages, 'lab b stopped publishing its status'
    assert all(s.hold_reason != 'estop' for s in status['/crane_b'].messages)
    for process in ros_graph.processes:
        assert process.alive(), ros_graph.logs()
