#!/usr/bin/env python3
"""FaultDetector.update per reading on recorded closed-loop traces, and a digest of its outputs.

The traces are the detector's inputs (``command`` and ``update`` calls) of
scripts/bench_faults.py's closed loop: one trial of each fault kind and a 20 s run without
faults (8 thrusters, readings at the driver's 100 Hz, commands at 50 Hz with 5 ms jitter),
seeded, so every run of every version replays the same calls. Prints the median and p99 of
``update`` (us) and a SHA-256 digest of everything the detector exposes after each reading
(decisions, causes, thrusts, expected speeds, residuals, bands, capacities, efficiencies,
...): two versions of the detector with the same digest gave bit-identical outputs.

    python scripts/bench_detector.py                 # this tree
    git stash; python scripts/bench_detector.py; git stash pop   # against the last commit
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
from sauvim_thrusters.config import load_config  # noqa: E402
from sauvim_thrusters.fault_detection import FaultDetector  # noqa: E402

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


def replay(cfg, traces) -> tuple[str, np.ndarray]:
    digest = hashlib.sha256()
    times = []
    for calls in traces:
        detector = FaultDetector(cfg)
        for kind, t, values in calls:
            if kind == 'command':
                detector.command(t, values)
                continue
            start = time.perf_counter()
            changed = detector.update(t, values)
            times.append(time.perf_counter() - start)
            for name in OUTPUTS:
                digest.update(np.asarray(getattr(detector, name), dtype=float).tobytes())
            digest.update(bytes([changed]))
    return digest.hexdigest()[:16], np.array(times) * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=3, help='replays (default 3)')
    args = parser.parse_args(argv)
    cfg = load_config(str(bench_faults.CONFIG))
    traces = record(cfg)
    for _ in range(args.repeat):
        digest, times = replay(cfg, traces)
        print(f'{len(times)} readings: FaultDetector.update median {np.median(times):.1f} us, '
              f'p99 {np.percentile(times, 99):.1f} us; outputs digest {digest}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
