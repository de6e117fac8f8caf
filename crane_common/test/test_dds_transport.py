"""The lab's Fast DDS settings follow the discovery range; a user's profile wins."""

import json
import xml.etree.ElementTree as ElementTree

import pytest

from crane_common.dds_transport import (apply_lab_transport, discovery_range,
                                        lab_transport_changes, ORIGINAL_VARIABLE,
                                        profile_xml, PROFILE_VARIABLES, static_peers,
                                        user_environment)

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profile}'


def _rtps(text):
    return ElementTree.fromstring(text.encode()).find('%sparticipant/%srtps' % (NS, NS))


def _addresses(locators):
    return [(locator.find('%sudpv4/%saddress' % (NS, NS)).text
             if locator.find('%sudpv4/%saddress' % (NS, NS)) is not None else None)
            for locator in locators.findall(NS + 'locator')]


@pytest.mark.parametrize('env, expected', [
    ({}, 'SUBNET'), ({'ROS_AUTOMATIC_DISCOVERY_RANGE': ''}, 'SUBNET'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'localhost'}, 'LOCALHOST'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}, 'SUBNET'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'}, 'OFF'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'bogus'}, 'LOCALHOST'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_LOCALHOST_ONLY': '1'}, 'LOCALHOST')])
def test_discovery_range_as_rcl_reads_it(env, expected):
    assert discovery_range(env) == expected


def test_the_profile_has_one_udpv4_transport_and_no_builtin_ones():
    for text in (profile_xml(), profile_xml(localhost=True)):
        root = ElementTree.fromstring(text.encode())
        descriptors = root.findall('%stransport_descriptors/%stransport_descriptor' % (NS, NS))
        assert [d.find(NS + 'type').text for d in descriptors] == ['UDPv4']
        assert descriptors[0].find(NS + 'interfaceWhiteList') is None   # every interface
        rtps = _rtps(text)
        assert rtps.find(NS + 'useBuiltinTransports').text == 'false'
        assert rtps.find('%suserTransports/%stransport_id' % (NS, NS)).text == \
            descriptors[0].find(NS + 'transport_id').text
        assert rtps.find(NS + 'defaultUnicastLocatorList') is None      # nothing pinned
        initial = rtps.find('%sbuiltin/%sdiscovery_config/%sinitialAnnouncements'
                            % (NS, NS, NS))
        assert int(initial.find(NS + 'count').text) == 40


def test_subnet_keeps_the_discovery_of_rmw_fastrtps():
    builtin = _rtps(profile_xml()).find(NS + 'builtin')
    assert builtin.find(NS + 'initialPeersList') is None
    assert builtin.find(NS + 'metatrafficUnicastLocatorList') is None


def test_localhost_discovery_is_unicast_to_127_0_0_1_and_the_static_peers():
    builtin = _rtps(profile_xml(localhost=True, peers=['10.1.2.3'])).find(NS + 'builtin')
    assert _addresses(builtin.find(NS + 'initialPeersList')) == ['127.0.0.1', '10.1.2.3']
    assert _addresses(builtin.find(NS + 'metatrafficUnicastLocatorList')) == [None]
    assert builtin.find(NS + 'metatrafficMulticastLocatorList') is None


def test_localhost_becomes_subnet_with_the_localhost_profile(tmp_path):
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '127.0.0.2',
           'ROS_DOMAIN_ID': '7'}
    path = apply_lab_transport(env, str(tmp_path))
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert 'ROS_STATIC_PEERS' not in env
    assert all(env[name] == path for name in PROFILE_VARIABLES)
    text = open(path).read()
    assert text == profile_xml(localhost=True, peers=['127.0.0.2'])
    assert json.loads(env[ORIGINAL_VARIABLE]) == {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '127.0.0.2',
        'ROS_LOCALHOST_ONLY': None, PROFILE_VARIABLES[0]: None, PROFILE_VARIABLES[1]: None}
    # applied twice: the same; a child gets the user's environment back
    assert apply_lab_transport(env, str(tmp_path)) == path
    assert user_environment(env) == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                                     'ROS_STATIC_PEERS': '127.0.0.2', 'ROS_DOMAIN_ID': '7'}


def test_subnet_and_unset_ranges_only_get_the_profile(tmp_path):
    for env in ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': 'x.example'},
                {}):
        before = dict(env)
        changes = lab_transport_changes(env, str(tmp_path))
        assert set(changes) == set(PROFILE_VARIABLES)
        assert open(changes[PROFILE_VARIABLES[0]]).read() == profile_xml()
        assert env == before


def test_a_profile_file_of_the_user_wins(tmp_path):
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
           'FASTDDS_DEFAULT_PROFILES_FILE': '/home/me/dds.xml'}
    before = dict(env)
    assert apply_lab_transport(env, str(tmp_path)) is None
    assert env == before
    assert list(tmp_path.iterdir()) == []


def test_static_peers_are_resolved_and_a_bad_name_is_named():
    assert static_peers({'ROS_STATIC_PEERS': ' 10.0.0.1;localhost;'}) == ['10.0.0.1',
                                                                          '127.0.0.1']
    with pytest.raises(ValueError, match='no-such-host.invalid'):
        static_peers({'ROS_STATIC_PEERS': 'no-such-host.invalid'})
