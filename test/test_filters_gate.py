"""The innovation gate, the NIS and the three counters of the filter core.

Contract (TEAM.md): ``gate=None`` (constructor and attribute) or a chi-square
threshold on NIS = y^T S^-1 y, S = P_zz (R included); ``update()`` returns
True when applied and False when refused (x, P untouched); ``y``, ``S``,
``nis`` hold the values of every update call; ``innovation_rejections``
counts refusals, ``robust_capped`` the updates where the inflation cap
clamped r^-2, ``robust_not_pd`` those whose Eq. (27) bracket was not PD.

Expectations are closed forms of a linear model (z = H x + v, where the
cubature moments are exact): zhat = H x-, S = H P- H^T + R.
"""
import math

import numpy as np
import pytest

from reckf_ros.filters import CKF, RECKF

CLASSES = {'ckf': CKF, 'reckf': RECKF}
SIZES = [(1, 1), (2, 1), (2, 2), (3, 2), (5, 1), (1, 2)]
SIZE_IDS = [f'n{n}m{m}' for n, m in SIZES]


def linear(n, m, seed):
    rng = np.random.default_rng(seed)
    A = np.eye(n) + 0.05 * rng.standard_normal((n, n))
    H = rng.standard_normal((m, n))
    C = rng.standard_normal((n, n))
    P0 = C @ C.T / n + 0.5 * np.eye(n)
    D = rng.standard_normal((m, m))
    R = D @ D.T / m + 0.2 * np.eye(m)
    return dict(A=A, H=H, x0=rng.uniform(-2, 2, n), P0=0.5 * (P0 + P0.T), Q=0.01 * np.eye(n),
                R=0.5 * (R + R.T))


def build(cls, mod, **kw):
    A, H = mod['A'], mod['H']
    return CLASSES[cls](lambda x, u: A @ x, lambda x, u: H @ x, mod['x0'], mod['P0'], mod['Q'],
                        mod['R'], **kw)


def prior(mod):
    """x-, P- after one predict, zhat and S: the closed form."""
    A, H = mod['A'], mod['H']
    x = A @ mod['x0']
    P = A @ mod['P0'] @ A.T + mod['Q']
    return x, P, H @ x, H @ P @ H.T + mod['R']


def sigma_away(S, k, seed=0):
    """An innovation of exactly k sigma: y = k L e, |e| = 1, so y^T S^-1 y = k^2."""
    e = np.random.default_rng(seed).standard_normal(S.shape[0])
    return k * np.linalg.cholesky(S) @ (e / np.linalg.norm(e))


@pytest.mark.parametrize('cls', CLASSES)
@pytest.mark.parametrize('n,m', SIZES, ids=SIZE_IDS)
def test_gate_refuses_100_sigma_and_accepts_1_sigma(cls, n, m):
    mod = linear(n, m, seed=10 * n + m)
    _x, _P, zhat, S = prior(mod)
    gate = 20.0                                   # above chi2(m) 0.999 for m <= 2 (13.8)
    f = build(cls, mod, gate=gate)
    assert f.gate == gate
    f.predict()
    x0, P0, K0 = f.x.copy(), f.P.copy(), f.K.copy()
    outlier = zhat + sigma_away(S, 100.0)
    assert f.update(outlier) is False
    assert np.array_equal(f.x, x0) and np.array_equal(f.P, P0) and np.array_equal(f.K, K0)
    assert f.innovation_rejections == 1
    assert f.nis == pytest.approx(1e4, rel=1e-9)
    np.testing.assert_allclose(f.y, outlier - zhat, rtol=1e-12, atol=1e-12)
    assert f.robust_capped == 0 and f.robust_not_pd == 0
    normal = zhat + sigma_away(S, 1.0, seed=1)
    assert f.update(normal) is True
    assert f.innovation_rejections == 1
    assert f.nis == pytest.approx(1.0, rel=1e-9)
    assert not np.array_equal(f.x, x0)
    assert np.linalg.eigvalsh(P0 - f.P).min() > -1e-12    # an applied update shrinks P


@pytest.mark.parametrize('cls', CLASSES)
def test_refused_update_changes_nothing_but_y_S_nis(cls):
    """A refused call leaves the filter as a twin that never saw it (x, P, K, counters)."""
    mod = linear(2, 2, seed=3)
    f, twin = build(cls, mod, gate=9.0), build(cls, mod, gate=9.0)
    rng = np.random.default_rng(5)
    for k in range(30):
        for g in (f, twin):
            g.predict()
        z = mod['H'] @ f.x + rng.standard_normal(2) * 0.3
        if k % 3 == 1:
            assert f.update(z + 1e3) is False
        assert f.update(z) is True and twin.update(z) is True
        assert np.array_equal(f.x, twin.x) and np.array_equal(f.P, twin.P)
    assert f.innovation_rejections == 10 and twin.innovation_rejections == 0


@pytest.mark.parametrize('cls', CLASSES)
def test_no_gate_applies_every_update(cls):
    mod = linear(2, 1, seed=4)
    f = build(cls, mod)
    assert f.gate is None
    f.predict()
    _x, _P, zhat, S = prior(mod)
    assert f.update(zhat + sigma_away(S, 100.0)) is True
    assert f.innovation_rejections == 0
    assert f.nis == pytest.approx(1e4, rel=1e-9)


@pytest.mark.parametrize('cls', CLASSES)
@pytest.mark.parametrize('n,m', SIZES, ids=SIZE_IDS)
def test_y_S_nis_equal_the_closed_form(cls, n, m):
    """Over 20 steps: y = z - H x-, S = H P- H^T + R, NIS = y^T S^-1 y (S, P- from a
    textbook Kalman filter run beside it)."""
    mod = linear(n, m, seed=100 + 10 * n + m)
    A, H, Q, R = mod['A'], mod['H'], mod['Q'], mod['R']
    f = build(cls, mod)
    x, P = mod['x0'].copy(), mod['P0'].copy()
    rng = np.random.default_rng(7)
    for _ in range(20):
        f.predict()
        x, P = A @ x, A @ P @ A.T + Q
        z = rng.uniform(-3, 3, m)
        S = H @ P @ H.T + R
        y = z - H @ x
        nis = float(y @ np.linalg.solve(S, y))
        assert f.update(z) is True
        np.testing.assert_allclose(f.y, y, rtol=1e-9, atol=1e-9 * np.abs(y).max())
        np.testing.assert_allclose(f.S, S, rtol=1e-9)
        assert f.nis == pytest.approx(nis, rel=1e-8)
        K = P @ H.T @ np.linalg.inv(S)
        x, P = x + K @ y, P - K @ S @ K.T
        x, P = f.x.copy(), f.P.copy()         # stay on the filter's track (RECKF: r = inf)


def test_gate_is_validated_and_writable():
    mod = linear(1, 1, seed=1)
    for bad in (0.0, -1.0, math.nan, 'x', [1.0]):
        with pytest.raises(ValueError):
            build('ckf', mod, gate=bad)
    f = build('reckf', mod, gate=4.0)
    f.gate = None
    assert f.gate is None
    f.gate = 6.25
    assert f.gate == 6.25
    with pytest.raises(ValueError):
        f.gate = -2.0
    assert f.gate == 6.25


def test_value_error_changes_no_counter_and_no_y():
    mod = linear(2, 1, seed=2)
    f = build('reckf', mod, gate=9.0, r=1e-3)
    f.predict()
    f.update(np.array([0.1]))
    snap = (f.y.copy(), f.S.copy(), f.nis, f.innovation_rejections, f.robust_not_pd)
    with pytest.raises(ValueError):
        f.update(np.array([math.nan]))
    assert (f.y.tolist(), f.S.tolist(), f.nis, f.innovation_rejections, f.robust_not_pd) == \
        (snap[0].tolist(), snap[1].tolist(), *snap[2:])


# ---------------------------------------------------------------- counters

def weak_sensor(**kw):
    """n = 1, a barely informative sensor: H^T R^-1 H = 1e-6 << r^-2 = 1."""
    return RECKF(lambda x, u: x, lambda x, u: 1e-3 * x, np.zeros(1), np.eye(1) * 1e-2,
                 np.zeros((1, 1)), np.eye(1), r=1.0, **kw)


def test_robust_capped_counts_only_the_cap():
    f = weak_sensor(inflation_cap=0.5)
    rng = np.random.default_rng(0)
    for _ in range(50):
        f.predict()
        assert f.update(rng.standard_normal(1))
    assert (f.robust_capped, f.robust_not_pd, f.innovation_rejections) == (50, 0, 0)


def test_robust_not_pd_counts_only_the_bracket():
    """No cap, r tiny: the bracket is never PD; the cap never acts."""
    f = weak_sensor()
    f.r = 1e-3
    rng = np.random.default_rng(0)
    for _ in range(50):
        f.predict()
        assert f.update(rng.standard_normal(1))
    assert (f.robust_capped, f.robust_not_pd, f.innovation_rejections) == (0, 50, 0)


def test_robust_term_used_counts_nothing():
    """r with margin and no cap: Eq. (27) applied as printed, every counter 0."""
    mod = linear(2, 2, seed=8)
    f = build('reckf', mod, r=100.0)
    rng = np.random.default_rng(1)
    for _ in range(50):
        f.predict()
        assert f.update(mod['H'] @ f.x + 0.1 * rng.standard_normal(2))
    assert (f.robust_capped, f.robust_not_pd, f.innovation_rejections) == (0, 0, 0)


def test_refusals_count_no_robust_event():
    """A refused update computes no posterior: with r tiny only the gate counts."""
    f = weak_sensor(gate=1e-12)
    f.r = 1e-3
    for _ in range(5):
        f.predict()
        assert f.update(np.array([5.0])) is False
    assert (f.robust_capped, f.robust_not_pd, f.innovation_rejections) == (0, 0, 5)


def test_ckf_counts_no_robust_event():
    mod = linear(3, 2, seed=9)
    f = build('ckf', mod, gate=1.0)
    rng = np.random.default_rng(2)
    applied = 0
    for _ in range(50):
        f.predict()
        applied += f.update(rng.uniform(-3, 3, 2))
    assert f.robust_capped == 0 and f.robust_not_pd == 0
    assert f.innovation_rejections == 50 - applied and 0 < applied < 50
