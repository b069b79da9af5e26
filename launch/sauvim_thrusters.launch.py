"""Start the allocator, the simulated thruster driver, the estimator and the RViz marker
node with one params file.

    ros2 launch sauvim_thrusters sauvim_thrusters.launch.py [params_file:=...] [namespace:=...]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('sauvim_thrusters'), 'config',
                                  'sauvim.yaml')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    nodes = [
        Node(package='sauvim_thrusters', executable=name, name=name, namespace=namespace,
             parameters=[params_file], output='screen')
        for name in ('allocator_node', 'thruster_driver_node', 'estimator_node',
                     'thruster_markers_node')
    ]
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file read by every node'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of this vehicle'),
        *nodes,
    ])
