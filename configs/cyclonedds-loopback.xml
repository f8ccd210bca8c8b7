<?xml version="1.0" encoding="UTF-8" ?>
<!-- MotionTrack's default Cyclone DDS configuration: every packet stays on
     the loopback interface (unicast discovery through 127.0.0.1, no
     multicast). The server and clients use it when no CYCLONEDDS_URI is
     given; reaching other machines is an explicit, opt-in network profile. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" />
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1" />
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
