r"""Vehicle mass from the longitudinal dynamics (no ROS imports)."""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .. import models, parameters
from ..filters import identity
from . import consider
from .base import Estimate, _Estimator
from .kinematic import GyroBiasObserver, KinematicObserver
from .pitch_modes import REGIMES, GyroPitchBasis
from .standstill_attitude import StandstillAttitude

#: the measurement noise R is set again only when it changes by more than this
#: fraction (it follows the pitch gain's variance at every sample): a speed-up, not a
#: tuning; the mass figures were validated with it
R_REFRESH = 0.02


class MassEstimator(_Estimator):
    r"""Vehicle mass and an accelerometer offset (x = [mu, d], z = [f - kappa p]).

    .. math::
        \mu_{k+1} = \mu_k + w_\mu, \quad d_{k+1} = d_k + w_d, \qquad
        f - \kappa p = \frac{\mu}{m_{ref}} \Big(\sum_i (T_i - J\dot\omega_i)/R
                       - \tfrac12 \rho C_D A v^2\Big) - g f_{roll} + d

    (Eq. 1-3 corrected; h is
    :func:`~reckf_ros.models.longitudinal_acceleration_inverse_mass` plus d).
    The state is the scaled inverse mass :math:`\mu = m_{ref}/m`
    (:math:`m_{ref}` = ``initial_mass``; the estimate is :math:`m_{ref}/\mu`,
    its stddev :math:`m_{ref}\sigma_\mu/\mu^2`): h is linear in it, so the
    prior can be as broad as the loads a car carries without a cubature point
    at a negative mass. That matters for d: along the one direction constant-force
    data leave open, the posterior sits where the priors put it, and a broad
    mass prior leaves it to d's prior (d = 0, the paper's model). f is the accelerometer's specific force, which carries the
    grade's :math:`g\sin\theta` itself (Eq. 3 holds on a grade). Two things a
    real car adds to it, neither configured:

    * an offset d (accelerometer bias, and the error of the configured
      rolling resistance and drag: a real f_roll moves with tyres, road and
      temperature). An offset is separable from m by changes of excitation
      (coast, accelerate, brake: the slope of force against acceleration);
      with a nearly constant force it is not, and d's prior
      (``offset_stddev``) then keeps it near 0, so the mass behaves as
      without it.
    * the body's pitch, :math:`\kappa p` (squat and dive of a body-mounted
      IMU; p the lagged ground force per :math:`m_{ref}`, :meth:`pitch_force`:
      the pitch follows the force, so a load change leaves :math:`\kappa`
      as it was): a gain on the accelerometer that no excitation separates from m
      on this path (m would come out :math:`m/(1+\kappa)`). With a gyro the
      term is the body's fitted pitch, :math:`g\theta_b`
      (:class:`~reckf_ros.estimators.pitch_modes.GyroPitchBasis`); else its gain
      :math:`\kappa` comes from the ground speed, which is not pitched
      (:class:`~reckf_ros.estimators.kinematic.KinematicObserver`); with neither
      it stays at 0.

    :math:`\dot\omega` comes from a causal least-squares slope
    (:class:`~reckf_ros.signals.CausalSlope`); v (drag) from the kinematic
    observer, else the velocity topic, else the mean wheel speed times R.
    Gating: no update while :math:`|\sum F_x|` is below ``min_tyre_force``
    (coasting carries almost no information about m), while the vehicle
    stands, or in a turn (:meth:`.LateralInputs.turning`: the front tyres'
    lateral force has a component along x, the cornering drag, that the
    wheel torques do not contain); an update whose innovation fails the gate is refused (counted:
    ``rejected.innovation_gate``). IMU spikes are left to that gate; the
    kinematic observer gets the despiked specific force.
    """

    node = parameters.MASS
    state_name = 'mass'
    _released_states = (0,)
    _despike_imu = False
    _vectorized = True

    def __init__(self, params=None):
        self._v: Optional[float] = None
        self.speed_source = 'none'
        self._pitch_force = 0.0              # pitch regressor's driver, m/s^2
        self.attitude = StandstillAttitude()
        self.attitude_shift = 0.0            # offset change seen at the last standstill
        self._pitch_rate: Optional[tuple] = None
        self._r_set = None
        self._gain_share = [0.0, 0.0]        # Eq. S7 (:meth:`_carry_gain_share`)
        super().__init__(params)
        self.kinematics = self._kinematic_observer()
        self.gyro = self._gyro_observer()
        self.gyro_bias = GyroBiasObserver(self.cfg.gravity)

    def _gyro_observer(self) -> GyroPitchBasis:
        c = self.cfg
        return GyroPitchBasis(c.gyro_noise_stddev, c.road_pitch_rate_change,
                              c.pitch_model_error, c.pitch_gain_stddev, c.gravity,
                              c.pitch_lag)

    def pitch_path(self) -> str:
        """Where the body's pitch gain comes from: 'velocity', 'gyro' or 'none'.

        ``auto`` takes the gyro when the IMU has one, else the ground speed.
        The gyro path fits the body's pitch on a basis of responses, with a gain
        for drive and one for braking (:class:`GyroPitchBasis`): on an outside
        suspension (1.5 Hz, damping 0.3, anti-dive) it ends -0.03 % (a single
        first-order model: +0.89 %), the ground speed +0.24 %, neither -1.8 %.
        The ground speed's path fails on a changing grade, which its offset
        follows only per metre driven (a
        3 % grade wave every 300 m: +10.6 %, the gyro -0.03 %; ``drive``,
        grades of +-6 %: 'velocity' swings the mass up to +29 % off in its
        first 80 s). 'auto' keeps the gyro.
        """
        source = self.cfg.pitch_source
        if self.gyro.updates and source in ('auto', 'gyro'):
            return 'gyro'
        if self.kinematics.updates and source in ('auto', 'velocity'):
            return 'velocity'
        return 'none'

    def _pitch(self) -> tuple[float, float, float]:
        """(the body pitch's term in the specific force, g theta; its variance; its
        stddev signed as the pitch's gain error moves it), m/s^2: from the ground
        speed (kappa p) or the gyro (g theta_b, :attr:`GyroPitchBasis.body_pitch`),
        :meth:`pitch_path`; shrunk by its significance, x max(0, 1 - var/x^2)
        (x the gain, or the gyro's pitch)."""
        path = self.pitch_path()
        if path == 'gyro':
            theta, var = self.gyro.body_pitch
            g = self.cfg.gravity
            pitch, var = g * theta, g * g * var
            return _shrunk(pitch, var), var, math.copysign(math.sqrt(var), pitch)
        if path == 'velocity':
            kin = self.kinematics
            k, var, reg = kin.kappa, kin.pitch_gain_variance, kin.p
            return _shrunk(k, var) * reg, reg * reg * var, math.sqrt(var) * reg
        return 0.0, 0.0, 0.0

    def _kinematic_observer(self) -> KinematicObserver:
        c = self.cfg
        return KinematicObserver(c.speed_noise_stddev, c.accel_noise_stddev,
                                 c.kinematic_offset_stddev, c.grade_change,
                                 c.pitch_gain_stddev, c.pitch_gain_drift, c.pitch_lag)

    def _initial_state(self):
        c = self.cfg
        if not hasattr(self, '_m_ref'):
            self._m_ref = c.initial_mass
        mu0 = self._m_ref / c.initial_mass
        sd_mu = mu0 * c.initial_mass_stddev / c.initial_mass
        return np.array([mu0, 0.0]), np.diag([sd_mu ** 2, c.offset_stddev ** 2])

    def _released_variances(self):
        # initial_mass_stddev (kg) about the current estimate, in mu units
        mu = self.filter.x_floats[0]
        sd_mu = mu * self.cfg.initial_mass_stddev / self.estimate
        return (sd_mu ** 2, self.cfg.offset_stddev ** 2)

    def _release_after_standstill(self) -> None:
        """Driving off: the mass's variance back to its initial value (base) and
        the offset d (and the kinematic offset c) moved by the change the
        accelerometer saw while standing (:class:`StandstillAttitude`: a load
        that tilts the body changes the offset, which constant-force driving off
        could not tell from the mass)."""
        super()._release_after_standstill()
        shift = self.attitude.release(self.cfg)
        if shift is not None:
            self._shift_offset(shift)
            self.kinematics.c += shift
            self.attitude_shift = shift

    def _shift_offset(self, shift: float) -> None:
        """The filter's offset d moved by ``shift`` (m/s^2), its variance kept."""
        x = self.filter.x.copy()
        x[1] += shift
        self.filter.x = x

    def _physical_range(self):
        # mu = m_ref / m: the mass range [mass_min, mass_max] reversed
        return ((self._m_ref / self.cfg.mass_max, self._m_ref / self.cfg.mass_min),)

    def _robust_bound(self) -> float:
        # r of Eq. (27) is given in kg; in mu units at the start value
        return self.cfg.robust_bound / self._m_ref

    def _converged_stddev(self) -> float:
        return self.cfg.converged_mass_stddev

    @property
    def estimate(self) -> float:
        return self._m_ref / self.filter.x_floats[0]

    @property
    def stddev(self) -> float:
        """The published stddev: the filter's times the noise scale seen
        (:meth:`_variance_factor`), the standstill's growth
        (:meth:`_standstill_variances`), the offset's consider term
        (:meth:`_offset_consider_variance`) and the pitch gain's
        (:meth:`_carry_gain_share`)."""
        return self._stddev_of(self._variance(0) + self._offset_consider_variance()
                               + self._gain_share[0] ** 2)

    def _offset_consider_variance(self) -> float:
        r"""What the offset's physical range adds to the variance of mu where the
        data do not separate it (Eq. S2, a Schmidt consider term):

        .. math::
            \Delta_\mu = \Big(\frac{P_{\mu d}}{\sigma_{d0}^2}\Big)^2
                \max(0,\ \sigma_c^2 - \sigma_{d0}^2)

        :math:`P_{\mu d}/\sigma_{d0}^2` is the sensitivity of the estimate to the
        offset's prior mean (:math:`\partial\hat x/\partial x_0 = P P_0^{-1}`):
        about :math:`-\partial\mu/\partial d` on one force level, where the data
        leave the split to the prior, and 0 once changes of excitation have
        separated d. The filter keeps its prior ``offset_stddev`` (the value stays
        near the no-offset solution); :math:`\sigma_c` is
        ``offset_consider_stddev``."""
        s0, sc = self.cfg.offset_stddev, self.cfg.offset_consider_stddev
        if not sc > s0 > 0.0:
            return 0.0
        sensitivity = self.filter.P_floats[0][1] / (s0 * s0)
        return sensitivity * sensitivity * (sc * sc - s0 * s0)

    def _stddev_of(self, variance: float) -> float:
        # sigma_m = m_ref sigma_mu / mu^2
        mu = self.filter.x_floats[0]
        return self._m_ref * math.sqrt(variance) / (mu * mu)

    def _standstill_change(self):
        r"""``standstill_mass_change`` (kg/sqrt(s)) in mu units at the current
        estimate, :math:`q_\mu = \mu q_m / m` (as ``mass_process_noise``); d none."""
        q = self.cfg.standstill_mass_change
        return (q * self.filter.x_floats[0] / self.estimate, 0.0) if q else ()

    def _R(self):
        return np.array([[self.cfg.accel_noise_stddev ** 2]])

    def _models(self):
        c = self.cfg

        fx = identity                        # random walks (the core's closed form)

        def hx(X, u):
            # all points at once: X (k, 2) = [mu, d]; u = [sum of tyre forces, speed]
            a = models.longitudinal_acceleration_inverse_mass(
                X[:, 0] / self._m_ref, u[0], u[1], c.drag_coefficient, c.frontal_area,
                c.air_density, c.rolling_resistance, c.gravity)
            return (a + X[:, 1])[:, None]

        return fx, hx

    def _linear_model(self):
        """h is linear in x = [mu, d]: H = [k / m_ref, 1], c = -g f_roll with k the
        drag-reduced tyre force (:func:`~reckf_ros.models.inverse_mass_regressor`);
        the filter's moments in closed form, the same numbers as ``hx``'s points."""
        c = self.cfg
        consts = (c.drag_coefficient, c.frontal_area, c.air_density,
                  c.rolling_resistance, c.gravity)
        regressor = models.inverse_mass_regressor

        def hx_linear(u):
            force, v = u.tolist()                    # u = [sum of tyre forces, speed]
            k, c0 = regressor(force, v, *consts)
            return [[k / self._m_ref, 1.0]], [c0]

        return hx_linear

    @property
    def offset(self) -> float:
        """d, m/s^2: accelerometer offset against the configured road load."""
        return self.filter.x_floats[1]

    def pitch_force(self, total: float) -> float:
        r"""The pitch regressor's driver, :math:`(\sum F_x - \hat m g f_{roll})/m_{ref}`
        (m/s^2): the ground's longitudinal force, which the load transfer
        :math:`h \sum F_{x,ground}/L` and so the body's pitch follow (fixed
        springs), per the constant :math:`m_{ref}` (a unit, not the current
        mass: see :mod:`~reckf_ros.estimators.kinematic`)."""
        c = self.cfg
        return (total - self.estimate * c.gravity * c.rolling_resistance) / self._m_ref

    @property
    def pitch_gain(self) -> float:
        """kappa = g k of the body's pitch (gyro: the static gain of the current
        force's sign; else ground speed), shrunk as applied, per m/s^2 of
        acceleration at the current mass estimate (the filters' gain is per m/s^2
        of force / m_ref: times m_est / m_ref)."""
        path = self.pitch_path()
        if path == 'gyro':
            k, var = self.gyro.static_gain(self.gyro.regime)
            g = self.cfg.gravity
            kappa = _shrunk(g * k, g * g * var)
        elif path == 'velocity':
            kin = self.kinematics
            kappa = _shrunk(kin.kappa, kin.pitch_gain_variance)
        else:
            kappa = 0.0
        return kappa * self.estimate / self._m_ref

    def _init_filter(self, x0, P0) -> None:
        super()._init_filter(x0, P0)
        self._r_set = None                   # the new filter has R = _R()

    def _on_params_changed(self, old):
        """New tunables for the two pitch observers; each hands its running state
        over to its successor (:meth:`KinematicObserver.take_state`,
        :meth:`GyroPitchBasis.take_state`)."""
        self._r_set = None
        kin = self._kinematic_observer()
        kin.take_state(self.kinematics)
        self.kinematics = kin
        gyro = self._gyro_observer()
        gyro.take_state(self.gyro)
        self.gyro = gyro
        self.gyro_bias.gravity = self.cfg.gravity

    def _restart_time(self, keep_imu=False):
        super()._restart_time(keep_imu)
        if hasattr(self, 'kinematics'):
            self.kinematics.reset(keep_gain=True)
            self.gyro.reset()
        self._pitch_rate = None

    def _use_velocity(self, t: float, v: float, jumped: bool) -> None:
        """Ground speed: the kinematic observer's measurement (pitch gain), the drag."""
        if jumped:
            self.kinematics.reset(keep_gain=True)
        self._v = v
        self.kinematics.correct(t, v)

    def _speed(self, t: float) -> float:
        ts = self._stamps.get('velocity')
        if ts is not None and t - ts <= self.cfg.max_input_age:
            self.speed_source = 'velocity'
            kin = self.kinematics.v
            return kin if kin is not None else self._v
        self.speed_source = 'wheel_speed'
        return float(np.mean(self._omega)) * self.cfg.wheel_radius

    def add_imu(self, t: float, a_x: float) -> Estimate:
        """One IMU sample (specific force along x, m/s²): predict, maybe update."""
        if not (math.isfinite(a_x) and math.isfinite(t)):
            self._rejected['imu_non_finite'] += 1
            return self._emit(t, False, 'imu_non_finite')
        a_x = self._road_specific_force(a_x)
        dt = self._check_time(t)
        clean = self._despike_imu_sample(a_x)
        self.kinematics.propagate(t, clean, self._pitch_force)
        rate = (self._body_pitch_rate(t)
                if self._pitch_rate is not None and self._pitch_rate[0] == t else None)
        if rate is not None:
            self.gyro.step(t, rate, self._pitch_force)
            kin = self.kinematics
            if kin.updates and self.gyro.updates:
                self.gyro_bias.step(t, kin.c + kin.kappa * kin.p, self.gyro.psi,
                                    self.gyro.t_angle0)
        if dt is None:
            return self._emit(t, False, 'time_restart')
        c = self.cfg
        # the mass's random walk in mu units at the current estimate
        q_mu = c.mass_process_noise * self.filter.x_floats[0] / self.estimate
        forces, why = self._predict_to(t, dt, (q_mu, c.offset_process_noise))
        if why:
            if why == 'standstill':
                self._pitch_force = 0.0
                self.attitude.watch(t, clean, self.standstill.standstill_duration, self.cfg,
                                    rate)
            return self._emit(t, False, why)
        v = self._speed(t)
        front, rear, drag = self.lateral.body_forces(t, v, self.wheels.steering, forces,
                                                     1.0 - c.initial_front_axle_distance
                                                     / c.wheelbase)
        axles = dict(force_front=front, force_rear=rear)
        total = front + rear
        self._pitch_force = self.pitch_force(total)
        if abs(total) < c.min_tyre_force and not abs(v) >= c.coast_min_speed:
            return self._emit(t, False, 'low_excitation', force=total, **axles)
        if self.lateral.turning(t, v):       # cornering drag: not in the model (Eq. 15.2)
            return self._emit(t, False, 'turning', force=total, **axles)
        pitch, pitch_var, pitch_shift = self._pitch()
        # the pitch model's own uncertainty enters the measurement noise
        r = c.accel_noise_stddev ** 2 + pitch_var
        if self._r_set is None or abs(r - self._r_set) > R_REFRESH * self._r_set:
            # only on a noticeable change; a positive finite r needs no validation
            self.filter.set_noise(R=np.array([[r]]), check=not (0.0 < r < math.inf))
            self._r_set = r
        why = self._gated_update([a_x - pitch + drag], [total, v])
        if why is None and pitch_var > 0.0:
            self._carry_gain_share(total, v, pitch_shift)
        return self._emit(t, why is None, why, force=total, speed=v, pitch=pitch,
                          offset=self.offset, **axles)

    def _carry_gain_share(self, force: float, v: float, shift: float) -> None:
        """Eq. S7 (:mod:`.consider`): the error that the pitch gain's stddev at
        this update (``shift`` = :math:`\\sigma_\\kappa p`, m/s^2) leaves in [mu, d],
        carried with the update's gain."""
        K = getattr(self.filter, 'K_floats', None)     # the linear filter's (not the paper's)
        if K is None:
            return
        c = self.cfg
        k, _ = models.inverse_mass_regressor(force, v, c.drag_coefficient, c.frontal_area,
                                             c.air_density, c.rolling_resistance, c.gravity)
        self._gain_share = consider.carry(self._gain_share, K,
                                          [[k / self._m_ref, 1.0]], [shift], [0.0])

    def _kappa_of(self, gain: tuple) -> tuple[float, float]:
        """(kappa, its stddev) at the current mass estimate of a gyro static gain
        (k, var)."""
        scale = self.cfg.gravity * self.estimate / self._m_ref
        return gain[0] * scale, math.sqrt(gain[1]) * scale

    def reset(self):
        self._gain_share = [0.0, 0.0]
        super().reset()

    def diagnostics(self, now=None):
        level, msg, values = super().diagnostics(now)
        values['pitch_gain_share'] = f'{self._stddev_of(self._gain_share[0] ** 2):.3g}'
        values['speed_source'] = self.speed_source
        values['offset'] = f'{self.offset:.4g}'
        values['pitch_gain'] = f'{self.pitch_gain:.4g}'
        values['pitch_source'] = self.pitch_path()
        values['pitch_gains_gyro'] = ', '.join(
            '{} {:.3g} +- {:.2g}'.format(name, *self._kappa_of(self.gyro.static_gain(r)))
            for r, name in enumerate(REGIMES)) if self.gyro.updates else 'none'
        bias = self.gyro_bias
        values['gyro_bias'] = (f'{bias.bias:.3g} +- {bias.stddev:.2g} rad/s'
                               if bias.updates else 'none')
        values['grade_offset'] = f'{self.kinematics.c:.4g}'
        values['kinematic_failures'] = str(self.kinematics.failures)
        values['standstill_offset_shift'] = f'{self.attitude_shift:.4g}'
        m = self.attitude.measured
        values['standstill_shift_measured'] = 'none' if m is None else (
            'accel {:.4g} +- {:.2g}, gyro {:.4g} +- {:.2g}'.format(*m))
        return level, msg, values


def _shrunk(x: float, var: float) -> float:
    """x max(0, 1 - var / x^2): a gain or pitch applied by its significance."""
    return 0.0 if x * x <= var else x * (1.0 - var / (x * x))
