<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the sauvim_thrusters nodes (loaded by them when neither
  FASTRTPS_DEFAULT_PROFILES_FILE nor ./DEFAULT_FASTRTPS_PROFILES.xml is there; see the
  README, "Speed"). Only timing changes; no QoS that matching or delivery depends on.

  nackSupressionDuration: Fast DDS's default (0) restarts a timer on its event thread for
  every sample sent to every reliable reader, a thread wake-up each: at 1 kHz with five
  outputs, a sixth of the allocator's CPU; at 100 Hz about 1 % of a core per node (measured,
  benchmarks/bench_pipeline.py). With 30 ms the timer runs at most 33 times a second per reader.
  The writer ignores a NACK for a sample it sent less than 30 ms before; the reader repeats
  it, so a repair over a lossy link can take up to 30 ms longer.

  leaseAnnouncement 0.5 s (Fast DDS's default 3 s): a participant that joins sends its first
  announcement before it registers its receivers (Fast DDS 2.14), and the running ones answer
  it at once and only once; an answer that comes first is dropped, and the newcomer then
  learns of each running participant only at that one's next periodic announcement, up to
  3 s later (docs/runtime.md, start-up: seen in a capture, in about half of the starts on
  this machine). The period that repairs it is the running participant's, so this bounds the
  delay among the package's own nodes (and any other process using this profile) to 0.5 s,
  not among processes on Fast DDS's defaults. The cost: one announcement of a few hundred
  bytes every 0.5 s per node process. The lease (20 s) is unchanged.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="sauvim_thrusters_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="sauvim_thrusters_writer" is_default_profile="true">
    <times>
      <nackSupressionDuration>
        <sec>0</sec>
        <nanosec>30000000</nanosec>
      </nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
