"""Integrate the turning drive (:class:`~reckf_ros.sim.turning.TurnModel`).

The ROS2 Rosenbrock step of :mod:`reckf_ros.sim.vehicle` (1 ms, L-stable for
the wheel-slip modes), here with a forward-difference Jacobian from one
batched evaluation of the 12 perturbed states (ROS2 is a W-method: it keeps
its order 2 with an approximate Jacobian; Verwer et al. 1999) and the df/dt
of the pedal ramps by a central difference while one ramps.
Truth on the 1 ms record grid: the straight drive's fields (``v`` = u, the
longitudinal speed; ``specific_force`` = a_x = u' - r v on the level road)
plus the lateral ones (:data:`TURN_FIELDS`).
"""
from __future__ import annotations

import numpy as np

from reckf_ros.sim.chassis import Chassis
from reckf_ros.sim.driver import DrivePlan, Driver
from reckf_ros.sim.drive import DRIVE_FIELDS
from reckf_ros.sim.turning import N_STATES, PHI, PHID, PSI, R_, VY, W, TurnModel
from reckf_ros.sim.vehicle import GAMMA, Truth, record_truth

TURN_FIELDS = DRIVE_FIELDS + ('lateral_velocity', 'yaw_rate', 'yaw_acceleration', 'yaw',
                              'roll', 'roll_rate', 'roll_acceleration', 'ax', 'ay',
                              'steer', 'steer_wheels', 'slip_angle', 'fy',
                              'wheel_ground_speed', 'ay_target')

#: finite-difference scale per state (u, w x4, dF, x, v, r, phi, phi', psi)
_SCALE = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 100.0, 1.0, 0.1, 0.01, 0.001, 0.01, 1.0])


def jacobian(model: TurnModel, t: float, y: np.ndarray):
    """(f(y), outputs at y, forward-difference df/dy) from one batched call."""
    h = 1e-7 * np.maximum(np.abs(y), _SCALE)
    Y = np.tile(y, (N_STATES + 1, 1))
    Y[1:] += np.diag(h)
    dY, out = model.evaluate(t, Y)
    return dY[0], out, ((dY[1:] - dY[0]) / h[:, None]).T


def time_derivative(model: TurnModel, t: float, y, dt: float, h: float = 1e-6):
    """Partial df/dt of the pedal ramps (the torque enters the wheel rows only,
    as 1/J); the steering ramps (>= 1 s, a slow input) are left out of it,
    which keeps those steps consistent (first order in the ramp's df/dt)."""
    ft = np.zeros(N_STATES)
    if not model.driver.ramping(t - h, t + dt + h):
        return ft
    tm = max(t - h, 0.0)
    omega, u, x = y[W], y[0], y[6]
    tp = model.driver.torque(t + h, omega[None], u, x)[0]
    tq = model.driver.torque(tm, omega[None], u, x)[0]
    ft[W] = ((tp - tq) / ((t + h) - tm) / model.J)[0]
    return ft


def ros2_step(model: TurnModel, t: float, y, dt: float, f0=None, jac=None):
    if f0 is None:
        f0, _, jac = jacobian(model, t, y)
    ft = time_derivative(model, t, y, dt)
    winv = np.linalg.inv(np.eye(N_STATES) - GAMMA * dt * jac)
    k1 = winv @ (f0 + GAMMA * dt * ft)
    f1 = model.evaluate(t + dt, (y + dt * k1)[None])[0][0]
    k2 = winv @ (f1 - GAMMA * dt * ft - 2.0 * k1)
    return y + dt * (1.5 * k1 + 0.5 * k2)


def simulate_turns(vehicle, powertrain, plan: DrivePlan, chassis: Chassis, v0: float,
                   duration: float, record_dt: float = 1e-3, substeps: int = 1) -> Truth:
    """Integrate the turning drive until the plan ends or ``duration``."""
    driver = Driver(plan, powertrain)
    model = TurnModel(vehicle, powertrain, chassis, driver)
    dt = record_dt / substeps
    n_max = int(round(duration / record_dt)) + 1
    y = np.zeros(N_STATES)
    y[0] = v0
    driver.advance(0.0, y)
    model.steering.advance()
    y = model.equilibrium(0.0, v0)
    rec = {k: [] for k in TURN_FIELDS}
    for k in range(n_max):
        t = k * record_dt
        driver.advance(t, y)
        model.steering.advance()
        f0, out, jac = jacobian(model, t, y)
        o = {key: (val[0] if np.ndim(val) and len(np.shape(val)) > 0 else val)
             for key, val in out.items()}
        record_truth(rec, t, y, f0, o, o['ax'])
        for key, val in (('x', y[6]), ('theta', 0.0), ('kappa', 0.0), ('mass', model.m),
                         ('front_axle_distance', model.a), ('cg_height', model.h),
                         ('phase', driver.index), ('normal_load', model.m * model.g),
                         ('lateral_velocity', y[VY]), ('yaw_rate', y[R_]),
                         ('yaw_acceleration', f0[R_]), ('yaw', y[PSI]), ('roll', y[PHI]),
                         ('roll_rate', y[PHID]), ('roll_acceleration', f0[PHID]),
                         ('ax', o['ax']), ('ay', o['ay']), ('steer', o['delta']),
                         ('steer_wheels', o['delta_wheels']), ('slip_angle', o['alpha']),
                         ('fy', o['fy']), ('wheel_ground_speed', o['V']),
                         ('ay_target', model.steering.target(t))):
            rec[key].append(val)
        if k == n_max - 1 or driver.finished:
            break
        y = ros2_step(model, t, y, dt, f0, jac)
        for j in range(1, substeps):
            y = ros2_step(model, t + j * dt, y, dt)
        if not np.all(np.isfinite(y)):
            raise FloatingPointError(f'simulation diverged at t = {t:.4f} s')
    data = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    truth = Truth(vehicle=vehicle, grade=float('nan'), record_dt=record_dt, dt=dt, data=data)
    truth.events = dict(phases=[(i, kind, level, t0) for i, kind, level, t0 in driver.log],
                        standstills=list(driver.standstills), load=None)
    truth.chassis = chassis
    return truth
