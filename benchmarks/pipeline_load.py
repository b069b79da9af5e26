"""One load run through the nodes under test, and what it measured (bench_pipeline.py and
soak.py): ``run_load`` drives the nodes of a ``NodeSet`` (harness.py) with the two
load processes of load_processes.py, a commander and a recorder, and returns a ``Run``.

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
  readings of the measured phase without an estimate of the same stamp; with a battery
  stream, readings the allocator did not take (its supply status's ``readings``).

The names bench_pipeline.py, soak.py and bench_allocation.py use from the other two modules
are imported here, so that each of them imports from one place.

Run alone, one load run through the named nodes (a quick check of the harness; the
benchmark proper is bench_pipeline.py):

    python benchmarks/pipeline_load.py --nodes allocator_node --rate 100 --duration 2
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from load_processes import (ALLOCATOR_OUTPUTS, COMMAND_COUNTERS, COUNTERS, PAUSE,  # noqa: F401
                            WARMUP, BatterySag)
from harness import (BENCH_PARAMS, CONFIG, NODE_EXECUTABLES, ROOT,  # noqa: F401
                            HoldUpWatch, NodeSet, cpu_seconds, load_average,
                            machine_description, memory_mb, ros_environment, rss_bytes)

LOAD_PROCESSES = Path(__file__).resolve().parent / 'load_processes.py'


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
    battery_sent: int = 0  # battery_state readings of the measured phase
    # node -> (resident, unique) MB at the end of the measured phase, the load processes still
    # up (they map the same libraries: once they exit, a lone node's pages count as unique)
    memory: dict = field(default_factory=dict)
    # the machine's hold-ups over the measured phase (harness.HoldUpWatch): (end,
    # system clock ns; how late, ns), and the VM's steal time (s)
    hold_ups: list = field(default_factory=list)
    steal: float = 0.0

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

    def drops_in_hold_ups(self, margin_ms: float = 20.0) -> int:
        """Dropped commands (no voltages) stamped within a hold-up of the machine, or less
        than ``margin_ms`` after its end."""
        dropped = self.sent_stamps[self.voltage_arrival(self.sent_stamps) < 0]
        within = np.zeros(len(dropped), dtype=bool)
        for end, late in self.hold_ups:
            within |= (dropped >= end - late) & (dropped <= end + int(margin_ms * 1e6))
        return int(np.count_nonzero(within))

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
             rss_period: float | None = None, progress=None, all_outputs: bool = False,
             pwm: bool = False, battery: BatterySag | None = None,
             command_scale: float = 1.0) -> Run:
    """Drive ``cmd_wrench`` at ``rate`` for ``duration`` s through the running ``nodes``;
    ``all_outputs``: the recorder subscribes to (and counts) every allocator output, with
    ``pwm`` thrusters/cmd_pwm too; ``battery``: battery_state beside the commands;
    ``command_scale``: a factor on the command profile."""
    work = Path(tempfile.mkdtemp(prefix='sauvim_load_'))
    me = [sys.executable, str(LOAD_PROCESSES)]
    recorder = subprocess.Popen(
        me + ['record', '--out', str(work / 'record.npz')] + (['--chain'] if chain else [])
        + (['--all-outputs'] if all_outputs else []) + (['--pwm'] if pwm else []),
        stdout=subprocess.PIPE, text=True, env=env)
    rec_lines: queue.Queue = queue.Queue()
    threading.Thread(target=_reader, args=(recorder.stdout, rec_lines), daemon=True).start()
    publisher = None
    watch = HoldUpWatch()
    try:
        _expect(rec_lines, 'ready', 60.0, 'recorder')
        nodes.check_running()
        publisher = subprocess.Popen(
            me + ['publish', '--rate', str(rate), '--duration', str(duration),
                  '--out', str(work / 'sent.npy'), '--scale', str(command_scale)]
            + (battery.cli() if battery else []),
            stdout=subprocess.PIPE, text=True, env=env)
        pub_lines: queue.Queue = queue.Queue()
        threading.Thread(target=_reader, args=(publisher.stdout, pub_lines),
                         daemon=True).start()
        _expect(pub_lines, 'start', 60.0 + WARMUP + PAUSE, 'publisher')
        pids = nodes.pids()
        watch.start()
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
        memory = {n: memory_mb(p) for n, p in pids.items()}
        watch.stop()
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
                   rss=rss, start_ns=start_ns, end_ns=end_ns,
                   battery_sent=int(end['battery_sent']), memory=memory,
                   hold_ups=watch.hold_ups, steal=watch.steal)
    finally:
        watch.stop()
        for p in (publisher, recorder):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        shutil.rmtree(work, ignore_errors=True)


def _counters(diag: list, start_ns: int, end_ns: int) -> dict:
    """Per counter (load_processes.COUNTERS), its value in the last report before the
    measured phase and the first one received at least 0.5 s after it (both in the silent
    pauses)."""
    out = {}
    for what, (name, key) in COUNTERS.items():
        reports = sorted((t, v) for t, n, v in diag if n == name and key in v)
        before = [v[key] for t, v in reports if t < start_ns - 100_000_000]
        after = [v[key] for t, v in reports if t > end_ns + 500_000_000]
        if before or after:
            out[what] = (int(before[-1]) if before else None,
                         int(after[0]) if after else None)
    return out


def percentiles(ms: np.ndarray) -> tuple[float, float, float]:
    """(p50, p99, max) in ms; NaN when empty."""
    if len(ms) == 0:
        return math.nan, math.nan, math.nan
    p50, p99 = np.percentile(ms, [50, 99])
    return float(p50), float(p99), float(ms.max())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--nodes', nargs='+', default=['allocator_node'])
    parser.add_argument('--rate', type=float, default=100.0, help='commands a second')
    parser.add_argument('--duration', type=float, default=2.0, help='s measured')
    parser.add_argument('--config', type=Path, default=CONFIG, help='params file')
    args = parser.parse_args(argv)
    env = ros_environment()
    with NodeSet(args.nodes, env, dict(BENCH_PARAMS), config=args.config) as nodes:
        run = run_load(nodes, env, args.rate, args.duration, chain=False)
    hop, missing = run.hop()
    print(f'{run.sent} commands at {run.achieved_rate:.0f} Hz, {missing} without voltages; '
          'hop p50 / p99 / max ' + ' / '.join(f'{v:.2f}' for v in percentiles(hop)) + ' ms; '
          + ', '.join(f'{n} {c / max(run.sent, 1) * 1e6:.0f} us' for n, c in run.cpu.items())
          + ' of CPU per command')
    return 0


if __name__ == '__main__':
    sys.exit(main())
