<?xml version="1.0" encoding="UTF-8"?>
<!-- SPDX-License-Identifier: Apache-2.0
     cfguard's Fast DDS profiles, loaded explicitly by every service (services/dds). The default
     stays on this machine: UDPv4 only on 127.0.0.1 (discovery multicast included) plus shared
     memory. A lab copies this file, changes the transports (interfaces, unicast peers or a
     discovery server) and points the services at it with qos_file in the lab file or with
     FASTRTPS_DEFAULT_PROFILES_FILE. Keep the profile names: the services ask for them.
     Every profile allows 4096 vehicles (instances): Fast DDS' default is 10, and an 11th vehicle
     would be silently refused. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- Room for a reader that stalls: at 50 vehicles a reliable reader (the detectors'
           innovations) that lost samples because its queue overflowed during a pause of 0.2 s
           never caught up again with the defaults (512 queued messages, a 512 KiB segment,
           the kernel's default socket buffer): Fast DDS scans every sample held back for a
           missing one at each arrival, the scan outgrew the arrival rate, more overflowed.
           With these, on an otherwise idle machine, a 3 s pause over shared memory and a 1 s
           pause over UDP are caught up; beside a compiler job a 0.5 s pause still collapsed,
           a 0.3 s one did not (docs/dds.md). An 8 MiB segment met the latency target less
           often (docs/benchmarks.md). The UDP buffer is capped by net.core.rmem_max. -->
      <transport_descriptor>
        <transport_id>cfguard_udp_loopback</transport_id>
        <type>UDPv4</type>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
      <!-- A process that stalls for seconds (SIGSTOP, swapping) must be heard again. Fast DDS
           declares a shared-memory port broken when its listener has not woken for
           healthy_check_timeout_ms (1 s by default) and every process then re-creates it; in
           2.9 that recovery is racy, and a gateway stopped for 5 s was once never heard again
           (integration.silence, in CI). With 1 s, a 5 s stop re-created the gateway's ports in
           every run here; with 10 s, in none (docs/dds.md). A crashed process is dropped at its 3 s
           lease, and its released lock file lets the next opener re-create its ports. -->
      <transport_descriptor>
        <transport_id>cfguard_shm</transport_id>
        <type>SHM</type>
        <segment_size>2097152</segment_size>
        <port_queue_capacity>4096</port_queue_capacity>
        <healthy_check_timeout_ms>10000</healthy_check_timeout_ms>
      </transport_descriptor>
    </transport_descriptors>

    <!-- loopback UDP and shared memory (the default) -->
    <participant profile_name="cfguard_participant">
      <rtps>
        <userTransports><transport_id>cfguard_udp_loopback</transport_id><transport_id>cfguard_shm</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>3</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- loopback UDP only: no files in /dev/shm (tests) -->
    <participant profile_name="cfguard_participant_udp">
      <rtps>
        <userTransports><transport_id>cfguard_udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>3</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- telemetry/state, 100 Hz: the latest is what matters, so the readers ask for best effort.
         The writer offers RELIABLE all the same: Fast DDS 2.9 sends a best-effort writer's
         samples to readers on the same host over loopback UDP although both ends have shared
         memory, one datagram per reader and sample; a reliable writer uses shared memory, and
         towards best-effort readers it still sends each sample once, with no heartbeats and no
         acknowledgements (docs/dds.md, measured with strace). Keep last 1: write() never waits.
         No deadline here: at 100 Hz per vehicle its per-sample timer costs a quarter of a core
         at 50 vehicles (the link's deadline below finds a silent vehicle instead). -->
    <data_writer profile_name="state_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="state_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- telemetry/innovation: every update counts for the run test -->
    <data_writer profile_name="innovation_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos><resourceLimitsQos><max_samples>131072</max_samples><max_instances>4096</max_instances><max_samples_per_instance>32</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="innovation_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos><resourceLimitsQos><max_samples>131072</max_samples><max_instances>4096</max_instances><max_samples_per_instance>32</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- the recorder's innovation reader (cfguard-recorder without lossless): best effort.
         A reliable reader costs the recorder half as much CPU again at 50 vehicles (8–10
         against 13 % of a core): Debian's Fast DDS 2.9 makes several gettid system calls per
         sample in its reliable reader's path (WriterProxy::get_thread_id, docs/benchmarks.md).
         With the queues above a best-effort reader loses nothing to a pause of 0.2 s at 50
         vehicles; what it loses, DDS counts and the recorder reports. The detectors'
         innovation_reader stays reliable. -->
    <data_reader profile_name="recorder_innovation_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos><resourceLimitsQos><max_samples>131072</max_samples><max_instances>4096</max_instances><max_samples_per_instance>32</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- telemetry/imu, 500 Hz in batches: best-effort readers, a reliable writer (see state) -->
    <data_writer profile_name="imu_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="imu_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- telemetry/decks, 2 Hz: a late joiner gets the count -->
    <data_writer profile_name="decks_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="decks_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- telemetry/values, 10 Hz: the watched log variables; a rule decides on every value -->
    <data_writer profile_name="values_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="values_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- telemetry/capability, at each connect: a late joiner learns what each vehicle's
         firmware lets cfguard see -->
    <data_writer profile_name="capability_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="capability_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- telemetry/link, 2 Hz per vehicle whether connected or not. The 2 s deadline, per
         vehicle (instance), is how a reader sees a vehicle's gateway fall silent (a dead
         gateway, a broken network); a lost radio link is a sample saying so. A writer must
         offer the deadline (or a shorter one) to be matched. -->
    <data_writer profile_name="link_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>2</sec><nanosec>0</nanosec></period></deadline>
      </qos>
    </data_writer>
    <data_reader profile_name="link_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>2</sec><nanosec>0</nanosec></period></deadline>
      </qos>
    </data_reader>

    <!-- fault/event: durable, so a restarted arbiter recovers active faults -->
    <data_writer profile_name="fault_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos><resourceLimitsQos><max_samples>262144</max_samples><max_instances>4096</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="fault_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos><resourceLimitsQos><max_samples>262144</max_samples><max_instances>4096</max_instances><max_samples_per_instance>64</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- health/unbalance, 1 Hz -->
    <data_writer profile_name="health_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="health_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- override/command: durable, so a restarted gateway gets the action in force -->
    <data_writer profile_name="override_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="override_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- override/ack -->
    <data_writer profile_name="ack_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos><resourceLimitsQos><max_samples>131072</max_samples><max_instances>4096</max_instances><max_samples_per_instance>32</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ack_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos><resourceLimitsQos><max_samples>131072</max_samples><max_instances>4096</max_instances><max_samples_per_instance>32</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- operator/request: volatile, so a restarted arbiter never acts on an old request -->
    <data_writer profile_name="operator_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="operator_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos><resourceLimitsQos><max_samples>32768</max_samples><max_instances>4096</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- service/heartbeat: written from each loop, lease 500 ms, so a hung loop is caught too -->
    <data_writer profile_name="heartbeat_writer">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration></liveliness>
      </qos>
    </data_writer>
    <data_reader profile_name="heartbeat_reader">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos><resourceLimitsQos><max_samples>4096</max_samples><max_instances>4096</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind><max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>MANUAL_BY_TOPIC</kind><lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration></liveliness>
      </qos>
    </data_reader>
  </profiles>
</dds>
