"""How the node executables run: start-up, the executor, the stop on SIGINT/SIGTERM.

``run_nodes`` creates the nodes, says in one line that they are up (config, thrusters,
executor), spins them in one executor until a stop signal (``stop_signals``), lets each
node leave its outputs safe (``ThrusterNode.on_stop``, the context still up), then destroys
them: exit code 0, or 2 with the reason for a configuration the nodes reject (a params
file ROS 2 could not parse is checked before rclpy.init, so it is such a reason too).

The executor is rclpy's EventsExecutor (dispatching from C++: less than half the CPU per
message of the SingleThreadedExecutor, see docs/runtime.md) unless SAUVIM_EXECUTOR=single.
As the 7.1.6 wheels ship it, it needs two work-arounds: ``spin()`` without a timeout never
dispatches (it waits until ``steady_clock::time_point::max()``, which the condition-variable
wait overflows into a busy loop), so it spins in slices; and it passes ``(msg, info)`` as one
tuple to a callback that takes message info, so those callbacks are adapted through rclpy's
private ``Subscription._callback``/``_callback_type``. Where an rclpy lacks what either
relies on, the nodes run on the SingleThreadedExecutor, with a warning saying why.
"""

from __future__ import annotations

import os
import sys
from typing import Callable

import rclpy
import rclpy.logging
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException, ParameterUninitializedException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.task import Future

from . import stop_signals
from ..vehicle.config import ConfigError
from ..vehicle.params_file import ParamsFileError, check_params_file
from .entry_points import usage, wants_help
from .fastdds import use_fastdds_profile
from .node_support import ThrusterNode
from .robot_description import StartupStopped

EXECUTOR_ENV = 'SAUVIM_EXECUTOR'
SPIN_SLICE = 1.0  # s per EventsExecutor call; a stop request ends a slice at once

_START_ERRORS = (ConfigError, ParameterException, InvalidParameterTypeException,
                 InvalidParameterValueException, ParameterUninitializedException)


def events_executor_problem(nodes: list[Node], subscription_type=Subscription) -> str | None:
    """Why the EventsExecutor work-arounds do not fit this rclpy, or None if they do."""
    try:
        from rclpy.experimental import EventsExecutor  # noqa: F401
    except ImportError as err:
        return f'rclpy has no EventsExecutor ({err})'
    callback_types = getattr(subscription_type, 'CallbackType', None)
    with_info = getattr(callback_types, 'WithMessageInfo', None)
    if with_info is None:
        return 'rclpy.subscription.Subscription has no CallbackType.WithMessageInfo'
    for node in nodes:
        for sub in node.subscriptions:
            kind = getattr(sub, '_callback_type', None)
            if kind not in tuple(callback_types) or not hasattr(sub, '_callback'):
                return (f'subscription {sub.topic_name} has no _callback/_callback_type of '
                        f'a known kind (got {kind!r})')
    return None


def adapt_for_events_executor(nodes: list[Node]) -> None:
    """Callbacks taking message info get it from the EventsExecutor's one tuple."""
    for node in nodes:
        for sub in node.subscriptions:
            if sub._callback_type is Subscription.CallbackType.WithMessageInfo:
                sub._callback = _info_as_one_tuple(sub._callback)  # the setter re-derives


def _info_as_one_tuple(callback: Callable) -> Callable:
    def adapted(*args):
        return callback(*(args[0] if len(args) == 1 else args))
    return adapted


def choose_executor(nodes: list[Node], environ=os.environ) -> tuple[str, str | None]:
    """('events' or 'single', the warning when the EventsExecutor was wanted but cannot
    be used)."""
    kind = environ.get(EXECUTOR_ENV, 'events')
    if kind not in ('events', 'single'):
        raise ConfigError(EXECUTOR_ENV, f"is '{kind}', not one of: events, single")
    if kind == 'single':
        return 'single', None
    problem = events_executor_problem(nodes)
    if problem:
        return 'single', f'EventsExecutor not used: {problem}; spinning the ' \
                         'SingleThreadedExecutor'
    return 'events', None


def spin(nodes: list[Node], kind: str, stop: Future) -> None:
    """Spin ``nodes`` in one executor of ``kind`` until ``stop`` is done."""
    if kind == 'single':
        executor = SingleThreadedExecutor()
    else:
        from rclpy.experimental import EventsExecutor
        adapt_for_events_executor(nodes)
        executor = EventsExecutor()
    for node in nodes:
        executor.add_node(node)
    while not stop.done() and rclpy.ok():
        executor.spin_until_future_complete(stop, timeout_sec=SPIN_SLICE)


def _params_files(args: list[str]) -> list[str]:
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == '--params-file']


def _ready_line(node: Node, kind: str, args: list[str]) -> str:
    files = ', '.join(_params_files(args)) or 'no params file'
    count = len(node.config.names) if isinstance(node, ThrusterNode) else 0
    executor = 'EventsExecutor' if kind == 'events' else 'SingleThreadedExecutor'
    return f'ready: config {files}, {count} thrusters, {executor}'


def run_nodes(factories: list[Callable[[], Node]], args=None,
              executable: str | None = None) -> int:
    """Create the nodes, spin them in one executor until SIGINT/SIGTERM; exit code."""
    stop_signals.install()
    argv = list(sys.argv if args is None else args)
    if executable and wants_help(argv):
        print(usage(executable))
        return 0
    use_fastdds_profile()
    if stop_signals.STOP.requested:
        return 0
    try:
        for path in _params_files(argv):  # rcl's own refusal would be a traceback
            check_params_file(path)
    except ParamsFileError as err:
        print(f'sauvim_thrusters: configuration error: {err}', file=sys.stderr)
        return 2
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = Future()
    stop_signals.STOP.on_request(lambda: stop.set_result(True))
    nodes: list[Node] = []
    code = 0
    try:
        for factory in factories:
            if stop.done():
                break
            nodes.append(factory())
        if not stop.done():
            kind, warning = choose_executor(nodes)
            for node in nodes:
                if warning:
                    node.get_logger().warning(warning)
                node.get_logger().info(_ready_line(node, kind, argv))
            spin(nodes, kind, stop)
    except (KeyboardInterrupt, ExternalShutdownException, StartupStopped):
        pass
    except _START_ERRORS as err:
        print(f'sauvim_thrusters: configuration error: {err}', file=sys.stderr)
        code = 2
    finally:
        for node in nodes:
            if isinstance(node, ThrusterNode):
                try:
                    node.on_stop()
                except Exception as err:  # noqa: BLE001 -- the other nodes still stop
                    node.get_logger().error(f'could not leave the outputs safe: {err}')
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        stop_signals.ignore()
    return code


def main_for(factory: Callable[[], Node], executable: str) -> Callable[[], None]:
    def main(args=None):
        sys.exit(run_nodes([factory], args, executable))
    return main
