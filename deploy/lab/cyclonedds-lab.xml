<?xml version="1.0" encoding="UTF-8"?>
<!-- A lab of several machines: the services talk over one named interface, with unicast discovery of the listed
     peers (no multicast: lab switches and VPNs often drop it). Give every service the same file with
     `helisim-<name> --config deploy/lab/cyclonedds-lab.xml` or `helisim run --config ...`, and set per host:
       HELISIM_LAB_IFACE               the interface facing the lab network (default lab0)
       HELISIM_LAB_HOST_A, _HOST_B     the hosts' addresses (defaults 10.77.0.1, 10.77.0.2)
     The defaults are the two "hosts" of deploy/lab/netns.sh (network namespaces on one machine, 10.77.0.1 and
     10.77.0.2), which tests/runtime/netns_test.py runs. For a real lab, replace the Peer addresses with the hosts'
     addresses, one Peer per host. Services on one host still use shared memory when that host's file turns on
     <SharedMemory> (see ../cyclonedds-shm.xml) and iox-roudi runs there. Start the recorder with --no-shared-memory,
     as helisim run does with shared memory: over iceoryx Cyclone 0.10 sends no lost sample again (docs/faults.md). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${HELISIM_LAB_IFACE:-lab0}"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="${HELISIM_LAB_HOST_A:-10.77.0.1}"/>
        <Peer address="${HELISIM_LAB_HOST_B:-10.77.0.2}"/>
      </Peers>
    </Discovery>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
