#!/usr/bin/env python3
"""Benchmark the constrained allocator against pinv + clip and pinv + uniform scaling.

One seeded set of wrenches, half attainable and half beyond the attainable set, is
allocated by the three allocators in the same process (interleaved per command, so
machine load hits all three alike), healthy and with one thruster failed. Prints
markdown tables: solve time, exactness on the attainable commands, weighted error
relative to the optimum on the others (optimum: scipy's bounded least squares, BVLS,
independent of daqp), worst bound violation; then dead-band occupancy on fine-motion
commands with and without dead-zone avoidance, and the min_power objective.

    python benchmarks/bench_allocation.py [--count 10000] [--seed 0] [--fail surge_port]

Needs scipy (linprog, lsq_linear) for the wrench set and the reference optimum.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scipy.optimize import linprog, lsq_linear  # noqa: E402

from sauvim_thrusters.allocation import allocator as allocation  # noqa: E402
from sauvim_thrusters.allocation.allocator import (deadband_count, make_allocator,  # noqa: E402
                                                   objective_weights, thrust_bounds)
from sauvim_thrusters.allocation.baselines import (PseudoInverseClipAllocator,  # noqa: E402
                                                   PseudoInverseScalingAllocator)
from sauvim_thrusters.vehicle.config import ConfigError, load_config  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pipeline_load import machine_description  # noqa: E402  (the benchmarks' one machine line)

EXACT = 1e-6  # N, N m
WARMUP = 300
BEYOND = (1.02, 3.0)  # beyond-set commands: this many times the largest attainable, uniform
FINE_MOTION = 0.15  # fine-motion commands: up to this fraction of the largest attainable


def max_scale(A, directions, lower, upper):
    """Largest s with s d attainable, per direction (LP: max s, A T = s d, bounds)."""
    n = A.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    bounds = [(lo, hi) for lo, hi in zip(lower, upper)] + [(0.0, None)]
    out = np.empty(len(directions))
    for i, d in enumerate(directions):
        res = linprog(c, A_eq=np.hstack([A, -d[:, None]]), b_eq=np.zeros(A.shape[0]),
                      bounds=bounds, method='highs')
        if res.status != 0:
            raise RuntimeError(f'LP failed for direction {i}: {res.message}')
        out[i] = res.x[-1]
    return out


def optimal_errors(A, wrenches, lower, upper, w):
    """min || W (A T - b) || over the bounds, per wrench (scipy BVLS)."""
    active = upper > lower  # BVLS needs lower < upper: leave failed thrusters out
    A, lower, upper = A[:, active], lower[active], upper[active]
    out = np.empty(len(wrenches))
    for i, b in enumerate(wrenches):
        res = lsq_linear(w[:, None] * A, w * b, bounds=(lower, upper), method='bvls',
                         tol=1e-13, lsmr_tol=None)
        out[i] = np.linalg.norm(w * (A @ res.x - b))
    return out


def run(allocators, wrenches):
    """Thrusts and per-call times (us) of every allocator, interleaved per command."""
    for b in wrenches[:WARMUP]:
        for a in allocators.values():
            a.allocate(b)
    thrusts = {k: np.empty((len(wrenches), len(next(iter(allocators.values())).allocate(
        wrenches[0]).thrust))) for k in allocators}
    times = {k: np.empty(len(wrenches)) for k in allocators}
    methods = {k: [] for k in allocators}
    clock = time.perf_counter_ns
    for i, b in enumerate(wrenches):
        for k, a in allocators.items():
            t0 = clock()
            result = a.allocate(b)
            times[k][i] = (clock() - t0) * 1e-3
            thrusts[k][i] = result.thrust
            methods[k].append(result.method)
    return thrusts, times, methods


def scenario(cfg, capacity, directions, u_attainable, u_beyond):
    lower, upper = thrust_bounds(cfg, capacity)
    A = cfg.geometry.matrix
    scale = max_scale(A, directions, lower, upper)
    attainable = (u_attainable * scale)[:, None] * directions
    beyond = (u_beyond * scale)[:, None] * directions
    full = np.zeros((2 * len(directions), 6))
    full[:, cfg.geometry.axis_index] = np.vstack([attainable, beyond])
    w = np.asarray(cfg.axis_weights)[cfg.geometry.axis_index]
    optimum = optimal_errors(A, beyond, lower, upper, w)
    return full, lower, upper, optimum, w


def metrics(cfg, thrusts, times, wrenches, lower, upper, optimum, w, clip_median):
    A = cfg.geometry.matrix
    b = wrenches[:, cfg.geometry.axis_index]
    half = len(wrenches) // 2
    error = thrusts @ A.T - b
    exact = np.max(np.abs(error[:half]), axis=1) <= EXACT
    weighted = np.linalg.norm(error[half:] * w, axis=1)
    ratio = weighted / optimum
    violation = max(float(np.max(thrusts - upper)), float(np.max(lower - thrusts)), 0.0)
    median = float(np.median(times))
    return {'median': median, 'p99': float(np.percentile(times, 99)),
            'vs_clip': median / clip_median, 'exact': 100.0 * float(np.mean(exact)),
            'ratio_mean': float(np.mean(ratio)), 'ratio_max': float(np.max(ratio)),
            'ratio_min': float(np.min(ratio)), 'violation': violation}


def ratio_text(r: float) -> str:
    """'1 + 2.1e-10' near 1, where six decimals would hide the difference."""
    if abs(r - 1.0) < 1e-3:
        return f"1 {'+' if r >= 1.0 else '-'} {abs(r - 1.0):.1e}"
    return f'{r:.3f}'


def print_table(rows):
    print('| allocator | thrusters | median us | p99 us | median / pinv+clip | exact on '
          'attainable | weighted error / optimum, beyond: mean | max | worst bound '
          'violation N |')
    print('|---|---|---:|---:|---:|---:|---:|---:|---:|')
    for name, case, m in rows:
        print(f"| {name} | {case} | {m['median']:.1f} | {m['p99']:.1f} | {m['vs_clip']:.2f} | "
              f"{m['exact']:.2f} % | {ratio_text(m['ratio_mean'])} | "
              f"{ratio_text(m['ratio_max'])} | {m['violation']:.1e} |")


def machine() -> str:
    from importlib.metadata import version
    return (f'{machine_description()}, load average {os.getloadavg()[0]:.2f}; '
            f'Python {platform.python_version()}, numpy {np.__version__}, '
            f'daqp {version("daqp")}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--config', default=str(ROOT / 'config' / 'sauvim.yaml'))
    parser.add_argument('--count', type=int, default=10000,
                        help='wrenches per scenario, half attainable (default 10000)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--fail', default=None,
                        help='thruster failed in the second scenario (default: the first)')
    parser.add_argument('--fine-count', type=int, default=2000,
                        help='fine-motion commands for the dead-band table (default 2000)')
    args = parser.parse_args(argv)
    if args.count < 2 * WARMUP or args.count % 2:
        parser.error(f'--count must be even and at least {2 * WARMUP}')
    try:
        cfg = load_config(args.config)
    except ConfigError as err:
        print(f'bench_allocation: {err}', file=sys.stderr)
        return 2
    fail = args.fail or cfg.names[0]
    if fail not in cfg.names:
        parser.error(f"--fail: no thruster '{fail}' (have {', '.join(cfg.names)})")
    print(f'Machine: {machine()}')
    rng = np.random.default_rng(args.seed)
    m = len(cfg.controlled_axes)
    lower, upper = thrust_bounds(cfg)
    reach = np.abs(cfg.geometry.matrix) @ np.maximum(upper, -lower)  # per-axis scale
    half = args.count // 2
    directions = rng.normal(size=(half, m)) * reach
    u_attainable = rng.uniform(0.0, 1.0, half)
    u_beyond = rng.uniform(*BEYOND, half)
    print(f'{args.count} wrenches per scenario (seed {args.seed}): {half} attainable '
          f'(uniform 0..1 of the largest attainable along a random direction), {half} '
          f'beyond ({BEYOND[0]}..{BEYOND[1]} times it); exact = every controlled axis within '
          f'{EXACT:g}; optimum = scipy BVLS.\n')
    rows = []
    breakdown = []
    for case, failed in (('all 8', None), (f'{fail} failed', fail)):
        capacity = cfg.column('capacity')
        if failed:
            capacity[cfg.names.index(failed)] = 0.0
        wrenches, lo, hi, optimum, w = scenario(cfg, capacity, directions, u_attainable,
                                                u_beyond)
        allocators = {'constrained (daqp)': make_allocator(cfg, capacity),
                      'pinv + clip': PseudoInverseClipAllocator(cfg, capacity),
                      'pinv + scaling': PseudoInverseScalingAllocator(cfg, capacity)}
        thrusts, times, methods = run(allocators, wrenches)
        clip_median = float(np.median(times['pinv + clip']))
        for name in allocators:
            rows.append((name, case, metrics(cfg, thrusts[name], times[name], wrenches, lo, hi,
                                             optimum, w, clip_median)))
        used = methods['constrained (daqp)']
        t = times['constrained (daqp)']
        breakdown.append((case, {k: (used.count(k), float(np.median(
            t[[i for i, u in enumerate(used) if u == k]]))) for k in sorted(set(used))}))
    print_table(rows)
    print()
    for name, case, m in rows:
        if name.startswith('constrained'):
            print(f'Constrained allocator, {case}: weighted error / optimum from '
                  f"{ratio_text(m['ratio_min'])} to {ratio_text(m['ratio_max'])}")
    for case, counts in breakdown:
        parts = [f'{k} {100.0 * c / args.count:.1f} % (median {med:.1f} us)'
                 for k, (c, med) in counts.items()]
        print(f'Constrained allocator, {case}: ' + ', '.join(parts))
    print()
    deadband_table(cfg, rng, args.fine_count)
    print()
    power_table(cfg, directions[:min(half, 2000)], u_attainable[:min(half, 2000)])
    print()
    kernel_table(cfg, directions[:200] * u_attainable[:200, None])
    print(f'\nLoad average at the end: {os.getloadavg()[0]:.2f}')
    return 0


def _screen_numpy(linear, b, lo, hi, outside_start):
    """allocation.screen as whole-array numpy calls (its form until it ran on floats)."""
    out = linear @ b
    v = out[:lo.size]
    d = v - np.minimum(np.maximum(v, lo), hi)
    tail = out[outside_start:]
    return out, float(d @ d), float(tail @ tail)


def _evaluate_numpy(full, t, lo, hi, b, controlled, w, exact_squared):
    """allocation.evaluate as whole-array numpy calls (its form until it ran on floats)."""
    np.minimum(np.maximum(t, lo, out=t), hi, out=t)
    achieved = full @ t
    e = b - achieved[controlled]
    squared = float(e @ e)
    we = w * e
    shortfall = np.zeros(6)
    if squared > exact_squared:
        shortfall[controlled] = e
    return achieved, shortfall, squared, float(np.sqrt(we @ we))


def kernel_table(cfg, wrenches, number=2000):
    """Per-call cost of the allocator's two kernels against their whole-array numpy form,
    same process, same inputs (min of 7 x ``number`` calls), and that both agree."""
    a = make_allocator(cfg)
    lo_list, hi_list = a._lo.tolist(), a._hi.tolist()
    axes = a.controlled
    cases = [(b, a._pinv @ b) for b in wrenches[:, axes]]
    for b, t in cases:  # the same figures, to rounding
        new = allocation.screen(a._linear, b, lo_list, hi_list, a._outside_rows.start)
        old = _screen_numpy(a._linear, b, a._lo, a._hi, a._outside_rows.start)
        assert np.allclose(new[1:], old[1:], rtol=1e-12, atol=1e-18), (new[1:], old[1:])
        new = allocation.evaluate(a._full, t.copy(), a._lo, a._hi, b, a._evaluated_axes,
                                  a._w_list, 1e-12)
        old = _evaluate_numpy(a._full, t.copy(), a._lo, a._hi, b, axes, a._w, 1e-12)
        assert all(np.allclose(x, y, rtol=1e-12, atol=1e-18) for x, y in zip(new, old))

    def best(call):
        times = []
        for _ in range(7):
            start = time.perf_counter()
            for _ in range(number // len(cases)):
                for b, t in cases:
                    call(b, t)
            times.append((time.perf_counter() - start) / (number // len(cases) * len(cases)))
        return min(times) * 1e6

    rows = [('screen', best(lambda b, t: allocation.screen(
                a._linear, b, lo_list, hi_list, a._outside_rows.start)),
             best(lambda b, t: _screen_numpy(a._linear, b, a._lo, a._hi,
                                             a._outside_rows.start))),
            ('evaluate', best(lambda b, t: allocation.evaluate(
                a._full, t.copy(), a._lo, a._hi, b, a._evaluated_axes, a._w_list, 1e-12)),
             best(lambda b, t: _evaluate_numpy(a._full, t.copy(), a._lo, a._hi, b, axes, a._w,
                                               1e-12)))]
    print(f'| kernel ({a._linear.shape[0]} x {a._linear.shape[1]} product, all 8 thrusters) | '
          'per call (us, min of 7) | whole-array numpy form (us) | ratio |')
    print('|---|---|---|---|')
    for name, new, old in rows:
        print(f'| allocation.{name} | {new:.2f} | {old:.2f} | {old / new:.2f} x |')


def deadband_table(cfg, rng, count):
    lower, upper = thrust_bounds(cfg)
    A = cfg.geometry.matrix
    m = len(cfg.controlled_axes)
    reach = np.abs(A) @ np.maximum(upper, -lower)
    directions = rng.normal(size=(count, m)) * reach
    scale = max_scale(A, directions, lower, upper)
    wrenches = np.zeros((count, 6))
    wrenches[:, cfg.geometry.axis_index] = (rng.uniform(0, FINE_MOTION, count)
                                            * scale)[:, None] * directions
    min_thrust = cfg.column('min_thrust')
    allocators = {'pinv + clip': PseudoInverseClipAllocator(cfg),
                  'constrained, avoidance off': make_allocator(
                      cfg.with_values({'allocation.deadzone_avoidance': False})),
                  'constrained, avoidance on': make_allocator(
                      cfg.with_values({'allocation.deadzone_avoidance': True}))}
    print(f'Dead band on {count} fine-motion commands (up to {FINE_MOTION:g} of the largest '
          f'attainable; min_thrust {", ".join(f"{v:g}" for v in sorted(set(min_thrust)))} N):')
    print('\n| allocator | commands with a thruster in (0, min_thrust) | reported unavoidable '
          '| exact | median us | p99 us |')
    print('|---|---:|---:|---:|---:|---:|')
    for name, a in allocators.items():
        for b in wrenches[:50]:
            a.allocate(b)
        times = np.empty(count)
        inside = unavoidable = exact = 0
        for i, b in enumerate(wrenches):
            t0 = time.perf_counter_ns()
            result = a.allocate(b)
            times[i] = (time.perf_counter_ns() - t0) * 1e-3
            inside += deadband_count(result.thrust, min_thrust) > 0
            unavoidable += result.deadband_unavoidable
            exact += np.max(np.abs(A @ result.thrust - b[cfg.geometry.axis_index])) <= EXACT
        print(f'| {name} | {100.0 * inside / count:.1f} % | {100.0 * unavoidable / count:.1f} % '
              f'| {100.0 * exact / count:.1f} % | {np.median(times):.1f} | '
              f'{np.percentile(times, 99):.1f} |')


def power_table(cfg, directions, u):
    lower, upper = thrust_bounds(cfg)
    A = cfg.geometry.matrix
    scale = max_scale(A, directions, lower, upper)
    wrenches = np.zeros((len(u), 6))
    wrenches[:, cfg.geometry.axis_index] = (u * scale)[:, None] * directions
    power_cfg = cfg.with_values({'allocation.objective': 'min_power'})
    forward, reverse = objective_weights(power_cfg)
    rows = []
    for name, c in (('min_thrust', cfg), ('min_power', power_cfg)):
        a = make_allocator(c)
        for b in wrenches[:50]:
            a.allocate(b)
        times = np.empty(len(u))
        power = np.empty(len(u))
        exact = 0
        for i, b in enumerate(wrenches):
            t0 = time.perf_counter_ns()
            t = a.allocate(b).thrust
            times[i] = (time.perf_counter_ns() - t0) * 1e-3
            power[i] = np.sum(np.where(t > 0, forward, reverse) * t ** 2)
            exact += np.max(np.abs(A @ t - b[cfg.geometry.axis_index])) <= EXACT
        rows.append((name, times, power, exact))
    base = rows[0][2]
    print(f'Objective, {len(u)} attainable commands (power proxy: sum (T / slope)^2, the '
          'amplifier command above the dead zone squared):')
    print('\n| objective | exact | median us | p99 us | power proxy / min_thrust\'s, mean |')
    print('|---|---:|---:|---:|---:|')
    for name, times, power, exact in rows:
        ratio = np.mean(power[base > 0] / base[base > 0])
        print(f'| {name} | {100.0 * exact / len(u):.1f} % | {np.median(times):.1f} | '
              f'{np.percentile(times, 99):.1f} | {ratio:.3f} |')


if __name__ == '__main__':
    sys.exit(main())
