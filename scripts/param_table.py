"""The parameter table of docs/parameters.md, generated from the config schema (the one source
of truth).

    python scripts/param_table.py            # print it
    python scripts/param_table.py --update   # rewrite it in docs/parameters.md between the markers
"""

import argparse
from pathlib import Path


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
PAGE = Path(__file__).resolve().parents[1] / 'docs' / 'parameters.md'


def table() -> str:
    from sauvim_thrusters.vehicle.param_schema import (ESC_PARAMS, ESC_PLANT_PARAMS, GLOBAL_PARAMS,
                                                       NODE_ONLY_PARAMS, PLANT_PARAMS,
                                                       THRUSTER_PARAMS)
    lines = ['| name | type | default | units | range | runtime | description |',
             '|---|---|---|---|---|---|---|']
    for prefix, specs in (('', GLOBAL_PARAMS), ('thrusters.<name>.', THRUSTER_PARAMS),
                          ('thrusters.<name>.', ESC_PARAMS),
                          ('thrusters.<name>.sim.', PLANT_PARAMS),
                          ('thrusters.<name>.sim.', ESC_PLANT_PARAMS)):
        lines += ['| ' + ' | '.join(row) + ' |' for row in rows(prefix, specs)]
    # the parameters only one node declares (its name leads the description)
    for node, prefix, spec in NODE_ONLY_PARAMS:
        (row,) = rows(prefix, [spec])
        description = row[-1] if row[-1].startswith(node) else f'{node}: {row[-1]}'
        lines.append('| ' + ' | '.join(row[:-1] + (description,)) + ' |')
    return '\n'.join(lines)


def page_with_table(text: str) -> str:
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    return f'{head}{START}\n{table()}\n{END}{tail}'


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].replace('\n', ' '))
    parser.add_argument('--update', action='store_true',
                        help=f'rewrite the table in {PAGE.relative_to(PAGE.parents[1])}')
    if parser.parse_args().update:
        PAGE.write_text(page_with_table(PAGE.read_text()))
    else:
        print(table())


if __name__ == '__main__':
    main()
