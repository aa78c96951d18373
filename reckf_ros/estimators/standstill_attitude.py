r"""The accelerometer's offset change across a stop: cargo tilting the body (no ROS
imports).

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
        self._clear()

    def _clear(self) -> None:
        self.n0, self.s0 = 0, 0.0            # the first window: count, sum
        self.closed = False                  # the first window ended at a change
        self.t_ref_end = -math.inf           # its last sample's stamp
        self.recent: deque = deque()         # (t, f) of the last window + gap

    def watch(self, t: float, f: float, standing_for: float, cfg) -> None:
        """One standing sample (specific force f, m/s^2), ``standing_for`` seconds
        into the stop."""
        settle, window = cfg.standstill_settle_time, cfg.standstill_offset_window
        if standing_for < settle:
            self._clear()
            return
        recent = self.recent
        recent.append((t, f))
        if standing_for < settle + window and not self.closed:
            self.n0 += 1
            self.s0 += f
            self.t_ref_end = t
            self._close_on_change(t, cfg)
        while recent and recent[0][0] < t - window - cfg.standstill_offset_gap:
            recent.popleft()

    def _close_on_change(self, t: float, cfg) -> None:
        """End the first window at a change: the samples of the span in which it
        showed leave the window."""
        span = [f for ts, f in self.recent if ts > t - CHANGE_SPAN]
        n_ref = self.n0 - len(span)
        if n_ref < len(span):
            return                           # no reference yet to compare with
        ref = (self.s0 - sum(span)) / n_ref
        sigma = cfg.accel_noise_stddev * math.sqrt(1.0 / len(span) + 1.0 / n_ref)
        if abs(sum(span) / len(span) - ref) > cfg.standstill_change_threshold * sigma:
            self.n0, self.s0, self.closed = n_ref, ref * n_ref, True
            self.t_ref_end = t - CHANGE_SPAN

    def release(self, cfg) -> Optional[float]:
        """Driving off: the offset change between the two windows (m/s^2), or None
        when the stop was too short for two windows apart; the windows are
        cleared."""
        shift = None
        if self.n0 and self.recent:
            t_end = self.recent[-1][0] - cfg.standstill_offset_gap
            t_start = t_end - cfg.standstill_offset_window
            late = self._after_last_change(
                [(t, f) for t, f in self.recent if t_start <= t <= t_end], cfg)
            if late and t_start > self.t_ref_end:    # the windows must not overlap
                shift = sum(late) / len(late) - self.s0 / self.n0
        self._clear()
        return shift

    @staticmethod
    def _after_last_change(late: list, cfg) -> list:
        """The late window's values after a change inside it (``late``: (t, f)
        pairs)."""
        n = len(late)
        values = [f for _t, f in late]
        if n < 4 or not math.isfinite(cfg.standstill_change_threshold):
            return values
        x = np.asarray(values)
        i = np.arange(1, n)
        head = np.cumsum(x)[:-1]
        diff = np.abs(head / i - (x.sum() - head) / (n - i))
        z = diff / (cfg.accel_noise_stddev * np.sqrt(1.0 / i + 1.0 / (n - i)))
        k = int(np.argmax(z))
        if z[k] <= cfg.standstill_change_threshold:
            return values
        t_change = late[k][0]
        rest = [f for t, f in late[k + 1:] if t > t_change + CHANGE_SPAN]
        return rest if rest else values[k + 1:]


__all__ = ['CHANGE_SPAN', 'StandstillAttitude']
