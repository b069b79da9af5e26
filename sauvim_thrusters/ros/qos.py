"""The QoS of the nodes' topics (why each is as it is)."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Commands as published: reliable, volatile (a late subscriber is never replayed old
# commands), shallow: the writer's history only serves repairs, and a repair older than 10
# commands is stale.
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
# Measured data: the system default (reliable, volatile, depth 10); best-effort
# (sensor-data) subscribers connect to it too.
MEASUREMENT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST)
# Subscriptions of the streams (commands and measurements, up to 2 kHz): deep enough to hold
# 50 ms at 2 kHz, since this 2-core VM now and then holds a process up for 5-30 ms (at depth
# 10, benchmarks/bench_pipeline.py lost commands in those stalls); working through a full queue
# takes a node about 20 ms. Commands are also bounded in time: one that has waited longer
# than command_max_age since the middleware received it is skipped as stale
# (``diagnostics.StaleCommands``).
STREAM_INPUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)
# Both are volatile: a message published while no subscription is matched reaches nobody,
# now or later, so the nodes skip encoding and publishing it (`Publisher.
# get_subscription_count`, under a microsecond). At 100 Hz, each skipped topic saves a node
# about 30 us of a wake-up (measured), 0.3 % of a core.
# State that changes seldom and that a late subscriber needs at once (the attainable wrench,
# the robot description): the last message is kept for it.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
