r"""The body's pitch gain from the gyro, whatever the suspension's pitch dynamics
(no ROS imports).

The gyro sees the pitch of the body against the world: the road's (grade
changing with distance) and the body's own against the road (squat and dive).
The body's pitch follows the ground force through the suspension, whose
dynamics the estimator does not know: a first-order lag, or a pitch mode of
1–2 Hz with a damping ratio from 0.2 to 1 (passenger cars). A single model
fitted on the transients takes the mode's overshoot or its delay for a wrong
gain: on a 1.5 Hz mode with damping 0.3 a first-order model with a 0.1 s lag
fits the gain 1.31 × too large (the mass +0.83 %), with damping 1 0.72 ×
(−0.50 %). So a bank of body responses runs side by side, each with its own
linear Kalman filter, scored by how well its innovations fit the gyro's angle,
:math:`J_j = \sum y^2/s + \ln s` (−2 log-likelihood). The gain and the
pitch the mass filter uses are the responses' average under their posterior
weights (Bayesian model averaging, Hoeting et al. 1999, Stat. Sci. 14(4)),

.. math::
    w_j \propto e^{-(J_j - J_{min})/2}, \qquad \bar k = \sum_j w_j k_j,
    \qquad \bar p = \frac{\sum_j w_j k_j p_j}{\bar k}, \qquad
    \sigma_{\bar k}^2 = \sum_j w_j \big(P_{kk,j} + (k_j - \bar k)^2\big)

so while the data cannot yet tell neighbouring responses apart (their scores
within a few units of each other: the first minute of ``turns``), the gain's
variance holds their spread and its value does not jump between them; once
one response fits clearly better, its weight is 1 and this is its own gain
(:attr:`response` names the most likely one).

Each response j turns the ground force per :math:`m_{ref}`, u (m/s^2, see
:mod:`~reckf_ros.estimators.kinematic`), into a regressor :math:`p_j` with
unit static gain: the first-order lag ``pitch_lag``,
:math:`\tau\dot p = u - p`, or a mode of :data:`PITCH_MODES`,
:math:`\ddot p + 2\zeta\omega\dot p + \omega^2 p = \omega^2 u`. Each filter,
on :math:`x = [\theta_r, \dot\theta_r, k]`:

.. math::
    \theta_{r,k+1} = \theta_{r,k} + \dot\theta_{r,k}\Delta t + w_\theta, \quad
    \dot\theta_{r,k+1} = \dot\theta_{r,k} + w_{\dot\theta}, \quad k_{k+1} = k_k, \qquad
    \psi_k = \theta_{r,k} + k\,p_{j,k} + n

REP-103: a positive :math:`\omega_y` is nose-down, so the angle
:math:`\psi = -\int\omega_y dt`. :math:`\mathrm{var}(w_\theta) =
(\sigma_\omega\Delta t)^2` (the gyro's noise integrated), a random walk of the
road's pitch rate (a smooth road; it also takes a constant gyro bias, which
the angle turns into a ramp) and n the pitch model's mismatch
(``pitch_model_error``). The mass filter uses :math:`\kappa = g \bar k`
(:attr:`gain`, :attr:`gain_variance`) on the averaged regressor :math:`\bar p`
(:attr:`regressor`). The filters are the same arithmetic for every response,
so they run as numpy arrays over the bank.

Why not :class:`~reckf_ros.filters.LinearKF`, which the package's other linear
filters run on: its float path steps one filter at a time (on 3 states about
20 µs a predict and 26 µs an update of Python, measured on the shared 2-core
machine), and the bank steps 16 at once; as 16 LinearKF objects a gyro sample
would cost 16 predicts and 16 updates, where the arrays cost one of each,
vectorised across the filters.
"""
from __future__ import annotations

import math

import numpy as np

#: the body pitch modes of the bank, (frequency Hz, damping ratio): a grid over a
#: passenger car's range (1-2 Hz, 0.2-1), not a tuning of one car; finer grids
#: gained under 0.1 % of mass on the outside-suspension tests and cost time
PITCH_MODES = tuple((f, z) for f in (1.0, 1.5, 2.0) for z in (0.2, 0.35, 0.5, 0.7, 1.0))

#: the prior variances of the road's angle (rad^2) and pitch rate ((rad/s)^2):
#: diffuse starts that the first gyro samples replace, not tunings (the angle is
#: relative to the start, its start value 0 is a convention)
ROAD_ANGLE_VAR0 = 1.0
ROAD_RATE_VAR0 = 0.01


class GyroPitchBank:
    """The pitch gain from the gyro: one linear KF per body response, averaged by their fit."""

    def __init__(self, gyro_noise: float, road_rate_change: float, model_error: float,
                 gain_stddev: float, gravity: float, pitch_lag: float):
        self.gyro_noise = gyro_noise
        self.road_rate_change = road_rate_change
        self.model_error = model_error
        self.gain_stddev = gain_stddev
        self.gravity = gravity
        self.pitch_lag = pitch_lag
        self.updates = 0
        freq = np.array([f for f, _ in PITCH_MODES])
        self._w = 2.0 * math.pi * freq
        self._zeta = np.array([z for _, z in PITCH_MODES])
        n = 1 + len(PITCH_MODES)                 # response 0: the first-order lag
        self.labels = (f'lag {pitch_lag:g} s',) + tuple(
            f'{f:g} Hz, damping {z:g}' for f, z in PITCH_MODES)
        self.k = np.zeros(n)
        self.P22 = np.full(n, (gain_stddev / gravity) ** 2)
        self.score = np.zeros(n)
        self.best = 0
        self._reset_angle()

    def _reset_angle(self) -> None:
        n = len(self.k)
        self.psi: float | None = None
        self.t_angle0: float | None = None
        self._t: float | None = None
        self._rate = 0.0
        self.p = np.zeros(n)                     # the responses' regressors
        self._average = (-1, None)               # (updates, (k, var, p)) of :meth:`_averaged`
        self._pd = np.zeros(n - 1)               # the modes' rates dp/dt
        self.x0 = np.zeros(n)
        self.x1 = np.zeros(n)
        self.P00 = np.full(n, ROAD_ANGLE_VAR0)
        self.P11 = np.full(n, ROAD_RATE_VAR0)
        self.P01 = np.zeros(n)
        self.P02 = np.zeros(n)
        self.P12 = np.zeros(n)

    def reset(self) -> None:
        """Restart the angle (time jump); the gains, their variances and the scores
        are kept."""
        self._reset_angle()

    def take_state(self, old: 'GyroPitchBank') -> None:
        """Continue from ``old``'s running state (a parameter change: this bank has
        the new tunables)."""
        for name in ('k', 'P22', 'score', 'best', 'psi', 't_angle0', '_t', '_rate', 'p', '_pd',
                     'x0', 'x1', 'P00', 'P11', 'P01', 'P02', 'P12', 'updates'):
            setattr(self, name, getattr(old, name))

    def _averaged(self) -> tuple[float, float, float]:
        """(k, its variance, p) averaged over the responses (module docstring),
        computed once per gyro sample."""
        if self._average[0] != self.updates:
            w = np.exp(-0.5 * (self.score - self.score[self.best]))
            w /= w.sum()
            k = float(np.dot(w, self.k))
            var = float(np.dot(w, self.P22 + (self.k - k) ** 2))
            pitch = float(np.dot(w, self.k * self.p))
            p = pitch / k if abs(k) > 1e-12 else float(self.p[self.best])
            self._average = (self.updates, (k, var, p))
        return self._average[1]

    @property
    def gain(self) -> float:
        return self.gravity * self._averaged()[0]

    @property
    def gain_variance(self) -> float:
        return self.gravity ** 2 * self._averaged()[1]

    @property
    def regressor(self) -> float:
        """The averaged response's p at the latest sample (m/s^2)."""
        return self._averaged()[2]

    @property
    def response(self) -> str:
        """The most likely body response, for the diagnostics."""
        return self.labels[self.best]

    def _respond(self, u: float, dt: float) -> None:
        p = self.p
        p[0] += dt / (self.pitch_lag + dt) * (u - p[0])     # backward Euler
        w, pd, q = self._w, self._pd, p[1:]
        pd += (w * w * (u - q) - 2.0 * self._zeta * w * pd) * dt   # semi-implicit Euler
        q += pd * dt

    def step(self, t: float, pitch_rate: float, force: float) -> None:
        """One gyro sample (rad/s, REP-103 y) and the ground force per m_ref (the
        body's pitch driver, unlagged) at its stamp."""
        if self._t is None:
            self._t, self._rate = t, -pitch_rate
            self.psi = 0.0
            self.t_angle0 = t                    # the angle psi is relative to this stamp
            self.p[:] = force
            self.x0 = -self.k * force            # start: angle 0 is the body's now
            return
        dt = t - self._t
        if not dt > 0.0:
            return
        self._t = t
        rate = -pitch_rate
        self.psi += 0.5 * (rate + self._rate) * dt     # trapezoid
        self._rate = rate
        self._respond(force, dt)
        p = self.p
        # predict (F adds dt x row 1 to row 0), then the update with H = [1, 0, p_j]
        x0 = self.x0 + dt * self.x1
        a01 = self.P01 + dt * self.P11
        a00 = self.P00 + dt * self.P01 + dt * a01 + (self.gyro_noise * dt) ** 2
        a02 = self.P02 + dt * self.P12
        a11 = self.P11 + self.road_rate_change ** 2 * dt
        a12, a22 = self.P12, self.P22
        y = self.psi - (x0 + p * self.k)
        h0, h1, h2 = a00 + p * a02, a01 + p * a12, a02 + p * a22   # P H^T
        s = h0 + p * h2 + self.model_error ** 2
        k0, k1, k2 = h0 / s, h1 / s, h2 / s
        self.x0, self.x1, self.k = x0 + k0 * y, self.x1 + k1 * y, self.k + k2 * y
        self.P00, self.P01, self.P02 = a00 - k0 * h0, a01 - k0 * h1, a02 - k0 * h2
        self.P11, self.P12, self.P22 = a11 - k1 * h1, a12 - k1 * h2, a22 - k2 * h2
        self.score += y * y / s + np.log(s)
        self.best = int(np.argmin(self.score))
        self.updates += 1


__all__ = ['GyroPitchBank', 'PITCH_MODES']
