"""Two-track (four-wheel) model of the turning drive: yaw, side slip, roll.

Used only when a drive plan steers (:func:`reckf_ros.sim.steering.has_steering`);
the straight scenarios keep the model of :mod:`reckf_ros.sim.drive`. Level
road. State (12)::

    y = [u, w_FL, w_FR, w_RL, w_RR, dF, x, v, r, phi, phi', psi]

u, v: longitudinal and lateral velocity of the CG in the yaw-aligned
horizontal frame; r = psi': yaw rate; dF: longitudinal load transfer (the
lag of :mod:`reckf_ros.sim.vehicle`); x: distance; phi: body roll
(:mod:`reckf_ros.sim.chassis`). Wheel i sits at (x_i, y_i) from the CG:
x = a front, -b rear; y = +T/2 left, -T/2 right. Its ground velocity in the
body frame, then in its own frame (steer angle delta_i, front only)::

    v_x,i = u - r y_i,          v_y,i = v + r x_i
    V_i = v_x,i cos d_i + v_y,i sin d_i                (wheel's ground speed)
    alpha_i = -atan(( -v_x,i sin d_i + v_y,i cos d_i) / max(|V_i|, v_eps))

so the outer wheels roll faster by r T/2 and the steered wheels along their
own heading. Longitudinal slip s_i = (w_i R_eff - V_i) / max(|w_i R_eff|,
|V_i|, v_eps): each wheel's speed follows its own ground speed and slip.
Tyre forces (F_x, F_y) from :class:`~reckf_ros.sim.combined.CombinedTyre`,
turned onto the body axes::

    F_X,i = F_x,i cos d_i - F_y,i sin d_i   (the front's -F_y sin d: cornering drag)
    F_Y,i = F_x,i sin d_i + F_y,i cos d_i

Equations of motion::

    m (u' - r v) = sum F_X - 1/2 rho C_D A u|u|
    m (v' + r u) = sum F_Y                         (a_y = v' + r u)
    I_z r'       = sum (x_i F_Y,i - y_i F_X,i)
    J w_i'       = T_i - R F_x,i - R f_roll F_z,i tanh(w_i / 0.5)
    tau dF'      = h sum F_X / L - dF
    I_phi phi''  = m a_y e cos(phi) + m g e sin(phi) - k_phi phi - c_phi phi',  e = h - h_rc

Normal loads: F_z = static share - / + dF (front / rear, halved per wheel)
-/+ the lateral transfer of :mod:`~reckf_ros.sim.chassis` (left / right). Its
roll-centre part needs the axle lateral forces, which depend on F_z: the
forces are computed once with the elastic part alone and once more with the
roll-centre part from that first pass (an explicit, smooth fixed-point step;
in the linear range the axle's F_y does not depend on how its load is split,
so the first pass is already exact there).

Batched: :meth:`TurnModel.evaluate` takes states of shape (n, 12) and
returns (n, 12) derivatives, so the integrator's finite-difference Jacobian
is one call.
"""
from __future__ import annotations

import numpy as np

from reckf_ros.sim.chassis import Chassis
from reckf_ros.sim.combined import CombinedTyre
from reckf_ros.sim.steering import Steering, ackermann
from reckf_ros.sim.vehicle import load_factor

N_STATES = 12
U, W, DF, X, VY, R_, PHI, PHID, PSI = 0, slice(1, 5), 5, 6, 7, 8, 9, 10, 11


class TurnModel:
    def __init__(self, vehicle, powertrain, chassis: Chassis, driver):
        p = self.p = vehicle
        self.pt, self.ch, self.driver = powertrain, chassis, driver
        driver.model = self
        self.m, self.a, self.h = p.mass, p.front_axle_distance, p.cg_height
        self.L, self.g, self.R, self.J = p.wheelbase, p.gravity, p.wheel_radius, p.wheel_inertia
        self.Rk, self.f, self.eps = p.kinematic_radius, p.rolling_resistance, p.v_eps
        self.cda = 0.5 * p.air_density * p.drag_coefficient * p.frontal_area
        self.tau = p.load_transfer_tau
        a, b, L, m, h, g = self.a, self.L - self.a, self.L, self.m, self.h, self.g
        Tf, Tr = chassis.track_width_front, chassis.track_width_rear
        self.xi = np.array([a, a, -b, -b])
        self.yi = np.array([Tf / 2, -Tf / 2, Tr / 2, -Tr / 2])
        self.share = np.array([b / L / 2] * 2 + [a / L / 2] * 2)
        self.sign_dfz = np.array([-0.5, -0.5, 0.5, 0.5])
        self.side = np.array([-1.0, 1.0, -1.0, 1.0])      # load moves left -> right for a_y > 0
        self.tyre = CombinedTyre.of(vehicle, chassis)
        self.tyres = vehicle.tyres()
        self.e = chassis.roll_arm(a, h, L)
        self.k_phi = chassis.roll_stiffness(m, a, h, L, g)
        self.c_phi = chassis.roll_damping_coefficient(m, a, h, L, g)
        self.I_phi = chassis.roll_axis_inertia(m, a, h, L)
        self.I_z = chassis.yaw_inertia
        sf = chassis.roll_stiffness_front_share
        self.elastic = np.array([sf / Tf] * 2 + [(1 - sf) / Tr] * 2)     # per unit roll moment
        self.geo = np.array([chassis.roll_centre_front / Tf] * 2
                            + [chassis.roll_centre_rear / Tr] * 2)
        self.steering = Steering(driver, L, chassis.understeer_gradient(g))
        self._axle_sum = np.kron(np.eye(2), np.ones((2, 2)))
        fs = powertrain.brake_front_share
        self.brake_share = np.array([fs / 2, fs / 2, (1 - fs) / 2, (1 - fs) / 2])

    # -- the driver's cruise feed-forward (level road), batched ----------------
    def cruise_torque(self, v, x, v_ref, kp):
        """Per-wheel torque holding v_ref: R/4 (drag + f_roll m g + m k_p (v_ref - v)),
        shape (n, 1), and its v and x derivatives."""
        v = np.asarray(v, dtype=float).reshape(-1, 1)
        q = 0.25 * self.R
        force = self.cda * v * np.abs(v) + self.f * self.m * self.g + self.m * kp * (v_ref - v)
        dforce = 2.0 * self.cda * np.abs(v) - self.m * kp
        return q * force, q * dforce, np.zeros_like(v)

    def delta(self, t, u, r):
        """Steer angles (n, 4) (rear 0) and the mean angle (n,)."""
        d = self.steering.angle(t, u, r)
        dl, dr = ackermann(d, self.ch.track_width_front, self.L)
        z = np.zeros_like(d)
        return np.stack([dl, dr, z, z], axis=-1), d

    def evaluate(self, t: float, Y: np.ndarray):
        """dY/dt (n, 12) of states Y (n, 12), and the internal signals (arrays (n, ...))."""
        Y = np.atleast_2d(Y)
        u, vy, r = Y[:, U:U + 1], Y[:, VY:VY + 1], Y[:, R_:R_ + 1]
        omega, dF = Y[:, W], Y[:, DF:DF + 1]
        phi, phid = Y[:, PHI:PHI + 1], Y[:, PHID:PHID + 1]
        m, g = self.m, self.g
        dl, dmean = self.delta(t, u[:, 0], r[:, 0])
        cd, sd = np.cos(dl), np.sin(dl)
        vxi = u - r * self.yi
        vyi = vy + r * self.xi
        V = vxi * cd + vyi * sd
        lat = -vxi * sd + vyi * cd
        alpha = -np.arctan(lat / np.maximum(np.abs(V), self.eps))
        wr = omega * self.Rk
        s = (wr - V) / np.maximum(np.maximum(np.abs(wr), np.abs(V)), self.eps)
        fz0 = m * g * self.share + self.sign_dfz * dF
        elastic = self.side * self.elastic * (self.k_phi * phi + self.c_phi * phid)
        fz = fz0 + elastic
        _, fy = self.tyre.forces(s, alpha, fz)               # first pass: elastic part only
        fy_axle = fy @ self._axle_sum                        # (n, 4): own axle's sum
        fz = fz + self.side * self.geo * fy_axle             # roll-centre part
        fx, fy = self.tyre.forces(s, alpha, fz, load_factor(fz, self.p.tyre_load_sensitivity))
        th = np.tanh(omega / self.p.rolling_omega)
        roll = self.f * fz * th
        T, _, _, thr, brk = self.driver.torque(t, omega, u[:, 0], Y[:, X])
        T = T + np.zeros_like(omega)
        FX = fx * cd - fy * sd
        FY = fx * sd + fy * cd
        drag = self.cda * u[:, 0] * np.abs(u[:, 0])
        sFX, sFY = FX.sum(axis=1), FY.sum(axis=1)
        ax = (sFX - drag) / m
        ay = sFY / m
        dy = np.empty_like(Y)
        dy[:, U] = ax + r[:, 0] * vy[:, 0]
        dy[:, W] = (T - self.R * (fx + roll)) / self.J
        dy[:, DF] = (self.h * sFX / self.L - dF[:, 0]) / self.tau
        dy[:, X] = u[:, 0]
        dy[:, VY] = ay - r[:, 0] * u[:, 0]
        dy[:, R_] = (self.xi * FY - self.yi * FX).sum(axis=1) / self.I_z
        ph = phi[:, 0]
        dy[:, PHI] = phid[:, 0]
        dy[:, PHID] = (m * ay * self.e * np.cos(ph) + m * g * self.e * np.sin(ph)
                       - self.k_phi * ph - self.c_phi * phid[:, 0]) / self.I_phi
        dy[:, PSI] = r[:, 0]
        out = dict(T=T, fz=fz, s=s, fx=fx, fy=fy, alpha=alpha, roll=roll, drag=drag,
                   thr=thr, brk=brk, V=V, delta=dmean, delta_wheels=dl[:, :2],
                   ax=ax, ay=ay, FX=FX, FY=FY)
        return dy, out

    def equilibrium(self, t: float, v: float, iterations: int = 60) -> np.ndarray:
        """Straight running at v: wheels in steady rolling, load transfer settled."""
        y = np.zeros(N_STATES)
        y[U] = v
        y[W] = v / self.Rk
        front = np.array([True, True, False, False])
        for _ in range(iterations):
            dy, out = self.evaluate(t, y[None])
            fz, T, roll = out['fz'][0], out['T'][0], out['roll'][0]
            target = (T - self.R * roll - self.J * dy[0, U] / self.Rk) / self.R
            s = np.where(front, self.tyres[0].inverse(target / fz),
                         self.tyres[1].inverse(target / fz))
            s = s / load_factor(fz, self.p.tyre_load_sensitivity)   # (no slip offset here)
            wr = np.where(s >= 0, v / np.maximum(1.0 - s, 1e-6), v * (1.0 + s))
            y[W] = wr / self.Rk
            y[DF] = self.h * out['FX'][0].sum() / self.L
        return y
