r"""Inputs averaged over each period of ``filter_rate`` (no ROS imports).

With ``filter_rate`` = f > 0 the estimators update once per period
:math:`T = 1/f`: every input channel (IMU specific force, gyro, wheel torques,
wheel speeds) is averaged over the period, and the period's IMU sample that
closes it hands the means on, each at the mean stamp of its samples,

.. math::
    \bar t = \frac1N \sum_k t_k, \qquad \bar u = \frac1N \sum_k u_k

(the mean of a signal that is linear over the period is its value at
:math:`\bar t`, so the pairing of forces and accelerations is kept). The
mean is also the anti-alias filter of the decimation: a boxcar of length T,
whose first zero lies at f. A period closes at the first IMU sample at least
:math:`T` after the sample that closed the one before (within
:data:`STAMP_TOLERANCE` of T, so stamp jitter does not skip a period). At an
input rate of f or below every period holds one sample of each channel, and
the estimators see exactly the samples they would see without averaging.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

#: share of the period by which an IMU stamp may fall short of it and still close it
STAMP_TOLERANCE = 0.01


class _Channel:
    """Running sums of one input's samples in the current period."""

    __slots__ = ('n', 't', 'values')

    def __init__(self):
        self.n, self.t, self.values = 0, 0.0, None

    def add(self, t: float, values: Sequence[float]) -> None:
        if self.n == 0:
            self.t, self.values = t, list(values)
        else:
            self.t += t
            sums = self.values
            for i, v in enumerate(values):
                sums[i] += v
        self.n += 1

    def take(self) -> Optional[tuple[float, list]]:
        """(mean stamp, mean values) of the period, and the sums cleared; None if empty."""
        n = self.n
        if n == 0:
            return None
        self.n = 0
        if n == 1:
            return self.t, self.values
        return self.t / n, [v / n for v in self.values]


class PeriodAverager:
    """The inputs of one estimator, averaged over periods of ``1 / rate`` seconds."""

    def __init__(self, rate: float):
        if not (rate > 0.0 and math.isfinite(rate)):
            raise ValueError(f'filter_rate must be a positive finite number, got {rate}')
        self.rate = rate
        self.period = 1.0 / rate
        self._close_after = self.period * (1.0 - STAMP_TOLERANCE)
        self.channels: dict[str, _Channel] = {}
        self._closed_at: Optional[float] = None

    def add(self, name: str, t: float, values: Sequence[float]) -> None:
        """One sample of a channel (a wheel input, the gyro) into the current period."""
        ch = self.channels.get(name)
        if ch is None:
            ch = self.channels[name] = _Channel()
        ch.add(t, values)

    def add_imu(self, t: float, values: Sequence[float]) -> bool:
        """One IMU sample; True when it closes the period (then :meth:`take` the means).
        A stamp before the last closing one (a replay looped, a clock reset) starts
        afresh: what the open period held belongs to the other time line."""
        last = self._closed_at
        if last is not None and t < last:
            self.restart()
            last = None
        self.add('imu', t, values)
        if last is not None and 0.0 <= t - last < self._close_after:
            return False
        self._closed_at = t
        return True

    def take(self, name: str) -> Optional[tuple[float, list]]:
        """The closed period's mean of one channel: (stamp, values), or None."""
        ch = self.channels.get(name)
        return None if ch is None else ch.take()

    def restart(self) -> None:
        """Forget the open period (a time jump, a reset)."""
        self.channels.clear()
        self._closed_at = None
