"""Leased domains' environments carry the lab's Fast DDS discovery profile."""

import xml.etree.ElementTree as ElementTree

from crane_bringup.domains import (discovery_profile_path, PROFILE_VARIABLES, ros_environment,
                                   udp_loopback_environment, with_discovery_profile)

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


def test_the_udp_loopback_profile_is_udp_alone_on_127_0_0_1_with_the_same_discovery():
    path = discovery_profile_path('fastdds_udp_loopback.xml')
    assert path is not None and path.endswith('config/fastdds_udp_loopback.xml')
    root = ElementTree.parse(path).getroot()
    descriptors = root.findall('%stransport_descriptors/%stransport_descriptor' % (NS, NS))
    assert [d.find(NS + 'type').text for d in descriptors] == ['UDPv4']
    assert [a.text for a in descriptors[0].iter(NS + 'address')] == ['127.0.0.1']
    rtps = root.find('%sparticipant/%srtps' % (NS, NS))
    assert rtps.find(NS + 'useBuiltinTransports').text == 'false'
    assert [t.text for t in rtps.iter(NS + 'transport_id')] == [
        descriptors[0].find(NS + 'transport_id').text]
    peers = [a.text for a in rtps.find(NS + 'builtin').find(
        NS + 'initialPeersList').iter(NS + 'address')]
    assert peers == ['127.0.0.1']
    assert _discovery_timing(path) == _discovery_timing(discovery_profile_path())


def test_udp_loopback_environment_is_subnet_with_that_profile():
    env = udp_loopback_environment(151, base={'PATH': '/usr/bin'})
    path = discovery_profile_path('fastdds_udp_loopback.xml')
    assert all(env[name] == path for name in PROFILE_VARIABLES)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert env['ROS_DOMAIN_ID'] == '151'


PROBE = '''
import rclpy, sys
rclpy.init()
node = rclpy.create_node('shm_probe')
ports = sorted(set(line.split()[-1] for line in open('/proc/self/maps')
                   if '/dev/shm/fastrtps_port' in line))
print(len(ports))
node.destroy_node()
rclpy.shutdown()
'''


def test_localhost_runs_the_shared_memory_transport_whatever_the_profile_says():
    """The README's claim: under LOCALHOST the SHM transport is on, a profile cannot stop it.

    A participant started with the UDP-only profile but LOCALHOST discovery still maps
    Fast DDS shared-memory ports (rmw_fastrtps installs the transport).  If an rmw update
    changes this, the crane_bringup README's section on the join stall needs revisiting.
    """
    import subprocess
    import sys

    from crane_bringup.domains import DomainLease
    lease = DomainLease()
    try:
        env = ros_environment(lease.domain_id)
        path = discovery_profile_path('fastdds_udp_loopback.xml')
        for name in PROFILE_VARIABLES:
            env[name] = path
        env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
        out = subprocess.run([sys.executable, '-c', PROBE], env=env, capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        assert int(out.stdout.split()[-1]) > 0, out.stdout
    finally:
        lease.release()
