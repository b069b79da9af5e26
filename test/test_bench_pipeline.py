"""The speed benchmark's harness runs end to end (a short run; no timing is checked)."""

import json
import os
import subprocess
import sys

from support import INSTALL_BIN, ROOT


def _bench(scenario: str, tmp_path):
    """A 2 s run of one scenario at 100 Hz: (the process, its one row)."""
    out = tmp_path / 'rows.json'
    env = {**os.environ, 'PATH': f'{INSTALL_BIN}{os.pathsep}{os.environ["PATH"]}'}
    run = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'bench_pipeline.py'), '--rates', '100',
         '--duration', '2', '--scenarios', scenario, '--domain',
         os.environ['ROS_DOMAIN_ID'], '--json', str(out)],
        capture_output=True, text=True, timeout=180, env=env)
    assert run.returncode == 0, run.stdout + run.stderr
    (row,) = json.loads(out.read_text())
    return run, row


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


def test_the_esc_scenario_with_a_battery_stream_counts_every_reading(tmp_path):
    _, row = _bench('heavy-battery', tmp_path)
    assert row['hop_drops'] == 0 and row['taken']['allocator_node'] == row['sent']
    # every output, thrusters/cmd_pwm too, for every command
    assert row['all_outputs'] is True
    battery = row['battery']
    assert battery['sent'] >= 150 and battery['taken'] == battery['sent']
    assert battery['supply_updates'] > 0  # the sagging battery moved the supply in use
