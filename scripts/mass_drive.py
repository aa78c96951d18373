"""Scores the mass estimate on a drive bag against the issue-8 targets; prints one line.

    .venv/bin/python scripts/mass_drive.py BAG [--set NAME=VALUE ...] [--json]

Runs ``evaluate``'s replay (RECKF, the evaluation protocol: 800 kg start) and
reports: final error (%), the largest |error| (%) after the first 20 s and
outside the 15 s after the load change, and the largest |error| (%) from
10 s after driving off the stop to 15 s after the load change (the window
the first one leaves out, so together they cover every estimate after the
first 20 s). The stop and drive-off come from the velocity topic, the load
change from ``ground_truth/mass``.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from reckf_ros.offline.evaluate import evaluate_bag
from reckf_ros.offline.protocol import parse_sets


def score(bag, sets=None, algorithm='reckf') -> dict:
    res = evaluate_bag(bag, algorithms=(algorithm,), sets={'initial_mass': 800.0, **(sets or {})},
                       record_inputs=True)[algorithm]
    tr = res.mass
    t = tr.t
    truth = res.truth_at('/ground_truth/mass', t)
    err = (tr.value - truth) / truth * 100.0
    tt, mm = res.truth['/ground_truth/mass']
    change = np.nonzero(np.diff(mm) != 0)[0]
    t_load = tt[change[0] + 1] if change.size else None
    vel = res.inputs['velocity']
    out = {'final_pct': float(err[-1]), 'rmse_kg': float(np.sqrt(np.mean((tr.value - truth) ** 2)))}
    keep = t >= t[0] + 20.0
    if t_load is not None:
        moving = np.abs(vel[:, 1]) >= 0.1
        after = (vel[:, 0] > t_load) & moving
        t_off = float(vel[np.argmax(after), 0]) if after.any() else None
        keep &= ~((t >= t_load) & (t < t_load + 15.0))
        out['drive_off_s'] = None if t_off is None else t_off - t[0]
        out['load_s'] = t_load - t[0]
        if t_off is not None:
            w = (t >= t_off + 10.0) & (t < t_load + 15.0)
            out['after_off_10s_max_pct'] = float(np.abs(err[w]).max()) if w.any() else None
            w = (t >= t_off) & (t < t_off + 10.0)
            j = np.nonzero(np.abs(err[w]) <= 2.0)[0]
            out['off_to_2pct_s'] = None
            if j.size:
                # the first time after which it stays within 2 %
                bad = np.nonzero(np.abs(err[t >= t_off]) > 2.0)[0]
                tt_off = t[t >= t_off]
                if not bad.size:
                    out['off_to_2pct_s'] = 0.0
                elif bad[-1] + 1 < tt_off.size:
                    out['off_to_2pct_s'] = float(tt_off[bad[-1] + 1] - t_off)
    out['steady_max_pct'] = float(np.abs(err[keep]).max())
    est = res.mass_estimator
    out['rejected'] = dict(est.rejected)
    out['pitch_gain'] = est.pitch_gain
    out['offset'] = est.offset
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('bag')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE')
    ap.add_argument('--algorithm', default='reckf')
    ap.add_argument('--json', action='store_true')
    a = ap.parse_args(argv)
    sets = parse_sets(a.set)
    s = score(a.bag, sets, a.algorithm)
    if a.json:
        print(json.dumps(s))
        return 0
    print(f"{a.bag} {' '.join(a.set)}: final {s['final_pct']:+.2f} %, after 20 s max "
          f"{s['steady_max_pct']:.2f} %, drive-off +10 s..load +15 s max "
          f"{s.get('after_off_10s_max_pct') or float('nan'):.2f} %, within 2 % "
          f"{s.get('off_to_2pct_s')} s after drive-off, rmse {s['rmse_kg']:.1f} kg, "
          f"kappa {s['pitch_gain']:.4f}, d {s['offset']:.4f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
