"""Start the allocator, the estimator and the ArduSub bridge with one params file: the
thrusters of a real ArduSub vehicle (BlueROV2 Heavy by default), no simulated driver.

    ros2 launch sauvim_thrusters ardusub.launch.py [params_file:=...] [namespace:=...] \
        [url:=udpin:0.0.0.0:14550]

See docs/ardusub.md for the ArduSub parameters to check first.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('sauvim_thrusters'), 'config',
                                  'bluerov2_heavy_ardusub.yaml')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    url = LaunchConfiguration('url')
    nodes = [
        Node(package='sauvim_thrusters', executable=name, name=name, namespace=namespace,
             parameters=[params_file], output='screen')
        for name in ('allocator_node', 'estimator_node')
    ]
    bridge = Node(package='sauvim_thrusters', executable='ardusub_bridge', name='ardusub_bridge',
                  namespace=namespace, parameters=[params_file, {'ardusub.url': url}],
                  output='screen',
                  # its stop sequence (neutral, release, restore the outputs) needs up to
                  # ardusub.stop_timeout (3 s) with the link down: launch must not kill it first
                  sigterm_timeout='10', sigkill_timeout='10')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file read by every node'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of this vehicle'),
        DeclareLaunchArgument('url', default_value='udpin:0.0.0.0:14550',
                              description="pymavlink connection string of the autopilot "
                                          "(overrides the params file's ardusub.url)"),
        *nodes, bridge,
    ])
