"""The sprung body the IMU is bolted to: suspension pitch and what an IMU reads.

**Pitch** (nose-up positive, phi; REP-103's pitch about y is -phi). The
springs of each axle (rate k per axle, both wheels) carry the change of the
axle load from the reference state in which the IMU was mounted level (the
unloaded vehicle at rest on level ground); the body pitches by the difference
of the two deflections over the wheelbase, with the suspension's
second-order dynamics (natural frequency f_n, damping ratio zeta)::

    phi_ss = (dF_zr / k - dF_zf / k) / L
    phi'' + 2 zeta w_n phi' + w_n^2 phi = w_n^2 phi_ss,   w_n = 2 pi f_n

Under a steady acceleration the load transfer is dF = m h a_x / L to the rear
and as much off the front, so phi_ss = 2 m h a_x / (k L^2) = K a_x: the
spring rate follows from the pitch gradient K (1.5 deg/g) at the reference
vehicle, ``k = 2 m h / (K L^2)`` (61.8 kN/m per axle for the Table 3 car:
31 kN/m a wheel, a compact car's wheel rate). The same springs make
everything else consistent: with more mass or a higher CG the gradient grows
(K m' h' / (m h)), and cargo put in over the rear axle settles the rear
(``settle``: the IMU then reads g sin(phi_static) at rest) unless the IMU is
re-levelled after loading (``settle=False``: the reference follows the load).
f_n = 1.5 Hz and zeta = 0.5 are a passenger car's body pitch mode. The IMU
sits on the pitch axis (no lever-arm accelerations).

**IMU** on the body (x forward, z up), on a road of angle theta with
vertical curvature kappa (the path turns at v kappa and the vehicle has the
normal acceleration v^2 kappa). Specific force = acceleration - gravity,
projected on body axes pitched by theta + phi from the horizontal::

    f_x = dv/dt cos(phi) + v^2 kappa sin(phi) + g sin(theta + phi)
    f_z = -dv/dt sin(phi) + v^2 kappa cos(phi) + g cos(theta + phi)
    w_y = -(v kappa + dphi/dt)                (REP-103: y left, nose down positive)

With phi = 0 f_x is the road-frame specific force dv/dt + g sin(theta) the
estimators' Eq. (3) uses; with a level IMU w_y still carries the road's
pitch rate v kappa.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: 1.5 deg of pitch per g of longitudinal acceleration
PITCH_GRADIENT = math.radians(1.5) / 9.81


@dataclass(frozen=True)
class Suspension:
    pitch_gradient: float = PITCH_GRADIENT   # K, rad per m/s^2, at the reference vehicle
    frequency: float = 1.5                   # Hz, body pitch mode
    damping: float = 0.5                     # zeta
    settle: bool = True                      # cargo settles the body (IMU not re-levelled)

    def axle_rate(self, mass: float, cg_height: float, wheelbase: float) -> float:
        """k per axle, N/m, from the pitch gradient: k = 2 m h / (K L^2)."""
        return 2.0 * mass * cg_height / (self.pitch_gradient * wheelbase ** 2)


def second_order_lag(u: np.ndarray, dt: float, frequency: float, damping: float):
    """(phi, dphi/dt) of phi'' + 2 zeta w phi' + w^2 phi = w^2 u, started at rest
    at phi = u[0]. Exact discretisation with u held at the mean of each step's
    two ends (second order in dt; dt = 1 ms against a 0.1 s mode)."""
    w = 2.0 * math.pi * frequency
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * damping * w]])
    # augmented exponential gives the input matrix: [[A, B], [0, 0]]
    M = np.zeros((3, 3))
    M[:2, :2] = A * dt
    M[1, 2] = w * w * dt
    E = np.eye(3)
    term = np.eye(3)
    for i in range(1, 25):
        term = term @ M / i
        E = E + term
    Ad, Bd = E[:2, :2], E[:2, 2]
    a00, a01, a10, a11 = (float(v) for v in Ad.ravel())
    b0, b1 = float(Bd[0]), float(Bd[1])
    uu = np.asarray(u, dtype=float)
    n = len(uu)
    phi = np.empty(n)
    rate = np.empty(n)
    p, r = float(uu[0]), 0.0
    mid = np.empty(n)
    mid[:-1] = 0.5 * (uu[:-1] + uu[1:])
    mid[-1] = uu[-1]
    for k in range(n):
        phi[k], rate[k] = p, r
        m = mid[k]
        p, r = a00 * p + a01 * r + b0 * m, a10 * p + a11 * r + b1 * m
    return phi, rate


def static_axle_loads(mass, front_axle_distance, wheelbase, gravity):
    """(front, rear) axle loads at rest on level ground, N (arrays or floats)."""
    w = np.asarray(mass, dtype=float) * gravity
    a = np.asarray(front_axle_distance, dtype=float)
    return w * (wheelbase - a) / wheelbase, w * a / wheelbase


def body_pitch(truth, susp: Suspension, reference) -> tuple[np.ndarray, np.ndarray]:
    """(phi, dphi/dt) nose-up on the truth grid; ``reference`` is the vehicle the
    IMU was levelled on (the unloaded one)."""
    p = reference
    L, g = p.wheelbase, p.gravity
    k = susp.axle_rate(p.mass, p.cg_height, L)
    fz = truth.fz
    front, rear = fz[:, 0] + fz[:, 1], fz[:, 2] + fz[:, 3]
    if susp.settle or 'mass' not in truth.data:
        ref_f, ref_r = static_axle_loads(p.mass, p.front_axle_distance, L, g)
    else:
        ref_f, ref_r = static_axle_loads(truth.mass, truth.front_axle_distance, L, g)
    phi_ss = ((rear - ref_r) - (front - ref_f)) / (k * L)
    return second_order_lag(phi_ss, truth.record_dt, susp.frequency, susp.damping)


def imu_kinematics(v, v_dot, theta, kappa, phi, phi_dot, g):
    """(f_x, f_z, w_y) of a body IMU (see the module docstring)."""
    v2k = v * v * kappa
    cp, sp = np.cos(phi), np.sin(phi)
    fx = v_dot * cp + v2k * sp + g * np.sin(theta + phi)
    fz = -v_dot * sp + v2k * cp + g * np.cos(theta + phi)
    wy = -(v * kappa + phi_dot)
    return fx, fz, wy
