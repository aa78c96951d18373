"""A driver for the mixed drive: a list of phases, each a pedal command.

Phase kinds (``level`` in brackets):

``coast``     no torque at all
``throttle``  motor pedal [fraction 0..1 of each motor's available torque]
``cruise``    hold the speed latched when the phase starts: a feed-forward of
              the resistances (drag, grade, rolling) plus a proportional term
              ``m R k_p (v_ref - v)``, on the four motors (negative torque,
              regeneration, downhill)
``brake``     friction brakes [total torque N m], split by the powertrain's
              brake distribution (65/35 front/rear), ``tanh(omega/0.5)``
``regen``     motor braking [total torque N m, negative], equal on the four
              motors (an EV's one-pedal deceleration: front/rear 50/50)
``until``     (any phase but cruise and stop) ends it when the speed reaches
              it: throttle from below, the others from above
``stop``      friction brakes [total torque N m] until the vehicle stands
              (v < ``standstill_speed``), then held for ``hold`` s; the load
              change happens in this hold

A command moves from one phase's value to the next with a raised cosine over
the new phase's ``ramp`` (a torque-rate limit, as a motor current loop and a
brake's pressure build-up have). The driver is updated between integration
steps (:meth:`Driver.advance`): phase changes, the latched cruise speed and
the standstill instant are fixed there, so that within a step the torque is a
smooth function of (t, state) and the run is deterministic.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reckf_ros.sim.vehicle import ramp

KINDS = ('coast', 'throttle', 'cruise', 'brake', 'regen', 'stop')


@dataclass(frozen=True)
class Phase:
    kind: str
    duration: float = 0.0        # s (for 'stop': the longest braking time before it stands)
    level: float = 0.0
    ramp: float = 0.5            # s, raised-cosine transition into this phase
    hold: float = 0.0            # s, 'stop' only: standstill time
    #: m/s: a throttle phase ends when v reaches it, a brake/regen/coast phase
    #: when v falls to it (``duration`` is then the longest it may last)
    until: float | None = None
    #: m/s^2, target lateral acceleration (positive left) of a turning drive
    #: (:mod:`reckf_ros.sim.steering`); 0 in every straight phase
    lateral: float = 0.0
    #: s, raised-cosine transition of ``lateral`` (None: ``ramp``)
    steer_ramp: float | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f'unknown phase kind {self.kind!r}; known: {KINDS}')


@dataclass(frozen=True)
class DrivePlan:
    phases: tuple
    cruise_gain: float = 0.5             # 1/s, k_p of the cruise control
    standstill_speed: float = 0.02       # m/s: below this the 'stop' phase stands

    def nominal_duration(self) -> float:
        return sum(p.duration + p.hold for p in self.phases)


def _commands(phase: Phase | None) -> np.ndarray:
    """(throttle fraction, cruise weight, brake torque, regen torque) of a phase."""
    c = np.zeros(4)
    if phase is None:
        return c
    if phase.kind == 'throttle':
        c[0] = phase.level
    elif phase.kind == 'cruise':
        c[1] = 1.0
    elif phase.kind in ('brake', 'stop'):
        c[2] = phase.level
    elif phase.kind == 'regen':
        c[3] = phase.level
    return c


class Driver:
    """Stateful phase sequencer; :meth:`torque` is the wheel-torque law."""

    def __init__(self, plan: DrivePlan, powertrain):
        self.plan = plan
        self.pt = powertrain
        fs = powertrain.brake_front_share
        self.brake_share = np.array([fs / 2, fs / 2, (1 - fs) / 2, (1 - fs) / 2])
        self.driven = np.asarray(powertrain.driven, dtype=float)
        self.index = -1
        self.start = 0.0
        self.prev = np.zeros(4)
        self.cur = np.zeros(4)
        self.v_ref = 0.0
        self.standstill_at = None        # t when the current 'stop' phase stood still
        self.log = []                    # (index, kind, level, t_start) per phase entered
        self.standstills = []            # (t_standstill, t_drive_off) of each stop phase
        self.finished = False
        self.model = None                # set by the model (cruise feed-forward)

    # -- sequencing (between steps) ------------------------------------------
    def _enter(self, i: int, t: float, v: float):
        if 0 <= self.index < len(self.plan.phases):
            # the value actually reached (a ramp may have been cut short)
            self.prev = self._blend(t)
        self.index, self.start = i, t
        self.standstill_at = None
        if i >= len(self.plan.phases):
            self.finished = True
            return
        ph = self.plan.phases[i]
        self.cur = _commands(ph)
        if ph.kind == 'cruise':
            self.v_ref = v
        if not self.log:
            self.prev = self.cur.copy()      # the drive starts in its first phase
        self.log.append((i, ph.kind, ph.level, t))

    def advance(self, t: float, y) -> None:
        """Called once per step boundary with the state y = [v, w1..w4, dF, x]."""
        v = float(y[0])
        if self.index < 0:
            self._enter(0, t, v)
        while not self.finished:
            ph = self.plan.phases[self.index]
            if ph.kind == 'stop':
                if self.standstill_at is None and v < self.plan.standstill_speed:
                    self.standstill_at = t
                end = (self.standstill_at + ph.hold if self.standstill_at is not None
                       else self.start + ph.duration)     # duration: longest braking time
                if t >= end:
                    self.standstills.append((self.standstill_at, t))
                    self._enter(self.index + 1, t, v)
                    continue
                break
            reached = ph.until is not None and (
                v >= ph.until if ph.kind == 'throttle' else v <= ph.until)
            if reached or t >= self.start + ph.duration - 1e-12:
                self._enter(self.index + 1, t, v)
                continue
            break

    # -- torque law (within a step) ------------------------------------------
    def _blend(self, t: float) -> np.ndarray:
        if self.finished or self.index < 0:
            return self.cur.copy()
        r = ramp(t, self.start, self.plan.phases[self.index].ramp)
        return self.prev + (self.cur - self.prev) * r

    def ramping(self, t0: float, t1: float) -> bool:
        """Whether the current phase's ramp overlaps [t0, t1]."""
        if self.finished or self.index < 0:
            return False
        end = self.start + self.plan.phases[self.index].ramp
        return t0 <= end and t1 >= self.start

    def commands(self, t: float) -> np.ndarray:
        return self._blend(t)

    def torque(self, t: float, omega, v: float, x: float):
        """(T per wheel N m, dT/dv and dT/dx per wheel, throttle fraction, brake torque)."""
        thr, wc, brk, regen = self._blend(t)
        pt = self.pt
        avail = np.minimum(pt.motor_peak_torque,
                           pt.motor_peak_power / np.maximum(np.abs(omega), 1e-6))
        T = thr * avail * self.driven - brk * self.brake_share * np.tanh(omega / pt.brake_omega)
        T = T + 0.25 * regen
        dT_dv = dT_dx = np.zeros(4)
        if wc > 0.0:
            ff, dff, dff_dx = self.model.cruise_torque(v, x, self.v_ref, self.plan.cruise_gain)
            tc = np.clip(ff, -avail, avail)
            T = T + wc * tc
            free = np.abs(ff) < avail
            dT_dv = np.where(free, wc * dff, 0.0)
            dT_dx = np.where(free, wc * dff_dx, 0.0)
        return T, dT_dv, dT_dx, thr, brk
