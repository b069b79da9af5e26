"""What one parameter is (ParamSpec) and how a value is checked against it.

The base of the config modules: the schema tables (param_schema), the thruster readers
(thruster_config), the params-file reader (params_file) and the config (config) all check
values here, so it imports none of them. ConfigError names the parameter that is wrong.

No rclpy import: pure Python + numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np


class ConfigError(ValueError):
    """A configuration value is missing or invalid; ``param`` names it."""

    def __init__(self, param: str, problem: str):
        super().__init__(f"parameter '{param}': {problem}")
        self.param = param
        self.problem = problem


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: ROS type, default (None = required), units, range."""

    name: str
    kind: str  # 'double', 'double_array', 'integer', 'bool', 'string', 'string_array'
    default: Any
    units: str
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    length: int | None = None  # fixed array length
    choices: tuple[str, ...] | None = None
    exclusive_min: bool = False  # value must be > min, not >= min


def read_param(params: Mapping[str, Any], key: str, spec: ParamSpec, fallback: Any = None) -> Any:
    """``params[key]`` (else ``fallback``, else the default) checked against ``spec``."""
    value = params.get(key)
    if value is None and fallback is not None:
        value = fallback
    if value is None:
        if spec.default is None:
            raise ConfigError(key, 'is required but not set')
        value = spec.default
    return check_param(key, spec, value)


def check_param(key: str, spec: ParamSpec, value: Any) -> Any:
    """``value`` of parameter ``key`` checked against ``spec`` (type, choices, length, range)
    and converted (an integer for a double, a list for an array); ConfigError if not."""
    kind = spec.kind
    if kind == 'string':
        if not isinstance(value, str):
            raise ConfigError(key, f'must be a string, got {value!r}')
        if spec.choices and value not in spec.choices:
            raise ConfigError(key, f"'{value}' is not one of {', '.join(spec.choices)}")
        if spec.name == 'frame_id' and not value:
            raise ConfigError(key, 'must not be empty')
        return value
    if kind == 'bool':
        if not isinstance(value, bool):
            raise ConfigError(key, f'must be true or false, got {value!r}')
        return value
    if kind == 'string_array':
        if isinstance(value, str) or not isinstance(value, Iterable):
            raise ConfigError(key, f'must be a list of strings, got {value!r}')
        items = list(value)
        if not all(isinstance(v, str) for v in items):
            raise ConfigError(key, f'must be a list of strings, got {items!r}')
        if spec.choices:
            bad = [v for v in items if v not in spec.choices]
            if bad:
                raise ConfigError(key, f"unknown value(s) {', '.join(bad)}; allowed: "
                                       f"{', '.join(spec.choices)}")
        return items
    if kind == 'double_array':
        if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            raise ConfigError(key, f'must be a list of numbers, got {value!r}')
        items = [_number(key, v) for v in value]
        if spec.length is not None and len(items) != spec.length:
            raise ConfigError(key, f'must have {spec.length} elements, got {len(items)}')
        for v in items:
            _check_range(key, spec, v)
        return items
    if kind == 'integer':
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(key, f'must be an integer, got {value!r}')
        _check_range(key, spec, int(value))
        return int(value)
    if kind == 'double':
        v = _number(key, value)
        _check_range(key, spec, v)
        return v
    raise AssertionError(f'unknown parameter kind {kind}')


def _number(key: str, value: Any) -> float:
    """A double parameter's value: an integer is taken as that double (``1`` as ``1.0``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(key, f'must be a number, got {value!r}')
    try:
        v = float(value)
    except OverflowError:  # an integer beyond any double
        raise ConfigError(key, f'is out of range, got {value}') from None
    if not math.isfinite(v):
        raise ConfigError(key, f'must be finite, got {v}')
    return v


def _check_range(key: str, spec: ParamSpec, v: float) -> None:
    if spec.min is not None:
        if spec.exclusive_min and v <= spec.min:
            raise ConfigError(key, f'must be > {spec.min:g}, got {v:g}')
        if v < spec.min:
            raise ConfigError(key, f'must be >= {spec.min:g}, got {v:g}')
    if spec.max is not None and v > spec.max:
        raise ConfigError(key, f'must be <= {spec.max:g}, got {v:g}')
