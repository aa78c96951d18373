r"""Body pitch from the kinematics: accelerometer against ground speed (no ROS imports).

A body-mounted accelerometer reads, along the vehicle's x axis,

.. math::
    f = \dot v + g\sin\theta_{road} + b + g\,\theta_{pitch}, \qquad
    \theta_{pitch} \approx k\,p, \qquad
    p = \mathrm{lag}_\tau\!\left(\frac{\sum F_x - \hat m g f_{roll}}{m_{ref}}\right)

(the suspension pitches with the longitudinal load transfer, which follows
the tyre forces within the suspension's lag :math:`\tau`). Moments about the
CG: the ground's longitudinal forces, at h below it, are balanced by the axle
loads, :math:`\Delta F_z = h \sum F_{x,ground} / L`, and the springs (rate
:math:`k_s` per axle) pitch the body by
:math:`\theta = 2\Delta F_z/(k_s L) = 2 h \sum F_{x,ground}/(k_s L^2)`: the
pitch follows the *force*, not the acceleration it gives the current mass
(cargo does not soften the springs). The regressor is therefore the ground
force (torque force less the rolling resistance) divided by a constant
:math:`m_{ref}` (``initial_mass``), only a unit: k is per m/s^2 at
:math:`m_{ref}`, and a load change does not change it (with
:math:`\sum F_x/\hat m` it would drop by :math:`m_{old}/m_{new}`, 16 % for
+250 kg: the drive's 2.2 % error after its stop). On the
accelerometer path a pitch gain :math:`\kappa = g k` is inseparable from the
mass (Eq. 3 gives :math:`m/(1+\kappa)`); the ground speed is not pitched.
The kinematic difference :math:`f - \dot v = c + \kappa p` splits into an
offset :math:`c = g\sin\theta_{road} + b` that follows the distance driven
(the grade) and a part that follows the tyre force within a fraction of a
second (the pitch): a change of excitation separates them.

:class:`KinematicObserver` is a linear Kalman filter on
:math:`x = [v, c, \kappa]`, driven by f:

.. math::
    v_{k+1} = v_k + (f_k - c_k - \kappa_k p_k)\,\Delta t, \quad
    c_{k+1} = c_k + w_c, \quad \kappa_{k+1} = \kappa_k + w_\kappa, \quad
    z = v + n_v

with :math:`\mathrm{var}(w_c) = q_g^2 |v| \Delta t` (the grade changes with
distance, not time) and the ground speed z. Its :attr:`pitch_gain` gives
the mass filter a pitch-free specific force, :math:`f - \kappa p`.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from ..filters import LinearKF


class KinematicObserver:
    r"""Linear KF on [v, c, kappa] (speed, grade + bias offset, pitch gain).

    The filter is :class:`~reckf_ros.filters.LinearKF` (``filter``, semi-definite:
    ``pitch_gain_stddev`` = 0 pins kappa, and the speed's and offset's variances
    are 0 until the first speed sample), given at each step
    :math:`F = I - \Delta t\,e_0 [0, 1, p]`, Q (its offset term from
    :math:`|v|`) and the predicted state (with the input :math:`f\Delta t`);
    ``v`` (None until the first speed sample), ``c``, ``kappa`` and ``P`` read
    its state.
    """

    def __init__(self, speed_noise: float, accel_noise: float, offset_stddev: float,
                 grade_change: float, pitch_stddev: float, pitch_drift: float,
                 pitch_lag: float):
        self.speed_noise = speed_noise      # sigma_v of the ground speed, m/s
        self.accel_noise = accel_noise      # sigma_a of f, m/s^2
        self.offset_stddev = offset_stddev  # initial sigma of c, m/s^2
        self.grade_change = grade_change    # q_g, m/s^2 per sqrt(m)
        self.pitch_stddev = pitch_stddev    # initial sigma of kappa
        self.pitch_drift = pitch_drift      # random walk of kappa, 1/sqrt(s)
        self.pitch_lag = pitch_lag          # tau of the pitch regressor, s
        self.updates = 0
        self.failures = 0                   # updates the filter refused (state kept), restarted
        self.filter = None
        self.reset()

    def reset(self, keep_gain: bool = True) -> None:
        old = self.filter
        keep = keep_gain and old is not None
        kappa = old.x_floats[2] if keep else 0.0
        s = old.P_floats[2][2] if keep else self.pitch_stddev ** 2
        if not s >= 0.0:                      # a broken gain variance is not kept
            s = self.pitch_stddev ** 2
        self.filter = LinearKF([0.0, 0.0, kappa], [[0.0] * 3, [0.0] * 3, [0.0, 0.0, s]],
                               None, [[self.speed_noise ** 2]], semidefinite=True)
        self._started = False
        self.p = 0.0                          # pitch regressor (lagged ground force / m_ref), m/s^2
        self._t: float | None = None
        self._f = 0.0

    def take_state(self, old: 'KinematicObserver') -> None:
        """Continue from ``old``'s running state (a parameter change: this observer has
        the new tunables): speed, offset, gain, regressor, covariance, clock, count."""
        self.filter = copy.deepcopy(old.filter)
        self._started, self.p = old._started, old.p
        self._t, self._f, self.updates = old._t, old._f, old.updates
        self.failures = old.failures

    @property
    def v(self) -> float | None:
        """The speed, m/s (None before the first speed sample)."""
        return self.filter.x_floats[0] if self._started else None

    @property
    def c(self) -> float:
        """The offset g sin(grade) + bias, m/s^2 (settable: a shift seen at a stop)."""
        return self.filter.x_floats[1]

    @c.setter
    def c(self, value: float) -> None:
        v, _, kappa = self.filter.x_floats
        self.filter.x = [v, value, kappa]

    @property
    def kappa(self) -> float:
        return self.filter.x_floats[2]

    @property
    def P(self) -> list:
        """The covariance of [v, c, kappa], rows of floats."""
        return [list(row) for row in self.filter.P_floats]

    @property
    def pitch_gain(self) -> float:
        """kappa = g k: the accelerometer reads kappa p of the body's pitch."""
        return self.filter.x_floats[2]

    @property
    def pitch_gain_variance(self) -> float:
        """kappa's variance (``P[2][2]``, without the copy of P)."""
        return self.filter.P_floats[2][2]

    @property
    def applied_gain(self) -> float:
        r"""The gain the mass filter applies: :math:`\hat\kappa` shrunk by its
        significance, :math:`\hat\kappa \max(0, 1 - \sigma_\kappa^2/\hat\kappa^2)`
        (positive-part James-Stein). A gain within its noise (no pitch, or
        too few changes of excitation yet) is not applied: on the
        deceleration fixture (no pitch) the raw gain, -0.0046 +- 0.0039,
        costs 7.6 kg, shrunk 2 kg; a real 0.026 +- 0.004 keeps 98 %.
        """
        k, var = self.filter.x_floats[2], self.filter.P_floats[2][2]
        if k * k <= var:
            return 0.0
        return k * (1.0 - var / (k * k))

    def pitch_term(self) -> float:
        """kappa p at the latest step, m/s^2 (remove from f), with the applied gain."""
        return self.applied_gain * self.p

    def propagate(self, t: float, f: float, pitch_force: float) -> None:
        """Advance to ``t`` with the specific force f and the ground force per
        m_ref (the pitch's driver) held since the last step."""
        if self._t is None:
            self._t, self._f = t, f
            self.p = pitch_force
            return
        dt = t - self._t
        self._t = t
        if not dt > 0.0:
            return
        a = dt / (self.pitch_lag + dt)            # first-order lag, backward Euler
        self.p += a * (pitch_force - self.p)
        self._f = f
        if not self._started:
            return
        p = self.p
        v, c, kappa = self.filter.x_floats
        v += (f - c - kappa * p) * dt
        # F = I + e_0 [0, -dt, -p dt]; the offset's noise from the predicted |v|
        self.filter.predict(F=[[1.0, -dt, -p * dt], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                            Q=[[(self.accel_noise * dt) ** 2, 0.0, 0.0],
                               [0.0, self.grade_change ** 2 * abs(v) * dt, 0.0],
                               [0.0, 0.0, self.pitch_drift ** 2 * dt]],
                            x=(v, c, kappa), check=False)

    def correct(self, t: float, v: float) -> None:
        r"""Fuse a ground-speed sample stamped ``t``, compared with the speed
        extrapolated to its own stamp: that extrapolation is the measurement's
        c, :math:`(f - \hat c - \hat\kappa p)` times the lead, with H = [1, 0, 0]."""
        if not self._started:
            _, c, kappa = self.filter.x_floats
            s = self.filter.P_floats[2][2]
            self.filter.x = [v, c, kappa]
            self.filter.P = [[self.speed_noise ** 2, 0.0, 0.0],
                             [0.0, self.offset_stddev ** 2, 0.0], [0.0, 0.0, s]]
            self._started = True
            return
        lead = t - self._t if self._t is not None else 0.0
        _, c, kappa = self.filter.x_floats
        try:
            self.filter.update([v], H=[[1.0, 0.0, 0.0]],
                               c=[(self._f - c - kappa * self.p) * lead],
                               R=[[self.speed_noise ** 2]], check=False)
        except ValueError:
            # a covariance gone non-positive (seen once, under a starved 1 kHz node):
            # the state is kept; start the speed and offset again from this sample
            self.failures += 1
            self.reset(keep_gain=True)
            self.correct(t, v)
            return
        self.updates += 1


#: the gyro-bias comparison runs once per this many seconds (its samples are the
#: kinematic observer's filtered offset, correlated within a second)
GYRO_BIAS_PERIOD = 1.0
#: the comparison's noise, m/s^2: the kinematic offset's tracking error on a changing
#: grade. A diagnostic, not a tuning: no filter uses the bias it gives
GYRO_BIAS_NOISE = 0.02
#: prior stddevs of the comparison's intercept (m/s^2: g sin(theta_0) + b_acc) and of
#: the gyro bias (rad/s: 1 deg/s, far above a car IMU's)
GYRO_BIAS_INTERCEPT0 = 1.0
GYRO_BIAS_RATE0 = math.radians(1.0)


class GyroBiasObserver:
    r"""The gyro's pitch-rate bias, from the ground speed (a diagnostic).

    The kinematic difference and the gyro's angle see the same pitch:
    :math:`f - \dot v = g\sin\theta + b_a` (:class:`KinematicObserver`'s
    :math:`c + \kappa p`) and :math:`\psi = \theta(t) - \theta(t_0) - b_g (t - t_0)`
    (REP-103 rate :math:`-\dot\theta + b_g`, integrated). Their difference is a
    line in time whose slope is the bias,

    .. math::
        z = c + \kappa p - g\psi = e_0 + g\,b_g\,(t - t_0), \qquad
        x = [e_0, b_g]

    fitted by a linear KF (constant states) once per :data:`GYRO_BIAS_PERIOD`.
    The pitch observers take a constant bias in their road pitch-rate state;
    this makes it visible (``gyro_bias`` in the mass diagnostics). Its stddev
    carries the a-posteriori variance factor of the fit, max(1, mean NIS): the
    comparison's told noise (:data:`GYRO_BIAS_NOISE`) is a guess, and on
    `drive --with gyro_bias` the residuals are ~5 x it (mean NIS 29), which
    left the stddev 3-6 x below the error (seeds 4-5: 1.1 and 0.5 sigma with
    the factor). A slope biased by the kinematic offset's lag is not seen
    this way (`turns` seed 1: 3.2 sigma with it, 6 without).
    """

    def __init__(self, gravity: float):
        self.gravity = gravity
        self.t0 = None
        self._next = -math.inf
        self.updates = 0
        self._nis_sum = 0.0                  # of the updates' NIS (the variance factor)
        self.filter = LinearKF([0.0, 0.0], np.diag([GYRO_BIAS_INTERCEPT0 ** 2,
                                                    GYRO_BIAS_RATE0 ** 2]),
                               None, [[GYRO_BIAS_NOISE ** 2]])

    @property
    def bias(self) -> float:
        """b_g, rad/s (REP-103 y), and its stddev."""
        return self.filter.x_floats[1]

    @property
    def variance_factor(self) -> float:
        """max(1, the updates' mean NIS): how much larger the residuals are than told."""
        return max(1.0, self._nis_sum / self.updates) if self.updates else 1.0

    @property
    def stddev(self) -> float:
        return math.sqrt(self.filter.P_floats[1][1] * self.variance_factor)

    def step(self, t: float, kinematic_offset: float, psi: float, t_angle0: float) -> None:
        """Compare at ``t`` the kinematic offset c + kappa p with the gyro angle psi
        (relative to ``t_angle0``)."""
        if self._next - GYRO_BIAS_PERIOD <= t < self._next:
            return                           # (a stamp before the last one: time restarted)
        self._next = t + GYRO_BIAS_PERIOD
        if t_angle0 != self.t0:              # a new angle: a new intercept, the bias kept
            self.t0 = t_angle0
            P = self.filter.P
            P[0, :] = P[:, 0] = 0.0
            P[0, 0] = GYRO_BIAS_INTERCEPT0 ** 2
            self.filter.P = P
        g = self.gravity
        self.filter.update([kinematic_offset - g * psi], H=[[1.0, g * (t - self.t0)]],
                           c=[0.0])
        self._nis_sum += self.filter.nis if math.isfinite(self.filter.nis) else 0.0
        self.updates += 1


__all__ = ['GyroBiasObserver', 'KinematicObserver']

