<?xml version="1.0" encoding="UTF-8"?>
<!-- The cluster profile with DDS Security: the same network settings as cyclonedds-cluster.xml
     (name the interface, list every machine as a peer), plus the credentials made by
     deploy/secure/make-credentials.sh. One file serves every process of a host: each process
     names its identity in the environment,
       TUNER_IDENTITY     the participant's name (its folder under TUNER_SECURE_DIR; for a
                          worker, also its id), e.g. coordinator, w1, alice
       TUNER_SECURE_DIR   where the credentials are (default /etc/tuner/secure)
       TUNER_OWN_DIR      the participant's own files (cert.pem, key.pem, permissions.p7s);
                          default TUNER_SECURE_DIR/TUNER_IDENTITY
     Cyclone expands ${...} when it reads the file. The security plugins ship with Cyclone
     (Debian libddsc0debian) and load by their default names. -->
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
    <Security>
      <Authentication>
        <IdentityCA>file:${TUNER_SECURE_DIR:-/etc/tuner/secure}/identity_ca.pem</IdentityCA>
        <IdentityCertificate>file:${TUNER_OWN_DIR:-${TUNER_SECURE_DIR:-/etc/tuner/secure}/${TUNER_IDENTITY}}/cert.pem</IdentityCertificate>
        <PrivateKey>file:${TUNER_OWN_DIR:-${TUNER_SECURE_DIR:-/etc/tuner/secure}/${TUNER_IDENTITY}}/key.pem</PrivateKey>
        <CRL>file:${TUNER_SECURE_DIR:-/etc/tuner/secure}/crl.pem</CRL>
      </Authentication>
      <AccessControl>
        <PermissionsCA>file:${TUNER_SECURE_DIR:-/etc/tuner/secure}/permissions_ca.pem</PermissionsCA>
        <Governance>file:${TUNER_SECURE_DIR:-/etc/tuner/secure}/governance.p7s</Governance>
        <Permissions>file:${TUNER_OWN_DIR:-${TUNER_SECURE_DIR:-/etc/tuner/secure}/${TUNER_IDENTITY}}/permissions.p7s</Permissions>
      </AccessControl>
    </Security>
  </Domain>
</CycloneDDS>
