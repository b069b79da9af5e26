"""BlueROV2 Heavy with the thruster geometry from its robot description: the description
published on robot_description, then the allocator, the simulated driver, the estimator and
the RViz markers with config/bluerov2_heavy_description.yaml.

    ros2 launch sauvim_thrusters bluerov2_heavy_description.launch.py \
        [description:=FILE.urdf.xacro] [params_file:=...] [namespace:=...]

robot_state_publisher publishes the description (and TF) where it is installed; otherwise
the package's robot_description_publisher does (the description only, no TF).
"""

import os

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import Command, LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def _has(package):
    try:
        get_package_share_directory(package)
        return True
    except PackageNotFoundError:
        return False


def generate_launch_description():
    share = get_package_share_directory('sauvim_thrusters')
    description = LaunchConfiguration('description')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    if _has('robot_state_publisher'):
        publisher = Node(package='robot_state_publisher', executable='robot_state_publisher',
                         namespace=namespace, output='screen', parameters=[{
                             'robot_description': ParameterValue(
                                 Command(['xacro ', description]), value_type=str)}])
    else:
        publisher = Node(package='sauvim_thrusters', executable='robot_description_publisher',
                         namespace=namespace, output='screen',
                         parameters=[{'description_file': description}])
    nodes = [
        Node(package='sauvim_thrusters', executable=name, name=name, namespace=namespace,
             parameters=[params_file], output='screen')
        for name in ('allocator_node', 'thruster_driver_node', 'estimator_node',
                     'thruster_markers_node')
    ]
    return LaunchDescription([
        DeclareLaunchArgument('description', default_value=os.path.join(
            share, 'config', 'bluerov2_heavy.urdf.xacro'),
            description='URDF or xacro robot description'),
        DeclareLaunchArgument('params_file', default_value=os.path.join(
            share, 'config', 'bluerov2_heavy_description.yaml'),
            description='ROS 2 parameters file read by every node'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of this vehicle'),
        publisher, *nodes,
    ])
