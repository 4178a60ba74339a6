<?xml version="1.0" encoding="UTF-8"?>
<!-- The embedded default: every process on this machine, loopback only, unicast discovery.
     A participant that stops sending is declared dead after 2 s (Discovery/LeaseDuration), which
     is how the coordinator notices a killed worker. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
