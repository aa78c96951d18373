"""CKF and RECKF against an independent, literal implementation of Eqs. (9)-(27).

The reference below is written from the paper and the spec's corrections
('Known slips'), not from reckf_ros.filters:

* embedded rule: xi_0 = 0 (weight 1 - 1/(2 rho)), 2^n vertices
  sqrt(2 rho)[+-1, ..., +-1] (weight 1/(2^(n+1) rho) each);
* Eq. (13)-(15), (19)-(20): P = U S V^T, points U sqrt(S) xi_i + x;
* Eq. (16)-(18): propagate, mean, covariance + Q;
* Eq. (21)-(24): points redrawn from P_pred, zhat, Pzz (+R), Pxz;
* Eq. (25)-(26): K = Pxz Pzz^-1, x += K (z - zhat);
* Eq. (27) for RECKF, with the documented fallback (the r = inf posterior
  when the bracket is not positive definite, counted);
  CKF: P = P_pred - K Pzz K^T.

The embedded point set is invariant under sign flips and permutations of the
columns of U sqrt(S), so the RECKF reference is unique (for distinct singular
values).  The CKF may use any square root; in n = 1 all agree, in n = 2 the
filter must match the reference with one of the usual square roots
(Cholesky, U sqrt(S), symmetric sqrtm) over the whole run.

Models: (a) the paper's mass model x = [m], f = identity,
h = (F - 0.5 rho_air C_D A v^2)/m - g f_roll, and the same with a second,
linear measurement (n = 1, m = 2); (b) x = [m (t), theta] (mass in
tonnes and road grade), f = identity, z = [a_x, g cos theta]; (c) a damped pendulum
x = [theta, omega] with nonlinear f and h.
"""
import functools
import itertools
import math

import numpy as np
import pytest

from reckf_ros.filters import CKF, RECKF

RTOL = 1e-7
MARGIN = 0.05    # smallest admissible |lambda_min - r^-2| / lambda_min in a reference run
N_STEPS = 200
G = 9.81


# ==========================================================================
# reference implementation
# ==========================================================================

def ref_embedded_rule(n, rho):
    verts = np.array(list(itertools.product((1.0, -1.0), repeat=n))) * math.sqrt(2.0 * rho)
    xi = np.vstack([np.zeros((1, n)), verts])
    w = np.concatenate([[1.0 - 1.0 / (2.0 * rho)],
                        np.full(2 ** n, 1.0 / (2 ** (n + 1) * rho))])
    return xi, w


def ref_spherical_radial_rule(n):
    xi = math.sqrt(n) * np.vstack([np.eye(n), -np.eye(n)])
    return xi, np.full(2 * n, 1.0 / (2 * n))


def sqrt_svd(P):
    U, s, _vt = np.linalg.svd(P)           # Eq. (13)/(19): P = U S V^T
    return U @ np.diag(np.sqrt(s))


def sqrt_chol(P):
    return np.linalg.cholesky(P)


def sqrt_sym(P):
    U, s, _vt = np.linalg.svd(P)
    return U @ np.diag(np.sqrt(s)) @ U.T


class RefFilter:
    def __init__(self, fx, hx, x0, P0, Q, R, rule, sqrt, robust, r=math.inf):
        self.fx, self.hx = fx, hx
        self.x = np.array(x0, dtype=float)
        self.P = np.array(P0, dtype=float)
        self.Q = np.array(Q, dtype=float)
        self.R = np.array(R, dtype=float)
        self.xi, self.w = rule
        self.sqrt, self.robust, self.r = sqrt, robust, r
        self.robust_not_pd = 0
        self.margin = math.inf        # closest call of the PD decision (relative)

    def _points(self, x, P):                 # Eq. (15)/(20), one point per row
        S = self.sqrt(P)
        return x + self.xi @ S.T

    @staticmethod
    def _wcov(w, a, b):
        """sum_i w_i a_i b_i^T (rows a_i, b_i)."""
        return (a * w[:, None]).T @ b

    def predict(self, u=None):
        X = self._points(self.x, self.P)
        Xs = np.array([self.fx(Xi, u) for Xi in X])                 # Eq. (16)
        x = self.w @ Xs                                              # Eq. (17)
        # Eq. (18), written in the (algebraically equal) centred form
        P = self._wcov(self.w, Xs - x, Xs - x) + self.Q
        self.x, self.P = x, 0.5 * (P + P.T)

    def update(self, z, u=None):
        x, Pp = self.x, self.P
        n = x.size
        X = self._points(x, Pp)                                      # Eq. (20)
        Z = np.array([self.hx(Xi, u) for Xi in X])                   # Eq. (21)
        zh = self.w @ Z                                              # Eq. (22)
        Pzz = self._wcov(self.w, Z - zh, Z - zh) + self.R            # Eq. (23)
        Pxz = self._wcov(self.w, X - x, Z - zh)                      # Eq. (24)
        K = Pxz @ np.linalg.inv(Pzz)                                 # Eq. (25)
        self.x = x + K @ (np.asarray(z, dtype=float) - zh)           # Eq. (26)
        if not self.robust:
            P = Pp - K @ Pzz @ K.T
        else:                                                        # Eq. (27)
            Pi = np.linalg.inv(Pp)
            M = Pi + Pi @ Pxz @ np.linalg.inv(self.R) @ Pxz.T @ Pi
            M = 0.5 * (M + M.T)
            r2 = 0.0 if math.isinf(self.r) else self.r ** -2
            lam = np.linalg.eigvalsh(M).min()
            if r2 > 0:
                self.margin = min(self.margin, abs(lam - r2) / lam)
            if lam - r2 <= 0:
                r2 = 0.0                      # fallback: the r = inf posterior
                self.robust_not_pd += 1
            P = np.linalg.inv(M - r2 * np.eye(n))
        self.P = 0.5 * (P + P.T)


# ==========================================================================
# models
# ==========================================================================

C_DRAG = 0.5 * 1.206 * 0.30 * 2.2          # 0.5 rho_air C_D A
F_ROLL = 0.012
M_TRUE = 1270.0


def mass_fx(x, u):
    return np.array(x, dtype=float)


def mass_hx(x, u):
    m = x[0]
    return np.array([(u[0] - C_DRAG * u[1] ** 2) / m - G * F_ROLL])


def mass2_hx(x, u):
    # n = 1, m = 2: the accelerometer and a (linear) load sensor, total weight in kN
    m = x[0]
    return np.array([(u[0] - C_DRAG * u[1] ** 2) / m - G * F_ROLL, m * G / 1000.0])


def grade_fx(x, u):
    return np.array(x, dtype=float)


def grade_hx(x, u):
    # x = [mass in tonnes, road grade in rad] (tonnes keep P well conditioned)
    m, th = 1000.0 * x[0], x[1]
    return np.array([(u[0] - C_DRAG * u[1] ** 2) / m - G * math.sin(th) - G * F_ROLL * math.cos(th),
                     G * math.cos(th)])


DT, PEND_L, PEND_B = 0.05, 1.3, 0.4


def pend_fx(x, u):
    th, om = x
    tq = 0.0 if u is None else u[0]
    return np.array([th + DT * om,
                     om + DT * (-(G / PEND_L) * math.sin(th) - PEND_B * om + tq)])


def pend_hx(x, u):
    th, om = x
    return np.array([PEND_L * math.sin(th), PEND_L * (1.0 - math.cos(th)) + 0.1 * om ** 2])


def mass_scenario(seed):
    rng = np.random.default_rng(seed)
    us, zs = [], []
    for _ in range(N_STEPS):
        u = np.array([rng.uniform(300.0, 4000.0), rng.uniform(0.0, 30.0)])
        z = mass_hx([M_TRUE], u) + 0.05 * rng.standard_normal(1)
        us.append(u)
        zs.append(z)
    return dict(fx=mass_fx, hx=mass_hx, x0=np.array([800.0]), P0=np.array([[150.0 ** 2]]),
                Q=np.array([[1e-2]]), R=np.array([[0.05 ** 2]]), us=us, zs=zs)


def mass2_scenario(seed):
    sc = mass_scenario(seed)
    rng = np.random.default_rng(seed + 100)
    sc['zs'] = [mass2_hx([M_TRUE], u) + np.array([0.05, 0.3]) * rng.standard_normal(2)
                for u in sc['us']]
    sc.update(hx=mass2_hx, R=np.diag([0.05 ** 2, 0.3 ** 2]))
    return sc


def grade_scenario(seed):
    rng = np.random.default_rng(seed)
    us, zs = [], []
    th = 0.03
    for k in range(N_STEPS):
        th = 0.03 + 0.02 * math.sin(0.05 * k)
        u = np.array([rng.uniform(300.0, 4000.0), rng.uniform(0.0, 30.0)])
        z = grade_hx([M_TRUE / 1000.0, th], u) + np.array([0.05, 0.02]) * rng.standard_normal(2)
        us.append(u)
        zs.append(z)
    return dict(fx=grade_fx, hx=grade_hx, x0=np.array([0.9, 0.0]),
                P0=np.array([[0.12 ** 2, 3e-4], [3e-4, 0.05 ** 2]]),
                Q=np.diag([1e-8, 1e-6]), R=np.diag([0.05 ** 2, 0.02 ** 2]), us=us, zs=zs)


def pend_scenario(seed):
    rng = np.random.default_rng(seed)
    us, zs = [], []
    x = np.array([1.0, 0.0])
    for k in range(N_STEPS):
        u = np.array([2.0 * math.sin(0.1 * k) + 0.5 * rng.standard_normal()])
        x = pend_fx(x, u) + np.array([1e-3, 3e-3]) * rng.standard_normal(2)
        z = pend_hx(x, u) + np.array([0.05, 0.05]) * rng.standard_normal(2)
        us.append(u)
        zs.append(z)
    return dict(fx=pend_fx, hx=pend_hx, x0=np.array([0.6, 0.3]),
                P0=np.array([[0.3, 0.05], [0.05, 0.2]]),
                Q=np.diag([1e-6, 9e-6]) + 1e-7, R=np.diag([0.05 ** 2, 0.05 ** 2]),
                us=us, zs=zs)




# ==========================================================================
# running and comparing
# ==========================================================================

def run(f, sc, steps=N_STEPS):
    """predict(u_k) then update(z_k, u_k); returns the (x, P, fallbacks) history."""
    out = []
    for u, z in list(zip(sc['us'], sc['zs']))[:steps]:
        f.predict(u)
        f.update(z, u)
        out.append((np.array(f.x, dtype=float).copy(), np.array(f.P, dtype=float).copy(),
                    int(f.robust_not_pd) if hasattr(f, 'robust_not_pd') else 0))
    return out


def deviation(hist, ref):
    """Largest scale-aware relative deviation over the run:
    |dx_i| / (|x_i| + sqrt(P_ii)) and |dP_ij| / sqrt(P_ii P_jj)."""
    worst = 0.0
    for (x, P, _), (xr, Pr, _) in zip(hist, ref):
        sd = np.sqrt(np.diag(Pr))
        worst = max(worst, np.max(np.abs(x - xr) / (np.abs(xr) + sd)),
                    np.max(np.abs(P - Pr) / np.outer(sd, sd)))
    return worst


def args_of(sc):
    return (sc['fx'], sc['hx'], sc['x0'].copy(), sc['P0'].copy(), sc['Q'].copy(), sc['R'].copy())


def reckf_r_values(sc):
    """r = inf, a moderate finite r (bracket stays PD), and a tiny r (always falls back).

    r values whose run comes close to the PD boundary are avoided on purpose:
    there P = inv(M - r^-2 I) amplifies round-off by lambda/(lambda - r^-2),
    and two correct implementations part ways; see MARGIN."""
    n = len(sc['x0'])
    ref = RefFilter(*args_of(sc), rule=ref_embedded_rule(n, 1.5), sqrt=sqrt_svd,
                    robust=True, r=math.inf)
    lam = math.inf
    for u, z in zip(sc['us'], sc['zs']):
        ref.predict(u)
        ref.update(z, u)
        # smallest eigenvalue of the r = inf bracket (= inv(P_post)) over the run
        lam = min(lam, np.linalg.eigvalsh(np.linalg.inv(ref.P)).min())
    # moderate r: r^-2 a fraction of that, shrunk until no rho's run comes near the boundary
    c = 0.3
    while True:
        r_mod = 1.0 / math.sqrt(c * lam)
        ok = True
        for rho in (0.5, 1.0, 1.5, 3.0):
            rf = RefFilter(*args_of(sc), rule=ref_embedded_rule(n, rho), sqrt=sqrt_svd,
                           robust=True, r=r_mod)
            run(rf, sc)
            ok &= rf.robust_not_pd == 0 and rf.margin > 2 * MARGIN
        if ok:
            break
        c /= 2.0
    return [math.inf, r_mod, 1e-4]


SCENARIOS = {'mass': mass_scenario(1), 'mass2': mass2_scenario(4), 'grade': grade_scenario(2),
             'pendulum': pend_scenario(3)}


@functools.cache
def r_values(scen: str) -> list:
    """reckf_r_values of a scenario, computed on first use (not at collection)."""
    return reckf_r_values(SCENARIOS[scen])


SCEN_IDS = list(SCENARIOS)


@pytest.mark.slow
@pytest.mark.parametrize('rho', [0.5, 1.0, 1.5, 3.0])
@pytest.mark.parametrize('scen', SCEN_IDS)
def test_reckf_matches_literal_reference(scen, rho):
    sc = SCENARIOS[scen]
    n = len(sc['x0'])
    for r in r_values(scen):
        rf = RefFilter(*args_of(sc), rule=ref_embedded_rule(n, rho), sqrt=sqrt_svd,
                       robust=True, r=r)
        ref = run(rf, sc)
        assert rf.margin > MARGIN, 'test set-up: run too close to the PD boundary'
        hist = run(RECKF(*args_of(sc), rho=rho, r=r), sc)
        dev = deviation(hist, ref)
        assert dev <= RTOL, f'{scen} rho={rho} r={r:g}: max rel. deviation {dev:.3e}'
        fb_f = [h[2] for h in hist]
        fb_r = [h[2] for h in ref]
        assert fb_f == fb_r, f'{scen} rho={rho} r={r:g}: fallbacks {fb_f[-1]} vs ref {fb_r[-1]}'
        # guard on the set-up: r = inf and the moderate r never fall back, the tiny r always
        assert fb_r[-1] == (N_STEPS if r == r_values(scen)[2] else 0), (scen, rho, r, fb_r[-1])


@pytest.mark.parametrize('scen', SCEN_IDS)
def test_ckf_matches_literal_reference(scen):
    sc = SCENARIOS[scen]
    n = len(sc['x0'])
    hist = run(CKF(*args_of(sc)), sc)
    devs = {}
    for name, sq in (('cholesky', sqrt_chol), ('svd U*sqrt(S)', sqrt_svd), ('sqrtm', sqrt_sym)):
        ref = run(RefFilter(*args_of(sc), rule=ref_spherical_radial_rule(n), sqrt=sq,
                            robust=False), sc)
        devs[name] = deviation(hist, ref)
    assert min(devs.values()) <= RTOL, f'{scen}: CKF matches no square-root choice: {devs}'


@pytest.mark.slow
def test_ckf_mass_model_matches_filterpy():
    """Second, third-party reference for the CKF: filterpy's CubatureKalmanFilter.

    filterpy reuses the propagated points in update; with f = identity and
    Q = 0 those are exactly the points redrawn from P_pred, so both agree."""
    from filterpy.kalman import CubatureKalmanFilter
    sc = SCENARIOS['mass']
    fp = CubatureKalmanFilter(dim_x=1, dim_z=1, dt=1.0,
                              hx=lambda x, u: mass_hx(x, u), fx=lambda x, dt: x)
    fp.x = sc['x0'].copy()
    fp.P = sc['P0'].copy()
    fp.Q = np.zeros((1, 1))
    fp.R = sc['R'].copy()
    f = CKF(sc['fx'], sc['hx'], sc['x0'].copy(), sc['P0'].copy(), np.zeros((1, 1)),
            sc['R'].copy())
    for u, z in zip(sc['us'], sc['zs']):
        fp.predict()
        fp.update(z, hx_args=(u,))
        f.predict(u)
        f.update(z, u)
        sd = math.sqrt(fp.P[0, 0])
        assert abs(f.x[0] - fp.x[0]) <= RTOL * (abs(fp.x[0]) + sd)
        assert abs(f.P[0, 0] - fp.P[0, 0]) <= RTOL * fp.P[0, 0]


@pytest.mark.slow
def test_reference_is_self_consistent():
    """Guard on the reference and the tolerance: an equivalent reference with other
    numerics (eigh square root, permuted points) stays far
    inside RTOL, so RTOL does not reject a correct implementation."""
    class Variant(RefFilter):
        def _points(self, x, P):
            ev, V = np.linalg.eigh(P)
            S = V * np.sqrt(ev)
            return x + self.xi @ S.T

    for scen, sc in SCENARIOS.items():
        n = len(sc['x0'])
        for r in r_values(scen):
            xi, w = ref_embedded_rule(n, 1.5)
            perm = np.random.default_rng(0).permutation(len(w))
            a = run(RefFilter(*args_of(sc), rule=(xi, w), sqrt=sqrt_svd, robust=True, r=r), sc)
            b = run(Variant(*args_of(sc), rule=(xi[perm], w[perm]), sqrt=None, robust=True, r=r),
                    sc)
            assert deviation(b, a) <= RTOL * 1e-2, (scen, r, deviation(b, a))


def test_mass_estimate_converges():
    """Sanity of the scenario itself: both filters find the 1270 kg (from 800 kg)."""
    sc = SCENARIOS['mass']
    for f in (CKF(*args_of(sc)), RECKF(*args_of(sc))):
        hist = run(f, sc)
        assert abs(hist[-1][0][0] - M_TRUE) < 30.0, hist[-1][0]
