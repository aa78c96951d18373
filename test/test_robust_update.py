"""RECKF's robust update in the estimators: Eq. (27) in the measured directions, Huber's weight."""
import math

import numpy as np
import pytest

from reckf_ros.estimators import MassEstimator
from reckf_ros.filters import LinearKF
from synthetic import drive


def _pair(**robust):
    x0, P0 = [1.0, 0.0], [[0.1, 0.0], [0.0, 0.01]]
    R = [[0.01]]
    ckf = LinearKF(x0, P0, None, R)
    reckf = LinearKF(x0, P0, None, R, **robust)
    return ckf, reckf


def test_eq27_acts_along_the_measured_direction_of_a_one_row_measurement():
    """m = 1 < n = 2: the paper's r^-2 I has no room under the cap (the information
    is 0 across H); projected onto H's row space it removes up to cap of it there,
    and leaves the unmeasured direction as the CKF has it."""
    ckf, reckf = _pair(r=0.2, inflation_cap=0.5)
    H = [[2.5, 1.0]]
    for f in (ckf, reckf):
        f.update([2.6], H=H)
    h = np.array(H[0]) / np.linalg.norm(H[0])
    across = np.array([-h[1], h[0]])
    info_ckf, info_reckf = np.linalg.inv(ckf.P), np.linalg.inv(reckf.P)
    assert h @ info_reckf @ h < h @ info_ckf @ h                  # it acts along H
    assert across @ info_reckf @ across == pytest.approx(across @ info_ckf @ across)
    gained = h @ info_ckf @ h - h @ np.linalg.inv(np.array([[0.1, 0.0], [0.0, 0.01]])) @ h
    assert h @ info_ckf @ h - h @ info_reckf @ h <= 0.5 * gained + 1e-9   # the cap
    assert reckf.robust_capped == 0 or reckf.robust_capped == 1


def test_huber_weight_bounds_an_outlier_and_leaves_inliers():
    ckf, reckf = _pair(r=math.inf, inflation_cap=0.5)
    reckf.huber_k = 2.0
    H = [[2.5, 1.0]]
    for f in (ckf, reckf):
        f.update([2.5 + 0.05], H=H)                              # an inlier: the same step
    np.testing.assert_allclose(reckf.x, ckf.x, rtol=1e-12)
    step_ckf = ckf.x.copy()
    ckf.update([2.5 * step_ckf[0] + step_ckf[1] + 10.0], H=H)    # a 10 sigma outlier
    reckf.update([2.5 * step_ckf[0] + step_ckf[1] + 10.0], H=H)
    assert np.linalg.norm(reckf.x - step_ckf) < 0.5 * np.linalg.norm(ckf.x - step_ckf)
    assert reckf.downweighted == 1


def _mass_trace(**params):
    est = MassEstimator(dict(initial_mass=800.0, **params))
    out = []
    rng = np.random.default_rng(7)
    for t, torques, omegas, v, a_x, _ in drive(force=2000.0, seconds=4.0, seed=5,
                                                accel_noise=0.3):
        est.add_wheel_torque(t, torques)
        est.add_wheel_speed(t, omegas)
        est.add_velocity(t, v)
        heavy = rng.standard_t(2.0) * 1.0 if rng.random() < 0.05 else 0.0
        out.append(est.add_imu(t, a_x + heavy).value)
    return est, np.array(out)


def test_reckf_and_robust_bound_act_in_the_mass_estimator():
    """The robust update is not the CKF's (as it was before: equal to 1e-12)."""
    _, ckf = _mass_trace(algorithm='ckf')
    _, reckf = _mass_trace(algorithm='reckf')
    _, loose = _mass_trace(algorithm='reckf', robust_bound=math.inf, robust_huber_k=math.inf)
    assert np.max(np.abs(reckf - ckf)) > 1.0
    assert np.max(np.abs(loose - ckf)) < 1e-6 * 1270.0
    assert np.max(np.abs(reckf - _mass_trace(algorithm='reckf', robust_bound=20.0)[1])) > 1.0


def _noisy_start(seed, **params):
    """4 s from 800 kg with the accelerometer 5 x noisier than told (0.5 against 0.1)."""
    est = MassEstimator(dict(initial_mass=800.0, **params))
    out = []
    for t, torques, omegas, v, a_x, _ in drive(force=2000.0, seconds=4.0, seed=seed,
                                                accel_noise=0.5):
        est.add_wheel_torque(t, torques)
        est.add_wheel_speed(t, omegas)
        est.add_velocity(t, v)
        out.append(est.add_imu(t, a_x).value)
    out = np.array(out)
    out = out[np.isfinite(out)]
    return est, math.sqrt(np.mean((out - 1270.0) ** 2))


def test_recent_noise_scale_sees_a_noise_heavier_than_told_at_once():
    """Eq. S9: with the slow NIS tracker alone (noise_scale_jump .inf) the gate
    refuses ~30 updates of a 5 x noisier accelerometer while the tracker rises, and
    Huber's weight takes a quarter of all updates for outliers; with the recent
    window's spread the gate refuses a few and Huber weighs down under a tenth
    (the Gaussian share beyond 2 sigma is 4.6 %), and the mass from its 800 kg start
    is closer."""
    fast_rmse = slow_rmse = 0.0
    for seed in (1, 2, 3, 5):
        fast, rmse = _noisy_start(seed)
        slow, rmse_slow = _noisy_start(seed, noise_scale_jump=math.inf)
        fast_rmse, slow_rmse = fast_rmse + rmse, slow_rmse + rmse_slow
        assert fast._rejected['innovation_gate'] <= 5 < 25 <= slow._rejected['innovation_gate']
        assert fast.filter.downweighted < 0.1 * fast.updates
        assert slow.filter.downweighted > 0.2 * slow.updates
    assert fast_rmse < 0.85 * slow_rmse
