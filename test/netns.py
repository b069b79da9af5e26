"""Two 'hosts' for deployment tests: network namespaces joined by one link.

``HostPair`` creates two namespaces (``a`` and ``b``) joined by a veth pair with
the addresses 10.231.0.1/24 and 10.231.0.2/24, which exist only inside them. The
link can be cut and restored (``ip link set ... down/up``) and made lossy: with
``tc netem`` when the kernel has it, otherwise through a user-space wire (two TAP
devices and a relay process that drops and delays frames the same way, per
direction), so the lossy-link check runs on kernels built without netem too.

Processes run in a namespace with ``ip netns exec`` and the caller's environment
(LD_LIBRARY_PATH and _ROS_WHEELS_BOOTSTRAP_COMPLETE stay together) and SUBNET
discovery, as on two machines. (Fast DDS does not use its shared-memory transport
between the namespaces: a cut link stops all data, which the tests check.)

``RemoteProbe`` is the test's rclpy presence in a namespace: ``netns_agent.py`` run
there publishes and records on request, speaking JSON lines on stdin/stdout.
``netns_relay.py`` is the user-space wire. Monotonic times are
comparable across namespaces (one CLOCK_MONOTONIC).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
for _path in (HERE, HERE.parent):  # support.py, and the package source as the tests use it
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

from support import CONFIG, NodeProcess, executable  # noqa: E402

IP = shutil.which('ip') or '/usr/sbin/ip'
TC = shutil.which('tc') or '/usr/sbin/tc'
ADDRESSES = ('10.231.0.1', '10.231.0.2')
MACS = ('02:00:0a:e7:00:01', '02:00:0a:e7:00:02')  # locally administered
PREFIX = 24
PREFIX_NAME = 'sauvim'
NAMESPACED_ENV = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}


def _run(*args, check=True) -> subprocess.CompletedProcess:
    result = subprocess.run(args, capture_output=True, text=True)
    if check and result.returncode != 0:
        raise RuntimeError(f'{" ".join(args)} failed: {result.stderr.strip()}')
    return result


def unavailable_reason() -> str | None:
    """Why namespaces cannot be made here (None when they can)."""
    if os.geteuid() != 0:
        return 'needs root to create network namespaces'
    if not Path(IP).exists():
        return f'{IP} (iproute2) is missing'
    name = f'{PREFIX_NAME}_check_{os.getpid()}'
    result = _run(IP, 'netns', 'add', name, check=False)
    if result.returncode != 0:
        return f'ip netns add failed: {result.stderr.strip()}'
    _run(IP, 'netns', 'del', name, check=False)
    return None


def _delete_namespace(name: str) -> None:
    """Kill what still runs in namespace ``name`` (started there by these tests), delete it."""
    for pid in _run(IP, 'netns', 'pids', name, check=False).stdout.split():
        try:
            os.kill(int(pid), signal.SIGKILL)
        except ProcessLookupError:
            pass
    _run(IP, 'netns', 'del', name, check=False)


def _remove_leftovers() -> None:
    """Delete namespaces of earlier sessions whose process is gone (after a hard kill)."""
    for line in _run(IP, 'netns', 'list').stdout.splitlines():
        name = line.split()[0] if line.split() else ''
        parts = name.split('_')
        if len(parts) == 4 and parts[0] == PREFIX_NAME and parts[1].isdigit():
            if not Path(f'/proc/{parts[1]}').exists():
                _delete_namespace(name)


_counter = 0


class HostPair:
    """Namespaces ``a`` and ``b`` joined by a link; ``close()`` removes everything.

    ``loss`` (fraction) and ``delay`` (s) impair both directions of the link.
    """

    def __init__(self, loss: float = 0.0, delay: float = 0.0, log_dir: Path | None = None):
        global _counter
        _counter += 1
        _remove_leftovers()
        tag = f'{os.getpid()}_{_counter}'
        self.ns = {h: f'{PREFIX_NAME}_{tag}_{h}' for h in 'ab'}
        self.dev = {h: f'sv{os.getpid() % 10**7}{_counter % 100}{h}' for h in 'ab'}
        self.address = dict(zip('ab', ADDRESSES))
        self.mac = dict(zip('ab', MACS))
        self.loss, self.delay = loss, delay
        self.log_dir = Path(log_dir or os.environ.get('ROS_LOG_DIR', '/tmp'))
        self.relay: subprocess.Popen | None = None
        self.impairment = 'none'
        self._created: list[str] = []
        try:
            self._create()
        except BaseException:
            self.close()
            raise

    def _create(self) -> None:
        for h in 'ab':
            _run(IP, 'netns', 'add', self.ns[h])
            self._created.append(self.ns[h])
            _run(IP, '-n', self.ns[h], 'link', 'set', 'lo', 'up')
        impaired = self.loss > 0.0 or self.delay > 0.0
        if impaired and not netem_available():
            self._create_relay_link()
            self.impairment = (f'user-space relay (no tc netem in this kernel): '
                               f'loss {self.loss:.0%}, delay {self.delay * 1e3:g} ms')
        else:
            _run(IP, 'link', 'add', self.dev['a'], 'netns', self.ns['a'], 'type', 'veth',
                 'peer', 'name', self.dev['b'], 'netns', self.ns['b'])
        for h in 'ab':
            _run(IP, '-n', self.ns[h], 'link', 'set', self.dev[h], 'address', self.mac[h])
            _run(IP, '-n', self.ns[h], 'addr', 'add', f'{self.address[h]}/{PREFIX}',
                 'dev', self.dev[h])
            self._link_up(h)
            if impaired and self.relay is None:
                _run(IP, 'netns', 'exec', self.ns[h], TC, 'qdisc', 'add', 'dev', self.dev[h],
                     'root', 'netem', 'loss', f'{self.loss * 100:g}%',
                     'delay', f'{self.delay * 1e3:g}ms')
                self.impairment = (f'tc netem: loss {self.loss:.0%}, '
                                   f'delay {self.delay * 1e3:g} ms')

    def _create_relay_link(self) -> None:
        self._relay_log = open(self.log_dir / f'relay-{self.dev["a"]}.log', 'w')
        self.relay = subprocess.Popen(
            [sys.executable, str(HERE / 'netns_relay.py'), self.dev['a'], self.dev['b'],
             str(self.loss), str(self.delay)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._relay_log, text=True)
        if self.relay.stdout.readline().strip() != 'ready':
            raise RuntimeError(f'link relay did not start (see {self._relay_log.name})')
        for h in 'ab':
            _run(IP, 'link', 'set', self.dev[h], 'netns', self.ns[h])

    def _link_up(self, h: str) -> None:
        ns, dev = self.ns[h], self.dev[h]
        peer = 'b' if h == 'a' else 'a'
        _run(IP, '-n', ns, 'link', 'set', dev, 'up')
        # DDS discovery multicasts: route them over the link (the route goes with the link).
        _run(IP, '-n', ns, 'route', 'replace', '224.0.0.0/4', 'dev', dev)
        # A static neighbour, as on a configured point-to-point link (a link going down
        # drops it). With ARP, a request sent in the moment the link comes up is lost
        # and retried a second later: the restore would measure ARP, not the nodes.
        _run(IP, '-n', ns, 'neigh', 'replace', self.address[peer], 'lladdr', self.mac[peer],
             'dev', dev, 'nud', 'permanent')

    def cut(self) -> None:
        """Pull the cable: the link goes down on host a, b loses its carrier."""
        _run(IP, '-n', self.ns['a'], 'link', 'set', self.dev['a'], 'down')

    def restore(self) -> None:
        self._link_up('a')

    def command(self, host: str, args: list[str]) -> list[str]:
        return [IP, 'netns', 'exec', self.ns[host], *args]

    def env(self) -> dict:
        return {**os.environ, **NAMESPACED_ENV}

    def relay_counts(self) -> dict | None:
        """Frames forwarded and dropped per direction by the user-space relay, if any."""
        if self.relay is None or self.relay.poll() is not None:
            return None
        self.relay.stdin.write('counts\n')
        self.relay.stdin.flush()
        return json.loads(self.relay.stdout.readline())

    def close(self) -> None:
        for name in reversed(self._created):
            _delete_namespace(name)
        self._created.clear()
        if self.relay is not None:
            self.relay.stdin.close()
            try:
                self.relay.wait(5)
            except subprocess.TimeoutExpired:
                self.relay.kill()
                self.relay.wait()
            self._relay_log.close()


_netem: bool | None = None


def netem_available() -> bool:
    """Whether ``tc qdisc ... netem`` works here (kernel sch_netem), tried in a scratch ns."""
    global _netem
    if _netem is None:
        name = f'{PREFIX_NAME}_netem_{os.getpid()}'
        _run(IP, 'netns', 'add', name)
        try:
            _run(IP, '-n', name, 'link', 'add', 'netem0', 'type', 'veth', 'peer', 'name', 'netem1')
            _netem = _run(IP, 'netns', 'exec', name, TC, 'qdisc', 'add', 'dev', 'netem0', 'root',
                          'netem', 'delay', '1ms', check=False).returncode == 0
        finally:
            _run(IP, 'netns', 'del', name, check=False)
    return _netem


def impairment_unavailable() -> str | None:
    """Why a lossy link cannot be made here (None when it can)."""
    if netem_available() or Path('/dev/net/tun').exists():
        return None
    return 'neither tc netem (kernel sch_netem) nor /dev/net/tun for the user-space relay'


class NamespacedNode(NodeProcess):
    """A node executable started in one namespace of a HostPair (stop, output as NodeProcess)."""

    def __init__(self, hosts: HostPair, host: str, name: str):
        self.name = name
        args = [executable(name), '--ros-args', '--params-file', str(CONFIG)]
        self.log_path = hosts.log_dir / f'{name}-{hosts.ns[host]}-{time.time_ns()}.log'
        self._log = open(self.log_path, 'w+b')
        self.proc = subprocess.Popen(hosts.command(host, args), stdout=self._log,
                                     stderr=subprocess.STDOUT, env=hosts.env())


class RemoteProbe:
    """The agent (this file, ``agent``) in one namespace; records what it receives.

    Records are plain dicts (see ``netns_agent._to_dict``) with their arrival time on the
    shared monotonic clock, so they compare with ``time.monotonic()`` here.
    """

    def __init__(self, hosts: HostPair, host: str, name: str):
        self.name = name
        self.lock = threading.Lock()
        self.records: dict[str, list[tuple[float, dict]]] = {}
        self._replies: deque = deque()
        self._reply_ready = threading.Condition(self.lock)
        self.log_path = hosts.log_dir / f'probe-{name}-{hosts.ns[host]}.log'
        self._log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(
            hosts.command(host, [sys.executable, str(HERE / 'netns_agent.py'), name]),
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log, text=True,
            env=hosts.env())
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._request({'op': 'ping'})

    def _read(self) -> None:
        for line in self.proc.stdout:
            item = json.loads(line)
            with self.lock:
                if 'topic' in item:
                    self.records.setdefault(item['topic'], []).append((item['t'], item['msg']))
                else:
                    self._replies.append(item)
                    self._reply_ready.notify_all()

    def _request(self, request: dict, timeout: float = 20.0) -> dict:
        with self.lock:
            self._replies.clear()
        self.proc.stdin.write(json.dumps(request) + '\n')
        self.proc.stdin.flush()
        with self.lock:
            if not self._reply_ready.wait_for(lambda: self._replies, timeout):
                raise RuntimeError(f'probe {self.name}: no reply to {request["op"]} '
                                   f'(see {self.log_path})')
            reply = self._replies.popleft()
        if 'error' in reply:
            raise RuntimeError(f'probe {self.name}: {reply["error"]}')
        return reply

    def subscribe(self, topic: str, msg_type: str, best_effort: bool = False) -> str:
        """Record ``topic``; a best-effort subscription records under '<topic> best_effort'."""
        key = f'{topic} best_effort' if best_effort else topic
        self._request({'op': 'subscribe', 'topic': topic, 'type': msg_type, 'key': key,
                       'best_effort': best_effort})
        return key

    def publish_wrench(self, topic: str, wrench, rate: float, stamp_offset: float = 0.0) -> None:
        """Publish ``wrench`` on ``topic`` at ``rate``, stamped now + ``stamp_offset`` (wall
        clock), from now on (replaces any earlier stream on ``topic``)."""
        self._request({'op': 'publish', 'topic': topic, 'values': [float(v) for v in wrench],
                       'rate': rate, 'stamp_offset': stamp_offset})

    def stop(self, topic: str) -> dict:
        """Stop publishing; the reply has ``last`` (monotonic time) and ``count``."""
        return self._request({'op': 'stop', 'topic': topic})

    def since(self, topic: str, t: float = -math.inf) -> list[tuple[float, dict]]:
        with self.lock:
            return [r for r in self.records.get(topic, []) if r[0] >= t]

    def last(self, topic: str) -> dict | None:
        with self.lock:
            store = self.records.get(topic)
            return store[-1][1] if store else None

    def wait_for(self, topic: str, predicate, timeout: float = 10.0,
                 since: float = -math.inf) -> tuple[float, dict] | None:
        """First record on ``topic`` arrived after ``since`` matching ``predicate``."""
        deadline = time.monotonic() + timeout
        checked = 0
        while True:
            with self.lock:
                store = self.records.get(topic, [])
                new, checked = store[checked:], len(store)
            for t, msg in new:
                if t >= since and predicate(msg):
                    return t, msg
            if time.monotonic() > deadline:
                return None
            time.sleep(0.02)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write(json.dumps({'op': 'quit'}) + '\n')
                self.proc.stdin.flush()
                self.proc.wait(10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self._reader.join(2.0)
        self._log.close()


def diagnostic(record: dict, name: str) -> dict | None:
    """The status called ``name`` in a recorded DiagnosticArray, if there."""
    return next((s for s in record['status'] if s['name'] == name), None)


# Watchdog timing bounds ------------------------------------------------------------------------

def ramp_time(cfg, voltage) -> float:
    """Time the driver's watchdog takes to ramp the largest input to 0 V."""
    return float(np.max(np.abs(voltage))) / cfg.watchdog_ramp_rate


# The deployment: allocator on host a, driver and estimator on host b ---------------------------

DRIVER_WATCHDOG = 'thruster_driver_node: watchdog'
ESTIMATOR_STATUS = 'estimator_node: wrench estimate'


class Deployment:
    """The pipeline split over a HostPair, with a commander probe on a and a recorder on b.

    The recorder is on the driver's side, so it keeps seeing the thrusters while the
    link is down. ``close()`` stops the probes and the nodes (the hosts stay).
    """

    RECORDED = (('thrusters/true_thrust', 'JointState'), ('thrusters/motor_current', 'JointState'),
                ('thrusters/cmd_voltage', 'JointState'), ('estimated_wrench', 'WrenchStamped'),
                ('/diagnostics', 'DiagnosticArray'))

    def __init__(self, hosts: HostPair):
        self.hosts = hosts
        self.nodes: dict[str, NamespacedNode] = {}
        self.commander = self.recorder = None
        try:
            for host, name in (('a', 'allocator_node'), ('b', 'thruster_driver_node'),
                               ('b', 'estimator_node')):
                self.nodes[name] = NamespacedNode(hosts, host, name)
            self.commander = RemoteProbe(hosts, 'a', 'commander')
            self.commander.subscribe('thrusters/cmd_thrust', 'JointState')
            self.recorder = RemoteProbe(hosts, 'b', 'recorder')
            for topic, msg_type in self.RECORDED:
                self.recorder.subscribe(topic, msg_type)
            # What a best-effort reader of the same command stream would get, for comparison.
            self.best_effort_voltage = self.recorder.subscribe('thrusters/cmd_voltage',
                                                               'JointState', best_effort=True)
        except BaseException:
            self.close()
            raise

    def wait_ready(self, timeout: float = 40.0) -> bool:
        """Whether the allocator's commands (zeros from its watchdog while nothing is
        commanded) reach both their consumers on b: the driver and the estimator's fault
        detector (when it takes commands). Commanding earlier, one could hear the
        allocator before the other over a slow discovery across the link."""
        def receiving(name):
            def check(record):
                status = diagnostic(record, name)
                return status is not None and int(status['values'].get('commands', 1)) > 0
            return check
        deadline = time.monotonic() + timeout
        return all(self.recorder.wait_for('/diagnostics', receiving(name),
                                          max(0.0, deadline - time.monotonic())) is not None
                   for name in (DRIVER_WATCHDOG, ESTIMATOR_STATUS))

    def command(self, wrench, rate: float = 100.0, stamp_offset: float = 0.0) -> None:
        self.commander.publish_wrench('cmd_wrench', wrench, rate, stamp_offset)

    def wait_connected(self, timeout: float = 40.0) -> bool:
        """Whether, while commanding, driven currents and estimates arrive on b (the nodes
        are up and have discovered each other across the link)."""
        deadline = time.monotonic() + timeout
        return all(self.recorder.wait_for(topic, lambda m: any(m[field]),
                                          max(0.0, deadline - time.monotonic())) is not None
                   for topic, field in (('thrusters/motor_current', 'effort'),
                                        ('estimated_wrench', 'wrench')))

    def driver_status(self, since: float, timeout: float = 5.0) -> tuple[float, dict] | None:
        """(arrival time, the driver's watchdog status) of the first diagnostics after
        ``since``."""
        found = self.recorder.wait_for(
            '/diagnostics', lambda m: diagnostic(m, DRIVER_WATCHDOG) is not None, timeout, since)
        return (found[0], diagnostic(found[1], DRIVER_WATCHDOG)) if found else None

    def outputs(self) -> str:
        """The nodes' logs, for failure messages."""
        return '\n'.join(f'--- {name}:\n{node.output()[-2000:]}'
                         for name, node in self.nodes.items())

    def alive(self) -> dict[str, bool]:
        return {name: node.proc.poll() is None for name, node in self.nodes.items()}

    def close(self) -> None:
        for probe in (self.commander, self.recorder):
            if probe is not None:
                probe.close()
        for node in self.nodes.values():
            node.stop()


def arrival_figures(arrivals: np.ndarray, window: float) -> dict:
    """Rate and gaps of the command arrivals a reader on the driver's host saw."""
    gaps = np.diff(arrivals)
    return {'received': len(arrivals), 'rate_hz': len(arrivals) / window,
            'gap_median_s': float(np.median(gaps)), 'gap_p99_s': float(np.quantile(gaps, 0.99)),
            'gap_max_s': float(gaps.max())}


def measure_lossy_link(wrench, duration: float, loss: float = 0.2, delay: float = 0.02,
                       rate: float = 100.0, settle: float = 3.0,
                       log_dir: Path | None = None) -> dict:
    """Command ``wrench`` at ``rate`` over a link with ``loss`` and ``delay`` (each way)
    for ``duration`` s after ``settle``; the driver's watchdog trips, the estimate's
    error and the command arrivals on the driver's side over that window."""
    hosts = HostPair(loss=loss, delay=delay, log_dir=log_dir)
    try:
        deployment = Deployment(hosts)
        try:
            if not deployment.wait_ready():
                raise RuntimeError('the allocator is not heard across the link:\n'
                                   + deployment.outputs())
            deployment.command(wrench, rate)
            if not deployment.wait_connected():
                raise RuntimeError('no driven current or estimate across the link:\n'
                                   + deployment.outputs())
            time.sleep(settle)
            start = time.monotonic()
            before = deployment.driver_status(start)
            time.sleep(duration)
            end = time.monotonic()
            after = deployment.driver_status(end)
            if before is None or after is None:
                raise RuntimeError('no driver diagnostics on its host')
            sent = deployment.commander.stop('cmd_wrench')
            relay = hosts.relay_counts()
            rec = deployment.recorder
            statuses = [diagnostic(m, DRIVER_WATCHDOG) for t, m in rec.since('/diagnostics', start)
                        if t <= end]
            arrivals = {key: np.array([t for t, _ in rec.since(key, start) if t <= end])
                        for key in ('thrusters/cmd_voltage', deployment.best_effort_voltage)}
            estimates = np.array([m['wrench'] for t, m in rec.since('estimated_wrench', start)
                                  if t <= end])
            alive = deployment.alive()
        finally:
            deployment.close()
    finally:
        hosts.close()
    target = np.asarray(wrench, dtype=float)
    error = np.linalg.norm(estimates - target, axis=1) / np.linalg.norm(target)
    counted = {key: int(after[1]['values'][key]) - int(before[1]['values'][key])
               for key in ('watchdog_trips', 'commands')}
    return {
        'link': hosts.impairment, 'measured_s': end - start, 'rate_hz': rate,
        'commands_sent_in_all': sent['count'],
        'watchdog_trips': counted['watchdog_trips'],
        'watchdog_status_not_ok': sum(s is not None and s['level'] != 0 for s in statuses),
        'driver_command_rate_hz': counted['commands'] / (after[0] - before[0]),
        'reliable_reader': arrival_figures(arrivals['thrusters/cmd_voltage'], end - start),
        'best_effort_reader': arrival_figures(arrivals[deployment.best_effort_voltage],
                                              end - start),
        'estimates': len(estimates),
        'estimate_error_median': float(np.median(error)),
        'estimate_error_p99': float(np.quantile(error, 0.99)),
        'estimate_error_max': float(error.max()),
        'estimate_axis_error_max': np.abs(estimates - target).max(axis=0).round(3).tolist(),
        'relay_frames': relay, 'nodes_alive': alive,
    }
