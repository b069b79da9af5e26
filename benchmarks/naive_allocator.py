#!/usr/bin/env python3
"""The baseline of the speed benchmark: an allocator node written the way most are.

Pseudo-inverse of the TCM (computed once) and clipping to the thrust bounds; per
command fresh numpy arrays and fresh messages filled from Python lists, three
publishes (voltages, thrusts, achieved wrench) on the same topics as allocator_node,
``rclpy.spin``. It checks nothing and solves nothing exactly: it is what the
benchmark's ratios are taken against (benchmarks/bench_pipeline.py), not a node to use.

    python benchmarks/naive_allocator.py --ros-args --params-file config/sauvim.yaml
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sauvim_thrusters.vehicle.config import load_config  # noqa: E402
from sauvim_thrusters.models.thruster_model import ThrusterModels  # noqa: E402


def params_file(argv: list[str]) -> str:
    if '--params-file' in argv:
        return argv[argv.index('--params-file') + 1]
    return str(Path(__file__).resolve().parents[1] / 'config' / 'sauvim.yaml')


class NaiveAllocator(Node):
    def __init__(self, path: str):
        super().__init__('naive_allocator')
        cfg = load_config(path)
        self.names = list(cfg.names)
        self.frame = cfg.frame_id
        self.tcm = cfg.geometry.full
        self.pinv = np.linalg.pinv(self.tcm)
        self.models = ThrusterModels.from_config(cfg)
        self.lower = -self.models.max_reverse_thrust
        self.upper = self.models.max_forward_thrust
        self.voltage_pub = self.create_publisher(JointState, 'thrusters/cmd_voltage', 10)
        self.thrust_pub = self.create_publisher(JointState, 'thrusters/cmd_thrust', 10)
        self.achieved_pub = self.create_publisher(WrenchStamped, 'allocation/achieved_wrench',
                                                  10)
        self.create_subscription(WrenchStamped, 'cmd_wrench', self.on_wrench, 10)

    def on_wrench(self, msg: WrenchStamped) -> None:
        w = msg.wrench
        wrench = np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
        thrust = np.clip(self.pinv @ wrench, self.lower, self.upper)
        voltage = self.models.thrust_to_voltage(thrust)
        achieved = self.tcm @ thrust
        for pub, values in ((self.voltage_pub, voltage), (self.thrust_pub, thrust)):
            out = JointState()
            out.header.stamp = msg.header.stamp
            out.header.frame_id = self.frame
            out.name = list(self.names)
            out.effort = [float(v) for v in values]
            pub.publish(out)
        out = WrenchStamped()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = self.frame
        out.wrench.force.x = float(achieved[0])
        out.wrench.force.y = float(achieved[1])
        out.wrench.force.z = float(achieved[2])
        out.wrench.torque.x = float(achieved[3])
        out.wrench.torque.y = float(achieved[4])
        out.wrench.torque.z = float(achieved[5])
        self.achieved_pub.publish(out)


def main() -> int:
    own_args = sys.argv[1:sys.argv.index('--ros-args')] if '--ros-args' in sys.argv \
        else sys.argv[1:]
    if any(a in ('-h', '--help') for a in own_args):
        print('usage: naive_allocator.py [-h] --ros-args --params-file FILE\n\n'
              + __doc__.strip())
        return 0
    rclpy.init(args=sys.argv)
    node = NaiveAllocator(params_file(sys.argv))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
