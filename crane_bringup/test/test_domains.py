"""Leased domains' environments carry the lab's Fast DDS discovery profile."""

import xml.etree.ElementTree as ElementTree

from crane_bringup.domains import (discovery_profile_path, PROFILE_VARIABLES, ros_environment,
                                   with_discovery_profile)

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
