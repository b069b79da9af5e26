"""Two vehicles with different configs under two namespaces at once: no cross-talk."""

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped

from sauvim_thrusters.allocation.allocator import make_allocator
from sauvim_thrusters.vehicle.config import load_config
from support import CONFIG, NODES, ROOT, Pipeline, wait_until, wrench_msg, wrench_values
from support import esc_supply

VEHICLES = {  # namespace: (params file, a feasible command of its own)
    '/sauvim': (CONFIG, [100.0, 0.0, 0.0, 0.0, 0.0, 20.0]),
    '/rov': (ROOT / 'config' / 'bluerov2_heavy.yaml', [0.0, 20.0, -15.0, 0.0, 0.0, -3.0]),
}


def publish_together(probe, commands: dict, duration: float, rate: float = 50.0):
    """Publish each namespace's wrench at ``rate`` for ``duration`` s, interleaved."""
    pubs = {ns: probe.publisher(WrenchStamped, f'{ns}/cmd_wrench') for ns in commands}
    end = time.monotonic() + duration
    while time.monotonic() < end:
        for ns, values in commands.items():
            pubs[ns].publish(wrench_msg(values, stamp=probe.node.get_clock().now().to_msg()))
        time.sleep(1.0 / rate)


def estimates_since(probe, ns, t):
    return np.array([wrench_values(m) for m in probe.since(f'{ns}/estimated_wrench', t)])


def test_two_namespaced_pipelines_do_not_cross_talk(ros, probe):
    expected = {}
    for ns, (path, command) in VEHICLES.items():
        result = make_allocator(load_config(str(path))).allocate(np.array(command))
        assert not result.saturated
        expected[ns] = result.achieved
    # the ESC vehicle on a fixed supply at its supply_voltage (see test_vehicles.esc_supply)
    pipelines = [Pipeline(params_file=path, namespace=ns,
                          params=esc_supply(load_config(str(path))))
                 for ns, (path, _) in VEHICLES.items()]
    try:
        for ns in VEHICLES:
            probe.subscribe(WrenchStamped, f'{ns}/estimated_wrench')
        probe.subscribe(WrenchStamped, '/estimated_wrench')  # nothing may leak to the root
        probe.subscribe(DiagnosticArray, '/diagnostics')
        assert wait_until(lambda: all(probe.node.count_subscribers(f'{ns}/cmd_wrench') == 1
                                      and probe.last(f'{ns}/estimated_wrench') is not None
                                      for ns in VEHICLES), 20)
        (ns_a, (_, command_a)), (ns_b, (_, command_b)) = VEHICLES.items()

        # only the first vehicle is commanded: the second stays at zero
        publish_together(probe, {ns_a: command_a}, duration=2.5)
        t0 = time.monotonic()
        publish_together(probe, {ns_a: command_a}, duration=1.0)
        a, b = estimates_since(probe, ns_a, t0), estimates_since(probe, ns_b, t0)
        assert len(a) >= 20 and len(b) >= 20
        tolerance_a = 0.03 * np.linalg.norm(command_a) + 2.0
        assert np.all(np.abs(a - expected[ns_a]) <= tolerance_a)
        assert np.all(b == 0.0)

        # both commanded at once, each with its own wrench: each estimate follows its own
        publish_together(probe, {ns_a: command_a, ns_b: command_b}, duration=2.5)
        t1 = time.monotonic()
        publish_together(probe, {ns_a: command_a, ns_b: command_b}, duration=1.0)
        a, b = estimates_since(probe, ns_a, t1), estimates_since(probe, ns_b, t1)
        assert len(a) >= 20 and len(b) >= 20
        tolerance_b = 0.03 * np.linalg.norm(command_b) + 1.0
        assert np.all(np.abs(a - expected[ns_a]) <= tolerance_a)
        assert np.all(np.abs(b - expected[ns_b]) <= tolerance_b)
        assert probe.all('/estimated_wrench') == []

        # /diagnostics is shared by convention: the hardware_id says which vehicle's node
        # reports, and no node rejected a message (the vehicles' thruster names differ, so
        # a message from the other vehicle would have been rejected)
        wanted = {f'{ns}/{node}' for ns in VEHICLES for node in NODES}
        seen = {}

        def all_reported():
            for array in probe.since('/diagnostics', t1):
                for s in array.status:
                    seen.setdefault(s.hardware_id, {}).update((v.key, v.value) for v in s.values)
            return wanted <= set(seen)
        assert wait_until(all_reported, 5), sorted(seen)
        for hardware_id in wanted:
            assert seen[hardware_id]['rejected_messages'] == '0', hardware_id
        for p in pipelines:
            for process in p.processes.values():
                assert process.proc.poll() is None, process.output()
    finally:
        for p in pipelines:
            p.stop()
