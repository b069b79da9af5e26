#!/usr/bin/env python3
"""Lossy link between the allocator's and the driver's hosts: the full measurement.

Two network namespaces (test/netns.py) joined by a link with --loss and --delay in
each direction (tc netem, or the user-space relay where the kernel lacks netem);
the allocator on one, the driver and estimator on the other. Commands a wrench at
--rate for --duration seconds and prints the driver's watchdog trips, the
command arrivals on the driver's side and the estimated wrench's error relative
to the command, as JSON. Needs root (ip netns). Run after sourcing
scripts/ros_env.sh:  python benchmarks/lossy_link.py --duration 20
"""

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
from harness import temporary_ros_log_dir  # noqa: E402
temporary_ros_log_dir('sauvim_lossy_link_')

from netns import (impairment_unavailable, measure_lossy_link,  # noqa: E402
                   unavailable_reason)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, help='measured seconds')
    parser.add_argument('--loss', type=float, default=0.2, help='fraction lost each way')
    parser.add_argument('--delay', type=float, default=0.02, help='seconds of delay each way')
    parser.add_argument('--rate', type=float, default=100.0, help='command rate (Hz)')
    parser.add_argument('--wrench', type=float, nargs=6, default=[100.0, 0, 0, 0, 0, 20.0],
                        metavar=('FX', 'FY', 'FZ', 'MX', 'MY', 'MZ'))
    args = parser.parse_args()
    reason = unavailable_reason() or impairment_unavailable()
    if reason:
        print(f'lossy_link: {reason}', file=sys.stderr)
        return 2
    result = measure_lossy_link(args.wrench, args.duration, args.loss, args.delay, args.rate,
                                log_dir=Path(os.environ['ROS_LOG_DIR']))
    print(json.dumps(result, indent=2))
    ok = result['watchdog_trips'] == 0 and result['estimate_error_max'] <= 0.05
    print(f"lossy_link: {'PASS' if ok else 'FAIL'}: {result['watchdog_trips']} watchdog trips, "
          f"estimate error max {result['estimate_error_max']:.2%} "
          f"(median {result['estimate_error_median']:.2%}); logs in {os.environ['ROS_LOG_DIR']}")
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
