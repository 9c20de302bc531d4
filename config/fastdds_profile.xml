<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant defaults for every bam node process (bam_msgs_py.run_node.use_bam_dds_profile
  points FASTRTPS_DEFAULT_PROFILES_FILE here unless you set your own profile file).

  Only the participant lease changes: a process that dies without saying goodbye (SIGKILL, a
  crash, a pulled cable) is dropped by its peers after 5 s instead of Fast DDS's default 20 s.
  That matters for the driver's one-commander rule: a killed controller's /bam/command publisher
  stays in the graph until its lease runs out, and the driver refuses the restarted controller
  until then (measured: 20.6 s with the default, 4.6 s with a 4 s lease). Announcements every
  second keep a 5 s lease safe through this VM's 150 ms stalls. Transports, discovery range
  (ROS_AUTOMATIC_DISCOVERY_RANGE) and QoS are left to rmw_fastrtps and the code.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="bam_default_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
