"""Cubature rules of the filter core (independent checks).

Spec (interface.md, 'Known slips', Eq. (11)-(12)):

* ``SphericalRadialRule(n)``: the third-degree spherical-radial rule,
  points sqrt(n)*[I, -I] (2n rows), weights 1/(2n).
* ``EmbeddedRule(n, rho)``: centre xi_0 = 0 with weight 1 - 1/(2 rho) and the
  2**n vertices sqrt(2 rho)*[+-1, ..., +-1] with weight 1/(2**(n+1) rho) each;
  exact to degree 3 for every n, and for n = 1, rho = 1.5 the three-point
  Gauss-Hermite rule (degree 5).  rho < 0.5, rho <= 0, non-finite rho and
  n < 1 raise ValueError.

Every expected value here is computed from first principles (Gaussian
moments, numpy's Hermite-Gauss nodes), never from reckf_ros.filters.
"""
import itertools
import math

import numpy as np
import pytest

from reckf_ros.filters import EmbeddedRule, SphericalRadialRule, RECKF

NS = (1, 2, 3, 4)
RHOS = (0.5, 1.0, 1.5, 3.0)
TOL = 1e-12


def _arrays(rule):
    pts = np.asarray(rule.points, dtype=float)
    w = np.asarray(rule.weights, dtype=float)
    return pts, w


def _sorted_rows(pts, w):
    """Rows of (points | weight), sorted lexicographically (order-free compare)."""
    tab = np.column_stack([pts, w])
    key = np.round(tab, 9)
    order = np.lexsort(key.T[::-1])
    return tab[order]


def _gauss_moment(alpha):
    """E[prod xi_i**alpha_i] for xi ~ N(0, I): prod of (a-1)!! for even a, 0 if any odd."""
    out = 1.0
    for a in alpha:
        if a % 2:
            return 0.0
        out *= float(np.prod(np.arange(a - 1, 0, -2))) if a > 0 else 1.0
    return out


def _all_rules():
    for n in NS:
        yield f'sr-n{n}', n, SphericalRadialRule(n)
        for rho in RHOS:
            yield f'emb-n{n}-rho{rho}', n, EmbeddedRule(n, rho)


RULES = list(_all_rules())
RULE_IDS = [r[0] for r in RULES]


def _spd(rng, n, cond=50.0):
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    ev = np.geomspace(1.0, cond, n) * rng.uniform(0.3, 3.0)
    M = (q * ev) @ q.T
    return 0.5 * (M + M.T)


# --------------------------------------------------------------------------
# structure: exactly the points and weights the spec names
# --------------------------------------------------------------------------

@pytest.mark.parametrize('n', NS)
def test_spherical_radial_structure(n):
    pts, w = _arrays(SphericalRadialRule(n))
    assert pts.shape == (2 * n, n)
    assert w.shape == (2 * n,)
    exp_pts = math.sqrt(n) * np.vstack([np.eye(n), -np.eye(n)])
    exp_w = np.full(2 * n, 1.0 / (2 * n))
    np.testing.assert_allclose(_sorted_rows(pts, w), _sorted_rows(exp_pts, exp_w),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize('n', NS)
@pytest.mark.parametrize('rho', RHOS)
def test_embedded_structure(n, rho):
    pts, w = _arrays(EmbeddedRule(n, rho))
    assert pts.ndim == 2 and pts.shape[1] == n
    assert w.shape == (pts.shape[0],)
    verts = math.sqrt(2 * rho) * np.array(list(itertools.product((1.0, -1.0), repeat=n)))
    exp_pts = np.vstack([np.zeros((1, n)), verts])
    exp_w = np.concatenate([[1.0 - 1.0 / (2 * rho)],
                            np.full(2 ** n, 1.0 / (2 ** (n + 1) * rho))])
    if rho > 0.5:
        assert pts.shape[0] == 2 ** n + 1
        got, want = _sorted_rows(pts, w), _sorted_rows(exp_pts, exp_w)
    else:
        # rho = 1/2: the centre weight is 0; a rule may carry it or drop it.
        keep = np.abs(w) > 0
        assert pts.shape[0] in (2 ** n, 2 ** n + 1)
        got = _sorted_rows(pts[keep], w[keep])
        want = _sorted_rows(exp_pts[1:], exp_w[1:])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------
# moments of the standard Gaussian
# --------------------------------------------------------------------------

@pytest.mark.parametrize('name,n,rule', RULES, ids=RULE_IDS)
def test_unit_gaussian_mean_and_covariance(name, n, rule):
    pts, w = _arrays(rule)
    assert abs(w.sum() - 1.0) < TOL
    assert np.all(w >= -TOL), 'weights must be non-negative for rho >= 1/2'
    mean = w @ pts
    cov = (pts * w[:, None]).T @ pts - np.outer(mean, mean)
    np.testing.assert_allclose(mean, np.zeros(n), rtol=0, atol=TOL)
    np.testing.assert_allclose(cov, np.eye(n), rtol=0, atol=TOL)


@pytest.mark.parametrize('name,n,rule', RULES, ids=RULE_IDS)
def test_exact_on_all_monomials_degree_le_3(name, n, rule):
    pts, w = _arrays(rule)
    for alpha in itertools.product(range(4), repeat=n):
        if sum(alpha) > 3:
            continue
        got = w @ np.prod(pts ** np.array(alpha), axis=1)
        assert abs(got - _gauss_moment(alpha)) < 1e-11, (alpha, got)


@pytest.mark.parametrize('name,n,rule', RULES, ids=RULE_IDS)
@pytest.mark.parametrize('sqrt_kind', ['svd', 'cholesky'])
def test_transformed_points_reproduce_N_x_P(name, n, rule, sqrt_kind):
    rng = np.random.default_rng(1000 + 17 * n + len(name))
    for _ in range(5):
        P = _spd(rng, n)
        x = rng.uniform(-50, 50, n)
        if sqrt_kind == 'svd':
            U, s, _vt = np.linalg.svd(P)
            Sq = U * np.sqrt(s)
        else:
            Sq = np.linalg.cholesky(P)
        pts, w = _arrays(rule)
        X = x + pts @ Sq.T
        mean = w @ X
        d = X - mean
        cov = (d * w[:, None]).T @ d
        scale = np.linalg.norm(P)
        np.testing.assert_allclose(mean, x, rtol=0, atol=TOL * (1 + np.abs(x).max()))
        np.testing.assert_allclose(cov, P, rtol=0, atol=TOL * scale * 10)


# --------------------------------------------------------------------------
# n = 1, rho = 3/2: the three-point Gauss-Hermite rule
# --------------------------------------------------------------------------

def test_n1_rho_1p5_is_three_point_gauss_hermite():
    pts, w = _arrays(EmbeddedRule(1, 1.5))
    got = _sorted_rows(pts, w)
    want = _sorted_rows(np.array([[0.0], [math.sqrt(3.0)], [-math.sqrt(3.0)]]),
                        np.array([2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0]))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # the same from numpy's probabilists' Hermite-Gauss nodes
    nodes, hw = np.polynomial.hermite_e.hermegauss(3)
    hw = hw / math.sqrt(2 * math.pi)
    np.testing.assert_allclose(got, _sorted_rows(nodes[:, None], hw), rtol=0, atol=1e-12)
    # degree 5 exactness
    for k, mom in enumerate([1, 0, 1, 0, 3, 0]):
        assert abs(w @ pts[:, 0] ** k - mom) < 1e-12, k


@pytest.mark.parametrize('rho', [0.5, 1.0, 3.0])
def test_n1_fourth_moment_is_2rho(rho):
    # a consequence of the spec'd rule: E[xi^4] = 2 rho (= 3 only for rho = 1.5)
    pts, w = _arrays(EmbeddedRule(1, rho))
    assert abs(w @ pts[:, 0] ** 4 - 2 * rho) < 1e-12


# --------------------------------------------------------------------------
# refused parameters
# --------------------------------------------------------------------------

@pytest.mark.parametrize('n,rho', [(2, 0.49), (2, 0.25), (2, 0.0), (2, -1.0), (1, -0.5),
                                   (2, math.nan), (2, math.inf), (2, -math.inf),
                                   (0, 1.5), (-1, 1.5)])
def test_embedded_rule_refuses_invalid(n, rho):
    with pytest.raises(ValueError):
        EmbeddedRule(n, rho)


@pytest.mark.parametrize('rho', [0.49, 0.0, -1.0, math.nan, math.inf])
def test_reckf_refuses_invalid_rho(rho):
    def fx(x, u):
        return x

    def hx(x, u):
        return x

    with pytest.raises(ValueError):
        RECKF(fx, hx, np.zeros(2), np.eye(2), np.eye(2), np.eye(2), rho=rho)
