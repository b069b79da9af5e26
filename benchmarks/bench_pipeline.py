#!/usr/bin/env python3
"""Speed benchmark of the node layer: rates, latencies, drops and CPU per command.

Drives ``cmd_wrench`` from a separate process at each rate for ``--duration`` s through:

- ``allocator``: allocator_node alone (hop latency: cmd_wrench -> thrusters/cmd_voltage);
- ``naive``: benchmarks/naive_allocator.py alone, the baseline, same load, same run;
- ``separate``: the three node executables, driver publishing at ``--driver-rate`` (hop and
  chain latency: cmd_wrench -> the first estimated_wrench measured after the voltages
  reached the driver side; see benchmarks/pipeline_load.py for the exact definitions);
- ``composed``: the same three nodes in one process and one executor (sauvim_pipeline);
- ``nominal``: the three executables with the deployed config (driver at its publish_rate
  of config/sauvim.yaml, 100 Hz), at 100 Hz commands only: the CPU each node takes in
  normal service; ``nominal-composed``: the same in one process (sauvim_pipeline, the
  low-memory deployment), held to the three nodes' budget together;
- ``heavy``: allocator_node alone on config/bluerov2_heavy.yaml (8 T200s through open-loop
  ESCs: every output of ``allocator`` and ``thrusters/cmd_pwm``), the command profile scaled
  to its thrusters; ``heavy-battery``: the same with ``battery_state`` at 100 Hz from the
  load process, the battery running down 16.8 -> 13 V over the measured phase with 0.02 V
  rms of noise (load_processes.BatterySag), so the allocator converts and bounds the thrusts
  at a new supply many times a second; the ratio of the two is what the stream costs;
  ``heavy-battery-steady``: the same stream at a steady 15 V without noise (one new
  supply in the run), which separates the cost of the messages from that of the supplies;
- ``allocator-messages``: allocator_node with its hand-written CDR codec off
  (SAUVIM_WIRE=messages: rclpy messages and rclpy's serialiser), and
  ``allocator-single``: allocator_node on rclpy's SingleThreadedExecutor
  (SAUVIM_EXECUTOR=single): the ratios that codec and the EventsExecutor buy, printed
  against ``allocator`` of the same run;
- the floor (benchmarks/floor_nodes.py: each node's topics, QoS, timers and executor with none
  of its work): ``floor`` beside ``allocator``, ``floor-nominal`` (the three shapes, the
  driver's at 100 Hz) beside ``nominal``, ``floor-heavy`` beside ``heavy-battery``; the
  table above the floor says what the package's own code costs per command on top of rclpy
  and Fast DDS on this machine.

Runs are interleaved (every scenario at one rate, then the next rate) so that whatever
else loads the machine hits all alike; ``--repeat`` repeats the whole set and the table
shows medians over the repeats (drops: totals). CPU is the whole node process
(utime + stime from /proc) over the measured phase, per command and as % of one core.

    . scripts/ros_env.sh   # after make build
    python benchmarks/bench_pipeline.py                        # 100, 1000, 2000 Hz, 10 s each
    python benchmarks/bench_pipeline.py --rates 100 1000 --duration 5 --scenarios allocator naive
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import NamedTuple

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline_load import (BENCH_PARAMS, COMMAND_COUNTERS, CONFIG, ROOT,  # noqa: E402
                           BatterySag, NodeSet, load_average, machine_description,
                           percentiles, ros_environment, run_load)

HEAVY = ROOT / 'config' / 'bluerov2_heavy.yaml'
# The SAUVIM command profile (load_processes.command_wrench) is beyond BlueROV2 Heavy's 8
# T200s on every command; at this factor 37 % of its commands are beyond them at 16.8 V and
# 80 % at 13 V (60 % of SAUVIM's with its profile), so every solver path runs.
HEAVY_COMMAND_SCALE = 0.16


class Scenario(NamedTuple):
    executables: list[str]
    chain: bool  # chain latency measured (driver and estimator running)
    fast_driver: bool  # driver at --driver-rate
    all_outputs: bool  # every allocator output subscribed (it skips those nobody reads)
    config: Path = CONFIG
    battery: BatterySag | None = None  # battery_state beside the commands
    command_scale: float = 1.0


SEPARATE = ['allocator_node', 'thruster_driver_node', 'estimator_node']
SCENARIOS = {
    'allocator': Scenario(['allocator_node'], False, False, True),
    'naive': Scenario(['naive_allocator'], False, False, False),
    'separate': Scenario(SEPARATE, True, True, True),
    'composed': Scenario(['sauvim_pipeline'], True, True, True),
    'nominal': Scenario(SEPARATE, True, False, False),
    'nominal-composed': Scenario(['sauvim_pipeline'], True, False, False),
    'heavy': Scenario(['allocator_node'], False, False, True, HEAVY,
                      command_scale=HEAVY_COMMAND_SCALE),
    'heavy-battery': Scenario(['allocator_node'], False, False, True, HEAVY, BatterySag(),
                              HEAVY_COMMAND_SCALE),
    'heavy-battery-steady': Scenario(['allocator_node'], False, False, True, HEAVY,
                                     BatterySag(full=15.0, empty=15.0, noise=0.0),
                                     HEAVY_COMMAND_SCALE),
    'allocator-messages': Scenario(['allocator_node'], False, False, True),
    'allocator-single': Scenario(['allocator_node'], False, False, True),
    'floor': Scenario(['floor_allocator'], False, False, True),
    'floor-nominal': Scenario(['floor_allocator', 'floor_driver', 'floor_estimator'], True,
                              False, False),
    'floor-heavy': Scenario(['floor_allocator'], False, False, True, HEAVY, BatterySag(),
                            HEAVY_COMMAND_SCALE),
}
# floor scenario -> the scenario of the nodes it is the floor of; floor process -> node
FLOOR_OF = {'floor': 'allocator', 'floor-nominal': 'nominal', 'floor-heavy': 'heavy-battery'}
FLOOR_NODE = {'floor_allocator': 'allocator_node', 'floor_driver': 'thruster_driver_node',
              'floor_estimator': 'estimator_node'}
ONLY_AT_NOMINAL_RATE = ('nominal', 'nominal-composed', 'floor-nominal')
# the environment a scenario's nodes run with, on top of the benchmark's
SCENARIO_ENV = {'allocator-messages': {'SAUVIM_WIRE': 'messages'},
                'allocator-single': {'SAUVIM_EXECUTOR': 'single'}}
# without-scenario -> what it leaves out, for the with/without table
WITHOUT = {'allocator-messages': 'the CDR codec (wire.py)',
           'allocator-single': 'the EventsExecutor (node_runtime.py)'}
HEAVY_NAMES = {'heavy': 'BlueROV2 Heavy, 8 ESC T200s, nominal supply',
               'heavy-battery': 'BlueROV2 Heavy, 8 ESC T200s, battery_state 100 Hz',
               'heavy-battery-steady': 'BlueROV2 Heavy, 8 ESC T200s, battery_state 100 Hz '
                                       'at a steady 15 V'}
BATTERY_STREAMS = {'heavy-battery': '16.8 -> 13 V, 0.02 V rms noise',
                   'heavy-battery-steady': 'steady 15 V'}
SHORT = {'allocator_node': 'alloc', 'naive_allocator': 'naive', 'thruster_driver_node': 'drv',
         'estimator_node': 'est', 'sauvim_pipeline': 'all', 'floor_allocator': 'alloc',
         'floor_driver': 'drv', 'floor_estimator': 'est'}
NOMINAL_RATE = 100.0
# The speed targets (docs/speed.md, docs/runtime.md)
TARGET_HOP_P99 = 1.0  # ms at 1000 Hz
TARGET_ALLOC_CORE = 30.0  # % of one core at 1000 Hz
TARGET_CHAIN_P99 = 5.0  # ms at 1000 Hz, driver at 1000 Hz
TARGET_NODE_CORE = 5.0  # % of one core per node at 100 Hz
TARGET_COMPOSED_MB = 200.0  # resident MB of the three nodes composed (the runtime issue)
FASTDDS_PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # Fast DDS's (fastdds.py reads it)


def measure(scenario: str, rate: float, args) -> dict:
    plan = SCENARIOS[scenario]
    executables, chain, fast_driver, all_outputs = plan[:4]
    esc = plan.config == HEAVY
    params = dict(BENCH_PARAMS)
    if fast_driver:
        params['publish_rate'] = args.driver_rate
    env = ros_environment(args.domain)
    env.update(SCENARIO_ENV.get(scenario, {}))
    with NodeSet(executables, env, params, config=plan.config) as nodes:
        time.sleep(1.0)
        nodes.check_running()
        run = run_load(nodes, env, rate, args.duration, chain, all_outputs=all_outputs,
                       pwm=esc, battery=plan.battery, command_scale=plan.command_scale)
        codes = nodes.stop()
    hop, hop_missing = run.hop()
    row = {
        'scenario': scenario, 'rate': rate, 'sent': run.sent,
        'achieved': run.achieved_rate, 'skipped': run.skipped,
        'hop_drops': hop_missing, 'hop': percentiles(hop),
        'cpu_per_command': {n: c / max(run.sent, 1) for n, c in run.cpu.items()},
        'core_percent': {n: 100.0 * c / run.wall for n, c in run.cpu.items()},
        'memory_mb': run.memory,  # node -> (resident, unique) MB, the load still up
        'exit_codes': codes,
        'taken': {n: run.counter_delta(n) for n in COMMAND_COUNTERS if n in run.counters},
        # the machine over the measured phase (harness.HoldUpWatch)
        'hold_up_max': max((late for _, late in run.hold_ups), default=0) * 1e-6,
        'hold_ups_over_5ms': sum(late > 5e6 for _, late in run.hold_ups),
        'drops_in_hold_ups': run.drops_in_hold_ups(), 'steal': run.steal,
        # every allocator output published for every command it took (None: not subscribed)
        'all_outputs': (not any(run.outputs_missing().values()) if all_outputs else None),
    }
    if plan.battery:
        updates = run.counter_delta('supply_updates')
        row['battery'] = {'sent': run.battery_sent,
                          'taken': run.counter_delta('battery_readings'),
                          'supply_updates': updates,
                          'updates_per_s': None if updates is None else updates / run.wall}
    if chain:
        lat, chain_missing = run.chain()
        readings, unestimated = run.estimate_drops()
        row.update({'chain': percentiles(lat), 'chain_drops': chain_missing,
                    'readings': readings, 'unestimated': unestimated,
                    'driver_rate': args.driver_rate if fast_driver else None})
    bad = {n: c for n, c in codes.items() if c != 0}
    if bad:
        print(f'warning: {scenario} exit codes {bad}', file=sys.stderr)
    return row


def fastdds_profile() -> str:
    """The profile the node executables run with (fastdds.use_fastdds_profile)."""
    if os.environ.get(FASTDDS_PROFILE_ENV):
        return os.environ[FASTDDS_PROFILE_ENV]
    if FASTDDS_PROFILE_ENV in os.environ:
        return 'none (Fast DDS defaults)'
    return "the package's own (sauvim_thrusters/fastdds_profile.xml)"


def driver_missed(row: dict) -> int | None:
    taken = row['taken'].get('thruster_driver_node')
    return None if taken is None else row['sent'] - taken


def median_row(rows: list[dict]) -> dict:
    """Medians over repeats of one scenario and rate; counts summed."""
    out = dict(rows[0])
    med = statistics.median
    out['achieved'] = med(r['achieved'] for r in rows)
    for key in ('sent', 'hop_drops', 'skipped', 'chain_drops', 'readings', 'unestimated',
                'hold_ups_over_5ms', 'drops_in_hold_ups', 'steal'):
        if key in rows[0]:
            out[key] = sum(r[key] for r in rows)
    out['hold_up_max'] = max(r['hold_up_max'] for r in rows)
    for key in ('hop', 'chain'):
        if key in rows[0]:
            out[key] = tuple(med(r[key][i] for r in rows) for i in range(3))
    for key in ('cpu_per_command', 'core_percent'):
        out[key] = {n: med(r[key][n] for r in rows) for n in rows[0][key]}
    out['memory_mb'] = {n: tuple(max(r['memory_mb'][n][i] for r in rows) for i in range(2))
                        for n in rows[0]['memory_mb']}
    missed = [driver_missed(r) for r in rows]
    out['driver_missed'] = None if None in missed else sum(missed)
    outputs = [r['all_outputs'] for r in rows]
    out['all_outputs'] = None if None in outputs else all(outputs)
    if 'battery' in rows[0]:
        counts = {k: [r['battery'][k] for r in rows] for k in rows[0]['battery']}
        out['battery'] = {k: None if None in v else sum(v) for k, v in counts.items()}
        out['battery']['updates_per_s'] = (None if None in counts['updates_per_s'] else
                                           med(counts['updates_per_s']))
    out['repeats'] = len(rows)
    return out


def fmt_lat(p) -> str:
    return ' / '.join('-' if math.isnan(v) else f'{v:.2f}' for v in p)


def fmt_proc(values: dict, scale: float, digits: int) -> str:
    return ', '.join(f'{SHORT.get(n, n)} {v * scale:.{digits}f}' for n, v in values.items())


def table(rows: list[dict]) -> str:
    head = ('| scenario | rate (Hz) | achieved (Hz) | commands | dropped: voltages / driver / '
            'estimates | hop p50 / p99 / max (ms) | chain p50 / p99 / max (ms) | '
            'CPU per command (us) | CPU (% of one core) |')
    lines = [head, '|' + '---|' * 9]
    for r in rows:
        name = r['scenario']
        if r.get('driver_rate'):
            name += f' (driver {r["driver_rate"]:g} Hz)'
        elif r['scenario'] in ONLY_AT_NOMINAL_RATE:
            name += ' (driver 100 Hz)'
        elif r['scenario'] in HEAVY_NAMES:
            name += f' ({HEAVY_NAMES[r["scenario"]]})'
        if 'chain' in r:
            missed = r['driver_missed']
            drops = (f'{r["hop_drops"]} / {"?" if missed is None else missed} / '
                     f'{r["unestimated"]} of {r["readings"]}')
            chain = fmt_lat(r['chain'])
        else:
            drops, chain = f'{r["hop_drops"]}', '-'
        lines.append(f'| {name} | {r["rate"]:g} | {r["achieved"]:.0f} | {r["sent"]} | {drops} | '
                     f'{fmt_lat(r["hop"])} | {chain} | '
                     f'{fmt_proc(r["cpu_per_command"], 1e6, 0)} | '
                     f'{fmt_proc(r["core_percent"], 1.0, 1)} |')
    return '\n'.join(lines)


def ratios(rows: list[dict]) -> str | None:
    """The naive-baseline table; None when the run has no rate with both."""
    by = {(r['scenario'], r['rate']): r for r in rows}
    if not any(('naive', rate) in by for scenario, rate in by if scenario == 'allocator'):
        return None
    lines = ['| rate (Hz) | CPU per command: naive / allocator_node | '
             'p99 hop latency: naive / allocator_node | drops: naive, allocator_node |',
             '|---|---|---|---|']
    for (scenario, rate), ours in sorted(by.items(), key=lambda kv: kv[0][1]):
        naive = by.get(('naive', rate))
        if scenario != 'allocator' or naive is None:
            continue
        cpu = naive['cpu_per_command']['naive_allocator'] / max(
            ours['cpu_per_command']['allocator_node'], 1e-12)
        p99 = naive['hop'][1] / ours['hop'][1] if ours['hop'][1] > 0 else math.nan
        lines.append(f'| {rate:g} | {cpu:.2f} x | {p99:.2f} x | '
                     f'{naive["hop_drops"]}, {ours["hop_drops"]} |')
    return '\n'.join(lines)


def with_without(rows: list[dict]) -> str | None:
    """What the codec and the EventsExecutor buy: CPU per command and p99 hop without each,
    over allocator_node with both, same rate, same run; None when not measured."""
    by = {(r['scenario'], r['rate']): r for r in rows}
    lines = ['| rate (Hz) | without | CPU per command: without / with | '
             'p99 hop: without / with | drops: without, with |', '|---|---|---|---|---|']
    for (scenario, rate), row in sorted(by.items(), key=lambda kv: kv[0][1]):
        ours = by.get(('allocator', rate))
        if scenario not in WITHOUT or ours is None:
            continue
        cpu = row['cpu_per_command']['allocator_node'] / max(
            ours['cpu_per_command']['allocator_node'], 1e-12)
        p99 = row['hop'][1] / ours['hop'][1] if ours['hop'][1] > 0 else math.nan
        lines.append(f'| {rate:g} | {WITHOUT[scenario]} | {cpu:.2f} x | {p99:.2f} x | '
                     f'{row["hop_drops"]}, {ours["hop_drops"]} |')
    return '\n'.join(lines) if len(lines) > 2 else None


def battery_cost(rows: list[dict]) -> str | None:
    """What the battery_state stream costs allocator_node on BlueROV2 Heavy: heavy-battery
    over heavy at each rate of the run; None when not measured."""
    by = {(r['scenario'], r['rate']): r for r in rows}
    lines = ['| rate (Hz) | battery_state | CPU per command (us): without / with | ratio | '
             'p99 hop (ms): without / with | drops: without, with | battery readings taken '
             '/ sent | supplies applied per s |', '|---|---|---|---|---|---|---|---|']
    for (scenario, rate), row in sorted(by.items(), key=lambda kv: kv[0][1]):
        base = by.get(('heavy', rate))
        if scenario not in BATTERY_STREAMS or base is None:
            continue
        cpu = row['cpu_per_command']['allocator_node']
        cpu0 = base['cpu_per_command']['allocator_node']
        battery = row['battery']
        taken = '?' if battery['taken'] is None else battery['taken']
        per_s = '?' if battery['updates_per_s'] is None else f'{battery["updates_per_s"]:.1f}'
        lines.append(f'| {rate:g} | {BATTERY_STREAMS[scenario]} | '
                     f'{cpu0 * 1e6:.0f} / {cpu * 1e6:.0f} | '
                     f'{cpu / max(cpu0, 1e-12):.2f} x | {base["hop"][1]:.2f} / '
                     f'{row["hop"][1]:.2f} | {base["hop_drops"]}, {row["hop_drops"]} | '
                     f'{taken} / {battery["sent"]} | {per_s} |')
    return '\n'.join(lines) if len(lines) > 2 else None


def above_floor(rows: list[dict]) -> str | None:
    """Per node with its floor in the same run: the floor's CPU per command, the node's, and
    the difference (what the package's own code costs on top of rclpy and Fast DDS)."""
    by = {(r['scenario'], r['rate']): r for r in rows}
    lines = ['| scenario | rate (Hz) | node | floor: us, % of a core | node: us, % of a core '
             '| above the floor: us, % of a core |', '|---|---|---|---|---|---|']
    for (scenario, rate), floor in sorted(by.items(), key=lambda kv: kv[0][1]):
        ours = by.get((FLOOR_OF.get(scenario), rate))
        if ours is None:
            continue
        for shape, node in FLOOR_NODE.items():
            if shape not in floor['cpu_per_command'] or node not in ours['cpu_per_command']:
                continue
            f_us = 1e6 * floor['cpu_per_command'][shape]
            n_us = 1e6 * ours['cpu_per_command'][node]
            f_pc, n_pc = floor['core_percent'][shape], ours['core_percent'][node]
            lines.append(f'| {ours["scenario"]} | {rate:g} | {SHORT[node]} | {f_us:.0f}, '
                         f'{f_pc:.1f} | {n_us:.0f}, {n_pc:.1f} | {n_us - f_us:.0f}, '
                         f'{n_pc - f_pc:.1f} |')
    return '\n'.join(lines) if len(lines) > 2 else None


# scenario -> what its allocator publishes, for the targets' labels
TARGET_OUTPUTS = {'allocator': 'all 5 outputs published',
                  'heavy-battery': 'all 6 outputs (with cmd_pwm) published, battery_state at '
                                   '100 Hz'}


def targets(rows: list[dict]) -> str:
    by = {(r['scenario'], r['rate']): r for r in rows}
    out = []

    def check(label, ok, detail):
        out.append(f'- [{"x" if ok else " "}] {label}: {detail}')
    for scenario, outputs in TARGET_OUTPUTS.items():
        name = 'allocator' + (f' ({HEAVY_NAMES[scenario]})' if scenario in HEAVY_NAMES else '')
        a2k = by.get((scenario, 2000.0))
        if a2k:
            check(f'{name} sustains 2000 Hz, zero drops, {outputs}',
                  a2k['hop_drops'] == 0 and a2k['achieved'] >= 1900 and a2k['all_outputs'],
                  f'{a2k["achieved"]:.0f} Hz achieved, {a2k["hop_drops"]} dropped of '
                  f'{a2k["sent"]}, all outputs {"yes" if a2k["all_outputs"] else "no"}')
        a1k = by.get((scenario, 1000.0))
        if a1k:
            p99, core = a1k['hop'][1], a1k['core_percent']['allocator_node']
            check(f'{name} at 1000 Hz: p99 hop <= {TARGET_HOP_P99:g} ms, '
                  f'<= {TARGET_ALLOC_CORE:g} % of a core, {outputs}',
                  p99 <= TARGET_HOP_P99 and core <= TARGET_ALLOC_CORE and a1k['all_outputs'],
                  f'p99 {p99:.2f} ms, {core:.1f} %, all outputs '
                  f'{"yes" if a1k["all_outputs"] else "no"}')
    heavy = by.get(('heavy-battery', NOMINAL_RATE))
    if heavy:
        core = heavy['core_percent']['allocator_node']
        check(f'allocator ({HEAVY_NAMES["heavy-battery"]}) at 100 Hz <= '
              f'{TARGET_NODE_CORE:g} % of a core, zero drops, {TARGET_OUTPUTS["heavy-battery"]}',
              core <= TARGET_NODE_CORE and heavy['hop_drops'] == 0 and heavy['all_outputs'],
              f'{core:.1f} %, {heavy["hop_drops"]} dropped, all outputs '
              f'{"yes" if heavy["all_outputs"] else "no"}')
    for mode in ('separate', 'composed'):
        c1k = by.get((mode, 1000.0))
        if c1k:
            drops = c1k['hop_drops'] + (c1k['driver_missed'] or 0) + c1k['unestimated']
            check(f'chain ({mode}) at 1000 Hz: zero drops, p99 <= {TARGET_CHAIN_P99:g} ms',
                  drops == 0 and c1k['driver_missed'] is not None
                  and c1k['chain'][1] <= TARGET_CHAIN_P99,
                  f'{drops} dropped, p99 {c1k["chain"][1]:.2f} ms')
    nominal = by.get(('nominal', NOMINAL_RATE))
    if nominal:
        worst = max(nominal['core_percent'].values())
        check(f'each node at 100 Hz <= {TARGET_NODE_CORE:g} % of a core',
              worst <= TARGET_NODE_CORE, fmt_proc(nominal['core_percent'], 1.0, 1) + ' %')
    composed = by.get(('nominal-composed', NOMINAL_RATE))
    if composed:
        core = composed['core_percent']['sauvim_pipeline']
        budget = len(SEPARATE) * TARGET_NODE_CORE
        check(f'the three nodes composed at 100 Hz <= {budget:g} % of a core (each node\'s '
              f'{TARGET_NODE_CORE:g} %), <= {TARGET_COMPOSED_MB:g} MB resident',
              core <= budget and composed['memory_mb']['sauvim_pipeline'][0]
              <= TARGET_COMPOSED_MB,
              f'{core:.1f} %, {composed["memory_mb"]["sauvim_pipeline"][0]:.0f} MB')
    return '\n'.join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[100.0, 1000.0, 2000.0])
    parser.add_argument('--duration', type=float, default=10.0, help='s per run (measured)')
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS),
                        choices=list(SCENARIOS))
    parser.add_argument('--driver-rate', type=float, default=1000.0,
                        help='driver publish_rate in the separate and composed runs (Hz)')
    parser.add_argument('--repeat', type=int, default=1)
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: random in 201..232)')
    parser.add_argument('--json', help='also write the rows to this file')
    args = parser.parse_args(argv)
    plan = [(s, rate) for rate in args.rates for s in args.scenarios
            if s not in ONLY_AT_NOMINAL_RATE]
    plan += [(s, NOMINAL_RATE) for s in ONLY_AT_NOMINAL_RATE if s in args.scenarios]
    load_before = load_average()
    started = time.monotonic()
    results: dict[tuple, list] = {}
    for round_ in range(args.repeat):
        for scenario, rate in plan:
            print(f'[{round_ + 1}/{args.repeat}] {scenario} at {rate:g} Hz ...',
                  file=sys.stderr, flush=True)
            results.setdefault((scenario, rate), []).append(measure(scenario, rate, args))
    rows = [median_row(results[key]) for key in plan]
    if args.repeat > 1:
        print('\nPer run (drops of the hop, p99 hop ms; the machine: longest hold-up ms, '
              'drops within a hold-up or 20 ms after it, steal ms):')
        for (scenario, rate), runs in results.items():
            print(f'  {scenario} at {rate:g} Hz: ' + ', '.join(
                f'{r["hop_drops"]} / {r["hop"][1]:.2f} ({r["hold_up_max"]:.1f}, '
                f'{r["drops_in_hold_ups"]}, {1e3 * r["steal"]:.0f})' for r in runs))
    print(f'\nMachine: {machine_description()}; load average before {load_before}, after '
          f'{load_average()}; {args.repeat} repeat(s) of {args.duration:g} s per run, '
          f'{time.monotonic() - started:.0f} s in all.')
    print(f'Fast DDS profile of the nodes: {fastdds_profile()}; the naive baseline and the '
          'load processes: Fast DDS defaults.\n')
    print(table(rows))
    print('\nMemory at the end of each measured phase, resident / unique MB (the largest over '
          'the repeats):\n')
    for r in rows:
        print(f'- {r["scenario"]} at {r["rate"]:g} Hz: ' + ', '.join(
            f'{SHORT.get(n, n)} {rss:.0f} / {own:.0f}'
            for n, (rss, own) in r['memory_mb'].items()))
    naive = ratios(rows)
    if naive:
        print('\nAgainst the naive baseline (same load, same run):\n')
        print(naive)
    else:
        print('\n(no naive baseline in this run: add naive to --scenarios for the ratios)')
    buys = with_without(rows)
    if buys:
        print('\nWhat the codec and the EventsExecutor buy (allocator_node without each / with '
              'both, same run):\n')
        print(buys)
    cost = battery_cost(rows)
    if cost:
        print('\nWhat the battery_state stream costs allocator_node on BlueROV2 Heavy '
              '(heavy-battery / heavy, same run):\n')
        print(cost)
    floor = above_floor(rows)
    if floor:
        print('\nAbove the floor (benchmarks/floor_nodes.py: the same topics, QoS, timers and '
              'executor, no work; same run): CPU per command (us)\n')
        print(floor)
    checks = targets(rows)
    if checks:
        print('\nTargets:\n')
        print(checks)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == '__main__':
    sys.exit(main())
