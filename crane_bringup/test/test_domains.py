"""Leased domains' environments; the lab's Fast DDS profile and what it changes."""

import os
import xml.etree.ElementTree as ElementTree

from crane_bringup.domains import (bare_environment, discovery_profile_path, DomainLease,
                                   lab_child_environment, ros_environment)
from crane_common.dds_transport import (apply_lab_transport, PROFILE_VARIABLES,
                                        profile_xml, write_profile)

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profile}'


def test_ros_environment_is_isolated_and_names_no_profile():
    """The node processes take the lab's settings themselves, as from a plain shell."""
    env = ros_environment(150, base={'PATH': '/usr/bin', 'ROS_STATIC_PEERS': 'other-host'})
    assert not any(name in env for name in PROFILE_VARIABLES)
    assert env['ROS_DOMAIN_ID'] == '150'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_STATIC_PEERS' not in env


def test_a_child_gets_the_users_environment_back(tmp_path):
    user = {'PATH': '/usr/bin', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    applied = dict(user)
    apply_lab_transport(applied, str(tmp_path))
    assert applied['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert lab_child_environment(applied) == user
    assert ros_environment(151, base=applied)['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert not any(name in ros_environment(151, base=applied) for name in PROFILE_VARIABLES)


def test_a_profile_file_of_the_user_is_passed_on():
    env = ros_environment(152, base={'FASTRTPS_DEFAULT_PROFILES_FILE': '/home/me/dds.xml'})
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == '/home/me/dds.xml'


def test_a_bare_environment_has_nothing_of_dds():
    env = bare_environment(153, base={'PATH': '/usr/bin', 'PYTHONPATH': '/x',
                                      'FASTRTPS_DEFAULT_PROFILES_FILE': '/a.xml',
                                      'ROS_STATIC_PEERS': 'h',
                                      'RMW_FASTRTPS_USE_QOS_FROM_XML': '1'})
    assert env == {'PATH': '/usr/bin', 'PYTHONPATH': '/x', 'ROS_DOMAIN_ID': '153',
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def _canonical(element):
    return (element.tag, (element.text or '').strip(), sorted(element.attrib.items()),
            [_canonical(child) for child in element if isinstance(child.tag, str)])


def test_the_installed_profile_is_the_one_the_nodes_generate_under_subnet():
    path = discovery_profile_path()
    assert path is not None and path.endswith('config/fastdds_discovery.xml')
    assert _canonical(ElementTree.parse(path).getroot()) == \
        _canonical(ElementTree.fromstring(profile_xml().encode()))


PROBE = """
import rclpy
from crane_common.node_run import init_rclpy
init_rclpy()
node = rclpy.create_node('shm_probe')
node.create_publisher(__import__('std_msgs.msg').msg.Bool, 'shm_probe', 10)
ports = sorted(set(line.split()[-1] for line in open('/proc/self/maps')
                   if '/dev/shm/fastrtps_port' in line))
print(len(ports))
node.destroy_node()
rclpy.shutdown()
"""


def _shared_memory_ports(env):
    import subprocess
    import sys
    out = subprocess.run([sys.executable, '-c', PROBE], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return int(out.stdout.split()[-1])


def test_a_lab_process_opens_no_shared_memory_port(tmp_path):
    """LOCALHOST: a process that starts as the nodes do opens no shared-memory port.

    The probe calls ``node_run.init_rclpy`` (every node's and the container's start-up).
    The second half is the reason (crane_common/dds_transport.py): with a profile of
    the user's in force the range stays LOCALHOST, rmw_fastrtps sets its own transports and
    the participant opens shared-memory ports, whatever the profile says.  If an rmw update
    changes that, dds_transport.py and the crane_bringup README need revisiting.
    """
    lease = DomainLease()
    try:
        env = ros_environment(lease.domain_id)
        assert _shared_memory_ports(env) == 0
        users = write_profile(profile_xml(), str(tmp_path))     # UDP only, but the user's
        for name in PROFILE_VARIABLES:
            env[name] = users
        assert _shared_memory_ports(env) > 0
    finally:
        lease.release()


def _container_shared_memory_ports(env):
    """Start the composed lab's container (``crane up --composed``); return its ports."""
    import signal
    import subprocess
    import time

    from crane_bringup.launcher import executable_path
    process = subprocess.Popen([executable_path('crane_bringup', 'container')], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)

    def sockets():
        fds = '/proc/%d/fd' % process.pid
        return sum(1 for fd in os.listdir(fds)
                   if os.readlink(os.path.join(fds, fd)).startswith('socket:'))
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and process.poll() is None and sockets() < 3:
            time.sleep(0.1)              # Fast DDS opens its UDP sockets with the participant
        time.sleep(1.0)
        assert process.poll() is None, process.communicate()[1]
        with open('/proc/%d/maps' % process.pid) as maps:
            return len(set(line.split()[-1] for line in maps if 'fastrtps_port' in line))
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(10.0)


def test_the_composed_labs_container_opens_no_shared_memory_port(tmp_path):
    """``crane up --composed``: the container takes the settings as every node does."""
    lease = DomainLease()
    try:
        env = ros_environment(lease.domain_id)
        assert _container_shared_memory_ports(env) == 0
        users = write_profile(profile_xml(), str(tmp_path))
        for name in PROFILE_VARIABLES:
            env[name] = users
        assert _container_shared_memory_ports(env) > 0
    finally:
        lease.release()
