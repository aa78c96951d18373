r"""The small linear Kalman filter every linear use in the package shares.

.. math::
    x_{k+1} = F x_k + w_k, \qquad z_k = H x_k + c + v_k

with F given (or the identity: a random walk) and :math:`H, c` given at each
update (``h(u) -> (H, c)``, or ``H=``, ``c=`` to :meth:`LinearKF.update`).
What the cubature filters compute on such a model, in closed form and on
Python floats (the states here have one to three entries: a numpy call costs
more than the arithmetic):

* the update's moments :math:`\hat z = H x^- + c`, :math:`P_{zz} = H P^- H^T + R`,
  :math:`P_{xz} = P^- H^T` (the cubature sums, exact for a linear h: the rules
  integrate the first and second moments exactly), the gain
  :math:`K = P_{xz} P_{zz}^{-1}` and the NIS :math:`y^T P_{zz}^{-1} y`;
* the optional gate (NIS above ``gate`` refuses the update);
* the posterior either in covariance form, :math:`P = P^- - K P_{xz}^T` (the
  CKF's, ``r=None``), or in information form with the robust term of Eq. (27)
  (the RECKF's, ``r`` given, ``math.inf`` for none):

  .. math::
      P = \left(P^{-,-1} + H_s^T R^{-1} H_s - \theta I\right)^{-1}, \quad
      H_s = P_{xz}^T P^{-,-1}, \quad \theta = r^{-2}

  with the RECKF's inflation cap (``inflation_cap=c``:
  :math:`\theta \le c\,\lambda_{min}(H_s^T R^{-1} H_s)`, 0 when m < n) and its
  fallback (bracket not positive definite: :math:`\theta = 0`, counted in
  ``robust_not_pd``); see :class:`~reckf_ros.filters.cubature.RECKF`;
* one check that the new state is finite with a positive diagonal.

The matrices are lists of rows of floats; the few products
(:func:`_mul`, :func:`_mul_nt`, :func:`_mul_tn`) and inverses (:func:`_inv`) have
their 1x1 and 2x2 cases written out, the same sums in the same order
(:math:`\sum_k a_k b_k` from the first term), and loops beyond.
"""
from __future__ import annotations

import math
from operator import add, itemgetter
from typing import Callable, Optional

import numpy as np

from ._linalg import (_check_cap, _check_gate, _check_r, _finite, _inputs, _matrix, _refused,
                      _vector, _vector_floats)

__all__ = ['GateTerm', 'LinearKF', 'RobustTerm', 'information_posterior']


# ------------------------------------------------- small matrices as rows of floats

def _dot(a, b) -> float:
    """sum_k a_k b_k, from the first product on, left to right."""
    s = a[0] * b[0]
    for k in range(1, len(a)):
        s += a[k] * b[k]
    return s


def _mul_nt(A, B) -> list:
    """A B^T: each row of A dotted with each row of B (1, 2 and 3 columns written out)."""
    q, p, r = len(B[0]), len(A), len(B)
    if q == 2 and p <= 2 and r <= 2:
        (e, f) = B[0]
        if r == 2:
            (g, h) = B[1]
            (a, b) = A[0]
            if p == 2:
                (c, d) = A[1]
                return [[a * e + b * f, a * g + b * h], [c * e + d * f, c * g + d * h]]
            return [[a * e + b * f, a * g + b * h]]
        (a, b) = A[0]
        if p == 2:
            (c, d) = A[1]
            return [[a * e + b * f], [c * e + d * f]]
        return [[a * e + b * f]]
    if q == 1 and p <= 2 and r <= 2:
        e = B[0][0]
        a = A[0][0]
        if r == 2:
            g = B[1][0]
            if p == 2:
                c = A[1][0]
                return [[a * e, a * g], [c * e, c * g]]
            return [[a * e, a * g]]
        if p == 2:
            return [[a * e], [A[1][0] * e]]
        return [[a * e]]
    if q == 1 and r <= 3:
        e = B[0][0]
        if r == 1:
            return [[a * e] for (a,) in A]
        f = B[1][0]
        if r == 2:
            return [[a * e, a * f] for (a,) in A]
        g = B[2][0]
        return [[a * e, a * f, a * g] for (a,) in A]
    if q == 3 and r in (1, 3):                   # the 3-state filters: the sums of _dot
        (e0, e1, e2) = B[0]
        if r == 1:
            return [[a0 * e0 + a1 * e1 + a2 * e2] for a0, a1, a2 in A]
        (f0, f1, f2), (g0, g1, g2) = B[1], B[2]
        return [[a0 * e0 + a1 * e1 + a2 * e2, a0 * f0 + a1 * f1 + a2 * f2,
                 a0 * g0 + a1 * g1 + a2 * g2] for a0, a1, a2 in A]
    return [[_dot(a, b) for b in B] for a in A]


def _mul(A, B) -> list:
    """A B."""
    return _mul_nt(A, list(zip(*B)))


def _mul_tn(A, B) -> list:
    """A^T B."""
    return _mul_nt(list(zip(*A)), list(zip(*B)))


def _symmetric(A) -> list:
    """(A + A^T) / 2 (1x1: A)."""
    n = len(A)
    if n == 1:
        return A
    if n == 2:
        (a, b), (c, d) = A
        off = 0.5 * (b + c)
        return [[a, off], [off, d]]
    if n == 3:
        (a, b, c), (d, e, f), (g, h, i) = A
        ab, ac, bc = 0.5 * (b + d), 0.5 * (c + g), 0.5 * (f + h)
        return [[a, ab, ac], [ab, e, bc], [ac, bc, i]]
    return [[0.5 * (A[i][j] + A[j][i]) if i != j else A[i][i] for j in range(n)]
            for i in range(n)]


def _add(A, B) -> list:
    if len(A) == 1 and len(A[0]) == 1:
        return [[A[0][0] + B[0][0]]]
    if len(A) == 2 and len(A[0]) == 2:
        (a, b), (c, d) = A
        (e, f), (g, h) = B
        return [[a + e, b + f], [c + g, d + h]]
    return [[a + b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def _sub(A, B) -> list:
    if len(A) == 1 and len(A[0]) == 1:
        return [[A[0][0] - B[0][0]]]
    if len(A) == 2 and len(A[0]) == 2:
        (a, b), (c, d) = A
        (e, f), (g, h) = B
        return [[a - e, b - f], [c - g, d - h]]
    if len(A) == 3 and len(A[0]) == 3:
        return [[a - e, b - f, c - g] for (a, b, c), (e, f, g) in zip(A, B)]
    return [[a - b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def _inv(A, symmetric: bool = False) -> Optional[tuple]:
    """Inverse of a symmetric positive definite matrix, or None when it is not (1x1:
    the reciprocal; 2x2: the adjugate over the determinant, with ``symmetric`` its one
    off-diagonal the mean of the two; larger: numpy's)."""
    n = len(A)
    if n == 1:
        a = A[0][0]
        return [[1.0 / a]] if a > 0.0 and math.isfinite(a) else None
    if n == 2:
        (a, b), (c, d) = A
        det = a * d - b * c
        if not (det > 0.0 and a > 0.0 and math.isfinite(det)):
            return None
        if symmetric:
            off = 0.5 * (-b / det + -c / det)
            return [[d / det, off], [off, a / det]]
        return [[d / det, -b / det], [-c / det, a / det]]
    M = np.array(A)
    if not (np.all(np.isfinite(M)) and _smallest_eigenvalue(A) > 0.0):
        return None
    inv = np.linalg.inv(M)
    return (0.5 * (inv + inv.T) if symmetric else inv).tolist()


def _smallest_eigenvalue(A) -> float:
    """Of a symmetric matrix (1x1, 2x2 in closed form)."""
    n = len(A)
    if n == 1:
        return A[0][0]
    if n == 2:
        (a, b), (c, d) = A
        half_trace = 0.5 * (a + d)
        det = a * d - b * c
        return half_trace - math.sqrt(max(half_trace * half_trace - det, 0.0))
    return float(np.linalg.eigvalsh(np.array(A))[0])


def _rows(M) -> list:
    """A matrix given as an array or nested sequences, as rows of floats (lists of
    lists are taken as they are)."""
    if M.__class__ is np.ndarray:
        return M.tolist()
    return M if M.__class__ is list else [list(row) for row in M]


class GateTerm:
    """The innovation gate, a chi-square threshold on the NIS, validated when set;
    shared by :class:`LinearKF` and the cubature filters."""

    @property
    def gate(self) -> Optional[float]:
        """Chi-square threshold on the NIS, or None (no gate: every update applied)."""
        return self._gate

    @gate.setter
    def gate(self, value):
        self._gate = _check_gate(value)


class RobustTerm:
    """The robust bound ``r`` of Eq. (27) (with its r^-2) and the inflation cap, validated
    when set; shared by :class:`LinearKF` and :class:`~reckf_ros.filters.cubature.RECKF`.
    ``r`` may be None (the covariance-form posterior) where ``_r_optional``."""

    _r_optional = False

    @property
    def r(self) -> Optional[float]:
        """The robust bound of Eq. (27) (None: the covariance-form posterior)."""
        return self._r

    @r.setter
    def r(self, value):
        if value is None and self._r_optional:
            self._r, self._theta = None, 0.0
        else:
            self._r, self._theta = _check_r(value)

    @property
    def inflation_cap(self) -> Optional[float]:
        return self._cap

    @inflation_cap.setter
    def inflation_cap(self, value):
        self._cap = _check_cap(value)


class LinearKF(RobustTerm, GateTerm):
    r"""Linear Kalman filter on floats, with the cubature filters' gate and robust term.

    ``LinearKF(x0, P0, Q, R, F=None, h=None, gate=None, r=None, inflation_cap=None)``:
    ``x0`` (n,), ``P0`` and ``Q`` (n, n), ``R`` (m, m); ``F`` (n, n) or None (the
    identity); ``h(u) -> (H, c)`` with H (m, n) and c (m,) (lists or arrays; the
    default model of :meth:`update`); ``gate`` a chi-square threshold on the NIS
    or None; ``r`` None for the covariance-form posterior (the CKF's on a linear
    model) or the robust bound of Eq. (27) (``math.inf``: information form
    without the robust term, the RECKF's); ``inflation_cap`` as RECKF's.

    ``semidefinite=True``: ``P`` may be positive semi-definite, a state of zero
    variance being a known constant (a small filter whose tunables may pin a
    state, or that holds zeros until its first measurement); the covariance-form
    posterior only (``r`` None), whose result's diagonal is then checked
    non-negative rather than positive.

    ``x`` … ``K`` read as new numpy arrays (write through the setters), ``x_floats``
    … ``K_floats`` as floats; ``nis`` and the counters as the cubature filters'.
    """

    _r_optional = True

    def __init__(self, x0, P0, Q, R, F=None, h: Optional[Callable] = None,
                 gate: Optional[float] = None, r: Optional[float] = None,
                 inflation_cap: Optional[float] = None, semidefinite: bool = False):
        if semidefinite and r is not None:
            raise ValueError('a semi-definite P needs the covariance-form posterior (r None)')
        self._definite = not semidefinite
        x0 = np.asarray(x0, dtype=float)
        n = x0.size if x0.ndim <= 1 else -1
        if n < 1:
            raise ValueError(f'x0 must have shape (n,), got {x0.shape}')
        R = np.asarray(R, dtype=float)
        self.n, self.m = n, (1 if R.ndim == 0 else R.shape[0])
        if h is not None and not callable(h):
            raise ValueError('h must be callable or None')
        self.h = h
        self.x, self.P = x0, P0
        self.F = F
        self.set_noise(np.zeros((n, n)) if Q is None else Q, R)
        self.gate, self.r, self.inflation_cap = gate, r, inflation_cap
        self._y, self._S = (0.0,) * self.m, self._R
        self._K = [[0.0] * self.m for _ in range(n)]
        self.nis = math.nan
        self.innovation_rejections = 0   # update calls the gate refused
        self.robust_capped = 0           # updates where the inflation cap clamped r^-2
        self.robust_not_pd = 0           # updates whose Eq. (27) bracket was not PD
        self.huber_k = math.inf          # robust (r given): Huber's threshold on the innovation
        self.noise_scale = 1.0           # the NIS scale seen (>= 1 counts), for that threshold
        self.downweighted = 0            # updates Huber's weight took R up for

    # -- state and noises (validated: a bad value changes nothing)
    @property
    def x(self) -> np.ndarray:
        return np.array(self._x)

    @x.setter
    def x(self, value):
        self._x = tuple(_vector('x', value, self.n).tolist())

    @property
    def P(self) -> np.ndarray:
        return np.array(self._P)

    @P.setter
    def P(self, value):
        self._P = _matrix('P', value, self.n, definite=self._definite).tolist()

    @property
    def F(self) -> Optional[np.ndarray]:
        return None if self._F is None else np.array(self._F)

    @F.setter
    def F(self, value):
        self._F = None if value is None else self._checked_F(value)

    def _checked_F(self, F) -> tuple:
        F = np.asarray(F, dtype=float)
        if F.shape != (self.n, self.n) or not _finite(F):
            raise ValueError(f'F must be a finite ({self.n}, {self.n}) matrix')
        return F.tolist()

    @property
    def Q(self) -> np.ndarray:
        return np.array(self._Q)

    @Q.setter
    def Q(self, value):
        self.set_noise(Q=value)

    @property
    def R(self) -> np.ndarray:
        return np.array(self._R)

    @R.setter
    def R(self, value):
        self.set_noise(R=value)

    def set_noise(self, Q=None, R=None, check: bool = True) -> None:
        """Set ``Q`` and/or ``R``; with ``check=False`` taken as given, without the
        validation (shape, finite, symmetric, definite): for a caller that builds
        them so at every step."""
        if Q is not None:
            Q = _matrix('Q', Q, self.n, definite=False) if check else Q
            self._Q = _rows(Q)
        if R is not None:
            R = _matrix('R', R, self.m, definite=True) if check else R
            self._R = _rows(R)

    y = property(lambda f: np.array(f._y), doc='innovation z - zhat of the last update call')
    S = property(lambda f: np.array(f._S), doc='its covariance P_zz (R included)')
    K = property(lambda f: np.array(f._K), doc='gain of the last applied update')
    x_floats = property(lambda f: f._x, doc='x as a tuple of floats')
    P_floats = property(lambda f: f._P, doc='P as a tuple of row tuples of floats')
    y_floats = property(lambda f: f._y, doc='y as a tuple of floats')
    S_floats = property(lambda f: f._S, doc='S as rows of floats')
    K_floats = property(lambda f: f._K, doc='K as rows of floats')

    # -- the two steps
    def predict(self, *, F=None, Q=None, x=None, check: bool = True) -> None:
        r""":math:`x^- = F x`, :math:`P^- = F P F^T + Q` (symmetrised); F None and no
        ``F`` given: the random walk, :math:`P^- = P + Q` exactly.

        ``F`` and ``Q`` given here hold for this step only; ``x`` is the predicted
        state when the caller's model computes it (with inputs), else F x. With
        ``check=False`` the three are taken as given, lists (rows) of floats
        without the validation: for a caller that builds them so at every step.
        """
        if Q is None:
            Q = self._Q
        elif check:
            Q = _rows(_matrix('Q', Q, self.n, definite=False))
        if F is None:
            F = self._F
        elif check:
            F = self._checked_F(F)
        if F is None:
            P = _add(self._P, Q)
            x_new = self._x
        else:
            # F P as F P^T: P is kept exactly symmetric (every step symmetrises it)
            P = _add(_symmetric(_mul_nt(_mul_nt(F, self._P), F)), Q)
            x_new = tuple([_dot(row, self._x) for row in F])
        if x is not None:
            x_new = tuple(_vector_floats('x', x, self.n) if check else x)
        self._x, self._P = x_new, P

    def update(self, z, u=None, H=None, c=None, R=None, check: bool = True) -> bool:
        r"""Measurement update with :math:`z = H x + c`: ``H``, ``c`` given, else
        ``h(u)``; ``R`` given holds for this update only. With ``check=False``,
        ``z``, ``H``, ``c`` (given) and ``R`` are taken as given, lists (rows) of
        floats without the validation. Returns False (x, P, K kept;
        ``innovation_rejections`` counted) when the gate refuses; raises
        ``ValueError`` and changes nothing on a bad ``z``, ``u``, ``H``, ``c`` or
        ``R``, or a non-finite or non-positive result."""
        n, m = self.n, self.m
        if check or H is None:
            z = _vector_floats('z', z, m)
            if H is None:
                if self.h is None:
                    raise ValueError('update needs H (no h given)')
                H, c = self.h(_inputs(u))
            H, c = self._measurement(H, c)
        elif c is None:
            c = (0.0,) * m
        if R is None:
            R = self._R
        elif check:
            R = _rows(_matrix('R', R, m, definite=True))
        if m == 1 and n <= 2 and self._r is None:
            return self._update_row(z[0], H[0], c[0], R[0][0])
        x, P = self._x, self._P
        # y = z - zhat, zhat = H x + c (z is finite: y is iff zhat is)
        Hx = _mul_nt(H, (x,))
        if m == 1:
            y = (z[0] - (Hx[0][0] + c[0]),)
        else:
            y = tuple([zi - (Hxi[0] + ci) for zi, Hxi, ci in zip(z, Hx, c)])
        if not math.isfinite(sum(y)):
            raise ValueError('H or c is not finite')
        Pxz = _mul_nt(P, H)                                          # P H^T (n, m)
        if m == 1:                                                   # 1x1: divisions
            s = _dot(H[0], [row[0] for row in Pxz]) + R[0][0]        # H P H^T + R
            S = [[s]]
            K = [[row[0] / s] for row in Pxz]
            nis = y[0] * y[0] / s
        else:
            S = _add(_symmetric(_mul(H, Pxz)), R)                    # H P H^T + R
            Si = _inv(S)
            if Si is None:
                raise ValueError('P_zz is not positive definite; state kept')
            K = _mul(Pxz, Si)
            nis = _dot(y, [Siy[0] for Siy in _mul_nt(Si, (y,))])
        self._y, self._S, self.nis = y, S, nis
        if _refused(self._gate, nis):
            self.innovation_rejections += 1
            return False
        if self._r is not None and self.huber_k < math.inf:
            # Huber's weight on the innovation, normalised by the noise seen
            e = math.sqrt(nis / (m * max(self.noise_scale, 1.0)))
            if e > self.huber_k:
                w = self.huber_k / e
                R = [[v / w for v in row] for row in R]
                S = _add(_symmetric(_mul(H, Pxz)), R)
                Si = _inv(S)
                if Si is None:
                    raise ValueError('P_zz is not positive definite; state kept')
                K = _mul(Pxz, Si)
                self.downweighted += 1
        x_new = tuple(map(add, x, map(itemgetter(0), _mul_nt(K, (y,)))))     # x + K y
        if self._r is None:
            P_new, capped, not_pd = _symmetric(_sub(P, _mul_nt(K, Pxz))), False, False
        else:
            P_new, capped, not_pd = information_posterior(P, Pxz, R, self._theta,
                                                          self._cap)
        self._accept(x_new, P_new, K)
        self.robust_capped += capped
        self.robust_not_pd += not_pd
        return True

    def _update_row(self, z: float, h, c: float, r: float) -> bool:
        """:meth:`update` for one row on one or two states, covariance form: its sums
        in its order, written out (the small filters' steps, several per IMU sample)."""
        x, P = self._x, self._P
        if self.n == 1:
            (x0,), ((p,),), (h0,) = x, P, h
            y = z - (h0 * x0 + c)
            pxz = p * h0                                             # P h
            s = h0 * pxz + r                                         # h P h + R
            k = pxz / s
            x_new, P_new, K = (x0 + k * y,), [[p - k * pxz]], [[k]]
        else:
            (x0, x1), ((p00, p01), (p10, p11)), (h0, h1) = x, P, h
            y = z - (h0 * x0 + h1 * x1 + c)
            pxz0, pxz1 = p00 * h0 + p01 * h1, p10 * h0 + p11 * h1    # P h
            s = h0 * pxz0 + h1 * pxz1 + r                            # h P h + R
            k0, k1 = pxz0 / s, pxz1 / s
            off = 0.5 * ((p01 - k0 * pxz1) + (p10 - k1 * pxz0))      # (P - K Pxz^T) symmetrised
            x_new, K = (x0 + k0 * y, x1 + k1 * y), [[k0], [k1]]
            P_new = [[p00 - k0 * pxz0, off], [off, p11 - k1 * pxz1]]
        if not math.isfinite(y):
            raise ValueError('H or c is not finite')
        nis = y * y / s
        self._y, self._S, self.nis = (y,), [[s]], nis
        if _refused(self._gate, nis):
            self.innovation_rejections += 1
            return False
        self._accept(x_new, P_new, K)
        return True

    def _accept(self, x_new, P_new, K) -> None:
        """The new state; ValueError (state kept) when not finite or a variance is
        not positive (negative, semi-definite)."""
        bad = not math.isfinite(sum(x_new) + sum(map(sum, P_new)))
        for i in range(self.n):
            bad = bad or not (P_new[i][i] > 0.0 or P_new[i][i] == 0.0 and not self._definite)
        if bad:
            raise ValueError('update produced a non-finite or non-positive state; state kept')
        self._x, self._P, self._K = x_new, P_new, K

    def _measurement(self, H, c) -> tuple:
        """H and c as rows of floats, their shapes checked."""
        m, n = self.m, self.n
        H = _rows(H)
        if c is None:
            c = (0.0,) * m
        elif c.__class__ is not list:
            c = np.broadcast_to(np.asarray(c, dtype=float), (m,)).tolist()
        if not (len(H) == m and len(c) == m and len(H[0]) == n and len(H[-1]) == n
                and (m <= 2 or all(len(row) == n for row in H))):
            raise ValueError(f'H must have shape ({m}, {n}) and c ({m},)')
        return H, c

    def __repr__(self) -> str:
        return f'{type(self).__name__}(x={list(self._x)}, P={[list(r) for r in self._P]})'


def _measured_directions(Hs, measured) -> tuple:
    r"""(projector, smallest): ``projector`` None when the rows of :math:`H_s` span
    the whole state space (then ``smallest`` is :math:`\lambda_{min}` of the
    measurement's information :math:`M = H_s^T R^{-1} H_s`), else the orthogonal
    projector :math:`\Pi = V_k V_k^T` onto their row space (:math:`H_s = U S V^T`,
    k the rank) and the smallest eigenvalue of M on it, :math:`\lambda_{min}(V_k^T M V_k)`."""
    n = len(measured)
    _, sv, Vt = np.linalg.svd(np.array(Hs, dtype=float))
    k = int(np.sum(sv > sv[0] * 1e-9)) if sv.size and sv[0] > 0.0 else 0
    if k >= n:
        return None, max(_smallest_eigenvalue(measured), 0.0)
    if k == 0:
        return [[0.0] * n for _ in range(n)], 0.0
    V = Vt[:k].T                                                 # (n, k)
    restricted = V.T @ np.array(measured) @ V
    smallest = float(np.linalg.eigvalsh(restricted)[0])
    return (V @ V.T).tolist(), max(smallest, 0.0)


def information_posterior(P, Pxz, R, theta: float, cap: Optional[float]) -> tuple:
    r"""Eq. (27) on rows of floats, in the directions the measurement informs:

    .. math::
        P = \left(P^{-1} + H_s^T R^{-1} H_s - \theta\,\Pi\right)^{-1}, \qquad
        \theta = \min\left(r^{-2},\; c\,\lambda_{min}^{+}(H_s^T R^{-1} H_s)\right)

    with :math:`H_s = P_{xz}^T P^{-1}`, :math:`\Pi` the orthogonal projector onto
    the row space of :math:`H_s` (the identity when the rows span the state: the
    paper's :math:`r^{-2} I`), :math:`\lambda_{min}^{+}` the smallest eigenvalue of
    the measured information on that space and c the inflation cap ``cap``.
    Without a cap (``cap`` None) it is Eq. (27) as printed, :math:`\theta = r^{-2}`
    and :math:`\Pi = I`. The paper's :math:`r^{-2} I` removes information also from
    the directions a measurement with fewer rows than the state does not see,
    which no cap can allow (its smallest eigenvalue there is 0: the term could
    never act). Since :math:`H_s^T R^{-1} H_s \succeq \lambda_{min}^{+}\Pi`,
    the update keeps at least (1 - c) of its information in every measured
    direction. The bracket not positive definite: :math:`\theta = 0`.
    Returns (P, capped, not_pd). Both RECKF (on its cubature moments) and the
    robust :class:`LinearKF` use it; see :class:`~reckf_ros.filters.cubature.RECKF`."""
    n, m = len(P), len(R)
    P_inv = _inv(P)
    if P_inv is None:
        raise ValueError('P is not positive definite; state kept')
    Hs = _mul_tn(Pxz, P_inv)                                     # (m, n)
    if m == 1:                                                   # R^-1 Hs: divisions
        r = R[0][0]
        RiH = [[v / r for v in Hs[0]]]
    else:
        R_inv = _inv(R)
        if R_inv is None:
            raise ValueError('R is not positive definite; state kept')
        RiH = _mul(R_inv, Hs)
    measured = _mul_tn(Hs, RiH)                                  # Hs^T R^-1 Hs
    if m > 1:
        measured = _symmetric(measured)
    info = _add(P_inv, measured)
    capped = False
    projector = None
    if theta > 0.0 and cap is not None:
        projector, smallest = _measured_directions(Hs, measured)
        if theta > cap * smallest:
            theta, capped = cap * smallest, True
    not_pd = False
    if theta > 0.0:
        bracket = [row.copy() for row in info]
        if projector is None:                                    # H informs every direction
            for i in range(n):
                bracket[i][i] = info[i][i] - theta
        else:
            bracket = [[v - theta * w for v, w in zip(row, prow)]
                       for row, prow in zip(info, projector)]
        if _smallest_eigenvalue(bracket) > 0.0:
            info = bracket
        else:
            not_pd = True
    P_new = _inv(info, symmetric=True)
    if P_new is None:
        raise ValueError('the information matrix is not positive definite; state kept')
    return P_new, capped, not_pd
