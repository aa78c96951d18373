"""Scores the CG estimate on a drive bag against the issue-9 targets; prints one line.

    .venv/bin/python scripts/cg_drive.py BAG [BAG ...] [--set NAME=VALUE ...] [--json]

Runs ``evaluate``'s replay (RECKF, the evaluation protocol) and reports the
final error of a after the load change, the largest |a error| after the
first 30 s outside the 15 s after the load change (as test/test_cg_drive.py),
the final error of h, the learned rolling radii and slip-stiffness scale
relative to the simulator's (the bag's truth.yaml: measurement only).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from reckf_ros.offline.evaluate import evaluate_bag
from reckf_ros.offline.protocol import parse_sets
from reckf_ros.offline.replay import TRUTH_A


def max_error_after_30s(res, truth) -> float:
    tr = res.cg
    err = tr.value - res.truth_at(TRUTH_A, tr.t)
    t = tr.t - res.t0
    ta = res.truth[TRUTH_A]
    moved = np.abs(ta[1] - ta[1][0]) > 1e-9
    mask = t > 30.0
    if moved.any() and 'load_change' in truth:
        t_change = ta[0][np.argmax(moved)] - res.t0
        t_on = t_change + truth['standstills_s'][0][1] - truth['load_change']['start_s']
        mask &= ~((t >= t_change) & (t < t_on + 15.0))
    return float(np.max(np.abs(err[mask])))


def score(bag, sets=None, algorithm='reckf') -> dict:
    bag = Path(bag)
    res = evaluate_bag(bag, algorithms=(algorithm,), sets=sets)[algorithm]
    truth = yaml.safe_load((bag / 'truth.yaml').read_text())
    cg = res.cg_estimator
    final = truth.get('load_change', {}).get('after') or truth['vehicle']
    R_true = truth['vehicle']['rolling_radius']
    c_true = truth['vehicle']['slip_stiffness_front'] / cg.params['slip_stiffness_front']
    return {
        'final_a_m': cg.estimate - final['front_axle_distance'],
        'max_a_after_30s_m': max_error_after_30s(res, truth),
        'final_h_m': cg.height - final['cg_height'],
        'height_m': cg.height,
        'height_stddev_m': cg.height_stddev,
        'radius_pct': [100.0 * (r / R_true - 1.0) for r in cg.rolling_radius],
        'stiffness_pct': 100.0 * (cg.stiffness_scale / c_true - 1.0),
        'friction': cg.friction.friction,
        'friction_updates': cg.friction.updates,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('bags', nargs='+')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--algorithm', default='reckf')
    ap.add_argument('--json', action='store_true')
    a = ap.parse_args(argv)
    sets = parse_sets(a.set)
    for bag in a.bags:
        s = score(bag, sets, a.algorithm)
        if a.json:
            print(json.dumps({'bag': bag, **s}))
            continue
        print(f"{bag} {' '.join(a.set)}: final a {s['final_a_m']:+.4f} m, max a after 30 s "
              f"{s['max_a_after_30s_m']:.4f} m, final h {s['final_h_m']:+.4f} m "
              f"(h {s['height_m']:.4f} +- {s['height_stddev_m']:.4f}), radius "
              f"{s['radius_pct'][0]:+.3f} / {s['radius_pct'][1]:+.3f} %, "
              f"c {s['stiffness_pct']:+.2f} %, mu {s['friction']:.3f} "
              f"({s['friction_updates']} updates)", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
