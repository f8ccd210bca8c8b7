<?xml version="1.0" encoding="UTF-8" ?>
<!-- MotionTrack's network profile (opt-in): servers, clients and gateways on
     several machines, one DDS domain. Select it with `dds.config` in the
     server's and the gateway's YAML, or CYCLONEDDS_URI=file://.../this-file
     for motiontrack-client. The loopback profile stays the default.

     Interface: by name, from MOTIONTRACK_DDS_INTERFACE (default eth0);
     Cyclone expands ${VAR:-default} when it reads the file. Use the
     interface of the cameras' network, never a public one.

     Discovery: SPDP multicast on the interface (239.255.0.1, Cyclone's
     default), so every host on the segment is found with nothing listed.
     Where multicast is not allowed, set AllowMulticast to false and list
     every host under Peers instead (unicast discovery), e.g.
       <Peers><Peer address="10.0.0.11"/><Peer address="10.0.0.12"/></Peers>

     Security: this profile alone authenticates nobody. Any program that
     reaches the segment can read tracks and send commands; use it only on
     a closed network, or with DDS Security (README, "Several machines"). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${MOTIONTRACK_DDS_INTERFACE:-eth0}" />
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
    </Discovery>
  </Domain>
</CycloneDDS>
