<?xml version="1.0" encoding="UTF-8" ?>
<!-- Loopback-only Fast DDS profile: used by every test, the demo and CI.
     Discovery and data never leave 127.0.0.1 (UDPv4 restricted to the
     loopback interface, unicast initial peers on 127.0.0.1, shared memory).
     Pass it with FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.9 ignores
     FASTDDS_DEFAULT_PROFILES_FILE) or asered/ase-client --profile. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>shm_loopback</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="ase_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>shm_loopback</transport_id>
          <transport_id>udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
