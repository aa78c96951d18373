"""The gyro's pitch path on suspensions the estimator does not model: prints
docs/validation.md's table (final mass error per body and ``pitch_source``).

    .venv/bin/python scripts/pitch_suspensions.py [--set NAME=VALUE ...]

The bodies are ``test/outside_pitch.py``'s ``CASES``; each runs a
MassEstimator from 800 kg with ``pitch_source`` gyro, velocity and none.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))

from outside_pitch import CASES, final_error  # noqa: E402
from reckf_ros.offline.protocol import parse_sets  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--set', dest='sets', action='append', default=[], metavar='NAME=VALUE')
    args = ap.parse_args(argv)
    sets = parse_sets(args.sets)
    print('| body | gyro | velocity | none |')
    print('|---|---|---|---|')
    for label, body in CASES:
        row = [100.0 * final_error(body, pitch_source=src, **sets)[0]
               for src in ('gyro', 'velocity', 'none')]
        print(f'| {label} | ' + ' | '.join(f'{x:+.2f} %' for x in row) + ' |', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
