"""Prints the README's parameter table from reckf_ros.parameters (the one source)."""
from reckf_ros import parameters as P


def table() -> str:
    rows = ['| name | node | default | unit | range | meaning |',
            '|---|---|---|---|---|---|']
    for p in P.PARAMS.values():
        nodes = 'both' if p.nodes == P.BOTH else p.nodes[0]
        rng = ''
        if p.low is not None or p.high is not None:
            lo = ('(' if p.low_open else '[') + f'{p.low:g}'
            rng = f'{lo}, {p.high:g}]'
        default = P._yaml_value(p.default)
        rows.append(f'| `{p.name}` | {nodes} | `{default}` | {p.unit} | {rng} | {p.description} |')
    return '\n'.join(rows)


if __name__ == '__main__':
    print(table())
