"""Leased domains' environments carry the lab's Fast DDS discovery profile."""

import xml.etree.ElementTree as ElementTree

from crane_bringup.domains import (discovery_profile_path, DomainLease, PROFILE_VARIABLES,
                                   ros_environment, with_discovery_profile,
                                   write_profile_without_udp_locator)

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profile}'


def test_ros_environment_names_the_installed_discovery_profile():
    env = ros_environment(150, base={'PATH': '/usr/bin'})
    path = discovery_profile_path()
    assert path is not None and path.endswith('config/fastdds_discovery.xml')
    assert all(env[name] == path for name in PROFILE_VARIABLES)
    assert env['ROS_DOMAIN_ID'] == '150'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_a_profile_file_of_the_user_wins():
    env = with_discovery_profile({'FASTRTPS_DEFAULT_PROFILES_FILE': '/home/me/dds.xml'})
    assert env == {'FASTRTPS_DEFAULT_PROFILES_FILE': '/home/me/dds.xml'}


def test_the_profile_is_a_default_participant_profile_with_fast_announcements():
    root = ElementTree.parse(discovery_profile_path()).getroot()
    participant = root.find(NS + 'participant')
    assert participant.get('is_default_profile') == 'true'
    config = participant.find('%srtps/%sbuiltin/%sdiscovery_config' % (NS, NS, NS))
    initial = config.find(NS + 'initialAnnouncements')
    assert int(initial.find(NS + 'count').text) >= 20
    lease = config.find(NS + 'leaseAnnouncement')
    period_s = int(lease.find(NS + 'sec').text) + int(lease.find(NS + 'nanosec').text) * 1e-9
    assert 0.0 < period_s <= 1.0


def _discovery_timing(path):
    config = ElementTree.parse(path).getroot().find(
        '%sparticipant/%srtps/%sbuiltin/%sdiscovery_config' % (NS, NS, NS, NS))
    return ElementTree.tostring(config)


def test_the_profile_keeps_user_data_on_udp_127_0_0_1():
    """Every endpoint announces one UDPv4 locator on 127.0.0.1 (no shared-memory path)."""
    root = ElementTree.parse(discovery_profile_path()).getroot()
    rtps = root.find('%sparticipant/%srtps' % (NS, NS))
    locators = rtps.find(NS + 'defaultUnicastLocatorList').findall(NS + 'locator')
    assert len(locators) == 1
    assert [child.tag for child in locators[0]] == [NS + 'udpv4']
    assert locators[0].find('%sudpv4/%saddress' % (NS, NS)).text == '127.0.0.1'


PROBE = """
import rclpy
rclpy.init()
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


def test_with_the_profile_no_shared_memory_port_is_opened(tmp_path):
    """LOCALHOST: the profile keeps Fast DDS off shared-memory ports; without it, not.

    The second half is the reason for the first (config/fastdds_discovery.xml): under
    LOCALHOST rmw_fastrtps runs the shared-memory transport, and a participant with Fast
    DDS's default locators opens shared-memory ports (if an rmw update changes that, the
    profile's comment and the crane_bringup README need revisiting).
    """
    lease = DomainLease()
    try:
        env = ros_environment(lease.domain_id)
        assert _shared_memory_ports(env) == 0
        plain = write_profile_without_udp_locator(str(tmp_path / 'discovery_timing_only.xml'))
        assert ElementTree.parse(plain).getroot().find(
            '%sparticipant/%srtps/%sdefaultUnicastLocatorList' % (NS, NS, NS)) is None
        for name in PROFILE_VARIABLES:
            env[name] = plain
        assert _shared_memory_ports(env) > 0
    finally:
        lease.release()
