"""Thruster geometry from robot descriptions: the real BlueROV2 description (xacro and the
URDF xacro expands), the package's own descriptions, and each error with its message."""

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sauvim_thrusters.vehicle.config import ConfigError, SystemConfig, load_config
from sauvim_thrusters.vehicle.description import (load_description, parse_description,
                                                  rank_report, thruster_geometry)
from sauvim_thrusters.vehicle.params_file import read_params_file
from support import HEAVY, REAL_DESCRIPTION as REAL, ROOT, real_bluerov2_params

FRAME = 'bluerov2/base_link'
JOINTS = {f'thruster{i}': f'thruster{i}' for i in range(1, 7)}
needs_real = pytest.mark.skipif(not REAL.exists(), reason=f'{REAL} not found (SAUVIM_SHARED)')

# The joint origins (xyz, rpy) and axes of shared/urdf/.../thrusters.xacro, copied by hand.
REAL_ORIGINS = {
    'thruster1': ((0.1355, -0.1, -0.0725), (0, 0, 0.7853981634), 1.0),
    'thruster2': ((0.1355, 0.1, -0.0725), (0, 0, -0.7853981634), 1.0),
    'thruster3': ((-0.1475, -0.1, -0.0725), (0, 0, 2.3561944902), -1.0),
    'thruster4': ((-0.1475, 0.1, -0.0725), (0, 0, -2.3561944902), -1.0),
    'thruster5': ((0.0025, -0.1105, -0.005), (0, -1.5707963268, 0), 1.0),
    'thruster6': ((0.0025, 0.1105, -0.005), (0, -1.5707963268, 0), -1.0),
}


def hand_tcm(com=(0.0, 0.0, 0.0)):
    """Columns [u; (r - c) x u] worked out by hand: the yawed thrusters' axis is
    sign (cos yaw, sin yaw, 0); the pitched ones' sign (cos p, 0, -sin p)."""
    columns = []
    for xyz, (_, pitch, yaw), sign in REAL_ORIGINS.values():
        if pitch:
            u = sign * np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
        else:
            u = sign * np.array([math.cos(yaw), math.sin(yaw), 0.0])
        r = np.array(xyz) - np.array(com)
        moment = [r[1] * u[2] - r[2] * u[1], r[2] * u[0] - r[0] * u[2],
                  r[0] * u[1] - r[1] * u[0]]
        columns.append(np.concatenate([u, moment]))
    return np.array(columns).T


@needs_real
def test_real_description_from_xacro_matches_the_hand_computation():
    text = load_description(str(REAL))
    geometry = thruster_geometry(parse_description(text), FRAME, JOINTS)
    np.testing.assert_allclose(geometry.tcm(), hand_tcm(), rtol=0, atol=1e-9)
    # the base link's inertial origin: z_cog = -1.01 ((14.8 + 0.42) / (1000 * 0.01))^(1/3) 0.1
    cfg = SystemConfig.from_parameters(real_bluerov2_params(
        **{'geometry.urdf_file': str(REAL), 'geometry.center_of_mass_from_description': True}))
    z_cog = -1.01 * ((14.8 + 6 * 0.07) / (1000 * 0.4 * 0.25 * 0.1)) ** (1 / 3) * 0.1
    assert cfg.center_of_mass == pytest.approx((0.0, 0.0, z_cog), abs=1e-12)
    np.testing.assert_allclose(cfg.geometry.full, hand_tcm((0.0, 0.0, z_cog)), atol=1e-9)


@needs_real
def test_real_description_expanded_by_the_xacro_executable_file_and_parameter(tmp_path):
    xacro = shutil.which('xacro') or str(Path(sys.executable).parent / 'xacro')
    urdf = tmp_path / 'bluerov2.urdf'
    subprocess.run([xacro, str(REAL), '-o', str(urdf)], check=True, timeout=60)
    from_file = SystemConfig.from_parameters(
        real_bluerov2_params(**{'geometry.urdf_file': str(urdf)}))
    from_param = SystemConfig.from_parameters(
        real_bluerov2_params(robot_description=urdf.read_text()))
    from_topic = SystemConfig.from_parameters(real_bluerov2_params(), urdf.read_text())
    for cfg in (from_file, from_param, from_topic):
        np.testing.assert_allclose(cfg.geometry.full, hand_tcm(), rtol=0, atol=1e-9)
    # the topic's description outranks the parameter and the file
    both = SystemConfig.from_parameters(real_bluerov2_params(robot_description='<robot name="x"/>'),
                                        urdf.read_text())
    np.testing.assert_allclose(both.geometry.full, hand_tcm(), atol=1e-9)


@needs_real
def test_real_description_with_xacro_args_and_rank_of_all_six_axes():
    text = load_description(str(REAL), {'namespace': 'rov', 'simulation': 'false'})
    geometry = thruster_geometry(parse_description(text), 'rov/base_link', JOINTS)
    np.testing.assert_allclose(geometry.tcm(), hand_tcm(), atol=1e-9)
    report = rank_report(geometry.tcm())
    assert (report.rank, report.nullspace_dimension) == (5, 1)
    assert len(report.lost) == 1 and 'pitch' in report.lost[0]


@pytest.mark.parametrize('vehicle', ['sauvim', 'bluerov2_heavy', 'bluerov2'])
def test_own_descriptions_give_exactly_the_configs_tcm(vehicle):
    cfg = load_config(str(ROOT / 'config' / f'{vehicle}.yaml'))
    params = cfg.to_parameters()
    for name in cfg.names:
        del params[f'thrusters.{name}.position'], params[f'thrusters.{name}.direction']
    params.update({'geometry.source': 'robot_description', 'center_of_mass': [0.0, 0.0, 9.0],
                   'geometry.center_of_mass_from_description': True,
                   'geometry.urdf_file': str(ROOT / 'config' / f'{vehicle}.urdf.xacro')})
    described = SystemConfig.from_parameters(params)
    assert np.array_equal(described.geometry.full, cfg.geometry.full)
    assert described.center_of_mass == cfg.center_of_mass
    for a, b in zip(described.thrusters, cfg.thrusters):
        assert a.position == b.position and a.direction == b.direction


def test_heavy_description_config_equals_the_parameter_config():
    params = read_params_file(str(ROOT / 'config' / 'bluerov2_heavy_description.yaml'),
                              'allocator_node')
    with pytest.raises(ConfigError, match='robot_description needs a description'):
        SystemConfig.from_parameters(params)
    params['geometry.urdf_file'] = str(ROOT / 'config' / 'bluerov2_heavy.urdf.xacro')
    described = SystemConfig.from_parameters(params)
    assert np.array_equal(described.geometry.full, load_config(str(HEAVY)).geometry.full)
    with pytest.raises(ConfigError, match="'center_of_mass': comes from the description"):
        described.with_values({'center_of_mass': [0.0, 0.0, 0.1]})
    # a centre-of-mass change keeps the description's geometry
    moved = described.with_values({'geometry.center_of_mass_from_description': False,
                                   'center_of_mass': [0.0, 0.0, 0.1]})
    assert moved.center_of_mass == (0.0, 0.0, 0.1)
    np.testing.assert_array_equal(moved.geometry.full[:3], described.geometry.full[:3])


def test_thrust_sign_and_joint_parameters_through_the_config():
    cfg = load_config(str(HEAVY))
    params = cfg.to_parameters()
    params.update({'geometry.source': 'robot_description',
                   'geometry.urdf_file': str(ROOT / 'config' / 'bluerov2_heavy.urdf.xacro'),
                   'thrusters.front_port.thrust_sign': -1,
                   # two thrusters swapped onto each other's joints
                   'thrusters.rear_port.joint': 'rear_stbd',
                   'thrusters.rear_stbd.joint': 'rear_port'})
    described = SystemConfig.from_parameters(params)
    by_name = {t.name: t for t in cfg.thrusters}
    got = {t.name: t for t in described.thrusters}
    assert got['front_port'].direction == tuple(-c for c in by_name['front_port'].direction)
    assert got['rear_port'].position == by_name['rear_stbd'].position
    assert got['rear_stbd'].direction == by_name['rear_port'].direction
    params['thrusters.front_port.thrust_sign'] = 0
    with pytest.raises(ConfigError, match=r"front_port.thrust_sign': must be \+1 or -1, got 0"):
        SystemConfig.from_parameters(params)
