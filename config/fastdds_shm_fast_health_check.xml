<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile: built-in transports (shared memory + UDPv4) with the
     shared-memory port health check timeout cut from 1000 ms to 20 ms.  Use:
     FASTRTPS_DEFAULT_PROFILES_FILE=config/fastdds_shm_fast_health_check.xml.
     Measured against the default by bench/kill_stall.py. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_fast_check</transport_id>
      <type>SHM</type>
      <healthy_check_timeout_ms>20</healthy_check_timeout_ms>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="pneumatic_default" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm_fast_check</transport_id>
        <transport_id>udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
