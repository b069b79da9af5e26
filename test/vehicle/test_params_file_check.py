"""``check_params_file``, the check the nodes run before rclpy.init, agrees with ROS 2's own
parameter-file parser (rcl, through ``rclpy.init``) on what it refuses, and says where and
what in one line naming the file."""

import pytest
import rclpy
from rclpy.context import Context

from sauvim_thrusters.vehicle.params_file import ParamsFileError, check_params_file
from support import CONFIG

# name: (file text, None if ROS 2 reads it, else words of the one-line error)
FILES = {
    'the_example_config': (CONFIG.read_text(), None),
    'empty': ('', None),
    'empty_section': ('/**: {}\n', None),
    'namespaced': ('/vehicle:\n  allocator_node:\n    ros__parameters:\n      seed: 1\n',
                   None),
    'nested_namespaces': ('a:\n  b:\n    node:\n      ros__parameters: {x: [1.0, 2.5]}\n',
                          None),
    'unclosed_list': ('/**:\n  ros__parameters:\n    thruster_names: [a, b\n    seed: 1\n',
                      'is not valid YAML: line 4, column '),
    'bad_indent': ('/**:\n  ros__parameters:\n    seed: 1\n   frame_id: x\n',
                   'is not valid YAML: line 4, column 4'),
    'no_ros__parameters': ('/**:\n  seed: 1\n',
                           "section '/**' needs a 'ros__parameters' mapping (has 'seed')"),
    'beside_ros__parameters': ('/**:\n  ros__parameters: {seed: 1}\n  other: 2\n',
                               "nothing beside it (has 'other')"),
    'null_ros__parameters': ('/**:\n  ros__parameters:\n', "needs a 'ros__parameters'"),
    'no_value': ('/**:\n  ros__parameters:\n    command_timeout:\n',
                 "'command_timeout' has no value"),
    'mixed_list': ('/**:\n  ros__parameters:\n    center_of_mass: [0, 0.5, 0]\n',
                   "'center_of_mass' mixes types in one list"),
    'deep_mixed_list': ('ns:\n  node:\n    ros__parameters:\n      a:\n        b: [1, true]\n',
                        "'a.b' mixes types in one list"),
}


def rcl_reads(path) -> bool:
    context = Context()
    try:
        rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context)
    except Exception:  # noqa: B902 - rcl's RCLError: it could not parse the file
        return False
    rclpy.shutdown(context=context)
    return True


@pytest.mark.parametrize('name', sorted(FILES))
def test_refuses_what_ros_refuses_in_one_line(name, tmp_path):
    text, words = FILES[name]
    path = tmp_path / f'{name}.yaml'
    path.write_text(text)
    assert rcl_reads(path) == (words is None)
    if words is None:
        check_params_file(str(path))
        return
    with pytest.raises(ParamsFileError) as err:
        check_params_file(str(path))
    message = str(err.value)
    assert message.startswith(f'params file {path}: ') and '\n' not in message, message
    assert words in message, message


def test_a_missing_or_unreadable_file(tmp_path):
    for path, words in ((tmp_path / 'missing.yaml', 'No such file or directory'),
                        (tmp_path, 'Is a directory')):
        assert not rcl_reads(path)
        with pytest.raises(ParamsFileError, match=f'params file {path}: cannot be read: '
                                                  f'{words}'):
            check_params_file(str(path))
