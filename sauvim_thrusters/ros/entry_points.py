"""What the node executables (bin/) run: quiet signals and ``--help`` before anything heavy.

Each installs the stop signals (``stop_signals``) before rclpy, numpy or the
node module is imported, so a Ctrl-C during start-up is a clean exit 0 too, and answers
``--help`` from the node module's docstring and ``TOPICS`` (read from its source, not
imported), so that neither ROS nor a node starts. Then it runs the module's ``main()``.
"""

from __future__ import annotations

import sys

from . import stop_signals  # first: before any heavy import

PACKAGE = 'sauvim_thrusters'
HELP_FLAGS = ('-h', '--help')
# executable -> the module whose main() it runs
NODE_MODULES = {
    'allocator_node': 'nodes.allocator_node',
    'thruster_driver_node': 'nodes.thruster_driver_node',
    'estimator_node': 'nodes.estimator_node',
    'thruster_markers_node': 'nodes.thruster_markers_node',
    'sauvim_pipeline': 'nodes.pipeline',
    'robot_description_publisher': 'nodes.robot_description_publisher',
    'ardusub_bridge': 'nodes.ardusub_bridge',
}


def config_dir():
    """Where the installed example configs are (share/sauvim_thrusters/config)."""
    from pathlib import Path
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(PACKAGE)) / 'config'
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    # colcon's layout: <prefix>/lib/pythonX.Y/site-packages/sauvim_thrusters/ros/
    return Path(__file__).resolve().parents[5] / 'share' / PACKAGE / 'config'


def _module_facts(module: str) -> tuple[str, dict]:
    """(docstring, TOPICS) of a package module, from its source."""
    import ast
    import importlib.util
    from pathlib import Path
    spec = importlib.util.find_spec(f'{PACKAGE}.{module}')
    tree = ast.parse(Path(spec.origin).read_text(encoding='utf-8'))
    topics = {}
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and getattr(node.targets[0], 'id', None) == 'TOPICS'):
            topics = ast.literal_eval(node.value)
    return ast.get_docstring(tree) or '', topics


def _topic_lines(topics: dict) -> list[str]:
    lines = []
    for direction in ('subscribes', 'publishes'):
        entries = topics.get(direction, {})
        if entries:
            lines.append(f'  {direction}:')
            width = max(len(t) for t in entries)
            lines += [f'    {t:<{width}}  {kind}' for t, kind in entries.items()]
    return lines


def usage(executable: str) -> str:
    """The ``--help`` text of a node executable."""
    module = NODE_MODULES[executable]
    doc, topics = _module_facts(module)
    if executable == 'sauvim_pipeline':  # the three nodes' topics
        merged: dict = {}
        for part in ('allocator_node', 'thruster_driver_node', 'estimator_node'):
            for direction, entries in _module_facts(NODE_MODULES[part])[1].items():
                merged.setdefault(direction, {}).update(entries)
        topics = merged
    configs = config_dir()
    examples = sorted(p.name for p in configs.glob('*.yaml')) if configs.is_dir() else []
    lines = [
        f'usage: {executable} [-h] --ros-args --params-file FILE [-p NAME:=VALUE ...] '
        '[-r __ns:=/NAMESPACE]',
        '',
        doc.strip(),
        '',
        'Topics (relative: they follow the namespace):',
        *_topic_lines(topics),
        '',
        'Parameters: one params file for every node (ros__parameters under /** or the node '
        'name);',
        f'the example configs are in {configs}' + (f': {", ".join(examples)}' if examples
                                                   else ''),
        f'  {executable} --ros-args --params-file {configs / "sauvim.yaml"}',
        '`ros2 param describe` explains each parameter; a key no node declares is warned '
        'about',
        'with the closest known name. SIGINT or SIGTERM stops the node (exit 0).',
        '',
        'Environment: SAUVIM_EXECUTOR=events (default) or single: the rclpy executor;',
        'FASTRTPS_DEFAULT_PROFILES_FILE: a Fast DDS profile of your own (set empty for Fast '
        "DDS's defaults).",
    ]
    return '\n'.join(lines)


def wants_help(argv: list[str]) -> bool:
    """``-h``/``--help`` before any ``--ros-args`` (after it, the arguments are ROS's)."""
    args = argv[1:]
    if '--ros-args' in args:
        args = args[:args.index('--ros-args')]
    return any(a in HELP_FLAGS for a in args)


def run(executable: str) -> None:
    stop_signals.install()
    if wants_help(sys.argv):
        print(usage(executable))
        sys.exit(0)
    import importlib
    module = importlib.import_module(f'{PACKAGE}.{NODE_MODULES[executable]}')
    sys.exit(module.main())


def allocator_node():
    run('allocator_node')


def thruster_driver_node():
    run('thruster_driver_node')


def estimator_node():
    run('estimator_node')


def thruster_markers_node():
    run('thruster_markers_node')


def sauvim_pipeline():
    run('sauvim_pipeline')


def robot_description_publisher():
    run('robot_description_publisher')


def ardusub_bridge():
    run('ardusub_bridge')
