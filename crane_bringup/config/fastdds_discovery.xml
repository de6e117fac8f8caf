<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the crane lab's node graphs (crane up, crane scenario, the tests,
  the benchmarks).  Applied through FASTRTPS_DEFAULT_PROFILES_FILE by crane_bringup.domains
  when the environment names no profile file of its own; everything not set here keeps the
  Fast DDS default, and rmw_fastrtps still applies ROS_AUTOMATIC_DISCOVERY_RANGE on top.

  Discovery timing.  With the defaults (5 initial announcements 100 ms apart, then one every
  3 s) two nodes started about a second apart often found each other only at the next
  periodic announcement - measured 2.4 s (reader side) and 3.1 s (writer side) between the
  estimator and the position controller - so sample 0 of a lockstep run was lost on that
  link and the plant waited its lockstep_timeout (2 s) in 6 of 6 lab-preset runs of the test
  suite.  With 20 announcements and a 1 s period the pair matched within 10-60 ms and 1 of 7
  runs still stalled; with 40 (4 s of start-up) and a 0.5 s period none of 7.

  User data on UDP, 127.0.0.1.  Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps
  (8.4.3, Fast DDS 2.14.5) runs the shared-memory transport next to UDP and ignores the
  transports of a profile (and FASTDDS_BUILTIN_TRANSPORTS).  Through shared memory, a
  participant joining the running lab (a restarted node, a `ros2 topic echo`) blocked every
  publish() of the running nodes for ~0.33 s in a third of the joins, and a SIGKILLed
  reader could block its writers for up to ~1 s (the send-resources mutex of the
  participant, held while the shared-memory channel is opened / checked: py-spy stack in
  RTPSWriter::send_nts).  The default unicast locator below makes every endpoint announce
  a UDPv4 locator on 127.0.0.1 only, so user data between processes that use this profile
  never takes the shared-memory path: 1 of 24 joins above 100 ms (180 ms) against 2 of 6
  (bench/bench_join_stall.py).  Give a monitoring tool the same profile (export the two
  variables in its shell), or its readers announce shared memory and the stall is back.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profile">
  <participant profile_name="crane_lab_discovery" is_default_profile="true">
    <rtps>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
      <builtin>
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
