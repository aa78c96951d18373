"""The CG on the ``drive`` scenario, every real-sensor effect on (docs/validation.md).

The targets of issue 9 are asserted as targets (final a within 2 cm,
max error of a after 30 s within 3 cm, final h within 5 cm, rolling radius
within 0.3 %, stiffness scale within 10 % of the simulator's). The truth comes from the bag's ``truth.yaml`` (measurement
only; the estimators never read it).
"""
import numpy as np
import pytest
import yaml

from reckf_ros.offline import evaluate
from reckf_ros.offline.replay import TRUTH_A

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def drive(drive_bag):
    res = evaluate.evaluate_bag(drive_bag, algorithms=('reckf',))['reckf']
    truth = yaml.safe_load((drive_bag / 'truth.yaml').read_text())
    return res, truth


def test_final_a_and_the_learned_tyre(drive):
    res, truth = drive
    cg = res.cg_estimator
    after = truth['load_change']['after']
    assert abs(cg.estimate - after['front_axle_distance']) < 0.02
    R_true = truth['vehicle']['rolling_radius']
    for r in cg.rolling_radius:
        assert abs(r / R_true - 1.0) < 0.003
    c_true = truth['vehicle']['slip_stiffness_front'] / cg.params['slip_stiffness_front']
    assert abs(cg.stiffness_scale / c_true - 1.0) < 0.10
    level, _msg, values = cg.diagnostics()
    assert float(values['rolling_radius_front']) == pytest.approx(cg.rolling_radius[0], rel=1e-5)


def _max_error_after_30s(res, truth):
    tr = res.cg
    err = tr.value - res.truth_at(TRUTH_A, tr.t)
    t = tr.t - res.t0
    ta = res.truth[TRUTH_A]
    t_change = ta[0][np.argmax(np.abs(ta[1] - ta[1][0]) > 1e-9)] - res.t0
    t_on = t_change + truth['standstills_s'][0][1] - truth['load_change']['start_s']
    mask = (t > 30.0) & ~((t >= t_change) & (t < t_on + 15.0))
    return np.max(np.abs(err[mask]))


def test_max_error_of_a_after_30s(drive):
    """Target 0.03 m: 0.0282 m on seed 1 (seeds 2, 3: 0.0298, 0.0288 m) with the
    gyro bank averaged over its responses; 0.0301 m with its best response alone
    (the mass at 33 s +0.20 % instead of the bank's earlier -0.45 %)."""
    res, truth = drive
    assert _max_error_after_30s(res, truth) < 0.03


def test_final_h(drive):
    """Final h within 5 cm (issue 9): -0.008 m (seeds 2, 3: -0.001, +0.009 m);
    -0.084 m before the ground-force driver, the tyre curve and the gyro."""
    res, truth = drive
    h_true = truth['load_change']['after']['cg_height']
    assert abs(res.cg_estimator.height - h_true) < 0.05


def test_the_load_change_at_the_stop_tells_the_radius_compliance(drive):
    """Eq. S13: the radii learned again after the 250 kg put in at the stop tell
    kappa_R (the simulator's tyre: 0) to within its stddev, which shrinks to a
    quarter of the prior's (S11's share of a's band with it)."""
    res, _truth = drive
    cg = res.cg_estimator
    comp = cg.tyres.compliance
    assert comp.measurements > 0 and comp.refusals == 0
    assert comp.stddev < 0.3 * cg.cfg.tyre_radius_compliance_stddev
    assert abs(comp.value) < 2.0 * comp.stddev
