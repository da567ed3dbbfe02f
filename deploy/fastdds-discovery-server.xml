<?xml version="1.0" encoding="UTF-8" ?>
<!-- Discovery through a Fast DDS Discovery Server, for sites where multicast
     is blocked or many servers and analysts share a domain (docs/team-server.md, "Many
     servers: a discovery server"). Every asered and ase-client with this
     profile is a CLIENT of the discovery server at DS_ADDRESS:11811, started
     on one machine with
         fast-discovery-server -i 0 -l DS_ADDRESS -p 11811
     (server id 0: the GUID prefix below). Replace DS_ADDRESS before use, and
     add an <interfaceWhiteList> with this host's site address to keep DDS
     off its other interfaces. No multicast:
     every participant talks to the discovery server and then to the peers it
     matches, by unicast. Shared memory between processes on one host. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_site</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>shm_host</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="ase_discovery_client" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>shm_host</transport_id>
          <transport_id>udp_site</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>DS_ADDRESS</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
