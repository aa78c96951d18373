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

import math

import numpy as np

from ..filters import LinearKF


class KinematicObserver:
    """Linear KF on [v, c, kappa] (speed, grade + bias offset, pitch gain)."""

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
        self.reset()

    def reset(self, keep_gain: bool = True) -> None:
        kappa = getattr(self, 'kappa', 0.0) if keep_gain else 0.0
        pk = getattr(self, 'P', None)
        self.v: float | None = None
        self.c = 0.0
        self.kappa = kappa
        self.p = 0.0                          # pitch regressor (lagged ground force / m_ref), m/s^2
        self._t: float | None = None
        self._f = 0.0
        s = self.pitch_stddev ** 2 if pk is None or not keep_gain else pk[2][2]
        self.P = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, s]]

    def take_state(self, old: 'KinematicObserver') -> None:
        """Continue from ``old``'s running state (a parameter change: this observer has
        the new tunables): speed, offset, gain, regressor, covariance, clock, count."""
        self.v, self.c, self.kappa, self.p, self.P = old.v, old.c, old.kappa, old.p, old.P
        self._t, self._f, self.updates = old._t, old._f, old.updates

    @property
    def pitch_gain(self) -> float:
        """kappa = g k: the accelerometer reads kappa p of the body's pitch."""
        return self.kappa

    @property
    def applied_gain(self) -> float:
        r"""The gain the mass filter applies: :math:`\hat\kappa` shrunk by its
        significance, :math:`\hat\kappa \max(0, 1 - \sigma_\kappa^2/\hat\kappa^2)`
        (positive-part James-Stein). A gain within its noise (no pitch, or
        too few changes of excitation yet) is not applied: on the
        deceleration fixture (no pitch) the raw gain, -0.0046 +- 0.0039,
        costs 7.6 kg, shrunk 2 kg; a real 0.026 +- 0.004 keeps 98 %.
        """
        k, var = self.kappa, self.P[2][2]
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
        if self.v is None:
            return
        p = self.p
        self.v += (f - self.c - self.kappa * p) * dt
        # P <- F P F^T + Q, F = I + e_0 [0, -dt, -p dt] (only row 0 of F differs)
        P = self.P
        b, cc = -dt, -p * dt
        r0 = [P[0][j] + b * P[1][j] + cc * P[2][j] for j in range(3)]
        n00 = r0[0] + b * r0[1] + cc * r0[2]
        n01, n02 = r0[1], r0[2]
        n11, n12, n22 = P[1][1], P[1][2], P[2][2]
        self.P = [[n00 + (self.accel_noise * dt) ** 2, n01, n02],
                  [n01, n11 + self.grade_change ** 2 * abs(self.v) * dt, n12],
                  [n02, n12, n22 + self.pitch_drift ** 2 * dt]]

    def correct(self, t: float, v: float) -> None:
        """Fuse a ground-speed sample stamped ``t`` (compared with the speed
        extrapolated to its own stamp)."""
        if self.v is None:
            self.v = v
            s = self.P[2][2]
            self.P = [[self.speed_noise ** 2, 0.0, 0.0],
                      [0.0, self.offset_stddev ** 2, 0.0], [0.0, 0.0, s]]
            return
        P = self.P
        lead = t - self._t if self._t is not None else 0.0
        y = v - (self.v + (self._f - self.c - self.kappa * self.p) * lead)
        s = P[0][0] + self.speed_noise ** 2
        k0, k1, k2 = P[0][0] / s, P[1][0] / s, P[2][0] / s
        self.v += k0 * y
        self.c += k1 * y
        self.kappa += k2 * y
        row = P[0]
        k = (k0, k1, k2)
        self.P = [[P[i][j] - k[i] * row[j] for j in range(3)] for i in range(3)]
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
    this makes it visible (``gyro_bias`` in the mass diagnostics).
    """

    def __init__(self, gravity: float):
        self.gravity = gravity
        self.t0 = None
        self._next = -math.inf
        self.updates = 0
        self.filter = LinearKF([0.0, 0.0], np.diag([GYRO_BIAS_INTERCEPT0 ** 2,
                                                    GYRO_BIAS_RATE0 ** 2]),
                               None, [[GYRO_BIAS_NOISE ** 2]])

    @property
    def bias(self) -> float:
        """b_g, rad/s (REP-103 y), and its stddev."""
        return self.filter.x_floats[1]

    @property
    def stddev(self) -> float:
        return math.sqrt(self.filter.P_floats[1][1])

    def step(self, t: float, kinematic_offset: float, psi: float, t_angle0: float) -> None:
        """Compare at ``t`` the kinematic offset c + kappa p with the gyro angle psi
        (relative to ``t_angle0``)."""
        if t < self._next:
            return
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
        self.updates += 1


__all__ = ['GyroBiasObserver', 'KinematicObserver']

