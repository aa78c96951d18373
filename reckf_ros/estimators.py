r"""The two estimator objects the nodes, ``evaluate`` and the tests all drive.

Plain timestamped samples in (seconds, SI units, wheels in the order FL, FR,
RL, RR), estimate + standard deviation + status out. No ROS imports.

Synchronisation: the IMU drives the filters. Each ``add_imu`` runs one
predict and, when the latest wheel (and, for the CG, speed) samples are no
older than ``max_input_age`` and the gating finds information in the data,
one update; it always returns the current estimate, so a caller can publish
one estimate per IMU sample. Other inputs are stored (wheel speeds also feed
the differentiator) and used by the next IMU sample.

Time: a stamp that goes backwards, or jumps forward by more than
``max_time_jump``, restarts the time handling (differentiators, speed
observer, input buffers) but keeps the estimate and its variance.

The IMU's specific force is first freed of the body's own pitch when
``imu_pitch_gradient`` is set (:func:`~reckf_ros.models.road_specific_force`).
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from . import models, parameters
from .filters import CKF, RECKF
from .signals import CausalSlope, SpeedObserver

_FILTER_KEYS = ('algorithm', 'cubature_rho')


@dataclass
class Estimate:
    """One output sample: the estimate after this IMU sample's step."""

    t: float
    value: float
    stddev: float
    updated: bool                    # an update was accepted at this sample
    skipped: Optional[str] = None    # why not, if not
    innovation: Optional[np.ndarray] = None
    extra: dict = field(default_factory=dict)


class _Estimator:
    """What both estimators share: parameters, filter choice, time, bookkeeping."""

    node = ''
    state_name = ''
    _robust_key = ''
    _converged_key = ''

    def __init__(self, params: Optional[Mapping[str, Any]] = None):
        self.params = parameters.resolve(self.node, params)
        self.filter = None
        self.rejected: Counter = Counter()   # inputs refused, by reason
        self.skipped: Counter = Counter()    # IMU samples without update, by reason
        self.updates = 0
        self.resets = 0
        self.time_resets = 0
        self._reset_unreported = False
        self._stamps: dict[str, float] = {}
        self._last_imu_t: Optional[float] = None
        self._slope = CausalSlope(self.params['wheel_accel_window'], size=4)
        self._torque: Optional[np.ndarray] = None
        self._omega: Optional[np.ndarray] = None
        self._init_filter(*self._initial_state())

    # ----------------------------------------------------------- filter
    def _initial_state(self):
        raise NotImplementedError

    def _models(self):
        """(fx, hx) of the filter."""
        raise NotImplementedError

    def _R(self) -> np.ndarray:
        raise NotImplementedError

    def _init_filter(self, x0, P0) -> None:
        fx, hx = self._models()
        Q = np.zeros((len(x0), len(x0)))
        if self.params['algorithm'] == 'ckf':
            self.filter = CKF(fx, hx, x0, P0, Q, self._R())
        else:
            self.filter = RECKF(fx, hx, x0, P0, Q, self._R(), rho=self.params['cubature_rho'],
                                r=self.params[self._robust_key],
                                inflation_cap=self.params['robust_inflation_cap'])
        self._q_dt = 0.0

    def _set_process_noise(self, dt: float, q: float) -> None:
        # Q = q^2 dt (random walk); re-set only when dt changes noticeably
        if abs(dt - self._q_dt) > 0.05 * max(self._q_dt, 1e-9):
            self._q_dt = dt
            self.filter.Q = np.eye(self.filter.n) * (q * q * dt)

    @property
    def estimate(self) -> float:
        return float(self.filter.x[0])

    @property
    def stddev(self) -> float:
        return math.sqrt(float(self.filter.P[0, 0]))

    @property
    def algorithm(self) -> str:
        return self.params['algorithm']

    @property
    def converged(self) -> bool:
        return self.updates >= 20 and self.stddev <= self.params[self._converged_key]

    def reset(self) -> None:
        """Back to the initial value and variance (the ``~/reset`` service)."""
        self._init_filter(*self._initial_state())
        self.updates = 0
        self._restart_time()

    def _hard_reset(self, reason: str) -> None:
        """The filter failed (non-finite result): start again, and say so."""
        self.resets += 1
        self._reset_unreported = True
        self.rejected[reason] += 1
        self.reset()

    # ------------------------------------------------------- parameters
    def set_params(self, changes: Mapping[str, Any]) -> None:
        """Apply parameter changes; all or nothing.

        Raises ``KeyError``/``ValueError`` (with the reason) and changes
        nothing when a value is refused. The running estimate is kept: a new
        ``algorithm`` or ``cubature_rho`` re-seeds the new filter from the
        current estimate and variance.
        """
        new = dict(self.params)
        for name, value in changes.items():
            if name not in parameters.PARAMS or self.node not in parameters.PARAMS[name].nodes:
                raise KeyError(f'{self.node} has no parameter {name!r}')
            new[name] = parameters.coerce(name, value)
        reason = parameters.validate_together(new)
        if reason:
            raise ValueError(reason)
        old, self.params = self.params, new
        if any(new[k] != old[k] for k in _FILTER_KEYS):
            x, P = self.filter.x.copy(), self.filter.P.copy()
            self._init_filter(x, P)
        else:
            self.filter.R = self._R()
            if isinstance(self.filter, RECKF):
                self.filter.r = new[self._robust_key]
                self.filter.inflation_cap = new['robust_inflation_cap']
            self._q_dt = 0.0
        if new['wheel_accel_window'] != old['wheel_accel_window']:
            self._slope = CausalSlope(new['wheel_accel_window'], size=4)
        self._on_params_changed(old)

    def _on_params_changed(self, old: Mapping[str, Any]) -> None:
        pass

    # ------------------------------------------------------------ inputs
    def reject(self, reason: str) -> None:
        """Count an input refused before it reached the estimator (e.g. by a node)."""
        self.rejected[reason] += 1

    @staticmethod
    def _wheels(values: Sequence[float]) -> Optional[np.ndarray]:
        try:
            if len(values) != 4 or not all(math.isfinite(v) for v in values):
                return None
        except TypeError:
            return None
        return np.array(values, dtype=float)

    def add_wheel_torque(self, t: float, torques: Sequence[float]) -> bool:
        """Four wheel torques, N m (FL, FR, RL, RR); positive drives."""
        a = self._wheels(torques)
        if a is None or not math.isfinite(t):
            self.rejected['wheel_torque_non_finite'] += 1
            return False
        self._torque = a
        self._stamps['wheel_torque'] = t
        return True

    def add_wheel_speed(self, t: float, omegas: Sequence[float]) -> bool:
        """Four wheel speeds, rad/s (FL, FR, RL, RR); also feeds the differentiator."""
        a = self._wheels(omegas)
        if a is None or not math.isfinite(t):
            self.rejected['wheel_speed_non_finite'] += 1
            return False
        last = self._stamps.get('wheel_speed')
        if last is not None and (t < last or t - last > self.params['max_time_jump']):
            self._slope.reset()
        self._omega = a
        self._stamps['wheel_speed'] = t
        self._slope.add(t, a)
        return True

    def _wheel_accel(self) -> Optional[np.ndarray]:
        return self._slope.value

    def _tyre_forces(self) -> Optional[np.ndarray]:
        accel = self._wheel_accel()
        if accel is None or self._torque is None:
            return None
        p = self.params
        return models.tyre_force(self._torque, accel, p['wheel_radius'], p['wheel_inertia'])

    def _stale(self, t: float, names: Sequence[str]) -> Optional[str]:
        for name in names:
            ts = self._stamps.get(name)
            if ts is None:
                return f'no_{name}'
            if t - ts > self.params['max_input_age']:
                return f'stale_{name}'
        return None

    def input_age(self, now: Optional[float] = None) -> float:
        """Age (s) of the oldest input this estimator needs, at ``now`` (stamp time)."""
        now = self._last_imu_t if now is None else now
        needed = self._needed_inputs()
        if now is None:
            return math.inf
        ages = [now - self._stamps[n] if n in self._stamps else math.inf for n in needed]
        ages.append(now - self._last_imu_t if self._last_imu_t is not None else math.inf)
        return max(ages)

    def _needed_inputs(self) -> Sequence[str]:
        return ('wheel_torque', 'wheel_speed')

    def _road_specific_force(self, a_x: float) -> float:
        p = self.params
        if not p['imu_pitch_gradient']:
            return a_x
        return models.road_specific_force(a_x, p['imu_pitch_gradient'], p['gravity'])

    def _check_time(self, t: float) -> Optional[float]:
        """dt since the last IMU sample, or None when the time handling restarts."""
        last = self._last_imu_t
        self._last_imu_t = t
        if last is None:
            return None
        dt = t - last
        if dt < 0.0 or dt > self.params['max_time_jump']:
            self.time_resets += 1
            self._restart_time(keep_imu=True)
            return None
        return dt

    def _restart_time(self, keep_imu: bool = False) -> None:
        self._slope.reset()
        self._stamps.clear()
        self._torque = self._omega = None
        if not keep_imu:
            self._last_imu_t = None

    def _emit(self, t: float, updated: bool, skipped: Optional[str], **extra) -> Estimate:
        if skipped:
            self.skipped[skipped] += 1
        innov = self.filter.y.copy() if updated else None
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
        forces = self._tyre_forces()
        return (forces, None) if forces is not None else (None, 'differentiator_warming_up')

    def _safe_update(self, z, u) -> bool:
        try:
            self.filter.update(z, u)
        except (ValueError, np.linalg.LinAlgError, OverflowError):
            self._hard_reset('filter_failure')
            return False
        self.updates += 1
        return True

    # ------------------------------------------------------- diagnostics
    def diagnostics(self, now: Optional[float] = None) -> tuple[str, str, dict]:
        """(level 'OK'|'WARN'|'ERROR', message, key/values) for /diagnostics."""
        age = self.input_age(now)
        values = {
            'estimate': f'{self.estimate:.6g}',
            'stddev': f'{self.stddev:.6g}',
            'updates': str(self.updates),
            'rejected_inputs': str(sum(self.rejected.values())),
            'converged': str(self.converged),
            'input_age_s': f'{age:.3f}' if math.isfinite(age) else 'inf',
            'algorithm': self.algorithm,
            'resets': str(self.resets),
            'time_resets': str(self.time_resets),
            'robust_fallbacks': str(self.filter.robust_fallbacks),
        }
        for reason, count in sorted(self.rejected.items()):
            values[f'rejected.{reason}'] = str(count)
        for reason, count in sorted(self.skipped.items()):
            values[f'skipped.{reason}'] = str(count)
        stale = not age <= self.params['max_input_age']
        if self._reset_unreported:
            self._reset_unreported = False
            return 'ERROR', 'estimator was reset after a filter failure', values
        if stale:
            return 'WARN', 'input stale or missing', values
        if not self.converged:
            return 'WARN', 'not converged', values
        return 'OK', 'converged', values


class MassEstimator(_Estimator):
    r"""Vehicle mass from the longitudinal dynamics (x = [m], z = [a_x]).

    .. math::
        m_{k+1} = m_k + w_k, \qquad
        a_x = \frac{\sum_i (T_i - J\dot\omega_i)/R - \tfrac12 \rho C_D A v^2}{m} - g f_{roll}

    (Eq. 1-3 corrected). :math:`\dot\omega` comes from a causal least-squares
    slope (:class:`~reckf_ros.signals.CausalSlope`); v from the velocity topic
    when it is fresh, else from the mean wheel speed times R (it only enters
    the drag term). Gating: no update while :math:`|\sum F_x|` is below
    ``min_tyre_force``: coasting carries almost no information about m.
    """

    node = parameters.MASS
    state_name = 'mass'
    _robust_key = 'robust_bound'
    _converged_key = 'converged_mass_stddev'

    def __init__(self, params=None):
        self._v: Optional[float] = None
        self.speed_source = 'none'
        super().__init__(params)

    def _initial_state(self):
        p = self.params
        return np.array([p['initial_mass']]), np.array([[p['initial_mass_stddev'] ** 2]])

    def _R(self):
        return np.array([[self.params['accel_noise_stddev'] ** 2]])

    def _models(self):
        p = self.params

        def fx(x, u):
            return x

        def hx(x, u):
            # u = [sum of tyre forces, ground speed]
            drag = 0.5 * p['air_density'] * p['drag_coefficient'] * p['frontal_area'] * u[1] * abs(u[1])
            return np.array([(u[0] - drag) / x[0] - p['gravity'] * p['rolling_resistance']])

        return fx, hx

    def add_velocity(self, t: float, v: float) -> bool:
        """Ground speed, m/s (optional for the mass: it enters only the drag)."""
        if not (math.isfinite(v) and math.isfinite(t)):
            self.rejected['velocity_non_finite'] += 1
            return False
        self._v = v
        self._stamps['velocity'] = t
        return True

    def _speed(self, t: float) -> float:
        ts = self._stamps.get('velocity')
        if ts is not None and t - ts <= self.params['max_input_age']:
            self.speed_source = 'velocity'
            return self._v
        self.speed_source = 'wheel_speed'
        return float(np.mean(self._omega)) * self.params['wheel_radius']

    def add_imu(self, t: float, a_x: float) -> Estimate:
        """One IMU sample (specific force along x, m/s²): predict, maybe update."""
        if not (math.isfinite(a_x) and math.isfinite(t)):
            self.rejected['imu_non_finite'] += 1
            return self._emit(t, False, 'imu_non_finite')
        a_x = self._road_specific_force(a_x)
        dt = self._check_time(t)
        if dt is None:
            return self._emit(t, False, 'time_restart')
        forces, why = self._predict_to(t, dt, self.params['mass_process_noise'])
        if why:
            return self._emit(t, False, why)
        f_fl, f_fr, f_rl, f_rr = forces.tolist()
        axles = dict(force_front=f_fl + f_fr, force_rear=f_rl + f_rr)
        total = axles['force_front'] + axles['force_rear']
        if abs(total) < self.params['min_tyre_force']:
            return self._emit(t, False, 'low_excitation', force=total, **axles)
        v = self._speed(t)
        ok = self._safe_update([a_x], [total, v])
        return self._emit(t, ok, None if ok else 'filter_failure', force=total, speed=v, **axles)

    def diagnostics(self, now=None):
        level, msg, values = super().diagnostics(now)
        values['speed_source'] = self.speed_source
        return level, msg, values


class CGEstimator(_Estimator):
    r"""CG-to-front-axle distance from slip-based axle loads (x = [a], z = [F_zf, F_zr]).

    'Measured' loads from the linear tyre, Eq. (6)-(7) inverted per axle:

    .. math::
        \tilde F_{zi} = \frac{F_{xi}}{C_{xi} s_i}, \qquad
        s_i = \frac{\bar\omega_i R - v}{\max(\bar\omega_i R, v)}, \qquad i = f, r

    with :math:`F_{xi}` the axle's tyre force from torque (Eq. 1-2) and v the
    fused ground speed (:class:`~reckf_ros.signals.SpeedObserver`).
    'Theoretical' loads, the filter's h, Eq. (4)-(5) corrected:

    .. math::
        F_{zf} = \frac{m (g (L - a) - h a_x)}{L}, \qquad F_{zr} = \frac{m (g a + h a_x)}{L}

    with m the mass estimate. The measurement noise follows the slip's
    precision: :math:`R_i = \sigma_F^2 + (\tilde F_{zi}\,\sigma_v / (v |s_i|))^2`
    (a small slip, or an uncertain speed, weighs less). Gating: no update below
    ``min_speed``, with :math:`|s_i|` outside [``min_slip``, ``max_slip``], an
    axle force below ``min_axle_force``, or slip and force of opposite sign.
    """

    node = parameters.CG
    state_name = 'front_axle_distance'
    _robust_key = 'cg_robust_bound'
    _converged_key = 'converged_cg_stddev'

    def __init__(self, params=None):
        self.mass: Optional[float] = None
        super().__init__(params)
        self.speed = SpeedObserver(self.params['speed_noise_stddev'])

    def _initial_state(self):
        p = self.params
        return (np.array([p['initial_front_axle_distance']]),
                np.array([[p['initial_front_axle_distance_stddev'] ** 2]]))

    def _R(self, extra=(0.0, 0.0)):
        base = self.params['load_noise_stddev'] ** 2
        return np.diag([base + extra[0], base + extra[1]])

    def _models(self):
        p = self.params

        def fx(x, u):
            return x

        def hx(x, u):
            # u = [mass, a_x]
            return np.array(models.axle_loads(u[0], x[0], u[1], p['wheelbase'],
                                              p['cg_height'], p['gravity']))

        return fx, hx

    @property
    def rear_axle_distance(self) -> float:
        return self.params['wheelbase'] - self.estimate

    def _on_params_changed(self, old):
        self.speed.speed_noise = self.params['speed_noise_stddev']

    def _restart_time(self, keep_imu=False):
        super()._restart_time(keep_imu)
        if hasattr(self, 'speed'):
            self.speed.reset()

    def _needed_inputs(self):
        return ('wheel_torque', 'wheel_speed', 'velocity')

    def _omega_at(self, t: float) -> np.ndarray:
        """Wheel speeds carried from their stamp to the IMU stamp ``t`` with dw/dt.

        A slip compares wheel speed with ground speed; both must be taken at
        the same instant. 7 ms between the two at 4 m/s^2 is 2.8 cm/s, a
        slip error of 0.002 at 15 m/s, a sixth of a braking slip.
        """
        return self._omega + self._wheel_accel() * (t - self._stamps['wheel_speed'])

    def add_mass(self, t: float, m: float) -> bool:
        """The mass estimate, kg (from mass_node); zero, negative or non-finite is refused."""
        if not (math.isfinite(m) and m > 0.0):
            self.rejected['mass_invalid'] += 1
            return False
        self.mass = float(m)
        return True

    def add_velocity(self, t: float, v: float) -> bool:
        """Ground speed, m/s, fused with the accelerometer for the slips."""
        if not (math.isfinite(v) and math.isfinite(t)):
            self.rejected['velocity_non_finite'] += 1
            return False
        last = self._stamps.get('velocity')
        if last is not None and (t < last or t - last > self.params['max_time_jump']):
            self.speed.reset()
        self.speed.correct(t, v)
        self._stamps['velocity'] = t
        return True

    def add_imu(self, t: float, a_x: float) -> Optional[Estimate]:
        """One IMU sample: predict, maybe update. ``None`` until a mass has arrived."""
        if not (math.isfinite(a_x) and math.isfinite(t)):
            self.rejected['imu_non_finite'] += 1
            return self._emit(t, False, 'imu_non_finite') if self.mass else None
        a_x = self._road_specific_force(a_x)
        dt = self._check_time(t)
        self.speed.propagate(t, a_x)
        if self.mass is None:
            return None
        if dt is None:
            return self._emit(t, False, 'time_restart')
        forces, why = self._predict_to(t, dt, self.params['cg_process_noise'])
        if why:
            return self._emit(t, False, why)
        p = self.params
        v = self.speed.v
        if not v >= p['min_speed']:
            return self._emit(t, False, 'low_speed')
        R = p['wheel_radius']
        f_fl, f_fr, f_rl, f_rr = forces.tolist()
        front, rear = f_fl + f_fr, f_rl + f_rr
        w_fl, w_fr, w_rl, w_rr = self._omega_at(t).tolist()
        s_f = models.slip_ratio(0.5 * (w_fl + w_fr), v, R, p['min_speed'])
        s_r = models.slip_ratio(0.5 * (w_rl + w_rr), v, R, p['min_speed'])
        for force, slip in ((front, s_f), (rear, s_r)):
            if not abs(slip) >= p['min_slip']:
                return self._emit(t, False, 'small_slip', slip_front=s_f, slip_rear=s_r)
            if abs(slip) > p['max_slip']:
                return self._emit(t, False, 'slip_beyond_linear_range',
                                  slip_front=s_f, slip_rear=s_r)
            if abs(force) < p['min_axle_force']:
                return self._emit(t, False, 'small_axle_force')
            if force * slip <= 0.0:
                return self._emit(t, False, 'slip_force_sign_mismatch')
        f_roll = p['rolling_resistance']
        load_f = models.normal_load_from_slip(front, s_f, p['slip_stiffness_front'], f_roll)
        load_r = models.normal_load_from_slip(rear, s_r, p['slip_stiffness_rear'], f_roll)
        slip_sd = self.speed.speed_stddev / v
        self.filter.R = self._R(((load_f * slip_sd / s_f) ** 2, (load_r * slip_sd / s_r) ** 2))
        ok = self._safe_update([load_f, load_r], [self.mass, a_x])
        return self._emit(t, ok, None if ok else 'filter_failure',
                          load_front=load_f, load_rear=load_r, slip_front=s_f,
                          slip_rear=s_r, speed=v)

    def diagnostics(self, now=None):
        level, msg, values = super().diagnostics(now)
        values['rear_axle_distance'] = f'{self.rear_axle_distance:.6g}'
        values['mass_used'] = f'{self.mass:.6g}' if self.mass else 'none'
        if self.mass is None and level == 'OK':
            level, msg = 'WARN', 'no mass received yet'
        return level, msg, values
