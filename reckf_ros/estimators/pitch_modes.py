r"""The body's pitch from the gyro, whatever the suspension's pitch dynamics
(no ROS imports).

The gyro sees the pitch of the body against the world: the road's (grade
changing with distance) and the body's own against the road (squat and dive).
Only the body's own pitch tilts the accelerometer against the forces the mass
filter models (the road's is in the specific force already), and the gyro alone
cannot tell the two apart: the ground speed sees the same sum. What separates
them is that the body pitches with the ground force, within the suspension's
dynamics, and the road does not. Those dynamics the estimator does not know: a
first-order lag, a pitch mode of 1–2 Hz with a damping ratio from 0.2 to 1
(passenger cars), and a geometry (anti-dive, anti-squat) that pitches the body
less under braking than under drive, or the other way round.

A single response fitted to the transients takes a wrong shape for a wrong
gain: on a 1.5 Hz mode with damping 0.3, a first-order model with a 0.1 s lag
fits the gain 1.31 × too large (the mass +0.83 %), the mode with damping 0.35
1.07 × (at 3° of pitch per g the mass +0.45 %). So the body's pitch is a
linear combination of a basis of responses, one coefficient per response and
per sign of the force,

.. math::
    \theta_b = \sum_{r \in \{+,-\}} \sum_j c_{r,j}\, p_j(u_r), \qquad
    u_+ = \max(u, 0), \quad u_- = \min(u, 0)

with p_j of unit static gain: the first-order lag ``pitch_lag``,
:math:`\tau\dot p = u - p`, and the modes of :data:`PITCH_MODES`,
:math:`\ddot p + 2\zeta\omega\dot p + \omega^2 p = \omega^2 u`. The basis
spans shapes between its modes, and each sign of the force has its own
static gain :math:`k_r = \sum_j c_{r,j}` (the driving and the braking
geometry). u is the ground force per :math:`m_{ref}` (m/s^2, see
:mod:`~reckf_ros.estimators.kinematic`). One linear Kalman filter on
:math:`x = [\theta_r, \dot\theta_r, c_{+,1..J}, c_{-,1..J}]`:

.. math::
    \theta_{r,k+1} = \theta_{r,k} + \dot\theta_{r,k}\Delta t + w_\theta, \quad
    \dot\theta_{r,k+1} = \dot\theta_{r,k} + w_{\dot\theta}, \quad c_{k+1} = c_k,
    \qquad \psi_k = \theta_{r,k} + \theta_{b,k} + n

REP-103: a positive :math:`\omega_y` is nose-down, so the angle
:math:`\psi = -\int\omega_y dt`. :math:`\mathrm{var}(w_\theta) =
(\sigma_\omega\Delta t)^2` (the gyro's noise integrated), a random walk of the
road's pitch rate (a smooth road; it also takes a constant gyro bias, which
the angle turns into a ramp) and n the body model's mismatch
(``pitch_model_error``). The coefficients' prior is
:math:`N(0, \sigma_k^2/J)` each, so that each static gain's prior is
:math:`N(0, \sigma_k^2)`, :math:`\sigma_k` = ``pitch_gain_stddev`` / g, as for
the ground speed's gain.

On the 16 outside suspensions of ``test/outside_pitch.py``
(``scripts/pitch_suspensions.py``, docs/validation.md) the mass ends within
−0.15 … +0.13 % where a bank of the same responses, each fitted alone and
averaged by its fit, ended +0.04 … +0.58 %; with the true body pitch given,
+0.13 %.

The mass filter takes :math:`g\theta_b` and its variance
:math:`g^2 h^T P_c h` (:attr:`body_pitch`).

Why not :class:`~reckf_ros.filters.LinearKF`, which the package's other linear
filters run on: its matrices are lists of floats, written for one to three
states; this filter has 34, as numpy arrays. Its predict moves only the road
angle's row and column (F = I + Δt e_0 e_1ᵀ), written out.
"""
from __future__ import annotations

import numpy as np

#: the body pitch modes of the basis, (frequency Hz, damping ratio): a grid over a
#: passenger car's range (1-2 Hz, 0.2-1), not a tuning of one car; the basis
#: combines them, so a mode between them is spanned
PITCH_MODES = tuple((f, z) for f in (1.0, 1.5, 2.0) for z in (0.2, 0.35, 0.5, 0.7, 1.0))

#: the prior variances of the road's angle (rad^2) and pitch rate ((rad/s)^2):
#: diffuse starts that the first gyro samples replace, not tunings (the angle is
#: relative to the start, its start value 0 is a convention)
ROAD_ANGLE_VAR0 = 1.0
ROAD_RATE_VAR0 = 0.01

#: the two signs of the ground force, each with its own coefficients
REGIMES = ('drive', 'brake')


class GyroPitchBasis:
    """The body's pitch from the gyro: one linear KF on a basis of body responses."""

    def __init__(self, gyro_noise: float, road_rate_change: float, model_error: float,
                 gain_stddev: float, gravity: float, pitch_lag: float):
        self.gyro_noise = gyro_noise
        self.road_rate_change = road_rate_change
        self.model_error = model_error
        self.gravity = gravity
        self.pitch_lag = pitch_lag
        self.updates = 0
        self._w = 2.0 * np.pi * np.array([f for f, _ in PITCH_MODES])
        self._zeta = np.array([z for _, z in PITCH_MODES])
        self.n_basis = 1 + len(PITCH_MODES)             # response 0: the first-order lag
        n = 2 + len(REGIMES) * self.n_basis
        self.x = np.zeros(n)
        self.P = np.zeros((n, n))
        self.P[2:, 2:] = np.eye(n - 2) * (gain_stddev / gravity) ** 2 / self.n_basis
        self.force = 0.0                                 # u at the latest sample
        self._body = (0.0, 0.0)
        self._H = np.zeros(n)                            # [1, 0, p]: written per sample
        self._H[0] = 1.0
        self._drive = np.zeros((len(REGIMES), 1))        # [u+, u-]
        self._reset_angle()

    def _reset_angle(self) -> None:
        self.psi: float | None = None
        self.t_angle0: float | None = None
        self._t: float | None = None
        self._rate = 0.0
        self.p = np.zeros((len(REGIMES), self.n_basis))   # the responses, per regime
        self._pd = np.zeros((len(REGIMES), self.n_basis - 1))   # the modes' dp/dt
        self._body = (0.0, 0.0)
        self.x[:2] = 0.0
        self.P[:2, :] = 0.0
        self.P[:, :2] = 0.0
        self.P[0, 0], self.P[1, 1] = ROAD_ANGLE_VAR0, ROAD_RATE_VAR0

    def reset(self) -> None:
        """Restart the angle and the responses (time jump); the coefficients and
        their covariance are kept."""
        self._reset_angle()

    def take_state(self, old: 'GyroPitchBasis') -> None:
        """Continue from ``old``'s running state (a parameter change: this filter has
        the new tunables)."""
        for name in ('x', 'P', 'psi', 't_angle0', '_t', '_rate', 'p', '_pd', 'force',
                     '_body', 'updates'):
            setattr(self, name, getattr(old, name))

    def static_gain(self, regime: int) -> tuple[float, float]:
        """(k_r, its variance): the body's pitch per unit of steady u (rad per m/s^2)
        under drive (0) or braking (1)."""
        sl = slice(2 + regime * self.n_basis, 2 + (regime + 1) * self.n_basis)
        return float(self.x[sl].sum()), float(self.P[sl, sl].sum())

    @property
    def regime(self) -> int:
        """The regime of the latest force: 0 drive, 1 braking."""
        return 0 if self.force >= 0.0 else 1

    @property
    def body_pitch(self) -> tuple[float, float]:
        """(theta_b, its variance from the coefficients'): the body's pitch against
        the road at the latest sample, rad."""
        return self._body

    def _respond(self, u: float, dt: float) -> None:
        p, drive = self.p, self._drive
        drive[0, 0], drive[1, 0] = max(u, 0.0), min(u, 0.0)
        p[:, :1] += dt / (self.pitch_lag + dt) * (drive - p[:, :1])    # backward Euler
        w, pd, q = self._w, self._pd, p[:, 1:]
        pd += (w * w * (drive - q) - 2.0 * self._zeta * w * pd) * dt  # semi-implicit Euler
        q += pd * dt

    def step(self, t: float, pitch_rate: float, force: float) -> None:
        """One gyro sample (rad/s, REP-103 y) and the ground force per m_ref (the
        body's pitch driver, unlagged) at its stamp."""
        self.force = force
        if self._t is None:
            self._t, self._rate = t, -pitch_rate
            self.psi = 0.0
            self.t_angle0 = t                    # the angle psi is relative to this stamp
            self.p[0, :], self.p[1, :] = max(force, 0.0), min(force, 0.0)
            h = self.p.ravel()
            self.x[0] = -float(self.x[2:] @ h)   # start: angle 0 is the body's now
            return
        dt = t - self._t
        if not dt > 0.0:
            return
        self._t = t
        rate = -pitch_rate
        self.psi += 0.5 * (rate + self._rate) * dt     # trapezoid
        self._rate = rate
        self._respond(force, dt)
        x, P = self.x, self.P
        x[0] += dt * x[1]
        P[0, :] += dt * P[1, :]                  # F P F^T, F = I + dt e0 e1^T
        P[:, 0] += dt * P[:, 1]
        P[0, 0] += (self.gyro_noise * dt) ** 2
        P[1, 1] += self.road_rate_change ** 2 * dt
        h = self.p.ravel()                       # a view: p is C-contiguous
        H = self._H
        H[2:] = h
        PH = P @ H
        s = float(H @ PH) + self.model_error ** 2
        x += PH * ((self.psi - float(H @ x)) / s)
        P -= np.outer(PH, PH) / s                # symmetric to the bit
        Pc = P[2:, 2:]
        self._body = (float(x[2:] @ h), float(h @ Pc @ h))
        self.updates += 1


__all__ = ['GyroPitchBasis', 'PITCH_MODES', 'REGIMES']
