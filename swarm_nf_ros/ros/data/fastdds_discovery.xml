<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant defaults for swarm_nf_ros runs on one machine.
     A participant re-announces itself every 0.25 s instead of every 3 s, so a node that joins a
     running system is discovered in well under a second (measured: 0-260 ms instead of 1.8-3 s),
     and a vanished one is dropped after 10 s. Used unless FASTRTPS_DEFAULT_PROFILES_FILE is set. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="swarm_nf_fast_announce" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>10</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!-- Reliable writers ask for acknowledgements every 50 ms instead of every 3 s, so a node that
       waits for its last messages to be acknowledged before it exits waits milliseconds. -->
  <data_writer profile_name="swarm_nf_fast_heartbeat" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
