<?xml version="1.0" encoding="UTF-8"?>
<!-- The GNC simulation's Fast DDS profile, written by gnc_sim.fastdds_profile (its docstring says
     why each setting): announcements every 0.5 s and 20 at start-up 100 ms apart (faster,
     sturdier discovery on one host); a 10 ms heartbeat on the writers whose delivery a node waits
     for (wait_for_all_acked: ~10 ms instead of ~2.9 s), named by topic; every reader answers a
     heartbeat at once. Everything else keeps Fast DDS's defaults. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="gnc_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>20</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="/diagnostics">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/mission/phase">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_writer profile_name="/servicer/impulse_command">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <data_reader profile_name="gnc_default_reader" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
