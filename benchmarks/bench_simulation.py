#!/usr/bin/env python3
"""Per-step cost of the driver's simulation (1 kHz fixed step), 8 thrusters per config.

    python benchmarks/bench_simulation.py [--steps 20000] [--repeats 7]

Prints the median over repeats of the time of one ThrusterSimulation.step(1) call (the
driver steps one at a time between commands at 1 kHz) and of a 100-step batch per step,
for each config, and the share of one core it costs at 1 kHz. The machine is shared: read
the medians and the ratio between configs of one run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from sauvim_thrusters.vehicle.config import load_config  # noqa: E402
from sauvim_thrusters.plant.simulation import ThrusterSimulation  # noqa: E402

CONFIGS = ('config/sauvim.yaml', 'config/bluerov2_heavy.yaml')


def make_sim(path: str) -> ThrusterSimulation:
    cfg = load_config(str(ROOT / path), 'thruster_driver_node')
    kwargs = {}
    if any(getattr(p, 'kind', 'amplifier') == 'esc' for p in cfg.require_plants()):
        from sauvim_thrusters.plant.battery import Battery
        kwargs['battery'] = Battery(cfg.battery)
    sim = ThrusterSimulation(cfg.require_plants(), step=1.0 / cfg.simulation_rate,
                             speed_window=cfg.speed_window, seed=cfg.seed, **kwargs)
    sim.set_voltage(np.linspace(-6.0, 6.0, sim.n))
    sim.step(500)
    return sim


def per_step_us(sim: ThrusterSimulation, steps: int, batch: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps // batch):
        sim.step(batch)
    return (time.perf_counter() - t0) / steps * 1e6


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    p.add_argument('--steps', type=int, default=20000)
    p.add_argument('--repeats', type=int, default=7)
    args = p.parse_args(argv)
    for path in CONFIGS:
        sim = make_sim(path)
        single = statistics.median(per_step_us(sim, args.steps, 1) for _ in range(args.repeats))
        batch = statistics.median(per_step_us(sim, args.steps, 100)
                                  for _ in range(args.repeats))
        print(f'{path}: {sim.n} thrusters: step(1) {single:.1f} us/step median of '
              f'{args.repeats} ({single / 10:.2f} % of a core at 1 kHz); step(100) '
              f'{batch:.1f} us/step')
    return 0


if __name__ == '__main__':
    sys.exit(main())
