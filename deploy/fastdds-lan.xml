<?xml version="1.0" encoding="UTF-8" ?>
<!-- LAN profile for a shared team server (NOT for tests or CI, which use
     fastdds-loopback.xml). Standard multicast discovery on the site network
     plus shared memory between processes on one host, large socket buffers for
     multi-megabyte models. Restrict it to your lab interface by adding an
     <interfaceWhiteList> with that interface's address, and add DDS Security
     (see DESIGN.md) when the network is shared. Use: asered --profile FILE. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_lan</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>shm_lan</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="ase_lan" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>shm_lan</transport_id>
          <transport_id>udp_lan</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
