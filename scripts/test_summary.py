"""Print the closing line of a colcon test run from its JUnit XML, with why tests were skipped
(and fail on failures).

    python scripts/test_summary.py [BUILD_BASE]     # BUILD_BASE/sauvim_thrusters/pytest.xml
"""

import sys
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path


def summary(xml: Path) -> tuple[str, bool]:
    """The closing line and whether the run passed (tests ran, none failed)."""
    root = ET.parse(xml).getroot()
    suite = root if root.tag == 'testsuite' else root.find('testsuite')
    tests, failures, errors, skipped = (int(suite.get(k, 0)) for k in
                                        ('tests', 'failures', 'errors', 'skipped'))
    passed = tests - failures - errors - skipped
    reasons = Counter(case.find('skipped').get('message', '').removeprefix('Skipped: ')
                      or 'no reason given'
                      for case in suite.iter('testcase') if case.find('skipped') is not None)
    why = '; '.join(f'{n} because {reason}' for reason, n in reasons.most_common())
    line = (f'colcon: {passed} passed, {failures + errors} failed, {skipped} skipped'
            + (f' ({why})' if why else ''))
    return line, tests > 0 and failures + errors == 0


def main() -> int:
    if '-h' in sys.argv or '--help' in sys.argv:
        print('usage: test_summary.py [-h] [BUILD_BASE]\n\n' + __doc__.strip()
              + "\n\nBUILD_BASE: colcon's build base (default: build).")
        return 0
    build_base = Path(sys.argv[1] if len(sys.argv) > 1 else 'build')
    xml = build_base / 'sauvim_thrusters' / 'pytest.xml'
    if not xml.exists():
        print(f'{xml} is missing: colcon test ran no pytest suite')
        return 1
    line, passed = summary(xml)
    print(line)
    return 0 if passed else 1


if __name__ == '__main__':
    sys.exit(main())
