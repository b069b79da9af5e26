#!/usr/bin/env python3
"""Soak run: the full pipeline under steady commands for a long time.

The three node executables with config/sauvim.yaml (the driver at its configured
publish_rate) take ``cmd_wrench`` at ``--rate`` (200 Hz) for ``--duration`` (10 min)
from a separate process (benchmarks/pipeline_load.py, the benchmark's load and
measurement). Prints, per minute: commands, drops, hop and chain latency p50 / p99 /
max (definitions in pipeline_load.py); the resident memory of every node process
(/proc/<pid>/statm) over the run and its growth from the first sample after warm-up to
the last; the first and the last minute side by side; and the verdict against the
soak targets (growth < 5 MB per node, zero drops, p99 stable: last minute within 1.5 x
of the first plus 0.5 ms).

    . scripts/ros_env.sh   # after make build
    python benchmarks/soak.py                   # 10 minutes
    python benchmarks/soak.py --duration 60     # a quick try
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline_load import (BENCH_PARAMS, NODE_EXECUTABLES, NodeSet, load_average,  # noqa: E402
                           machine_description, percentiles, ros_environment, run_load)

MB = 1024.0 * 1024.0
MAX_GROWTH_MB = 5.0
P99_STABLE_FACTOR = 1.5
P99_STABLE_SLACK = 0.5  # ms


def fmt(p) -> str:
    return ' / '.join('-' if math.isnan(v) else f'{v:.2f}' for v in p)


def progress(t: float) -> None:
    print(f'  {t:5.0f} s', file=sys.stderr, flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rate', type=float, default=200.0, help='commands per second')
    parser.add_argument('--duration', type=float, default=600.0, help='s of commands')
    parser.add_argument('--window', type=float, default=60.0, help='s per reported interval')
    parser.add_argument('--rss-period', type=float, default=10.0, help='s between samples')
    parser.add_argument('--domain', type=int, default=None)
    args = parser.parse_args(argv)

    load_before = load_average()
    env = ros_environment(args.domain)
    print(f'soak: {args.rate:g} Hz for {args.duration:g} s; {machine_description()}; '
          f'load average {load_before}', flush=True)
    with NodeSet(list(NODE_EXECUTABLES), env, dict(BENCH_PARAMS)) as nodes:
        time.sleep(1.0)
        nodes.check_running()
        run = run_load(nodes, env, args.rate, args.duration, chain=True,
                       rss_period=args.rss_period, progress=progress)
        codes = nodes.stop()

    stamps = run.sent_stamps
    minute = ((stamps - run.start_ns) // int(args.window * 1e9)).astype(int)
    print(f'\n{run.sent} commands in {run.wall:.1f} s ({run.achieved_rate:.1f} Hz achieved, '
          f'{run.skipped} periods the sender missed)\n')
    print('| interval | commands | dropped voltages | hop p50 / p99 / max (ms) | '
          'chain p50 / p99 / max (ms) | RSS (MB): alloc, drv, est |')
    print('|---|---|---|---|---|---|')
    rows = []
    for k in range(int(minute.max()) + 1 if len(minute) else 0):
        sel = stamps[minute == k]
        hop, hop_drops = run.hop(sel)
        chain, _ = run.chain(sel)
        t_end = (k + 1) * args.window
        rss = [r for t, r in run.rss if t <= t_end]
        rss_text = ', '.join(f'{rss[-1][n] / MB:.1f}' for n in NODE_EXECUTABLES) if rss else '-'
        rows.append((percentiles(hop), percentiles(chain)))
        print(f'| {k * args.window:.0f}-{min(t_end, args.duration):.0f} s | {len(sel)} | '
              f'{hop_drops} | {fmt(percentiles(hop))} | {fmt(percentiles(chain))} | '
              f'{rss_text} |')
    hop_all, hop_drops = run.hop()
    chain_all, chain_missing = run.chain()
    readings, unestimated = run.estimate_drops()
    taken = run.counter_delta('thruster_driver_node')
    driver_missed = None if taken is None else run.sent - taken
    print(f'| all | {run.sent} | {hop_drops} | {fmt(percentiles(hop_all))} | '
          f'{fmt(percentiles(chain_all))} | |')

    print('\nMemory (resident set, MB) from the first sample after warm-up to the last:\n')
    print('| node | start | end | growth | max |')
    print('|---|---|---|---|---|')
    growth = {}
    for n in NODE_EXECUTABLES:
        series = np.array([r[n] for _, r in run.rss]) / MB
        growth[n] = series[-1] - series[0]
        print(f'| {n} | {series[0]:.1f} | {series[-1]:.1f} | {growth[n]:+.2f} | '
              f'{series.max():.1f} |')

    print(f'\nDrops: {hop_drops} commands without voltages, '
          f'{"?" if driver_missed is None else driver_missed} not taken by the driver, '
          f'{unestimated} of {readings} shaft-speed readings without an estimate, '
          f'{chain_missing} commands without a chain estimate.')
    if rows:
        (h1, c1), (hl, cl) = rows[0], rows[-1]
        print(f'First vs last interval: hop p99 {h1[1]:.2f} -> {hl[1]:.2f} ms, '
              f'chain p99 {c1[1]:.2f} -> {cl[1]:.2f} ms.')
        stable = all(last <= P99_STABLE_FACTOR * first + P99_STABLE_SLACK
                     for first, last in ((h1[1], hl[1]), (c1[1], cl[1])))
    else:
        stable = False
    drops = hop_drops + (driver_missed or 0) + unestimated
    print(f'Exit codes: {codes}; load average after {load_average()}.\n')
    print(f'- [{"x" if max(growth.values()) < MAX_GROWTH_MB else " "}] memory growth per node '
          f'< {MAX_GROWTH_MB:g} MB: ' + ', '.join(f'{n} {g:+.2f} MB' for n, g in growth.items()))
    print(f'- [{"x" if drops == 0 and driver_missed is not None else " "}] zero drops: {drops}')
    print(f'- [{"x" if stable else " "}] p99 latency stable, first vs last interval')
    return 0


if __name__ == '__main__':
    sys.exit(main())
