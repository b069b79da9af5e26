"""What a new battery reading costs allocator_node (config/bluerov2_heavy.yaml, 8 ESC thrusters):
re-deriving the ESC tables at the new supply, moving the allocator's bounds in place, against
building a whole new allocator; and one allocation, for scale. Medians of REPEATS runs.

    python scripts/bench_supply.py
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from sauvim_thrusters.allocation import make_allocator
from sauvim_thrusters.config import load_config
from sauvim_thrusters.thruster_model import ThrusterModels

ROOT = Path(__file__).resolve().parents[1]
REPEATS = 7
CALLS = 200


def per_call(fn) -> float:
    runs = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        for i in range(CALLS):
            fn(i)
        runs.append((time.perf_counter() - t) / CALLS * 1e6)
    return statistics.median(runs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('config', nargs='?', default=str(ROOT / 'config' / 'bluerov2_heavy.yaml'),
                        help='params file (default: %(default)s)')
    cfg = load_config(parser.parse_args(argv).config)
    models = ThrusterModels.from_config(cfg)
    allocator = make_allocator(cfg)
    supplies = np.linspace(13.0, 16.8, CALLS)
    wrench = np.array([40.0, 10.0, 30.0, 1.0, 0.0, 3.0])
    rows = {
        'ESC tables at a new supply (ThrusterModels.set_supply_voltage)':
            per_call(lambda i: models.set_supply_voltage(supplies[i])),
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
    print(f'rebuild / in-place bounds: {rows[names[2]] / rows[names[1]]:.1f} x')
    return 0


def _bounds(models):
    reverse, forward = models.thrust_limits()
    return -reverse, forward


if __name__ == '__main__':
    sys.exit(main())
