"""Tools and nodes agree on what a valid config is: 32 mistyped-key and mistyped-type configs.

Each case changes config/sauvim.yaml in one place. The tools (``load_config``, the
``virtual_rig --config`` and ``fit_thruster --config --merged-output`` commands, the demo's
check before it starts the nodes) must reject a mistyped key naming it and the closest known
name, and accept an integer where a double is expected; the node the key belongs to must then
agree: start on whatever a tool accepted (also on the file ``--merged-output`` wrote), refuse
what the tools refuse, a mistyped key with the same suggestion; a node that does not use the
key's block warns with it and starts. Every case runs the node class in-process through
rclpy's own parameter path (``rclpy.init(args=['--ros-args', '--params-file', ...])``), and
one case of each outcome starts the node executable.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from support import CONFIG, NodeProcess, wait_until

from sauvim_thrusters.demo.processes import DemoError, check_params_file as demo_check
from sauvim_thrusters.tools import fit_thruster
from sauvim_thrusters.tools import virtual_rig
from sauvim_thrusters.nodes.allocator_node import AllocatorNode
from sauvim_thrusters.nodes.estimator_node import EstimatorNode
from sauvim_thrusters.vehicle.config import ConfigError, load_config
from sauvim_thrusters.vehicle.param_schema import nodes_using
from sauvim_thrusters.vehicle.params_file import UnknownParameterError, read_params_file
from sauvim_thrusters.ros.parameters import NODE_OWN_PREFIXES
from sauvim_thrusters.nodes.thruster_driver_node import ThrusterDriverNode
from sauvim_thrusters.nodes.thruster_markers_node import ThrusterMarkersNode

NODE_CLASSES = {'allocator_node': AllocatorNode, 'thruster_driver_node': ThrusterDriverNode,
                'estimator_node': EstimatorNode, 'thruster_markers_node': ThrusterMarkersNode}


class Raw(str):
    """A value written into the YAML file as it is (e.g. '' for a key with no value)."""


@dataclass(frozen=True)
class Case:
    id: str
    key: str  # the key the case sets (the mistyped one for 'unknown')
    value: object
    outcome: str  # 'accepted', 'unknown' or 'invalid'
    expected: object = None  # accepted: the value read; unknown: the suggested key
    replaces: str | None = None  # unknown: the correct key, removed from the file
    node: str = 'allocator_node'  # the node that declares the key

    @property
    def problem(self) -> str:  # invalid: the key the error names
        return self.key


def unknown(id, key, correct, value=None, node='allocator_node'):
    return Case(id, key, value, 'unknown', expected=correct, replaces=correct, node=node)


DRIVER, MARKERS = 'thruster_driver_node', 'thruster_markers_node'
ESTIMATOR = 'estimator_node'
CASES = [
    # mistyped keys: an error in the tools and on the node that uses the key, a warning with
    # the suggestion on the others
    unknown('objectiv', 'allocation.objectiv', 'allocation.objective'),
    unknown('min_thurst', 'thrusters.surge_port.min_thurst', 'thrusters.surge_port.min_thrust'),
    unknown('command_timout', 'command_timout', 'command_timeout'),
    unknown('center_of_mas', 'center_of_mas', 'center_of_mass'),
    unknown('deadzone_avoidanc', 'allocation.deadzone_avoidanc',
            'allocation.deadzone_avoidance'),
    unknown('axis_weight', 'allocation.axis_weight', 'allocation.axis_weights'),
    unknown('stale_timout', 'estimator.stale_timout', 'estimator.stale_timeout',
            node=ESTIMATOR),
    unknown('voltage_ofset', 'thrusters.sway_bow.voltage_ofset',
            'thrusters.sway_bow.voltage_offset'),
    unknown('sim_gear_rato', 'thrusters.heave_bow_port.sim.gear_rato',
            'thrusters.heave_bow_port.sim.gear_ratio', node=DRIVER),
    unknown('capacty', 'thrusters.surge_stbd.capacty', 'thrusters.surge_stbd.capacity'),
    unknown('publish_rte', 'publish_rte', 'publish_rate', node=DRIVER),
    unknown('thruster_name_typo', 'thrusters.surge_prt.weight', 'thrusters.surge_port.weight'),
    unknown('markers_length', 'markers.length_per_newtn', 'markers.length_per_newton',
            value=0.05, node=MARKERS),
    unknown('fault_knd', 'faults.sway_bow.knd', 'faults.sway_bow.kind', value='stuck',
            node=DRIVER),
    unknown('forward_slop', 'thrusters.surge_port.forward_slop',
            'thrusters.surge_port.forward_slope'),  # required: not "required but not set"
    unknown('sim_amplifer_gain', 'thrusters.surge_port.sim.amplifer_gain',
            'thrusters.surge_port.sim.amplifier_gain', node=DRIVER),
    # an integer where a double is expected is that double everywhere
    Case('int_command_timeout', 'command_timeout', 1, 'accepted', 1.0),
    Case('int_array_center_of_mass', 'center_of_mass', [0, 0, 0], 'accepted', [0.0, 0.0, 0.0]),
    Case('int_max_reverse_thrust', 'thrusters.sway_bow.max_reverse_thrust', 39, 'accepted',
         39.0),
    Case('int_speed_noise', 'estimator.speed_noise', 2, 'accepted', 2.0),
    Case('int_publish_rate', 'publish_rate', 100, 'accepted', 100.0, node=DRIVER),
    Case('int_gear_ratio', 'thrusters.sway_bow.sim.gear_ratio', 20, 'accepted', 20.0,
         node=DRIVER),
    Case('int_axis_weights', 'allocation.axis_weights', [1, 1, 1, 2, 1, 1], 'accepted',
         [1.0, 1.0, 1.0, 2.0, 1.0, 1.0]),
    Case('int_markers_rate', 'markers.rate', 5, 'accepted', 5.0, node=MARKERS),
    Case('int_fault_value', 'faults.sway_bow.value', 1, 'accepted', 1.0, node=DRIVER),
    # node-only parameters in the shared file are known, not typos
    Case('fault_kind', 'faults.sway_bow.kind', 'stuck', 'accepted', 'stuck', node=DRIVER),
    Case('exponent_float', 'publish_rate', Raw('2e2'), 'accepted', 200.0, node=DRIVER),
    # mistyped types: refused by the tools and the nodes alike
    Case('string_for_double', 'command_timeout', '0.5', 'invalid'),
    Case('float_for_integer', 'seed', 1.5, 'invalid', node=DRIVER),
    Case('int_for_bool', 'allocation.deadzone_avoidance', 1, 'invalid'),
    Case('mixed_list', 'center_of_mass', [0, 0.5, 0], 'invalid'),
    Case('no_value', 'command_timeout', Raw(''), 'invalid'),
]
assert len(CASES) == 32


def _nested(flat: dict) -> dict:
    tree: dict = {}
    for key, value in flat.items():
        *parents, leaf = key.split('.')
        node = tree
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return tree


def _yaml(tree: dict, indent: int) -> list[str]:
    lines = []
    for key, value in tree.items():
        if isinstance(value, dict):
            lines += [' ' * indent + f'{key}:'] + _yaml(value, indent + 2)
        else:
            text = value if isinstance(value, Raw) else json.dumps(value)
            lines.append(' ' * indent + f'{key}: {text}'.rstrip())
    return lines


def write_case(case: Case, path: Path) -> Path:
    flat = read_params_file(str(CONFIG), strict=False)
    if case.replaces:
        value = case.value if case.value is not None else flat.get(case.replaces)
        flat.pop(case.replaces, None)
    else:
        value = case.value
    flat[case.key] = value
    path.write_text('\n'.join(['/**:', '  ros__parameters:'] + _yaml(_nested(flat), 4)) + '\n')
    return path


@pytest.fixture(scope='module')
def workdir(tmp_path_factory):
    """The case files, a virtual rig CSV of surge_port, and each case's fit_thruster run
    (done once: the tools' test checks it, the nodes' test starts on the merged file)."""
    path = tmp_path_factory.mktemp('config_cases')
    assert virtual_rig.main(['--config', str(CONFIG), '--thruster', 'surge_port',
                             '-o', str(path / 'rig.csv')]) == 0
    return {'dir': path, 'fits': {}}


@pytest.fixture(params=CASES, ids=[c.id for c in CASES])
def case_file(request, workdir):
    case = request.param
    return case, write_case(case, workdir['dir'] / f'{case.id}.yaml')


def fit_merged(workdir, case: Case, path: Path, capture):
    """``fit_thruster --config <case> --merged-output``: exit code, stderr, merged file."""
    if case.id not in workdir['fits']:
        merged = workdir['dir'] / f'{case.id}.merged.yaml'
        code = fit_thruster.main([str(workdir['dir'] / 'rig.csv'), '--thruster', 'surge_port',
                                  '--config', str(path), '--merged-output', str(merged)])
        workdir['fits'][case.id] = code, capture.readouterr().err, merged
    return workdir['fits'][case.id]


def same(value, expected) -> bool:
    """Equal and of the same types (1 is not 1.0 here)."""
    return json.dumps(value) == json.dumps(expected)


def typed_value(path: Path, case: Case, node: str):
    """The value the tools take for the case's key: the config's, or for a node-only
    parameter the file's (its type checked by the strict reading)."""
    typed = load_config(str(path), node).to_parameters()
    return typed[case.key] if case.key in typed else read_params_file(str(path), node)[case.key]


def test_the_tools(case_file, workdir, tmp_path, capsys):
    case, path = case_file
    rig_code = virtual_rig.main(['--config', str(path), '--thruster', 'surge_port', '--step',
                                 '2', '-o', str(tmp_path / 'rig.csv')])
    rig_err = capsys.readouterr().err
    fit_code, fit_err, merged = fit_merged(workdir, case, path, capsys)
    if case.outcome == 'accepted':
        for node in NODE_CLASSES:
            value = typed_value(path, case, node)
            assert value == case.expected, (node, value)
        assert (rig_code, fit_code) == (0, 0), rig_err + fit_err
        assert typed_value(merged, case, case.node) == case.expected
        assert demo_check(path) is not None
        return
    with pytest.raises(ConfigError) as err:
        load_config(str(path), case.node)
    if case.outcome == 'unknown':
        assert isinstance(err.value, UnknownParameterError)
        assert err.value.unknown == [(case.key, case.expected)]
    assert err.value.param == case.key
    with pytest.raises(DemoError) as demo_err:
        demo_check(path)
    for code, message in ((rig_code, rig_err), (fit_code, fit_err),
                          (demo_err.value.code, str(demo_err.value))):
        assert code == 2
        assert f"'{case.key}'" in message, message
        if case.outcome == 'unknown':
            assert f"did you mean '{case.expected}'?" in message, message
    assert not merged.exists()


# The in-process nodes run in a domain of their own: a node that fails half-way through its
# constructor cannot be destroyed, and its parameter services must not answer for the
# session's nodes of the same name.
IN_PROCESS_DOMAIN = 201 + os.getpid() % 30


def start_in_process(node_name: str, path: Path):
    """The node class on this params file through rclpy's own parameter path, as its
    executable starts it: the node, or why it did not start."""
    context = Context()
    try:
        rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context,
                   domain_id=IN_PROCESS_DOMAIN)
    except Exception as err:  # noqa: B902 - rcl's parser refused the file
        return None, f'{type(err).__name__}: {err}'
    try:
        node = NODE_CLASSES[node_name](context=context)
    except Exception as err:  # noqa: B902 - the node refused its parameters
        reason = f'{type(err).__name__}: {err}'  # not the exception: its frames hold the node
        rclpy.shutdown(context=context)
        return None, reason
    return (node, context), None


def stop_in_process(started):
    node, context = started
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_the_node_agrees(case_file, workdir, capfd):
    case, path = case_file
    if case.outcome == 'accepted':  # what a tool accepted, and the file it merged, start it
        fit_code, fit_err, merged = fit_merged(workdir, case, path, capfd)
        assert fit_code == 0, fit_err
        capfd.readouterr()
        for params_file in (path, merged):
            started, err = start_in_process(case.node, params_file)
            assert err is None, f'{case.node} refused {params_file.name}: {err}'
            try:
                value = started[0].get_parameter(case.key).value
            finally:
                stop_in_process(started)
            assert same(value, case.expected), (params_file.name, value)
        return
    started, err = start_in_process(case.node, path)
    if case.outcome == 'invalid':
        if started is not None:
            stop_in_process(started)
            pytest.fail(f'{case.node} started on what the tools refuse')
        return
    assert case.node in nodes_using(case.expected)
    assert started is None, f'{case.node} started with a mistyped key it uses'
    assert err.startswith('UnknownParameterError: '), err  # run_nodes: one line, exit 2
    assert f"'{case.key}'" in err and f"did you mean '{case.expected}'?" in err, err
    for other in NODE_CLASSES:  # the nodes that do not use the block warn and start
        if other in nodes_using(case.expected):
            continue
        capfd.readouterr()
        started, err = start_in_process(other, path)
        assert err is None, f'{other} refused a mistyped key it does not use: {err}'
        stop_in_process(started)
        if not case.key.startswith(NODE_OWN_PREFIXES):  # another node's own: not judged
            console = capfd.readouterr().err
            assert f"'{case.key}'" in console, console
            assert f"did you mean '{case.expected}'? (ignored" in console, console


REPRESENTATIVE = {'accepted': ('int_command_timeout', 'allocator_node'),
                  'unknown': ('objectiv', 'allocator_node'),
                  'invalid': ('string_for_double', 'allocator_node'),
                  'unused': ('sim_amplifer_gain', 'allocator_node')}  # the driver's block


def test_the_node_executables_agree(probe, tmp_path):
    """One case of each outcome through the installed executable, as a user starts it."""
    cases = {c.id: c for c in CASES}
    procs = {}
    for outcome, (case_id, node) in REPRESENTATIVE.items():
        procs[outcome] = NodeProcess(node, params_file=write_case(
            cases[case_id], tmp_path / f'{case_id}.yaml'), namespace=f'/cases_{outcome}',
            log_dir=tmp_path)

    def up(outcome):
        names = probe.node.get_node_names_and_namespaces()
        return ('allocator_node', f'/cases_{outcome}') in names

    try:
        for refused in ('invalid', 'unknown'):
            case = cases[REPRESENTATIVE[refused][0]]
            assert procs[refused].wait(20) == 2, procs[refused].output()
            lines = procs[refused].output().strip().splitlines()
            assert len(lines) == 1 and 'configuration error' in lines[0], lines
            assert f"'{case.key}'" in lines[0]
            if refused == 'unknown':
                assert f"did you mean '{case.expected}'?" in lines[0]
        running = ('accepted', 'unused')
        assert wait_until(lambda: all(up(o) for o in running)
                          or any(procs[o].proc.poll() is not None for o in running),
                          timeout=20)
        assert all(up(o) for o in running), ''.join(procs[o].output() for o in running)
        typo = cases[REPRESENTATIVE['unused'][0]]
        assert wait_until(lambda: f"did you mean '{typo.expected}'? (ignored"
                          in procs['unused'].output(), timeout=5), procs['unused'].output()
    finally:
        codes = {outcome: p.stop() for outcome, p in procs.items()}
    assert codes['accepted'] == 0 and codes['unused'] == 0, codes


def test_strict_reading_checks_every_section_and_snippets(tmp_path):
    other_node = tmp_path / 'sections.yaml'
    other_node.write_text(CONFIG.read_text() + 'thruster_driver_node:\n  ros__parameters:\n'
                          '    watchdog_brak: false\n')
    with pytest.raises(UnknownParameterError, match="did you mean 'watchdog_brake'"):
        load_config(str(other_node), 'allocator_node')
    assert load_config(str(other_node), 'allocator_node', strict=False).names
    snippet = tmp_path / 'snippet.yaml'  # one thruster's fields, as fit_thruster --yaml writes
    snippet.write_text('/**:\n  ros__parameters:\n    thrusters:\n      a:\n'
                       '        forward_slope: 26.3\n        min_thurst: 1.0\n')
    with pytest.raises(UnknownParameterError, match="did you mean 'thrusters.a.min_thrust'"):
        read_params_file(str(snippet))


def test_an_integer_beyond_any_double_is_a_config_error(tmp_path):
    path = write_case(Case('huge', 'command_timeout', Raw('1' + '0' * 400), 'invalid'),
                      tmp_path / 'huge.yaml')
    with pytest.raises(ConfigError, match="'command_timeout': is out of range"):
        load_config(str(path))
