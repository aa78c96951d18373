"""CG-to-front-axle distance from slip-based axle loads (no ROS imports)."""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .. import models, parameters
from .base import Estimate, _Estimator
from ..signals import SpeedObserver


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

    # --- PLACEHOLDER (offline branch, issue 10): the cg branch's CGEstimator.height /
    # height_stddev (the estimated CG height, issue 9) replace these two at merge. Until
    # then the height is the configured prior `cg_height`, with no uncertainty reported.
    @property
    def height(self) -> float:
        """CG height above ground, m (placeholder: the ``cg_height`` parameter)."""
        return self.params['cg_height']

    @property
    def height_stddev(self) -> float:
        """Standard deviation of :attr:`height`, m (placeholder: 0)."""
        return 0.0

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
