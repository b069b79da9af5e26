"""What a new battery reading costs allocator_node (config/bluerov2_heavy.yaml, 8 ESC thrusters):
re-deriving the ESC tables at a new supply or taking them from the cache at one seen before,
moving the allocator's bounds in place, against building a whole new allocator; and one
allocation, for scale. Medians of REPEATS runs. Then what the supply resolution costs in
accuracy: the largest change of thrust at any input over a move of SUPPLY_RESOLUTION and of
half a SUPPLY_STEP, in % of the max thrust, between 13 and 16.8 V.

    python benchmarks/bench_supply.py
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from sauvim_thrusters.allocation.allocator import make_allocator
from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.models.esc_model import EscTable
from sauvim_thrusters.allocation.supply import SUPPLY_RESOLUTION, SUPPLY_STEP
from sauvim_thrusters.models.thruster_model import ThrusterModels

ROOT = Path(__file__).resolve().parents[1]
REPEATS = 7
CALLS = 200


def per_call(fn) -> float:
    """Median over REPEATS runs of CALLS calls fn(i), i counting on across the runs."""
    runs = []
    for r in range(REPEATS):
        t = time.perf_counter()
        for i in range(r * CALLS, (r + 1) * CALLS):
            fn(i)
        runs.append((time.perf_counter() - t) / CALLS * 1e6)
    return statistics.median(runs)


def thrust_moved(curve, step: float) -> float:
    """Largest |T(v, S + step) - T(v, S)| over inputs v and supplies S in 13..16.8 V, in %
    of the max forward thrust at S."""
    inputs = np.linspace(-10.0, 10.0, 401).tolist()
    worst = 0.0
    for s in np.linspace(13.0, 16.8, 77).tolist():
        here, there = EscTable.of(curve, s), EscTable.of(curve, s + step)
        moved = max(abs(there.thrust_at(v) - here.thrust_at(v)) for v in inputs)
        worst = max(worst, 100.0 * moved / here.max_forward_thrust)
    return worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('config', nargs='?', default=str(ROOT / 'config' / 'bluerov2_heavy.yaml'),
                        help='params file (default: %(default)s)')
    cfg = load_config(parser.parse_args(argv).config)
    models = ThrusterModels.from_config(cfg)
    allocator = make_allocator(cfg)
    fresh = np.linspace(13.0, 16.8, REPEATS * CALLS).tolist()  # never the same twice
    seen = np.round(np.linspace(14.0, 14.1, 11), 2).tolist()  # a pack going up and down
    wrench = np.array([40.0, 10.0, 30.0, 1.0, 0.0, 3.0])
    rows = {
        'ESC tables at a new supply (ThrusterModels.set_supply_voltage)':
            per_call(lambda i: models.set_supply_voltage(fresh[i])),
        'ESC tables at a supply seen before (set_supply_voltage, cached)':
            per_call(lambda i: models.set_supply_voltage(seen[i % len(seen)])),
        'bounds moved in place (thrust_limits + ConstrainedAllocator.set_bounds)':
            per_call(lambda i: allocator.set_bounds(*_bounds(models))),
        'a whole new allocator (make_allocator)': per_call(lambda i: make_allocator(cfg)),
        'one allocation, for scale (allocate)': per_call(lambda i: allocator.allocate(wrench)),
    }
    print('| per battery reading | median us |')
    print('|---|---|')
    for name, us in rows.items():
        print(f'| {name} | {us:.1f} |')
    names = list(rows)
    print(f'rebuild / in-place bounds: {rows[names[3]] / rows[names[2]]:.1f} x')
    curve = next(c for c in models.esc_curves if c is not None)
    print(f'\nthrust moved by the supply resolution ({SUPPLY_RESOLUTION:g} V, the most the '
          f'supply in use lags a reading): at most {thrust_moved(curve, SUPPLY_RESOLUTION):.3f}'
          f' % of max thrust; by half the grid step ({SUPPLY_STEP / 2:g} V, where a moving '
          f'supply is snapped): {thrust_moved(curve, SUPPLY_STEP / 2):.3f} % (13-16.8 V, '
          'every input)')
    return 0


def _bounds(models):
    reverse, forward = models.thrust_limits()
    return -reverse, forward


if __name__ == '__main__':
    sys.exit(main())
