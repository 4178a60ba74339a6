<?xml version="1.0" encoding="UTF-8"?>
<!-- A template for several machines: name the interface that connects them and list every
     machine's address as a peer (unicast discovery; no multicast needed). Give every process
     "profile FILE" and the same domain id. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="192.0.2.10"/>
        <Peer address="192.0.2.11"/>
        <Peer address="192.0.2.12"/>
      </Peers>
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
