"""sauvim_demo: --help without ROS, the config errors it reports (its own and the nodes'),
its network isolation, what it explains (pure), and a short real run."""

import functools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from sauvim_thrusters.demo import sauvim_demo as demo
from sauvim_thrusters.vehicle.config import load_config
from sauvim_thrusters.demo.report import (SCENARIO, StepResult, coupling_line,
                                          find_transients, parse_steps, settling_time, tcm,
                                          tolerance)
from support import CONFIG, executable

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def run_demo(*args, timeout=120, tmpdir=None):
    env = None if tmpdir is None else {**os.environ, 'TMPDIR': str(tmpdir)}
    return subprocess.run([executable('sauvim_demo'), *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


@functools.cache
def _config_text():
    return CONFIG.read_text()


def edited_config(tmp_path, edit):
    doc = yaml.load(_config_text(), Loader=getattr(yaml, 'CSafeLoader', yaml.SafeLoader))
    edit(doc['/**']['ros__parameters'])
    path = tmp_path / 'edited.yaml'
    path.write_text(yaml.dump(doc, Dumper=getattr(yaml, 'CSafeDumper', yaml.SafeDumper)))
    return path


def test_help_exits_0_without_starting_ros():
    code = ('import sys\nfrom sauvim_thrusters.demo import sauvim_demo as demo\n'
            'try:\n    demo.main(["--help"])\nexcept SystemExit as e:\n'
            '    print("exit", e.code, "rclpy" in sys.modules)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60).stdout
    assert 'usage: sauvim_demo' in out and '--bag DIR' in out and '--step-time' in out
    assert out.rstrip().endswith('exit 0 False')  # rclpy never imported


def test_help_of_the_installed_executable():
    result = run_demo('--help', timeout=30)
    assert result.returncode == 0 and 'usage: sauvim_demo' in result.stdout


def _set(path, value):
    def edit(params):
        node = params
        *parents, leaf = path.split('.')
        for key in parents:
            node = node.setdefault(key, {})
        node[leaf] = value
    return edit


def _rename(path, new_leaf):
    def edit(params):
        node = params
        *parents, leaf = path.split('.')
        for key in parents:
            node = node[key]
        node[new_leaf] = node.pop(leaf)
    return edit


@pytest.mark.parametrize('edit, key, suggestion', [
    (_rename('allocation.objective', 'objectiv'), 'allocation.objectiv',
     'allocation.objective'),
    (_rename('thrusters.surge_port.min_thrust', 'min_thurst'),
     'thrusters.surge_port.min_thurst', 'thrusters.surge_port.min_thrust'),
])
def test_a_misspelled_key_is_an_error_with_the_closest_name(tmp_path, edit, key, suggestion):
    """The executable: exit 2, the key and its suggestion, no traceback, no node started (the
    issue's two examples; the table below checks many more in-process)."""
    result = run_demo('--params-file', str(edited_config(tmp_path, edit)), timeout=60)
    assert result.returncode == 2
    assert f"unknown parameter '{key}'; did you mean '{suggestion}'?" in result.stderr
    assert 'Traceback' not in result.stderr + result.stdout
    assert 'ROS_DOMAIN_ID' not in result.stdout  # rejected before any node started


TYPOS = {  # misspelled key -> the name the demo must suggest
    'frame_di': 'frame_id', 'thruster_name': 'thruster_names',
    'centre_of_mass': 'center_of_mass', 'controled_axes': 'controlled_axes',
    'command_timout': 'command_timeout', 'command_max_ag': 'command_max_age',
    'allocation.objectiv': 'allocation.objective',
    'allocation.axis_weight': 'allocation.axis_weights',
    'allocation.deadzone_avoidence': 'allocation.deadzone_avoidance',
    'allocation.use_availabilty': 'allocation.use_availability',
    'publish_rat': 'publish_rate', 'simulation_rate_hz': 'simulation_rate',
    'speed_windw': 'speed_window', 'watchdog_ramp': 'watchdog_ramp_rate',
    'watchdog_brakes': 'watchdog_brake', 'estimator.stale_timout': 'estimator.stale_timeout',
    'estimator.detection_tim': 'estimator.detection_time',
    'estimator.comand_lag': 'estimator.command_lag',
    'estimator.speed_tolerence': 'estimator.speed_tolerance',
    'thrusters.surge_port.min_thurst': 'thrusters.surge_port.min_thrust',
    'thrusters.surge_port.positon': 'thrusters.surge_port.position',
    'thrusters.sway_bow.directon': 'thrusters.sway_bow.direction',
    'thrusters.heave_bow_port.max_forward_trust': 'thrusters.heave_bow_port.max_forward_thrust',
    'thrusters.heave_stern_stbd.time_constnt': 'thrusters.heave_stern_stbd.time_constant',
    'thrusters.sway_stern.sim.rotor_inertai': 'thrusters.sway_stern.sim.rotor_inertia',
    'thrusters.surge_stbd.sim.amplifer_gain': 'thrusters.surge_stbd.sim.amplifier_gain',
    'thrusters.surge_port.sim.gear_ration': 'thrusters.surge_port.sim.gear_ratio',
}
WRONG_TYPES = {  # key -> (value, what the error says)
    'command_timeout': ('fast', 'must be a number'),
    'allocation.objective': (3, 'must be a string'),
    'center_of_mass': ([0.0, 0.0], 'must have 3 elements'),
    'watchdog_brake': ('yes', 'must be true or false'),
    'thrusters.surge_port.position': ('aft', 'must be a list of numbers'),
    'seed': (1.5, 'must be an integer'),
    'controlled_axes': (['surge', 'swy'], 'unknown value(s) swy'),
    'thrusters.sway_bow.max_forward_thrust': (True, 'must be a number'),
}
INTEGERS_FOR_DOUBLES = {'command_timeout': 1, 'publish_rate': 100,
                        'thrusters.surge_port.min_thrust': 15, 'center_of_mass': [0, 0, 0],
                        'thrusters.sway_bow.sim.gear_ratio': 20}


@pytest.mark.parametrize('typo', sorted(TYPOS))
def test_the_table_of_misspelled_keys(tmp_path, typo):
    """Each is an error (exit 2) naming the key and the closest known name; in-process, the
    same check_params_file the executable runs before any node starts."""
    with pytest.raises(demo.DemoError) as err:
        demo.check_params_file(str(edited_config(tmp_path, _set(typo, 1.0))))
    assert err.value.code == 2
    assert f"unknown parameter '{typo}'; did you mean '{TYPOS[typo]}'?" in str(err.value)


def test_a_misspelled_required_key_is_reported_as_the_typo_not_as_missing(tmp_path):
    path = edited_config(tmp_path, _rename('thrusters.sway_bow.sim.rotor_inertia',
                                           'rotor_inertai'))
    with pytest.raises(demo.DemoError) as err:
        demo.check_params_file(str(path))
    assert "'thrusters.sway_bow.sim.rotor_inertai'; did you mean " \
        "'thrusters.sway_bow.sim.rotor_inertia'?" in str(err.value)
    assert 'is required but not set' not in str(err.value)


@pytest.mark.parametrize('key', sorted(WRONG_TYPES))
def test_the_table_of_mistyped_values(tmp_path, key):
    value, problem = WRONG_TYPES[key]
    with pytest.raises(demo.DemoError) as err:
        demo.check_params_file(str(edited_config(tmp_path, _set(key, value))))
    assert err.value.code == 2
    assert f"parameter '{key}'" in str(err.value) and problem in str(err.value)


@pytest.mark.parametrize('key', sorted(INTEGERS_FOR_DOUBLES))
def test_an_integer_where_a_double_is_expected_is_taken(tmp_path, key):
    """The nodes accept it as that double (declared so); the demo must not refuse it first."""
    demo.check_params_file(str(edited_config(tmp_path, _set(key, INTEGERS_FOR_DOUBLES[key]))))


def test_an_invalid_value_is_an_error_naming_it(tmp_path):
    result = run_demo('--params-file',
                      str(edited_config(tmp_path, _set('command_timeout', -1.0))), timeout=60)
    assert result.returncode == 2
    assert "parameter 'command_timeout': must be >= 0.01" in result.stderr
    assert 'Traceback' not in result.stderr


def test_the_driver_only_fault_parameters_are_known(tmp_path):
    path = edited_config(tmp_path, _set('faults', {'surge_port': {'kind': 'none'}}))
    demo.check_params_file(str(path))  # declared by thruster_driver_node: not a typo


def test_a_config_a_node_rejects_prints_the_nodes_reason_and_exits_2(tmp_path):
    """No sim block for one thruster: the allocator's view is fine, the driver refuses. Its
    whole output is kept, in the one folder the run left in the temporary directory."""
    path = edited_config(tmp_path, lambda p: p['thrusters']['sway_bow'].pop('sim'))
    tmp = tmp_path / 'tmp'
    tmp.mkdir()
    result = run_demo('--params-file', str(path), timeout=90, tmpdir=tmp)
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'thruster_driver_node exited with status 2 before the demo could start' \
        in result.stderr
    assert 'missing for sway_bow' in result.stderr  # the node's own words
    assert 'Traceback' not in result.stderr + result.stdout
    [kept] = tmp.iterdir()
    log = kept / 'thruster_driver_node.log'
    assert f'(its whole output: {log})' in result.stderr
    assert 'missing for sway_bow' in log.read_text()


def test_the_demo_isolates_itself_unless_the_user_chose():
    env = {}
    line = demo.isolate_ros_network(env)
    assert 1 <= int(env['ROS_DOMAIN_ID']) <= 101
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert "the demo's own" in line
    env = {'ROS_DOMAIN_ID': '7', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    line = demo.isolate_ros_network(env)
    assert env == {'ROS_DOMAIN_ID': '7', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    assert 'ROS_DOMAIN_ID=7 (yours)' in line and 'SUBNET (yours)' in line


def test_bad_arguments_are_usage_errors():
    for args in (['--steps', '9'], ['--steps', 'x'], ['--step-time', '0'],
                 ['--step-time', '5', '--settle-timeout', '2']):
        with pytest.raises(SystemExit) as exit_:
            demo.parse_args(args)
        assert exit_.value.code == 2
    assert demo.parse_args(['--steps', '1,7-8']).steps == [1, 7, 8]
    assert parse_steps('2-3,2') == [2, 3]


def test_settling_time_is_when_the_estimate_stays_in_the_band():
    ref = np.array([200.0, 0, 0, 0, 0, 0])
    t = np.arange(0.0, 2.0, 0.01)
    est = np.zeros((len(t), 6))
    est[:, 0] = 200.0 * (1 - np.exp(-t / 0.2))
    est[50, 3] = 3 * tolerance(ref)  # a spike on roll at 0.5 s
    t_in = -0.2 * np.log(tolerance(ref) / 200.0)  # surge enters the 8 N band
    assert settling_time(t, est, ref, 0.0) == pytest.approx(max(t_in, 0.51), abs=0.011)
    assert settling_time(t[:20], est[:20], ref, 0.0) is None  # still outside at the end


def test_the_surge_coupling_line_is_computed_from_the_geometry():
    cfg = load_config(str(CONFIG))
    A = tcm(cfg, cfg.center_of_mass)
    wrench = np.array(SCENARIO[0].wrench, dtype=float)
    thrusts = np.linalg.pinv(A) @ wrench
    line = coupling_line(A, wrench, thrusts, list(cfg.names))
    assert line.startswith('pitch stays 0: surge_port, surge_stbd give -100.0 N m')
    assert 'surge 200 N acting 0.50 m below the centre of mass' in line
    assert 'heave_bow_port' in line and '+100.0 N m back' in line


def test_a_centre_of_mass_change_is_named_as_the_transient_it_makes():
    """Heave 150 N balanced about x = 0.40 m, then the centre goes back to 0.05 m: the same
    thrusts give -(0.35 m)(150 N) = -52.5 N m of pitch at once."""
    cfg = load_config(str(CONFIG))
    names, n = list(cfg.names), len(cfg.names)
    heave, surge = SCENARIO[6], SCENARIO[7]
    A_old = tcm(cfg, heave.center_of_mass)
    A_new = tcm(cfg, surge.center_of_mass)
    old_thrusts = np.linalg.pinv(A_old) @ np.array(heave.wrench, float)
    new_thrusts = np.linalg.pinv(A_new) @ np.array(surge.wrench, float)
    t = np.array([10.0, 10.01, 10.5])
    thrusts = np.array([old_thrusts, old_thrusts, new_thrusts])
    est = thrusts @ A_new.T

    def result(step, number, com, wrench_est, cmd_thrust, series):
        return StepResult(number, step, 10.0, 11.0, com, np.array(step.wrench, float),
                          np.array(step.wrench, float), wrench_est, cmd_thrust, np.zeros(n),
                          cmd_thrust, np.zeros(n), 0.5, series)
    previous = result(heave, 7, heave.center_of_mass, np.array(heave.wrench, float),
                      old_thrusts, {})
    current = result(surge, 8, surge.center_of_mass, est[-1], new_thrusts,
                     {'estimated': (t, est), 'estimated_thrust': (t, thrusts)})
    tr = find_transients(cfg, current, previous, names)[0]
    assert tr.axis == 4 and tr.value == pytest.approx(-52.5, abs=0.1)
    assert 'give -52.5 N m about the new one at once' in tr.text()


@pytest.fixture(scope='module')
def short_run(tmp_path_factory):
    """Steps 1 and 3 with a step shorter than the settling: the demo waits and says so."""
    png = tmp_path_factory.mktemp('demo') / 'demo.png'
    tmp = tmp_path_factory.mktemp('tmpdir')
    result = run_demo('--steps', '1,3', '--step-time', '0.5', '--plot', str(png), tmpdir=tmp)
    return result, png, tmp


def test_a_short_run_passes_and_shows_the_whole_loop(short_run):
    result, png, _ = short_run
    out = result.stdout
    assert result.returncode == 0, out + result.stderr
    assert f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} (yours)" in out
    for word in ('cmd thrust N', 'shaft speed rad/s', 'est. thrust N', 'voltage V'):
        assert word in out
    assert out.count('why: pitch stays 0: surge_port, surge_stbd give -100.0 N m') == 1
    assert 'within 8.0 N or N m of the command (3 % of its norm 200.0, plus 2)' in out
    assert 'settling of the estimate into the check band, per step:' in out
    assert 'all steps ok, every node stopped cleanly' in out
    assert 'Traceback' not in out + result.stderr
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_a_step_shorter_than_the_settling_is_held_until_it_settles(short_run):
    out = short_run[0].stdout
    held = [ln for ln in out.splitlines() if 'longer than --step-time 0.5 s' in ln]
    assert len(held) == 2, out
    for line in held:
        settled = float(line.split('settled in the band after ')[1].split(' s')[0])
        assert settled > 0.0 and 'held' in line
    assert 'CHECK FAILED' not in out


def test_a_run_that_passes_leaves_nothing_in_the_temporary_directory(short_run):
    result, _, tmp = short_run
    assert result.returncode == 0
    assert 'removed at the end unless a node fails' in result.stdout
    assert list(tmp.iterdir()) == []


def test_the_package_default_config_is_what_the_demo_loads():
    assert Path(demo.default_params_file()).name == 'sauvim.yaml'
