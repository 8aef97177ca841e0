<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for more than 32 ROS processes on one host with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. In that mode rmw_fastrtps uses 127.0.0.1
  as the only initial peer, and Fast DDS announces a participant to the first
  maxInitialPeersRange participant ports of a peer only (32 as configured by the RMW):
  the 33rd and later processes of a domain never discover one another (measured: the
  41st process of a domain saw 33 nodes). This profile raises the range to 120 and keeps
  the builtin transports (UDPv4 and shared memory); discovery stays on localhost.
  Use: FASTRTPS_DEFAULT_PROFILES_FILE=<this file> (nmr_sim.fleet sets it).
-->
<profiles xmlns="http://www.eprosima.com">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_many_peers</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>120</maxInitialPeersRange>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>shared_memory</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="nmr_many_participants" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>udp_many_peers</transport_id>
        <transport_id>shared_memory</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
