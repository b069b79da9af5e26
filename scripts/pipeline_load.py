#!/usr/bin/env python3
"""Load and measurement shared by bench_pipeline.py and soak.py.

Three kinds of process, so that the load never shares an interpreter with what it measures:

- the nodes under test (the installed executables, or scripts/naive_allocator.py), started
  and stopped by ``NodeSet``;
- ``pipeline_load.py publish``: sends ``cmd_wrench`` at a fixed rate, every command with a
  unique stamp taken just before it is published (a controller that misses a period skips
  it, as a timer does, instead of bursting; the skips show as a lower achieved rate);
- ``pipeline_load.py record``: raw (undeserialised) subscriptions to
  ``thrusters/cmd_voltage``, ``thrusters/shaft_speed`` and ``estimated_wrench`` that keep
  each message's header stamp and the time the middleware received it
  (``received_timestamp``), so the recorder's own executor delays never count; and
  ``/diagnostics`` for the nodes' counters.

A run: warm-up commands (1 s at the run rate: discovery, first-message costs), a silent
pause (every node's diagnostics counters are read while nothing moves), the measured
commands, a silent pause, counters read again. CPU time of each node process comes from
/proc/<pid>/stat (utime + stime, all threads) at the start and end of the measured phase.

Definitions (all clocks are the machine's system clock, shared by the processes):

- hop latency: arrival of the ``thrusters/cmd_voltage`` carrying a command's stamp (the
  allocator copies it) minus that stamp;
- chain latency: the first ``estimated_wrench`` whose stamp (the driver's sampling time of
  the shaft speeds it comes from) is at or after the arrival of the command's voltages --
  the first estimate whose measurement was taken once the voltages had reached the driver
  side -- its arrival minus the command's stamp. It covers allocator, transport, waiting
  for the driver's next sample (up to 1 / publish_rate), driver and estimator; the rotor's
  physical response is not latency;
- drops: commands whose stamp never arrives on cmd_voltage; commands the driver did not
  take (its ``commands`` counter over the measured phase, from /diagnostics); shaft-speed
  readings of the measured phase without an estimate of the same stamp.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import random
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'sauvim.yaml'
NAIVE = ROOT / 'scripts' / 'naive_allocator.py'
NODE_EXECUTABLES = ('allocator_node', 'thruster_driver_node', 'estimator_node')
WARMUP = 1.0  # s of commands at the run rate before the measured phase
PAUSE = 2.0  # s of silence either side of the measured phase (> the 1 s diagnostics period)
# The watchdogs must not trip during the pauses (a tripped allocator republishes zeros,
# which would blur the driver's command count).
BENCH_PARAMS = {'command_timeout': 10.0}
# Every output topic of allocator_node, with its message type (cmd_voltage first).
ALLOCATOR_OUTPUTS = {'thrusters/cmd_voltage': 'JointState', 'thrusters/cmd_thrust': 'JointState',
                     'allocation/achieved_wrench': 'WrenchStamped',
                     'allocation/shortfall': 'WrenchStamped', 'allocation/saturated': 'Bool'}
RECORDER_DEPTH = 20000  # the recorder keeps up; a deep history stops it losing a burst
POLL_PERIOD = 0.002  # s between the recorder's takes
CLK_TCK = os.sysconf('SC_CLK_TCK')
PAGE = os.sysconf('SC_PAGE_SIZE')
# Command profile: a slow Lissajous through the attainable set and a little beyond it (some
# commands saturate and take the least-squares path), different for every command.
AMPLITUDE = (300.0, 120.0, 150.0, 40.0, 150.0, 150.0)  # N, N m
FREQUENCY = (0.13, 0.21, 0.17, 0.29, 0.11, 0.23)  # Hz


def command_wrench(t: float) -> list[float]:
    return [a * math.sin(2.0 * math.pi * f * t + i)
            for i, (a, f) in enumerate(zip(AMPLITUDE, FREQUENCY))]


# --- process measurements ---------------------------------------------------------------

def cpu_seconds(pid: int) -> float:
    """utime + stime of the whole process (every thread), s."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def rss_bytes(pid: int) -> int:
    with open(f'/proc/{pid}/statm') as f:
        return int(f.read().split()[1]) * PAGE


def machine_description() -> str:
    model = 'unknown CPU'
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return f'{model}, {os.cpu_count()} cores, Linux {os.uname().release}'


def load_average() -> str:
    return ', '.join(f'{v:.2f}' for v in os.getloadavg())


# --- the nodes under test ---------------------------------------------------------------

def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


def _executable(name: str) -> list[str]:
    if name == 'naive_allocator':
        return [sys.executable, str(NAIVE)]
    path = shutil.which(name)
    if path is None:
        install = Path(os.environ.get('SAUVIM_INSTALL', ROOT / 'install'))
        path = install / 'sauvim_thrusters' / 'lib' / 'sauvim_thrusters' / name
        if not path.exists():
            raise SystemExit(f'{name} not found: build (make build) and source '
                             'scripts/ros_env.sh first')
    return [str(path)]


class NodeSet:
    """Node executables as subprocesses (stdout/stderr to log files); a context manager."""

    def __init__(self, names: list[str], env: dict, params: dict | None = None,
                 log_dir: Path | None = None):
        self.log_dir = Path(log_dir or tempfile.mkdtemp(prefix='sauvim_bench_'))
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs = {}
        for name in names:
            args = _executable(name) + ['--ros-args', '--params-file', str(CONFIG)]
            for key, value in (params or {}).items():
                args += ['-p', f'{key}:={_ros_value(value)}']
            log = open(self.log_dir / f'{name}.log', 'w+b')
            self._logs[name] = log
            self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                                env=env)

    def pids(self) -> dict[str, int]:
        return {name: p.pid for name, p in self.procs.items()}

    def check_running(self) -> None:
        for name, p in self.procs.items():
            if p.poll() is not None:
                raise RuntimeError(f'{name} exited with {p.returncode}:\n{self.output(name)}')

    def output(self, name: str) -> str:
        self._logs[name].flush()
        return (self.log_dir / f'{name}.log').read_text(errors='replace')[-3000:]

    def stop(self) -> dict[str, int]:
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = {}
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = p.wait()
        for log in self._logs.values():
            log.close()
        return codes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def ros_environment(domain: int | None = None) -> dict:
    """This process's environment on a domain of its own (tests use 1..200), localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain if domain is not None else random.randint(201, 232))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='sauvim_bench_ros_logs_'))
    return env


# --- one run ----------------------------------------------------------------------------

@dataclass
class Run:
    """What one load run measured (latencies in ms, CPU in s)."""
    rate: float
    duration: float
    sent_stamps: np.ndarray  # ns, the measured commands
    wall: float  # s of the measured phase
    cpu: dict[str, float]  # CPU s of each node process over the measured phase
    voltage: np.ndarray  # (stamp, received, source) ns
    speed: np.ndarray  # (stamp, received) ns
    estimate: np.ndarray  # (stamp, received) ns
    counters: dict  # node -> (before, after) of its diagnostics command counter
    skipped: int  # periods the sender missed
    rss: list = field(default_factory=list)  # (t s, {node: bytes}) samples
    # per other allocator output (all_outputs): stamps carried, or arrivals (ns) of the Bool
    outputs: dict = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0

    @property
    def sent(self) -> int:
        return len(self.sent_stamps)

    @property
    def achieved_rate(self) -> float:
        return self.sent / self.wall if self.wall > 0 else 0.0

    def hop(self, stamps: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Hop latencies (ms) of the commands found on cmd_voltage, and how many were not."""
        stamps = self.sent_stamps if stamps is None else stamps
        received = self.voltage_arrival(stamps)
        found = received >= 0
        return (received[found] - stamps[found]) * 1e-6, int(np.count_nonzero(~found))

    def outputs_missing(self) -> dict[str, int]:
        """Per other allocator output: of the measured commands whose voltages arrived, for
        how many it did not (the Bool, which has no stamp: by count over the measured phase
        and the pause after it; the warm-up's arrive before it)."""
        delivered = self.sent_stamps[self.voltage_arrival(self.sent_stamps) >= 0]
        out = {}
        for topic, values in self.outputs.items():
            if ALLOCATOR_OUTPUTS[topic] == 'Bool':
                arrived = np.count_nonzero((values >= self.start_ns)
                                           & (values <= self.end_ns + int(PAUSE * 1e9)))
                out[topic] = max(0, len(delivered) - int(arrived))
            else:
                out[topic] = int(np.count_nonzero(~np.isin(delivered, values)))
        return out

    def voltage_arrival(self, stamps: np.ndarray) -> np.ndarray:
        """Arrival (ns) of each command's voltages, -1 where they never came."""
        out = np.full(len(stamps), -1, dtype=np.int64)
        if len(self.voltage) == 0:
            return out
        order = np.argsort(self.voltage[:, 0], kind='stable')
        v_stamp, v_recv = self.voltage[order, 0], self.voltage[order, 1]
        idx = np.clip(np.searchsorted(v_stamp, stamps), 0, len(v_stamp) - 1)
        hit = v_stamp[idx] == stamps
        out[hit] = v_recv[idx[hit]]
        return out

    def chain(self, stamps: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Chain latencies (ms, see the module text) and commands without such an estimate."""
        stamps = self.sent_stamps if stamps is None else stamps
        arrival = self.voltage_arrival(stamps)
        if len(self.estimate) == 0:
            return np.zeros(0), len(stamps)
        order = np.argsort(self.estimate[:, 0], kind='stable')
        e_stamp, e_recv = self.estimate[order, 0], self.estimate[order, 1]
        j = np.searchsorted(e_stamp, arrival, side='left')
        ok = (arrival >= 0) & (j < len(e_stamp))
        return (e_recv[j[ok]] - stamps[ok]) * 1e-6, int(np.count_nonzero(~ok))

    def estimate_drops(self) -> tuple[int, int]:
        """(shaft-speed readings of the measured phase, those without an estimate)."""
        if len(self.speed) == 0:
            return 0, 0
        s = self.speed[:, 0]
        window = s[(s >= self.start_ns) & (s <= self.end_ns)]
        have = np.isin(window, self.estimate[:, 0]) if len(self.estimate) else np.zeros(
            len(window), dtype=bool)
        return len(window), int(np.count_nonzero(~have))

    def counter_delta(self, node: str) -> int | None:
        before, after = self.counters.get(node, (None, None))
        if before is None or after is None:
            return None
        return after - before


COUNTERS = {  # node -> (diagnostic status task, key) of the commands it took
    'allocator_node': ('allocation', 'commands'),
    'thruster_driver_node': ('watchdog', 'commands'),
}


def _reader(stream, lines: queue.Queue) -> None:
    for line in iter(stream.readline, ''):
        lines.put(line)
    lines.put(None)


def _expect(lines: queue.Queue, event: str, timeout: float, what: str) -> dict:
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise RuntimeError(f'{what}: no "{event}" within {timeout:g} s')
        try:
            line = lines.get(timeout=left)
        except queue.Empty:
            continue
        if line is None:
            raise RuntimeError(f'{what} exited before "{event}"')
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            print(f'{what}: {line.rstrip()}', file=sys.stderr)
            continue
        if msg.get('event') == event:
            return msg


def run_load(nodes: NodeSet, env: dict, rate: float, duration: float, chain: bool,
             rss_period: float | None = None, progress=None,
             all_outputs: bool = False) -> Run:
    """Drive ``cmd_wrench`` at ``rate`` for ``duration`` s through the running ``nodes``;
    ``all_outputs``: the recorder subscribes to (and counts) every allocator output."""
    work = Path(tempfile.mkdtemp(prefix='sauvim_load_'))
    me = [sys.executable, str(Path(__file__).resolve())]
    recorder = subprocess.Popen(
        me + ['record', '--out', str(work / 'record.npz')] + (['--chain'] if chain else [])
        + (['--all-outputs'] if all_outputs else []),
        stdout=subprocess.PIPE, text=True, env=env)
    rec_lines: queue.Queue = queue.Queue()
    threading.Thread(target=_reader, args=(recorder.stdout, rec_lines), daemon=True).start()
    publisher = None
    try:
        _expect(rec_lines, 'ready', 60.0, 'recorder')
        nodes.check_running()
        publisher = subprocess.Popen(
            me + ['publish', '--rate', str(rate), '--duration', str(duration),
                  '--out', str(work / 'sent.npy')],
            stdout=subprocess.PIPE, text=True, env=env)
        pub_lines: queue.Queue = queue.Queue()
        threading.Thread(target=_reader, args=(publisher.stdout, pub_lines),
                         daemon=True).start()
        _expect(pub_lines, 'start', 60.0 + WARMUP + PAUSE, 'publisher')
        pids = nodes.pids()
        cpu0 = {n: cpu_seconds(p) for n, p in pids.items()}
        t0 = time.monotonic()
        rss = []
        if rss_period:
            rss.append((0.0, {n: rss_bytes(p) for n, p in pids.items()}))
            next_sample = t0 + rss_period
            while True:
                try:
                    end = _expect(pub_lines, 'end', max(0.01, next_sample - time.monotonic()),
                                  'publisher')
                    break
                except RuntimeError as err:
                    if 'exited' in str(err):
                        raise
                now = time.monotonic()
                if now >= next_sample:
                    rss.append((now - t0, {n: rss_bytes(p) for n, p in pids.items()}))
                    next_sample += rss_period
                    if progress:
                        progress(now - t0)
        else:
            end = _expect(pub_lines, 'end', duration * 3 + 60.0, 'publisher')
        wall = time.monotonic() - t0
        cpu1 = {n: cpu_seconds(p) for n, p in pids.items()}
        if rss_period:
            rss.append((wall, {n: rss_bytes(p) for n, p in pids.items()}))
        if publisher.wait(PAUSE + 30.0) != 0:
            raise RuntimeError('publisher failed')
        time.sleep(PAUSE)
        nodes.check_running()
        recorder.send_signal(signal.SIGINT)
        if recorder.wait(60.0) != 0:
            raise RuntimeError('recorder failed')
        sent = np.load(work / 'sent.npy')
        rec = np.load(work / 'record.npz', allow_pickle=False)
        start_ns, end_ns = int(end['start_ns']), int(end['end_ns'])
        diag = json.loads(str(rec['diagnostics']))
        return Run(rate=rate, duration=duration, sent_stamps=sent, wall=wall,
                   cpu={n: cpu1[n] - cpu0[n] for n in pids}, voltage=rec['voltage'],
                   speed=rec['speed'], estimate=rec['estimate'],
                   counters=_counters(diag, start_ns, end_ns), skipped=int(end['skipped']),
                   outputs={t: np.array(v, dtype=np.int64)
                            for t, v in json.loads(str(rec['outputs'])).items()},
                   rss=rss, start_ns=start_ns, end_ns=end_ns)
    finally:
        for p in (publisher, recorder):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        shutil.rmtree(work, ignore_errors=True)


def _counters(diag: list, start_ns: int, end_ns: int) -> dict:
    """Per node, its counter in the last report before the measured phase and the first
    one received at least 0.5 s after it (both in the silent pauses)."""
    out = {}
    for node, (task, key) in COUNTERS.items():
        name = f'{node}: {task}'
        reports = sorted((t, v) for t, n, v in diag if n == name and key in v)
        before = [v[key] for t, v in reports if t < start_ns - 100_000_000]
        after = [v[key] for t, v in reports if t > end_ns + 500_000_000]
        if before or after:
            out[node] = (int(before[-1]) if before else None,
                         int(after[0]) if after else None)
    return out


# --- statistics ---------------------------------------------------------------------------

def percentiles(ms: np.ndarray) -> tuple[float, float, float]:
    """(p50, p99, max) in ms; NaN when empty."""
    if len(ms) == 0:
        return math.nan, math.nan, math.nan
    p50, p99 = np.percentile(ms, [50, 99])
    return float(p50), float(p99), float(ms.max())


# --- the two load processes ---------------------------------------------------------------

def _emit(**event) -> None:
    print(json.dumps(event), flush=True)


def publish_main(args) -> int:
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node(f'bench_commander_{os.getpid()}')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,  # as COMMAND_QOS
                     history=HistoryPolicy.KEEP_LAST)
    pub = node.create_publisher(WrenchStamped, 'cmd_wrench', qos)
    deadline = time.monotonic() + 60.0
    while pub.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            print('no cmd_wrench subscriber', file=sys.stderr)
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

    def send(t: float) -> int:
        force.x, force.y, force.z, torque.x, torque.y, torque.z = command_wrench(t)
        now = time.time_ns()
        if now <= last[0]:
            now = last[0] + 1  # every command has a unique stamp
        last[0] = now
        stamp.sec, stamp.nanosec = divmod(now, 1_000_000_000)
        pub.publish(msg)
        return now

    def phase(duration: float, stamps: list | None) -> int:
        count = int(round(duration * args.rate))
        t0 = time.monotonic()
        skipped = 0
        k = 0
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
            k += 1
        return skipped

    phase(WARMUP, None)
    time.sleep(PAUSE)
    stamps: list[int] = []
    start_ns = time.time_ns()
    _emit(event='start')
    skipped = phase(args.duration, stamps)
    end_ns = time.time_ns()
    np.save(args.out, np.array(stamps, dtype=np.int64))
    _emit(event='end', start_ns=start_ns, end_ns=end_ns, skipped=skipped)
    pub.wait_for_all_acked(Duration(seconds=PAUSE))  # the last commands are delivered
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
    r = sub.add_parser('record', help='record the outputs (run by the benchmark)')
    r.add_argument('--out', required=True)
    r.add_argument('--chain', action='store_true')
    r.add_argument('--all-outputs', action='store_true',
                   help="subscribe to every output of the allocator, not only cmd_voltage")
    args = parser.parse_args()
    return publish_main(args) if args.role == 'publish' else record_main(args)


if __name__ == '__main__':
    sys.exit(main())
