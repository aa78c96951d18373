r"""What a turn does to the longitudinal estimators: yaw rate, lateral acceleration,
steering angle (no ROS imports).

In a turn of yaw rate r (REP-103: positive to the left) each wheel's centre
moves with the body's velocity plus :math:`r \times` its lever. Along the
wheel's own heading (road-wheel angle :math:`\delta`, the rear ones 0),

.. math::
    v_{FL,FR} = (v_x \mp r T_f/2)\cos\delta_{l,r} + (v_y + r a)\sin\delta_{l,r}, \qquad
    v_{RL,RR} = v_x \mp r T_r/2 \qquad (15.1)

with :math:`v_y + r a \approx r L`, the front axle's lateral speed when the
rear axle has no lateral slip (exact in the kinematic, low-speed limit; the
rear slip angle's share, :math:`v\alpha_r\sin\delta`, is below 1e-4 v
within the lateral gate, :math:`a_y` = 1 m/s^2 at 15 m/s: :math:`\alpha_r`
~ 0.006, :math:`\delta` ~ 0.013 rad; at 3.5 m/s^2 it reaches ~1e-3 v, a
0.1 % slip error, one reason the CG keeps the gate). Without the steering angle
the :math:`\cos\delta` correction is dropped (:math:`\delta = 0`).

The wheels' tyre forces along the body's x axis lose the front tyres'
lateral force (cornering drag). With the steering angle (``steering_joints``)
the front forces are turned onto the body's x axis,

.. math::
    \sum F_X = F_{FL}\cos\delta_l + F_{FR}\cos\delta_r + F_{RL} + F_{RR}
        - m\,a_y\,\frac{b}{L}\sin\bar\delta, \qquad
    a_y = r\,v_x \qquad (15.4)

the front axle's share of the lateral force, :math:`F_{yf} = m a_y b/L`
(the yaw acceleration's :math:`I_z\dot r/L` left out), from the yaw rate
and the speed (the IMU's a_y low-passed without a yaw rate; a body-mounted
IMU's a_y carries the roll's :math:`g\sin\varphi`). Its term is a specific
force, :meth:`LateralInputs.body_forces`. The load also moves from the inner
to the outer wheels, which the axle-mean slip of the linear tyre inverts
with a bias (:math:`\overline{1/F_z} > 1/\overline{F_z}`), and a wheel that
corners has less longitudinal grip. These are not modelled: the updates of
the mass and the CG are gated by the lateral excitation

.. math::
    e = \max(|\bar a_y|, |r\,v_x|) \qquad (15.2)

(:math:`\bar a_y` the IMU's lateral specific force low-passed over
``lateral_accel_lag``, so that its noise cannot trip the gate; a body-mounted
IMU's roll adds :math:`g\sin\varphi` to it, in the same direction), skip
reason ``turning`` beyond ``max_lateral_accel``.

A body-fixed gyro reads the Euler rates through the kinematics: in a rolled
turn the yaw rate leaks into its pitch axis,
:math:`\omega_y = \dot\theta\cos\varphi + \dot\psi\sin\varphi\cos\theta`
(0.007 rad/s at r = 0.13 rad/s and 0.055 rad of roll: 5 deg of false pitch
over a 12 s curve). The pitch rate is therefore

.. math::
    \dot\theta = \omega_y\cos\varphi - \omega_z\sin\varphi, \qquad
    \sin\varphi = (a_y - r\,v_x)/g \qquad (15.3)

with the roll from what the lateral accelerometer reads beyond the turn's
centripetal acceleration (its gravity share), :meth:`LateralInputs.pitch_rate`.
"""
from __future__ import annotations

import math
from typing import Optional


class LateralInputs:
    """The latest yaw rate and low-passed lateral acceleration, with their stamps;
    the lateral gate (15.2) and the wheel ground speeds (15.1). The steering angles
    come with the wheel speeds' message and are kept with them
    (:meth:`~.wheels.WheelInputs.add_steering`, shared as they are)."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.restart()

    def restart(self) -> None:
        """Forget the samples (a time restart)."""
        self.yaw: Optional[tuple] = None          # (t, r rad/s)
        self.accel: Optional[list] = None         # [t, a_y low-passed]
        self.accel_raw: Optional[tuple] = None    # (t, a_y) as read

    def add_yaw_rate(self, t: float, r: float) -> bool:
        if not (math.isfinite(r) and math.isfinite(t)):
            return False
        self.yaw = (t, r)
        return True

    def add_lateral_accel(self, t: float, a_y: float) -> bool:
        """One lateral specific force sample, low-passed (first order, backward Euler)."""
        if not (math.isfinite(a_y) and math.isfinite(t)):
            return False
        self.accel_raw = (t, a_y)
        acc = self.accel
        if acc is None or not 0.0 <= t - acc[0] <= self.cfg.max_time_jump:
            self.accel = [t, a_y]
            return True
        dt = t - acc[0]
        k = dt / (self.cfg.lateral_accel_lag + dt) if dt > 0.0 else 0.0
        acc[0], acc[1] = t, acc[1] + k * (a_y - acc[1])
        return True

    def _fresh(self, sample, t: float):
        return sample is not None and t - sample[0] <= self.cfg.max_input_age

    def yaw_rate(self, t: float) -> Optional[float]:
        """r at the IMU stamp ``t`` (None without a fresh one)."""
        return self.yaw[1] if self._fresh(self.yaw, t) else None

    def steering(self, t: float, steer: Optional[tuple]) -> Optional[tuple]:
        """(delta_l, delta_r) of ``steer`` = (stamp, delta_l, delta_r) when fresh at ``t``."""
        return (steer[1], steer[2]) if self._fresh(steer, t) else None

    def excitation(self, t: float, v: Optional[float]) -> float:
        """Eq. (15.2), m/s^2; 0 without the inputs."""
        e = 0.0
        if self._fresh(self.accel, t):
            e = abs(self.accel[1])
        r = self.yaw_rate(t)
        if r is not None and v is not None and math.isfinite(v):
            e = max(e, abs(r * v))
        return e

    def pitch_rate(self, t: float, w_y: float, v: Optional[float], g: float) -> float:
        """Eq. (15.3): the body's pitch rate (REP-103 y, rad/s) from the gyro's
        ``w_y`` with the fresh yaw rate, a_y and ground speed ``v``; ``w_y`` without
        them."""
        r = self.yaw_rate(t)
        if r is None or v is None or not self._fresh(self.accel_raw, t):
            return w_y
        # a_y as read, not low-passed: r v is not, and a lag between the two is a
        # false roll in every steering ramp (0.8 m/s^2 at 4 m/s^3 and 0.2 s)
        s = max(-0.5, min(0.5, (self.accel_raw[1] - r * v) / g))
        return w_y * math.sqrt(1.0 - s * s) - r * s

    def body_forces(self, t: float, v: Optional[float], steer: Optional[tuple], forces,
                    b_over_L: float) -> tuple:
        r"""Eq. (15.4): (front axle's force along the body's x, rear axle's, the
        cornering drag per unit mass :math:`a_y (b/L)\sin\bar\delta`) of the four
        wheel forces; the axle sums and 0 without a fresh steering angle or
        lateral acceleration."""
        f_fl, f_fr, f_rl, f_rr = forces
        steer = self.steering(t, steer)
        if steer is None:
            return f_fl + f_fr, f_rl + f_rr, 0.0
        d_l, d_r = steer
        front = f_fl * math.cos(d_l) + f_fr * math.cos(d_r)
        r = self.yaw_rate(t)
        if r is not None and v is not None and math.isfinite(v):
            a_y = r * v
        elif self._fresh(self.accel, t):
            a_y = self.accel[1]
        else:
            a_y = 0.0
        return front, f_rl + f_rr, a_y * b_over_L * math.sin(0.5 * (d_l + d_r))

    def turning(self, t: float, v: Optional[float]) -> bool:
        """True when the lateral gate refuses the update at ``t``."""
        return self.excitation(t, v) > self.cfg.max_lateral_accel

    def wheel_ground_speeds(self, t: float, v: float,
                            steer: Optional[tuple] = None) -> Optional[list]:
        """Eq. (15.1): the four wheels' ground speeds along their heading (FL, FR, RL,
        RR), m/s, with ``steer`` = (stamp, delta_l, delta_r) when fresh; None without a
        yaw rate, or with r = 0 and no steering angle (then every wheel rolls at v)."""
        r = self.yaw_rate(t)
        steer = self.steering(t, steer)
        if r is None or (r == 0.0 and steer is None):
            return None
        c = self.cfg
        half_f, half_r = 0.5 * r * c.track_width_front, 0.5 * r * c.track_width_rear
        v_fl, v_fr = v - half_f, v + half_f
        if steer is not None:
            lateral = r * c.wheelbase                 # v_y + r a, rear axle without slip
            d_l, d_r = steer
            v_fl = v_fl * math.cos(d_l) + lateral * math.sin(d_l)
            v_fr = v_fr * math.cos(d_r) + lateral * math.sin(d_r)
        return [v_fl, v_fr, v - half_r, v + half_r]


__all__ = ['LateralInputs']
