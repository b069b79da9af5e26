"""Typed, validated configuration shared by every node and tool: the entry point.

SystemConfig is built once from flat parameters (``SystemConfig.from_parameters``, or
``load_config`` from a ROS 2 params file) and validated as a whole; ConfigError names the
field. The schema is in param_schema, a thruster's part in thruster_config, the params-file
reading in params_file; this module holds the vehicle-wide config and its sections
(detector, battery, supply).

No rclpy import: pure Python + numpy.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from .description import description_parameters
from .geometry import AXES, Geometry, GeometryError
from .param_schema import (BATTERY_PARAMS, DETECTOR_PARAMS, ESC_PLANT_PARAMS, GEOMETRY_PARAMS,
                           GLOBAL_PARAMS,
                           LI_ION_4S_OCV, PLANT_KIND, PLANT_PARAMS, PLANT_PREFIX,
                           SUPPLY_PARAMS, THRUSTER_PARAMS, thruster_param)
from .param_spec import ConfigError, read_param
from .params_file import read_params_file
from .thruster_config import PlantConfig, ThrusterConfig, esc_parameters, read_thruster

_NAME_RE = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')


@dataclass(frozen=True)
class DetectorConfig:
    """The ``estimator.*`` fault-detection parameters (DETECTOR_PARAMS), without the prefix."""

    detection_time: float
    command_lag: float
    recovery_time: float
    speed_tolerance: float
    speed_noise: float
    timing_tolerance: float
    frozen_time: float
    efficiency_window: float
    degraded_efficiency: float
    recovered_efficiency: float
    failed_efficiency: float

    @staticmethod
    def from_values(values: Mapping[str, Any]) -> 'DetectorConfig':
        """From validated ``estimator.*`` values; ConfigError if the thresholds are unordered."""
        d = DetectorConfig(**{spec.name.split('.', 1)[1]: values[spec.name]
                              for spec in DETECTOR_PARAMS})
        if not d.failed_efficiency < d.degraded_efficiency < d.recovered_efficiency:
            raise ConfigError('estimator.degraded_efficiency',
                              'needs failed_efficiency < degraded_efficiency < '
                              f'recovered_efficiency, got {d.failed_efficiency:g}, '
                              f'{d.degraded_efficiency:g}, {d.recovered_efficiency:g}')
        return d

    def to_parameters(self) -> dict[str, float]:
        return {spec.name: getattr(self, spec.name.split('.', 1)[1]) for spec in DETECTOR_PARAMS}


@dataclass(frozen=True)
class BatteryConfig:
    """The ``battery.*`` parameters (BATTERY_PARAMS), without the prefix."""

    capacity: float = 18.0
    ocv_curve: tuple[float, ...] = LI_ION_4S_OCV
    internal_resistance: float = 0.03
    initial_charge: float = 1.0
    fixed_voltage: float = 0.0
    cells: int = 4
    publish_rate: float = 10.0

    @staticmethod
    def from_values(values: Mapping[str, Any]) -> 'BatteryConfig':
        """From validated ``battery.*`` values; ConfigError if the curve is not usable."""
        b = BatteryConfig(**{spec.name.split('.', 1)[1]: values[spec.name]
                             for spec in BATTERY_PARAMS})
        curve = tuple(b.ocv_curve)
        if len(curve) < 2:
            raise ConfigError('battery.ocv_curve', 'needs at least 2 voltages (full, empty)')
        if any(b2 > a for a, b2 in zip(curve, curve[1:])):
            raise ConfigError('battery.ocv_curve', 'must not rise as charge is used (full '
                                                   f'first, empty last), got {list(curve)}')
        return replace(b, ocv_curve=curve)

    def to_parameters(self) -> dict[str, Any]:
        p = {spec.name: getattr(self, spec.name.split('.', 1)[1]) for spec in BATTERY_PARAMS}
        p['battery.ocv_curve'] = list(self.ocv_curve)
        return p


@dataclass(frozen=True)
class SupplyConfig:
    """The ``supply.*`` parameters (SUPPLY_PARAMS), without the prefix."""

    compensation: bool = True
    stale_timeout: float = 1.0
    min_voltage: float = 0.0
    max_voltage: float = 0.0

    @staticmethod
    def from_values(values: Mapping[str, Any]) -> 'SupplyConfig':
        c = SupplyConfig(**{spec.name.split('.', 1)[1]: values[spec.name]
                            for spec in SUPPLY_PARAMS})
        if c.min_voltage > 0.0 and c.max_voltage > 0.0 and c.max_voltage <= c.min_voltage:
            raise ConfigError('supply.max_voltage', f'{c.max_voltage:g} V must be above '
                                                    f'supply.min_voltage ({c.min_voltage:g} V)')
        return c

    def to_parameters(self) -> dict[str, Any]:
        return {spec.name: getattr(self, spec.name.split('.', 1)[1]) for spec in SUPPLY_PARAMS}


@dataclass(frozen=True)
class SystemConfig:
    frame_id: str
    center_of_mass: tuple[float, float, float]
    controlled_axes: tuple[str, ...]
    command_timeout: float
    command_max_age: float
    objective: str
    axis_weights: tuple[float, ...]
    deadzone_avoidance: bool
    publish_rate: float
    simulation_rate: float
    speed_window: float
    seed: int
    watchdog_ramp_rate: float
    watchdog_brake: bool
    stale_timeout: float
    thrusters: tuple[ThrusterConfig, ...]
    geometry: Geometry = field(compare=False, repr=False)
    detector: DetectorConfig = field(default_factory=lambda: DetectorConfig.from_values(
        {spec.name: spec.default for spec in DETECTOR_PARAMS}))
    use_availability: bool = True
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    supply: SupplyConfig = field(default_factory=SupplyConfig)
    geometry_source: str = 'parameters'
    # the geometry.* and robot_description parameters as given
    geometry_parameters: dict = field(default_factory=dict, compare=False, repr=False)
    # The description received on the robot_description topic (it outranks the parameter
    # and the file), and what reading the description in force adjusted.
    received_description: str | None = field(default=None, compare=False, repr=False)
    geometry_notes: tuple[str, ...] = field(default=(), compare=False)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)

    def column(self, attr: str) -> np.ndarray:
        """One per-thruster field as an array in thruster order."""
        return np.array([getattr(t, attr) for t in self.thrusters], dtype=float)

    def require_plants(self) -> tuple[PlantConfig, ...]:
        missing = [t.name for t in self.thrusters if t.plant is None]
        if missing:
            raise ConfigError(thruster_param(missing[0], PLANT_PREFIX + 'amplifier_gain'),
                              'the simulated plant (thrusters.<name>.sim.*) is required by '
                              f'thruster_driver_node; missing for {", ".join(missing)}')
        return tuple(t.plant for t in self.thrusters)

    def with_values(self, changes: Mapping[str, Any]) -> 'SystemConfig':
        """A new validated config with some parameters changed (ConfigError if invalid)."""
        params = self.to_parameters()
        params.update(changes)
        if (params['geometry.source'] == 'robot_description'
                and params['geometry.center_of_mass_from_description']
                and 'center_of_mass' in changes
                and list(changes['center_of_mass']) != list(self.center_of_mass)):
            raise ConfigError('center_of_mass', 'comes from the description\'s inertial origin '
                                                '(geometry.center_of_mass_from_description is '
                                                'true); set that false to set it here')
        return SystemConfig.from_parameters(params, self.received_description)

    def with_description(self, text: str) -> 'SystemConfig':
        """A new validated config with the geometry of a description received on the
        robot_description topic (ConfigError naming what is wrong with it)."""
        return SystemConfig.from_parameters(self.to_parameters(), text)

    def to_parameters(self) -> dict[str, Any]:
        """Flat parameter dict that ``from_parameters`` turns back into this config."""
        p: dict[str, Any] = {
            'frame_id': self.frame_id,
            'thruster_names': list(self.names),
            'center_of_mass': list(self.center_of_mass),
            'controlled_axes': list(self.controlled_axes),
            'command_timeout': self.command_timeout,
            'command_max_age': self.command_max_age,
            'allocation.objective': self.objective,
            'allocation.axis_weights': list(self.axis_weights),
            'allocation.deadzone_avoidance': self.deadzone_avoidance,
            'allocation.use_availability': self.use_availability,
            'publish_rate': self.publish_rate,
            'simulation_rate': self.simulation_rate,
            'speed_window': self.speed_window,
            'seed': self.seed,
            'watchdog_ramp_rate': self.watchdog_ramp_rate,
            'watchdog_brake': self.watchdog_brake,
            'estimator.stale_timeout': self.stale_timeout,
            **self.geometry_parameters,
        }
        p.update(self.detector.to_parameters())
        p.update(self.battery.to_parameters())
        p.update(self.supply.to_parameters())
        for t in self.thrusters:
            for spec in THRUSTER_PARAMS:
                value = getattr(t, spec.name)
                p[thruster_param(t.name, spec.name)] = list(value) if spec.length else value
            if t.esc is not None:
                p.update(esc_parameters(t.name, t.esc))
                for f in t.esc.derived:
                    del p[thruster_param(t.name, f)]
            if t.plant is not None:
                specs = PLANT_PARAMS if t.plant.kind == 'amplifier' else (
                    ESC_PLANT_PARAMS + tuple(s for s in PLANT_PARAMS if s.name == 'rotor_inertia'))
                for spec in specs + ((PLANT_KIND,) if t.plant.kind == 'amplifier' else ()):
                    value = getattr(t.plant, spec.name)
                    p[thruster_param(t.name, PLANT_PREFIX + spec.name)] = (
                        list(value) if isinstance(value, tuple) else value)
        return p

    @staticmethod
    def from_parameters(params: Mapping[str, Any],
                        received_description: str | None = None) -> 'SystemConfig':
        """Validate a flat parameter dict and build the config; ConfigError names the field.
        ``received_description``: a URDF from the robot_description topic (used with
        geometry.source robot_description)."""
        g = {spec.name: read_param(params, spec.name, spec) for spec in GLOBAL_PARAMS}
        names = g['thruster_names']
        if not names:
            raise ConfigError('thruster_names', 'must list at least one thruster')
        for name in names:
            if not _NAME_RE.match(name):
                raise ConfigError('thruster_names',
                                  f"'{name}' is not a valid name (letters, digits, _; "
                                  'starting with a letter)')
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ConfigError('thruster_names', f'duplicate name(s): {", ".join(duplicates)}')
        axes = g['controlled_axes']
        if not axes:
            raise ConfigError('controlled_axes', 'must name at least one axis')
        if len(set(axes)) != len(axes):
            raise ConfigError('controlled_axes', 'lists an axis twice')
        axes = tuple(a for a in AXES if a in axes)  # canonical order
        notes: tuple[str, ...] = ()
        if g['geometry.source'] == 'robot_description':
            params, notes = description_parameters(params, g, names, axes,
                                                   received_description)
            g['center_of_mass'] = params['center_of_mass']
        else:
            received_description = None
        thrusters = tuple(read_thruster(params, name) for name in names)
        com = tuple(g['center_of_mass'])
        try:
            geometry = Geometry(np.array([t.position for t in thrusters]),
                                np.array([t.direction for t in thrusters]),
                                np.array(com), axes)
        except GeometryError as err:
            raise ConfigError('thrusters', str(err)) from None
        return SystemConfig(
            frame_id=g['frame_id'], center_of_mass=com, controlled_axes=axes,
            command_timeout=g['command_timeout'], command_max_age=g['command_max_age'],
            objective=g['allocation.objective'],
            axis_weights=tuple(g['allocation.axis_weights']),
            deadzone_avoidance=g['allocation.deadzone_avoidance'],
            publish_rate=g['publish_rate'], simulation_rate=g['simulation_rate'],
            speed_window=g['speed_window'], seed=g['seed'],
            watchdog_ramp_rate=g['watchdog_ramp_rate'], watchdog_brake=g['watchdog_brake'],
            stale_timeout=g['estimator.stale_timeout'], thrusters=thrusters, geometry=geometry,
            detector=DetectorConfig.from_values(g), battery=BatteryConfig.from_values(g),
            supply=SupplyConfig.from_values(g),
            use_availability=g['allocation.use_availability'],
            geometry_source=g['geometry.source'], received_description=received_description,
            geometry_notes=notes,
            geometry_parameters={spec.name: g[spec.name] for spec in GEOMETRY_PARAMS})


def load_config(path: str, node_name: str = 'allocator_node',
                strict: bool = True) -> SystemConfig:
    """The validated config of ``node_name`` from a params file (``strict``: see
    read_params_file)."""
    return SystemConfig.from_parameters(read_params_file(path, node_name, strict))


def replace_thruster(cfg: SystemConfig, name: str, **changes: Any) -> SystemConfig:
    """Convenience for tools and tests: a config with one thruster's fields changed."""
    return cfg.with_values({thruster_param(name, k): v for k, v in changes.items()})


__all__ = [
    'ConfigError', 'SystemConfig', 'DetectorConfig', 'BatteryConfig', 'SupplyConfig',
    'load_config', 'replace_thruster',
]
