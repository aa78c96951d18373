"""Straight-line dynamics of a four-wheel, in-wheel-motor electric vehicle.

Pure numpy, no ROS. State ``y = [v, w_FL, w_FR, w_RL, w_RR, dF]``:

* vehicle (ground) speed ``v``::

      m dv/dt = sum F_x,i - 1/2 rho C_D A v|v| - m g sin(theta)

* each wheel (wheel + in-wheel motor, inertia J)::

      J dw_i/dt = T_i - R F_x,i - R f_roll F_z,i tanh(w_i / 0.5 rad/s)

  rolling resistance is a moment on the wheel (the contact-pressure shift),
  not a ground force. Summing: sum (T_i - J dw_i/dt)/R = sum F_x,i +
  f_roll sum F_z,i, so the estimators' Eq. (3)
  ``m a_x = sum (T - J dw/dt)/R - drag - m g f_roll`` holds with
  ``a_x`` = accelerometer specific force (dv/dt + g sin theta).

* ``dF``: longitudinal load transfer to the rear axle, a first-order lag
  (suspension, tau = 0.05 s) on the quasi-static pitch balance about the
  front contact patch (drag and grade act at CG height, the tyre forces at
  the ground)::

      F_zr = m g cos(theta) a / L + dF,   F_zf = m g cos(theta) b / L - dF
      tau d(dF)/dt = h sum F_x / L - dF

  Acceleration moves load to the rear. The lag also removes the algebraic
  loop F_x(F_z(F_x)). Each axle load is split equally left/right.

Tyre forces: :class:`reckf_ros.sim.tyre.Pacejka` (slope C_xf / C_xr at s = 0).
The slip uses the kinematic rolling radius R_eff (``VehicleParams.rolling_radius``,
default R): s = (w R_eff - v) / max(|w R_eff|, |v|, v_eps), so a free-rolling
wheel turns at v / R_eff; the wheel equation keeps the lever R.

Integrator: fixed-step two-stage Rosenbrock method ROS2 (Verwer et al. 1999,
gamma = 1 + 1/sqrt 2) in its non-autonomous form (the df/dt term of the
driver inputs included) with the analytic Jacobian. It is L-stable, so the
wheel-slip ODE, whose time constant J v / (R^2 C_x F_z) is ~30 us at 1 km/h,
needs no tiny step, and it keeps its second order on this stiff problem
(without the df/dt term the pedal ramps showed first-order error). Default
step 1 ms, the truth record grid; halving it changes every recorded signal by
under 1e-3 of its sensor noise, momentum and energy balance to ~1e-6.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from reckf_ros import parameters
from reckf_ros.sim.tyre import V_EPS, Pacejka

_P = parameters.defaults()          # the one table of names and defaults

#: keys of parameters.py that describe the vehicle (the simulator's truth)
VEHICLE_PARAM_KEYS = ('wheel_radius', 'wheel_inertia', 'drag_coefficient', 'frontal_area',
                      'air_density', 'rolling_resistance', 'gravity', 'wheelbase',
                      'cg_height', 'slip_stiffness_front', 'slip_stiffness_rear',
                      'tyre_load_sensitivity', 'tyre_radius_compliance')


@dataclass(frozen=True)
class VehicleParams:
    """The simulated vehicle. Table 3 of the paper for m, a, L, A, C_xf.

    Every value the estimators also know defaults to the parameters.py
    default, so a bag's params.yaml describes the vehicle exactly.
    """

    mass: float = 1270.0                       # kg (Table 3)
    front_axle_distance: float = 1.015         # a, m (Table 3)
    wheelbase: float = _P['wheelbase']         # L = 2.91 m
    cg_height: float = _P['cg_height']         # h = 0.55 m (compact car, ~0.19 L)
    wheel_radius: float = _P['wheel_radius']   # R = 0.31 m (205/55 R16 loaded radius)
    wheel_inertia: float = _P['wheel_inertia']  # J = 1.2 kg m^2 (rim+tyre ~0.9, rotor ~0.3)
    drag_coefficient: float = _P['drag_coefficient']   # C_D = 0.30
    frontal_area: float = _P['frontal_area']   # A = 2.2 m^2 (Table 3)
    air_density: float = _P['air_density']     # 1.206 kg/m^3 (20 C, sea level)
    rolling_resistance: float = _P['rolling_resistance']  # f_roll = 0.012
    gravity: float = _P['gravity']             # 9.81
    slip_stiffness_front: float = _P['slip_stiffness_front']  # C_xf = 28 (Table 3)
    slip_stiffness_rear: float = _P['slip_stiffness_rear']    # C_xr = 28
    tyre_C: float = 1.65                       # magic-formula shape factor
    tyre_D: float = 1.0                        # friction coefficient mu
    tyre_E: float = 0.0                        # curvature factor
    slip_offset: float = 0.0                   # zero-force slip offset s_0
    #: beta: slip stiffness per load x (F_z / mean wheel load)^beta; 0: Eq. (6)'s
    #: load-proportional tyre, the paper's (the estimators' default is a real tyre's)
    tyre_load_sensitivity: float = 0.0
    #: kappa_R: each wheel's effective rolling radius shrinks by this fraction per
    #: newton of load above its static load (0: the radius does not move with load)
    tyre_radius_compliance: float = 0.0
    load_transfer_tau: float = 0.05            # s, suspension lag of the load transfer
    rolling_omega: float = 0.5                 # rad/s, tanh scale of the rolling moment
    v_eps: float = V_EPS                       # m/s, slip standstill guard
    #: effective (kinematic) rolling radius in the slip, m; None: wheel_radius.
    #: wheel_radius stays the lever of the tyre force (the two differ on a
    #: real tyre: R_eff lies between the loaded and the unloaded radius)
    rolling_radius: float | None = None

    @property
    def kinematic_radius(self) -> float:
        return self.wheel_radius if self.rolling_radius is None else self.rolling_radius

    @property
    def rear_axle_distance(self) -> float:
        return self.wheelbase - self.front_axle_distance

    def tyres(self) -> tuple[Pacejka, Pacejka]:
        kw = dict(C=self.tyre_C, D=self.tyre_D, E=self.tyre_E, slip_offset=self.slip_offset)
        return (Pacejka(self.slip_stiffness_front, **kw), Pacejka(self.slip_stiffness_rear, **kw))

    def static_axle_loads(self, grade: float = 0.0) -> tuple[float, float]:
        """(front, rear) axle loads at rest, N: m g cos(theta) b / L, m g cos(theta) a / L."""
        w = self.mass * self.gravity * math.cos(math.atan(grade))
        return (w * self.rear_axle_distance / self.wheelbase,
                w * self.front_axle_distance / self.wheelbase)

    def estimator_params(self) -> dict[str, Any]:
        """The parameters.py values describing this vehicle."""
        return {k: float(getattr(self, k)) for k in VEHICLE_PARAM_KEYS}

    def with_(self, **kw) -> 'VehicleParams':
        return replace(self, **kw)


def load_factor(fz, beta: float):
    """(F_z / mean F_z)^beta per wheel (last axis): the load-sensitive tyre's factor on
    its slope (``tyre_load_sensitivity``; the mean over the four wheels does not move
    with the load transfer). 1 for the load-proportional tyre (beta = 0)."""
    if not beta:
        return 1.0
    fz = np.maximum(fz, 1.0)
    return (fz / np.mean(fz, axis=-1, keepdims=True)) ** beta


@dataclass(frozen=True)
class Powertrain:
    """Four in-wheel motors plus friction brakes.

    400 N m peak / 40 kW per motor (160 kW, 1600 N m at the wheels in total)
    is the class of a compact EV's in-wheel motor (direct drive, no gear):
    it can spin the tyres (4 x 400 / 0.31 = 5.2 kN > mu m g / 2 on the rear
    axle), and at 40 % throttle it gives ~1.5 m/s^2, a moderate launch.
    """

    motor_peak_torque: float = 400.0       # N m per motor
    motor_peak_power: float = 40.0e3       # W per motor
    driven: tuple = (1.0, 1.0, 1.0, 1.0)   # FL FR RL RR: all four driven
    brake_front_share: float = 0.65        # front/rear brake torque split 65/35
    brake_omega: float = 0.5               # rad/s, tanh scale: brakes oppose rotation


def ramp(t: float, start: float, duration: float) -> float:
    """Raised-cosine step from 0 (t <= start) to 1 (t >= start + duration)."""
    if t <= start:
        return 0.0
    if duration <= 0.0 or t >= start + duration:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (t - start) / duration)


@dataclass(frozen=True)
class Manoeuvre:
    """Driver inputs as functions of time.

    Throttle (pedal fraction of each motor's available torque, 0..1) and the
    total friction-brake torque (N m, all four wheels) each ramp in with a
    raised cosine: the torque rate is bounded (amplitude * pi / (2 ramp)),
    as a motor's current controller and a brake's pressure build-up are.
    """

    throttle: float = 0.0
    throttle_start: float = 0.0
    throttle_ramp: float = 0.3
    brake_torque: float = 0.0
    brake_start: float = 0.0
    brake_ramp: float = 0.3

    def pedal(self, t: float) -> tuple[float, float]:
        """(throttle fraction, total brake torque N m) at time t."""
        return (self.throttle * ramp(t, self.throttle_start, self.throttle_ramp),
                self.brake_torque * ramp(t, self.brake_start, self.brake_ramp))


# names of the recorded truth signals (arrays of shape (N,) or (N, 4))
TRUTH_FIELDS = ('t', 'v', 'v_dot', 'specific_force', 'omega', 'omega_dot', 'torque',
                'fx', 'fz', 'slip', 'rolling_force', 'drag', 'load_transfer',
                'throttle', 'brake_torque')


def record_truth(rec: dict, t: float, y, dy, out: dict, specific_force: float) -> None:
    """Append one sample of the :data:`TRUTH_FIELDS` (state y, its derivative dy,
    the model's outputs ``out``) to the lists of ``rec``."""
    rec['t'].append(t)
    rec['v'].append(y[0])
    rec['v_dot'].append(dy[0])
    rec['specific_force'].append(specific_force)
    rec['omega'].append(y[1:5].copy())
    rec['omega_dot'].append(dy[1:5].copy())
    rec['torque'].append(out['T'])
    rec['fx'].append(out['fx'])
    rec['fz'].append(out['fz'])
    rec['slip'].append(out['s'])
    rec['rolling_force'].append(out['roll'])
    rec['drag'].append(out['drag'])
    rec['load_transfer'].append(y[5])
    rec['throttle'].append(out['thr'])
    rec['brake_torque'].append(out['brk'])


@dataclass
class Truth:
    """Truth on the 1 ms record grid (index k <-> t = k * record_dt)."""

    vehicle: VehicleParams
    grade: float
    record_dt: float
    dt: float
    data: dict = field(default_factory=dict)

    def __getattr__(self, name):
        try:
            return self.__dict__['data'][name]
        except KeyError:
            raise AttributeError(name) from None

    def __len__(self) -> int:
        return len(self.data['t'])


class Model:
    """Right-hand side and Jacobian of the ODE for one vehicle, powertrain, manoeuvre."""

    def __init__(self, vehicle: VehicleParams, powertrain: Powertrain,
                 manoeuvre: Manoeuvre, grade: float = 0.0):
        self.p = vehicle
        self.pt = powertrain
        self.man = manoeuvre
        self.grade = grade
        self.theta = math.atan(grade)
        p = vehicle
        self.m, self.R, self.J = p.mass, p.wheel_radius, p.wheel_inertia
        self.Rk = p.kinematic_radius          # slip radius (R: lever of the tyre force)
        self.L, self.h, self.g = p.wheelbase, p.cg_height, p.gravity
        self.f = p.rolling_resistance
        self.cda = 0.5 * p.air_density * p.drag_coefficient * p.frontal_area
        w = p.mass * p.gravity * math.cos(self.theta)
        self.weight_n = w
        self.fz_front0 = w * p.rear_axle_distance / p.wheelbase    # axle, at rest
        self.fz_rear0 = w * p.front_axle_distance / p.wheelbase
        self.gsin = p.gravity * math.sin(self.theta)
        tf, tr = p.tyres()
        self.tyres = (tf, tr)
        self.front = np.array([True, True, False, False])
        self.sign_dfz = np.array([-0.5, -0.5, 0.5, 0.5])     # dFz_i / d(dF)
        self.fz_base = np.array([0.5 * self.fz_front0] * 2 + [0.5 * self.fz_rear0] * 2)
        self.driven = np.asarray(powertrain.driven, dtype=float)
        fs = powertrain.brake_front_share
        self.brake_share = np.array([fs / 2, fs / 2, (1 - fs) / 2, (1 - fs) / 2])
        self.tau = p.load_transfer_tau
        self._setup_tyre_arrays()

    # -- pieces -------------------------------------------------------------
    # The tyre and slip formulas of tyre.py, inlined over the four wheels with
    # per-wheel coefficient arrays (the hot path; tests check they agree).
    def _setup_tyre_arrays(self):
        tf, tr = self.tyres
        pick = lambda a, b: np.array([a, a, b, b], dtype=float)
        self._B = pick(tf.B, tr.B)
        self._C = pick(tf.C, tr.C)
        self._D = pick(tf.D, tr.D)
        self._E = pick(tf.E, tr.E)
        self._s0 = pick(tf.slip_offset, tr.slip_offset)

    def load_factor(self, fz):
        """:func:`load_factor` of this vehicle's tyres."""
        return load_factor(fz, self.p.tyre_load_sensitivity)

    def _tyre(self, s, derivative: bool, factor=1.0):
        """mu(s) per wheel (and dmu/ds) of the magic formula with the slope x ``factor``."""
        x = self._B * factor * (s - self._s0)
        E = self._E
        ax = np.arctan(x)
        phi = x - E * (x - ax)
        cphi = self._C * np.arctan(phi)
        mu = self._D * np.sin(cphi)
        if not derivative:
            return mu, None
        dphi = 1.0 - E * (1.0 - 1.0 / (1.0 + x * x))
        return mu, self._D * np.cos(cphi) * self._C / (1.0 + phi * phi) * dphi * self._B * factor

    def _inverse_slip(self, mu_target, fz):
        """Slip giving F_x / F_z = ``mu_target`` per wheel, the load factor included."""
        s = np.where(self.front, self.tyres[0].inverse(mu_target),
                     self.tyres[1].inverse(mu_target))
        return self._s0 + (s - self._s0) / self.load_factor(fz)

    def _slip(self, omega, v, fz=None):
        """Slip per wheel (and its partials); with ``tyre_radius_compliance`` each
        wheel's kinematic radius shrinks with its load ``fz`` above the static one."""
        R, eps = self.Rk, self.p.v_eps
        if fz is not None and self.p.tyre_radius_compliance:
            R = R * (1.0 - self.p.tyre_radius_compliance * (fz - self.fz_base))
        wr = omega * R
        awr, av = np.abs(wr), abs(v)
        den = np.maximum(np.maximum(awr, av), eps)
        s = (wr - v) / den
        use_wr = (awr >= av) & (awr >= eps)
        use_v = (~use_wr) & (av >= eps)
        ds_dw = (R - s * np.where(use_wr, R * np.sign(wr), 0.0)) / den
        ds_dv = (-1.0 - s * np.where(use_v, math.copysign(1.0, v), 0.0)) / den
        return s, ds_dw, ds_dv

    def torque(self, t, omega):
        """Wheel torques (motor + brake), N m; positive drives."""
        thr, brk = self.man.pedal(t)
        pt = self.pt
        avail = np.minimum(pt.motor_peak_torque,
                           pt.motor_peak_power / np.maximum(np.abs(omega), 1e-6))
        return (thr * avail * self.driven
                - brk * self.brake_share * np.tanh(omega / pt.brake_omega)), thr, brk

    def evaluate(self, t, y, jacobian: bool = False):
        """Derivative (and optionally the Jacobian) plus the internal forces."""
        v, omega, dF = y[0], y[1:5], y[5]
        fz = self.fz_base + self.sign_dfz * dF
        s, ds_dw, ds_dv = self._slip(omega, v, fz)
        mu, dmu = self._tyre(s, jacobian, self.load_factor(fz))
        fx = fz * mu
        th = np.tanh(omega / self.p.rolling_omega)
        roll = self.f * fz * th                       # rolling resistance as force at R
        T, thr, brk = self.torque(t, omega)
        drag = self.cda * v * abs(v)
        sfx = fx.sum()
        dy = np.empty(6)
        dy[0] = (sfx - drag) / self.m - self.gsin
        dy[1:5] = (T - self.R * (fx + roll)) / self.J
        dy[5] = (self.h * sfx / self.L - dF) / self.tau
        out = dict(T=T, fz=fz, s=s, fx=fx, roll=roll, drag=drag, thr=thr, brk=brk)
        if not jacobian:
            return dy, out
        dfx_dw = fz * dmu * ds_dw
        dfx_dv = fz * dmu * ds_dv
        dfx_dF = self.sign_dfz * mu
        droll_dw = self.f * fz * (1.0 - th * th) / self.p.rolling_omega
        droll_dF = self.f * self.sign_dfz * th
        brk_dT = (-brk * self.brake_share * (1.0 - np.tanh(omega / self.pt.brake_omega) ** 2)
                  / self.pt.brake_omega)
        jac = np.zeros((6, 6))
        jac[0, 0] = (dfx_dv.sum() - 2.0 * self.cda * abs(v)) / self.m
        jac[0, 1:5] = dfx_dw / self.m
        jac[0, 5] = dfx_dF.sum() / self.m
        idx = np.arange(4)
        jac[1 + idx, 1 + idx] = (brk_dT - self.R * (dfx_dw + droll_dw)) / self.J
        jac[1:5, 0] = -self.R * dfx_dv / self.J
        jac[1:5, 5] = -self.R * (dfx_dF + droll_dF) / self.J
        k = self.h / (self.L * self.tau)
        jac[5, 0] = k * dfx_dv.sum()
        jac[5, 1:5] = k * dfx_dw
        jac[5, 5] = k * dfx_dF.sum() - 1.0 / self.tau
        return dy, out, jac

    def time_derivative(self, t: float, y: np.ndarray, h: float = 1e-6) -> np.ndarray:
        """Partial df/dt at fixed state (only the driver inputs depend on t)."""
        ft = np.zeros(6)
        tp = self.torque(t + h, y[1:5])[0]
        tm = self.torque(max(t - h, 0.0), y[1:5])[0]
        ft[1:5] = (tp - tm) / ((t + h) - max(t - h, 0.0)) / self.J
        return ft

    def equilibrium(self, t: float, v: float, iterations: int = 60) -> np.ndarray:
        """Initial state at speed v: wheels in steady rolling (dw/dt = dv/dt / R),
        load transfer settled (dF = h sum F_x / L)."""
        R, Rk = self.R, self.Rk
        omega = np.full(4, v / Rk)
        dF = 0.0
        y = self._state(v, omega, dF)
        for _ in range(iterations):
            dy, out = self.evaluate(t, y)
            fz = out['fz']
            target_fx = (out['T'] - R * out['roll'] - self.J * dy[0] / Rk) / R
            s = self._inverse_slip(target_fx / fz, fz)
            if abs(v) < 1e-9:
                wr = s * self.p.v_eps
            else:
                wr = np.where(s >= 0, v / np.maximum(1.0 - s, 1e-6), v * (1.0 + s))
            y = self._state(v, wr / Rk, self.h * out['fx'].sum() / self.L)
        return y

    def _state(self, v, omega, dF) -> np.ndarray:
        return np.array([v, *omega, dF])


GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


def ros2_step(model: Model, t: float, y: np.ndarray, dt: float) -> np.ndarray:
    """One step of the L-stable Rosenbrock method ROS2 (non-autonomous form)."""
    f0, _, jac = model.evaluate(t, y, jacobian=True)
    ft = model.time_derivative(t, y)
    winv = np.linalg.inv(np.eye(6) - GAMMA * dt * jac)
    k1 = winv @ (f0 + GAMMA * dt * ft)
    f1, _ = model.evaluate(t + dt, y + dt * k1)
    k2 = winv @ (f1 - GAMMA * dt * ft - 2.0 * k1)
    return y + dt * (1.5 * k1 + 0.5 * k2)


def simulate(vehicle: VehicleParams, powertrain: Powertrain, manoeuvre: Manoeuvre,
             v0: float, duration: float, grade: float = 0.0,
             stop_speed: float | None = None, substeps: int = 1,
             record_dt: float = 1e-3, stop_align: float = 0.1) -> Truth:
    """Integrate from ``v0`` for ``duration`` s and return the truth on a
    ``record_dt`` grid (integration step ``record_dt / substeps``).

    With ``stop_speed``, the run ends early: at the first multiple of
    ``stop_align`` s at or after the instant v drops below ``stop_speed``.
    """
    model = Model(vehicle, powertrain, manoeuvre, grade)
    dt = record_dt / substeps
    n_max = int(round(duration / record_dt)) + 1
    align = max(1, int(round(stop_align / record_dt)))
    y = model.equilibrium(0.0, v0)
    rec = {k: [] for k in TRUTH_FIELDS}
    stop_at = None
    for k in range(n_max):
        t = k * record_dt
        dy, out = model.evaluate(t, y)
        record_truth(rec, t, y, dy, out, dy[0] + model.gsin)
        if stop_speed is not None and stop_at is None and y[0] < stop_speed:
            stop_at = -(-k // align) * align
        if k == n_max - 1 or (stop_at is not None and k >= stop_at):
            break
        for j in range(substeps):
            y = ros2_step(model, t + j * dt, y, dt)
        if not np.all(np.isfinite(y)):
            raise FloatingPointError(f'simulation diverged at t = {t:.4f} s')
    data = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    return Truth(vehicle=vehicle, grade=grade, record_dt=record_dt, dt=dt, data=data)


def as_dict(obj) -> dict:
    """Dataclass to a plain dict (for headers and reports)."""
    return asdict(obj)
