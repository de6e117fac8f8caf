"""Lab nodes on two hosts of the lab network talk: two network namespaces, one veth link.

Two namespaces made for this test (``ip netns``; needs root and iproute2, and fails
loudly without them), joined by a veth pair with 10.224.0.1/24 and 10.224.0.2/24: two
hosts on one subnet, with only their loopback besides.  In each a process starts as every
lab node does (``crane_common.node_run.init_rclpy``: the lab's Fast DDS settings,
no profile exported); one publishes, the other must receive, in each direction:

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``: multicast discovery over the link;
* ``LOCALHOST`` with ``ROS_STATIC_PEERS`` naming the other host: unicast discovery;
* ``LOCALHOST`` without peers: nothing may cross (the range is kept).

The namespaces and the link are removed in a ``finally``.
"""

import os
import shutil
import subprocess
import sys
import uuid

from crane_bringup.domains import DomainLease, lab_child_environment
import pytest

pytestmark = [pytest.mark.ros]

NODE = '''
import sys, time
from crane_common.node_run import init_rclpy
import rclpy
from std_msgs.msg import String
role, seconds, text = sys.argv[1], float(sys.argv[2]), sys.argv[3]
init_rclpy()
node = rclpy.create_node('multi_host_' + role)
got = []
if role == 'pub':
    publisher = node.create_publisher(String, 'multi_host_probe', 10)
else:
    node.create_subscription(String, 'multi_host_probe', lambda m: got.append(m.data), 10)
end = time.monotonic() + seconds
while time.monotonic() < end and not got:
    if role == 'pub':
        publisher.publish(String(data=text))
    rclpy.spin_once(node, timeout_sec=0.05)
print(got[0] if got else 'NOTHING')
node.destroy_node()
rclpy.shutdown()
'''
ADDRESSES = ('10.224.0.1', '10.224.0.2')


def _ip(*args):
    result = subprocess.run(['ip'] + list(args), capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, 'ip %s: %s' % (' '.join(args), result.stderr.strip())


@pytest.fixture
def two_hosts():
    """Yield the names of two namespaces linked by a veth pair (removed afterwards)."""
    assert shutil.which('ip'), 'iproute2 (ip) is needed for the two-host test'
    assert os.geteuid() == 0, 'the two-host test makes network namespaces: run it as root'
    tag = uuid.uuid4().hex[:6]
    hosts = ('crane_a_' + tag, 'crane_b_' + tag)
    links = ('cra' + tag, 'crb' + tag)
    made = []
    try:
        for host in hosts:
            _ip('netns', 'add', host)
            made.append(host)
        _ip('link', 'add', links[0], 'type', 'veth', 'peer', 'name', links[1])
        for host, link, address in zip(hosts, links, ADDRESSES):
            _ip('link', 'set', link, 'netns', host)
            _ip('-n', host, 'addr', 'add', address + '/24', 'dev', link)
            _ip('-n', host, 'link', 'set', 'lo', 'up')
            _ip('-n', host, 'link', 'set', link, 'up')
            _ip('-n', host, 'route', 'add', 'default', 'dev', link)
        yield hosts
    finally:
        for host in made:           # deleting a namespace deletes its end of the pair
            subprocess.run(['ip', 'netns', 'delete', host], capture_output=True, timeout=30)


def _talk(hosts, env_of, seconds=12.0):
    """Publish in hosts[0], subscribe in hosts[1]; return what the subscriber printed."""
    command = [sys.executable, '-c', NODE]
    publisher = subprocess.Popen(
        ['ip', 'netns', 'exec', hosts[0]] + command + ['pub', str(seconds + 2.0), 'hello'],
        env=env_of(0), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        start_new_session=True)
    try:
        subscriber = subprocess.run(
            ['ip', 'netns', 'exec', hosts[1]] + command + ['sub', str(seconds), '-'],
            env=env_of(1), capture_output=True, text=True, timeout=seconds + 60.0)
        assert subscriber.returncode == 0, subscriber.stderr
        return subscriber.stdout.split()[-1]
    finally:
        publisher.kill()
        publisher.wait(10.0)


def _environment(domain_id, discovery, peer=None):
    env = lab_child_environment(os.environ)
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                 'ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY'):
        env.pop(name, None)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE=discovery,
               PYTHONUNBUFFERED='1')
    if peer:
        env['ROS_STATIC_PEERS'] = peer
    return env


@pytest.mark.parametrize('forward', [True, False], ids=['a_to_b', 'b_to_a'])
def test_nodes_on_two_hosts_talk_under_subnet(two_hosts, forward):
    hosts = two_hosts if forward else two_hosts[::-1]
    lease = DomainLease()
    try:
        assert _talk(hosts, lambda i: _environment(lease.domain_id, 'SUBNET')) == 'hello'
    finally:
        lease.release()


def test_localhost_with_static_peers_talks_and_without_them_stays_on_the_host(two_hosts):
    lease = DomainLease()
    try:
        def with_peers(i):
            return _environment(lease.domain_id, 'LOCALHOST', peer=ADDRESSES[1 - i])
        assert _talk(two_hosts, with_peers) == 'hello'
        assert _talk(two_hosts, lambda i: _environment(lease.domain_id, 'LOCALHOST'),
                     seconds=6.0) == 'NOTHING'
    finally:
        lease.release()
