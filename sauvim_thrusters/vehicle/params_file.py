"""Reading ROS 2 parameter YAML files as the nodes' parameters.

Flattening (``a.b.c`` names, as ROS 2 does), a YAML loader that reads scalars as ROS 2's
parser does, and the tools' strict reading: a key no node declares (with the closest known
name) or a value ROS 2 would refuse is an error, so that a file the tools accept starts
every node. config.load_config builds the config from what this reads.

No rclpy import: pure Python + PyYAML.
"""

from __future__ import annotations

import difflib
import re
from typing import Any, Iterable, Mapping

import yaml

from .param_schema import ROS_OWN_PARAMS, all_specs, node_only_specs
from .param_spec import ConfigError, check_param


def unknown_keys(params: Mapping[str, Any],
                 extra_known: Iterable[str] = ()) -> list[tuple[str, str | None]]:
    """Keys of ``params`` that no spec (nor a node-only parameter, ``extra_known`` or rclpy)
    declares, each with the closest known name as a suggestion (None when nothing is
    close): typos such as ``allocation.objectiv`` or ``thrusters.surge_port.min_thurst``."""
    names = _thruster_names_of(params)
    known = [key for key, _ in all_specs(names) + node_only_specs(names)]
    known += list(extra_known) + list(ROS_OWN_PARAMS)
    known_set = set(known)
    out = []
    for key in params:
        if key in known_set or key.startswith('qos_overrides.'):
            continue
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
        out.append((key, close[0] if close else None))
    return out


def _thruster_names_of(params: Mapping[str, Any]) -> list[str]:
    """``thruster_names`` when it is a list of names, else the names the keys use
    (``thrusters.<name>.``: a snippet of one thruster's fields has no thruster_names)."""
    names = params.get('thruster_names')
    if isinstance(names, (list, tuple)) and names and all(isinstance(n, str) for n in names):
        return list(names)
    return sorted({key.split('.')[1] for key in params
                   if key.startswith('thrusters.') and key.count('.') >= 2})


def unknown_key_message(key: str, suggestion: str | None) -> str:
    hint = f"; did you mean '{suggestion}'?" if suggestion else ''
    return f"unknown parameter '{key}'{hint}"


class UnknownParameterError(ConfigError):
    """Keys no node declares (a typo, in the tools' strict reading); ``param`` is the first,
    ``unknown`` every (key, closest known name)."""

    def __init__(self, unknown: list[tuple[str, str | None]]):
        ValueError.__init__(self, '; '.join(unknown_key_message(k, s) for k, s in unknown))
        self.param = unknown[0][0]
        self.problem = str(self)
        self.unknown = unknown


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Nested YAML mapping -> flat ``a.b.c`` parameter names, as ROS 2 does."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        full = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, full + '.'))
        else:
            flat[full] = value
    return flat


class _RosYamlLoader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):  # libyaml: 10 x faster
    """PyYAML's safe loader with the scalars read as ROS 2's parameter-file parser reads
    them: ``1e3`` is a float (YAML 1.1 would make it a string)."""


_RosYamlLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'), list('-+0123456789.'))


def _file_value_problem(value: Any) -> str | None:
    """What ROS 2's parameter-file parser refuses in a value that PyYAML reads: no value,
    a list mixing types (``[0, 0.5]``), a nested list."""
    if value is None:
        return 'has no value'
    if isinstance(value, list):
        kinds = {type(v) for v in value}
        if any(v is None or isinstance(v, (list, Mapping)) for v in value):
            return f'must be a flat list of values, got {value!r}'
        if len(kinds) > 1:
            hint = ' (write every number with a decimal point)' if kinds <= {int, float} else ''
            return f'mixes types in one list{hint}: {value!r}'
    return None


class ParamsFileError(ConfigError):
    """A params file that ROS 2 could not read; ``param`` is the file's path."""

    def __init__(self, path: str, problem: str):
        ValueError.__init__(self, f'params file {path}: {problem}')
        self.param = path
        self.problem = problem


def _load(path: str, empty_ok: bool = False) -> Mapping[str, Any]:
    """The YAML document of a params file, a mapping (ParamsFileError with the line and
    column of a syntax error); OSError if it cannot be opened. ``empty_ok``: an empty file
    is an empty mapping (ROS 2 reads it so)."""
    with open(path, encoding='utf-8') as f:
        try:
            doc = yaml.load(f, Loader=_RosYamlLoader)
        except yaml.YAMLError as err:
            raise ParamsFileError(path, f'is not valid YAML: {_yaml_problem(err)}') from None
    if doc is None and empty_ok:
        return {}
    if not isinstance(doc, Mapping):
        raise ParamsFileError(path, 'must be a mapping of node names to ros__parameters')
    return doc


def _yaml_problem(err: yaml.YAMLError) -> str:
    mark = getattr(err, 'problem_mark', None) or getattr(err, 'context_mark', None)
    problem = getattr(err, 'problem', None) or str(err)
    where = f'line {mark.line + 1}, column {mark.column + 1}: ' if mark else ''
    context = getattr(err, 'context', None)
    return where + (f'{problem} ({context})' if context else problem)


def check_params_file(path: str) -> None:
    """What ROS 2's parser would refuse in a params file, as one ParamsFileError naming the
    file (before rclpy.init, whose refusal is an RCLError traceback): a file that cannot be
    read, invalid YAML (line, column), a node section without ``ros__parameters`` (sections
    may nest in namespaces), a key with no value or a list mixing types."""
    try:
        doc = _load(path, empty_ok=True)
    except OSError as err:
        raise ParamsFileError(path, f'cannot be read: {err.strerror or err}') from None
    _check_sections(path, doc, '')


def _check_sections(path: str, block: Mapping[str, Any], where: str) -> None:
    for section, value in block.items():
        name = f'{where}{section}'
        if not isinstance(value, Mapping):
            raise ParamsFileError(path, f"section '{name}' needs a 'ros__parameters' mapping")
        if 'ros__parameters' not in value:
            plain = [str(k) for k, v in value.items() if not isinstance(v, Mapping)]
            if plain:
                raise ParamsFileError(path, f"section '{name}' needs a 'ros__parameters' "
                                            'mapping' + (f" (has '{plain[0]}')" if plain
                                                         else ''))
            _check_sections(path, value, name.rstrip('/') + '/')  # a namespace's sections
            continue
        params = value['ros__parameters']
        others = [str(k) for k in value if k != 'ros__parameters']
        if not isinstance(params, Mapping) or others:
            raise ParamsFileError(path, f"section '{name}' needs a 'ros__parameters' mapping"
                                        + (f" and nothing beside it (has '{others[0]}')"
                                           if others else ''))
        for key, item in flatten(params).items():
            problem = _file_value_problem(item)
            if problem:
                raise ParamsFileError(path, f"'{key}' {problem}")


def read_params_file(path: str, node_name: str = 'allocator_node',
                     strict: bool = True) -> dict[str, Any]:
    """Flat parameters of ``node_name`` from a ROS 2 params file (``/**`` then the node's own).

    ``strict`` (the tools): a key no node declares is an error (UnknownParameterError, with
    the closest known name), in every node's section, and so is a value ROS 2's parser or a
    node-only parameter's own node would refuse, so that a file the tools accept starts every
    node. The nodes themselves read parameters through rclpy and check unknown keys there
    (ros/parameters.py)."""
    doc = _load(path)
    sections: dict[str, dict[str, Any]] = {}
    for section, block in doc.items():
        values = block.get('ros__parameters') if isinstance(block, Mapping) else None
        if not isinstance(values, Mapping):
            if section in ('/**', node_name, '/' + node_name) or strict:
                raise ConfigError(f'{path}: {section}', "needs a 'ros__parameters' mapping")
            continue
        sections[str(section)] = flatten(values)
    params: dict[str, Any] = {}
    for section in ('/**', node_name, '/' + node_name):
        params.update(sections.get(section, {}))
    if not params:
        raise ConfigError(path, f"has no '/**' or '{node_name}' ros__parameters section")
    if strict:
        for section, block in sections.items():
            _check_strictly({**sections.get('/**', {}), **block} if section != '/**'
                            else block)
    return params


def _check_strictly(params: Mapping[str, Any]) -> None:
    for key, value in params.items():
        problem = _file_value_problem(value)
        if problem:
            raise ConfigError(key, problem)
    unknown = unknown_keys(params)
    if unknown:
        raise UnknownParameterError(unknown)
    for key, spec in node_only_specs(_thruster_names_of(params)):
        if key in params:
            check_param(key, spec, params[key])
