<?xml version="1.0" encoding="UTF-8" ?>
<!--
  QoS of the CDCR services (Fast DDS 2.9.1). Every process loads this file (cdcr::dds::Participant:
  path argument, else FASTRTPS_DEFAULT_PROFILES_FILE), so an operator tunes QoS without rebuilding.

  Topic classes and their profiles (writer / reader):
    control_*   1 kHz control path: rig/motor_raw, rig/motor_torque_cmd, cdcr/tip_state,
                cdcr/motor_state, cdcr/reference, cdcr/cable_cmd (keyed by controller), sim/ground_truth
    imu_*       rig/imu_raw (1 kHz in simulation, 100-400 Hz from an MTi-630)
    status_*    cdcr/controller_status (10-100 Hz)
    command_*   cdcr/supervisor_request, cdcr/supervisor_reply (on demand)
    latched_*   cdcr/active_controller, cdcr/system_status (last value for late joiners)
    lockstep_*  sim/clock, sim/step_ack (lockstep simulation)

  Compatibility rules this file keeps (a reader matches a writer only if they hold):
    reliability: reader BEST_EFFORT matches any writer; reader RELIABLE needs a RELIABLE writer.
    durability:  reader TRANSIENT_LOCAL needs a TRANSIENT_LOCAL writer.
    deadline:    writer's offered period <= reader's requested period (set equal here).
    liveliness:  writer's lease <= reader's lease (set equal here).
  Durations are <sec> + <nanosec>.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- Shared memory between processes of one host: no network stack, lowest latency.
           512 KiB per participant segment holds hundreds of our largest samples (SystemStatus,
           ~0.6 KiB), enough for bursts of discovery traffic. -->
      <transport_descriptor>
        <transport_id>cdcr_shm</transport_id>
        <type>SHM</type>
        <segment_size>524288</segment_size>
      </transport_descriptor>
      <!-- UDP on loopback only: single-host runs never leak traffic onto the rig network, and
           discovery keeps working where SHM cannot (separate IPC namespaces, see architecture.md). -->
      <transport_descriptor>
        <transport_id>cdcr_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <!-- Single-host run: SHM for data, UDP loopback as the fallback path. The participant lease of
         1 s (announced every 250 ms: four chances before expiry) bounds how long a killed process
         stays matched; architecture.md measured DDS ownership moving only after this lease.
         Discovery uses the default multicast locators (SHM emulates multicast; UDP multicast on
         loopback works here), NOT an initialPeersList of 127.0.0.1: with initial peers Fast DDS
         announces to participant ids 0..3 only (maxInitialPeersRange), and a host runs more
         participants than that (plant, bridge, estimator, controllers, supervisor, CLI, recorder);
         the services tests, which create several participants per process, failed to match with it. -->
    <participant profile_name="cdcr_local">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdcr_shm</transport_id>
          <transport_id>cdcr_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>1</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Same as cdcr_local without SHM: the services' default (services/node.hpp). Fast DDS 2.9.1's
         SHM transport has bugs fixed only in 2.9.2 that restarts and SIGKILLs hit (a restarted reader
         that never receives again, seen with the estimator restart; "Interprocess mutex timeout ...
         owner died" aborts), and SHM buys nothing measurable on this machine (one-hop p50 ~46 us with
         either). Also for hosts or containers that do not share IPC. -->
    <participant profile_name="cdcr_local_udp">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdcr_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>1</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Resource limits: Fast DDS allows 10 instances per endpoint by default; a keyed topic gets a new
         instance per controller (cable_cmd, controller_status) or service (step_ack), and a
         controller replaced by one of another name adds one, so keyed profiles allow 64. -->
    <!-- ==== control path, 1 kHz ==================================================================
         RELIABLE with KEEP_LAST 1 (not BEST_EFFORT as architecture.md sketched) for the writers and for
         lockstep's readers; the wall clock's readers are control_reader_wall (below). A repair only ever
         carries the newest sample (the writer keeps one), so no stale queue builds up, write() never
         blocks (KEEP_LAST), and the lockstep mode, which waits for cycle k's samples, never stalls on
         a lost one. On SHM and loopback the cost is a heartbeat now and then.
         KEEP_LAST 1: only the newest sample matters to a controller; no queue builds up behind a slow
         reader. Per instance, so each controller's cable_cmd keeps its own latest sample.
         Deadline 5 ms = 5 periods at 1 kHz: tolerates scheduling jitter of a non-RT kernel (a few ms)
         and still flags a stalled writer within 5 cycles, the "few cycles" the motor bridge's
         fallback to the standby controller is allowed (architecture.md). Readers poll the count
         (get_requested_deadline_missed_status), never the listener: the Debian 2.9.1 listener path
         crashes.
         Liveliness AUTOMATIC, lease 250 ms, announced every 50 ms (five chances, so a loaded 2-core
         host does not flap): tells "process dead" (liveliness lost) from "process alive but not
         publishing" (deadline missed only), long before the 1 s participant lease.
         SYNCHRONOUS publish: the sample leaves in write(), no extra thread hop (lowest latency).
         Data-sharing OFF, preallocated history: data-sharing would save one copy of a sample of at
         most 0.6 KiB (nothing measurable here: SHM and UDP loopback one-hop p50 are both ~46 us), but
         its segments (/dev/shm/fast_datasharing_*) outlive a process killed with SIGKILL, even on the
         UDP-only profile; the SHM transport, where it is used, is the one shared-memory mechanism.
         TRANSIENT_LOCAL (depth 1, so only the current cycle's sample per instance): discovery is not
         symmetric in time, a service says its lockstep hello once its readers matched, but the
         writer on the other side may match that reader a moment later, and the one sample of
         cycle 1 written in between was lost (a lockstep run stalled at cycle 1 once in ~10 suite
         runs). A late-matching reader now gets the current sample; readers stay compatible with
         VOLATILE ones (the recorder's). -->
    <data_writer profile_name="control_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>64</max_samples><max_instances>64</max_instances><max_samples_per_instance>1</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>1000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>5000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <!-- control_reader keeps 4 samples, not 1: in lockstep a cycle's one sample waits for its take,
         and a second writer's sample arriving meanwhile (forged: the readers of the one-writer
         topics drop it, services/endpoint.hpp) would otherwise overwrite it in the history, and the
         cycle was lost to the reader (the attack suite saw one such cycle missing from the
         recording). Lockstep never has more than one real sample a topic pending, so nothing else
         changes. -->
    <data_reader profile_name="control_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos><max_samples>64</max_samples><max_instances>16</max_instances><max_samples_per_instance>4</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>5000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <!-- control_reader in wall-clock mode (make_participant swaps it in; lockstep keeps the one above).
         BEST_EFFORT: the writer stays RELIABLE, and a best-effort reader opts its pair out of
         heartbeats and acknowledgements. Measured (docs/performance.md, "Cheaper hops"): on a
         loaded 2-core host the period's median went from 1 093 to 1 005 us and the bridge's cycles
         without a command from ~700/s to ~13/s. A lost sample is superseded by the next cycle's,
         which is what a 1 kHz loop does with a late one anyway. VOLATILE: a best-effort reader gets
         no history. KEEP_LAST 4, not 1, for the reason control_reader keeps 4: a forged sample
         arriving between the real one and the take must not push it out of the history. The readers
         still see depth 1's semantics: make_participant names this profile newest-only, so each take
         gives the newest sample of the topic's writer (services/participant.hpp). -->
    <data_reader profile_name="control_reader_wall">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos><max_samples>64</max_samples><max_instances>16</max_instances><max_samples_per_instance>4</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>5000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <!-- ==== cdcr/cable_cmd at the motor bridge ===================================================
         control_reader(_wall) with 8 samples per controller instead of 1: the bridge takes every
         command, so a sample of the same controller id written between a real one's arrival and the
         bridge's take (a forged one, or the controller's next cycle) cannot overwrite it in the
         reader's history (issue 14). make_participant swaps in the _wall twin as for control_reader. -->
    <data_reader profile_name="cable_cmd_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos><max_samples>512</max_samples><max_instances>64</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <deadline><period><sec>0</sec><nanosec>5000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <data_reader profile_name="cable_cmd_reader_wall">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos><max_samples>512</max_samples><max_instances>64</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>64</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>5000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <!-- ==== rig/imu_raw =========================================================================
         As the control path, but: deadline 25 ms = 2.5 periods of the MTi-630's slowest useful rate
         (100 Hz), so one profile fits the 1 kHz simulation and the real sensor (a 400 Hz rig may
         tighten it); the reader keeps the last 8 samples because the EKF integrates every sample:
         a reader one wake-up late must not lose the one in between (the packet counter shows gaps). -->
    <data_writer profile_name="imu_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>25000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>50000000</nanosec></announcement_period>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="imu_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>25000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>0</sec><nanosec>250000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <!-- ==== cdcr/controller_status, 10-100 Hz ====================================================
         RELIABLE: counters and lifecycle transitions must not be lost silently.
         KEEP_LAST 10 per controller: a supervisor a few cycles late still sees every transition,
         without an unbounded queue.
         Deadline 500 ms = 5 periods at the slowest rate (10 Hz).
         Heartbeat 100 ms (default 3 s): a lost sample is repaired within ~0.1 s, not seconds.
         max_blocking_time 5 ms: write() never stalls a publishing loop for long. -->
    <data_writer profile_name="status_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos>
        <resourceLimitsQos><max_samples>640</max_samples><max_instances>64</max_instances><max_samples_per_instance>10</max_samples_per_instance><allocated_samples>640</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>5000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="status_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos>
        <resourceLimitsQos><max_samples>640</max_samples><max_instances>64</max_instances><max_samples_per_instance>10</max_samples_per_instance><allocated_samples>640</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- ==== cdcr/supervisor_request, cdcr/supervisor_reply ========================================
         RELIABLE, VOLATILE: a command is delivered exactly once to whoever listens now; a supervisor
         that starts later must not execute old commands (hence not transient local).
         KEEP_LAST 16 per client: deep enough for any burst a human or a script sends.
         No deadline: on demand. Heartbeat 50 ms: a lost request is repaired well within a CLI's
         patience. -->
    <data_writer profile_name="command_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>5000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="command_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- ==== cdcr/active_controller, cdcr/system_status ============================================
         RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1: the topic is a state, not an event stream; a motor
         bridge or CLI that (re)starts gets the current decision at once instead of waiting for the
         next change (active_controller only changes on a switch).
         No deadline: active_controller is on change; system_status staleness is read from its header
         stamp, and the supervisor's death from liveliness. -->
    <data_writer profile_name="latched_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>5000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="latched_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- The recorder's reader of the latched topics: transient local as latched_reader (a recorder
         started late still learns the current decision and state), with a history deep enough that
         a burst of the supervisor's (a FAULT, a decision restated after forged e-stops) is taken
         whole: with depth 1 one status sample was overwritten before the recorder took it. -->
    <data_reader profile_name="latched_record_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- ==== sim/clock, sim/step_ack: lockstep simulation ==========================================
         RELIABLE: the plant waits for every service's acknowledgement of every step, so no step or
         ack may be lost. KEEP_LAST 8 per instance: at most one step is outstanding, the margin covers
         a reader that is late by a few steps. No deadline: simulated time may pause (debugger,
         loaded CI). Heartbeat 10 ms: a lost sample stalls the whole lockstep until repaired. -->
    <data_writer profile_name="lockstep_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos><max_samples>512</max_samples><max_instances>64</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>512</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>5000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="lockstep_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos><max_samples>512</max_samples><max_instances>64</max_instances><max_samples_per_instance>8</max_samples_per_instance><allocated_samples>512</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <!-- ==== the recorder: every topic, nothing lost ===============================================
         RELIABLE (every writer here is reliable), KEEP_LAST 4000 per instance: samples land in the
         reader's history as they arrive, so the recorder may fall up to 4 s of a 1 kHz topic behind
         (a disk hiccup) without a loss; gaps still show in SampleHeader.seq. No deadline: the
         recorder judges nothing. -->
    <data_reader profile_name="record_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4000</depth></historyQos>
        <resourceLimitsQos><max_samples>256000</max_samples><max_instances>64</max_instances><max_samples_per_instance>4000</max_samples_per_instance><allocated_samples>1000</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- record_reader in wall-clock mode: best effort for the same reason as control_reader_wall;
         a loss shows as a gap in SampleHeader.seq. -->
    <data_reader profile_name="record_reader_wall">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4000</depth></historyQos>
        <resourceLimitsQos><max_samples>256000</max_samples><max_instances>64</max_instances><max_samples_per_instance>4000</max_samples_per_instance><allocated_samples>1000</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- cdcr/record_batch (services/record_batch.hpp): each service's 1 kHz samples, about 20 batches
         of up to 32 kB a second. Reliable: a lost batch would be 50 samples missing from the
         recording, and at 20 Hz its heartbeats and acknowledgements cost nothing. The writer keeps
         20 batches (1 s), all allocated at creation (the sends happen on the services' loop
         threads); the readers keep 40 per source: the recorder takes them every 10 ms, the
         supervisor at its wakes. No deadline: the supervisor judges each source's batches by their
         arrival. -->
    <data_writer profile_name="record_batch_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>20</depth></historyQos>
        <resourceLimitsQos><max_samples>20</max_samples><max_instances>1</max_instances><max_samples_per_instance>20</max_samples_per_instance><allocated_samples>20</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>5000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="record_batch_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>40</depth></historyQos>
        <resourceLimitsQos><max_samples>1280</max_samples><max_instances>32</max_instances><max_samples_per_instance>40</max_samples_per_instance><allocated_samples>16</allocated_samples></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
  <!-- Intraprocess delivery off: with two participants in one process (a test and the service it
       drives, the recorder beside a writer) Fast DDS 2.9.1 can deadlock on liveliness announcements
       delivered intraprocess (eProsima/Fast-DDS#3115; a hung bridge test caught in gdb here). Services
       run one participant per process, so they lose nothing: data goes through SHM/UDP as between
       processes. -->
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
</dds>
