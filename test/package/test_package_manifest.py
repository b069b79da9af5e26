"""package.xml is what colcon and rosdep read: it must parse as a ROS package manifest, or
colcon builds the package as plain Python (no ament index entry, so `ros2 run` and the
tests cannot find it)."""

from pathlib import Path

from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[2]


def test_manifest_parses_as_an_ament_python_package():
    package = parse_package(str(ROOT / 'package.xml'))
    assert package.name == 'sauvim_thrusters'
    assert package.get_build_type() == 'ament_python'
    exec_depends = {d.name for d in package.exec_depends}
    assert {'rclpy', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs'} <= exec_depends
