<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the aibo-gait command and the test suite: discovery and data on this
  machine only, every DDS socket bound to 127.0.0.1.

  aibo-gait points FASTRTPS_DEFAULT_PROFILES_FILE here when discovery is LOCALHOST (the
  default) and the user has not configured DDS themselves, and hands its processes
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: with LOCALHOST, rmw_fastrtps_cpp adds a
  shared-memory and an unrestricted UDPv4 transport of its own, which bind on 0.0.0.0 and on
  every interface; with SYSTEM_DEFAULT it leaves the participant as this profile makes it.
  docs/design.md ("DDS settings") describes when it applies.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>aibo_gait_udp_loopback</transport_id>
      <type>UDPv4</type>
      <!-- receiving and sending sockets are bound to this address only -->
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <!-- the initial peer 127.0.0.1 stands for the ports of participant ids 0..119: the
           whole port block of a domain (7400 + 250 * domain + 10 + 2 * id), so every
           participant on this machine is announced to, however many there are -->
      <maxInitialPeersRange>120</maxInitialPeersRange>
      <!-- every sample goes over UDP (no shared memory): with the kernel's default 208 KB
           a 20-evaluation learn run lost 0 to 163 of its ~43 000 datagrams to full receive
           buffers (reliable topics resend them after the next heartbeat), with 4 MB none;
           the kernel caps the size at net.core.rmem_max -->
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>

  <participant profile_name="aibo_gait_loopback" is_default_profile="true">
    <rtps>
      <builtin>
        <!-- discovery by unicast on loopback: a unicast locator and no multicast one, so
             no socket joins a multicast group -->
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator>
          <udpv4>
            <address>127.0.0.1</address>
          </udpv4>
        </locator>
      </defaultUnicastLocatorList>
      <userTransports>
        <transport_id>aibo_gait_udp_loopback</transport_id>
      </userTransports>
      <!-- no shared memory and no unrestricted UDPv4 (FASTDDS_BUILTIN_TRANSPORTS is not read) -->
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
