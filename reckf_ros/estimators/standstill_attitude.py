r"""The accelerometer's offset change across a stop: cargo tilting the body, read by
the accelerometer and, with a gyro, by the integrated pitch rate (no ROS imports).

While standing, the accelerometer reads its offset alone,
:math:`f = g\sin\theta_{road} + b + g\theta_{body}`, on a road that does not
change under the car. So a change of its reading between a window after
stopping and a window before driving off is the body settling under a new
load (or the bias moving), which constant-force driving off could not tell
from the mass: the mass estimator adds it to its offset d
(:meth:`MassEstimator._release_after_standstill`).

* The first window: ``standstill_offset_window`` seconds once the body has
  settled (``standstill_settle_time`` after stopping). A load put in within it
  ends it: once the mean of the last :data:`CHANGE_SPAN` lies more than
  ``standstill_change_threshold`` sigmas of the told accelerometer noise from
  the window's, the window keeps only the samples before that span.
* The late window: the same length, ending ``standstill_offset_gap`` before
  driving off (the pedal's ramp-in is not a change of attitude). A load put in
  within it is found by a single change-point test (the split of the largest
  mean difference, over the same threshold), and the window is read after it
  and :data:`CHANGE_SPAN` more for the body to settle.

With a gyro (the IMU's pitch rate at each standing sample) the same change is
measured a second way: the body's pitch angle integrated over the stop,
:math:`\psi(t) = -\int \omega_y\,dt` (REP-103: nose down positive), whose
change between the two windows' means, with the gyro's bias :math:`\hat b`
read from the late window (where the body has settled; a load's slow ramp
that the first window's test does not see would bias it there), is

.. math::
    s_g = g\,\big(\bar\psi_2 - \bar\psi_1 + \hat b\,(\bar t_2 - \bar t_1)\big),
    \qquad
    \sigma_g^2 = g^2\,\sigma_\omega^2\Big(\overline{\Delta t}\,(\bar t_2 - \bar t_1)
        + \frac{(\bar t_2 - \bar t_1)^2}{n_2}\Big)   (S10)

(the angle's random walk between the windows and the bias's error over that
span; :math:`\sigma_\omega` the rate's spread about each window's mean). The
accelerometer's :math:`s_a = \bar f_2 - \bar f_1` has
:math:`\sigma_a^2 = \sigma_f^2 (1/n_1 + 1/n_2)` (:math:`\sigma_f` likewise
from the windows); the two are weighed by their inverse variances. On
`drive` seeds 1–5 (a 12 s stop, 250 kg put in over 4 s; the true change
0.134 m/s^2) the accelerometer's shifts are off by RMS 0.0128 m/s^2, the
gyro's by 0.0123, the weighed ones by 0.0067: at the constant force after
driving off, 0.014 m/s^2 is about 1 % of the mass.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Optional

import numpy as np

#: the span (s) whose mean a standing accelerometer's reference is checked against
#: for a change (a load put in): a body settles within about this long; a span of
#: the physics, not a tuning (the threshold is ``standstill_change_threshold``)
CHANGE_SPAN = 0.5


class StandstillAttitude:
    """The two standstill windows of one stop and the offset change between them."""

    def __init__(self):
        self.measured = None                 # the last release's (s_a, sigma_a, s_g, sigma_g)
        self._clear()

    def _clear(self) -> None:
        self.n0, self.s0 = 0, 0.0            # the first window: count, sum
        self.first = [0.0] * 5               # ... its sums of f^2, omega, omega^2, psi, t
        self.closed = False                  # the first window ended at a change
        self.t_ref_end = -math.inf           # its last sample's stamp
        self.recent: deque = deque()         # (t, f, omega, psi) of the last window + gap
        self.psi = 0.0                       # -integral of omega since the first window
        self.t_last = None                   # the last standing sample's stamp
        self.gyro = True                     # every sample so far had a pitch rate

    def watch(self, t: float, f: float, standing_for: float, cfg,
              rate: Optional[float] = None) -> None:
        """One standing sample (specific force f, m/s^2), ``standing_for`` seconds
        into the stop; ``rate`` the gyro's pitch rate (rad/s, REP-103) at it, or
        None."""
        settle, window = cfg.standstill_settle_time, cfg.standstill_offset_window
        if standing_for < settle:
            self._clear()
            return
        if rate is None or not math.isfinite(rate):
            self.gyro, rate = False, 0.0
        if self.t_last is not None:
            self.psi -= rate * (t - self.t_last)
        self.t_last = t
        recent = self.recent
        recent.append((t, f, rate, self.psi))
        if standing_for < settle + window and not self.closed:
            self.n0 += 1
            self.s0 += f
            for i, v in enumerate((f * f, rate, rate * rate, self.psi, t)):
                self.first[i] += v
            self.t_ref_end = t
            self._close_on_change(t, cfg)
        while recent and recent[0][0] < t - window - cfg.standstill_offset_gap:
            recent.popleft()

    def _close_on_change(self, t: float, cfg) -> None:
        """End the first window at a change: the samples of the span in which it
        showed leave the window."""
        samples = [r for r in self.recent if r[0] > t - CHANGE_SPAN]
        span = [r[1] for r in samples]
        n_ref = self.n0 - len(span)
        if n_ref < len(span):
            return                           # no reference yet to compare with
        ref = (self.s0 - sum(span)) / n_ref
        sigma = cfg.accel_noise_stddev * math.sqrt(1.0 / len(span) + 1.0 / n_ref)
        if abs(sum(span) / len(span) - ref) > cfg.standstill_change_threshold * sigma:
            self.n0, self.s0, self.closed = n_ref, ref * n_ref, True
            for ts, f, rate, psi in samples:
                for i, v in enumerate((f * f, rate, rate * rate, psi, ts)):
                    self.first[i] -= v
            self.t_ref_end = t - CHANGE_SPAN

    def release(self, cfg) -> Optional[float]:
        """Driving off: the offset change between the two windows (m/s^2), or None
        when the stop was too short for two windows apart; the windows are
        cleared. With a gyro, the accelerometer's and the gyro's (S10) weighed by
        their inverse variances; both kept in :attr:`measured`."""
        shift = None
        self.measured = None
        if self.n0 and self.recent:
            t_end = self.recent[-1][0] - cfg.standstill_offset_gap
            t_start = t_end - cfg.standstill_offset_window
            late = self._after_last_change(
                [r for r in self.recent if t_start <= r[0] <= t_end], cfg)
            if late and t_start > self.t_ref_end:    # the windows must not overlap
                shift = self._shift(late, cfg.gravity)
        self._clear()
        return shift

    def _shift(self, late: list, gravity: float) -> float:
        """The offset change from the first window's sums and the late window's
        (t, f, omega, psi) samples (module docstring, S10)."""
        n1, n2 = self.n0, len(late)
        t2, f2, w2, p2 = (sum(r[i] for r in late) for i in range(4))
        ff2, w22 = sum(r[1] * r[1] for r in late), sum(r[2] * r[2] for r in late)
        ff1, w1, w11, p1, t1 = self.first
        s_a = f2 / n2 - self.s0 / n1
        var_f = _pooled(ff1, self.s0, n1, ff2, f2, n2)
        var_a = var_f * (1.0 / n1 + 1.0 / n2)
        self.measured = (s_a, math.sqrt(var_a), math.nan, math.nan)
        if not self.gyro or n1 + n2 < 4:
            return s_a
        bias = w2 / n2
        span = t2 / n2 - t1 / n1
        s_g = gravity * (p2 / n2 - p1 / n1 + bias * span)
        step = (late[-1][0] - late[0][0]) / max(n2 - 1, 1)
        var_w = _pooled(w11, w1, n1, w22, w2, n2)
        var_g = gravity ** 2 * var_w * (step * span + span * span / n2)
        self.measured = (s_a, math.sqrt(var_a), s_g, math.sqrt(var_g))
        if not (var_a > 0.0 and var_g > 0.0):
            return s_a
        return (s_a / var_a + s_g / var_g) / (1.0 / var_a + 1.0 / var_g)

    @staticmethod
    def _after_last_change(late: list, cfg) -> list:
        """The late window's samples after a change inside it (``late``: (t, f,
        omega, psi))."""
        n = len(late)
        values = [r[1] for r in late]
        if n < 4 or not math.isfinite(cfg.standstill_change_threshold):
            return late
        x = np.asarray(values)
        i = np.arange(1, n)
        head = np.cumsum(x)[:-1]
        diff = np.abs(head / i - (x.sum() - head) / (n - i))
        z = diff / (cfg.accel_noise_stddev * np.sqrt(1.0 / i + 1.0 / (n - i)))
        k = int(np.argmax(z))
        if z[k] <= cfg.standstill_change_threshold:
            return late
        t_change = late[k][0]
        rest = [r for r in late[k + 1:] if r[0] > t_change + CHANGE_SPAN]
        return rest if rest else late[k + 1:]


def _pooled(sq1: float, s1: float, n1: int, sq2: float, s2: float, n2: int) -> float:
    """The variance about each window's own mean, pooled over the two windows
    (sums of squares sq, sums s, counts n)."""
    dof = n1 + n2 - 2
    if dof <= 0:
        return 0.0
    return max((sq1 - s1 * s1 / n1) + (sq2 - s2 * s2 / n2), 0.0) / dof


__all__ = ['CHANGE_SPAN', 'StandstillAttitude']
