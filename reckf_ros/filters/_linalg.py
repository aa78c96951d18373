"""The filters' small linear algebra and input validation (numpy and the standard library).

numpy's LAPACK kernels without the ``np.linalg`` wrappers (:func:`_lapack_kernels`),
the closed forms of the 1x1 and 2x2 cases, and the checks that turn a bad ``z``,
``u``, ``x0``, ``P0``, ``Q`` or ``R`` into a ``ValueError``.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np


# ------------------------------------------------------- LAPACK kernels

def _lapack_kernels():
    """numpy's own LAPACK gufuncs (``numpy.linalg._umath_linalg``), if usable.

    ``np.linalg.eigh``/``eigvalsh``/``inv``/``solve``/``cholesky`` are thin
    Python wrappers around these; on the 1x1 to 5x5 matrices of this package
    the wrapper costs about three times the LAPACK call (3-4 us against ~1 us).
    The kernels report a failure as NaN (with a RuntimeWarning) instead of
    raising; the filters check their results for that. If the private module
    is missing or does not reproduce the public functions on a test matrix,
    the public functions are used.
    """
    public = (np.linalg.eigh, np.linalg.eigvalsh, np.linalg.inv, np.linalg.solve,
              np.linalg.cholesky)
    try:
        from numpy.linalg import _umath_linalg as k
        kernels = (k.eigh_lo, k.eigvalsh_lo, k.inv, k.solve, k.cholesky_lo)
        A = np.array([[4.0, 2.0], [2.0, 3.0]])
        B = np.array([[1.0], [2.0]])
        for mine, ref in zip(kernels, public):
            args = (A, B) if ref is np.linalg.solve else (A,)
            got, exp = mine(*args), ref(*args)
            got = got if isinstance(got, tuple) else (got,)
            exp = tuple(exp) if isinstance(exp, tuple) else (exp,)
            if len(got) != len(exp) or not all(
                    np.allclose(np.abs(g), np.abs(e), rtol=1e-12, atol=1e-14)
                    for g, e in zip(got, exp)):
                return public
        return kernels
    except (ImportError, AttributeError, TypeError, ValueError):
        return public


_EIGH, _EIGVALSH, _INV, _SOLVE, _CHOLESKY = _lapack_kernels()


# ---------------------------------------------------------------- validation

def _finite_list(v) -> Optional[np.ndarray]:
    """A list of finite numbers (the estimators' lists of floats) as an array, taken
    without the checks; None for anything else, which the caller checks."""
    try:
        if math.isfinite(sum(v)):
            return np.array(v, dtype=float)
    except TypeError:
        pass
    return None


def _numeric(name: str, v) -> np.ndarray:
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be numeric, got {v!r}') from None


def _vector(name: str, v, n: int) -> np.ndarray:
    if v.__class__ is list and len(v) == n:
        a = _finite_list(v)
        if a is not None:
            return a
    a = _numeric(name, v)
    if a.ndim == 0:
        a = a.reshape(1)
    if a.shape != (n,):
        raise ValueError(f'{name} must have shape ({n},), got {a.shape}')
    if not _finite(a):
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


def _vector_floats(name: str, v, n: int) -> list:
    """:func:`_vector` as a list of Python floats, for the float branches (a list of
    n numbers converted directly, without the array)."""
    if v.__class__ is list and len(v) == n:     # the estimators' lists of floats
        try:
            out = list(map(float, v))
        except (TypeError, ValueError, OverflowError):
            pass
        else:
            if math.isfinite(sum(out)):
                return out
    return _vector(name, v, n).tolist()


def _smallest_eigenvalue(a: np.ndarray) -> float:
    """Of a symmetric matrix; closed form for 1x1 and 2x2 (the hot path)."""
    if a.shape[0] == 1:
        return float(a[0, 0])
    if a.shape[0] == 2:
        half_trace = 0.5 * float(a[0, 0] + a[1, 1])
        det = float(a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0])
        return half_trace - math.sqrt(max(half_trace * half_trace - det, 0.0))
    return float(_EIGVALSH(a)[0])


def _finite(a: np.ndarray) -> bool:
    """Every entry finite (as np.isfinite(a).all(), 5x faster on the few entries here)."""
    return all(map(math.isfinite, a.ravel().tolist()))


def _inputs(u):
    """``u`` as the user gave it after checking it is finite (or None)."""
    if u is None:
        return None
    if u.__class__ is list:
        a = _finite_list(u)
        if a is not None:
            return a
    a = _numeric('u', u)
    if not _finite(a):
        raise ValueError(f'u must be finite, got {a}')
    return a


def _number(name: str, value, what: str) -> float:
    """A setting's ``value`` as a float; else ValueError '``name`` must be ``what``'."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be {what}, got {value!r}') from None


def _check_gate(value) -> Optional[float]:
    """A chi-square threshold on the NIS (> 0), or None."""
    if value is not None:
        value = _number('gate', value, 'None or a number')
        if math.isnan(value) or not value > 0.0:
            raise ValueError(f'gate must be None or a chi-square threshold > 0, got {value}')
    return value


def _refused(gate: Optional[float], nis: float) -> bool:
    """The innovation gate: NIS above the threshold (or NaN) refuses the update."""
    return gate is not None and not nis <= gate


def _check_r(value) -> tuple[float, float]:
    """The robust bound r of Eq. (27) (> 0, math.inf: no robust term) and r^-2."""
    value = _number('r', value, 'a number')
    if math.isnan(value) or not value > 0.0:
        raise ValueError(f'r must be > 0 (math.inf disables the robust term), got {value}')
    return value, (0.0 if math.isinf(value) else value ** -2)


def _check_cap(value) -> Optional[float]:
    """RECKF's inflation cap, in (0, 1], or None."""
    if value is not None:
        value = _number('inflation_cap', value, 'a number or None')
        if not 0.0 < value <= 1.0:
            raise ValueError(f'inflation_cap must lie in (0, 1], got {value}')
    return value


# ------------------------------------------------------------------ helpers

def _cholesky(A: np.ndarray) -> Optional[np.ndarray]:
    """Lower Cholesky factor of A, or None when A is not positive definite."""
    if A.shape[0] == 2:                 # closed form on floats (the same formula)
        (a, _), (b, d) = A.tolist()
        if a > 0.0:
            l00 = math.sqrt(a)
            l10 = b / l00
            e = d - l10 * l10
            if e > 0.0 and math.isfinite(e):
                return np.array([[l00, 0.0], [l10, math.sqrt(e)]])
        return None
    try:
        with np.errstate(invalid='ignore'):
            L = _CHOLESKY(A)
    except np.linalg.LinAlgError:
        return None
    return None if np.isnan(L[-1, -1]) else L      # the kernel fills a failed factor with NaN


def _symmetric(A: np.ndarray) -> np.ndarray:
    """(A + A^T) / 2, which for 1x1 is A itself (2x2: the one off-diagonal pair, the
    same numbers)."""
    n = A.shape[0]
    if n == 1:
        return A
    if n == 2:
        A = A.copy()
        A[0, 1] = A[1, 0] = 0.5 * (A[0, 1] + A[1, 0])
        return A
    return 0.5 * (A + A.T)


def _svd_sqrt(P: np.ndarray) -> np.ndarray:
    r"""The SVD square root :math:`U\sqrt{S}` of :math:`P = U S V^T` (Eq. 13-14, 19).

    For a symmetric positive semi-definite ``P`` the SVD is its eigendecomposition
    (:math:`U = V`, ``S`` the eigenvalues), so ``U sqrt(S)`` is computed with
    ``eigh`` (cheaper than ``svd`` for small matrices); the two differ only in the
    order and sign of the columns, under which the embedded point set is invariant
    (its vertices are all sign combinations). 1x1: :math:`\sqrt{P}`.
    """
    if P.shape[0] == 1:
        return np.sqrt(P)
    if P.shape[0] == 2:
        # closed form: the Jacobi rotation U = [[c, -s], [s, c]], tan 2phi =
        # 2 p01 / (p00 - p11), its eigenvalues on the diagonal of U^T P U
        (a, b), (_, d) = P.tolist()
        phi = 0.5 * math.atan2(2.0 * b, a - d)
        c, s = math.cos(phi), math.sin(phi)
        cs2 = 2.0 * b * c * s
        r0 = math.sqrt(max(a * c * c + cs2 + d * s * s, 0.0))
        r1 = math.sqrt(max(a * s * s - cs2 + d * c * c, 0.0))
        if math.isfinite(r0 + r1):
            return np.array([[c * r0, -s * r1], [s * r0, c * r1]])
    lam, U = _EIGH(P)
    return U * np.sqrt(np.maximum(lam, 0.0))
