<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The lab's Fast DDS profile on UDP alone, on the loopback interface: an option for the
  real lab, not the default.  Use it with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
  (crane_bringup.domains.udp_loopback_environment does both):

    export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
    export FASTRTPS_DEFAULT_PROFILES_FILE=$(ros2 pkg prefix crane_bringup)/share/crane_bringup/config/fastdds_udp_loopback.xml

  Why: under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps (8.4.3, Fast DDS 2.14.5)
  runs the shared-memory transport next to UDP, and a participant that joins the running
  lab (a restarted node, a `ros2 topic echo`) can then block every publish() of the running
  nodes for ~0.33 s (bench/bench_join_stall.py; crane_bringup README).  LOCALHOST ignores
  the transports of a profile, so this one needs SUBNET; the interface whitelist and the
  127.0.0.1 initial peer keep it on this host all the same.

  The discovery timing is that of fastdds_discovery.xml (a test keeps them equal).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profile">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>crane_udpv4_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="crane_lab_udp_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>crane_udpv4_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
        <discovery_config>
          <initialAnnouncements>
            <count>40</count>
            <period><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
