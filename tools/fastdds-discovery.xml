<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS default participant profile of the GNC simulation (env.sh exports it as
     FASTRTPS_DEFAULT_PROFILES_FILE unless one is set already). It only shortens the discovery
     announcements: every participant announces itself every 0.5 s instead of every 3 s, so a
     participant whose first discovery exchange was lost (seen under load) is found within 0.5 s
     instead of 3 s; the lease stays at Fast DDS's default 20 s. The writers of the three rare
     topics whose delivery is waited for (wait_for_all_acked: the mission manager's /mission/phase
     and guidance's /servicer/impulse_command by gnc_sim.lockstep.publish_delivered, each node's
     final /diagnostics counts by gnc_sim.health, which without it hit its 1 s bound at every
     exit and, under load, let a run end before the recorder had the last counts) send their heartbeat every
     10 ms (default 3 s), and every reader answers a heartbeat at once (default 5 ms later): a
     reader acknowledges what it holds only when a heartbeat asks, so such a wait took ~2.9 s and
     takes ~10 ms (measured across two processes). Only those topics (rmw_fastrtps applies
     the profile named after a topic to its writers): a 10 ms heartbeat on every writer cost the
     mission ~20 % more CPU (docs/architecture.md). Everything else keeps its default
     (transports, the ROS_AUTOMATIC_DISCOVERY_RANGE set by rmw_fastrtps).
     docs/architecture.md, "Discovery". -->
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
  <data_writer profile_name="/diagnostics">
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
