<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS discovery timing for the crane lab's node graphs (crane up, crane scenario, the
  tests).  Applied through FASTRTPS_DEFAULT_PROFILES_FILE by crane_bringup.domains when the
  environment names no profile file of its own; everything not set here keeps the Fast DDS
  default, and rmw_fastrtps still applies ROS_AUTOMATIC_DISCOVERY_RANGE on top.

  Why: with the defaults (5 initial announcements 100 ms apart, then one every 3 s) two
  nodes started about a second apart often found each other only at the next periodic
  announcement - measured 2.4 s (reader side) and 3.1 s (writer side) between the estimator
  and the position controller - so sample 0 of a lockstep run was lost on that link and the
  plant waited its lockstep_timeout (2 s) in 6 of 6 lab-preset runs of the test suite.  With
  20 announcements and a 1 s period the pair matched within 10-60 ms and 1 of 7 runs still
  stalled; with 40 (4 s of start-up) and a 0.5 s period none of 7.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profile">
  <participant profile_name="crane_lab_discovery" is_default_profile="true">
    <rtps>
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
