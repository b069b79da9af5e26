"""Print the closing line of a colcon test run from its JUnit XML (and fail on failures)."""

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

if any(a in ('-h', '--help') for a in sys.argv[1:]):
    print('usage: test_summary.py [-h] [BUILD_BASE]\n\n' + __doc__
          + '\nBUILD_BASE: colcon\'s build base (default: build).')
    sys.exit(0)
build_base = Path(sys.argv[1] if len(sys.argv) > 1 else 'build')
xml = build_base / 'sauvim_thrusters' / 'pytest.xml'
if not xml.exists():
    print(f'{xml} is missing: colcon test ran no pytest suite')
    sys.exit(1)
root = ET.parse(xml).getroot()
suite = root if root.tag == 'testsuite' else root.find('testsuite')
tests, failures, errors, skipped = (int(suite.get(k, 0)) for k in
                                    ('tests', 'failures', 'errors', 'skipped'))
passed = tests - failures - errors - skipped
print(f'colcon: {passed} passed, {failures + errors} failed, {skipped} skipped')
sys.exit(1 if failures + errors or tests == 0 else 0)
