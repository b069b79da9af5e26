"""Each way a description can be wrong, with the message that names it."""

import numpy as np
import pytest

from sauvim_thrusters.vehicle.config import ConfigError, SystemConfig, load_config
from sauvim_thrusters.vehicle.description import (DescriptionError, load_description,
                                                  parse_description, thruster_geometry)
from support import CONFIG

SAUVIM = load_config(str(CONFIG))


def robot(joints: str, extra_links: str = '') -> str:
    return f'''<?xml version="1.0"?>
<robot name="test">
  <link name="base_link"/>
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>{extra_links}
{joints}
</robot>'''


def joint(name, child, parent='base_link', xyz='0 0 0', rpy='0 0 0', axis='1 0 0',
          kind='fixed'):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>'
            f'<axis xyz="{axis}"/></joint>')


def geometry(text, joints, frame='base_link', **kwargs):
    return thruster_geometry(parse_description(text), frame, joints, **kwargs)


def test_a_missing_joint_lists_the_joints_that_exist():
    text = robot(joint('j1', 'a') + joint('j2', 'b'))
    with pytest.raises(DescriptionError) as err:
        geometry(text, {'t1': 'j1', 't2': 'jx'})
    assert str(err.value) == ("thruster 't2': no joint 'jx' in the description; its joints: "
                              'j1, j2')


def test_a_joint_not_below_the_frame():
    text = robot(joint('j1', 'a') + joint('j2', 'c', parent='b'), '<link name="e"/>')
    with pytest.raises(DescriptionError) as err:
        geometry(text, {'t1': 'j1', 't2': 'j2'})
    assert "joint 'j2' is not below frame_id 'base_link'" in str(err.value)
    assert "ends at link 'b'" in str(err.value)
    # a frame below the thruster: the thruster is above it, not below
    text = robot(joint('j1', 'a') + joint('j2', 'b', parent='a'))
    with pytest.raises(DescriptionError, match="joint 'j1' is not below frame_id 'a'"):
        geometry(text, {'t1': 'j1'}, frame='a')
    with pytest.raises(DescriptionError, match="frame_id 'hull' is not a link"):
        geometry(text, {'t1': 'j1'}, frame='hull')


@pytest.mark.parametrize('axis', ['0 0 0', 'nan 0 1', '1 inf 0'])
def test_a_zero_or_non_finite_axis(axis):
    text = robot(joint('j1', 'a', axis=axis, kind='continuous'))
    with pytest.raises(DescriptionError) as err:
        geometry(text, {'t1': 'j1'})
    assert "thruster 't1': joint 'j1' has axis" in str(err.value)
    assert 'not a finite nonzero vector' in str(err.value)


def test_a_non_unit_axis_is_normalised_with_a_note():
    text = robot(joint('j1', 'a', axis='0 2 0', kind='continuous'))
    g = geometry(text, {'t1': 'j1'})
    np.testing.assert_array_equal(g.directions, [[0.0, 1.0, 0.0]])
    assert g.notes == ("joint 'j1': axis [0.0, 2.0, 0.0] of norm 2 normalised",)


def test_malformed_xml_names_the_file_and_line(tmp_path):
    bad = robot(joint('j1', 'a')).replace('<link name="b"/>', '<link name="b">')
    with pytest.raises(DescriptionError) as err:
        parse_description(bad, 'robot_description topic')
    assert str(err.value).startswith('robot_description topic: line 6, column')
    assert 'malformed XML (mismatched tag)' in str(err.value)
    path = tmp_path / 'bad.urdf'
    path.write_text(bad)
    with pytest.raises(DescriptionError, match=rf'^{path}: line 6, column \d+: malformed XML'):
        parse_description(load_description(str(path)), str(path))
    # in a file a xacro includes: that file and its line
    inner = tmp_path / 'inner.xacro'
    inner.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro">\n\n  <link>\n'
                     '</robot>\n')
    outer = tmp_path / 'outer.urdf.xacro'
    outer.write_text('<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
                     f'  <xacro:include filename="{inner}"/>\n</robot>\n')
    with pytest.raises(DescriptionError) as err:
        load_description(str(outer))
    assert str(err.value).startswith(f'{inner}: line 4, column 3: malformed XML')


def test_rank_below_the_controlled_axes_says_which_are_lost():
    # SAUVIM with both surge thrusters on one line: no yaw from them, and yaw is lost
    params = SAUVIM.to_parameters()
    joints = ''
    for i, t in enumerate(SAUVIM.thrusters):
        x, y, z = t.position
        if t.name.startswith('sway'):
            x = 0.05  # both sway thrusters at the centre of mass: no yaw moment
        joints += joint(t.name, f'l{i}', xyz=f'{x} {y} {z}',
                        axis=' '.join(map(str, t.direction)), kind='continuous')
    links = ''.join(f'<link name="l{i}"/>' for i in range(len(SAUVIM.thrusters)))
    params.update({'geometry.source': 'robot_description',
                   'robot_description': robot(joints, links)})
    # the surge pair still gives yaw: take it away too
    params['thrusters.surge_stbd.joint'] = 'surge_stbd'
    text = params['robot_description'].replace('-2.55 -0.7 -0.4', '-2.55 0.7 -0.4')
    params['robot_description'] = text
    with pytest.raises(ConfigError) as err:
        SystemConfig.from_parameters(params)
    message = str(err.value)
    assert message.startswith("parameter 'robot_description': the description gives a TCM "
                              'of rank 5 for 6 controlled axes; lost: ')
    assert message.endswith('yaw')


def test_two_thrusters_on_one_joint():
    text = robot(joint('j1', 'a') + joint('j2', 'b'))
    with pytest.raises(DescriptionError) as err:
        geometry(text, {'t1': 'j1', 't2': 'j2', 't3': 'j1'})
    assert str(err.value) == ("thrusters t1 and t3 are on one joint 'j1'; each thruster needs "
                              'a joint of its own')


def test_find_of_a_package_not_installed_names_it_and_package_paths_resolve_it(tmp_path):
    share = tmp_path / 'my_rov_description'
    (share / 'urdf').mkdir(parents=True)
    (share / 'urdf' / 'part.xacro').write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">'
        + joint('j1', 'a', xyz='1 2 3') + '</robot>')
    main = tmp_path / 'rov.urdf.xacro'
    main.write_text('<robot name="rov" xmlns:xacro="http://www.ros.org/wiki/xacro">'
                    '<link name="base_link"/><link name="a"/>'
                    '<xacro:include filename="$(find my_rov_description)/urdf/part.xacro"/>'
                    '<visual><geometry><mesh filename="package://my_rov_description/m.dae"/>'
                    '</geometry></visual></robot>')
    with pytest.raises(DescriptionError) as err:
        load_description(str(main))
    assert ("xacro $(find my_rov_description): package 'my_rov_description' is not installed"
            in str(err.value))
    assert 'geometry.package_paths' in str(err.value)
    text = load_description(str(main), package_paths={'my_rov_description': str(share)})
    g = geometry(text, {'t1': 'j1'})  # the package:// mesh is never opened
    np.testing.assert_array_equal(g.positions, [[1.0, 2.0, 3.0]])


def test_config_errors_name_the_parameter(tmp_path):
    params = SAUVIM.to_parameters()
    params.update({'geometry.source': 'robot_description',
                   'geometry.urdf_file': str(tmp_path / 'none.urdf')})
    with pytest.raises(ConfigError, match=r"^parameter 'geometry.urdf_file': .*none.urdf: no "
                                          'such file'):
        SystemConfig.from_parameters(params)
    bad = tmp_path / 'bad.urdf'
    bad.write_text('<robot name="x">\n  <link name="a">\n</robot>\n')
    params['geometry.urdf_file'] = str(bad)
    with pytest.raises(ConfigError) as err:
        SystemConfig.from_parameters(params)
    assert str(err.value).startswith(f"parameter 'geometry.urdf_file': {bad}: line 3, column")
    params['geometry.xacro_args'] = 'namespace'
    with pytest.raises(ConfigError, match="parameter 'geometry.xacro_args': 'namespace' is not "
                                          'NAME:=VALUE'):
        SystemConfig.from_parameters(params)
    params = SAUVIM.to_parameters()
    params['thrusters.surge_port.thrust_sign'] = 0
    with pytest.raises(ConfigError, match="thrust_sign': must be \\+1 or -1, got 0"):
        SystemConfig.from_parameters(params)
    params['thrusters.surge_port.thrust_sign'] = 2
    with pytest.raises(ConfigError, match="thrust_sign': must be <= 1, got 2"):
        SystemConfig.from_parameters(params)
    with pytest.raises(DescriptionError, match=r"root element is <sdf>"):
        parse_description('<sdf version="1.9"/>')
