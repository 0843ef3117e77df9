<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS default participant profile of the GNC simulation (env.sh exports it as
     FASTRTPS_DEFAULT_PROFILES_FILE unless one is set already). It only shortens the discovery
     announcements: every participant announces itself every 0.5 s instead of every 3 s, so a
     participant whose first discovery exchange was lost (seen under load) is found within 0.5 s
     instead of 3 s; the lease stays at Fast DDS's default 20 s. Every reliable writer sends its
     heartbeat every 10 ms (default 3 s) and every reader answers one at once (default 5 ms
     later): a reader acknowledges what it holds only when a heartbeat asks, so
     gnc_sim.lockstep.publish_delivered (wait_for_all_acked: a phase change, an impulse command)
     took ~2.9 s and now takes ~10 ms (measured across two processes); the 0.2 s loop is no
     slower (bench, docs/architecture.md). Everything else keeps its default (transports, the
     ROS_AUTOMATIC_DISCOVERY_RANGE set by rmw_fastrtps). docs/architecture.md, "Discovery". -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="gnc_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>20</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="gnc_default_writer" is_default_profile="true">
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
