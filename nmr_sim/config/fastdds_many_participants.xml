<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for more than 32 ROS processes on one host with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (nmr_sim.fleet loads it above 32 processes:
  FASTRTPS_DEFAULT_PROFILES_FILE=<this file>). Discovery stays on localhost: rmw_fastrtps
  keeps 127.0.0.1 as the only initial peer and no multicast locators in LOCALHOST mode.

  1. maxInitialPeersRange 120. rmw_fastrtps uses 127.0.0.1 as the only initial peer, and
     Fast DDS announces a participant to the first maxInitialPeersRange participant ports
     of a peer only (32 as configured by the RMW): the 33rd and later processes of a domain
     never discover one another (measured: the 41st process of a domain saw 33 nodes).

  2. User data over UDPv4 on 127.0.0.1, not shared memory. In LOCALHOST mode rmw_fastrtps
     appends its own SHM and UDPv4 transports to the ones given here (so SHM cannot be
     removed from the transport list), but a participant only opens SHM ports for its
     default unicast locators: listing a single UDPv4 127.0.0.1 locator keeps user data off
     SHM. With 80 processes on 2 cores the SHM transport failed: "Failed init_port
     fastrtps_portN: open_and_lock_file failed" at start-up (port contention and stale
     segments in /dev/shm), and segments of processes killed in shutdown stay in /dev/shm.

  3. Infinite participant lease. Fast DDS 2.14 can deadlock a participant: the event
     thread's remote-participant lease check (PDP::check_remote_participant_liveliness)
     waits for the PDP mutex, while a receive thread holds it and, removing a remote
     endpoint, waits for the event thread (ResourceEvent::unregister_timer) - see
     eProsima/Fast-DDS#6502. Seen with gdb in a 20-robot fleet: plants stuck in
     destroy_node after "done", and robots whose lockstep stalled when other robots'
     processes exited. Without a lease there is no lease check timer. Processes that exit
     normally still announce their removal; one that is killed stays in the others' graph
     until they exit (fleet runs are short-lived).

  4. 4 MiB socket receive buffer (the kernel's rmem_max here; the default 208 KiB
     overflowed: UDP RcvbufErrors grew by millions during a fleet run).
-->
<profiles xmlns="http://www.eprosima.com">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_many_peers</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>120</maxInitialPeersRange>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="nmr_many_participants" is_default_profile="true">
    <rtps>
      <defaultUnicastLocatorList>
        <locator>
          <udpv4>
            <address>127.0.0.1</address>
          </udpv4>
        </locator>
      </defaultUnicastLocatorList>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>DURATION_INFINITY</sec>
          </leaseDuration>
        </discovery_config>
      </builtin>
      <userTransports>
        <transport_id>udp_many_peers</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
