"""robot_description_publisher: a URDF or xacro file on ``robot_description``, latched.

What ``robot_state_publisher`` publishes on ``robot_description`` (std_msgs/String,
transient local, reliable, depth 1), for a venv or an install without it: the URDF of
``description_file`` (a ``.xacro`` expanded with ``xacro_args``, NAME:=VALUE pairs separated
by spaces, its ``$(find PKG)`` from ``package_paths``, PKG:=PATH pairs, else the ament
index). The file is
checked as a URDF before it is published (malformed XML: file and line; exit code 2).
Published once at start-up; a late subscriber still gets it. No TF.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from std_msgs.msg import String

from ..ros.diagnostics import DIAGNOSTICS_PERIOD, status
from ..ros.node_runtime import main_for
from ..ros.qos import LATCHED_QOS
from ..vehicle.description import (DescriptionError, load_description, parse_description,
                                   parse_pairs)
from ..vehicle.param_spec import ConfigError

# The node's topics, for --help (entry_points reads this literal from the source).
TOPICS = {
    'publishes': {
        'robot_description': 'std_msgs/String (latched): the URDF',
        '/diagnostics': 'diagnostic_msgs/DiagnosticArray: what was published, from where',
    },
}


class RobotDescriptionPublisher(Node):
    def __init__(self, **kwargs):
        super().__init__('robot_description_publisher', **kwargs)
        read_only = ParameterDescriptor(read_only=True)
        path = self.declare_parameter('description_file', '', read_only).value
        args = self.declare_parameter('xacro_args', '', read_only).value
        packages = self.declare_parameter('package_paths', '', read_only).value
        if not path:
            raise ConfigError('description_file', 'is required (a .urdf or .xacro file)')
        try:
            text = load_description(path, parse_pairs('xacro_args', args),
                                    parse_pairs('package_paths', packages))
            robot = parse_description(text, path)
        except DescriptionError as err:
            raise ConfigError('description_file', str(err)) from None
        self.publisher = self.create_publisher(String, 'robot_description', LATCHED_QOS)
        self.publisher.publish(String(data=text))
        summary = (f"robot_description of '{robot.name}' from {path} ({len(robot.links)} "
                   f'links, {len(robot.joints)} joints)')
        self.get_logger().info(f'published {summary}')
        self._status = status(self.get_name(), self.get_fully_qualified_name(),
                              'robot description', DiagnosticStatus.OK, f'publishing {summary}',
                              {'file': path, 'links': len(robot.links),
                               'joints': len(robot.joints), 'characters': len(text)})
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[self._status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(msg)


main = main_for(RobotDescriptionPublisher, 'robot_description_publisher')

if __name__ == '__main__':
    main()
