"""Thruster geometry from a robot description (URDF, or xacro expanded to URDF).

Conventions (those of CentraleNantes ``thruster_manager`` and the gz Thruster system): each
thruster is a joint. Its position is the joint's origin composed down the kinematic tree
from the ``frame_id`` link (fixed joints as they are, movable joints at zero); its
positive-thrust direction is the joint axis (default ``1 0 0``, normalised) in the
``frame_id`` frame, times the thruster's ``thrust_sign``. Transforms follow the URDF
specification: a joint's origin ``xyz`` / ``rpy`` places the child frame in the parent
link's frame, ``rpy`` fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll).

XML is checked with an XML parser first (malformed XML: file and line), then parsed with
urdfdom-py (``urdf_parser_py``). Meshes and ``package://`` URIs are never opened. xacro's
``$(find pkg)`` resolves through ``package_paths`` first, then the ament index.

No rclpy import: pure Python + numpy.
"""

from __future__ import annotations

import contextlib
import math
import os
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .geometry import AXES, thruster_configuration_matrix, uncontrollable_directions
from .param_schema import THRUSTER_PARAMS, thruster_param
from .param_spec import ConfigError, read_param


class DescriptionError(ValueError):
    """The robot description cannot give the thruster geometry; the message says why."""


@dataclass(frozen=True)
class ThrusterGeometry:
    """Positions and unit thrust directions of thrusters in the ``frame`` link's frame."""

    frame: str
    names: tuple[str, ...]
    joints: tuple[str, ...]
    positions: np.ndarray  # (n, 3) m
    directions: np.ndarray  # (n, 3) unit
    notes: tuple[str, ...] = ()  # what was adjusted (a non-unit axis normalised)
    center_of_mass: tuple[float, float, float] | None = None  # the frame link's inertial origin
    joint_names: tuple[str, ...] = field(default=(), repr=False)  # every joint of the robot

    def tcm(self, center_of_mass: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        return thruster_configuration_matrix(self.positions, self.directions,
                                             np.asarray(center_of_mass, dtype=float))


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis rotation: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


# --- reading -------------------------------------------------------------------------------

def _resolver(package_paths: Mapping[str, str]):
    def find(package: str) -> str:
        if package in package_paths:
            return str(package_paths[package])
        try:
            from ament_index_python.packages import (PackageNotFoundError,
                                                     get_package_share_directory)
        except ImportError:
            PackageNotFoundError = LookupError  # noqa: N806 -- no ament index at all
            get_package_share_directory = None
        if get_package_share_directory is not None:
            try:
                return get_package_share_directory(package)
            except (PackageNotFoundError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
                pass
        raise DescriptionError(
            f"xacro $(find {package}): package '{package}' is not installed (no ament index "
            f"entry); give its share folder in geometry.package_paths "
            f"({package}: /path/to/{package})")
    return find


@contextlib.contextmanager
def _xacro_find(package_paths: Mapping[str, str]):
    """xacro's ``$(find)`` and ``${find()}`` through ``package_paths``: xacro keeps them as
    module globals, swapped for the expansion only."""
    import xacro
    from xacro import substitution_args
    find = _resolver(package_paths)
    saved = substitution_args._eval_find, substitution_args._eval_dict['find']
    substitution_args._eval_find = find
    substitution_args._eval_dict['find'] = find
    try:
        yield xacro
    finally:
        substitution_args._eval_find, substitution_args._eval_dict['find'] = saved


def expand_xacro(path: str, args: Mapping[str, str] | None = None,
                 package_paths: Mapping[str, str] | None = None) -> str:
    """The URDF text a xacro file expands to; DescriptionError with the file (and line)."""
    from xml.parsers.expat import ExpatError
    with _xacro_find(package_paths or {}) as xacro:
        try:
            doc = xacro.process_file(path, mappings=dict(args or {}))
        except DescriptionError:
            raise
        except ExpatError as err:
            where = xacro.filestack[-1] if xacro.filestack else path
            raise DescriptionError(f'{where}: line {err.lineno}, column {err.offset + 1}: '
                                   f'malformed XML ({_without_position(err)})') from None
        except Exception as err:  # noqa: BLE001 -- xacro raises many kinds, all a bad file
            cause = err
            while getattr(cause, 'exc', None) is not None:
                if isinstance(cause.exc, DescriptionError):
                    raise cause.exc from None
                cause = cause.exc
            where = xacro.filestack[-1] if xacro.filestack else path
            raise DescriptionError(f'{where}: xacro: {err}') from None
    return doc.toprettyxml(indent='  ')


def _without_position(err: Exception) -> str:
    return str(err).split(':')[0]


def load_description(path: str, xacro_args: Mapping[str, str] | None = None,
                     package_paths: Mapping[str, str] | None = None) -> str:
    """URDF text from a ``.urdf`` file, or a ``.xacro`` expanded with ``xacro_args``."""
    if not os.path.isfile(path):
        raise DescriptionError(f'{path}: no such file')
    if path.endswith('.xacro'):
        return expand_xacro(path, xacro_args, package_paths)
    with open(path, encoding='utf-8') as f:
        return f.read()


def parse_description(text: str, source: str = 'robot_description'):
    """The urdf_parser_py Robot of a URDF text; malformed XML names ``source`` and the line."""
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as err:
        line, column = err.position
        raise DescriptionError(f'{source}: line {line}, column {column + 1}: malformed XML '
                               f'({_without_position(err)})') from None
    if root.tag != 'robot':
        raise DescriptionError(f"{source}: the root element is <{root.tag}>, not <robot>")
    from urdf_parser_py import urdf
    from urdf_parser_py.xml_reflection import core
    ignored: list[str] = []  # unknown tags (gazebo, sensors): not ours to judge
    saved, core.on_error = core.on_error, ignored.append
    try:
        return urdf.Robot.from_xml_string(text)
    except Exception as err:  # noqa: BLE001 -- the parser's own errors: a bad description
        raise DescriptionError(f'{source}: not a valid URDF: {err}') from None
    finally:
        core.on_error = saved


# --- the kinematic tree --------------------------------------------------------------------

def _origin(joint) -> tuple[np.ndarray, np.ndarray]:
    origin = joint.origin
    xyz = np.zeros(3) if origin is None or origin.xyz is None else np.array(origin.xyz, float)
    rpy = np.zeros(3) if origin is None or origin.rpy is None else np.array(origin.rpy, float)
    if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(rpy))):
        raise DescriptionError(f"joint '{joint.name}': origin is not finite "
                               f'(xyz {xyz.tolist()}, rpy {rpy.tolist()})')
    return xyz, rotation_rpy(*rpy)


def joint_frame(robot, joint_name: str, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """(position, rotation) of a joint's frame in the ``frame`` link's frame, the joints
    above it at zero; DescriptionError if the joint is not below ``frame``."""
    joints = {j.name: j for j in robot.joints}
    by_child = {j.child: j for j in robot.joints}
    links = {link.name for link in robot.links}
    if frame not in links:
        raise DescriptionError(f"frame_id '{frame}' is not a link of the description; its "
                               f"links: {', '.join(sorted(links))}")
    chain = [joints[joint_name]]
    while chain[-1].parent != frame:
        above = by_child.get(chain[-1].parent)
        if above is None or len(chain) > len(joints):
            path = ' <- '.join(j.name for j in chain)
            raise DescriptionError(
                f"joint '{joint_name}' is not below frame_id '{frame}' (its chain {path} "
                f"ends at link '{chain[-1].parent}')")
        chain.append(above)
    position, rotation = np.zeros(3), np.eye(3)
    for j in reversed(chain):  # from frame down: T = T_parent * origin
        xyz, rot = _origin(j)
        position = position + rotation @ xyz
        rotation = rotation @ rot
    return position, rotation


def thruster_geometry(robot, frame: str, joints: Mapping[str, str],
                      thrust_signs: Mapping[str, float] | None = None,
                      inertial_com: bool = False) -> ThrusterGeometry:
    """Each thruster's position and direction from its joint (``joints``: thruster name ->
    joint name, in thruster order)."""
    thrust_signs = thrust_signs or {}
    by_name = {j.name: j for j in robot.joints}
    all_joints = tuple(j.name for j in robot.joints)
    users: dict[str, list[str]] = {}
    for name, joint in joints.items():
        users.setdefault(joint, []).append(name)
    shared = {j: n for j, n in users.items() if len(n) > 1}
    if shared:
        j, n = next(iter(shared.items()))
        raise DescriptionError(f"thrusters {' and '.join(n)} are on one joint '{j}'; each "
                               'thruster needs a joint of its own')
    positions, directions, notes = [], [], []
    for name, joint_name in joints.items():
        if joint_name not in by_name:
            raise DescriptionError(
                f"thruster '{name}': no joint '{joint_name}' in the description; its joints: "
                f"{', '.join(all_joints) or 'none'}")
        joint = by_name[joint_name]
        position, rotation = joint_frame(robot, joint_name, frame)
        axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=float)
        norm = float(np.linalg.norm(axis)) if np.all(np.isfinite(axis)) else math.nan
        if not math.isfinite(norm) or norm < 1e-12:
            raise DescriptionError(f"thruster '{name}': joint '{joint_name}' has axis "
                                   f'{axis.tolist()}, not a finite nonzero vector')
        if abs(norm - 1.0) > 1e-9:
            notes.append(f"joint '{joint_name}': axis {axis.tolist()} of norm {norm:.6g} "
                         'normalised')
        sign = float(thrust_signs.get(name, 1.0))
        positions.append(position)
        directions.append(sign * (rotation @ (axis / norm)))
    com = None
    if inertial_com:
        link = robot.link_map.get(frame)
        if link is None or link.inertial is None:
            raise DescriptionError(
                f"geometry.center_of_mass_from_description: link '{frame}' has no <inertial>")
        origin = link.inertial.origin
        com = tuple(float(v) for v in (origin.xyz if origin is not None and origin.xyz
                                       else (0.0, 0.0, 0.0)))
    return ThrusterGeometry(frame=frame, names=tuple(joints), joints=tuple(joints.values()),
                            positions=np.array(positions).reshape(-1, 3),
                            directions=np.array(directions).reshape(-1, 3),
                            notes=tuple(notes), center_of_mass=com, joint_names=all_joints)


# --- what the TCM spans --------------------------------------------------------------------

@dataclass(frozen=True)
class RankReport:
    rank: int
    nullspace_dimension: int
    lost: tuple[str, ...]  # wrench directions over the controlled axes no thrust produces


def rank_report(tcm: np.ndarray, controlled_axes: Sequence[str] = AXES) -> RankReport:
    """Rank and nullspace dimension of the controlled rows of a 6 x n TCM, and the lost
    directions."""
    rows = np.array([AXES.index(a) for a in controlled_axes])
    matrix = np.asarray(tcm, dtype=float)[rows]
    lost = tuple(uncontrollable_directions(matrix, tuple(controlled_axes)))
    rank = len(controlled_axes) - len(lost)
    return RankReport(rank=rank, nullspace_dimension=matrix.shape[1] - rank, lost=lost)


def check_rank(geometry: ThrusterGeometry, center_of_mass: Sequence[float],
               controlled_axes: Sequence[str]) -> None:
    report = rank_report(geometry.tcm(center_of_mass), controlled_axes)
    if report.lost:
        raise DescriptionError(
            f'the description gives a TCM of rank {report.rank} for {len(controlled_axes)} '
            f'controlled axes; lost: {"; ".join(report.lost)}')


# --- the config's geometry -----------------------------------------------------------------

def parse_pairs(key: str, text: str) -> dict[str, str]:
    """``'k:=v k2:=v2'`` (xacro arguments, package paths) as a dict; ConfigError names
    ``key``."""
    out = {}
    for item in text.split():
        name, sep, value = item.partition(':=')
        if not sep or not name:
            raise ConfigError(key, f"'{item}' is not NAME:=VALUE")
        out[name] = value
    return out


def description_parameters(params: Mapping[str, Any], values: Mapping[str, Any],
                           names: Sequence[str], axes: Sequence[str],
                           received: str | None) -> tuple[dict[str, Any], tuple[str, ...]]:
    """With geometry.source robot_description: ``params`` with every thruster's position and
    direction (and center_of_mass, when asked) from the description in force: ``received``
    (the topic's), else the robot_description parameter, else geometry.urdf_file. Also
    the notes of what was adjusted. ConfigError names the source of the description."""
    if received is not None:
        key, source, text = 'robot_description', 'robot_description topic', received
    elif values['robot_description']:
        key, source = 'robot_description', 'robot_description parameter'
        text = values['robot_description']
    elif values['geometry.urdf_file']:
        key, source = 'geometry.urdf_file', values['geometry.urdf_file']
        try:
            text = load_description(
                values['geometry.urdf_file'],
                parse_pairs('geometry.xacro_args', values['geometry.xacro_args']),
                parse_pairs('geometry.package_paths', values['geometry.package_paths']))
        except DescriptionError as err:
            raise ConfigError(key, str(err)) from None
    else:
        raise ConfigError('geometry.source', 'robot_description needs a description: none '
                                             'on the robot_description topic yet, and neither '
                                             'the robot_description parameter nor '
                                             'geometry.urdf_file is set')
    specs = {spec.name: spec for spec in THRUSTER_PARAMS}
    joints = {}
    signs = {}
    for name in names:
        joints[name] = read_param(params, thruster_param(name, 'joint'), specs['joint']) or name
        signs[name] = read_param(params, thruster_param(name, 'thrust_sign'),
                                 specs['thrust_sign'])
        if signs[name] == 0:
            raise ConfigError(thruster_param(name, 'thrust_sign'), 'must be +1 or -1, got 0')
    try:
        geometry = thruster_geometry(parse_description(text, source), values['frame_id'],
                                     joints, signs,
                                     values['geometry.center_of_mass_from_description'])
        com = (geometry.center_of_mass if geometry.center_of_mass is not None
               else values['center_of_mass'])
        check_rank(geometry, com, axes)
    except DescriptionError as err:
        raise ConfigError(key, str(err)) from None
    out = dict(params)
    for name, position, direction in zip(names, geometry.positions, geometry.directions):
        out[thruster_param(name, 'position')] = position.tolist()
        out[thruster_param(name, 'direction')] = direction.tolist()
    out['center_of_mass'] = list(com)
    return out, geometry.notes
