"""node_runtime, stop_signals, parameters, diagnostics and entry_points on their own, in
this process: signals as stop requests, the executor choice and its loud fall-back, the
parameter declaration (integers for doubles, unknown keys), the counters, --help."""

import ast
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest
import rclpy
from rclpy.parameter import Parameter

from sauvim_thrusters.ros import entry_points
from sauvim_thrusters.ros import node_runtime
from sauvim_thrusters.ros import stop_signals
from sauvim_thrusters.vehicle.config import ConfigError
from sauvim_thrusters.ros.diagnostics import RejectCounter, StaleCommands, waited_longer_than
from sauvim_thrusters.ros.parameters import as_declared_type, unknown_parameter_warnings
from support import CONFIG


class Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text, **kwargs):
        self.lines.append(text)


def test_a_stop_request_runs_its_callbacks_once_and_late_ones_at_once():
    stop = stop_signals.StopRequest()
    calls = []
    stop.on_request(lambda: calls.append('early'))
    assert not stop.requested
    stop.request(signal.SIGINT)
    stop.request(signal.SIGINT)
    stop.on_request(lambda: calls.append('late'))
    assert stop.requested and calls == ['early', 'late']
    assert stop.signals == [signal.SIGINT, signal.SIGINT]


def _signals_recorded_in_a_child(code: str) -> list[int]:
    """Run ``code`` in a child (the handlers stay for the life of a process); what it
    printed last: the signals its stop request recorded."""
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=30)
    assert run.returncode == 0, run.stderr
    return ast.literal_eval(run.stdout.strip())


def test_signals_become_a_stop_request_not_an_exception():
    # in a child: the handlers stay for the life of the process
    code = (
        'import os, signal, time\n'
        'from sauvim_thrusters.ros import stop_signals\n'
        'stop_signals.install(); stop_signals.install()\n'
        'for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGINT):\n'
        '    os.kill(os.getpid(), sig); time.sleep(0.05)\n'
        'assert stop_signals.STOP.wait(2.0)\n'
        'print(stop_signals.STOP.signals)\n')
    assert _signals_recorded_in_a_child(code) == [signal.SIGINT, signal.SIGTERM,
                                                  signal.SIGINT]


def test_a_signal_held_blocked_before_install_becomes_a_stop_request():
    # as bin/<node> does first thing: blocked, then one arrives during the imports
    code = (
        'import os, signal, time\n'
        'signal.pthread_sigmask(signal.SIG_BLOCK, (signal.SIGINT, signal.SIGTERM))\n'
        'os.kill(os.getpid(), signal.SIGINT)\n'
        'time.sleep(0.05)\n'
        'from sauvim_thrusters.ros import stop_signals\n'
        'assert not stop_signals.STOP.requested\n'
        'stop_signals.install()\n'
        'assert stop_signals.STOP.wait(2.0)\n'
        'assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, ())\n'
        'print(stop_signals.STOP.signals)\n')
    assert _signals_recorded_in_a_child(code) == [signal.SIGINT]


def _node_with(subscriptions):
    return SimpleNamespace(subscriptions=subscriptions)


def test_the_events_executor_work_around_checks_what_it_relies_on():
    from rclpy.subscription import Subscription
    plain = SimpleNamespace(topic_name='a', _callback=print,
                            _callback_type=Subscription.CallbackType.MessageOnly)
    assert node_runtime.events_executor_problem([_node_with([plain])]) is None
    # a changed layout: no private callback type on the subscription
    changed = SimpleNamespace(topic_name='cmd_wrench', callback=print)
    assert 'cmd_wrench' in node_runtime.events_executor_problem([_node_with([changed])])
    # a callback type the work-around does not know
    odd = SimpleNamespace(topic_name='b', _callback=print, _callback_type='WithSomething')
    assert "'WithSomething'" in node_runtime.events_executor_problem([_node_with([odd])])
    # an rclpy whose Subscription has no CallbackType at all
    assert 'CallbackType' in node_runtime.events_executor_problem(
        [_node_with([plain])], subscription_type=object)


def test_the_executor_falls_back_loudly_and_rejects_an_unknown_choice(monkeypatch):
    odd = SimpleNamespace(topic_name='b', _callback=print, _callback_type='WithSomething')
    kind, warning = node_runtime.choose_executor([_node_with([odd])], environ={})
    assert kind == 'single' and 'EventsExecutor not used' in warning
    assert node_runtime.choose_executor([], environ={}) == ('events', None)
    assert node_runtime.choose_executor([], environ={'SAUVIM_EXECUTOR': 'single'}) == \
        ('single', None)
    with pytest.raises(ConfigError, match='SAUVIM_EXECUTOR'):
        node_runtime.choose_executor([], environ={'SAUVIM_EXECUTOR': 'multi'})


def test_the_info_tuple_is_unpacked_for_either_calling_convention():
    got = []
    adapted = node_runtime._info_as_one_tuple(lambda msg, info: got.append((msg, info)))
    adapted(('m', {'i': 1}))
    adapted('m2', {'i': 2})
    assert got == [('m', {'i': 1}), ('m2', {'i': 2})]


def test_integers_are_taken_as_the_doubles_expected():
    p = as_declared_type(Parameter('command_timeout', Parameter.Type.INTEGER, 1), 'double')
    assert p.type_ == Parameter.Type.DOUBLE and p.value == 1.0
    p = as_declared_type(Parameter('center_of_mass', Parameter.Type.INTEGER_ARRAY, [0, 1, 2]),
                         'double_array')
    assert p.type_ == Parameter.Type.DOUBLE_ARRAY and list(p.value) == [0.0, 1.0, 2.0]
    text = Parameter('frame_id', Parameter.Type.STRING, 'x')
    assert as_declared_type(text, 'double') is text  # rclpy judges other types
    seed = Parameter('seed', Parameter.Type.INTEGER, 3)
    assert as_declared_type(seed, 'integer') is seed


def test_a_node_takes_integers_for_doubles_and_names_unknown_keys(ros):
    from sauvim_thrusters.nodes.allocator_node import AllocatorNode
    context = rclpy.Context()
    rclpy.init(context=context, args=[
        'x', '--ros-args', '--params-file', str(CONFIG), '-p', 'command_timeout:=1',
        '-p', 'center_of_mass:=[0, 0, 0]', '-p', 'allocation.objectiv:=min_power',
        '-p', 'markers.rate:=5.0'])
    try:
        node = AllocatorNode(context=context)
        assert node.config.command_timeout == 1.0
        assert node.get_parameter('command_timeout').type_ == Parameter.Type.DOUBLE
        assert node.config.center_of_mass == (0.0, 0.0, 0.0)
        assert unknown_parameter_warnings(node) == [
            "unknown parameter 'allocation.objectiv'; did you mean 'allocation.objective'?"]
        result = node.set_parameters([Parameter('command_timeout', Parameter.Type.INTEGER,
                                                2)])[0]
        assert result.successful, result.reason
        assert node.config.command_timeout == 2.0
        bad = node.set_parameters([Parameter('command_timeout', Parameter.Type.STRING,
                                             'x')])[0]
        assert not bad.successful and node.config.command_timeout == 2.0
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_rejects_are_counted_by_topic_and_stale_commands_skipped():
    logger = Logger()
    rejects = RejectCounter(logger)
    rejects.reject('a', 'bad')
    rejects.reject('a', 'bad')
    rejects.reject('b', 'worse')
    assert rejects.total == 3 and rejects.counts['a'] == 2
    assert logger.lines[-1] == 'rejected b: worse (1 so far)'
    stale = StaleCommands(logger, 'cmd_wrench')
    now = time.time_ns()
    assert not stale.skip({'received_timestamp': now}, 0.5)
    assert not stale.skip({}, 0.5)  # an rmw without the timestamp: never stale
    assert stale.skip({'received_timestamp': now - 600_000_000}, 0.5)
    assert stale.count == 1 and 'stale cmd_wrench' in logger.lines[-1]
    assert waited_longer_than({'received_timestamp': now - 2_000_000_000}, 1.0)


def test_help_is_asked_before_the_ros_arguments_only():
    assert entry_points.wants_help(['x', '--help'])
    assert entry_points.wants_help(['x', '-h', '--ros-args', '-p', 'a:=1'])
    assert not entry_points.wants_help(['x', '--ros-args', '-p', 'h:=1', '--help'])
    assert not entry_points.wants_help(['x'])


@pytest.mark.parametrize('executable', sorted(entry_points.NODE_MODULES))
def test_usage_says_what_the_node_does_its_topics_and_how_to_pass_a_config(executable):
    text = entry_points.usage(executable)
    assert text.startswith(f'usage: {executable} ')
    assert '--ros-args --params-file' in text
    assert 'Topics' in text and '/diagnostics' in text
    assert 'sauvim.yaml' in text
