"""What the package ships speaks to any user on any machine: no absolute path of the machine
it was written on, and docs that say what the package does, not how the work on it went."""

import re

import pytest

from support import ROOT

TEXT_SUFFIXES = {'.py', '.yaml', '.yml', '.md', '.xml', '.txt', '.sh', '.cfg', '.toml', ''}
SHIPPED_FOLDERS = ('config', 'docs', 'launch', 'sauvim_thrusters', 'bin', 'scripts',
                   'benchmarks')
SHIPPED_FILES = ('README.md', 'setup.py', 'setup.cfg', 'package.xml', 'Makefile',
                 'requirements.txt')
# /work/... or /tmp/... as a path of its own (not part of a URL or of ../work/).
MACHINE_PATH = re.compile(r'(?<![\w.~$/-])/(work|tmp)/')
# What a development log says and a user page does not.
DEVELOPMENT_LOG = re.compile('|'.join((
    r'\bissue \d+', r'\bissues? \d+ ?(and|,)', r'done[- ]when', r'what was touched',
    r'\bthis stop\b', r'\bthis (work|branch|pass)\b', r'\bmodel branch\b',
    r'^#+ .*\bpass\b', r'\b(first|second|third|fourth|fifth) pass\b', r'\bcommit [0-9a-f]{7}',
    r'\(before, [0-9a-f]{7}\)', r'`[0-9a-f]{7}`', r'\(branch `', r'\bitem \d+ of\b',
    r'\bfirst try\b')), re.IGNORECASE | re.MULTILINE)


def shipped_files():
    files = [ROOT / name for name in SHIPPED_FILES if (ROOT / name).is_file()]
    for folder in SHIPPED_FOLDERS:
        files += [p for p in sorted((ROOT / folder).rglob('*'))
                  if p.is_file() and p.suffix in TEXT_SUFFIXES and '__pycache__' not in p.parts]
    return files


def test_the_shipped_files_are_found():
    names = {p.relative_to(ROOT).as_posix() for p in shipped_files()}
    assert {'config/bluerov2_heavy.yaml', 'docs/runtime.md', 'launch/sauvim_thrusters.launch.py',
            'sauvim_thrusters/demo/battery_sag.py', 'bin/allocator_node',
            'benchmarks/harness.py'} <= names


@pytest.mark.parametrize('path', shipped_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_absolute_path_of_this_machine(path):
    hits = [f'line {n}: {line.strip()}' for n, line in
            enumerate(path.read_text(errors='replace').splitlines(), 1)
            if MACHINE_PATH.search(line)]
    assert not hits, f'{path.name}: write a path relative to the repository: ' + '; '.join(hits)


def test_the_machine_path_pattern():
    for text in ('python x.py /work/shared/a.csv', '(/tmp/probe.xml)', 'at /tmp/sauvim_demo_x'):
        assert MACHINE_PATH.search(text), text
    for text in ('../shared/thruster-data', 'https://example.org/tmp/x', '$TMPDIR/x', 'tmp/x'):
        assert not MACHINE_PATH.search(text), text


@pytest.mark.parametrize('path', sorted((ROOT / 'docs').glob('*.md')), ids=lambda p: p.name)
def test_docs_speak_to_users_not_of_how_the_work_went(path):
    if path.name == 'development.md':
        pytest.skip('the contributor page: how the package is developed')
    hits = [f'line {n}: {m.group(0)!r}' for n, line in
            enumerate(path.read_text().splitlines(), 1)
            for m in [DEVELOPMENT_LOG.search(line)] if m]
    assert not hits, f'{path.name} reads like a development log: ' + '; '.join(hits)


def test_the_development_log_pattern():
    for text in ('## Code (what was touched)', 'issue 14, done-when 2', 'Done when 3',
                 '## Fourth pass: the floor', 'in this stop', 'numba kernel (before, 677c891)',
                 'Issue 15 saw', 'on the model branch', 'package of `3bd0dff`',
                 '#### Second pass (branch `speed`)', '2 of 20 runs of a first try'):
        assert DEVELOPMENT_LOG.search(text), text
    for text in ('the allocator passes the wrench on', 'a low-pass filter', 'bypass',
                 'the issue tracker', 'when done, press Ctrl-C'):
        assert not DEVELOPMENT_LOG.search(text), text


def _pytest_in(tmpdir, *args):
    import os
    import subprocess
    import sys
    # a plain run: not a worker of this run's pytest-xdist, nor under colcon's options
    env = {k: v for k, v in os.environ.items() if not k.startswith(('PYTEST_', 'COLCON'))}
    env['TMPDIR'] = str(tmpdir)
    return subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                           *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)


def test_a_test_run_removes_its_log_folder_and_names_it_when_it_fails(tmp_path):
    """test/conftest.py's sauvim_test_logs_* folder: gone after a run that passed, kept and
    named after one that did not (here: no test selected, exit 5)."""
    passed = tmp_path / 'passed'
    passed.mkdir()
    this = 'test/package/test_shipped_files.py'
    result = _pytest_in(passed, f'{this}::test_the_machine_path_pattern')
    assert result.returncode == 0, result.stdout + result.stderr
    # pytest's own temporary root (pytest-of-<user>, its last three runs) is pytest's to keep
    assert [p for p in passed.iterdir() if not p.name.startswith('pytest-of-')] == []
    failed = tmp_path / 'failed'
    failed.mkdir()
    result = _pytest_in(failed, this, '-k', 'no_test_is_called_this')
    assert result.returncode == 5
    [kept] = failed.iterdir()
    assert kept.name.startswith('sauvim_test_logs_')
    assert f'ROS and node logs of this run: {kept}' in result.stdout


ISSUE_TALK = re.compile(r'\bissue \d+|done[- ]when|what was touched', re.IGNORECASE)


@pytest.mark.parametrize('path', [p for p in shipped_files() if p.suffix != '.md'],
                         ids=lambda p: p.relative_to(ROOT).as_posix())
def test_sources_and_configs_say_what_they_do_not_which_issue_asked(path):
    hits = [f'line {n}: {line.strip()}' for n, line in
            enumerate(path.read_text(errors='replace').splitlines(), 1)
            if ISSUE_TALK.search(line)]
    assert not hits, f'{path.name}: ' + '; '.join(hits)
