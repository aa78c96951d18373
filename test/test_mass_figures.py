"""The mass figures of docs/validation.md, pinned: a change that costs accuracy fails here.

Fixtures under the evaluation protocol (``evaluate BAG``: 800 kg start), RECKF;
and the ``drive`` scenario with every effect (scored by scripts/mass_drive.py).
Limits are the figures there plus a small margin (0.5 kg RMSE, 1 kg final),
so they track the measured values, not the issue's targets alone.
"""
from pathlib import Path

import numpy as np
import pytest

from reckf_ros.offline.evaluate import evaluate_bag

from load_file import module_from_file

TOP = Path(__file__).resolve().parents[1]

# docs/validation.md 'Mass on the scenarios': (RMSE kg, final error kg)
FIXTURES = {'acceleration': (44.2, -3.8), 'deceleration': (39.7, -2.7)}


@pytest.mark.parametrize('name', sorted(FIXTURES))
def test_fixture_mass_figures(name):
    res = evaluate_bag(TOP / 'bags' / name, algorithms=('reckf',))['reckf']
    truth = res.truth_at('/ground_truth/mass', res.mass.t)
    rmse = float(np.sqrt(np.mean((res.mass.value - truth) ** 2)))
    final = float(res.mass.value[-1] - truth[-1])
    readme_rmse, readme_final = FIXTURES[name]
    assert rmse <= readme_rmse + 0.5, rmse
    assert abs(final - readme_final) <= 1.0, final
    # the targets: final within 0.5 %, RMSE no worse than before (48.8 / 201.1 kg)
    assert abs(final) <= 0.005 * 1270.0
    assert rmse <= {'acceleration': 48.8, 'deceleration': 201.1}[name]


def _mass_drive():
    return module_from_file('mass_drive_score', TOP / 'scripts' / 'mass_drive.py')


def test_drive_all_effects_figures(drive_bag):
    s = _mass_drive().score(drive_bag)
    # docs/validation.md ('The mass on drive'): final -0.31 %, after 20 s (outside
    # load +15 s) at most 1.55 %, within 2 % 0.3 s after driving off; issue 8's
    # targets (1 %, 2 %, 10 s). With the stop's offset change read by the
    # accelerometer alone (Eq. S10 off) it was 2.04 % and 13.7 s.
    assert abs(s['final_pct']) <= 0.5
    assert s['steady_max_pct'] <= 1.6
    assert s['off_to_2pct_s'] is not None and s['off_to_2pct_s'] <= 1.0
    assert s['rejected'].get('innovation_gate', 0) > 0
