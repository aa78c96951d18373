r"""What both estimators share: parameters, filter choice, time, inputs, diagnostics.

Plain timestamped samples in (seconds, SI units, wheels in the order FL, FR,
RL, RR), estimate + standard deviation + status out. No ROS imports.

Synchronisation: the IMU drives the filters. Each ``add_imu`` runs one
predict and, when the latest wheel (and, for the CG, speed) samples are no
older than ``max_input_age`` and the gating finds information in the data,
one update; it always returns the current estimate, so a caller can publish
one estimate per IMU sample. Other inputs are stored (the wheels' in a
:class:`~reckf_ros.estimators.wheels.WheelInputs`, whose speeds also feed the
differentiator) and used by the next IMU sample.

Time: a stamp that goes backwards, or jumps forward by more than
``max_time_jump``, restarts the time handling (differentiators, speed
observer, input buffers) but keeps the estimate and its variance.

The IMU's specific force is first freed of the body's own pitch when
``imu_pitch_gradient`` is set (:func:`~reckf_ros.models.road_specific_force`).

Standstill release: cargo and passengers change while the vehicle stands.
Each time step watches the speed (the ground speed when fresh, else the
mean wheel speed times R); after a standstill (speed below
``standstill_speed`` for at least ``standstill_min_duration``) the first
moving sample calls :meth:`_Estimator._release_after_standstill`, which
raises the state's variance back to its initial value, so that the estimate
can move to a changed load within the first seconds of driving. No update is
made while the vehicle stands (skip reason ``standstill``). Counted in the
diagnostics (``standstill_releases``). While it stands the published variance
grows toward that release value
(:meth:`~.update_guards.UpdateGuards._standstill_variances`; diagnostics
``<state>_variance``).
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from .. import models, parameters
from ..filters import CKF, RECKF, LinearKF
from ..signals import SpikeFilter, StandstillDetector
from . import wheels as wheels_mod
from .lateral import LateralInputs
from .update_guards import UpdateGuards
from .wheels import WheelInputs

_WHEEL_INPUTS = ('wheel_torque', 'wheel_speed')

#: Q is set again only when dt or q changes by more than this fraction: a speed-up,
#: not a tuning (sample-time jitter would re-set it at every sample); the estimators'
#: figures were validated with it
Q_REFRESH = 0.05


@dataclass
class Estimate:
    """One output sample: the estimate after this IMU sample's step."""

    t: float
    value: float
    stddev: float
    updated: bool                    # an update was accepted at this sample
    skipped: Optional[str] = None    # why not, if not
    innovation: Optional[tuple] = None   # y of the update, floats (None if none)
    extra: dict = field(default_factory=dict)


class _Estimator(UpdateGuards):
    """What both estimators share: parameters, filter choice, time, bookkeeping; the
    update's guards (gate, physical range, variance raise) are :class:`UpdateGuards`'."""

    node = ''
    state_name = ''

    def __init__(self, params: Optional[Mapping[str, Any]] = None):
        self._take_params(parameters.resolve(self.node, params))
        self.filter = None
        self._rejected: Counter = Counter()  # inputs refused, by reason (and the wheels')
        self.skipped: Counter = Counter()    # IMU samples without update, by reason
        self.updates = 0
        self.resets = 0
        self.time_resets = 0
        self._reset_unreported = False
        self._stamps: dict[str, float] = {}
        self._last_imu_t: Optional[float] = None
        self.wheels = WheelInputs(self.cfg)
        self.lateral = LateralInputs(self.cfg)
        self._ground_speed: Optional[float] = None
        self.standstill = StandstillDetector(self.cfg.standstill_speed,
                                             self.cfg.standstill_min_duration)
        self.standstill_releases = 0
        self._spikes = {'imu': self._imu_spike_filter()}
        self._init_guards()
        self._init_filter(*self._initial_state())

    # ----------------------------------------------------------- filter
    def _initial_state(self):
        raise NotImplementedError

    def _models(self):
        """(fx, hx) of the filter."""
        raise NotImplementedError

    def _R(self) -> np.ndarray:
        raise NotImplementedError

    def _linear_model(self):
        """``h(u) -> (H, c)`` when h is linear in the state, :math:`h(x, u) = H x + c`
        (the filter is then :class:`~reckf_ros.filters.LinearKF`, the cubature
        filters' numbers in closed form), else None (CKF or RECKF on ``_models``)."""
        return None

    #: fx(X, u) / hx(X, u) take all cubature points at once (core's vectorized=)
    _vectorized = False

    def _init_filter(self, x0, P0) -> None:
        """``algorithm`` ckf: the CKF, or on a linear h the covariance-form posterior;
        reckf: the RECKF, or on a linear h its information-form posterior Eq. (27)
        with bound r and the inflation cap."""
        Q = np.zeros((len(x0), len(x0)))
        linear = self._linear_model()
        c = self.cfg
        robust = c.algorithm != 'ckf'
        cap = self._inflation_cap()
        if linear is not None:
            self.filter = LinearKF(x0, P0, Q, self._R(), h=linear,
                                   r=self._robust_bound() if robust else None,
                                   inflation_cap=cap if robust else None)
        elif not robust:
            self.filter = CKF(*self._models(), x0, P0, Q, self._R(), vectorized=self._vectorized)
        else:
            self.filter = RECKF(*self._models(), x0, P0, Q, self._R(),
                                rho=c.cubature_rho, r=self._robust_bound(),
                                inflation_cap=cap, vectorized=self._vectorized)
        self._q_dt = 0.0
        self._q_set = None

    def _robust_bound(self) -> float:
        """r of Eq. (27) in the filter's state units."""
        raise NotImplementedError

    def _inflation_cap(self) -> Optional[float]:
        """RECKF's inflation cap (``robust_inflation_cap``); None: Eq. (27) as printed."""
        return self.cfg.robust_inflation_cap

    def _converged_stddev(self) -> float:
        """The stddev below which the estimate counts as converged."""
        raise NotImplementedError

    def _set_process_noise(self, dt: float, q) -> None:
        # Q = diag(q^2) dt (random walks; q a number or one per state);
        # re-set only when dt or q changes noticeably (Q_REFRESH); plain floats, and the
        # filter takes the diagonal matrix unchecked (it is one by construction)
        n = self.filter.n
        qq = (float(q),) * n if not hasattr(q, '__len__') else tuple(map(float, q))
        if len(qq) != n:
            raise ValueError(f'process noise for {n} states, got {len(qq)}')
        last = self._q_set
        refresh = Q_REFRESH
        changed = last is None or abs(dt - self._q_dt) > refresh * max(self._q_dt, 1e-9)
        if not changed:
            for a, b in zip(qq, last):
                if abs(a - b) > refresh * abs(b):
                    changed = True
                    break
        if changed:
            self._q_dt, self._q_set = dt, qq
            self.filter.set_noise(Q=np.diag([v * v * dt for v in qq]), check=False)

    @property
    def estimate(self) -> float:
        return self.filter.x_floats[0]

    @property
    def stddev(self) -> float:
        """The published stddev: the filter's, widened while the vehicle stands by
        what a load change may have added (:meth:`_standstill_variances`)."""
        return self._stddev_of(self._variance(0))

    def _variance(self, i: int, published: bool = True) -> float:
        """State i's variance P_ii; ``published``: times the noise scale seen
        (:meth:`_variance_factor`) but not beyond the prior's (the variance a
        standstill release raises to: what the data taught, not the prior, is
        what a heavier noise makes less certain), plus the standstill's growth."""
        v = self.filter.P_floats[i][i]
        if not published:
            return v
        factor = self._variance_factor()
        if factor > 1.0:
            v = min(factor * v, max(v, self._released_variances()[i]))
        grown = self._standstill_variances()
        return v + grown[i] if i < len(grown) else v

    def _stddev_of(self, variance: float) -> float:
        """The estimate's stddev from its state's variance (state units)."""
        return math.sqrt(variance)

    @property
    def algorithm(self) -> str:
        return self.cfg.algorithm

    @property
    def converged(self) -> bool:
        # the filter's own variance: a stop widens the band, it does not unlearn
        return (self.updates >= self.cfg.converged_min_updates
                and self._stddev_of(self._variance(0, False)) <= self._converged_stddev())

    def reset(self) -> None:
        """Back to the initial value and variance (the ``~/reset`` service)."""
        self.wheels = self.wheels.detach()
        self._init_filter(*self._initial_state())
        self.updates = 0
        self._restart_time()

    def _hard_reset(self, reason: str) -> None:
        """The filter failed (non-finite result): start again, and say so."""
        self.resets += 1
        self._reset_unreported = True
        self._rejected[reason] += 1
        self.reset()

    # ------------------------------------------------------- parameters
    def _take_params(self, values: dict) -> None:
        """The resolved parameters: ``params`` (the dict, as given to the nodes and
        tools) and ``cfg``, the same values read once into this node's frozen
        config (:func:`~reckf_ros.parameters.config_class`), which the estimator
        code reads."""
        self.params = values
        self.cfg = parameters.config(parameters.config_class(self.node), values)

    def set_params(self, changes: Mapping[str, Any]) -> None:
        """Apply parameter changes; all or nothing.

        Raises ``KeyError``/``ValueError`` (with the reason) and changes
        nothing when a value is refused. The running estimate is kept: a new
        ``algorithm`` or ``cubature_rho`` re-seeds the new filter from the
        current estimate and variance (the parameters flagged
        :attr:`~reckf_ros.parameters.Rebuild.FILTER` in the table).
        """
        new = dict(self.params)
        for name, value in changes.items():
            if name not in parameters.PARAMS or self.node not in parameters.PARAMS[name].nodes:
                raise KeyError(f'{self.node} has no parameter {name!r}')
            new[name] = parameters.coerce(name, value)
        reason = parameters.validate_together(new)
        if reason:
            raise ValueError(reason)
        old = self.cfg
        self._take_params(new)
        c = self.cfg
        if parameters.rebuilds(old, c) & parameters.FILTER:
            x, P = self.filter.x.copy(), self.filter.P.copy()
            self._init_filter(x, P)
        else:
            self.filter.R = self._R()
            if getattr(self.filter, 'r', None) is not None:     # RECKF, robust LinearKF
                self.filter.r = self._robust_bound()
                self.filter.inflation_cap = self._inflation_cap()
            self._q_dt = 0.0
            self._q_set = None
        self.wheels = self.wheels.detach()
        self.wheels.configure(c)
        self.lateral.cfg = c
        self._spikes = {'imu': self._imu_spike_filter()}
        self.standstill.speed_threshold = c.standstill_speed
        self.standstill.min_duration = c.standstill_min_duration
        self._on_params_changed(old)

    def _on_params_changed(self, old) -> None:
        """After a parameter change (``old``: the config before it)."""

    # ------------------------------------------------------------ inputs
    def _imu_spike_filter(self) -> SpikeFilter:
        return wheels_mod.spike_filter(self.cfg, self.cfg.imu_spike_floor, 1)

    def _despike_imu_sample(self, a_x: float) -> float:
        """One IMU sample with an isolated spike replaced (:class:`SpikeFilter`);
        each replaced sample is counted as ``rejected.imu_spike``."""
        out, replaced = self._spikes['imu'].filter_one(a_x)
        if replaced:
            self._rejected['imu_spike'] += 1
        return out

    @property
    def rejected(self) -> Counter:
        """Inputs refused, by reason: this estimator's own and its wheel inputs'."""
        return self._rejected + self.wheels.rejected

    def reject(self, reason: str) -> None:
        """Count an input refused before it reached the estimator (e.g. by a node)."""
        self._rejected[reason] += 1

    def share_wheels_with(self, other: '_Estimator') -> bool:
        """Use ``other``'s wheel inputs (:class:`WheelInputs`: one object for the two
        estimators of an offline replay, fed once) when both condition the wheels
        alike and neither has had a wheel sample yet; True when shared."""
        mine, theirs = self.wheels, other.wheels
        if mine is theirs:
            return True
        if mine.stamps or theirs.stamps or mine.rejected or not theirs.same_conditioning(self.cfg):
            return False
        self.wheels = theirs.share()
        return True

    def reject_wheels(self, reason: str) -> None:
        """Count a wheel message refused before it reached the estimator."""
        self.wheels.reject(reason)

    def add_wheel_torque(self, t: float, torques: Sequence[float]) -> bool:
        """Four wheel torques, N m (FL, FR, RL, RR); positive drives."""
        return self.wheels.add_torque(t, torques)

    def add_wheel_speed(self, t: float, omegas: Sequence[float]) -> bool:
        """Four wheel speeds, rad/s (FL, FR, RL, RR); also feeds the differentiator."""
        return self.wheels.add_speed(t, omegas)

    def add_pitch_rate(self, t: float, rate: float) -> bool:
        """The IMU's pitch rate (angular_velocity.y, rad/s, REP-103), when its message
        has one: kept with its stamp for the IMU sample of the same stamp."""
        if not (math.isfinite(rate) and math.isfinite(t)):
            self._rejected['pitch_rate_non_finite'] += 1
            return False
        self._pitch_rate = (t, rate)
        return True

    def _body_pitch_rate(self, t: float) -> float:
        """The pitch rate kept by :meth:`add_pitch_rate`, the yaw's share in a rolled
        turn removed (Eq. 15.3, :meth:`.LateralInputs.pitch_rate`)."""
        return self.lateral.pitch_rate(t, self._pitch_rate[1], self._ground_speed,
                                       self.cfg.gravity)

    def add_yaw_rate(self, t: float, rate: float) -> bool:
        """The IMU's yaw rate (angular_velocity.z, rad/s, positive left), when its
        message has a gyro: the wheels' ground speeds and the lateral gate
        (:mod:`~reckf_ros.estimators.lateral`)."""
        return self._lateral_input('yaw_rate', self.lateral.add_yaw_rate(t, rate))

    def add_lateral_accel(self, t: float, a_y: float) -> bool:
        """The IMU's lateral specific force (linear_acceleration.y, m/s^2), when its
        message has one: the lateral gate."""
        return self._lateral_input('lateral_accel', self.lateral.add_lateral_accel(t, a_y))

    def add_steering(self, t: float, angles: Sequence[float]) -> bool:
        """The two front road-wheel angles (FL, FR; rad, positive left) of the
        ``steering_joints``: the steered wheels' ground speeds."""
        return self._lateral_input('steering', self.wheels.add_steering(t, angles))

    def _lateral_input(self, name: str, ok: bool) -> bool:
        if not ok:
            self._rejected[f'{name}_non_finite'] += 1
        return ok

    @property
    def _omega(self) -> Optional[list]:
        return self.wheels.omega

    def _wheel_accel(self) -> Optional[list]:
        return self.wheels.accel

    def _tyre_forces(self, t: Optional[float] = None) -> Optional[list]:
        """The four tyre forces of Eq. (1)-(2) (:meth:`WheelInputs.tyre_forces`), floats."""
        return self.wheels.tyre_forces(t)

    def _stamp(self, name: str) -> Optional[float]:
        """Stamp of the last accepted sample of input ``name``, or None."""
        return self.wheels.stamps.get(name) if name in _WHEEL_INPUTS else self._stamps.get(name)

    def _stale(self, t: float, names: Sequence[str]) -> Optional[str]:
        for name in names:
            ts = self._stamp(name)
            if ts is None:
                return f'no_{name}'
            if t - ts > self.cfg.max_input_age:
                return f'stale_{name}'
        return None

    def input_age(self, now: Optional[float] = None) -> float:
        """Age (s) of the oldest input this estimator needs, at ``now`` (stamp time)."""
        now = self._last_imu_t if now is None else now
        needed = self._needed_inputs()
        if now is None:
            return math.inf
        stamps = [self._stamp(n) for n in needed]
        ages = [math.inf if ts is None else now - ts for ts in stamps]
        ages.append(now - self._last_imu_t if self._last_imu_t is not None else math.inf)
        return max(ages)

    def _needed_inputs(self) -> Sequence[str]:
        return ('wheel_torque', 'wheel_speed')

    #: replace IMU spikes before use (the CG's speed observer integrates a_x);
    #: the mass filter leaves them to its innovation gate instead
    _despike_imu = True

    def _road_specific_force(self, a_x: float) -> float:
        """The IMU's specific force: despiked (when ``_despike_imu``), pitch removed
        (when ``imu_pitch_gradient`` is set)."""
        c = self.cfg
        if self._despike_imu:
            a_x = self._despike_imu_sample(a_x)
        if not c.imu_pitch_gradient:
            return a_x
        return models.road_specific_force(a_x, c.imu_pitch_gradient, c.gravity)

    # -------------------------------------------------------- standstill
    def add_velocity(self, t: float, v: float) -> bool:
        """Ground speed, m/s (the ``velocity`` topic); non-finite is refused.

        A stamp that goes backwards or jumps by more than ``max_time_jump``
        restarts what integrates it; :meth:`_use_velocity` is what each
        estimator does with the sample."""
        if not (math.isfinite(v) and math.isfinite(t)):
            self._rejected['velocity_non_finite'] += 1
            return False
        last = self._stamps.get('velocity')
        jumped = last is not None and (t < last or t - last > self.cfg.max_time_jump)
        self._use_velocity(t, v, jumped)
        self._stamps['velocity'] = t
        self._ground_speed = v
        return True

    def _use_velocity(self, t: float, v: float, jumped: bool) -> None:
        raise NotImplementedError

    def _standstill_speed(self, t: float) -> Optional[float]:
        """|v| for the standstill check: fresh ground speed, else mean wheel speed x R."""
        age = self.cfg.max_input_age
        ts = self._stamps.get('velocity')
        if ts is not None and t - ts <= age and self._ground_speed is not None:
            return abs(self._ground_speed)
        ts = self.wheels.stamps.get('wheel_speed')
        o = self.wheels.omega
        if ts is not None and t - ts <= age and o is not None:
            return abs(0.25 * (o[0] + o[1] + o[2] + o[3])) * self.cfg.wheel_radius
        return None

    def _watch_standstill(self, t: float) -> None:
        speed = self._standstill_speed(t)
        if speed is not None and self.standstill.update(t, speed):
            self.standstill_releases += 1
            self._release_after_standstill()

    def _release_after_standstill(self) -> None:
        r"""Driving off after a standstill: let the estimate move again.

        Each released state's variance is raised to at least its initial
        value, :math:`P \leftarrow P + \mathrm{diag}(\max(0, P_{0,ii} - P_{ii}))`
        (adding a non-negative diagonal keeps P positive definite; the
        estimate itself is kept, so an unchanged load costs nothing but a
        few updates of re-convergence).
        """
        self._raise_variance()

    def _variance_state(self) -> str:
        """Diagnostics: whether the published variance grows because the vehicle
        stands (``growing (standstill 4.2 s)``, ``at release cap (...)``)."""
        stand = self.standstill
        if not stand.standing:
            return 'moving'
        grown = self._standstill_variances()
        if not grown:
            return 'constant (standstill, no change configured)'
        t_s = stand.standstill_duration
        capped = all(g < v * v * t_s for g, v in zip(grown, self._standstill_change()) if v)
        return f"{'at release cap' if capped else 'growing'} (standstill {t_s:.1f} s)"

    # -------------------------------------------------------------- time
    def _check_time(self, t: float) -> Optional[float]:
        """dt since the last IMU sample, or None when the time handling restarts."""
        last = self._last_imu_t
        self._last_imu_t = t
        if last is None:
            return None
        dt = t - last
        if dt < 0.0 or dt > self.cfg.max_time_jump:
            self.time_resets += 1
            self._restart_time(keep_imu=True)
            return None
        return dt

    def _restart_time(self, keep_imu: bool = False) -> None:
        # a shared WheelInputs is restarted by both estimators at the same IMU
        # sample, with no wheel sample between: once or twice is the same
        self.wheels.restart()
        if hasattr(self, 'lateral'):
            self.lateral.restart()
        self._stamps.clear()
        self._ground_speed = None
        self.standstill.reset()
        self._spikes['imu'].reset()
        if not keep_imu:
            self._last_imu_t = None

    def _emit(self, t: float, updated: bool, skipped: Optional[str], **extra) -> Estimate:
        if skipped:
            self.skipped[skipped] += 1
        innov = self.filter.y_floats if updated else None
        return Estimate(t, self.estimate, self.stddev, updated, skipped, innov, extra)

    def _predict_to(self, t: float, dt: float, q: float):
        """Time update to ``t``; then (tyre forces, None) if an update may follow,
        else (None, the reason it may not)."""
        self._set_process_noise(dt, q)
        try:
            self.filter.predict()
        except (ValueError, np.linalg.LinAlgError, OverflowError):
            self._hard_reset('filter_failure')
            return None, 'filter_failure'
        why = self._stale(t, self._needed_inputs())
        if why:
            return None, why
        self._watch_standstill(t)
        if self.standstill.standing:
            return None, 'standstill'
        forces = self._tyre_forces(t)
        return (forces, None) if forces is not None else (None, 'differentiator_warming_up')

    # ------------------------------------------------------- diagnostics
    def diagnostics(self, now: Optional[float] = None) -> tuple[str, str, dict]:
        """(level 'OK'|'WARN'|'ERROR', message, key/values) for /diagnostics."""
        age = self.input_age(now)
        rejected = self.rejected
        values = {
            'estimate': f'{self.estimate:.6g}',
            'stddev': f'{self.stddev:.6g}',
            'updates': str(self.updates),
            'rejected_inputs': str(sum(rejected.values())),
            'converged': str(self.converged),
            'input_age_s': f'{age:.3f}' if math.isfinite(age) else 'inf',
            'algorithm': self.algorithm,
            'resets': str(self.resets),
            'time_resets': str(self.time_resets),
            'robust_capped': str(self.filter.robust_capped),
            'robust_not_pd': str(self.filter.robust_not_pd),
            'standstill': str(self.standstill.standing),
            'standstill_releases': str(self.standstill_releases),
            f'{self.state_name}_variance': self._variance_state(),
            'variance_factor': f'{self._variance_factor():.4g}',
            'gate_reopened': str(self.gate_reopened),
            'constrained': str(self.constrained),
        }
        for reason, count in sorted(rejected.items()):
            values[f'rejected.{reason}'] = str(count)
        for reason, count in sorted(self.skipped.items()):
            values[f'skipped.{reason}'] = str(count)
        turning = self.skipped.get('turning', 0)
        if turning:                # the share of the would-be updates the lateral gate took
            values['turning_share'] = f'{turning / (turning + self.updates):.4g}'
        stale = not age <= self.cfg.max_input_age
        if self._reset_unreported:
            self._reset_unreported = False
            return 'ERROR', 'estimator was reset after a filter failure', values
        if stale:
            return 'WARN', 'input stale or missing', values
        if not self.converged:
            return 'WARN', 'not converged', values
        return 'OK', 'converged', values
