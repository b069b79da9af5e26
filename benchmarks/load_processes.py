#!/usr/bin/env python3
"""The two load processes of bench_pipeline.py and soak.py (pipeline_load.run_load starts
them; each in its own interpreter, so that the load never shares one with what it measures):

- ``load_processes.py publish``: sends ``cmd_wrench`` at a fixed rate, every command with a
  unique stamp taken just before it is published (a controller that misses a period skips
  it, as a timer does, instead of bursting; the skips show as a lower achieved rate); with
  ``--battery-rate``, ``battery_state`` beside it (``BatterySag``: a power monitor on a
  battery that runs down over the run);
- ``load_processes.py record``: raw (undeserialised) subscriptions to
  ``thrusters/cmd_voltage``, ``thrusters/shaft_speed`` and ``estimated_wrench`` that keep
  each message's header stamp and the time the middleware received it
  (``received_timestamp``), so the recorder's own executor delays never count; and
  ``/diagnostics`` for the nodes' counters; with ``--pwm`` also ``thrusters/cmd_pwm``.

Each prints JSON events on stdout (``ready``; ``start``, ``end``) for run_load to follow.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import struct
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np

WARMUP = 1.0  # s of commands at the run rate before the measured phase
PAUSE = 2.0  # s of silence either side of the measured phase (> the 1 s diagnostics period)
# Every output topic of allocator_node, with its message type (cmd_voltage first; cmd_pwm
# only for ESC thrusters).
ALLOCATOR_OUTPUTS = {'thrusters/cmd_voltage': 'JointState', 'thrusters/cmd_thrust': 'JointState',
                     'allocation/achieved_wrench': 'WrenchStamped',
                     'allocation/shortfall': 'WrenchStamped', 'allocation/saturated': 'Bool',
                     'thrusters/cmd_pwm': 'JointState'}
PWM_OUTPUT = 'thrusters/cmd_pwm'
RECORDER_DEPTH = 20000  # the recorder keeps up; a deep history stops it losing a burst
POLL_PERIOD = 0.002  # s between the recorder's takes
# Command profile: a slow Lissajous through the attainable set and a little beyond it (some
# commands saturate and take the least-squares path), different for every command.
AMPLITUDE = (300.0, 120.0, 150.0, 40.0, 150.0, 150.0)  # N, N m
FREQUENCY = (0.13, 0.21, 0.17, 0.29, 0.11, 0.23)  # Hz
# Counters read from /diagnostics before and after the measured phase: what -> (status
# name, key). Per node, the commands it took; the allocator's battery readings taken and
# supplies applied (ESC thrusters' tables re-derived).
COMMAND_COUNTERS = {
    'allocator_node': ('allocator_node: allocation', 'commands'),
    'thruster_driver_node': ('thruster_driver_node: watchdog', 'commands'),
}
COUNTERS = {
    **COMMAND_COUNTERS,
    'battery_readings': ('allocator_node: supply compensation', 'readings'),
    'supply_updates': ('allocator_node: supply compensation', 'supply_updates'),
}


@dataclass(frozen=True)
class BatterySag:
    """The ``battery_state`` stream the commander publishes beside the commands: ``rate``
    Hz; the voltage ``full`` through the warm-up, then falling linearly to ``empty`` over
    the measured phase (a 4S Li-ion pack over a dive, compressed into the run), with
    Gaussian noise of ``noise`` V rms, as a power monitor's ADC reads a pack whose ESCs
    draw a pulsed current."""

    rate: float = 100.0  # Hz
    full: float = 16.8  # V
    empty: float = 13.0  # V
    noise: float = 0.02  # V rms

    def cli(self) -> list[str]:
        return ['--battery-rate', str(self.rate), '--battery-full', str(self.full),
                '--battery-empty', str(self.empty), '--battery-noise', str(self.noise)]

    def voltage(self, fraction: float, rng: np.random.Generator) -> float:
        """The reading a fraction 0..1 through the measured phase (0 in the warm-up)."""
        return self.full + (self.empty - self.full) * fraction + self.noise * rng.normal()


def command_wrench(t: float) -> list[float]:
    return [a * math.sin(2.0 * math.pi * f * t + i)
            for i, (a, f) in enumerate(zip(AMPLITUDE, FREQUENCY))]


def _emit(**event) -> None:
    print(json.dumps(event), flush=True)


def publish_main(args) -> int:
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from sensor_msgs.msg import BatteryState

    rclpy.init()
    node = rclpy.create_node(f'bench_commander_{os.getpid()}')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,  # as COMMAND_QOS
                     history=HistoryPolicy.KEEP_LAST)  # (and MEASUREMENT_QOS)
    pub = node.create_publisher(WrenchStamped, 'cmd_wrench', qos)
    sag = (BatterySag(args.battery_rate, args.battery_full, args.battery_empty,
                      args.battery_noise) if args.battery_rate > 0 else None)
    battery_pub = node.create_publisher(BatteryState, 'battery_state', qos) if sag else None
    deadline = time.monotonic() + 60.0
    for topic, writer in (('cmd_wrench', pub), ('battery_state', battery_pub)):
        while writer is not None and writer.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                print(f'no {topic} subscriber', file=sys.stderr)
                return 1
            time.sleep(0.05)
    if node.count_publishers('cmd_wrench') > 1:
        print('warning: another cmd_wrench publisher on this domain', file=sys.stderr)
    time.sleep(0.5)
    msg = WrenchStamped()
    msg.header.frame_id = 'base_link'
    stamp, force, torque = msg.header.stamp, msg.wrench.force, msg.wrench.torque
    period = 1.0 / args.rate
    last = [0]
    battery = BatteryState()  # unmeasured fields NaN, as the message asks
    battery.current = battery.charge = battery.capacity = battery.design_capacity = math.nan
    battery.percentage = battery.temperature = math.nan
    battery.present = True
    rng = np.random.default_rng(0)
    battery_sent = [0]

    def send(t: float) -> int:
        force.x, force.y, force.z, torque.x, torque.y, torque.z = (
            args.scale * f for f in command_wrench(t))
        now = time.time_ns()
        if now <= last[0]:
            now = last[0] + 1  # every command has a unique stamp
        last[0] = now
        stamp.sec, stamp.nanosec = divmod(now, 1_000_000_000)
        pub.publish(msg)
        return now

    def send_battery(fraction: float) -> None:
        battery.voltage = sag.voltage(fraction, rng)
        now = time.time_ns()
        battery.header.stamp.sec, battery.header.stamp.nanosec = divmod(now, 1_000_000_000)
        battery_pub.publish(battery)
        battery_sent[0] += 1

    def phase(duration: float, stamps: list | None) -> int:
        """Commands at the rate for ``duration`` s; battery readings (with ``sag``) after
        the command at or past each battery period, the sag over the measured phase."""
        count = int(round(duration * args.rate))
        t0 = time.monotonic()
        skipped = 0
        k = 0
        next_battery = 0  # index of the next battery period
        while k < count:
            target = t0 + k * period
            delay = target - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -period:  # missed whole periods: skip them, as a timer does
                missed = int(-delay / period)
                skipped += missed
                k += missed
                if k >= count:
                    break
            s = send(k * period)
            if stamps is not None:
                stamps.append(s)
            if sag and (due := k * sag.rate / args.rate + 1e-9) >= next_battery:
                send_battery(0.0 if stamps is None else k / count)
                next_battery = math.floor(due) + 1
            k += 1
        return skipped

    phase(WARMUP, None)
    time.sleep(PAUSE)
    stamps: list[int] = []
    start_ns = time.time_ns()
    battery_sent[0] = 0
    _emit(event='start')
    skipped = phase(args.duration, stamps)
    end_ns = time.time_ns()
    np.save(args.out, np.array(stamps, dtype=np.int64))
    _emit(event='end', start_ns=start_ns, end_ns=end_ns, skipped=skipped,
          battery_sent=battery_sent[0])
    for writer in (pub, battery_pub):  # the last messages are delivered
        if writer is not None:
            writer.wait_for_all_acked(Duration(seconds=PAUSE))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _stamp_reader():
    le, be = struct.Struct('<iI'), struct.Struct('>iI')

    def stamp_ns(data: bytes) -> int:
        # CDR: 4-byte encapsulation header (byte 1: 1 little, 0 big endian), then the
        # header's stamp (int32 sec, uint32 nanosec) as the first field of these messages
        sec, nsec = (le if data[1] == 1 else be).unpack_from(data, 4)
        return sec * 1_000_000_000 + nsec
    return stamp_ns


def _ignore(msg) -> None:
    """Callback of subscriptions that are drained by hand, never by an executor."""


def record_main(args) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # stopped by SIGINT, below
    node = rclpy.create_node(f'bench_recorder_{os.getpid()}', start_parameter_services=False)
    qos = QoSProfile(depth=RECORDER_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST)
    stamp_ns = _stamp_reader()
    records = {'voltage': [], 'speed': [], 'estimate': []}

    def recorder(store: list, with_source: bool):
        append = store.append
        if with_source:
            return lambda data, info: append((stamp_ns(data), info['received_timestamp'],
                                              info['source_timestamp']))
        return lambda data, info: append((stamp_ns(data), info['received_timestamp']))

    subscriptions = [(node.create_subscription(
        JointState, 'thrusters/cmd_voltage', _ignore, qos, raw=True),
        recorder(records['voltage'], True))]
    topics = ['thrusters/cmd_voltage']
    # The allocator skips topics nobody subscribes to: subscribed, it publishes them all.
    # Per other output: the stamps it carried (the Bool has none: its arrival times).
    outputs: dict[str, list] = {}
    if args.all_outputs:
        for topic, msg_type in list(ALLOCATOR_OUTPUTS.items())[1:]:
            if topic == PWM_OUTPUT and not args.pwm:
                continue
            times = outputs[topic] = []
            if msg_type == 'Bool':
                def note(data, info, times=times):
                    times.append(info['received_timestamp'])
            else:
                def note(data, info, times=times):
                    times.append(stamp_ns(data))
            subscriptions.append((node.create_subscription(
                {'JointState': JointState, 'WrenchStamped': WrenchStamped, 'Bool': Bool}[
                    msg_type], topic, _ignore, qos, raw=True), note))
            topics.append(topic)
    if args.chain:
        subscriptions += [
            (node.create_subscription(JointState, 'thrusters/shaft_speed', _ignore, qos,
                                      raw=True), recorder(records['speed'], False)),
            (node.create_subscription(WrenchStamped, 'estimated_wrench', _ignore, qos,
                                      raw=True), recorder(records['estimate'], False))]
        topics += ['thrusters/shaft_speed', 'estimated_wrench']
    diagnostics = []
    keys = {key for _, key in COUNTERS.values()}

    def on_diagnostics(msg, info):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values if kv.key in keys}
            if values:
                diagnostics.append((info['received_timestamp'], status.name, values))
    subscriptions.append((node.create_subscription(DiagnosticArray, '/diagnostics', _ignore,
                                                   100), on_diagnostics))

    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    ready = False
    deadline = time.monotonic() + 60.0
    # No executor: the subscriptions are drained every POLL_PERIOD (the middleware keeps
    # them in their deep histories meanwhile), the cheapest way to take thousands of
    # messages a second in Python; the recorder's delays never count (received_timestamp).
    while not stop.is_set():
        time.sleep(POLL_PERIOD)
        for sub, handle in subscriptions:
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                handle(*taken)
        if not ready and all(node.count_publishers(t) > 0 for t in topics):
            ready = True
            time.sleep(0.5)  # let the other side match too
            _emit(event='ready')
        if not ready and time.monotonic() > deadline:
            print(f'recorder: no publisher on {topics}', file=sys.stderr)
            return 1
    arrays = {k: np.array(v, dtype=np.int64).reshape(-1, 3 if k == 'voltage' else 2)
              for k, v in records.items()}
    np.savez(args.out, **arrays, diagnostics=np.array(json.dumps(diagnostics)),
             outputs=np.array(json.dumps(outputs)))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='role', required=True)
    p = sub.add_parser('publish', help='send cmd_wrench (run by the benchmark)')
    p.add_argument('--rate', type=float, required=True)
    p.add_argument('--duration', type=float, required=True)
    p.add_argument('--out', required=True)
    p.add_argument('--scale', type=float, default=1.0,
                   help='factor on the command profile (the vehicle\'s thrusters)')
    p.add_argument('--battery-rate', type=float, default=0.0,
                   help='battery_state readings per second (0: none)')
    defaults = BatterySag()
    p.add_argument('--battery-full', type=float, default=defaults.full)
    p.add_argument('--battery-empty', type=float, default=defaults.empty)
    p.add_argument('--battery-noise', type=float, default=defaults.noise)
    r = sub.add_parser('record', help='record the outputs (run by the benchmark)')
    r.add_argument('--out', required=True)
    r.add_argument('--chain', action='store_true')
    r.add_argument('--all-outputs', action='store_true',
                   help="subscribe to every output of the allocator, not only cmd_voltage")
    r.add_argument('--pwm', action='store_true',
                   help='with --all-outputs: thrusters/cmd_pwm too (ESC thrusters)')
    args = parser.parse_args()
    return publish_main(args) if args.role == 'publish' else record_main(args)


if __name__ == '__main__':
    sys.exit(main())
