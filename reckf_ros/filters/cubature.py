r"""Cubature Kalman filters: the CKF baseline and the robust embedded CKF (RECKF).

Pure numpy and the standard library (no ROS); the fixed API is the one in
``shared/spec/interface.md`` ("The filter core"). The notation follows the
paper (Zhang, Yin, Wu, Sensors 2022, 22, 10018) and filterpy: state ``x``
(n,), covariance ``P`` (n, n), process noise ``Q``, measurement noise ``R``
(m, m), measurement ``z``, innovation ``y``, its covariance ``S`` (the
paper's :math:`P_{zz}`), normalised innovation squared ``nis``, gain ``K``
(the paper's :math:`W`).

The model is Eq. (8):

.. math::
    x_{k+1} = f(x_k, u_k) + w_k, \qquad z_{k+1} = h(x_{k+1}, u_{k+1}) + v_{k+1}

with ``fx(x, u) -> (n,)`` and ``hx(x, u) -> (m,)`` called once per point,
or, with ``vectorized=True``, ``fx(X, u) -> (k, n)`` and ``hx(X, u) -> (k, m)``
called once with all k points as the rows of ``X``.

Both filters share one time update and one measurement update
(``_CubatureFilter.predict`` / ``update``) for every n and m; they differ in
the point rule, the square root of ``P`` and the covariance update:

==========  =======================================  =========  ===================
filter      rule                                     sqrt(P)    posterior P
==========  =======================================  =========  ===================
``CKF``     third-degree spherical-radial, 2n pts    Cholesky   P - K S K^T
``RECKF``   embedded, 2^n + 1 points (Eq. 11-12 as   U sqrt(S)  Eq. (27), bound r
            ``shared/spec/interface.md`` corrects
            them)
==========  =======================================  =========  ===================

Options beyond the spec: ``points=`` (an injectable :class:`PointRule`, as in
filterpy), ``gate=`` (chi-square threshold on the NIS; ``update`` returns
False when it refuses), ``vectorized=``, ``hx_linear=`` (a measurement
linear in the state, :math:`h(x, u) = H(u)\,x + c(u)`: the update's
:math:`\hat z, P_{zz}, P_{xz}` in their exact closed form instead of the
points; ``hx`` stays the model and must agree with it), and RECKF's
``inflation_cap=``.
Counters: ``innovation_rejections`` (updates the gate refused),
``robust_capped`` (RECKF updates where the inflation cap clamped the robust
term) and ``robust_not_pd`` (RECKF updates whose Eq. 27 bracket was not
positive definite, so the r = inf posterior was taken).

Speed: the rule's weighted products are precomputed, the small linear
algebra calls numpy's LAPACK kernels without the ``np.linalg`` wrappers
(:func:`_lapack_kernels`), and n = 1 runs the same lines on Python floats
(predict for every m, update for m = 1), as do the ``hx_linear`` updates
for n, m <= 2 and the identity predict for n <= 2; those branches keep the
state as tuples of floats and build the arrays only when read (``x_floats``,
``P_floats``, ``y_floats`` read it without them).
``test/test_filters_paths.py`` and ``test/test_filters_state.py`` check
them against the array code.
"""
from __future__ import annotations

import math
from operator import mul, sub
from typing import Callable, Optional

import numpy as np

from . import _linalg
from ._linalg import (
    _vector, _matrix, _vector_floats,
    _smallest_eigenvalue, _finite, _inputs, _rows, _tuples, _add_rows, _inv, _inv2_floats,
    _inv2_rows, _mul22, _mul22_t, _mul22_tn, _smallest_eigenvalue_rows,
    _inv2_symmetric_rows, _symmetric_rows, _bracket_rows, _cholesky, _symmetric, _svd_sqrt)
from .rules import EmbeddedRule, PointRule, SphericalRadialRule

__all__ = ['CKF', 'RECKF', 'identity']


def identity(x, u=None):
    r"""The random-walk transition :math:`f(x, u) = x` (per point or vectorised alike).

    Passed as ``fx``, the filters recognise it and take the cubature time
    update's closed form: with :math:`\chi^*_i = \chi_i = \sqrt{P}\,\xi_i + \hat x`,
    Eq. (17)-(18) give :math:`\hat x^- = \hat x` and
    :math:`P^- = \sqrt{P}\,(\sum_i w_i \xi_i \xi_i^T)\sqrt{P}^T + Q = P + Q`
    exactly, since every rule here integrates the second moments exactly
    (:math:`\sum_i w_i \xi_i \xi_i^T = I`); the point evaluation would only add
    round-off (``test/test_filters_paths.py`` compares the two).
    """
    return x


# ------------------------------------------------------------------ filters

def _array(name: str, check: Optional[Callable] = None) -> property:
    """A filter attribute held as a numpy array or, as a float branch leaves it, as
    (nested) tuples of floats: made the array, once, when read (so a step builds only
    the arrays its caller reads). A write goes through ``check(filter, value)``
    (None: taken as given)."""
    slot = '_' + name

    def get(f):
        a = f.__dict__[slot]
        if a.__class__ is not np.ndarray:
            a = f.__dict__[slot] = np.array(a)
        return a

    def set_(f, value):
        f.__dict__[slot] = value if check is None else check(f, value)

    return property(get, set_)


class _CubatureFilter:
    r"""Shared time and measurement update of the cubature filters (Eq. 13-26).

    Every state size n and measurement size m goes through the same
    :meth:`predict` and :meth:`update` (array code); the 1x1 cases of its
    helpers are the same formula (reciprocal for inverse, division for solve,
    no symmetrisation). Small branches run the same lines on Python floats:
    :meth:`_predict_1` (n = 1), :meth:`_update_1` (n = m = 1) and the
    ``hx_linear`` updates for n, m <= 2, with the subclass's ``_posterior_<n><m>``;
    ``test/test_filters_paths.py`` checks them against the array code. The
    subclasses choose the point rule, the square root of ``P`` and the
    posterior covariance (:meth:`_posterior`).

    The float branches leave ``x``, ``P``, ``y``, ``S`` and ``K`` as tuples
    (:func:`_array`: an array once read) and read ``Q`` and ``R`` from rows of
    floats taken when they are set (dropped when the array is read, which the
    caller may then write into).

    Precomputed from the rule (points :math:`\Xi` (k, n), weights w): the
    weight column, its square root (for exactly symmetric weighted
    covariances, :meth:`_weighted_cov`), :math:`\sum_i w_i \xi_i` and
    :math:`\Xi^T W` (n, k), so that :math:`P_{xz} = \sqrt{P}\,\Xi^T W (Z - \hat z)`
    takes two small products (:math:`\chi_i - \hat x = \sqrt{P}\,\xi_i`).
    """

    def __init__(self, fx: Callable, hx: Callable, x0, P0, Q, R,
                 points: Optional[PointRule], gate: Optional[float] = None,
                 vectorized: bool = False, hx_linear: Optional[Callable] = None):
        if not (callable(fx) and callable(hx)):
            raise ValueError('fx and hx must be callable')
        if hx_linear is not None and not callable(hx_linear):
            raise ValueError('hx_linear must be callable or None')
        self.hx_linear = hx_linear
        x0 = np.asarray(x0, dtype=float)
        n = x0.size if x0.ndim <= 1 else -1
        if n < 1:
            raise ValueError(f'x0 must have shape (n,), got {x0.shape}')
        self._x = _vector('x0', x0, n)
        self._P = _matrix('P0', P0, n, definite=True)
        R = np.asarray(R, dtype=float)
        m = 1 if R.ndim == 0 else R.shape[0]
        self._set_noise(_matrix('Q', Q, n, definite=False), _matrix('R', R, m, definite=True))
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
        # n = 1 runs predict (and, with m = 1, update) on Python floats, line for
        # line the array code; False forces the array code (the tests compare both)
        self._floats = n == 1
        # n = 2, m = 1 with hx_linear (the mass filter) updates on Python floats too;
        # False forces the array code (the tests compare both)
        self._floats_linear_21 = n == 2 and m == 1
        # and n = 1, m = 2 / n = m = 2 with hx_linear (the CG filter without / with its
        # height)
        self._floats_linear_12 = n == 1 and m == 2
        self._floats_linear_22 = n == 2 and m == 2
        if n == 1:
            self._xi1 = rule.points[:, 0].tolist()
            self._w1 = rule.weights.tolist()
            self._wxi1 = self._wxi[0].tolist()
        self._eye = np.eye(n)
        # predict with fx=identity is P + Q (see identity); False forces the cubature
        # points (the tests compare both)
        self._closed_form_identity = True
        self.y = np.zeros(m)           # innovation z - zhat of the last update call
        self.S = self._R.copy()        # its covariance P_zz (R included)
        self.nis = math.nan            # y^T S^-1 y of the last update call
        self.K = np.zeros((n, m))      # gain W of the last applied update
        self.innovation_rejections = 0  # update calls the gate refused
        self.robust_capped = 0         # RECKF: updates where the inflation cap clamped r^-2
        self.robust_not_pd = 0         # RECKF: updates whose Eq. (27) bracket was not PD

    # -- state, read and write (validated: a bad value changes nothing)
    x = _array('x', lambda f, value: _vector('x', value, f.n))
    P = _array('P', lambda f, value: _matrix('P', value, f.n, definite=True))
    # -- the last update call's innovation, its covariance and the last applied gain
    y, S, K = _array('y'), _array('S'), _array('K')

    @property
    def x_floats(self) -> tuple:
        """``x`` as a tuple of Python floats, without building the array (for a caller
        that reads an entry or two at every step)."""
        x = self._x
        return x if x.__class__ is tuple else tuple(x.tolist())

    @property
    def P_floats(self) -> tuple:
        """``P`` as a tuple of row tuples of Python floats, as :attr:`x_floats`."""
        P = self._P
        return P if P.__class__ is tuple else _tuples(P)

    @property
    def y_floats(self) -> tuple:
        """``y`` as a tuple of Python floats, as :attr:`x_floats`."""
        y = self._y
        return y if y.__class__ is tuple else tuple(_rows(y))

    @property
    def Q(self) -> np.ndarray:
        self._Ql = None                # the caller may write into it: read it at use
        return self._Q

    @Q.setter
    def Q(self, value):
        self._set_noise(_matrix('Q', value, self.n, definite=False), None)

    @property
    def R(self) -> np.ndarray:
        self._Rl = None                # as Q
        return self._R

    @R.setter
    def R(self, value):
        self._set_noise(None, _matrix('R', value, self.m, definite=True))

    def set_noise(self, Q=None, R=None, check: bool = True) -> None:
        """Set ``Q`` and/or ``R``; with ``check=False`` the arrays are taken as given,
        without the setters' validation (shape, finite, symmetric, definite): for a
        caller that builds them so, at every step (the estimators' diagonal noises),
        and leaves them be (the filter reads their values as at this call)."""
        if check:
            if Q is not None:
                self.Q = Q
            if R is not None:
                self.R = R
            return
        self._set_noise(Q, R)

    def _set_noise(self, Q, R) -> None:
        """Q and R, and their rows of floats for the float branches."""
        if Q is not None:
            self._Q, self._Ql = Q, _rows(Q)
        if R is not None:
            self._R, self._Rl = R, _rows(R)

    def _Q_rows(self) -> list:
        """Q as rows of floats (taken when set; read again once the array was handed out)."""
        return self._Ql or self._Q.tolist()

    def _R_rows(self) -> list:
        """R as rows of floats, as :meth:`_Q_rows`."""
        return self._Rl or self._R.tolist()

    @property
    def gate(self) -> Optional[float]:
        """Chi-square threshold on the NIS, or None (no gate: every update applied)."""
        return self._gate

    @gate.setter
    def gate(self, value):
        if value is not None:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f'gate must be None or a number, got {value!r}') from None
            if math.isnan(value) or not value > 0.0:
                raise ValueError(f'gate must be None or a chi-square threshold > 0, got {value}')
        self._gate = value

    # -- pieces the subclasses choose
    def _default_rule(self, n: int) -> PointRule:
        raise NotImplementedError

    def _sqrt(self, P: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _posterior(self, P_pred, Pxz, Pzz, K):
        """Posterior covariance: ``(P, capped, not_pd)``, the flags for the robust counters."""
        raise NotImplementedError

    def _posterior_1(self, P_pred: float, Pxz: float, Pzz: float, K: float):
        """:meth:`_posterior` for n = m = 1 on Python floats."""
        raise NotImplementedError

    def _posterior_22(self, P_pred, Pxz, Pzz, K):
        """:meth:`_posterior` for n = m = 2 on Python floats (2x2 matrices as rows); P
        exactly symmetric."""
        raise NotImplementedError

    def _posterior_12(self, P_pred: float, Pxz, Pzz, K) -> tuple:
        """:meth:`_posterior` for n = 1, m = 2 on Python floats (``Pxz``, ``K`` pairs,
        ``Pzz`` rows); P a float."""
        raise NotImplementedError

    def _posterior_21(self, P_pred, Pxz, Pzz: float, K):
        """:meth:`_posterior` for n = 2, m = 1 on Python floats: ``P_pred`` rows
        ((p00, p01), (p10, p11)), ``Pxz`` and ``K`` pairs; P as rows of floats,
        exactly symmetric."""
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
        shape. n = 1 runs the same lines on Python floats (:meth:`_predict_1`);
        ``fx`` = :func:`identity` takes the closed form :math:`P^- = P + Q`
        (on Python floats for n <= 2).
        """
        u = _inputs(u)
        if self.fx is identity and self._closed_form_identity:
            # x- = x; P + Q of two symmetric: symmetric
            if self.n <= 2:
                self._P = _add_rows(_rows(self._P), self._Q_rows())
            else:
                self._P = self.P + self._Q
            return
        if self._floats:
            return self._predict_1(u)
        x, P = self.x, self.P
        root = self._sqrt(P)
        X = x + self._xi @ root.T                                    # Eq. (15)
        Xs = self._evaluate(self.fx, 'fx', X, u, self.n)             # Eq. (16)
        x = x + self._w @ (Xs - X)                                   # Eq. (17)
        if self._wmean is not None:
            x = x + root @ self._wmean
        self._x, self._P = x, self._weighted_cov(Xs - x) + self._Q    # Eq. (18)

    def _predict_1(self, u) -> None:
        """:meth:`predict` for n = 1, line for line on Python floats."""
        (x,), ((p,),) = _rows(self._x), _rows(self._P)
        s = math.sqrt(p)
        X = [x + s * xi for xi in self._xi1]                         # Eq. (15)
        Xs = self._evaluate(self.fx, 'fx', np.array(X)[:, None], u, 1)[:, 0].tolist()
        xm = x + sum(map(mul, self._w1, map(sub, Xs, X)))           # Eq. (17)
        if self._wmean is not None:
            xm += s * float(self._wmean[0])
        d = [a - xm for a in Xs]
        P = sum(map(mul, self._w1, map(mul, d, d))) + self._Q_rows()[0][0]
        self._x, self._P = (xm,), ((P,),)                            # Eq. (18)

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
        or a non-finite result. n = m = 1 (the paper's mass filter) runs the
        same lines on Python floats (:meth:`_update_1`), and so do n = 2, m = 1,
        n = 1, m = 2 and n = m = 2 with ``hx_linear`` (the mass filter,
        :meth:`_update_linear_21`; the CG filter, :meth:`_update_linear_12`
        and :meth:`_update_linear_22`).

        With ``hx_linear`` (a measurement linear in the state) the moments
        :math:`\hat z, P_{zz}, P_{xz}` come from their closed form
        (:meth:`_linear_moments`, exact for a linear h) instead of the points
        (:meth:`_cubature_moments`); everything after them, gate, gain and
        the subclass's posterior (RECKF's Eq. 27 included), is the same code.
        """
        if self.hx_linear is None:
            branch = self._update_1 if self._floats and self.m == 1 else None
        elif self._floats_linear_21:
            branch = self._update_linear_21
        elif self._floats_linear_22:
            branch = self._update_linear_22
        elif self._floats_linear_12:
            branch = self._update_linear_12
        else:
            branch = None
        try:
            if branch is None:
                y, S, nis, new = self._update_nm(_vector('z', z, self.m), _inputs(u))
            else:
                y, S, nis, new = branch(_vector_floats('z', z, self.m), _inputs(u))
        except np.linalg.LinAlgError as err:
            raise ValueError(f'update failed ({err}); state kept') from None
        self._y, self._S, self.nis = y, S, nis
        if new is None:
            self.innovation_rejections += 1
            return False
        self._x, self._P, self._K, capped, not_pd = new
        self.robust_capped += capped
        self.robust_not_pd += not_pd
        return True

    def _refuses(self, nis: float) -> bool:
        """The gate: NIS above the threshold (or NaN) refuses the update."""
        return self._gate is not None and not nis <= self._gate

    def _update_nm(self, z: np.ndarray, u):
        """:meth:`update`'s equations.

        Returns (y, S, nis, None) when the gate refuses, else
        (y, S, nis, (x, P, K, capped, not_pd)).
        """
        x, P = self.x, self.P
        if self.hx_linear is None:
            zhat, Pzz, Pxz = self._cubature_moments(x, P, u)         # Eq. (20)-(24)
        else:
            zhat, Pzz, Pxz = self._linear_moments(x, P, u)
        y = z - zhat
        if self.m == 1:                                              # Eq. (25), NIS
            K = Pxz / Pzz
            nis = float(y[0] * y[0] / Pzz[0, 0])
        elif self.m == 2 and (Si := _inv2_floats(Pzz)) is not None:
            # K = Pxz Pzz^-1, NIS = y^T Pzz^-1 y with the 2x2 inverse in closed form
            K = Pxz @ np.array(Si)
            y0, y1 = y.tolist()
            (s00, s01), (s10, s11) = Si
            nis = y0 * (s00 * y0 + s01 * y1) + y1 * (s10 * y0 + s11 * y1)
        else:
            sol = _linalg._SOLVE(Pzz, np.hstack((Pxz.T, y[:, None])))
            K = sol[:, :-1].T
            nis = float(y @ sol[:, -1])
        if self._refuses(nis):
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

    def _linear_moments(self, x: np.ndarray, P: np.ndarray, u):
        r"""Eq. (22)-(24) for a measurement linear in the state, in closed form.

        With ``hx_linear(u) -> (H, c)`` such that :math:`h(x, u) = H x + c`
        for every x (``u`` as ``hx`` gets it; H (m, n) and c (m,) arrays or
        lists, c may be a number), the cubature sums are exact: the rule's weights sum to
        one, its first moments vanish and its second moments are the identity
        (:math:`\sum_i w_i \xi_i = 0`, :math:`\sum_i w_i \xi_i \xi_i^T = I`,
        true of every rule here), so with :math:`\chi_i - \hat x^- = \sqrt{P^-}\xi_i`

        .. math::
            \hat z = H \hat x^- + c, \qquad
            P_{zz} = H P^- H^T + R, \qquad P_{xz} = P^- H^T

        the same numbers as the point evaluation to round-off
        (``test/test_filters_paths.py``), without spreading the points.
        """
        H, c = self.hx_linear(u)
        H = np.asarray(H, dtype=float)
        if H.shape != (self.m, self.n):
            raise ValueError(f'hx_linear must return H of shape ({self.m}, {self.n}), '
                             f'got {H.shape}')
        zhat = H @ x + c                                             # Eq. (22)
        if zhat.shape != (self.m,) or not (_finite(H) and _finite(zhat)):
            raise ValueError('hx_linear returned a non-finite or wrongly shaped H or c')
        Pxz = P @ H.T                                                # Eq. (24)
        Pzz = _symmetric(H @ Pxz) + self._R                          # Eq. (23)
        return zhat, Pzz, Pxz

    def _linear_rows(self, u) -> tuple[list, list]:
        """``hx_linear(u)`` for the float branches: H as m rows of n numbers and c as
        m numbers (lists are taken as they are, arrays and a scalar c converted);
        ``ValueError`` for another shape."""
        H, c = self.hx_linear(u)
        if H.__class__ is not list:
            H = np.asarray(H, dtype=float).tolist()
        if c.__class__ is not list:
            c = np.broadcast_to(np.asarray(c, dtype=float), (self.m,)).tolist()
        m, n = self.m, self.n
        # m <= 2 here: the first and the last row are all the rows
        if not (len(H) == m and len(c) == m and len(H[0]) == n and len(H[-1]) == n):
            raise ValueError(f'hx_linear must return H of shape ({m}, {n}) and c of ({m},)')
        return H, c

    def _update_linear_21(self, z: list, u):
        """:meth:`_update_nm` with :meth:`_linear_moments` for n = 2, m = 1, line for
        line on Python floats (``H = [h0, h1]``, ``P`` symmetric 2x2)."""
        ((h0, h1),), (c,) = self._linear_rows(u)
        x0, x1 = _rows(self._x)
        P = (p00, p01), (p10, p11) = _rows(self._P)
        zhat = h0 * x0 + h1 * x1 + c                                 # Eq. (22)
        if not math.isfinite(zhat):
            raise ValueError('hx_linear returned a non-finite H or c')
        pxz0, pxz1 = p00 * h0 + p01 * h1, p10 * h0 + p11 * h1        # Eq. (24): P H^T
        Pzz = h0 * pxz0 + h1 * pxz1 + self._R_rows()[0][0]           # Eq. (23)
        y = z[0] - zhat
        K0, K1, nis = pxz0 / Pzz, pxz1 / Pzz, y * y / Pzz            # Eq. (25), NIS
        if self._refuses(nis):
            return (y,), ((Pzz,),), nis, None
        x_new = (x0 + K0 * y, x1 + K1 * y)                           # Eq. (26)
        P_new, capped, not_pd = self._posterior_21(P, (pxz0, pxz1), Pzz, (K0, K1))  # (27) / CKF
        (a, b), (_, d) = P_new                                       # symmetric by construction
        if not (math.isfinite(x_new[0] + x_new[1] + a + b + d) and a > 0.0 and d > 0.0):
            raise ValueError('update produced a non-finite or non-positive state; state kept')
        return (y,), ((Pzz,),), nis, (x_new, P_new, ((K0,), (K1,)), capped, not_pd)

    def _update_linear_12(self, z: list, u):
        """:meth:`_update_nm` with :meth:`_linear_moments` for n = 1, m = 2, line for
        line on Python floats (``H = [[h0], [h1]]``); falls back to the array code
        when P_zz is not positive definite."""
        ((h0,), (h1,)), (c0, c1) = self._linear_rows(u)
        (x,), ((p,),) = _rows(self._x), _rows(self._P)
        zhat = (h0 * x + c0, h1 * x + c1)                            # Eq. (22)
        if not math.isfinite(zhat[0] + zhat[1]):
            raise ValueError('hx_linear returned a non-finite H or c')
        Pxz = (p * h0, p * h1)                                       # Eq. (24): P H^T
        off = 0.5 * (h0 * Pxz[1] + h1 * Pxz[0])
        (r00, r01), (r10, r11) = self._R_rows()
        Pzz = (h0 * Pxz[0] + r00, off + r01), (off + r10, h1 * Pxz[1] + r11)  # Eq. (23)
        Si = _inv2_rows(Pzz)
        if Si is None:                                               # as the array code
            return self._update_nm(np.array(z), u)
        y0, y1 = z[0] - zhat[0], z[1] - zhat[1]
        (s00, s01), (s10, s11) = Si
        K = (Pxz[0] * s00 + Pxz[1] * s10, Pxz[0] * s01 + Pxz[1] * s11)  # Eq. (25), NIS
        nis = y0 * (s00 * y0 + s01 * y1) + y1 * (s10 * y0 + s11 * y1)
        if self._refuses(nis):
            return (y0, y1), Pzz, nis, None
        x_new = x + (K[0] * y0 + K[1] * y1)                          # Eq. (26)
        P_new, capped, not_pd = self._posterior_12(p, Pxz, Pzz, K)   # Eq. (27) / CKF
        if not (math.isfinite(x_new) and math.isfinite(P_new) and P_new > 0.0):
            raise ValueError('update produced a non-finite or non-positive state; state kept')
        return (y0, y1), Pzz, nis, ((x_new,), ((P_new,),), (K,), capped, not_pd)

    def _update_linear_22(self, z: list, u):
        """:meth:`_update_nm` with :meth:`_linear_moments` for n = m = 2, line for line
        on Python floats (2x2 matrices as rows, :func:`_mul22`); falls back to the
        array code when P_zz is not positive definite."""
        H, (c0, c1) = self._linear_rows(u)
        x0, x1 = _rows(self._x)
        P = _rows(self._P)
        zhat = (H[0][0] * x0 + H[0][1] * x1 + c0, H[1][0] * x0 + H[1][1] * x1 + c1)  # Eq. (22)
        if not math.isfinite(zhat[0] + zhat[1]):
            raise ValueError('hx_linear returned a non-finite H or c')
        Pxz = _mul22_t(P, H)                                         # Eq. (24): P H^T
        (a, b), (c_, d) = _symmetric_rows(_mul22(H, Pxz))
        (r00, r01), (r10, r11) = self._R_rows()
        Pzz = (a + r00, b + r01), (c_ + r10, d + r11)                # Eq. (23)
        Si = _inv2_rows(Pzz)
        if Si is None:                                               # as the array code
            return self._update_nm(np.array(z), u)
        y0, y1 = z[0] - zhat[0], z[1] - zhat[1]
        K = _mul22(Pxz, Si)                                          # Eq. (25), NIS
        (s00, s01), (s10, s11) = Si
        nis = y0 * (s00 * y0 + s01 * y1) + y1 * (s10 * y0 + s11 * y1)
        if self._refuses(nis):
            return (y0, y1), Pzz, nis, None
        x_new = (x0 + (K[0][0] * y0 + K[0][1] * y1), x1 + (K[1][0] * y0 + K[1][1] * y1))  # (26)
        P_new, capped, not_pd = self._posterior_22(P, Pxz, Pzz, K)   # Eq. (27) / CKF
        (a, b), (_, d) = P_new                                       # symmetric by construction
        if not (math.isfinite(x_new[0] + x_new[1] + a + b + d) and a > 0.0 and d > 0.0):
            raise ValueError('update produced a non-finite or non-positive state; state kept')
        return (y0, y1), Pzz, nis, (x_new, P_new, K, capped, not_pd)

    def _update_1(self, z: list, u):
        """:meth:`_update_nm` for n = m = 1, line for line on Python floats."""
        (x,), ((P,),) = _rows(self._x), _rows(self._P)
        s = math.sqrt(P)
        X = x + self._xi * s                                         # Eq. (20)
        Z = self._evaluate(self.hx, 'hx', X, u, 1)[:, 0].tolist()    # Eq. (21)
        w = self._w1
        zhat = sum(map(mul, w, Z))                                   # Eq. (22)
        dz = [zi - zhat for zi in Z]
        Pzz = sum(map(mul, w, map(mul, dz, dz))) + self._R_rows()[0][0]  # Eq. (23)
        Pxz = s * sum(map(mul, self._wxi1, dz))                      # Eq. (24)
        y = z[0] - zhat
        K, nis = Pxz / Pzz, y * y / Pzz                              # Eq. (25), NIS
        if self._refuses(nis):
            return (y,), ((Pzz,),), nis, None
        x_new = x + K * y                                            # Eq. (26)
        P_new, capped, not_pd = self._posterior_1(P, Pxz, Pzz, K)    # Eq. (27) / CKF
        if not (math.isfinite(x_new) and math.isfinite(P_new) and P_new > 0.0):
            raise ValueError('update produced a non-finite or non-positive state; state kept')
        return (y,), ((Pzz,),), nis, ((x_new,), ((P_new,),), ((K,),), capped, not_pd)

    def __repr__(self) -> str:
        return f'{type(self).__name__}(x={self.x}, P={_rows(self._P)})'


class CKF(_CubatureFilter):
    r"""Cubature Kalman filter: third-degree spherical-radial rule, 2n points.

    ``CKF(fx, hx, x0, P0, Q, R)`` as ``shared/spec/interface.md`` fixes it;
    optional ``points=`` (a :class:`PointRule`), ``gate=`` (chi-square
    threshold on the NIS, see :meth:`update`), ``vectorized=`` (``fx(X, u)``
    and ``hx(X, u)`` take all points as a (k, n) array and return (k, n) /
    (k, m)) and ``hx_linear=`` (``hx_linear(u) -> (H, c)`` with
    :math:`h(x, u) = H x + c` for every x: the update's moments in closed
    form, see :meth:`_CubatureFilter._linear_moments`).

    Square root: Cholesky factor of ``P`` (any square root is valid for this
    rule; the SVD one if Cholesky fails). Posterior covariance:
    :math:`P = P^- - K P_{zz} K^T`, computed as :math:`P^- - K P_{xz}^T`
    (equal, since :math:`K P_{zz} = P_{xz}`). ``robust_capped`` and
    ``robust_not_pd`` stay 0.
    """

    def __init__(self, fx, hx, x0, P0, Q, R, points: Optional[PointRule] = None,
                 gate: Optional[float] = None, vectorized: bool = False,
                 hx_linear: Optional[Callable] = None):
        super().__init__(fx, hx, x0, P0, Q, R, points, gate, vectorized, hx_linear)

    def _default_rule(self, n):
        return SphericalRadialRule(n)

    def _sqrt(self, P):
        if P.shape[0] == 1:
            return np.sqrt(P)
        L = _cholesky(P)
        return L if L is not None else _svd_sqrt(P)

    def _posterior(self, P_pred, Pxz, Pzz, K):
        return P_pred - K @ Pxz.T, False, False

    def _posterior_1(self, P_pred, Pxz, Pzz, K):
        return P_pred - K * Pxz, False, False

    def _posterior_12(self, P_pred, Pxz, Pzz, K):
        return P_pred - (K[0] * Pxz[0] + K[1] * Pxz[1]), False, False   # P - K Pxz^T

    def _posterior_22(self, P_pred, Pxz, Pzz, K):
        (p00, p01), (p10, p11) = P_pred
        (k00, k01), (k10, k11) = _mul22_t(K, Pxz)                     # K Pxz^T
        off = 0.5 * ((p01 - k01) + (p10 - k10))                        # P - K Pxz^T, symmetrised
        return ((p00 - k00, off), (off, p11 - k11)), False, False

    def _posterior_21(self, P_pred, Pxz, Pzz, K):
        (p00, p01), (p10, p11) = P_pred
        off = 0.5 * ((p01 - K[0] * Pxz[1]) + (p10 - K[1] * Pxz[0]))     # P - K Pxz^T, symmetrised
        return ((p00 - K[0] * Pxz[0], off), (off, p11 - K[1] * Pxz[1])), False, False


class RECKF(_CubatureFilter):
    r"""Robust embedded cubature Kalman filter (the paper's RECKF).

    ``RECKF(fx, hx, x0, P0, Q, R, rho=..., r=...)`` as
    ``shared/spec/interface.md`` fixes it; optional ``points=``,
    ``inflation_cap=``, ``gate=``, ``vectorized=`` and ``hx_linear=`` (see
    :class:`CKF`).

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
                 gate: Optional[float] = None, vectorized: bool = False,
                 hx_linear: Optional[Callable] = None):
        self._rule_rho = rho
        self.r = r                      # validated by the property setter
        self.inflation_cap = inflation_cap
        super().__init__(fx, hx, x0, P0, Q, R, points, gate, vectorized, hx_linear)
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
        n, m = self.n, self.m
        P_inv = _inv(P_pred)
        H = Pxz.T @ P_inv                                # (m, n), statistically linearised h
        if m == 1:
            measured = H.T @ (H / self._R[0, 0])         # H^T R^-1 H, exactly symmetric
        else:
            R_inv_H = _inv(self._R) @ H if m == 2 else _linalg._SOLVE(self._R, H)
            measured = _symmetric(H.T @ R_inv_H)
        info = P_inv + measured
        theta, capped = self._theta, False
        if theta > 0.0 and self._cap is not None:
            # rank(H^T R^-1 H) <= m: for m < n its smallest eigenvalue is 0
            limit = 0.0 if m < n else self._cap * max(_smallest_eigenvalue(measured), 0.0)
            if theta > limit:
                theta, capped = limit, True
        if theta > 0.0:
            bracket = info - theta * self._eye
            if _smallest_eigenvalue(bracket) > 0.0:
                return _inv(bracket), capped, False
            return _inv(info), capped, True
        return _inv(info), capped, False

    def _posterior_21(self, P_pred, Pxz, Pzz, K):
        # _posterior line for line (n = 2, m = 1 < n: a set cap switches theta off)
        P_inv = _inv2_rows(P_pred)
        if P_inv is None:                                # not PD: as the array code does
            return self._posterior_21_arrays(P_pred, Pxz, Pzz, K)
        (i00, i01), (i10, i11) = P_inv
        h0, h1 = Pxz[0] * i00 + Pxz[1] * i10, Pxz[0] * i01 + Pxz[1] * i11   # H = Pxz^T P^-1
        r = self._R_rows()[0][0]
        g0, g1 = h0 / r, h1 / r
        info = ((i00 + h0 * g0, i01 + h0 * g1), (i10 + h1 * g0, i11 + h1 * g1))  # P^-1 + H^T R^-1 H
        theta, capped = self._theta, False
        if theta > 0.0 and self._cap is not None:
            theta, capped = 0.0, True                    # rank(H^T R^-1 H) = 1 < n
        info, not_pd = _bracket_rows(info, theta)
        P = _inv2_symmetric_rows(info)
        if P is None:
            return self._posterior_21_arrays(P_pred, Pxz, Pzz, K)
        return P, capped, not_pd

    def _posterior_22(self, P_pred, Pxz, Pzz, K):
        # _posterior line for line, n = m = 2
        P_inv = _inv2_rows(P_pred)
        R_inv = _inv2_rows(self._R_rows())
        if P_inv is None or R_inv is None:               # as the array code does
            return self._posterior_22_arrays(P_pred, Pxz, Pzz, K)
        H = _mul22_tn(Pxz, P_inv)                        # statistically linearised h
        measured = _symmetric_rows(_mul22_tn(H, _mul22(R_inv, H)))  # H^T R^-1 H
        (i00, i01), (i10, i11) = P_inv
        (m00, m01), (m10, m11) = measured
        info = (i00 + m00, i01 + m01), (i10 + m10, i11 + m11)
        theta, capped = self._theta, False
        if theta > 0.0 and self._cap is not None:
            limit = self._cap * max(_smallest_eigenvalue_rows(measured), 0.0)
            if theta > limit:
                theta, capped = limit, True
        info, not_pd = _bracket_rows(info, theta)
        P = _inv2_symmetric_rows(info)
        if P is None:
            return self._posterior_22_arrays(P_pred, Pxz, Pzz, K)
        return P, capped, not_pd

    def _posterior_12(self, P_pred, Pxz, Pzz, K):
        # _posterior line for line, n = 1, m = 2 (1x1: the reciprocal is the inverse)
        R_inv = _inv2_rows(self._R_rows())
        if R_inv is None:                                # as the array code does
            P, capped, not_pd = self._posterior(np.array([[P_pred]]), np.array([Pxz]),
                                                np.array(Pzz), np.array([K]))
            return float(P[0, 0]), capped, not_pd
        P_inv = 1.0 / P_pred
        h0, h1 = Pxz[0] * P_inv, Pxz[1] * P_inv          # H = Pxz^T P^-1
        (a, b), (c, d) = R_inv
        measured = h0 * (a * h0 + b * h1) + h1 * (c * h0 + d * h1)   # H^T R^-1 H
        return self._scalar_bracket(P_inv, measured)

    def _posterior_22_arrays(self, P_pred, Pxz, Pzz, K):
        """:meth:`_posterior_22` through the array code."""
        P, capped, not_pd = self._posterior(np.array(P_pred), np.array(Pxz), np.array(Pzz),
                                            np.array(K))
        return _tuples(_symmetric(P)), capped, not_pd

    def _posterior_21_arrays(self, P_pred, Pxz, Pzz, K):
        """:meth:`_posterior_21` through the array code (a matrix the closed form cannot
        invert)."""
        P, capped, not_pd = self._posterior(np.array(P_pred), np.array([[Pxz[0]], [Pxz[1]]]),
                                            np.array([[Pzz]]), np.array([[K[0]], [K[1]]]))
        return _tuples(_symmetric(P)), capped, not_pd

    def _scalar_bracket(self, P_inv: float, measured: float) -> tuple:
        """Eq. (27) for n = 1 on floats: P = (P⁻⁻¹ + HᵀR⁻¹H − θ)⁻¹, θ = r⁻² (capped at
        ``inflation_cap`` × HᵀR⁻¹H); the bracket not positive: the CKF posterior."""
        info = P_inv + measured
        theta, capped = self._theta, False
        if theta > 0.0 and self._cap is not None:
            limit = self._cap * max(measured, 0.0)
            if theta > limit:
                theta, capped = limit, True
        if theta > 0.0:
            bracket = info - theta
            if bracket > 0.0:
                return 1.0 / bracket, capped, False
            return 1.0 / info, capped, True
        return 1.0 / info, capped, False

    def _posterior_1(self, P_pred, Pxz, Pzz, K):
        P_inv = 1.0 / P_pred
        H = Pxz * P_inv
        measured = H * H / self._R_rows()[0][0]
        return self._scalar_bracket(P_inv, measured)
