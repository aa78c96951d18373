"""A body-fixed IMU on a body that yaws, pitches and rolls (the turning drive).

Euler angles ZYX (REP-103): yaw psi, pitch theta (positive nose *down*),
roll phi (positive left side up); the body frame is the yaw-aligned
horizontal frame turned by R_y(theta) then R_x(phi). The suspension pitch
of :mod:`reckf_ros.sim.body` is nose-up positive (eps): theta = -eps. Level
road. The IMU sits at the CG (no lever arms).

**Accelerometer** (specific force f = a - g_vec, g_vec = (0, 0, -g)), with
the CG's acceleration in the yaw-aligned horizontal frame
a_x = u' - r v, a_y = v' + r u::

    f_h = (a_x, a_y, g)
    f' = R_y(theta)^T f_h = (a_x cos(eps) + g sin(eps), a_y, -a_x sin(eps) + g cos(eps))
    f_b = R_x(phi)^T f'   = (f'_x, f'_y cos(phi) + f'_z sin(phi), -f'_y sin(phi) + f'_z cos(phi))

so f_y ~ a_y + g sin(phi): a body rolled out of the turn reads more than a_y.

**Gyro**: the body rates from the Euler rates::

    p = phi' - psi' sin(theta)
    q = theta' cos(phi) + psi' sin(phi) cos(theta)
    r = -theta' sin(phi) + psi' cos(phi) cos(theta)

(in a rolled turn the yaw rate leaks into q by psi' sin(phi)).
"""
from __future__ import annotations

import numpy as np


def specific_force(ax, ay, g, roll, pitch_up):
    """(f_x, f_y, f_z) in body axes (arrays)."""
    ce, se = np.cos(pitch_up), np.sin(pitch_up)
    cp, sp = np.cos(roll), np.sin(roll)
    fx = ax * ce + g * se
    fz1 = -ax * se + g * ce
    return fx, ay * cp + fz1 * sp, -ay * sp + fz1 * cp


def body_rates(roll, roll_rate, pitch_up, pitch_up_rate, yaw_rate):
    """(p, q, r) body angular velocity, rad/s (arrays)."""
    theta, theta_dot = -pitch_up, -pitch_up_rate
    cp, sp = np.cos(roll), np.sin(roll)
    ct, st = np.cos(theta), np.sin(theta)
    return (roll_rate - yaw_rate * st,
            theta_dot * cp + yaw_rate * sp * ct,
            -theta_dot * sp + yaw_rate * cp * ct)
