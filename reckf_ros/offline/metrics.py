"""The evaluation metrics of the spec (no ROS): RMSE, final error, settle time.

Definitions (``/work/shared/spec/interface.md``, 'evaluate --json'):

- RMSE over every estimate, from the first to the end of the bag, against the
  ground truth in force at that time (transient included);
- final error: last estimate minus truth, signed;
- consistency (issue 16; Bar-Shalom §5.4): the share of estimates, after
  :data:`CONSISTENCY_WARMUP_S`, whose truth lies within ±2σ of them (an
  honest σ gives about 0.95), the final error in σ, and the stddev's RMS
  over the error's RMS after the warm-up (how wide the band is for the
  error it has: about 1 when honest and tight);
- settle time: seconds from the bag's first message until the error stays
  within 2 % of the truth (mass) or 0.05 m (a) to the end; ``None`` if it
  never does. The settle instant is the stamp of the first estimate of the
  final run of estimates inside the tolerance (inclusive bound); an
  estimator inside from its first estimate on settles at that estimate's
  time, 0 when it is the bag's first message. Rounded to the microsecond
  (float seconds since the epoch carry ~0.2 us of noise).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

MASS_REL_TOLERANCE = 0.02       # settle band for the mass: 2 % of the truth
A_ABS_TOLERANCE = 0.05          # settle band for a: 0.05 m
#: s after the bag's first message before the consistency counts: the
#: protocol's start (800 kg, L/2) is an assumption, not an estimate
CONSISTENCY_WARMUP_S = 5.0

#: the JSON keys per algorithm, in the spec's order (always present)
KEYS = ('mass_rmse_kg', 'mass_final_error_kg', 'mass_settle_time_s',
        'front_axle_distance_rmse_m', 'front_axle_distance_final_error_m',
        'front_axle_distance_settle_time_s', 'cg_height_final_m')
#: added when the bag has ``ground_truth/cg_height``
HEIGHT_KEYS = ('cg_height_rmse_m', 'cg_height_final_error_m')
#: the consistency of each scored estimate (``None`` without samples after the warm-up)
CONSISTENCY_KEYS = {'mass': ('mass_coverage_2sigma', 'mass_final_error_sigma',
                             'mass_stddev_over_rms'),
                    'a': ('front_axle_distance_coverage_2sigma',
                          'front_axle_distance_final_error_sigma',
                          'front_axle_distance_stddev_over_rms'),
                    'h': ('cg_height_coverage_2sigma', 'cg_height_final_error_sigma',
                          'cg_height_stddev_over_rms')}


def _pair(estimate, truth):
    e = np.asarray(estimate, dtype=float).reshape(-1)
    g = np.asarray(truth, dtype=float).reshape(-1)
    if e.shape != g.shape:
        raise ValueError(f'estimate {e.shape} and truth {g.shape} differ in length')
    return e, g


def rmse(estimate, truth) -> Optional[float]:
    r""":math:`\sqrt{\frac1N \sum_k (\hat x_k - x_k)^2}`; ``None`` without estimates."""
    e, g = _pair(estimate, truth)
    if e.size == 0:
        return None
    return float(math.sqrt(np.mean((e - g) ** 2)))


def final_error(estimate, truth) -> Optional[float]:
    """Last estimate minus truth (signed); ``None`` without estimates."""
    e, g = _pair(estimate, truth)
    if e.size == 0:
        return None
    return float(e[-1] - g[-1])


def coverage(t, estimate, stddev, truth, t0: float,
             warmup: float = CONSISTENCY_WARMUP_S) -> Optional[float]:
    r"""Share of the estimates at :math:`t - t_0 \ge` ``warmup`` with
    :math:`|\hat x_k - x_k| \le 2\sigma_k`; ``None`` when there is none."""
    e, g = _pair(estimate, truth)
    sd, _ = _pair(stddev, truth)
    late = np.asarray(t, dtype=float).reshape(-1) - t0 >= warmup
    if not late.any():
        return None
    return float(np.mean(np.abs(e[late] - g[late]) <= 2.0 * sd[late]))


def final_error_sigma(estimate, stddev, truth) -> Optional[float]:
    """Last estimate minus truth, in units of the last stddev; ``None`` without
    estimates or with a stddev of 0."""
    e, g = _pair(estimate, truth)
    sd, _ = _pair(stddev, truth)
    if e.size == 0 or not sd[-1] > 0.0:
        return None
    return float((e[-1] - g[-1]) / sd[-1])


def stddev_over_rms(t, estimate, stddev, truth, t0: float,
                    warmup: float = CONSISTENCY_WARMUP_S) -> Optional[float]:
    r"""How informative the band is: :math:`\sqrt{\overline{\sigma_k^2}} /
    \sqrt{\overline{(\hat x_k - x_k)^2}}` over the estimates at :math:`t - t_0
    \ge` ``warmup`` (about 1 for an honest and tight σ; issue 16 asks for at
    most 3); ``None`` without such estimates or with no error at all."""
    e, g = _pair(estimate, truth)
    sd, _ = _pair(stddev, truth)
    late = np.asarray(t, dtype=float).reshape(-1) - t0 >= warmup
    if not late.any():
        return None
    err = float(np.sqrt(np.mean((e[late] - g[late]) ** 2)))
    return float(np.sqrt(np.mean(sd[late] ** 2))) / err if err > 0.0 else None


def _consistency(out: dict, which: str, t, estimate, stddev, truth, t0: float) -> None:
    cov_key, sigma_key, ratio_key = CONSISTENCY_KEYS[which]
    out[cov_key] = coverage(t, estimate, stddev, truth, t0)
    out[sigma_key] = final_error_sigma(estimate, stddev, truth)
    out[ratio_key] = stddev_over_rms(t, estimate, stddev, truth, t0)


def settle_time(t, estimate, truth, t0: float, *, abs_tol: Optional[float] = None,
                rel_tol: Optional[float] = None) -> Optional[float]:
    """Seconds from ``t0`` (the bag's first message) until the error stays in band.

    The band is ``abs_tol`` (absolute) or ``rel_tol * |truth|`` (relative),
    inclusive. Returns the time of the first estimate after the last one
    outside the band, minus ``t0`` (never negative); ``None`` when the last
    estimate is outside (or there is none).
    """
    if (abs_tol is None) == (rel_tol is None):
        raise ValueError('give exactly one of abs_tol, rel_tol')
    e, g = _pair(estimate, truth)
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.shape != e.shape:
        raise ValueError(f'{t.size} times for {e.size} estimates')
    if e.size == 0:
        return None
    band = abs_tol if abs_tol is not None else rel_tol * np.abs(g)
    outside = ~(np.abs(e - g) <= band)      # NaN counts as outside
    if outside[-1]:
        return None
    idx = np.flatnonzero(outside)
    first_in = 0 if idx.size == 0 else int(idx[-1]) + 1
    # stamps are float seconds since the epoch (~0.2 us resolution): report us
    return max(0.0, round(float(t[first_in] - t0), 6))


def _scored(result, topic: str) -> bool:
    series = result.truth.get(topic)
    return series is not None and len(series[0]) > 0


def summarize(result) -> dict:
    """The spec's metrics of one :class:`~reckf_ros.offline.replay.ReplayResult`.

    The :data:`KEYS` always (``None`` where the bag has no truth to score
    against: a bag without ground truth gives only ``cg_height_final_m``),
    the :data:`HEIGHT_KEYS` when it has ``ground_truth/cg_height``, and the
    :data:`CONSISTENCY_KEYS` of each estimate it has the truth of.
    """
    from .replay import TRUTH_A, TRUTH_H, TRUTH_MASS
    m, c = result.mass, result.cg
    t0 = result.t0 if result.t0 is not None else 0.0
    out = dict.fromkeys(KEYS)
    for topic, tr, which, keys, band in (
            (TRUTH_MASS, m, 'mass', KEYS[0:3], {'rel_tol': MASS_REL_TOLERANCE}),
            (TRUTH_A, c, 'a', KEYS[3:6], {'abs_tol': A_ABS_TOLERANCE})):
        if _scored(result, topic):
            truth = result.truth_at(topic, tr.t)
            rmse_key, final_key, settle_key = keys
            out[rmse_key] = rmse(tr.value, truth)
            out[final_key] = final_error(tr.value, truth)
            out[settle_key] = settle_time(tr.t, tr.value, truth, t0, **band)
            _consistency(out, which, tr.t, tr.value, tr.stddev, truth, t0)
    out['cg_height_final_m'] = float(c.height[-1]) if len(c) else None
    if _scored(result, TRUTH_H):
        h_true = result.truth_at(TRUTH_H, c.t)
        out['cg_height_rmse_m'] = rmse(c.height, h_true)
        out['cg_height_final_error_m'] = final_error(c.height, h_true)
        _consistency(out, 'h', c.t, c.height, c.height_stddev, h_true, t0)
    return out


def has_truth(result) -> bool:
    """Whether the run saw any ground truth of the mass or of a."""
    from .replay import TRUTH_A, TRUTH_MASS
    return _scored(result, TRUTH_MASS) or _scored(result, TRUTH_A)
