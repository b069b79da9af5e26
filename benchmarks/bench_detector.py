#!/usr/bin/env python3
"""FaultDetector.update per reading on recorded closed-loop traces, and a digest of its outputs.

The traces are the detector's inputs (``command`` and ``update`` calls) of
benchmarks/bench_faults.py's closed loop: one trial of each fault kind and a 20 s run without
faults (8 thrusters, readings at the driver's 100 Hz, commands at 50 Hz with 5 ms jitter),
seeded, so every run of every version replays the same calls. Prints the median and p99 of
``update`` (us) and a SHA-256 digest of everything the detector exposes after each reading
(decisions, causes, thrusts, expected speeds, residuals, bands, capacities, efficiencies,
...): two versions of the detector with the same digest gave bit-identical outputs.

    python benchmarks/bench_detector.py                 # this tree
    git stash; python benchmarks/bench_detector.py; git stash pop   # against the last commit
    python benchmarks/bench_detector.py --config config/bluerov2_heavy.yaml   # ESC thrusters

With ESC thrusters the traces also hold the battery_state supplies the detector was given
(``set_supply``, the battery sagging over each run: bench_faults); it then also prints what a
re-derivation at a new supply costs and what a 100 Hz battery_state stream costs per reading
(the sag with a 50 mV load ripple, through supply.SupplyTracker as the node takes it).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import bench_faults  # noqa: E402
from sauvim_thrusters.vehicle.config import load_config  # noqa: E402
from sauvim_thrusters.estimation.fault_detection import FaultDetector  # noqa: E402

OUTPUTS = ('decision', 'cause', 'thrust', 'expected_thrust', 'expected', 'residual', 'band',
           'capacity', 'efficiency', 'efficiency_known', 'healthy_time', 'sensor_suspect',
           'changed', 'measured')


class _Recorder:
    """Stands in for the detector's inputs in bench_faults' loop: passes every call on."""

    def __init__(self, detector, calls):
        self._detector = detector
        self._calls = calls

    def command(self, t, voltage):
        self._calls.append(('command', float(t), np.array(voltage, dtype=float)))
        self._detector.command(t, voltage)

    def set_supply(self, supply):
        self._calls.append(('supply', 0.0, supply))
        return self._detector.set_supply(supply)

    def update(self, t, speed):
        self._calls.append(('update', float(t), np.array(speed, dtype=float)))
        return self._detector.update(t, speed)

    def __getattr__(self, name):
        return getattr(self._detector, name)


def record(cfg) -> list[list]:
    traces = []
    real = bench_faults.FaultDetector
    try:
        for j, (kind, value, _) in enumerate(bench_faults.FAULTS):
            calls = []
            bench_faults.FaultDetector = lambda c: _Recorder(real(c), calls)
            bench_faults.fault_trial(cfg, 100 + j, j % len(cfg.names), kind, value, 0.005,
                                     0.3, True)
            traces.append(calls)
        calls = []
        bench_faults.FaultDetector = lambda c: _Recorder(real(c), calls)
        bench_faults.no_fault_run(cfg, 7, 20.0, 0.005, 0.3)
        traces.append(calls)
    finally:
        bench_faults.FaultDetector = real
    return traces


def replay(cfg, traces, supply_times=None) -> tuple[str, np.ndarray]:
    digest = hashlib.sha256()
    times = []
    for calls in traces:
        detector = FaultDetector(cfg)
        for kind, t, values in calls:
            if kind == 'command':
                detector.command(t, values)
                continue
            if kind == 'supply':
                start = time.perf_counter()
                derived = detector.set_supply(values)
                if supply_times is not None:
                    supply_times.append((derived, time.perf_counter() - start))
                continue
            start = time.perf_counter()
            changed = detector.update(t, values)
            times.append(time.perf_counter() - start)
            for name in OUTPUTS:
                digest.update(np.asarray(getattr(detector, name), dtype=float).tobytes())
            digest.update(bytes([changed]))
    return digest.hexdigest()[:16], np.array(times) * 1e6


def battery_stream_cost(cfg, seconds: float = 60.0, rate: float = 100.0) -> tuple:
    """(mean us a battery_state reading, re-derivations) of a sag 16.8 -> 13 V over
    ``seconds`` with a 50 mV ripple at ``rate``, through SupplyTracker into set_supply."""
    from sauvim_thrusters.allocation.supply import SupplyTracker, plausible_range
    detector = FaultDetector(cfg)
    tracker = SupplyTracker(cfg.supply, *plausible_range(cfg.supply, detector.models.esc_curves))
    rng = np.random.default_rng(0)
    n = int(seconds * rate)
    volts = (np.linspace(16.8, 13.0, n) + rng.uniform(-0.05, 0.05, n)).tolist()
    before = detector.supply_updates
    start = time.perf_counter()
    for k, v in enumerate(volts):
        if tracker.validate(v) is None and tracker.reading(v, k / rate):
            detector.set_supply(tracker.supply)
    return (time.perf_counter() - start) / n * 1e6, detector.supply_updates - before


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=3, help='replays (default 3)')
    parser.add_argument('--config', default=str(bench_faults.CONFIG))
    args = parser.parse_args(argv)
    cfg = load_config(args.config)
    traces = record(cfg)
    esc = any(t.esc is not None for t in cfg.thrusters)
    for _ in range(args.repeat):
        supply_times = []
        digest, times = replay(cfg, traces, supply_times)
        print(f'{len(times)} readings: FaultDetector.update median {np.median(times):.1f} us, '
              f'p99 {np.percentile(times, 99):.1f} us; outputs digest {digest}')
        if esc:
            derived = [dt * 1e6 for d, dt in supply_times if d]
            skipped = [dt * 1e6 for d, dt in supply_times if not d]
            mean, count = battery_stream_cost(cfg)
            print(f'    set_supply: {len(derived)} re-derivations, median '
                  f'{np.median(derived):.0f} us; {len(skipped)} within the resolution, '
                  f'median {np.median(skipped) if skipped else 0.0:.1f} us. 100 Hz '
                  f'battery_state (sag + 50 mV ripple, 60 s): {mean:.1f} us a reading '
                  f'({mean * 100 / 1e4:.2f} % of a core), {count} re-derivations')
    return 0


if __name__ == '__main__':
    sys.exit(main())
