"""The mixed drive: the vehicle model of ``vehicle.py`` on a road whose grade
follows the distance, driven by :class:`~reckf_ros.sim.driver.Driver`, with a
load change while it stands.

State ``y = [v, w_FL, w_FR, w_RL, w_RR, dF, x]`` (x: distance travelled, m).
With theta(x), kappa(x) = d theta/dx of :class:`~reckf_ros.sim.road.GradeProfile`:

    m dv/dt   = sum F_x,i - 1/2 rho C_D A v|v| - m g sin(theta)
    J dw_i/dt = T_i - R F_x,i - R f_roll F_z,i tanh(w_i / 0.5)
    tau d(dF)/dt = h sum F_x / L - dF
    dx/dt     = v
    W = m (g cos(theta) + v^2 kappa)           (normal load: a sag adds v^2 kappa)
    F_zf = W b / L - dF,  F_zr = W a / L + dF  (per axle, halved per wheel)

Slip uses the kinematic rolling radius R_eff (``VehicleParams.rolling_radius``),
the wheel equation the lever R (``wheel_radius``): wheel speed = v (1 + s) / R_eff.

Load change (:class:`LoadChange`): cargo of mass m_c with its own centre at
(x_c behind the front axle, z_c above the ground) is put in while the vehicle
stands, ramped in with a raised cosine (loading takes seconds). The combined
vehicle at cargo fraction lambda:

    m' = m + lambda m_c
    a' = (m a + lambda m_c x_c) / m'
    h' = (m h + lambda m_c z_c) / m'

so the static axle loads become F_zf = m' g b'/L (the front is unchanged for
cargo over the rear axle, x_c = L) and F_zr = m' g a'/L.

Integrator: the ROS2 step of ``vehicle.py`` (7 states, analytic Jacobian,
the driver's and the road's terms included; only where the cruise torque
is clipped at the motor limit is it one-sided. ROS2 keeps its order 2 with
any approximate Jacobian anyway: the W terms cancel to O(dt^3), Verwer et
al. 1999).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reckf_ros.sim.driver import DrivePlan, Driver
from reckf_ros.sim.road import GradeProfile
from reckf_ros.sim.vehicle import (GAMMA, TRUTH_FIELDS, Manoeuvre, Model, Powertrain,
                                   Truth, VehicleParams, ramp, record_truth)


@dataclass(frozen=True)
class LoadChange:
    """Cargo put in during a stop (default: 250 kg over the rear axle, 0.8 m high)."""

    mass: float = 250.0          # kg
    x: float = 2.91              # m behind the front axle (2.91 = over the rear axle)
    z: float = 0.80              # m above the ground (centre of the cargo, boot floor ~0.6 m)
    delay: float = 3.0           # s after the vehicle stands still
    duration: float = 4.0        # s, raised-cosine loading

    def combined(self, base: VehicleParams, fraction: float) -> tuple[float, float, float]:
        """(m', a', h') with ``fraction`` of the cargo in."""
        mc = fraction * self.mass
        m = base.mass + mc
        return (m, (base.mass * base.front_axle_distance + mc * self.x) / m,
                (base.mass * base.cg_height + mc * self.z) / m)


DRIVE_FIELDS = TRUTH_FIELDS + ('x', 'theta', 'kappa', 'mass', 'front_axle_distance',
                               'cg_height', 'phase', 'normal_load')


class DriveModel(Model):
    """7-state model: Model plus distance, road profile, driver and a variable load."""

    def __init__(self, vehicle: VehicleParams, powertrain: Powertrain, driver: Driver,
                 road: GradeProfile):
        super().__init__(vehicle, powertrain, Manoeuvre(), 0.0)
        self.driver = driver
        driver.model = self
        self.road = road
        self.set_load(vehicle.mass, vehicle.front_axle_distance, vehicle.cg_height)

    def set_load(self, m: float, a: float, h: float) -> None:
        self.m, self.a, self.h = m, a, h
        L = self.L
        self.share = np.array([(L - a) / L / 2] * 2 + [a / L / 2] * 2)

    def cruise_torque(self, v, x, v_ref, kp):
        """Per-wheel torque holding v_ref on the road here, and its v and x derivatives:
        T = R/4 (drag + m g sin(theta) + f_roll m (g cos(theta) + v^2 kappa) + m k_p (v_ref - v))."""
        theta, kappa = self.road.theta_kappa(x)
        g, m, f = self.g, self.m, self.f
        c, sn = math.cos(theta), math.sin(theta)
        force = (self.cda * v * abs(v) + m * g * sn
                 + f * m * (g * c + v * v * kappa) + m * kp * (v_ref - v))
        dforce = 2.0 * self.cda * abs(v) + f * m * 2.0 * v * kappa - m * kp
        dforce_dx = (m * g * (c - f * sn) * kappa
                     + f * m * v * v * self.road.dkappa(x))
        q = 0.25 * self.R
        return q * force, q * dforce, q * dforce_dx

    def torque(self, t, omega, v=0.0, x=0.0):
        T, _, _, thr, brk = self.driver.torque(t, omega, v, x)
        return T, thr, brk

    def evaluate(self, t, y, jacobian: bool = False):
        v, omega, dF, x = y[0], y[1:5], y[5], y[6]
        theta, kappa = self.road.theta_kappa(x)
        c, sn = math.cos(theta), math.sin(theta)
        m, g = self.m, self.g
        W = m * (g * c + v * v * kappa)
        fz = W * self.share + self.sign_dfz * dF
        s, ds_dw, ds_dv = self._slip(omega, v, fz)
        mu, dmu = self._tyre(s, jacobian, self.load_factor(fz))
        fx = fz * mu
        th = np.tanh(omega / self.p.rolling_omega)
        roll = self.f * fz * th
        T, dT_dv, dT_dx, thr, brk = self.driver.torque(t, omega, v, x)
        drag = self.cda * v * abs(v)
        sfx = fx.sum()
        dy = np.empty(7)
        dy[0] = (sfx - drag) / m - g * sn
        dy[1:5] = (T - self.R * (fx + roll)) / self.J
        dy[5] = (self.h * sfx / self.L - dF) / self.tau
        dy[6] = v
        out = dict(T=T, fz=fz, s=s, fx=fx, roll=roll, drag=drag, thr=thr, brk=brk,
                   theta=theta, kappa=kappa, W=W)
        if not jacobian:
            return dy, out
        dfz_dv = m * 2.0 * v * kappa * self.share
        dfz_dx = m * (-g * sn * kappa + v * v * self.road.dkappa(x)) * self.share
        dfx_dw = fz * dmu * ds_dw
        dfx_dv = fz * dmu * ds_dv + mu * dfz_dv
        dfx_dF = self.sign_dfz * mu
        dfx_dx = mu * dfz_dx
        droll_dw = self.f * fz * (1.0 - th * th) / self.p.rolling_omega
        droll_dF = self.f * self.sign_dfz * th
        droll_dv = self.f * th * dfz_dv
        droll_dx = self.f * th * dfz_dx
        pt = self.pt
        brk_dT = (-brk * self.driver.brake_share
                  * (1.0 - np.tanh(omega / pt.brake_omega) ** 2) / pt.brake_omega)
        jac = np.zeros((7, 7))
        jac[0, 0] = (dfx_dv.sum() - 2.0 * self.cda * abs(v)) / m
        jac[0, 1:5] = dfx_dw / m
        jac[0, 5] = dfx_dF.sum() / m
        jac[0, 6] = dfx_dx.sum() / m - g * c * kappa
        idx = np.arange(4)
        jac[1 + idx, 1 + idx] = (brk_dT - self.R * (dfx_dw + droll_dw)) / self.J
        jac[1:5, 0] = (dT_dv - self.R * (dfx_dv + droll_dv)) / self.J
        jac[1:5, 5] = -self.R * (dfx_dF + droll_dF) / self.J
        jac[1:5, 6] = (dT_dx - self.R * (dfx_dx + droll_dx)) / self.J
        k = self.h / (self.L * self.tau)
        jac[5, 0] = k * dfx_dv.sum()
        jac[5, 1:5] = k * dfx_dw
        jac[5, 5] = k * dfx_dF.sum() - 1.0 / self.tau
        jac[5, 6] = k * dfx_dx.sum()
        jac[6, 0] = 1.0
        return dy, out, jac

    def time_derivative(self, t: float, y: np.ndarray, h: float = 1e-6,
                        dt: float = 0.0) -> np.ndarray:
        """Partial df/dt (the driver's pedal ramps), zero outside a ramp."""
        ft = np.zeros(7)
        if not self.driver.ramping(t - h, t + dt + h):
            return ft
        v, omega, x = y[0], y[1:5], y[6]
        tm = max(t - h, 0.0)
        tp = self.driver.torque(t + h, omega, v, x)[0]
        tq = self.driver.torque(tm, omega, v, x)[0]
        ft[1:5] = (tp - tq) / ((t + h) - tm) / self.J
        return ft

    def _state(self, v, omega, dF) -> np.ndarray:
        return np.array([v, *omega, dF, 0.0])


def ros2_step7(model: DriveModel, t: float, y: np.ndarray, dt: float,
               f0=None, jac=None) -> np.ndarray:
    """ROS2 step (as ``vehicle.ros2_step``); f0, jac: evaluate(t, y) if known."""
    if f0 is None:
        f0, _, jac = model.evaluate(t, y, jacobian=True)
    ft = model.time_derivative(t, y, dt=dt)
    winv = np.linalg.inv(np.eye(7) - GAMMA * dt * jac)
    k1 = winv @ (f0 + GAMMA * dt * ft)
    f1, _ = model.evaluate(t + dt, y + dt * k1)
    k2 = winv @ (f1 - GAMMA * dt * ft - 2.0 * k1)
    return y + dt * (1.5 * k1 + 0.5 * k2)


def simulate_drive(vehicle: VehicleParams, powertrain: Powertrain, plan: DrivePlan,
                   road: GradeProfile, v0: float, duration: float,
                   load: LoadChange | None = None, record_dt: float = 1e-3,
                   substeps: int = 1) -> Truth:
    """Integrate the drive (until the plan ends or ``duration``), truth on a 1 ms grid.

    ``Truth.events`` gets the phases entered, the standstill intervals and the
    load change's (start, end) times.
    """
    driver = Driver(plan, powertrain)
    model = DriveModel(vehicle, powertrain, driver, road)
    dt = record_dt / substeps
    n_max = int(round(duration / record_dt)) + 1
    y0 = model._state(v0, np.full(4, v0 / model.Rk), 0.0)
    driver.advance(0.0, y0)
    y = model.equilibrium(0.0, v0)
    rec = {k: [] for k in DRIVE_FIELDS}
    load_start, frac = None, 0.0
    for k in range(n_max):
        t = k * record_dt
        driver.advance(t, y)
        if load is not None:
            if load_start is None and driver.standstill_at is not None:
                load_start = driver.standstill_at + load.delay
            new = ramp(t, load_start, load.duration) if load_start is not None else 0.0
            if new != frac:
                frac = new
                model.set_load(*load.combined(vehicle, frac))
        dy, out, jac = model.evaluate(t, y, jacobian=True)
        record_truth(rec, t, y, dy, out, dy[0] + model.g * math.sin(out['theta']))
        rec['x'].append(y[6])
        rec['theta'].append(out['theta'])
        rec['kappa'].append(out['kappa'])
        rec['mass'].append(model.m)
        rec['front_axle_distance'].append(model.a)
        rec['cg_height'].append(model.h)
        rec['phase'].append(driver.index)
        rec['normal_load'].append(out['W'])
        if k == n_max - 1 or driver.finished:
            break
        y = ros2_step7(model, t, y, dt, dy, jac)
        for j in range(1, substeps):
            y = ros2_step7(model, t + j * dt, y, dt)
        if not np.all(np.isfinite(y)):
            raise FloatingPointError(f'simulation diverged at t = {t:.4f} s')
    data = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    truth = Truth(vehicle=vehicle, grade=float('nan'), record_dt=record_dt, dt=dt, data=data)
    truth.events = dict(
        phases=[(i, kind, level, t0) for i, kind, level, t0 in driver.log],
        standstills=list(driver.standstills),
        load=None if load_start is None else (load_start, load_start + load.duration))
    return truth
