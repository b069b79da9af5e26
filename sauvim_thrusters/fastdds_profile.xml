<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the sauvim_thrusters nodes (loaded by them when neither
  FASTRTPS_DEFAULT_PROFILES_FILE nor ./DEFAULT_FASTRTPS_PROFILES.xml is there; see the
  README, "Speed"). Only the timing of reliable writers changes; no QoS that matching or
  delivery depends on.

  nackSupressionDuration: Fast DDS's default (0) restarts a timer on its event thread for
  every sample sent to every reliable reader, a thread wake-up each: at 1 kHz with five
  outputs, a sixth of the allocator's CPU; at 100 Hz about 1 % of a core per node (measured,
  scripts/bench_pipeline.py). With 30 ms the timer runs at most 33 times a second per reader.
  The writer ignores a NACK for a sample it sent less than 30 ms before; the reader repeats
  it, so a repair over a lossy link can take up to 30 ms longer.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="sauvim_thrusters_writer" is_default_profile="true">
    <times>
      <nackSupressionDuration>
        <sec>0</sec>
        <nanosec>30000000</nanosec>
      </nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
