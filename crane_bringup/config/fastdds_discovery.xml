<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the crane lab under ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (or unset).

  The lab's processes do not read this file: each node process (ros_params.init_rclpy,
  the composed lab's container) and each lab tool with a participant generates the same
  profile at start-up (crane_common/dds_transport.py, profile_xml; test_domains.py
  keeps this copy equal to it) and points FASTRTPS_DEFAULT_PROFILES_FILE /
  FASTDDS_DEFAULT_PROFILES_FILE at it for itself, unless the environment names a profile
  file already (the user's wins).  Nothing needs exporting in a shell.

  * One UDPv4 transport on every interface, no built-in transports: no shared memory.
    A participant that joins with Fast DDS's defaults (ros2 topic echo in a plain shell)
    announces a shared-memory locator for its readers; a lab writer without the
    shared-memory transport ignores it and sends to the joiner's UDP locator, so it
    never waits for a shared-memory channel to the newcomer (those waits held every
    publish() of the participant for ~0.33 s).
  * Discovery timing: 40 initial announcements 100 ms apart (Fast DDS: 5), then one every
    0.5 s (3 s), so nodes started a second apart match within tens of milliseconds.
  * maxInitialPeersRange 32: the participants per host reached through a unicast
    initial peer (rmw_fastrtps's LOCALHOST value).

  Under LOCALHOST rmw_fastrtps replaces a profile's transports by its own shared-memory +
  UDPv4 pair, so a lab process then runs with the range SUBNET and a variant of this
  profile that adds what LOCALHOST means to rmw_fastrtps (no multicast, a metatraffic
  unicast locator, initial peers 127.0.0.1 and ROS_STATIC_PEERS).  Exporting this file
  yourself therefore only helps a tool of yours under SUBNET.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profile">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>crane_lab_udpv4</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="crane_lab" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>crane_lab_udpv4</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
        <initialAnnouncements><count>40</count><period><sec>0</sec><nanosec>100000000</nanosec></period></initialAnnouncements>
        <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
