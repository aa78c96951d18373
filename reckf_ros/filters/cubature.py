r"""Cubature Kalman filters: the CKF baseline and the robust embedded CKF (RECKF).

The fixed API is the one in ``shared/spec/interface.md`` ("The filter core").
The notation follows the paper (Zhang, Yin, Wu, Sensors 2022, 22, 10018) and
filterpy: state ``x`` (n,), covariance ``P`` (n, n), process noise ``Q``,
measurement noise ``R`` (m, m), measurement ``z``, innovation ``y``, its
covariance ``S`` (the paper's :math:`P_{zz}`), normalised innovation squared
``nis``, gain ``K`` (the paper's :math:`W`).

The model is Eq. (8):

.. math::
    x_{k+1} = f(x_k, u_k) + w_k, \qquad z_{k+1} = h(x_{k+1}, u_{k+1}) + v_{k+1}

with ``fx(x, u) -> (n,)`` and ``hx(x, u) -> (m,)`` called once per point,
or, with ``vectorized=True``, ``fx(X, u) -> (k, n)`` and ``hx(X, u) -> (k, m)``
called once with all k points as the rows of ``X``.

Both filters share one time update and one measurement update
(``_CubatureFilter.predict`` / ``update``) for every n and m; they differ in
the point rule, the square root of ``P`` and the covariance update
(the hook ``_posterior``):

==========  =======================================  =========  ===================
filter      rule                                     sqrt(P)    posterior P
==========  =======================================  =========  ===================
``CKF``     third-degree spherical-radial, 2n pts    Cholesky   P - K S K^T
``RECKF``   embedded, 2^n + 1 points (Eq. 11-12 as   U sqrt(S)  Eq. (27), bound r
            ``shared/spec/interface.md`` corrects
            them)
==========  =======================================  =========  ===================

Options beyond the spec: ``points=`` (an injectable
:class:`~reckf_ros.filters.rules.PointRule`, as in filterpy), ``gate=``
(chi-square threshold on the NIS; ``update`` returns False when it refuses),
``vectorized=`` and RECKF's ``inflation_cap=``. Counters:
``innovation_rejections`` (updates the gate refused), ``robust_capped`` (RECKF
updates where the inflation cap clamped the robust term) and ``robust_not_pd``
(RECKF updates whose Eq. 27 bracket was not positive definite, so the
r = inf posterior was taken).

A model linear in the state (:math:`h = H x + c`, f the identity or linear)
is better served by :class:`~reckf_ros.filters.linear.LinearKF`: the same
numbers in closed form (both posteriors, gate and counters), on floats.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from . import _linalg
from ._linalg import (_cholesky, _finite, _inputs, _matrix,
                      _refused, _svd_sqrt, _symmetric, _vector)
from .linear import GateTerm, RobustTerm, information_posterior
from .rules import EmbeddedRule, PointRule, SphericalRadialRule

__all__ = ['CKF', 'RECKF', 'identity']


def identity(x, u=None):
    r"""The random-walk transition :math:`f(x, u) = x` (per point or vectorised alike)."""
    return x


class _CubatureFilter(GateTerm):
    r"""Shared time and measurement update of the cubature filters (Eq. 13-26).

    Every state size n and measurement size m goes through the same
    :meth:`predict` and :meth:`update`; the subclasses choose the point rule,
    the square root of ``P`` and the posterior covariance (:meth:`_posterior`).

    Precomputed from the rule (points :math:`\Xi` (k, n), weights w): the
    weight column, its square root (for exactly symmetric weighted
    covariances, :meth:`_weighted_cov`), :math:`\sum_i w_i \xi_i` and
    :math:`\Xi^T W` (n, k), so that :math:`P_{xz} = \sqrt{P}\,\Xi^T W (Z - \hat z)`
    takes two small products (:math:`\chi_i - \hat x = \sqrt{P}\,\xi_i`).
    """

    def __init__(self, fx: Callable, hx: Callable, x0, P0, Q, R,
                 points: Optional[PointRule], gate: Optional[float] = None,
                 vectorized: bool = False):
        if not (callable(fx) and callable(hx)):
            raise ValueError('fx and hx must be callable')
        x0 = np.asarray(x0, dtype=float)
        n = x0.size if x0.ndim <= 1 else -1
        if n < 1:
            raise ValueError(f'x0 must have shape (n,), got {x0.shape}')
        self._x = _vector('x0', x0, n)
        self._P = _matrix('P0', P0, n, definite=True)
        R = np.asarray(R, dtype=float)
        m = 1 if R.ndim == 0 else R.shape[0]
        self._Q, self._R = _matrix('Q', Q, n, definite=False), _matrix('R', R, m, definite=True)
        self.n, self.m = n, m
        self.fx, self.hx = fx, hx
        self.vectorized = bool(vectorized)
        self.gate = gate                # validated by the property setter
        rule = points if points is not None else self._default_rule(n)
        if not isinstance(rule, PointRule) or rule.n != n:
            raise ValueError(f'points must be a PointRule of dimension {n}')
        self.points = rule
        self._xi = rule.points                         # (k, n)
        self._w = rule.weights                         # (k,)
        self._wcol = rule.weights[:, None]             # (k, 1)
        # sqrt(w) when no weight is negative: sum_i w_i d_i d_i^T = D^T D with
        # D = sqrt(w) d, which numpy forms exactly symmetric (A^T A)
        self._sqrtw = np.sqrt(self._wcol) if (rule.weights >= 0.0).all() else None
        self._wxi = (rule.points * self._wcol).T       # (n, k): Xi^T W
        # sum_i w_i xi_i, exactly rounded (math.fsum): exactly 0 for a symmetric rule
        wxi = rule.points * self._wcol
        wmean = np.array([math.fsum(col) for col in wxi.T.tolist()])
        self._wmean = wmean if wmean.any() else None
        self.y = np.zeros(m)           # innovation z - zhat of the last update call
        self.S = self._R.copy()        # its covariance P_zz (R included)
        self.nis = math.nan            # y^T S^-1 y of the last update call
        self.K = np.zeros((n, m))      # gain W of the last applied update
        self.innovation_rejections = 0  # update calls the gate refused
        self.robust_capped = 0         # RECKF: updates where the inflation cap clamped r^-2
        self.robust_not_pd = 0         # RECKF: updates whose Eq. (27) bracket was not PD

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
    def x_floats(self) -> tuple:
        """``x`` as a tuple of Python floats (as :class:`LinearKF`'s)."""
        return tuple(self._x.tolist())

    @property
    def P_floats(self) -> tuple:
        """``P`` as a tuple of row tuples of Python floats."""
        return tuple(map(tuple, self._P.tolist()))

    @property
    def y_floats(self) -> tuple:
        """``y`` as a tuple of Python floats."""
        return tuple(self.y.tolist())

    @property
    def S_floats(self) -> list:
        """``S`` as rows of Python floats."""
        return self.S.tolist()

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

    def set_noise(self, Q=None, R=None, check: bool = True) -> None:
        """Set ``Q`` and/or ``R``; with ``check=False`` the arrays are taken as given,
        without the setters' validation (shape, finite, symmetric, definite): for a
        caller that builds them so, at every step."""
        if Q is not None:
            self._Q = Q if not check else _matrix('Q', Q, self.n, definite=False)
        if R is not None:
            self._R = R if not check else _matrix('R', R, self.m, definite=True)

    # -- pieces the subclasses choose
    def _default_rule(self, n: int) -> PointRule:
        raise NotImplementedError

    def _sqrt(self, P: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _posterior(self, P_pred, Pxz, Pzz, K):
        """Posterior covariance: ``(P, capped, not_pd)``, the flags for the robust counters."""
        raise NotImplementedError

    # -- helpers
    def _weighted_cov(self, d: np.ndarray) -> np.ndarray:
        """sum_i w_i d_i d_i^T of the rows d_i of d, exactly symmetric."""
        if self._sqrtw is not None:
            ds = d * self._sqrtw
            return ds.T @ ds
        return _symmetric(d.T @ (d * self._wcol))

    def _spread(self, x: np.ndarray, root: np.ndarray) -> np.ndarray:
        """Cubature points chi_i = sqrt(P) xi_i + x, one per row (Eq. 15, 20)."""
        return x + self._xi @ root.T

    def _evaluate(self, func, name: str, X: np.ndarray, u, dim: int) -> np.ndarray:
        """``func`` at every point (row of X): one call on all rows if vectorized."""
        k = X.shape[0]
        if self.vectorized:
            out = np.asarray(func(X, u), dtype=float)
            if out.shape != (k, dim):
                raise ValueError(f'{name} (vectorized) must return shape ({k}, {dim}), '
                                 f'got {out.shape}')
        else:
            out = np.empty((k, dim))
            for i in range(k):
                yi = np.asarray(func(X[i], u), dtype=float)
                if yi.shape != (dim,):
                    raise ValueError(f'{name} must return shape ({dim},), got {yi.shape}')
                out[i] = yi
        if not _finite(out):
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
        weights sum to one; the mean is summed as
        :math:`\hat x + \sum_i w_i (\chi^*_i - \chi_i) + \sqrt{P} \sum_i w_i \xi_i`,
        the same sum, which is exact for an identity f). Raises ``ValueError``
        and changes nothing if ``u`` or ``f`` is not finite or of the wrong
        shape.
        """
        u = _inputs(u)
        x, P = self._x, self._P
        root = self._sqrt(P)
        X = x + self._xi @ root.T                                    # Eq. (15)
        Xs = self._evaluate(self.fx, 'fx', X, u, self.n)             # Eq. (16)
        x = x + self._w @ (Xs - X)                                   # Eq. (17)
        if self._wmean is not None:
            x = x + root @ self._wmean
        self._x, self._P = x, self._weighted_cov(Xs - x) + self._Q    # Eq. (18)

    def update(self, z, u=None) -> bool:
        r"""Measurement update, Eq. (19)-(27), behind an optional innovation gate.

        .. math::
            \chi_i = \sqrt{P^-}\,\xi_i + \hat x^-, \quad Z_i = h(\chi_i, u), \quad
            \hat z = \sum_i w_i Z_i,

            P_{zz} = \sum_i w_i (Z_i - \hat z)(Z_i - \hat z)^T + R, \quad
            P_{xz} = \sum_i w_i (\chi_i - \hat x^-)(Z_i - \hat z)^T,

            y = z - \hat z, \quad \mathrm{NIS} = y^T P_{zz}^{-1} y, \quad
            K = P_{xz} P_{zz}^{-1}, \quad \hat x = \hat x^- + K y

        and the covariance by the subclass (CKF: :math:`P^- - K P_{zz} K^T`;
        RECKF: Eq. 27). :math:`P_{xz}` is formed as
        :math:`\sqrt{P^-}\,\Xi^T W (Z - \hat z)` (:math:`\chi_i - \hat x^- =
        \sqrt{P^-}\xi_i`, the same sum).

        ``y``, ``S`` (:math:`= P_{zz}`) and ``nis`` are set by every call that
        returns. With ``gate`` set and NIS > ``gate`` (or not a number) the
        update is refused: x, P and ``K`` stay, ``innovation_rejections``
        rises, no robust counter moves, and the call returns ``False``;
        otherwise it returns ``True``. Raises ``ValueError`` and changes
        nothing on a non-finite or wrongly shaped ``z`` or ``u``, a bad ``h``
        or a non-finite result.
        """
        try:
            y, S, nis, new = self._update(_vector('z', z, self.m), _inputs(u))
        except np.linalg.LinAlgError as err:
            raise ValueError(f'update failed ({err}); state kept') from None
        self.y, self.S, self.nis = y, S, nis
        if new is None:
            self.innovation_rejections += 1
            return False
        self._x, self._P, self.K, capped, not_pd = new
        self.robust_capped += capped
        self.robust_not_pd += not_pd
        return True

    def _update(self, z: np.ndarray, u):
        """:meth:`update`'s equations.

        Returns (y, S, nis, None) when the gate refuses, else
        (y, S, nis, (x, P, K, capped, not_pd)).
        """
        x, P = self._x, self._P
        zhat, Pzz, Pxz = self._cubature_moments(x, P, u)             # Eq. (20)-(24)
        y = z - zhat
        if self.m == 1:                                              # Eq. (25), NIS
            K = Pxz / Pzz
            nis = float(y[0] * y[0] / Pzz[0, 0])
        else:
            sol = _linalg._SOLVE(Pzz, np.hstack((Pxz.T, y[:, None])))
            K = sol[:, :-1].T
            nis = float(y @ sol[:, -1])
        if _refused(self._gate, nis):
            return y, Pzz, nis, None
        x_new = x + K @ y                                            # Eq. (26)
        P_new, capped, not_pd = self._posterior(P, Pxz, Pzz, K)      # Eq. (27) / CKF
        P_new = _symmetric(P_new)
        if not (_finite(x_new) and _finite(P_new) and min(P_new.diagonal().tolist()) > 0.0):
            raise ValueError('update produced a non-finite or non-positive state; state kept')
        return y, Pzz, nis, (x_new, P_new, K, capped, not_pd)

    def _cubature_moments(self, x: np.ndarray, P: np.ndarray, u):
        """Predicted measurement, its covariance and the cross-covariance from the
        cubature points, Eq. (20)-(24): (zhat (m,), P_zz (m, m), P_xz (n, m))."""
        root = self._sqrt(P)
        X = x + self._xi @ root.T                                    # Eq. (20)
        Z = self._evaluate(self.hx, 'hx', X, u, self.m)              # Eq. (21)
        zhat = self._w @ Z                                           # Eq. (22)
        dz = Z - zhat
        Pzz = self._weighted_cov(dz) + self._R                       # Eq. (23)
        Pxz = root @ (self._wxi @ dz)                                # Eq. (24)
        return zhat, Pzz, Pxz

    def __repr__(self) -> str:
        return f'{type(self).__name__}(x={self._x}, P={self._P.tolist()})'


class CKF(_CubatureFilter):
    r"""Cubature Kalman filter: third-degree spherical-radial rule, 2n points.

    ``CKF(fx, hx, x0, P0, Q, R)`` as ``shared/spec/interface.md`` fixes it;
    optional ``points=`` (a :class:`PointRule`), ``gate=`` (chi-square
    threshold on the NIS, see :meth:`update`) and ``vectorized=`` (``fx(X, u)``
    and ``hx(X, u)`` take all points as a (k, n) array and return (k, n) /
    (k, m)).

    Square root: Cholesky factor of ``P`` (any square root is valid for this
    rule; the SVD one if Cholesky fails). Posterior covariance:
    :math:`P = P^- - K P_{zz} K^T`, computed as :math:`P^- - K P_{xz}^T`
    (equal, since :math:`K P_{zz} = P_{xz}`). ``robust_capped`` and
    ``robust_not_pd`` stay 0.
    """

    def __init__(self, fx, hx, x0, P0, Q, R, points: Optional[PointRule] = None,
                 gate: Optional[float] = None, vectorized: bool = False):
        super().__init__(fx, hx, x0, P0, Q, R, points, gate, vectorized)

    def _default_rule(self, n):
        return SphericalRadialRule(n)

    def _sqrt(self, P):
        if P.shape[0] == 1:
            return np.sqrt(P)
        L = _cholesky(P)
        return L if L is not None else _svd_sqrt(P)

    def _posterior(self, P_pred, Pxz, Pzz, K):
        return P_pred - K @ Pxz.T, False, False


class RECKF(RobustTerm, _CubatureFilter):
    r"""Robust embedded cubature Kalman filter (the paper's RECKF).

    ``RECKF(fx, hx, x0, P0, Q, R, rho=..., r=...)`` as
    ``shared/spec/interface.md`` fixes it; optional ``points=``,
    ``inflation_cap=``, ``gate=`` and ``vectorized=`` (see :class:`CKF`).

    Points: :class:`EmbeddedRule` with free parameter ``rho``; square root
    :math:`U\sqrt{S}` of the SVD :math:`P = U S V^T` (Eq. 13-15, 19-20 as
    ``shared/spec/interface.md`` corrects them; computed with ``eigh``, see
    :func:`_svd_sqrt`). Posterior covariance, Eq. (27):

    .. math::
        P = \left(P^{-,-1} + P^{-,-1} P_{xz} R^{-1} P_{xz}^T P^{-,-1} - r^{-2} I_n\right)^{-1}

    :math:`H = P_{xz}^T P^{-,-1}` is the statistically linearised measurement
    matrix, so the first two terms are the information form of the Kalman
    update and :math:`-r^{-2} I` the H-infinity inflation with bound ``r``.
    ``r = math.inf`` removes it (the plain embedded CKF in information form).

    **Bracket not positive definite.** When it is not (``r`` too small for
    the current ``P``), that step drops the robust term and takes the
    ``r = inf`` posterior :math:`(P^{-,-1} + H^T R^{-1} H)^{-1}` (symmetric
    positive definite, no larger than the prior) and increments
    ``robust_not_pd``. Note that Eq. (27) itself inflates P without bound
    as the bracket nears singular (P grows as :math:`1/(\lambda_{min} - r^{-2})`)
    and, with a fixed r, removes :math:`r^{-2}` of information at every update
    however little the measurement brings.

    **Inflation cap** (``inflation_cap=c``, off by default: the paper's
    Eq. 27). With ``0 < c <= 1`` the term is limited to a fraction of the
    information the measurement brings,
    :math:`\theta = \min(r^{-2}, c\,\lambda_{min}(H^T R^{-1} H))` in place
    of :math:`r^{-2}`; each step where the cap clamps increments
    ``robust_capped``. An update then never increases P (the bracket is at
    least :math:`P^{-,-1}`, so it is always PD), and a weakly informative
    measurement cannot pump P up; for n = 1 the robust step is an R inflated
    by at most :math:`1/(1-c)`. For m < n the measured information
    :math:`H^T R^{-1} H` has rank m < n, its smallest eigenvalue is 0, and
    the cap switches the term off (counted as capped).
    """

    def __init__(self, fx, hx, x0, P0, Q, R, rho: float = 1.5, r: float = math.inf,
                 points: Optional[PointRule] = None, inflation_cap: Optional[float] = None,
                 gate: Optional[float] = None, vectorized: bool = False):
        self._rule_rho = rho
        self.r = r                      # validated by the property setter
        self.inflation_cap = inflation_cap
        super().__init__(fx, hx, x0, P0, Q, R, points, gate, vectorized)
        self.rho = getattr(self.points, 'rho', None)

    def _default_rule(self, n):
        return EmbeddedRule(n, self._rule_rho)

    def _sqrt(self, P):
        return _svd_sqrt(P)

    def _posterior(self, P_pred, Pxz, Pzz, K):
        # Eq. (27) as the linear filter computes it (one implementation, on floats)
        P, capped, not_pd = information_posterior(P_pred.tolist(), Pxz.tolist(),
                                                  self._R.tolist(), self._theta, self._cap)
        return np.array(P), capped, not_pd
