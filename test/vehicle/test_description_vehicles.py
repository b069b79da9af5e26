"""Descriptions of other vehicles, written here: other layouts, xacro macros, thrusters on
nested links through fixed and movable joints, reversed propellers, non-unit axes. The
expected geometry is composed independently with scipy's rotations (URDF rpy is extrinsic
x-y-z: R = Rz(yaw) Ry(pitch) Rx(roll))."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sauvim_thrusters.vehicle.description import (load_description, parse_description,
                                                  thruster_geometry)
from sauvim_thrusters.vehicle.geometry import thruster_configuration_matrix

# A survey AUV (torpedo) with a tilting pod and two reversed propellers: base_link ->
# (fixed, yawed and lifted) frame -> (revolute "tilt", at zero) pod -> thrusters.
AUV = '''<?xml version="1.0"?>
<robot name="survey_auv" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="tilt_pitch" default="0.3"/>
  <xacro:property name="arm" value="0.42"/>
  <xacro:macro name="thruster" params="name parent xyz rpy axis:='1 0 0'">
    <link name="${name}_prop"><visual><geometry>
      <mesh filename="package://survey_auv_description/meshes/prop.dae"/></geometry></visual>
    </link>
    <joint name="${name}_joint" type="continuous">
      <parent link="${parent}"/><child link="${name}_prop"/>
      <origin xyz="${xyz}" rpy="${rpy}"/><axis xyz="${axis}"/>
    </joint>
  </xacro:macro>
  <link name="base_link"/>
  <link name="frame"/>
  <link name="pod"/>
  <link name="mast"/>
  <joint name="frame_mount" type="fixed">
    <parent link="base_link"/><child link="frame"/>
    <origin xyz="0.1 -0.05 0.2" rpy="0 0 ${pi/2}"/>
  </joint>
  <joint name="tilt" type="revolute">
    <parent link="frame"/><child link="pod"/>
    <origin xyz="-0.6 0 0" rpy="0 $(arg tilt_pitch) 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <joint name="mast_joint" type="prismatic">
    <parent link="base_link"/><child link="mast"/>
    <origin xyz="0 0 0.3" rpy="0.2 -0.1 0.4"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.5" effort="10" velocity="1"/>
  </joint>
  <xacro:thruster name="main" parent="pod" xyz="-0.2 0 0" rpy="0 0 0"/>
  <xacro:thruster name="port" parent="frame" xyz="0 ${arm} 0" rpy="0 0 0.5" axis="-1 0 0"/>
  <xacro:thruster name="stbd" parent="frame" xyz="0 -${arm} 0" rpy="0 0 -0.5"/>
  <xacro:thruster name="vertical" parent="mast" xyz="0.05 0 0" rpy="0 0 0" axis="0 0 3"/>
  <xacro:thruster name="lateral" parent="pod" xyz="0 0 0.1" rpy="1.1 0.2 -0.7"
                  axis="0.2 0.5 -0.4"/>
</robot>
'''

# frame link, joint origins (xyz, rpy), and the chain of each thruster, for the check
CHAIN = {
    'frame_mount': ((0.1, -0.05, 0.2), (0, 0, np.pi / 2)),
    'tilt': ((-0.6, 0, 0), (0, 0.3, 0)),
    'mast_joint': ((0, 0, 0.3), (0.2, -0.1, 0.4)),
    'main_joint': ((-0.2, 0, 0), (0, 0, 0)),
    'port_joint': ((0, 0.42, 0), (0, 0, 0.5)),
    'stbd_joint': ((0, -0.42, 0), (0, 0, -0.5)),
    'vertical_joint': ((0.05, 0, 0), (0, 0, 0)),
    'lateral_joint': ((0, 0, 0.1), (1.1, 0.2, -0.7)),
}
PATHS = {'main_joint': ['frame_mount', 'tilt', 'main_joint'],
         'port_joint': ['frame_mount', 'port_joint'],
         'stbd_joint': ['frame_mount', 'stbd_joint'],
         'vertical_joint': ['mast_joint', 'vertical_joint'],
         'lateral_joint': ['frame_mount', 'tilt', 'lateral_joint']}
AXIS = {'main_joint': (1, 0, 0), 'port_joint': (-1, 0, 0), 'stbd_joint': (1, 0, 0),
        'vertical_joint': (0, 0, 3), 'lateral_joint': (0.2, 0.5, -0.4)}


def expected(joint, sign=1.0, chain=CHAIN, paths=PATHS, axes=AXIS):
    position, rotation = np.zeros(3), Rotation.identity()
    for name in paths[joint]:
        xyz, rpy = chain[name]
        position = position + rotation.apply(xyz)
        rotation = rotation * Rotation.from_euler('xyz', rpy)
    axis = np.array(axes[joint], dtype=float)
    return position, sign * rotation.apply(axis / np.linalg.norm(axis))


@pytest.fixture
def auv(tmp_path):
    path = tmp_path / 'survey_auv.urdf.xacro'
    path.write_text(AUV)
    return parse_description(load_description(str(path)))


def test_nested_links_fixed_and_movable_joints_reversed_and_non_unit_axes(auv):
    joints = {name: f'{name}_joint' for name in ('main', 'port', 'stbd', 'vertical',
                                                  'lateral')}
    signs = {'stbd': -1}  # a reversed propeller marked by thrust_sign; port by its axis
    g = thruster_geometry(auv, 'base_link', joints, signs)
    for i, (name, joint) in enumerate(joints.items()):
        position, direction = expected(joint, signs.get(name, 1.0))
        np.testing.assert_allclose(g.positions[i], position, atol=1e-12)
        np.testing.assert_allclose(g.directions[i], direction, atol=1e-12)
    assert len(g.notes) == 2 and 'vertical_joint' in g.notes[0]
    np.testing.assert_allclose(
        g.tcm((0.0, 0.0, 0.1)),
        thruster_configuration_matrix(*map(np.array, zip(*(expected(j, signs.get(n, 1.0))
                                                            for n, j in joints.items()))),
                                      np.array([0.0, 0.0, 0.1])), atol=1e-12)


def test_a_frame_inside_the_tree_and_xacro_args(tmp_path):
    path = tmp_path / 'survey_auv.urdf.xacro'
    path.write_text(AUV)
    robot = parse_description(load_description(str(path), {'tilt_pitch': '-0.25'}))
    g = thruster_geometry(robot, 'frame', {'main': 'main_joint', 'port': 'port_joint'})
    chain = {**CHAIN, 'tilt': ((-0.6, 0, 0), (0, -0.25, 0))}
    for i, joint in enumerate(('main_joint', 'port_joint')):
        paths = {j: p[1:] for j, p in PATHS.items()}  # from frame down
        position, direction = expected(joint, chain=chain, paths=paths)
        np.testing.assert_allclose(g.positions[i], position, atol=1e-12)
        np.testing.assert_allclose(g.directions[i], direction, atol=1e-12)


def _random_tree(rng, n_links):
    """A random tree of links: each joint hangs off an earlier link, random origin."""
    chain, paths, axes, joints_xml = {}, {}, {}, []
    parents = {}
    kinds = ('fixed', 'revolute', 'continuous', 'prismatic')
    for i in range(1, n_links):
        parent = int(rng.integers(0, i))
        xyz = tuple(rng.uniform(-1, 1, 3).round(6))
        rpy = tuple(rng.uniform(-np.pi, np.pi, 3).round(6))
        axis = tuple(rng.uniform(-2, 2, 3).round(3))
        name = f'j{i}'
        chain[name] = (xyz, rpy)
        axes[name] = axis
        parents[i] = parent
        path, k = [], i
        while k != 0:
            path.insert(0, f'j{k}')
            k = parents[k]
        paths[name] = path
        joints_xml.append(
            f'<joint name="{name}" type="{kinds[i % 4]}"><parent link="l{parent}"/>'
            f'<child link="l{i}"/><origin xyz="{" ".join(map(str, xyz))}" '
            f'rpy="{" ".join(map(str, rpy))}"/><axis xyz="{" ".join(map(str, axis))}"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    links = ''.join(f'<link name="l{i}"/>' for i in range(n_links))
    return f'<robot name="r">{links}{"".join(joints_xml)}</robot>', chain, paths, axes


@pytest.mark.parametrize('seed', range(6))
def test_random_trees_follow_the_urdf_convention(seed):
    rng = np.random.default_rng(seed)
    text, chain, paths, axes = _random_tree(rng, 12)
    chosen = [f'j{i}' for i in rng.choice(np.arange(1, 12), 6, replace=False)]
    g = thruster_geometry(parse_description(text), 'l0', {f't{k}': j for k, j in
                                                          enumerate(chosen)})
    for i, joint in enumerate(chosen):
        position, direction = expected(joint, chain=chain, paths=paths, axes=axes)
        np.testing.assert_allclose(g.positions[i], position, atol=1e-12)
        np.testing.assert_allclose(g.directions[i], direction, atol=1e-12)
