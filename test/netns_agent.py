"""The test's rclpy presence in one namespace of a ``netns.HostPair`` (``netns.RemoteProbe``).

Run as ``python netns_agent.py NAME`` inside a namespace: it publishes and records on
request, speaking JSON lines on stdin/stdout (requests: ping, subscribe, publish, stop,
quit). Records carry their arrival time on CLOCK_MONOTONIC, which is one clock across
namespaces.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
for _path in (HERE, HERE.parent):  # support.py, and the package source as the tests use it
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))


def _stamp(seconds: float):
    from builtin_interfaces.msg import Time
    seconds = max(seconds, 0.0)
    return Time(sec=int(seconds), nanosec=int((seconds % 1.0) * 1e9))


def _to_dict(msg) -> dict:
    kind = type(msg).__name__
    if kind == 'DiagnosticArray':
        return {'status': [{'name': s.name, 'level': int.from_bytes(s.level, 'little'),
                            'message': s.message, 'hardware_id': s.hardware_id,
                            'values': {kv.key: kv.value for kv in s.values}}
                           for s in msg.status]}
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    if kind == 'JointState':
        return {'stamp': stamp, 'name': list(msg.name), 'position': list(msg.position),
                'velocity': list(msg.velocity), 'effort': list(msg.effort)}
    w = msg.wrench
    return {'stamp': stamp, 'wrench': [w.force.x, w.force.y, w.force.z,
                                       w.torque.x, w.torque.y, w.torque.z]}


def _agent(name: str) -> None:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from sauvim_thrusters.ros.qos import COMMAND_QOS, MEASUREMENT_QOS
    from support import wrench_msg

    types = {'JointState': JointState, 'WrenchStamped': WrenchStamped,
             'DiagnosticArray': DiagnosticArray}
    rclpy.init()
    node = rclpy.create_node(f'netns_probe_{name}')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    out_lock = threading.Lock()
    running = True

    def emit(item: dict) -> None:
        with out_lock:
            sys.stdout.write(json.dumps(item) + '\n')
            sys.stdout.flush()

    def spin():
        while running and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)

    publishers, streams = {}, {}

    class Stream(threading.Thread):
        def __init__(self, request):
            super().__init__(daemon=True)
            self.request, self.active, self.count, self.last = request, True, 0, None

        def run(self):
            req = self.request
            if req['topic'] not in publishers:
                publishers[req['topic']] = node.create_publisher(WrenchStamped, req['topic'],
                                                                 COMMAND_QOS)
            pub = publishers[req['topic']]
            period = 1.0 / req['rate']
            next_time = time.monotonic()
            while self.active:
                pub.publish(wrench_msg(req['values'],
                                       stamp=_stamp(time.time() + req['stamp_offset'])))
                self.count += 1
                self.last = time.monotonic()
                next_time += period
                time.sleep(max(0.0, next_time - time.monotonic()))

    def stop_stream(topic):
        """Stop and forget the stream on ``topic``; the stopped stream, or None."""
        stream = streams.pop(topic, None)
        if stream is not None:
            stream.active = False
            stream.join()
        return stream

    def record(key):
        return lambda msg: emit({'topic': key, 't': time.monotonic(), 'msg': _to_dict(msg)})

    threading.Thread(target=spin, daemon=True).start()
    try:
        for line in sys.stdin:
            req = json.loads(line)
            op = req['op']
            if op == 'quit':
                break
            if op == 'subscribe':
                qos = 10 if req['type'] == 'DiagnosticArray' else MEASUREMENT_QOS
                if req['best_effort']:
                    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
                node.create_subscription(types[req['type']], req['topic'], record(req['key']),
                                         qos)
                emit({'ok': op})
            elif op == 'publish':
                stop_stream(req['topic'])
                streams[req['topic']] = Stream(req)
                streams[req['topic']].start()
                emit({'ok': op})
            elif op == 'stop':
                stream = stop_stream(req['topic'])
                emit({'ok': op, 'last': stream and stream.last, 'count': stream and stream.count})
            else:
                emit({'ok': op} if op == 'ping' else {'error': f'unknown op {op}'})
    finally:
        for stream in streams.values():
            stream.active = False
        running = False
        time.sleep(0.1)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    _agent(sys.argv[1])
