"""Vehicle mass from the longitudinal dynamics (no ROS imports)."""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .. import models, parameters
from .base import Estimate, _Estimator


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
            # u = [sum of tyre forces, ground speed]; Eq. (3), models.py
            return np.array([models.longitudinal_acceleration(
                x[0], u[0], u[1], p['drag_coefficient'], p['frontal_area'],
                p['air_density'], p['rolling_resistance'], p['gravity'])])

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
