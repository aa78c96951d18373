r"""The four wheels' torque and speed as the estimators use them: the inputs of Eq. (1)-(2).

Each sample is checked (four finite values), cleaned of isolated spikes
(:class:`~reckf_ros.signals.SpikeFilter`, one per signal) and kept with its
stamp; the wheel speeds are also differentiated
(:class:`~reckf_ros.signals.CausalSlope`, :math:`\dot\omega`), and the
torques carried to an IMU stamp with their slope. From them the four tyre
forces of Eq. (1)-(2) (:func:`~reckf_ros.models.tyre_force`).

Each estimator owns one :class:`WheelInputs` (in the nodes each estimator is
alone in its process). An offline replay drives both estimators in one
process; when they condition the wheels alike (equal :class:`WheelConditioning`:
the parameters the table flags :attr:`~reckf_ros.parameters.Rebuild.WHEELS`),
they share one object, which the replay feeds
once per message: the same numbers, computed once (:meth:`share`). A shared
object is left (:meth:`detach`) by an estimator that resets or changes one
of those parameters, so the other keeps the state it would have kept alone.
"""
from __future__ import annotations

import copy
import math
from collections import Counter
from typing import Optional, Sequence

from .. import models, parameters
from ..signals import CausalSlope, SpikeFilter

#: the parameters the conditioning reads (flagged WHEELS in the table), typed and
#: frozen; two estimators may share one object only when these are equal
WheelConditioning = parameters.WheelConditioning


def spike_filter(c, floor: float, size: int) -> SpikeFilter:
    """The spike check of one raw signal (``c``: a config with the spike parameters),
    never flagging a step below ``floor``."""
    return SpikeFilter(c.spike_threshold, floor, c.spike_smoothing, size=size,
                       max_run=c.spike_max_run, common=c.spike_common_channels)


def four_floats(values: Sequence[float]) -> Optional[list]:
    """The four values as a list of floats, or None (not four, or not finite)."""
    try:
        if len(values) != 4:
            return None
        out = list(map(float, values))
    except (TypeError, ValueError):
        return None
    # one check of the sum; the exact one only when it fails (it may overflow)
    if not math.isfinite(sum(out)) and not all(map(math.isfinite, out)):
        return None
    return out


class WheelInputs:
    """Torques and speeds of the four wheels (FL, FR, RL, RR), with their stamps.

    ``rejected`` counts the samples refused (``<input>_non_finite``), the
    channels the spike check replaced (``<input>_spike``) and what an adapter
    refused of a wheel message (:meth:`reject`); the estimators report these
    with their own counts.
    """

    def __init__(self, cfg):
        self.rejected: Counter = Counter()
        self.users = 1                      # estimators holding this object
        self._c: Optional[WheelConditioning] = None
        self.configure(cfg)

    # ------------------------------------------------------------ set-up
    def configure(self, cfg) -> None:
        """Take the conditioning parameters from ``cfg`` (an estimator's config); a new
        differentiator window restarts the differentiator, and the spike checks start
        again (as a new estimator's)."""
        c = parameters.config(WheelConditioning, cfg)
        first = self._c is None
        if first or c.wheel_accel_window != self._c.wheel_accel_window:
            self.slope = CausalSlope(c.wheel_accel_window, size=4)
        self.spikes = {'wheel_torque': spike_filter(c, c.torque_spike_floor, 4),
                       'wheel_speed': spike_filter(c, c.wheel_speed_spike_floor, 4)}
        self._c = c
        self._forces_at = None
        if first:
            self.restart()

    def same_conditioning(self, cfg) -> bool:
        """True when ``cfg`` (an estimator's config) conditions the wheels as this
        object does."""
        return parameters.config(WheelConditioning, cfg) == self._c

    def share(self) -> 'WheelInputs':
        """One more estimator holds this object (see the module docstring)."""
        self.users += 1
        return self

    def detach(self) -> 'WheelInputs':
        """This object for an estimator that is about to change it: itself when it
        is the only holder, else a copy of it (state and counts) of its own."""
        if self.users == 1:
            return self
        self.users -= 1
        own = copy.deepcopy(self)
        own.users = 1
        return own

    def restart(self) -> None:
        """Forget the samples (a time restart): stamps, differentiator, spike checks."""
        self.slope.reset()
        self.stamps: dict[str, float] = {}
        self.torque: Optional[list] = None
        self.omega: Optional[list] = None
        self.steering: Optional[tuple] = None     # (stamp, delta_l, delta_r), rad
        self._torque_prev = None            # (stamp, torques) of the sample before
        self._forces_at = None              # (IMU stamp, tyre forces) last computed
        for f in self.spikes.values():
            f.reset()

    # ------------------------------------------------------------ inputs
    def reject(self, reason: str) -> None:
        """Count a wheel message refused before it reached :meth:`add_torque` /
        :meth:`add_speed` (e.g. by the message adapter)."""
        self.rejected[reason] += 1

    def _despike(self, name: str, values: list) -> list:
        out, flags = self.spikes[name].filter(values)
        if True in flags:
            self.rejected[f'{name}_spike'] += sum(flags)
        return out

    def add_torque(self, t: float, torques: Sequence[float]) -> bool:
        """Four wheel torques, N m; positive drives. False (counted) when refused."""
        a = four_floats(torques)
        if a is None or not math.isfinite(t):
            self.rejected['wheel_torque_non_finite'] += 1
            return False
        last = self.stamps.get('wheel_torque')
        fresh = last is not None and last < t <= last + self._c.max_time_jump
        self._torque_prev = (last, self.torque) if fresh and self.torque is not None else None
        self.torque = self._despike('wheel_torque', a)
        self.stamps['wheel_torque'] = t
        self._forces_at = None
        return True

    def add_speed(self, t: float, omegas: Sequence[float]) -> bool:
        """Four wheel speeds, rad/s; also feeds the differentiator. False (counted)
        when refused."""
        a = four_floats(omegas)
        if a is None or not math.isfinite(t):
            self.rejected['wheel_speed_non_finite'] += 1
            return False
        last = self.stamps.get('wheel_speed')
        if last is not None and (t < last or t - last > self._c.max_time_jump):
            self.slope.reset()
        self.omega = a = self._despike('wheel_speed', a)
        self.stamps['wheel_speed'] = t
        self.slope.add(t, a)
        self._forces_at = None
        return True

    def add_steering(self, t: float, angles: Sequence[float]) -> bool:
        """The front road-wheel angles (FL, FR; rad, positive left) of the wheel
        speeds' message (the ``steering_joints``). False when not two finite values."""
        try:
            d_l, d_r = map(float, angles)
        except (TypeError, ValueError):
            return False
        if not math.isfinite(d_l + d_r + t):
            return False
        self.steering = (t, d_l, d_r)
        return True

    # ----------------------------------------------------------- outputs
    @property
    def accel(self) -> Optional[list]:
        """dw/dt of the four wheels, rad/s^2 (None before two speed samples)."""
        return self.slope.value

    def torque_at(self, t: float) -> list:
        """Wheel torques carried from their stamp to the IMU stamp ``t`` with their
        slope (backward difference of the last two samples: over the few
        milliseconds carried its noise is 1 N m a wheel): the accelerometer answers to the force of
        its own instant. During a pedal ramp of 530 N m/s per wheel a torque
        7 ms old is 15 kN/s x 7 ms = 100 N short, 0.08 m/s^2 of the 1270 kg car,
        which a filter with an offset state takes for one."""
        prev = self._torque_prev
        if prev is None:
            return self.torque
        t_prev, tq_prev = prev
        t_now = self.stamps['wheel_torque']
        k = (t - t_now) / (t_now - t_prev)
        return [a + k * (a - b) for a, b in zip(self.torque, tq_prev)]

    def tyre_forces(self, t: Optional[float] = None) -> Optional[list]:
        """The four tyre forces of Eq. (1)-(2) at the IMU stamp ``t`` (the torques
        as they are when ``t`` is None), floats; None before a torque and two speeds.
        Kept until the next sample, so a second estimator sharing this object
        gets the same list without computing it again."""
        cached = self._forces_at
        if cached is not None and cached[0] == t:
            return cached[1]
        accel = self.slope.value
        if accel is None or self.torque is None:
            return None
        torque = self.torque if t is None else self.torque_at(t)
        R, J = self._c.wheel_radius, self._c.wheel_inertia
        force = models.tyre_force
        forces = [force(tq, acc, R, J) for tq, acc in zip(torque, accel)]
        self._forces_at = (t, forces)
        return forces
