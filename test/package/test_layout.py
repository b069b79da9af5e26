"""The package's layout: the pure subpackages import no rclpy, no import cycle between modules
or between subpackages, and no module, script or test file over 600 lines."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / 'sauvim_thrusters'
PURE = ('models', 'vehicle', 'allocation', 'plant', 'estimation', 'identification', 'ardusub',
        'tools')
# the order the subpackages build on each other: each imports only those before it
LAYERS = ('models', 'vehicle', 'plant', 'allocation', 'estimation', 'identification', 'ardusub',
          'tools', 'ros', 'nodes', 'demo')
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: Path) -> set[str]:
    """The package modules a module imports at run time, at any depth of its code (not those
    under ``if TYPE_CHECKING:``, which only annotations use)."""
    name = _module_name(path)
    package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    tree = ast.parse(path.read_text(encoding='utf-8'))
    annotations_only = {id(sub) for node in ast.walk(tree) if isinstance(node, ast.If)
                        and getattr(node.test, 'id', '') == 'TYPE_CHECKING'
                        for stmt in node.body for sub in ast.walk(stmt)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in annotations_only:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - node.level + 1]
                module = '.'.join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ''
            targets = [module] + [f'{module}.{a.name}' for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        found |= {t for t in targets if t.startswith('sauvim_thrusters')}
    return found


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in PACKAGE.rglob('*.py')}
    graph = {}
    for name, path in modules.items():
        graph[name] = {t for t in _imports(path) if t in modules and t != name}
    return graph


def test_every_subpackage_has_a_place_in_the_layers():
    subpackages = sorted(p.parent.name for p in PACKAGE.glob('*/__init__.py'))
    assert subpackages == sorted(LAYERS)


def test_the_pure_subpackages_import_no_rclpy():
    modules = [_module_name(p) for sub in PURE for p in sorted((PACKAGE / sub).glob('*.py'))]
    code = ('import importlib, sys\n'
            f'for m in {modules!r}:\n'
            '    importlib.import_module(m)\n'
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rcl_interfaces', 'builtin_interfaces')))\n")
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == '[]', f'a pure module imports ROS: {run.stdout}'


def test_no_import_cycle_between_modules():
    graph = _graph()
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycle = path[path.index(nxt):] + [nxt]
                pytest.fail('import cycle: ' + ' -> '.join(cycle))
            if nxt not in state:
                visit(nxt)
        path.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)


def test_subpackages_import_only_the_layers_below_them():
    wrong = []
    for path in PACKAGE.rglob('*.py'):
        rel = path.relative_to(PACKAGE).parts
        if len(rel) < 2:
            continue
        own = LAYERS.index(rel[0])
        for target in _imports(path):
            parts = target.split('.')
            if len(parts) >= 2 and parts[1] in LAYERS and LAYERS.index(parts[1]) > own:
                wrong.append(f'{_module_name(path)} imports {target}')
    assert not wrong, '; '.join(sorted(set(wrong)))


@pytest.mark.parametrize('folder', ['sauvim_thrusters', 'scripts', 'benchmarks', 'test',
                                    'launch', 'bin'])
def test_no_file_over_600_lines(folder):
    long = []
    for path in sorted((ROOT / folder).rglob('*')):
        if path.is_file() and (path.suffix in ('.py', '.sh') or path.parent.name == 'bin'):
            count = len(path.read_text(encoding='utf-8').splitlines())
            if count > MAX_LINES:
                long.append(f'{path.relative_to(ROOT)}: {count} lines')
    assert not long, '; '.join(long)
