"""RECKF's variance factor (Eq. S3): with a noise heavier than the filter is
told, the published stddev widens by the noise scale the innovations show (the
mass and the CG); the estimate stays what it was, and the CKF publishes its
filter's own variance."""
import numpy as np
import pytest

from cg_drive import MIXED, PROTOCOL, drive as cg_drive, run as cg_run
from mass_drive import drive, trace
from reckf_ros.estimators import CGEstimator, MassEstimator
from synthetic import segments

NOISE = 0.5          # m/s^2 on the accelerometer, where 0.10 is told


def _force(t):
    return (2500.0, 0.0, 1500.0, 0.0)[int(t // 4) % 4]


def _run(noise, **params):
    """(t, mass, true mass, published stddev, estimator) of a 24 s drive."""
    est = MassEstimator({'initial_mass': 800.0, **params})
    return (*trace(est, drive(_force, 24.0, seed=5, v0=10.0, accel_noise=noise)), est)


def _coverage(t, m, truth, sd):
    late = t > 5.0
    return np.mean(np.abs(m[late] - truth[late]) < 2.0 * sd[late])


def test_a_noise_five_times_the_told_one_widens_the_band_not_the_estimate():
    t, m, truth, sd, est = _run(NOISE)
    _, m1, _, sd1, est1 = _run(NOISE, variance_factor_cap=1.0)
    assert np.array_equal(m, m1)
    factor = float(est.diagnostics()[2]['variance_factor'])
    assert 10.0 < factor < 50.0               # ~ (0.5 / 0.1)^2 = 25 at the end
    assert est1.diagnostics()[2]['variance_factor'] == '1'
    # the factor scales the filter's variance, not the pitch gain's share (Eq. S7,
    # a bias: the same in both runs)
    share = float(est.diagnostics()[2]['pitch_gain_share'])
    assert share == float(est1.diagnostics()[2]['pitch_gain_share'])
    assert sd[-1] ** 2 - share ** 2 > 9.0 * (sd1[-1] ** 2 - share ** 2)
    assert _coverage(t, m, truth, sd) > 0.5
    assert abs(m[-1] - truth[-1]) < 2.0 * sd[-1]


def test_the_noise_as_told_leaves_the_band_nearly_the_filters_own():
    _, m, _, sd, est = _run(0.1)
    _, _, _, sd1, _ = _run(0.1, variance_factor_cap=1.0)
    assert float(est.diagnostics()[2]['variance_factor']) < 1.5
    assert sd[-1] < 1.25 * sd1[-1]


def test_the_ckf_publishes_its_filters_own_variance():
    _, m, _, sd, est = _run(NOISE, algorithm='ckf')
    _, m1, _, sd1, _ = _run(NOISE, algorithm='ckf', variance_factor_cap=1.0)
    assert np.array_equal(sd, sd1) and np.array_equal(m, m1)
    assert est.diagnostics()[2]['variance_factor'] == '1'


def _cg_run(**params):
    force, seconds = segments(*MIXED)
    est = CGEstimator({**PROTOCOL, **params})
    cg_run(est, list(cg_drive(force, seconds, accel_noise=0.5)))
    return est


def test_the_cg_band_widens_by_its_own_noise_scale():
    """The CG's two-row NIS against chi-square(2)'s median: an accelerometer ten
    times noisier than in the CG tests (the load transfer's a_x) widens a's
    published stddev, not its value."""
    est, est1 = _cg_run(), _cg_run(variance_factor_cap=1.0)
    assert est.estimate == est1.estimate
    factor = float(est.diagnostics()[2]['variance_factor'])
    assert factor > 1.5
    # the stiffness scale's and the radius compliance's shares (Eq. S6, S11) are
    # biases, not scaled by the noise
    def biases(e):
        return (e.consider.scale[0] ** 2
                + (e.consider.radius[0] * e.tyres.compliance.stddev) ** 2)
    assert est.consider.radius[0] != 0.0
    assert est.stddev ** 2 - biases(est) == pytest.approx(
        factor * (est1.stddev ** 2 - biases(est1)), rel=2e-3)


def test_a_model_error_the_state_does_not_hold_widens_the_band_by_the_batch_means():
    """Eq. S4: a drag coefficient told twice the true one is a speed-dependent
    force error the offset follows only in part. One update's NIS stays at its
    chi-square median (the per-update factor ~1), but the innovations stay on one
    side for seconds; their batch means' NIS widens the band. (A road-aligned IMU,
    said so: the pitch gain's share, Eq. S7, would cover this error too.)"""
    def run(batch):
        est = MassEstimator({'initial_mass': 800.0, 'drag_coefficient': 0.6,
                             'variance_factor_batch': batch, 'pitch_source': 'none'})
        return (*trace(est, drive(_force, 40.0, seed=5, v0=10.0)), est)

    t, m, truth, sd, est = run(100)
    _, m0, _, sd0, est0 = run(0)
    assert np.array_equal(m, m0)
    assert float(est0.diagnostics()[2]['variance_factor']) < 1.5
    assert float(est.diagnostics()[2]['variance_factor']) > 5.0
    assert _coverage(t, m, truth, sd) > 0.45 > 0.3 > _coverage(t, m0, truth, sd0)
    assert abs(m[-1] - truth[-1]) < 2.0 * sd[-1]
    assert abs(m0[-1] - truth[-1]) > 2.0 * sd0[-1]


def test_white_noise_below_the_told_one_leaves_the_batch_factor_at_one():
    est = MassEstimator({'initial_mass': 800.0})
    trace(est, drive(_force, 40.0, seed=5, v0=10.0, accel_noise=0.05))
    assert est.diagnostics()[2]['variance_factor'] == '1'


def test_the_cg_band_widens_by_its_batch_means():
    """The CG's loads from slips carry errors that persist (the tyre learning,
    the speed observer): on the mixed drive its per-update NIS is below chi-square's
    median, but its batch means are not; the band widens, the estimate stays."""
    def run(**params):
        force, seconds = segments(*MIXED)
        est = CGEstimator({**PROTOCOL, **params})
        cg_run(est, list(cg_drive(force, seconds)))
        return est

    est, est0 = run(), run(variance_factor_batch=0)
    assert est.estimate == est0.estimate and est.height == est0.height
    assert est0.diagnostics()[2]['variance_factor'] == '1'
    factor = float(est.diagnostics()[2]['variance_factor'])
    assert factor > 1.5
    T, T0 = est.consider.scale[1], est0.consider.scale[1]     # Eq. S6, not scaled
    assert est.height_stddev ** 2 - T * T == pytest.approx(
        factor * (est0.height_stddev ** 2 - T0 * T0), rel=2e-3)
