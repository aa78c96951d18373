r"""Cubature point rules: the CKF's spherical-radial rule and the RECKF's embedded rule.

A rule is a separate, injectable piece (filterpy's ``points=``): unit points
:math:`\xi_i` and weights :math:`w_i` with
:math:`\int g(\xi)\,N(\xi; 0, I)\,d\xi \approx \sum_i w_i g(\xi_i)`.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['PointRule', 'SphericalRadialRule', 'EmbeddedRule']


class PointRule:
    r"""A cubature rule for :math:`\int g(\xi)\,N(\xi; 0, I)\,d\xi \approx \sum_i w_i g(\xi_i)`.

    ``points`` is (N, n), one unit point :math:`\xi_i` per row; ``weights`` (N,).
    For a Gaussian :math:`N(\hat x, P)` with square root :math:`P = S S^T` the
    points are :math:`\chi_i = S \xi_i + \hat x` (Eq. 15, 20).
    """

    def __init__(self, points: np.ndarray, weights: np.ndarray):
        points = np.atleast_2d(np.asarray(points, dtype=float))
        weights = np.asarray(weights, dtype=float).reshape(-1)
        if points.shape[0] != weights.shape[0]:
            raise ValueError(f'{points.shape[0]} points but {weights.shape[0]} weights')
        if not (np.all(np.isfinite(points)) and np.all(np.isfinite(weights))):
            raise ValueError('point rule must be finite')
        self.points = points
        self.weights = weights
        self.n = points.shape[1]

    def __len__(self) -> int:
        return self.points.shape[0]

    def __repr__(self) -> str:
        return f'{type(self).__name__}(n={self.n}, N={len(self)})'


def _check_dim(n) -> int:
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f'state dimension must be a positive integer, got {n!r}')
    return int(n)


class SphericalRadialRule(PointRule):
    r"""Third-degree spherical-radial rule of the CKF (Arasaratnam & Haykin 2009).

    .. math:: \xi_i = \sqrt{n}\,[I_n, -I_n]_i, \qquad w_i = \frac{1}{2n}, \quad i = 1..2n
    """

    def __init__(self, n: int):
        n = _check_dim(n)
        eye = np.eye(n) * math.sqrt(n)
        super().__init__(np.vstack([eye, -eye]), np.full(2 * n, 1.0 / (2 * n)))


class EmbeddedRule(PointRule):
    r"""Embedded cubature rule (X.-C. Zhang 2014).

    Eq. (11)-(12) as ``shared/spec/interface.md`` ("Known slips") corrects them:

    .. math::
        \xi_0 = 0,\; w_0 = 1 - \frac{1}{2\rho}; \qquad
        \xi_j = \sqrt{2\rho}\,[\pm 1, \dots, \pm 1]^T,\; w_j = \frac{1}{2^{n+1}\rho},
        \quad j = 1..2^n

    Exact to degree 3 for every n. :math:`\rho \ge 1/2` keeps ``w_0`` non-negative;
    :math:`\rho = 3/2` matches the Gaussian's fourth marginal moment (for n = 1 it
    is the three-point Gauss-Hermite rule, exact to degree 5).
    """

    def __init__(self, n: int, rho: float = 1.5):
        n = _check_dim(n)
        if n > 16:
            raise ValueError(f'embedded rule has 2^n + 1 points; n={n} is too large')
        try:
            rho = float(rho)
        except (TypeError, ValueError):
            raise ValueError(f'rho must be a number, got {rho!r}') from None
        if not (math.isfinite(rho) and rho >= 0.5):
            raise ValueError(f'rho must be finite and >= 0.5 (centre weight 1 - 1/(2 rho) '
                             f'must not be negative), got {rho}')
        signs = ((np.arange(2 ** n)[:, None] >> np.arange(n)[None, :]) & 1) * -2.0 + 1.0
        vertices = math.sqrt(2.0 * rho) * signs
        points = np.vstack([np.zeros((1, n)), vertices])
        weights = np.concatenate([[1.0 - 1.0 / (2.0 * rho)],
                                  np.full(2 ** n, 1.0 / (2.0 ** (n + 1) * rho))])
        super().__init__(points, weights)
        self.rho = rho
