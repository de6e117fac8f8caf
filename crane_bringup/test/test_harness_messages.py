"""The harness's timeout messages say what the test node's subscriptions saw."""

import pytest
from std_msgs.msg import Bool

pytestmark = pytest.mark.ros


def test_a_timeout_names_every_collector_with_its_messages_and_matched_publishers(ros_graph):
    """A wait that times out tells "nothing published" from "never matched"."""
    silent = ros_graph.collect(Bool, '/crane_test/nobody_publishes')
    talking = ros_graph.collect(Bool, '/crane_test/published')
    publisher = ros_graph.publisher(Bool, '/crane_test/published')
    ros_graph.wait_for_subscribers(publisher, count_own=True)   # the reader is this node
    publisher.publish(Bool(data=True))
    ros_graph.wait_for_messages(talking, 1)
    with pytest.raises(AssertionError) as info:
        ros_graph.wait_for_messages(silent, 1, timeout=0.3)
    text = str(info.value)
    assert 'timed out after 0.3 s waiting for 1 message(s) on /crane_test/nobody_publishes' \
        in text
    assert '/crane_test/nobody_publishes: 0 message(s), 0 publisher(s) matched' in text
    assert '/crane_test/published: 1 message(s), 1 publisher(s) matched' in text
