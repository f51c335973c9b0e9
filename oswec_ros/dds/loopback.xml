<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the twin when ROS 2 discovery is LOCALHOST (oswec_ros/rosenv.py):
     every transport on the loopback interface (shared memory, UDP on 127.0.0.1 only),
     discovery through unicast peers on 127.0.0.1 (up to 32 participants: ROS processes),
     no multicast listener. Interoperates with any ROS 2 process on this machine whose
     discovery range is LOCALHOST or SUBNET. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>oswec_loopback_udp</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>oswec_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="oswec_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>oswec_shm</transport_id>
        <transport_id>oswec_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
