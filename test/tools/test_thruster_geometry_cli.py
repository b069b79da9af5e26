"""thruster_geometry: the geometry of a description, its TCM, rank and attainable wrench,
as text, JSON and a params YAML that reproduces the geometry."""

import json
import subprocess

import numpy as np
import pytest

from sauvim_thrusters.allocation.allocator import thrust_bounds
from sauvim_thrusters.allocation.wrench_limits import wrench_limits
from sauvim_thrusters.tools.thruster_geometry import main
from sauvim_thrusters.vehicle.config import SystemConfig, load_config
from sauvim_thrusters.vehicle.params_file import read_params_file
from support import HEAVY, INSTALL_BIN, ROOT, SHARED

REAL = SHARED / 'urdf' / 'bluerov2_description' / 'urdf' / 'bluerov2.xacro'
HEAVY_XACRO = ROOT / 'config' / 'bluerov2_heavy.urdf.xacro'


def run(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.skipif(not REAL.exists(), reason=f'{REAL} not found (SAUVIM_SHARED)')
def test_json_of_the_real_description(capsys):
    names = [f'thruster{i}' for i in range(1, 7)]
    code, out, err = run(capsys, REAL, '--frame', 'bluerov2/base_link', '--thrusters', *names,
                         '--json')
    assert code == 0, err
    r = json.loads(out)
    assert r['frame'] == 'bluerov2/base_link' and list(r['thrusters']) == names
    assert (r['rank'], r['nullspace_dimension']) == (5, 1)
    np.testing.assert_allclose(r['thrusters']['thruster1']['position'], [0.1355, -0.1, -0.0725])
    np.testing.assert_allclose(r['thrusters']['thruster6']['direction'], [0, 0, -1], atol=1e-9)
    tcm = np.array(r['tcm'])
    assert tcm.shape == (6, 6)
    assert 'pitch' in r['lost'][0] and r['wrench_limits'] is None


def test_config_limits_equal_the_allocators_and_the_yaml_reproduces_the_geometry(capsys,
                                                                                 tmp_path):
    out_yaml = tmp_path / 'geometry.yaml'
    code, out, err = run(capsys, HEAVY_XACRO, '--config', HEAVY, '--yaml', out_yaml, '--json')
    assert code == 0, err
    r = json.loads(out)
    cfg = load_config(str(HEAVY))
    np.testing.assert_array_equal(r['tcm'], cfg.geometry.full)
    assert (r['rank'], r['nullspace_dimension']) == (6, 2)
    limits = wrench_limits(cfg.geometry.full, cfg.geometry.axis_index, *thrust_bounds(cfg))
    np.testing.assert_allclose(r['wrench_limits']['max'], limits.maximum, rtol=1e-12)
    np.testing.assert_allclose(r['wrench_limits']['min'], limits.minimum, rtol=1e-12)
    # the written YAML, laid over the config with its geometry removed, gives the same TCM
    params = read_params_file(str(HEAVY), 'allocator_node')
    for name in cfg.names:
        del params[f'thrusters.{name}.position'], params[f'thrusters.{name}.direction']
    params.update(read_params_file(str(out_yaml), 'allocator_node', strict=False))
    assert np.array_equal(SystemConfig.from_parameters(params).geometry.full,
                          cfg.geometry.full)
    # the text report has the same numbers
    code, text, _ = run(capsys, HEAVY_XACRO, '--config', HEAVY)
    assert 'rank 6 of 6 controlled axes' in text and 'nullspace dimension 2' in text
    assert f"surge  {limits.maximum[0]:+10.3f}  {limits.minimum[0]:+10.3f}" in text


def test_joint_mapping_signs_xacro_args_and_notes(capsys, tmp_path):
    path = tmp_path / 'boat.urdf.xacro'
    path.write_text('''<robot name="boat" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="beam" default="0.5"/>
  <link name="hull"/><link name="p"/><link name="s"/>
  <joint name="port_motor" type="continuous"><parent link="hull"/><child link="p"/>
    <origin xyz="-1 $(arg beam) 0"/><axis xyz="2 0 0"/></joint>
  <joint name="stbd_motor" type="continuous"><parent link="hull"/><child link="s"/>
    <origin xyz="-1 -$(arg beam) 0"/></joint>
</robot>''')
    code, out, err = run(capsys, path, '--frame', 'hull', '--thrusters', 'port', 'stbd',
                         '--joint', 'port=port_motor', '--joint', 'stbd=stbd_motor',
                         '--xacro-arg', 'beam:=0.8', '--json')
    assert code == 0, err
    r = json.loads(out)
    assert r['thrusters']['stbd']['position'] == [-1.0, -0.8, 0.0]
    assert r['thrusters']['port']['direction'] == [1.0, 0.0, 0.0]
    assert "note: joint 'port_motor': axis [2.0, 0.0, 0.0] of norm 2 normalised" in err
    assert r['rank'] == 2 and len(r['lost']) == 4  # surge and yaw only
    code, out, err = run(capsys, path, '--frame', 'hull', '--thrusters', 'port', 'stbd',
                         '--joint', 'port=port_motor', '--joint', 'stbd=stbd_motor')
    assert 'rank 2 of 6 controlled axes' in out and 'lost:' in out


def test_errors_exit_2_with_the_reason(capsys, tmp_path):
    code, _, err = run(capsys, HEAVY_XACRO, '--thrusters', 'front_port', 'bow')
    assert code == 2
    assert "no joint 'bow' in the description; its joints: front_port, front_stbd" in err
    code, _, err = run(capsys, HEAVY_XACRO)
    assert code == 2 and "'--thrusters': name the thrusters (or give --config)" in err
    code, _, err = run(capsys, HEAVY_XACRO, '--thrusters', 'front_port', '--joint', 'x')
    assert code == 2 and "'x' is not NAME=JOINT" in err
    bad = tmp_path / 'bad.urdf'
    bad.write_text('<robot name="x">\n<link name="a">\n</robot>\n')
    code, _, err = run(capsys, bad, '--thrusters', 'a')
    assert code == 2 and f'{bad}: line 3, column' in err and 'malformed XML' in err


def test_the_installed_executable(tmp_path):
    run_ = subprocess.run([str(INSTALL_BIN / 'thruster_geometry'), str(HEAVY_XACRO),
                           '--config', str(HEAVY), '--json'], capture_output=True, text=True,
                          timeout=60)
    assert run_.returncode == 0, run_.stderr
    assert json.loads(run_.stdout)['rank'] == 6
