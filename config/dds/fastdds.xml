<?xml version="1.0" encoding="UTF-8" ?>
<!-- The nanopos graph's Fast DDS profile (FASTRTPS_DEFAULT_PROFILES_FILE, set by
     scripts/env.sh and the launcher unless already set; docs/reliability.md). Everything else
     stays at rmw_fastrtps' defaults, and the ROS QoS of each topic is applied on top.
     - Writers heartbeat every 50 ms instead of 3 s: a node that ends learns within 50 ms that
       its readers have everything (its shutdown waited up to 3 s a publisher).
     - Participants announce themselves every 0.5 s instead of 3 s: a tool that joins a running
       graph (nanopos topic list, node list) misses the nodes' first answer to its own
       announcement (sent before it listens) and otherwise heard of them only 3 s later.
     - Processes talk over UDP on the loopback only, not Fast DDS's shared memory: a node
       restarted after a crash (SIGKILL) reopens the dead one's shared-memory port, and in 4 of
       8 restarts it heard nothing, so the graph never saw it again (Fast DDS 2.14; 8 of 8
       came back over UDP). Nodes composed in one process still hand over in-process. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>nanopos_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="nanopos_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>nanopos_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="nanopos_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
