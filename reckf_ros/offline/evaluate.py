"""``evaluate BAG``: run the estimators offline over a bag and score them.

::

    evaluate BAG [--params FILE] [--algorithm reckf|ckf|both] [--json FILE]
                 [--plots DIR] [--set name=value ...] [--paper]

The messages go through :func:`reckf_ros.offline.replay.replay`, i.e. through the same
:class:`~reckf_ros.nodes.conversions.MessageFeeder` and estimator objects the nodes
run, so an offline result predicts the online one.

Evaluation protocol (the spec's, for every outside check alike):
``initial_mass`` = 800 kg and ``initial_front_axle_distance`` = wheelbase / 2,
whatever the params file says; everything else from the params file
(``BAG/params.yaml`` by default, sections ``mass_node`` and ``cg_node``);
then the ``--set`` overrides, which may name any estimator parameter of
:data:`reckf_ros.parameters.PARAMS` (an unknown name or a refused value is an
error, exit code 2). ``--set wheelbase=...`` moves the protocol's a0 with it
unless ``initial_front_axle_distance`` is also set.

Output: the paper's Tables 4/5 (RMSE of m and a, CKF and RECKF) beside the
paper's numbers when the bag directory is named after one of its tests
(``acceleration``, ``deceleration``), then final error and settle time. A bag
without ground truth (a real vehicle's log) is not an error: ``evaluate``
says so and prints the final estimates unscored (``--json`` then holds
``null`` scores and the ``cg_height_final_m``). ``estimate`` is the command
made for such logs.

``--paper`` also runs the paper's own filters on the same pass
(:mod:`reckf_ros.offline.paper`: x = [m] with h = (sum F - drag)/m - g f_roll,
x = [a], the embedded rule, the SVD square root, Eq. 27 as printed) and prints
the comparison paper-RECKF / paper-CKF / production RECKF / CKF; ``--json``
then also holds ``paper_reckf``, ``paper_ckf`` and ``paper_mode``. A changed
parameter that cannot act in the run (``cubature_rho`` in the production
estimators; without ``--paper`` it acts nowhere) is reported on stderr.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

from . import metrics
from . import paper as paper_mode
from .bag_io import bag_messages
from .protocol import EvaluateError, build_params, cli_parser, parse_sets
from .replay import TOPICS, Replay

#: the paper's RMSE (Tables 4 and 5): test -> algorithm -> (mass kg, a m)
PAPER_RMSE = {
    'acceleration': {'ckf': (111.20, 0.3691), 'reckf': (76.76, 0.3586)},
    'deceleration': {'ckf': (242.33, 0.5330), 'reckf': (224.44, 0.4663)},
}
PAPER_TABLE = {'acceleration': 'Table 4', 'deceleration': 'Table 5'}

ALGORITHM_CHOICES = {'reckf': ('reckf',), 'ckf': ('ckf',), 'both': ('ckf', 'reckf')}

# -------------------------------------------------------------------- bags

def _message_count(bag, topics: Iterable[str] = TOPICS) -> Optional[int]:
    from .bag_io import message_counts
    try:
        counts = message_counts(str(bag))
    except Exception:   # noqa: BLE001 - only the progress bar's total
        return None
    return sum(n for t, n in counts.items() if t in set(topics))


def paper_test(bag) -> Optional[str]:
    """The paper's test a bag reproduces, from its directory name, or None."""
    name = Path(os.path.normpath(str(bag))).name.lower()
    for test in PAPER_RMSE:
        if name == test or name.startswith(test + '_') or name.startswith(test + '-'):
            return test
    return None


# ------------------------------------------------------------------- run

def evaluate_bag(bag, params_file=None, algorithms: Sequence[str] = ('ckf', 'reckf'),
                 sets: Optional[Mapping[str, Any]] = None, record_inputs: bool = False,
                 progress: bool = False, warn=None, paper: bool = False) -> dict:
    """Replay ``bag`` (one pass, one estimator pair per algorithm); ``{algorithm: ReplayResult}``.

    With ``paper`` the paper-mode pairs run too, keyed ``paper_reckf`` /
    ``paper_ckf`` (:func:`reckf_ros.offline.paper.runs`).
    """
    bag = Path(bag)
    if not (bag / 'metadata.yaml').is_file():
        raise EvaluateError(f'{bag} is not a rosbag2 directory (no metadata.yaml)')
    params_file = Path(params_file) if params_file else bag / 'params.yaml'
    if not params_file.is_file():
        raise EvaluateError(f'params file {params_file} not found (use --params FILE)')
    mass_params, cg_params = build_params(params_file, sets, warn=warn)
    total = _message_count(bag) if progress else None
    runs = {a: Replay(mass_params, cg_params, a, record_inputs=record_inputs)
            for a in algorithms}
    if paper:
        runs.update({key: Replay(mass_params, cg_params, a, estimators=paper_mode.ESTIMATORS)
                     for key, a in paper_mode.runs(algorithms).items()})
    feeds = [r.feed for r in runs.values()]
    messages = bag_messages(bag)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(messages, total=total, desc=f'{bag.name} {"+".join(runs)}',
                   unit='msg', file=sys.stderr, leave=False)
        messages = bar
    try:
        for topic, t_ns, msg in messages:      # one pass over the bag for all filters
            for feed in feeds:
                feed(topic, t_ns, msg)
    finally:
        if bar is not None:
            bar.close()
    results = {a: r.finish() for a, r in runs.items()}
    return results


def missing_truth(results: Mapping) -> list[str]:
    """The ground-truth topics (of the mass and a) the bag does not have."""
    from .replay import TRUTH_A, TRUTH_MASS
    res = next(iter(results.values()))
    return [t for t in (TRUTH_MASS, TRUTH_A) if res.truth[t][0].size == 0]


def to_json(bag, scores: Mapping[str, Mapping[str, Any]],
            paper_setting: Optional[Mapping[str, Any]] = None) -> dict:
    """The spec's structure: ``{"bag": ..., "results": {alg: {keys}}}``.

    :data:`metrics.KEYS` always; the CG height's RMSE and final error when
    the bag has ``ground_truth/cg_height``; the consistency of each estimate
    the bag has the truth of (:data:`metrics.CONSISTENCY_KEYS`). The
    paper-mode runs (``--paper``) come after the spec's, with the same keys,
    and ``paper_setting`` as ``paper_mode``.
    """
    order = [a for a in ('reckf', 'ckf', *paper_mode.PAPER_RUNS) if a in scores]
    keys = metrics.KEYS + metrics.HEIGHT_KEYS + tuple(
        k for keys in metrics.CONSISTENCY_KEYS.values() for k in keys)
    out = {'bag': str(bag),
           'results': {a: {k: scores[a][k] for k in keys if k in scores[a]} for a in order}}
    if paper_setting is not None:
        out['paper_mode'] = dict(paper_setting)
    return out


def format_unscored(bag, results: Mapping, missing: Sequence[str]) -> str:
    """The final estimates of each filter, for a bag without ground truth."""
    lines = [f'{bag}: no ground truth ({", ".join(missing)}): the estimates, unscored']
    for a in [a for a in ('ckf', 'reckf') if a in results]:
        r = results[a]
        m, c = r.mass, r.cg
        mass = (f'{m.value[-1]:.2f} ± {m.stddev[-1]:.2f} kg' if len(m) else 'none')
        front = (f'{c.value[-1]:.4f} ± {c.stddev[-1]:.4f} m' if len(c) else 'none')
        height = f'{c.height[-1]:.4f} m' if len(c) else 'none'
        lines.append(f'{a.upper()}: final mass {mass}, a {front}, h {height}; '
                     f'{r.imu_samples} IMU samples; updates accepted: mass '
                     f'{r.mass_estimator.updates}, a {r.cg_estimator.updates}; '
                     f'inputs refused: {r.input_errors}')
    return '\n'.join(lines)


def _fmt(value, digits: int, signed: bool = False, none: str = 'never') -> str:
    if value is None:
        return none
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return f'{value:+.{digits}f}' if signed else f'{value:.{digits}f}'


def format_table(bag, scores: Mapping[str, Mapping[str, Any]], results=None) -> str:
    """The paper's Table 4/5 (RMSE) beside its numbers, then final error and settle time."""
    test = paper_test(bag)
    algs = [a for a in ('ckf', 'reckf') if a in scores]
    head = [a.upper() for a in algs]
    lines = []
    title = f'RMSE over the whole run, {bag}'
    if test:
        title += f' (the paper\'s {test} test, {PAPER_TABLE[test]})'
    lines.append(title)
    cols = ['Symbol'] + head + ([f'paper {h}' for h in head] if test else [])
    widths = [16] + [12] * (len(cols) - 1)

    def row(cells):
        return ''.join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                       for i, (c, w) in enumerate(zip(cells, widths)))

    lines.append(row(cols))
    for label, key, digits, idx in (('m [kg]', 'mass_rmse_kg', 2, 0),
                                    ('a [m]', 'front_axle_distance_rmse_m', 4, 1)):
        cells = [label] + [_fmt(scores[a][key], digits, none='n/a') for a in algs]
        if test:
            cells += [f'{PAPER_RMSE[test][a][idx]:.{digits}f}' for a in algs]
        lines.append(row(cells))
    lines.append('')
    lines.append('Final error (estimate - truth) and settle time (from the bag\'s first '
                 'message; band 2 % of m, 0.05 m of a)')
    lines.append(row(['Symbol'] + head))
    for label, key, digits, signed in (
            ('m final [kg]', 'mass_final_error_kg', 2, True),
            ('a final [m]', 'front_axle_distance_final_error_m', 4, True),
            ('m settle [s]', 'mass_settle_time_s', 3, False),
            ('a settle [s]', 'front_axle_distance_settle_time_s', 3, False)):
        lines.append(row([label] + [_fmt(scores[a][key], digits, signed,
                                         none='n/a' if 'final' in key else 'never')
                                    for a in algs]))
    lines.append('')
    lines.append(f'Consistency after {metrics.CONSISTENCY_WARMUP_S:g} s: share of estimates '
                 'with the truth within 2 sigma (honest: about 0.95), final error in sigma, '
                 'RMS stddev over RMS error (honest and tight: about 1)')
    lines.append(row(['Symbol'] + head))
    for label, which in (('m', 'mass'), ('a', 'a'), ('h', 'h')):
        cov_key, sigma_key, ratio_key = metrics.CONSISTENCY_KEYS[which]
        if any(cov_key in scores[a] for a in algs):
            lines.append(row([f'{label} in 2 sigma'] + [_fmt(scores[a].get(cov_key), 3, none='n/a')
                                                      for a in algs]))
            lines.append(row([f'{label} final [sigma]'] + [_fmt(scores[a].get(sigma_key), 2, True,
                                                                none='n/a') for a in algs]))
            lines.append(row([f'{label} sigma / RMS'] + [_fmt(scores[a].get(ratio_key), 2,
                                                              none='n/a') for a in algs]))
    if results:
        lines.append('')
        for a in algs:
            r = results[a]
            lines.append(f'{a.upper()}: {r.imu_samples} IMU samples; updates accepted: '
                         f'mass {r.mass_estimator.updates}, a {r.cg_estimator.updates}; '
                         f'inputs refused: {r.input_errors}')
            if r.exceptions:
                node, kind, err = r.exceptions[0]
                lines.append(f'  WARNING: {len(r.exceptions)} estimator exceptions (as a node '
                             f'would log them, no output for those samples); first: '
                             f'{node} {kind}: {err}')
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = cli_parser('evaluate',
                   'Run the mass and CG estimators offline over a rosbag2 directory and score '
                   'them against its ground truth (RMSE, final error, settle time), under the '
                   'evaluation protocol: initial_mass = 800 kg, '
                   'initial_front_axle_distance = wheelbase / 2.',
                   'ROS 2 params file with mass_node/cg_node sections (default: BAG/params.yaml)')
    p.add_argument('bag', help='rosbag2 directory (metadata.yaml inside)')
    p.add_argument('--algorithm', choices=tuple(ALGORITHM_CHOICES), default='both',
                   help='which filter to run (default: both)')
    p.add_argument('--json', metavar='FILE', help='write the metrics as JSON to FILE')
    p.add_argument('--plots', metavar='DIR', help='write the figures (PNG) to DIR')
    p.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                   dest='sets', help='override an estimator parameter (repeatable), '
                                     'e.g. --set accel_noise_stddev=0.5')
    p.add_argument('--paper', action='store_true',
                   help="also run the paper's filters as printed (x = [m], nonlinear h, "
                        "embedded rule, SVD square root, Eq. 27) beside the production "
                        "estimators and print the paper's comparison")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)

    def warn(text):
        print(f'evaluate: warning: {text}', file=sys.stderr)

    algorithms = ALGORITHM_CHOICES[args.algorithm]
    try:
        sets = parse_sets(args.sets)
        results = evaluate_bag(args.bag, args.params, algorithms,
                               sets, record_inputs=bool(args.plots),
                               progress=sys.stderr.isatty(), warn=warn, paper=args.paper)
    except EvaluateError as err:
        parser.error(str(err))          # exit code 2
    first = results[algorithms[0]]
    mass_params, cg_params = first.mass_estimator.params, first.cg_estimator.params
    for note in paper_mode.knob_notes(mass_params, cg_params, args.paper, algorithms):
        warn(note)
    setting = paper_mode.settings(mass_params, cg_params) if args.paper else None
    scores = {a: metrics.summarize(r) for a, r in results.items()}
    missing = missing_truth(results)
    if len(missing) == 2:
        print(format_unscored(args.bag, results, missing))
    else:
        print(format_table(args.bag, scores, results))
        if missing:
            print(f'no ground truth on {", ".join(missing)}: not scored (n/a)')
    h_final = ', '.join(f'{a.upper()} {s["cg_height_final_m"]:.4f} m' for a, s in scores.items()
                        if a in algorithms and s['cg_height_final_m'] is not None)
    if h_final:
        h_rmse = ', '.join(f'{a.upper()} {s["cg_height_rmse_m"]:.4f} m'
                           for a, s in scores.items()
                           if a in algorithms and s.get('cg_height_rmse_m') is not None)
        print(f'CG height, final: {h_final}' + (f'; RMSE: {h_rmse}' if h_rmse else ''))
    if args.paper and len(missing) < 2:
        print()
        print(paper_mode.format_comparison(args.bag, scores, results, setting,
                                           PAPER_RMSE.get(paper_test(args.bag))))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(to_json(args.bag, scores, setting), fh, indent=2)
            fh.write('\n')
    if args.plots:
        from .plots import write_figures
        paths = write_figures(results, args.plots, name=Path(os.path.normpath(args.bag)).name)
        print(f'figures: {", ".join(str(p) for p in paths)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
