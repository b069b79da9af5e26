"""Start the allocator, the simulated thruster driver, the estimator and the RViz marker
node with one params file.

    ros2 launch sauvim_thrusters sauvim_thrusters.launch.py [params_file:=...] [namespace:=...]

A node that exits with an error (a config it refuses, exit 2) ends the launch: launch logs
the node's reason (its last line on stderr), stops the other nodes and exits 1, so a
script can tell. launch returns non-zero only for an error raised while it handles an
event (LaunchService.run), which is how the exit handler reports the failure; the shutdown
it then does carries the same reason.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler
from launch.event_handlers import OnProcessExit, OnProcessIO
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODE_NAMES = ('allocator_node', 'thruster_driver_node', 'estimator_node',
              'thruster_markers_node')


class NodeFailed(RuntimeError):
    """A node exited with an error; the message says which, its status and why."""


def stop_on_failure(node: Node, name: str) -> list:
    """Handlers that end the launch with ``name``'s reason when it exits non-zero (not
    while the launch is already shutting down: then the nodes are being stopped)."""
    last_error = []

    def remember(event):
        lines = [ln.strip() for ln in event.text.decode(errors='replace').splitlines()
                 if ln.strip()]
        if lines:
            last_error[:] = lines[-1:]

    def on_exit(event, context):
        if event.returncode == 0 or context.is_shutdown:
            return None
        reason = last_error[0] if last_error else 'no error output'
        raise NodeFailed(f'{name} exited with status {event.returncode}: {reason}')

    return [RegisterEventHandler(OnProcessIO(target_action=node, on_stderr=remember)),
            RegisterEventHandler(OnProcessExit(target_action=node, on_exit=on_exit))]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('sauvim_thrusters'), 'config',
                                  'sauvim.yaml')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    entities = []
    for name in NODE_NAMES:
        node = Node(package='sauvim_thrusters', executable=name, name=name,
                    namespace=namespace, parameters=[params_file], output='screen')
        entities += [node, *stop_on_failure(node, name)]
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file read by every node'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of this vehicle'),
        *entities,
    ])
