"""The speed benchmark's harness runs end to end (a short run; no timing is checked), its
floor (benchmarks/floor_nodes.py) carries every stamp through each node's shape, and its watch
of the machine's hold-ups sees a stopped process and places drops inside them."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

from support import INSTALL_BIN, ROOT

sys.path.insert(0, str(ROOT / 'benchmarks'))
from pipeline_load import Run  # noqa: E402


def _bench(scenario: str, tmp_path):
    """A 2 s run of one scenario at 100 Hz: (the process, its one row)."""
    run, rows = _bench_rows([scenario], tmp_path)
    (row,) = rows
    return run, row


def _bench_rows(scenarios: list[str], tmp_path):
    """A 2 s run of the scenarios at 100 Hz, with a temporary directory and ROS logs of its
    own: (the process, its rows)."""
    out = tmp_path / 'rows.json'
    (tmp_path / 'tmp').mkdir()
    env = {**os.environ, 'PATH': f'{INSTALL_BIN}{os.pathsep}{os.environ["PATH"]}',
           'TMPDIR': str(tmp_path / 'tmp')}
    env.pop('ROS_LOG_DIR', None)
    run = subprocess.run(
        [sys.executable, str(ROOT / 'benchmarks' / 'bench_pipeline.py'), '--rates', '100',
         '--duration', '2', '--scenarios', *scenarios, '--domain',
         os.environ['ROS_DOMAIN_ID'], '--json', str(out)],
        capture_output=True, text=True, timeout=180, env=env)
    assert run.returncode == 0, run.stdout + run.stderr
    return run, json.loads(out.read_text())


def test_a_short_benchmark_run_prints_its_table_and_counts_every_command(tmp_path):
    run, row = _bench('allocator', tmp_path)
    assert '| scenario | rate (Hz) |' in run.stdout
    assert '| allocator | 100 |' in run.stdout
    assert row['exit_codes'] == {'allocator_node': 0}
    assert row['sent'] >= 150  # 2 s at 100 Hz, whatever the sender had to skip
    assert row['hop_drops'] == 0
    # every command the allocator took, by its own diagnostics counter
    assert row['taken']['allocator_node'] == row['sent']
    # the recorder subscribed to every allocator output and got each as often as the voltages
    assert row['all_outputs'] is True
    p50, p99, worst = row['hop']
    assert 0.0 < p50 <= p99 <= worst
    assert row['cpu_per_command']['allocator_node'] > 0.0
    resident, unique = row['memory_mb']['allocator_node']  # read while the node still ran
    assert 0.0 < unique < resident
    assert row['hold_up_max'] >= 0.0 and row['drops_in_hold_ups'] == 0
    # the nodes' logs, the ROS logs and the load run's files are gone with a clean run
    assert list((tmp_path / 'tmp').iterdir()) == []


def test_the_esc_scenario_with_a_battery_stream_counts_every_reading(tmp_path):
    _, row = _bench('heavy-battery', tmp_path)
    assert row['hop_drops'] == 0 and row['taken']['allocator_node'] == row['sent']
    # every output, thrusters/cmd_pwm too, for every command
    assert row['all_outputs'] is True
    battery = row['battery']
    assert battery['sent'] >= 150 and battery['taken'] == battery['sent']
    assert battery['supply_updates'] > 0  # the sagging battery moved the supply in use


def test_the_composed_pipeline_at_100_hz_is_held_to_the_three_nodes_budget(tmp_path):
    run, row = _bench('nominal-composed', tmp_path)
    assert row['exit_codes'] == {'sauvim_pipeline': 0}
    assert row['hop_drops'] == 0 and row['unestimated'] == 0 and row['readings'] >= 150
    assert '] the three nodes composed at 100 Hz <= 15 % of a core' in run.stdout
    assert row['memory_mb']['sauvim_pipeline'][0] > 0.0


def test_the_floor_shapes_carry_every_stamp_through_the_pipeline(tmp_path):
    _, row = _bench('floor-nominal', tmp_path)
    assert row['exit_codes'] == {'floor_allocator': 0, 'floor_driver': 0, 'floor_estimator': 0}
    assert row['hop_drops'] == 0 and row['sent'] >= 150
    # the driver's shape samples at 100 Hz and the estimator's answers every reading
    assert row['readings'] >= 150 and row['unestimated'] == 0
    assert row['chain_drops'] == 0 and 0.0 < row['chain'][0] <= row['chain'][1]
    assert all(cpu > 0.0 for cpu in row['cpu_per_command'].values())


def test_the_esc_floor_publishes_every_output_of_the_esc_allocator(tmp_path):
    _, row = _bench('floor-heavy', tmp_path)
    assert row['exit_codes'] == {'floor_allocator': 0}
    assert row['hop_drops'] == 0 and row['all_outputs'] is True  # cmd_pwm too


def _row(scenario, cpu_us):
    return {'scenario': scenario, 'rate': 100.0,
            'cpu_per_command': {n: us * 1e-6 for n, us in cpu_us.items()},
            'core_percent': {n: us * 1e-2 for n, us in cpu_us.items()}}  # at 100 Hz


def test_the_table_above_the_floor_pairs_each_node_with_its_shape_of_the_same_run():
    import bench_pipeline
    rows = [_row('nominal', {'allocator_node': 480, 'thruster_driver_node': 690,
                             'estimator_node': 720}),
            _row('floor-nominal', {'floor_allocator': 280, 'floor_driver': 370,
                                   'floor_estimator': 300}),
            _row('floor', {'floor_allocator': 270})]  # its allocator row is not in this run
    lines = bench_pipeline.above_floor(rows).splitlines()
    assert lines[2:] == ['| nominal | 100 | alloc | 280, 2.8 | 480, 4.8 | 200, 2.0 |',
                         '| nominal | 100 | drv | 370, 3.7 | 690, 6.9 | 320, 3.2 |',
                         '| nominal | 100 | est | 300, 3.0 | 720, 7.2 | 420, 4.2 |']
    assert bench_pipeline.above_floor(rows[1:]) is None  # no node row beside the floor


WATCHED = """
import sys, time
sys.path.insert(0, sys.argv[1])
from harness import HoldUpWatch
watch = HoldUpWatch()
watch.start()
print('started', flush=True)
time.sleep(1.0)
watch.stop()
print(max(late for _, late in watch.hold_ups) * 1e-6 if watch.hold_ups else 0.0)
"""


def test_the_watch_sees_its_process_held_up():
    child = subprocess.Popen([sys.executable, '-c', WATCHED, str(ROOT / 'benchmarks')],
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == 'started'
    time.sleep(0.2)
    child.send_signal(signal.SIGSTOP)  # as a hypervisor or a busy machine would hold it
    time.sleep(0.1)
    child.send_signal(signal.SIGCONT)
    longest = float(child.communicate(timeout=10)[0])
    assert child.returncode == 0
    assert 90.0 <= longest <= 1000.0  # ms: the 100 ms it was stopped, and no more than the run


def test_drops_are_placed_within_the_hold_ups_or_just_after():
    ms = 1_000_000
    sent = np.arange(0, 1000 * ms, ms, dtype=np.int64)  # 1 kHz for 1 s
    answered = sent[(sent < 400 * ms) | (sent >= 470 * ms)]  # 70 ms of commands lost
    run = Run(rate=1000.0, duration=1.0, sent_stamps=sent, wall=1.0, cpu={},
              voltage=np.stack([answered, answered + ms, answered], axis=1),
              speed=np.zeros((0, 2)), estimate=np.zeros((0, 2)), counters={}, skipped=0,
              hold_ups=[(450 * ms, 60 * ms)])  # held up from 390 to 450 ms
    # 400..449 inside, 450..469 within the 20 ms after it
    assert run.drops_in_hold_ups() == 70
    assert run.drops_in_hold_ups(margin_ms=0.0) == 51
    assert Run(**{**run.__dict__, 'hold_ups': []}).drops_in_hold_ups() == 0
