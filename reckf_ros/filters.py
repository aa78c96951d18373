r"""Cubature Kalman filters: the CKF baseline and the robust embedded CKF (RECKF).

Pure numpy (no ROS). The notation follows the paper (Zhang, Yin, Wu, Sensors
2022, 22, 10018) and filterpy: state ``x`` (n,), covariance ``P`` (n, n),
process noise ``Q``, measurement noise ``R`` (m, m), measurement ``z``,
innovation ``y``, its covariance ``S`` (the paper's :math:`P_{zz}`), gain ``K``
(the paper's :math:`W`).

The model is Eq. (8):

.. math::
    x_{k+1} = f(x_k, u_k) + w_k, \qquad z_{k+1} = h(x_{k+1}, u_{k+1}) + v_{k+1}

with ``fx(x, u) -> (n,)`` and ``hx(x, u) -> (m,)`` called once per point.

Both filters share the cubature time and measurement updates; they differ in
the point rule, the square root of ``P`` and the covariance update:

==========  =======================================  =========  ===================
filter      rule                                     sqrt(P)    posterior P
==========  =======================================  =========  ===================
``CKF``     third-degree spherical-radial, 2n pts    Cholesky   P - K S K^T
``RECKF``   embedded, 2^n + 1 points (spec, Eq. 11)  U sqrt(S)  Eq. (27), bound r
==========  =======================================  =========  ===================

The point rule is injectable (``points=``), as in filterpy.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

__all__ = ['PointRule', 'SphericalRadialRule', 'EmbeddedRule', 'CKF', 'RECKF']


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
    r"""Embedded cubature rule (X.-C. Zhang 2014), as the spec corrects Eq. (11)-(12).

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


# ---------------------------------------------------------------- validation

def _vector(name: str, v, n: int) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be numeric, got {v!r}') from None
    if a.ndim == 0:
        a = a.reshape(1)
    if a.shape != (n,):
        raise ValueError(f'{name} must have shape ({n},), got {a.shape}')
    if not np.all(np.isfinite(a)):
        raise ValueError(f'{name} must be finite, got {a}')
    return a


def _matrix(name: str, M, n: int, definite: bool) -> np.ndarray:
    try:
        a = np.asarray(M, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be numeric') from None
    if a.ndim == 0 and n == 1:
        a = a.reshape(1, 1)
    if a.shape != (n, n):
        raise ValueError(f'{name} must have shape ({n}, {n}), got {a.shape}')
    if not np.all(np.isfinite(a)):
        raise ValueError(f'{name} must be finite')
    scale = max(np.max(np.abs(a)), 1e-300)
    if np.max(np.abs(a - a.T)) > 1e-9 * scale:
        raise ValueError(f'{name} must be symmetric')
    a = 0.5 * (a + a.T)
    eig_min = _smallest_eigenvalue(a)
    if definite and not eig_min > 0.0:
        raise ValueError(f'{name} must be positive definite (smallest eigenvalue {eig_min:g})')
    if not definite and eig_min < -1e-12 * scale:
        raise ValueError(f'{name} must be positive semi-definite (smallest eigenvalue {eig_min:g})')
    return a


def _smallest_eigenvalue(a: np.ndarray) -> float:
    """Of a symmetric matrix; closed form for 1x1 and 2x2 (the hot path)."""
    if a.shape[0] == 1:
        return float(a[0, 0])
    if a.shape[0] == 2:
        half_trace = 0.5 * float(a[0, 0] + a[1, 1])
        det = float(a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0])
        return half_trace - math.sqrt(max(half_trace * half_trace - det, 0.0))
    return float(np.linalg.eigvalsh(a)[0])


def _inputs(u):
    """``u`` as the user gave it after checking it is finite (or None)."""
    if u is None:
        return None
    try:
        a = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'u must be numeric, got {u!r}') from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f'u must be finite, got {a}')
    return a


# ------------------------------------------------------------------ filters

class _CubatureFilter:
    """Shared time and measurement update of the cubature filters (Eq. 13-26)."""

    def __init__(self, fx: Callable, hx: Callable, x0, P0, Q, R,
                 points: Optional[PointRule]):
        if not (callable(fx) and callable(hx)):
            raise ValueError('fx and hx must be callable')
        x0 = np.asarray(x0, dtype=float)
        n = x0.size if x0.ndim <= 1 else -1
        if n < 1:
            raise ValueError(f'x0 must have shape (n,), got {x0.shape}')
        self._x = _vector('x0', x0, n)
        self._P = _matrix('P0', P0, n, definite=True)
        self._Q = _matrix('Q', Q, n, definite=False)
        R = np.asarray(R, dtype=float)
        m = 1 if R.ndim == 0 else R.shape[0]
        self._R = _matrix('R', R, m, definite=True)
        self.n, self.m = n, m
        self.fx, self.hx = fx, hx
        rule = points if points is not None else self._default_rule(n)
        if not isinstance(rule, PointRule) or rule.n != n:
            raise ValueError(f'points must be a PointRule of dimension {n}')
        self.points = rule
        self._xi = rule.points
        self._w = rule.weights
        self.y = np.zeros(m)           # last innovation z - zhat
        self.S = self._R.copy()        # last innovation covariance P_zz
        self.K = np.zeros((n, m))      # last gain W
        self.robust_fallbacks = 0      # RECKF: steps where Eq. (27) fell back (CKF: 0)
        # n = 1: the same equations on Python floats and length-m vectors
        self._scalar = n == 1
        self._xi1 = [float(v) for v in self._xi[:, 0]] if n == 1 else None
        self._w1 = [float(v) for v in self._w] if n == 1 else None

    # -- state, read and write (validated: a bad value changes nothing)
    @property
    def x(self) -> np.ndarray:
        return self._x

    @x.setter
    def x(self, value):
        self._x = _vector('x', value, self.n)

    @property
    def P(self) -> np.ndarray:
        return self._P

    @P.setter
    def P(self, value):
        self._P = _matrix('P', value, self.n, definite=True)

    @property
    def Q(self) -> np.ndarray:
        return self._Q

    @Q.setter
    def Q(self, value):
        self._Q = _matrix('Q', value, self.n, definite=False)

    @property
    def R(self) -> np.ndarray:
        return self._R

    @R.setter
    def R(self, value):
        self._R = _matrix('R', value, self.m, definite=True)

    # -- pieces the subclasses choose
    def _default_rule(self, n: int) -> PointRule:
        raise NotImplementedError

    def _sqrt(self, P: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _posterior(self, P_pred, Pxz, Pzz, K) -> np.ndarray:
        raise NotImplementedError

    def _posterior_scalar(self, P_pred: float, Pxz, Pzz, K) -> float:
        """n = 1 posterior variance; Pxz, K are floats (m = 1) or (m,) arrays."""
        raise NotImplementedError

    # -- helpers
    def _spread(self, x: np.ndarray, P: np.ndarray) -> np.ndarray:
        """Cubature points chi_i = sqrt(P) xi_i + x, one per row (Eq. 15, 20)."""
        return x + self._xi @ self._sqrt(P).T

    def _propagate(self, func, name: str, X: np.ndarray, u, dim: int) -> np.ndarray:
        out = np.empty((X.shape[0], dim))
        for i, xi in enumerate(X):
            yi = np.asarray(func(xi, u), dtype=float)
            if yi.shape != (dim,):
                raise ValueError(f'{name} must return shape ({dim},), got {yi.shape}')
            out[i] = yi.reshape(dim)
        if not np.all(np.isfinite(out)):
            raise ValueError(f'{name} returned a non-finite value at a cubature point')
        return out

    # -- the two steps
    def predict(self, u=None) -> None:
        r"""Time update, Eq. (13)-(18).

        .. math::
            \chi_i = \sqrt{P}\,\xi_i + \hat x, \quad \chi^*_i = f(\chi_i, u), \quad
            \hat x^- = \sum_i w_i \chi^*_i, \quad
            P^- = \sum_i w_i (\chi^*_i - \hat x^-)(\chi^*_i - \hat x^-)^T + Q

        (the centred form of Eq. 18, equal in exact arithmetic since the
        weights sum to one). Raises ``ValueError`` and changes nothing if
        ``u`` or ``f`` is not finite or of the wrong shape.
        """
        u = _inputs(u)
        if self._scalar:
            return self._predict_scalar(u)
        X = self._spread(self._x, self._P)
        Xs = self._propagate(self.fx, 'fx', X, u, self.n)
        x = self._w @ Xs
        d = Xs - x
        P = (d.T * self._w) @ d + self._Q
        self._x, self._P = x, 0.5 * (P + P.T)

    def update(self, z, u=None) -> None:
        r"""Measurement update, Eq. (19)-(27).

        .. math::
            \chi_i = \sqrt{P^-}\,\xi_i + \hat x^-, \quad Z_i = h(\chi_i, u), \quad
            \hat z = \sum_i w_i Z_i,

            P_{zz} = \sum_i w_i (Z_i - \hat z)(Z_i - \hat z)^T + R, \quad
            P_{xz} = \sum_i w_i (\chi_i - \hat x^-)(Z_i - \hat z)^T,

            K = P_{xz} P_{zz}^{-1}, \quad \hat x = \hat x^- + K (z - \hat z)

        and the covariance by the subclass (CKF: :math:`P^- - K P_{zz} K^T`;
        RECKF: Eq. 27). Raises ``ValueError`` and changes nothing on a
        non-finite or wrongly shaped ``z`` or ``u``.
        """
        z = _vector('z', z, self.m)
        u = _inputs(u)
        counted = self.robust_fallbacks
        try:
            if not self._scalar:
                self._update_n(z, u)
            elif self.m == 1:
                self._update_scalar(float(z[0]), u)
            else:
                self._update_n1(z, u)
        except np.linalg.LinAlgError as err:
            self.robust_fallbacks = counted
            raise ValueError(f'update failed ({err}); state kept') from None
        except ValueError:
            self.robust_fallbacks = counted
            raise

    def _update_n(self, z: np.ndarray, u) -> None:
        x, P = self._x, self._P
        X = self._spread(x, P)
        Z = self._propagate(self.hx, 'hx', X, u, self.m)
        w = self._w
        zhat = w @ Z
        dz = Z - zhat
        dx = X - x
        Pzz = (dz.T * w) @ dz + self._R
        Pxz = (dx.T * w) @ dz
        K = np.linalg.solve(Pzz, Pxz.T).T
        y = z - zhat
        x_new = x + K @ y
        P_new = self._posterior(P, Pxz, Pzz, K)
        P_new = 0.5 * (P_new + P_new.T)
        if not (np.all(np.isfinite(x_new)) and np.all(np.isfinite(P_new))):
            raise ValueError('update produced a non-finite state; state kept')
        self._x, self._P = x_new, P_new
        self.y, self.S, self.K = y, Pzz, K

    # -- n = 1, m = 1: the same equations in Python floats (no small-array overhead)
    def _predict_scalar(self, u) -> None:
        x = float(self._x[0])
        s = self._scalar_sqrt(float(self._P[0, 0]))
        fx, arr = self.fx, np.array
        vals = []
        for xi in self._xi1:
            v = np.asarray(fx(arr([x + s * xi]), u), dtype=float)
            if v.shape != (1,):
                raise ValueError(f'fx must return shape (1,), got {v.shape}')
            vals.append(float(v[0]))
        w = self._w1
        xm = math.fsum(wi * vi for wi, vi in zip(w, vals))
        P = math.fsum(wi * (vi - xm) ** 2 for wi, vi in zip(w, vals)) + float(self._Q[0, 0])
        if not (math.isfinite(xm) and math.isfinite(P)):
            raise ValueError('fx returned a non-finite value at a cubature point')
        self._x = arr([xm])
        self._P = arr([[P]])

    def _update_scalar(self, z: float, u) -> None:
        x = float(self._x[0])
        P = float(self._P[0, 0])
        s = self._scalar_sqrt(P)
        hx, arr = self.hx, np.array
        pts, vals = [], []
        for xi in self._xi1:
            p = x + s * xi
            v = np.asarray(hx(arr([p]), u), dtype=float)
            if v.shape != (1,):
                raise ValueError(f'hx must return shape (1,), got {v.shape}')
            pts.append(p)
            vals.append(float(v[0]))
        w = self._w1
        zhat = math.fsum(wi * vi for wi, vi in zip(w, vals))
        Pzz = math.fsum(wi * (vi - zhat) ** 2 for wi, vi in zip(w, vals)) + float(self._R[0, 0])
        Pxz = math.fsum(wi * (pi - x) * (vi - zhat) for wi, pi, vi in zip(w, pts, vals))
        K = Pxz / Pzz
        y = z - zhat
        x_new = x + K * y
        P_new = self._posterior_scalar(P, Pxz, Pzz, K)
        if not (math.isfinite(x_new) and math.isfinite(P_new) and P_new > 0.0):
            raise ValueError('update produced a non-finite state; state kept')
        self._x = arr([x_new])
        self._P = arr([[P_new]])
        self.y, self.S, self.K = arr([y]), arr([[Pzz]]), arr([[K]])

    def _update_n1(self, z: np.ndarray, u) -> None:
        x = float(self._x[0])
        P = float(self._P[0, 0])
        s = self._scalar_sqrt(P)
        dx = self._xi[:, 0] * s
        Z = self._propagate(self.hx, 'hx', (dx + x).reshape(-1, 1), u, self.m)
        w = self._w
        zhat = w @ Z
        dz = Z - zhat
        Pzz = (dz.T * w) @ dz + self._R
        Pxz = (w * dx) @ dz                          # (m,)
        K = np.linalg.solve(Pzz, Pxz)                # (m,): Pzz is symmetric
        y = z - zhat
        x_new = x + float(K @ y)
        P_new = self._posterior_scalar(P, Pxz, Pzz, K)
        if not (math.isfinite(x_new) and math.isfinite(P_new) and P_new > 0.0):
            raise ValueError('update produced a non-finite state; state kept')
        self._x = np.array([x_new])
        self._P = np.array([[P_new]])
        self.y, self.S, self.K = y, Pzz, K.reshape(1, -1)

    @staticmethod
    def _scalar_sqrt(P: float) -> float:
        return math.sqrt(P) if P > 0.0 else 0.0

    def __repr__(self) -> str:
        return f'{type(self).__name__}(x={self._x}, P={self._P.tolist()})'


class CKF(_CubatureFilter):
    r"""Cubature Kalman filter: third-degree spherical-radial rule, 2n points.

    Square root: Cholesky factor of ``P`` (any square root is valid for this
    rule). Posterior covariance: :math:`P = P^- - K P_{zz} K^T`.
    """

    def __init__(self, fx, hx, x0, P0, Q, R, points: Optional[PointRule] = None):
        super().__init__(fx, hx, x0, P0, Q, R, points)

    def _default_rule(self, n):
        return SphericalRadialRule(n)

    def _sqrt(self, P):
        try:
            return np.linalg.cholesky(P)
        except np.linalg.LinAlgError:
            return _svd_sqrt(P)

    def _posterior(self, P_pred, Pxz, Pzz, K):
        return P_pred - K @ Pzz @ K.T

    def _posterior_scalar(self, P_pred, Pxz, Pzz, K):
        # K Pzz K^T = K Pxz^T since K = Pxz Pzz^-1
        return P_pred - (K * Pxz if self.m == 1 else float(K @ Pxz))


def _svd_sqrt(P: np.ndarray) -> np.ndarray:
    r"""The SVD square root :math:`U\sqrt{S}` of :math:`P = U S V^T` (Eq. 13-14, 19)."""
    U, s, _ = np.linalg.svd(P)
    return U * np.sqrt(s)


class RECKF(_CubatureFilter):
    r"""Robust embedded cubature Kalman filter (the paper's RECKF).

    Points: :class:`EmbeddedRule` with free parameter ``rho``; square root
    :math:`U\sqrt{S}` of the SVD :math:`P = U S V^T` (Eq. 13-15, 19-20 as the
    spec corrects them). Posterior covariance, Eq. (27):

    .. math::
        P = \left(P^{-,-1} + P^{-,-1} P_{xz} R^{-1} P_{xz}^T P^{-,-1} - r^{-2} I_n\right)^{-1}

    :math:`H = P_{xz}^T P^{-,-1}` is the statistically linearised measurement
    matrix, so the first two terms are the information form of the Kalman
    update and :math:`-r^{-2} I` the H-infinity inflation with bound ``r``.
    ``r = math.inf`` removes it (the plain embedded CKF in information form).

    **Fallback.** The bracket must be positive definite. When it is not (``r``
    too small for the current ``P``), that step drops the robust term and
    takes the ``r = inf`` posterior :math:`(P^{-,-1} + H^T R^{-1} H)^{-1}`
    (symmetric positive definite, no larger than the prior) and increments
    ``robust_fallbacks``. Note that Eq. (27) itself inflates P without bound
    as the bracket nears singular (P grows as :math:`1/(\lambda_{min} - r^{-2})`)
    and, with a fixed r, removes :math:`r^{-2}` of information at every update
    however little the measurement brings.

    **Inflation cap** (``inflation_cap=c``, off by default: the paper's
    Eq. 27). With ``0 < c <= 1`` the term is limited to a fraction of the
    information the measurement brings,
    :math:`\theta = \min(r^{-2}, c\,\lambda_{min}(H^T R^{-1} H))` in place
    of :math:`r^{-2}`; each step where the cap acts increments
    ``robust_fallbacks``. An update then never increases P, and a weakly
    informative measurement cannot pump P up; for n = 1 the robust step is an
    R inflated by at most :math:`1/(1-c)`. (For m < n the measured
    information is singular and the cap switches the term off.)
    """

    def __init__(self, fx, hx, x0, P0, Q, R, rho: float = 1.5, r: float = math.inf,
                 points: Optional[PointRule] = None, inflation_cap: Optional[float] = None):
        self._rule_rho = rho
        self.r = r                      # validated by the property setter
        self.inflation_cap = inflation_cap
        super().__init__(fx, hx, x0, P0, Q, R, points)
        self.rho = getattr(self.points, 'rho', None)

    @property
    def r(self) -> float:
        return self._r

    @r.setter
    def r(self, value):
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f'r must be a number, got {value!r}') from None
        if math.isnan(value) or not value > 0.0:
            raise ValueError(f'r must be > 0 (math.inf disables the robust term), got {value}')
        self._r = value
        self._theta = 0.0 if math.isinf(value) else value ** -2

    @property
    def inflation_cap(self) -> Optional[float]:
        return self._cap

    @inflation_cap.setter
    def inflation_cap(self, value):
        if value is not None:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f'inflation_cap must be a number or None, got {value!r}') from None
            if not 0.0 < value <= 1.0:
                raise ValueError(f'inflation_cap must lie in (0, 1], got {value}')
        self._cap = value

    def _default_rule(self, n):
        return EmbeddedRule(n, self._rule_rho)

    def _sqrt(self, P):
        return _svd_sqrt(P)

    def _posterior(self, P_pred, Pxz, Pzz, K):
        n = self.n
        P_inv = np.linalg.inv(P_pred)
        H = Pxz.T @ P_inv
        measured = H.T @ np.linalg.solve(self._R, H)
        info = P_inv + 0.5 * (measured + measured.T)
        theta = self._theta
        if theta > 0.0 and self._cap is not None:
            limit = self._cap * max(_smallest_eigenvalue(0.5 * (measured + measured.T)), 0.0)
            if theta > limit:
                theta = limit
                self.robust_fallbacks += 1
        if theta > 0.0:
            bracket = info - theta * np.eye(n)
            try:
                np.linalg.cholesky(bracket)
                return np.linalg.inv(bracket)
            except np.linalg.LinAlgError:
                self.robust_fallbacks += 1
        return np.linalg.inv(info)

    def _posterior_scalar(self, P_pred, Pxz, Pzz, K):
        H = Pxz / P_pred                             # statistically linearised h
        if self.m == 1:
            measured = H * H / float(self._R[0, 0])
        else:
            measured = float(H @ np.linalg.solve(self._R, H))
        info = 1.0 / P_pred + measured
        theta = self._theta
        if theta > 0.0 and self._cap is not None and theta > self._cap * measured:
            theta = self._cap * measured
            self.robust_fallbacks += 1
        if theta > 0.0 and not info - theta > 0.0:
            theta = 0.0
            self.robust_fallbacks += 1
        return 1.0 / (info - theta)
