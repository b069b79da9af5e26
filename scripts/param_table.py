"""Print the README's parameter table from the config schema (the one source of truth)."""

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


def main():
    print('| name | type | default | units | range | runtime | description |')
    print('|---|---|---|---|---|---|---|')
    for prefix, specs in (('', GLOBAL_PARAMS), ('thrusters.<name>.', THRUSTER_PARAMS),
                          ('thrusters.<name>.sim.', PLANT_PARAMS)):
        for row in rows(prefix, specs):
            print('| ' + ' | '.join(row) + ' |')


if __name__ == '__main__':
    main()
