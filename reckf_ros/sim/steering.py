"""The driver's steering in a turning drive: a lateral-acceleration profile.

Each :class:`~reckf_ros.sim.driver.Phase` may carry a target lateral
acceleration ``lateral`` (m/s^2, positive to the left). The target moves from
one phase's value to the next with a raised cosine over the phase's
``steer_ramp`` (default: its ``ramp``), on the phase clock of the same
:class:`~reckf_ros.sim.driver.Driver` that works the pedals.

The steering law (road-wheel angle delta of the bicycle model, rad) is the
steady-state feed-forward of the linear single-track model plus a yaw-rate
feedback that corrects for what it leaves out (saturation, load transfer,
combined slip)::

    r_ref = a_ref / u_s,            u_s = max(u, 1 m/s)
    delta = (L / u_s^2 + K) a_ref + k_r (r_ref - r)

(K: understeer gradient, rad per m/s^2; k_r = 0.1 s). The two front wheels
steer by Ackermann's geometry (the inner wheel more)::

    tan delta_L = tan delta / (1 - T_f tan delta / (2 L))
    tan delta_R = tan delta / (1 + T_f tan delta / (2 L))
"""
from __future__ import annotations

import numpy as np

from reckf_ros.sim.vehicle import ramp


def ackermann(delta, track: float, wheelbase: float):
    """(delta_L, delta_R) of a mean road-wheel angle ``delta`` (arrays)."""
    t = np.tan(delta)
    k = track / (2.0 * wheelbase)
    return np.arctan(t / (1.0 - k * t)), np.arctan(t / (1.0 + k * t))


def has_steering(plan) -> bool:
    return any(getattr(p, 'lateral', 0.0) != 0.0 for p in plan.phases)


class Steering:
    """Target lateral acceleration on the driver's phase clock, and the steering law."""

    def __init__(self, driver, wheelbase: float, understeer: float, yaw_gain: float = 0.1):
        self.driver = driver
        self.L, self.K, self.kr = wheelbase, understeer, yaw_gain
        self.index = None
        self.prev = self.cur = 0.0

    def _ramp_time(self, i: int) -> float:
        ph = self.driver.plan.phases[i]
        return ph.ramp if ph.steer_ramp is None else ph.steer_ramp

    def advance(self) -> None:
        """After ``driver.advance``: latch the new phase's target (between steps)."""
        d = self.driver
        if d.index == self.index:
            return
        if self.index is None:
            self.prev = self.cur = self._target(d.index)
        else:
            self.prev = self.target(d.start)     # the value reached when the phase changed
            self.cur = self._target(d.index)
        self.index = d.index
        self._start = d.start

    def _target(self, i: int) -> float:
        phases = self.driver.plan.phases
        return phases[i].lateral if 0 <= i < len(phases) else 0.0

    def target(self, t: float) -> float:
        """a_ref(t), m/s^2."""
        if self.index is None or not 0 <= self.index < len(self.driver.plan.phases):
            return self.cur
        return self.prev + (self.cur - self.prev) * ramp(t, self._start,
                                                         self._ramp_time(self.index))

    def ramping(self, t0: float, t1: float) -> bool:
        if self.index is None or not 0 <= self.index < len(self.driver.plan.phases):
            return False
        end = self._start + self._ramp_time(self.index)
        return self.prev != self.cur and t0 <= end and t1 >= self._start

    def angle(self, t: float, u, r):
        """Mean road-wheel angle delta, rad (u, r arrays of a batch)."""
        a_ref = self.target(t)
        us = np.maximum(u, 1.0)
        return (self.L / (us * us) + self.K) * a_ref + self.kr * (a_ref / us - r)
