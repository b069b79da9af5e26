"""thruster_geometry: the thruster geometry a robot description gives, and what it can do.

    thruster_geometry URDF_OR_XACRO [--frame base_link] [--thrusters NAME...]
                      [--joint NAME=JOINT ...] [--xacro-arg k:=v ...] [--config PARAMS]
                      [--yaml OUT] [--json]

Prints each thruster's position and direction in the frame (its joint's origin composed
down from the frame link, the joint axis times thrusters.<name>.thrust_sign), the TCM, its
rank and nullspace dimension (and the wrench directions it cannot produce), and the largest
pure force and torque along each axis, in each sign, within the thrust bounds: with
``--config`` the config's bounds, moments about its centre of mass and its controlled
axes (the numbers the allocator publishes on allocation/wrench_limits); without, each
thruster -1..1 N (per newton of thrust), moments about the frame origin, all six axes.
``--yaml OUT`` writes the thrusters.<name>.position / .direction parameters, for a config
that keeps the geometry as parameters. ``--json`` prints ``{"frame": ..., "thrusters":
{"NAME": {"position": [...], "direction": [...]}}, "tcm": [[...]], "rank": N,
"nullspace_dimension": N, "lost": [...], "center_of_mass": [...], "wrench_limits": {"max":
[...], "min": [...]}}``. Notes (a non-unit axis normalised) go to stderr. Meshes are never
loaded. No ROS needed.

Exit codes: 0 done, 2 bad input (the message names it).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import yaml

from ..allocation.allocator import thrust_bounds
from ..allocation.wrench_limits import wrench_limits
from ..vehicle.config import ConfigError, SystemConfig
from ..vehicle.description import (DescriptionError, parse_pairs, load_description,
                                   parse_description, rank_report, thruster_geometry)
from ..vehicle.geometry import AXES
from ..vehicle.params_file import read_params_file

PROG = 'thruster_geometry'


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description='Thruster positions and directions from a robot description '
                               '(URDF or xacro), the TCM, its rank and the attainable wrench.',
        epilog='Each thruster is a joint: position = the joint origin in the frame, direction '
               '= the joint axis (default 1 0 0) times thrust_sign. Exit code 2 on bad input.')
    p.add_argument('description', metavar='URDF_OR_XACRO', help='a .urdf or .xacro file')
    p.add_argument('--frame', metavar='LINK',
                   help='the vehicle frame link (default: the config\'s frame_id, else '
                        'base_link)')
    p.add_argument('--thrusters', nargs='+', metavar='NAME',
                   help='the thrusters in order, each the joint of that name unless --joint '
                        'names another (default: the thrusters of --config)')
    p.add_argument('--joint', action='append', default=[], metavar='NAME=JOINT',
                   help='thruster NAME is joint JOINT (repeatable)')
    p.add_argument('--xacro-arg', action='append', default=[], metavar='k:=v',
                   help='a xacro argument (repeatable; added to the config\'s '
                        'geometry.xacro_args)')
    p.add_argument('--config', metavar='PARAMS',
                   help='ROS 2 params file: thrusters, their joints, signs and bounds, '
                        'center_of_mass, controlled_axes, geometry.package_paths')
    p.add_argument('--yaml', metavar='OUT', help='write thrusters.<name>.position/.direction')
    p.add_argument('--json', action='store_true', help='print JSON instead of text')
    return p


def _joint_map(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, joint = item.partition('=')
        if not sep or not name or not joint:
            raise ConfigError('--joint', f"'{item}' is not NAME=JOINT")
        out[name] = joint
    return out


def analyse(args) -> dict:
    """Everything the tool prints, as the JSON it prints."""
    joints_given = _joint_map(args.joint)
    params = read_params_file(args.config, 'allocator_node') if args.config else {}
    frame = args.frame or params.get('frame_id') or 'base_link'
    names = list(args.thrusters or params.get('thruster_names') or [])
    if not names:
        raise ConfigError('--thrusters', 'name the thrusters (or give --config)')
    unknown = sorted(set(joints_given) - set(names))
    if unknown:
        raise ConfigError('--joint', f'names thruster(s) not in the list: {", ".join(unknown)}')
    xacro_args = parse_pairs('geometry.xacro_args', ' '.join(
        [params.get('geometry.xacro_args') or ''] + args.xacro_arg))
    packages = parse_pairs('geometry.package_paths', params.get('geometry.package_paths') or '')
    try:
        text = load_description(args.description, xacro_args, packages)
        robot = parse_description(text, args.description)
    except DescriptionError as err:
        raise ConfigError('URDF_OR_XACRO', str(err)) from None
    joints = {n: joints_given.get(n) or params.get(f'thrusters.{n}.joint') or n for n in names}
    signs = {n: params.get(f'thrusters.{n}.thrust_sign', 1) for n in names}
    try:
        geometry = thruster_geometry(robot, frame, joints, signs)
    except DescriptionError as err:
        raise ConfigError('URDF_OR_XACRO', str(err)) from None
    if args.config:
        params.update({'geometry.source': 'robot_description', 'robot_description': text,
                       'frame_id': frame, 'thruster_names': names})
        params.update({f'thrusters.{n}.joint': j for n, j in joints.items()})
        cfg = SystemConfig.from_parameters(params)
        com, axes = np.array(cfg.center_of_mass), cfg.controlled_axes
        lower, upper = thrust_bounds(cfg)
        notes = cfg.geometry_notes
    else:
        com, axes = np.zeros(3), AXES
        lower, upper = -np.ones(len(names)), np.ones(len(names))
        notes = geometry.notes
    tcm = geometry.tcm(com)
    report = rank_report(tcm, axes)
    index = np.array([AXES.index(a) for a in axes])
    limits = (wrench_limits(tcm, index, lower, upper) if not report.lost else None)
    return {
        'frame': frame,
        'thrusters': {n: {'joint': j, 'position': p.tolist(), 'direction': d.tolist()}
                      for n, j, p, d in zip(names, joints.values(), geometry.positions,
                                            geometry.directions)},
        'tcm': tcm.tolist(), 'rank': report.rank,
        'nullspace_dimension': report.nullspace_dimension, 'lost': list(report.lost),
        'controlled_axes': list(axes), 'center_of_mass': com.tolist(),
        'bounds': 'config' if args.config else 'unit',
        'wrench_limits': None if limits is None else {'max': limits.maximum.tolist(),
                                                       'min': limits.minimum.tolist()},
        'notes': list(notes),
    }


def _vector(v) -> str:
    return '[' + ', '.join(f'{x:+.4f}' for x in v) + ']'


def text_report(r: dict) -> str:
    width = max(len(n) for n in r['thrusters'])
    lines = [f"frame {r['frame']}: {len(r['thrusters'])} thrusters, moments about "
             f"{_vector(r['center_of_mass'])} m",
             f"{'thruster':<{width}}  {'position (m)':<30}  direction  (joint)"]
    for name, t in r['thrusters'].items():
        lines.append(f"{name:<{width}}  {_vector(t['position']):<30}  "
                     f"{_vector(t['direction'])}  ({t['joint']})")
    lines.append('TCM (rows ' + ', '.join(AXES) + '):')
    lines += ['  ' + ' '.join(f'{x:+8.4f}' for x in row) for row in r['tcm']]
    axes = r['controlled_axes']
    lines.append(f"rank {r['rank']} of {len(axes)} controlled axes ({', '.join(axes)}), "
                 f"nullspace dimension {r['nullspace_dimension']}")
    if r['lost']:
        lines.append('lost: ' + '; '.join(r['lost']))
        return '\n'.join(lines)
    bounds = ('thrust bounds of the config' if r['bounds'] == 'config'
              else 'each thruster -1..1 N (per newton of thrust bound)')
    lines.append(f'largest pure wrench per axis, {bounds} (N, N m):')
    for k, axis in enumerate(AXES):
        if axis in axes:
            lines.append(f"  {axis:<6} {r['wrench_limits']['max'][k]:+10.3f}  "
                         f"{r['wrench_limits']['min'][k]:+10.3f}")
    return '\n'.join(lines)


def write_yaml(r: dict, path: str) -> None:
    thrusters = {n: {'position': t['position'], 'direction': t['direction']}
                 for n, t in r['thrusters'].items()}
    with open(path, 'w', encoding='utf-8') as f:
        f.write(f"# thruster_geometry: frame {r['frame']}\n")
        yaml.safe_dump({'/**': {'ros__parameters': {'thrusters': thrusters}}}, f,
                       default_flow_style=None, sort_keys=False)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        report = analyse(args)
    except ConfigError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2
    except OSError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2
    for note in report['notes']:
        print(f'{PROG}: note: {note}', file=sys.stderr)
    if args.yaml:
        write_yaml(report, args.yaml)
    if args.json:
        print(json.dumps({k: v for k, v in report.items() if k not in ('bounds', 'notes')}))
    else:
        print(text_report(report))
    return 0


if __name__ == '__main__':
    sys.exit(main())
