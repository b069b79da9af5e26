"""The README's parameter table, generated from the config schema (the one source of truth).

    python scripts/param_table.py            # print it
    python scripts/param_table.py --update   # rewrite it in README.md between the markers
"""

import sys
from pathlib import Path

from sauvim_thrusters.config import GLOBAL_PARAMS, PLANT_PARAMS, THRUSTER_PARAMS


def _range(spec) -> str:
    if spec.choices:
        return ', '.join(spec.choices)
    lo = '' if spec.min is None else (f'> {spec.min:g}' if spec.exclusive_min
                                      else f'>= {spec.min:g}')
    hi = '' if spec.max is None else f'<= {spec.max:g}'
    return ', '.join(x for x in (lo, hi) if x)


def _default(spec) -> str:
    if spec.default is None:
        return 'required'
    if isinstance(spec.default, list):
        return '[' + ', '.join(str(v) for v in spec.default) + ']'
    return str(spec.default).lower() if isinstance(spec.default, bool) else str(spec.default)


def rows(prefix, specs):
    for s in specs:
        yield (f'`{prefix}{s.name}`', s.kind, _default(s), s.units, _range(s),
               'no' if s.read_only else 'yes', s.description)


START, END = '<!-- parameter table: start -->', '<!-- parameter table: end -->'
README = Path(__file__).resolve().parents[1] / 'README.md'


def table() -> str:
    lines = ['| name | type | default | units | range | runtime | description |',
             '|---|---|---|---|---|---|---|']
    for prefix, specs in (('', GLOBAL_PARAMS), ('thrusters.<name>.', THRUSTER_PARAMS),
                          ('thrusters.<name>.sim.', PLANT_PARAMS)):
        lines += ['| ' + ' | '.join(row) + ' |' for row in rows(prefix, specs)]
    return '\n'.join(lines)


def readme_with_table(text: str) -> str:
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    return f'{head}{START}\n{table()}\n{END}{tail}'


def main():
    if any(a in ('-h', '--help') for a in sys.argv[1:]):
        print('usage: param_table.py [-h] [--update]\n\n' + __doc__.strip())
        return
    if '--update' in sys.argv:
        README.write_text(readme_with_table(README.read_text()))
    else:
        print(table())


if __name__ == '__main__':
    main()
