"""Is the published stddev honest? Every scenario x seeds, the truth against +-2 sigma.

    .venv/bin/python scripts/consistency.py [--scenarios a,b,...] [--seeds 1-5]
        [--algorithm reckf|ckf|both] [--workers N] [--cache DIR] [--json FILE]
        [--set NAME=VALUE ...] [--with EFFECTS]

For each scenario and seed it simulates the bag once (kept in ``--cache``,
default ``$XDG_CACHE_HOME/reckf_ros/consistency``, keyed by the simulator's
source so a simulator change makes new bags), runs ``evaluate``'s replay
under the evaluation protocol and prints, for m, a and h: the share of
estimates after the 5 s warm-up whose truth lies within 2 sigma (an honest
sigma gives about 0.95), the final error in sigma, the final error, and the
final 2 sigma, and the stddev's RMS over the error's RMS after the warm-up
(``s/rms``: about 1 when the band is honest and tight). ``--with`` adds simulator effects to every scenario's own
(``simulate --with``: e.g. ``tyre_load,gyro_bias``, the model errors the
defaults leave out). The last lines count the runs that miss issue 16's targets
(coverage >= 0.90, |final error| <= 3 sigma, stddev <= 3 x RMS error).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from reckf_ros.offline import metrics
from reckf_ros.offline.evaluate import evaluate_bag
from reckf_ros.offline.protocol import parse_sets

COVERAGE_TARGET = 0.90       # issue 16: truth within 2 sigma at least 90 % of the time
SIGMA_TARGET = 3.0           # issue 16: every final |error| within 3 sigma
RATIO_TARGET = 3.0           # issue 16: no stddev more than 3 x its run's RMS error


def sim_key() -> str:
    """A hash of the simulator's sources and of the parameter table (which writes
    each bag's params.yaml): cached bags are remade when either changes."""
    import reckf_ros.sim as sim
    from reckf_ros import param_table, parameters, simulate
    h = hashlib.sha256()
    for path in sorted(Path(sim.__file__).parent.glob('*.py')):
        h.update(path.read_bytes())
    for module in (simulate, param_table, parameters):
        h.update(Path(module.__file__).read_bytes())
    return h.hexdigest()[:12]


def bag_for(cache: Path, scenario: str, seed: int, add: str = '') -> Path:
    """The cached bag of (scenario, seed, effects added), simulated on first use."""
    from reckf_ros import simulate
    extra = '-with-' + add.replace(',', '+') if add else ''
    out = cache / sim_key() / f'{scenario}{extra}-seed{seed}'
    if not (out / 'metadata.yaml').exists():
        tmp = out.with_name(out.name + f'.tmp{os.getpid()}')
        chosen = simulate.select_effects(simulate.get(scenario), add=add or None)
        simulate.generate(chosen, tmp, seed=seed)
        tmp.rename(out)
    return out


def run_one(job) -> dict:
    cache, scenario, seed, algorithms, sets, add = job
    bag = bag_for(Path(cache), scenario, seed, add)
    results = evaluate_bag(bag, algorithms=algorithms, sets=sets)
    rows = []
    for alg, res in results.items():
        s = metrics.summarize(res)
        row = dict(scenario=scenario, seed=seed, algorithm=alg)
        for which, trace, values, stddevs in (
                ('mass', res.mass, res.mass.value, res.mass.stddev),
                ('a', res.cg, res.cg.value, res.cg.stddev),
                ('h', res.cg, res.cg.height, res.cg.height_stddev)):
            cov_key, sigma_key, ratio_key = metrics.CONSISTENCY_KEYS[which]
            row[f'{which}_coverage'] = s.get(cov_key)
            row[f'{which}_final_sigma'] = s.get(sigma_key)
            row[f'{which}_sigma_over_rms'] = s.get(ratio_key)
            row[f'{which}_final_2sigma'] = float(2 * stddevs[-1]) if len(trace) else None
        row['mass_final_error'] = s['mass_final_error_kg']
        row['a_final_error'] = s['front_axle_distance_final_error_m']
        row['h_final_error'] = s.get('cg_height_final_error_m')
        rows.append(row)
    return rows


def _seeds(text: str) -> list[int]:
    if '-' in text:
        lo, hi = text.split('-')
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(',')]


def _f(x, fmt):
    return 'n/a' if x is None else format(x, fmt)


def main(argv=None) -> int:
    from reckf_ros.sim import SCENARIOS
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--scenarios', default=','.join(SCENARIOS))
    p.add_argument('--seeds', default='1-5')
    p.add_argument('--algorithm', choices=('reckf', 'ckf', 'both'), default='reckf')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    p.add_argument('--cache', default=os.path.join(
        os.environ.get('XDG_CACHE_HOME', os.path.expanduser('~/.cache')),
        'reckf_ros', 'consistency'))
    p.add_argument('--json', metavar='FILE')
    p.add_argument('--with', dest='with_', default='', metavar='EFFECTS',
                   help='simulator effects added to every scenario (simulate --with)')
    p.add_argument('--set', dest='sets', action='append', default=[], metavar='NAME=VALUE')
    args = p.parse_args(argv)
    algorithms = ('ckf', 'reckf') if args.algorithm == 'both' else (args.algorithm,)
    sets = parse_sets(args.sets)
    jobs = [(args.cache, sc, seed, algorithms, sets, args.with_)
            for sc in args.scenarios.split(',') for seed in _seeds(args.seeds)]
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        rows = [r for rs in pool.map(run_one, jobs) for r in rs]
    print(f'{"scenario":19s}{"seed":>5s} {"alg":6s}'
          f'{"m in2s":>7s}{"m/sig":>7s}{"m err kg":>10s}{"2s kg":>8s}{"s/rms":>6s}'
          f'{"a in2s":>7s}{"a/sig":>7s}{"a err m":>9s}{"2s m":>7s}{"s/rms":>6s}'
          f'{"h in2s":>7s}{"h/sig":>7s}{"h err m":>9s}{"2s m":>7s}{"s/rms":>6s}')
    for r in rows:
        print(f'{r["scenario"]:19s}{r["seed"]:5d} {r["algorithm"]:6s}'
              f'{_f(r["mass_coverage"], "7.2f")}{_f(r["mass_final_sigma"], "+7.1f")}'
              f'{_f(r["mass_final_error"], "+10.1f")}{_f(r["mass_final_2sigma"], "8.1f")}'
              f'{_f(r["mass_sigma_over_rms"], "6.1f")}'
              f'{_f(r["a_coverage"], "7.2f")}{_f(r["a_final_sigma"], "+7.1f")}'
              f'{_f(r["a_final_error"], "+9.3f")}{_f(r["a_final_2sigma"], "7.3f")}'
              f'{_f(r["a_sigma_over_rms"], "6.1f")}'
              f'{_f(r["h_coverage"], "7.2f")}{_f(r["h_final_sigma"], "+7.1f")}'
              f'{_f(r["h_final_error"], "+9.3f")}{_f(r["h_final_2sigma"], "7.3f")}'
              f'{_f(r["h_sigma_over_rms"], "6.1f")}')
    for which in ('mass', 'a', 'h'):
        cov = [r[f'{which}_coverage'] for r in rows if r[f'{which}_coverage'] is not None]
        sig = [r[f'{which}_final_sigma'] for r in rows if r[f'{which}_final_sigma'] is not None]
        ratio = [r[f'{which}_sigma_over_rms'] for r in rows
                 if r[f'{which}_sigma_over_rms'] is not None]
        print(f'{which}: coverage < {COVERAGE_TARGET:.2f} on {sum(c < COVERAGE_TARGET for c in cov)}'
              f' of {len(cov)} runs (min {_f(min(cov, default=None), ".2f")}); '
              f'|final| > {SIGMA_TARGET:g} sigma on {sum(abs(s) > SIGMA_TARGET for s in sig)}'
              f' of {len(sig)}; stddev > {RATIO_TARGET:g} x RMS error on '
              f'{sum(x > RATIO_TARGET for x in ratio)} of {len(ratio)}')
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
