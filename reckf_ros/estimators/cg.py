r"""CG position (a) and height (h) from slip-based axle loads (no ROS imports)."""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

from .. import models, parameters
from ..filters import identity
from .consider import ConsiderTerms
from .base import Q_REFRESH, Estimate, _Estimator
from .cg_speed import GradeSpeedObserver
from .tyre_calibration import TyreCalibration

#: a's physical range: no road vehicle carries its CG within 5 % of the
#: wheelbase from an axle (a bound, not a tunable: it only stops a wild update)
AXLE_MARGIN = 0.05
#: h's lower bound, m: below a wheel hub no vehicle's CG lies
HEIGHT_MIN = 0.1


class AxleSample(NamedTuple):
    """What one IMU sample gives per axle (f, r): wheel speed, force, slip."""

    v: float              # fused ground speed at the IMU stamp, m/s
    v_stddev: float       # its stddev (the speed observer's), m/s
    omega_f: float        # axle-mean wheel speeds carried to the IMU stamp, rad/s
    omega_r: float
    force_f: float        # axle forces from torque, Eq. (1)-(2), N
    force_r: float
    slip_f: float         # Eq. (7) with the learned rolling radius of the axle
    slip_r: float


class CGEstimator(_Estimator):
    r"""CG distance to the front axle and CG height (x = [a, h], z = [F_zf, F_zr]).

    The update of one IMU sample (:meth:`add_imu`) runs these named steps:

    1. **observer** (:meth:`_observe`): the specific force, freed of the
       grade and the body's pitch by the gyro's angle when the IMU has a gyro
       (:meth:`_gyro_pitch`; else of the configured pitch gradient), and the
       ground speed fused with it (:class:`~.cg_speed.GradeSpeedObserver`: its
       offset, which holds the rest of the grade, drifts per metre driven);
    2. **time** (:meth:`_Estimator._check_time`): dt, or a restart on a
       stamp that jumps;
    3. **predict** (:meth:`_Estimator._predict_to`): the random walk of a and
       h (and of the tyre calibrators), the stale-input and standstill checks,
       the tyre forces of Eq. (1)-(2);
    4. **axle sample** (:meth:`_axle_sample`): per axle, the wheel speeds
       carried from their stamp to the IMU stamp with dω/dt (:meth:`_omega_at`),
       in a turn each referred to the body's speed by its own ground speed
       (:meth:`.LateralInputs.wheel_ground_speeds`, Eq. 15.1:
       :math:`\omega_i v / v_i`), and the slip of Eq. (7) with the learned
       rolling radius;
    5. **rolling radius** (:meth:`.TyreCalibration.learn_radius`): where an
       axle rolls freely, its effective radius is learned
       (:class:`~.tyre.RollingRadius`);
    6. **gates** (:meth:`_gate`): no update below ``min_speed``, with a slip
       outside [``min_slip``, ``max_slip``], an axle force below
       ``min_axle_force``, or slip and force of opposite sign (a slip that a
       radius or speed error produced, not the force); none in a turn
       (:meth:`.LateralInputs.turning`, Eq. 15.2: the lateral load transfer
       and the cornering forces are not in the axle model, so neither they
       nor the roll reach a or h; the radius is not learned there either);
    7. **tyre** (:meth:`.TyreCalibration.learn_stiffness`): the two loads must add up to the
       weight: the slip-stiffness scale where both slips are in the linear
       window (:class:`~.tyre.SlipStiffnessScale`), the curve's bend beyond it
       (:class:`~.tyre.TyreFriction`);
    8. **load inversion** (:meth:`.TyreCalibration.invert_loads`): the 'measured' loads, Eq. (6)
       inverted per axle with the rolling resistance, in the effective slip of
       the curved tyre (:func:`~.tyre.effective_slip`),

       .. math::
           \tilde F_{zi} = \frac{F_{xi}}{c\,C_{xi} s_{e,i} + f_{roll}}, \qquad
           s_{e,i} = \frac{s_i}{1 + (c\,C_{xi} s_i / 2\mu)^2}, \qquad
           s_i = \frac{\bar\omega_i R_i - v}{\max(\bar\omega_i R_i, v)}, \qquad i = f, r

       (c the learned stiffness scale, :math:`\mu` the learned peak friction,
       :math:`R_i` the learned radius; the lever of the force from torque
       stays ``wheel_radius``; :math:`C_{xi}` times the load-sensitive tyre's
       factor at the model's load, :func:`~reckf_ros.models.load_sensitivity_factor`);
    9. **adaptive R** (:meth:`_adaptive_R`): the measurement noise follows the
       slip's precision,
       :math:`R_i = \sigma_F^2 + (\partial\tilde F_{zi}/\partial s_i)^2 \sigma_{s_i}^2`,
       :math:`\partial\tilde F_{zi}/\partial s_i = -\tilde F_{zi} c C_{xi} / (c C_{xi} s_i + f_{roll})`,
       :math:`\sigma_{s_i} = \sigma_v / v` (a small slip, or an uncertain
       speed, weighs less; a radius error is a bias common to all samples, which
       a larger R would not average away, so it is learned instead);
    10. **update** (:meth:`_Estimator._safe_update`) with the 'theoretical'
        loads, the filter's h, Eq. (4)-(5) corrected:

        .. math::
            F_{zf} = \frac{m (g (L - a) - h\,a_G)}{L}, \qquad
            F_{zr} = \frac{m (g a + h\,a_G)}{L}

        with m the mass estimate and :math:`a_G` the ground force per unit
        mass (:meth:`_transfer_accel`; Eq. 4-5 print the accelerometer's
        :math:`a_x`). Their difference carries a; its slope against
        :math:`a_G` (the load transfer :math:`m h a_G / L`) carries h, which
        is why h moves only once the force has changed sign (accelerating
        and braking; the loaded radius's share in H: Eq. S14). ``cg_height``
        is h's prior (``cg_height_stddev`` = 0 keeps it fixed: x = [a]);
    11. **consider terms** (:meth:`_carry_consider`): how much a and h follow
        the mass, the stiffness scale, the tyre's load sensitivity and its
        radius compliance, for those biases' shares of their published
        variances (:mod:`.consider`, Eq. S5, S6, S8, S11).

    After a standstill (:meth:`_Estimator._release_after_standstill`) the
    variances of a and h are raised to their initial values: a load change at
    a stop moves the CG. While it stands, their published variances grow as a
    random walk of ``standstill_cg_change`` up to those values
    (:meth:`~.UpdateGuards._standstill_variances`). The interface is ``shared/spec/interface.md``.
    """

    node = parameters.CG
    state_name = 'front_axle_distance'

    def __init__(self, params=None):
        self.mass: Optional[float] = None
        self.mass_stddev: Optional[float] = None
        self.consider = ConsiderTerms()      # the biases' shares (step 11)
        self._slip_gains = (0.0, 0.0)        # -dz/ds per axle, of the update being made
        self._height_active = False
        self._transfer_updates = [0, 0]      # accepted updates accelerating, braking
        self._withheld = 0.0                 # speed a replaced IMU run withheld, m/s
        self._gyro = None                    # [t, rate, angle] (:meth:`_gyro_pitch`)
        self._gyro_grade = 0.0               # g sin(angle) taken off a_x, m/s^2
        self._pitch_rate = None              # (t, rad/s) of the last IMU message
        super().__init__(params)
        self.speed = GradeSpeedObserver.from_params(self.cfg)
        self.tyres = TyreCalibration(self.cfg)

    # ------------------------------------------------------------ filter
    def _initial_state(self):
        c = self.cfg
        a0, sa = c.initial_front_axle_distance, c.initial_front_axle_distance_stddev
        return np.array([a0]), np.array([[sa * sa]])

    def _robust_bound(self) -> float:
        return self.cfg.cg_robust_bound

    def _physical_range(self):
        # a inside the wheelbase by AXLE_MARGIN of it; h above HEIGHT_MIN, below L
        L = self.cfg.wheelbase
        return ((AXLE_MARGIN * L, (1.0 - AXLE_MARGIN) * L), (HEIGHT_MIN, L))

    def _converged_stddev(self) -> float:
        return self.cfg.converged_cg_stddev

    def _activate_height(self) -> None:
        r"""x = [a] -> [a, h]: h from its prior (``cg_height``, ``cg_height_stddev``).

        Only once the accepted updates have seen the load transfer both ways
        (at least ``height_min_updates`` each with :math:`a_x \ge`
        ``height_min_accel`` and :math:`a_x \le -`\ ``height_min_accel``): with
        one sign of :math:`a_x` only, a and h are known only in the combination
        :math:`g a + h a_x`, and any model error would move both along it.
        """
        c = self.cfg
        if self._height_active or not c.cg_height_stddev > 0.0:
            return
        self._height_active = True
        x = np.array([float(self.filter.x[0]), c.cg_height])
        P = np.diag([float(self.filter.P[0, 0]), c.cg_height_stddev ** 2])
        self._init_filter(x, P)
        self.consider.resize(2)

    def _release_after_standstill(self) -> None:
        """As the base's; the tyre calibration carries the radii across a load change
        from the stop's static loads on (Eq. S12, :meth:`.TyreCalibration.release`)."""
        super()._release_after_standstill()
        if self.mass:
            self.tyres.release(self.mass, self.estimate)

    def _prior_variances(self):
        """a's (and h's) prior variance: what a release after a standstill raises
        them to (a load change at a stop moves the CG; the estimates themselves
        are kept, the tyre calibration is not released)."""
        c = self.cfg
        floor = [c.initial_front_axle_distance_stddev ** 2]
        if self.filter.n == 2:
            floor.append(c.cg_height_stddev ** 2)
        return floor

    def _standstill_change(self):
        """``standstill_cg_change`` (m/sqrt(s)) for a and h: cargo moves the CG."""
        q = self.cfg.standstill_cg_change
        return (q,) * self.filter.n if q else ()

    def _count_transfer(self, a_x: float) -> None:
        lim = self.cfg.height_min_accel
        if a_x >= lim:
            self._transfer_updates[0] += 1
        elif a_x <= -lim:
            self._transfer_updates[1] += 1
        if (not self._height_active
                and min(self._transfer_updates) >= self.cfg.height_min_updates):
            self._activate_height()

    def _R(self, extra_f: float = 0.0, extra_r: float = 0.0) -> np.ndarray:
        """R = diag(``load_noise_stddev``^2 + the slip terms of :meth:`_adaptive_R`)."""
        base = self.cfg.load_noise_stddev ** 2
        R = np.zeros((2, 2))                 # (cheaper than np.diag, at every update)
        R[0, 0] = base + extra_f
        R[1, 1] = base + extra_r
        return R

    #: the filter gets all cubature points at once, as (k, n) arrays (the core's
    #: vectorized models): one call of fx and hx per step instead of one a point
    _vectorized = True

    def _models(self):
        c = self.cfg
        L, g = c.wheelbase, c.gravity

        fx = identity                        # random walks (the core's closed form)

        if self._height_active:
            def hx(X, u):
                # u = [mass, a_G] (:meth:`_transfer_accel`); X[:, 0] = a, X[:, 1] = h
                return np.column_stack(models.axle_loads(u[0], X[:, 0], u[1], L, X[:, 1], g))
        else:
            def hx(X, u):
                return np.column_stack(models.axle_loads(u[0], X[:, 0], u[1], L,
                                                         c.cg_height, g))
        return fx, hx

    def _linear_model(self):
        """hx_linear: Eq. (4)-(5) are linear in [a, h] (or in a, h fixed) given
        u = [m, a_G] (:func:`~reckf_ros.models.axle_loads_linear`): the filter's
        moments in closed form, the same numbers as ``hx``'s points."""
        c = self.cfg
        L, g, h = c.wheelbase, c.gravity, None if self._height_active else c.cg_height
        linear, feedback = models.axle_loads_linear, models.radius_feedback_model

        def hx_linear(u):
            m, a_g, *gains = u.tolist()              # Python floats for the float update
            H, c0 = linear(m, a_g, L, g, h)
            if gains and h is None:
                return feedback(H, c0, gains[:2], gains[2])
            return H, c0

        return hx_linear

    def _model_inputs(self, transfer: float, sample: AxleSample) -> list:
        """u of :meth:`_linear_model`: [m, a_G] (and Eq. S14's gains and ĥ)."""
        if self._height_active and self.tyres.compliance.value:
            return [self.mass, transfer,
                    *self.tyres.radius_loop_gains(sample, self._slip_gains), self.height]
        return [self.mass, transfer]

    def _set_process_noise(self, dt, q):
        # Q = diag(q_a^2, q_h^2) dt (random walks); re-set only when dt changes noticeably
        if abs(dt - self._q_dt) > Q_REFRESH * max(self._q_dt, 1e-9):
            self._q_dt = dt
            qs = [q * q]
            if self.filter.n == 2:
                qs.append(self.cfg.cg_height_process_noise ** 2)
            self.filter.set_noise(Q=np.diag(qs) * dt, check=False)   # diagonal, >= 0

    def reset(self):
        """Back to the initial a, h and variances; the tyre calibration starts again too."""
        self._height_active = False
        self._transfer_updates = [0, 0]
        self.consider.reset()
        super().reset()
        if hasattr(self, 'tyres'):
            self.tyres = TyreCalibration(self.cfg)

    # --------------------------------------------------------- estimates
    @property
    def rear_axle_distance(self) -> float:
        return self.cfg.wheelbase - self.estimate

    @property
    def height(self) -> float:
        """CG height h above ground, m (the prior ``cg_height`` until a_x has varied)."""
        return self.filter.x_floats[1] if self.filter.n == 2 else self.cfg.cg_height

    @property
    def height_stddev(self) -> float:
        """h's standard deviation, m: the prior's (``cg_height_stddev``) until h is
        estimated."""
        if self.filter.n == 2:
            return math.sqrt(self._variance(1))
        return self.cfg.cg_height_stddev

    @property
    def radius(self):
        """The rolling-radius calibrators (front, rear) of :attr:`tyres`."""
        return self.tyres.radius

    @property
    def stiffness(self):
        """The slip-stiffness scale calibrator of :attr:`tyres`."""
        return self.tyres.stiffness

    @property
    def friction(self):
        """The tyre-friction calibrator of :attr:`tyres`."""
        return self.tyres.friction

    @property
    def rolling_radius(self) -> tuple[float, float]:
        """Learned effective rolling radius (front, rear), m."""
        return self.radius[0].value, self.radius[1].value

    @property
    def stiffness_scale(self) -> float:
        """Learned common scale of ``slip_stiffness_front/rear``."""
        return self.stiffness.value

    @property
    def tyre_friction(self) -> float:
        """Learned peak friction of the tyre curve (inf: the linear tyre)."""
        return self.friction.friction

    def _on_params_changed(self, old):
        self.speed.set_params(self.cfg)
        if self._height_active and not self.cfg.cg_height_stddev > 0.0:
            self._height_active = False          # h fixed again at cg_height
            self._init_filter(self.filter.x[:1].copy(), self.filter.P[:1, :1].copy())
            self.consider.resize(1)
        self.consider.configure(self.cfg)
        self.tyres.configure(self.cfg)

    def _restart_time(self, keep_imu=False):
        super()._restart_time(keep_imu)
        if hasattr(self, 'tyres'):
            self.tyres.restart()
        self._withheld = 0.0
        self._gyro = None                    # [t, rate, angle]: the gyro's pitch
        self._pitch_rate = None
        if hasattr(self, 'speed'):
            self.speed.reset()

    def _needed_inputs(self):
        return ('wheel_torque', 'wheel_speed', 'velocity')

    # ------------------------------------------------------------ inputs
    def add_mass(self, t: float, m: float) -> bool:
        """The mass estimate, kg (from mass_node); zero, negative or non-finite is refused."""
        if not (math.isfinite(m) and m > 0.0):
            self._rejected['mass_invalid'] += 1
            return False
        self.mass = float(m)
        return True

    def add_mass_stddev(self, t: float, stddev: float) -> bool:
        """mass_node's ``mass/stddev``, kg, for a's and h's published variances
        (:meth:`_variance`); negative or non-finite is refused."""
        if not (math.isfinite(stddev) and stddev >= 0.0):
            self._rejected['mass_stddev_invalid'] += 1
            return False
        self.mass_stddev = float(stddev)
        return True

    def _use_velocity(self, t: float, v: float, jumped: bool) -> None:
        """Ground speed, fused with the accelerometer for the slips."""
        if jumped:
            self.speed.reset()
        self.speed.correct(t, v)

    # ------------------------------------------------------- the update
    def add_imu(self, t: float, a_x: float) -> Optional[Estimate]:
        """One IMU sample: the named steps of the class docstring. ``None`` until a mass."""
        if not (math.isfinite(a_x) and math.isfinite(t)):
            self._rejected['imu_non_finite'] += 1
            return self._emit(t, False, 'imu_non_finite') if self.mass else None
        a_x = self._observe(t, a_x)
        dt = self._check_time(t)
        if self.mass is None:
            return None
        if dt is None:
            return self._emit(t, False, 'time_restart')
        self.tyres.predict(dt)
        forces, why = self._predict_to(t, dt, self.cfg.cg_process_noise)
        if why:
            return self._emit(t, False, why)
        sample = self._axle_sample(t, forces)
        if sample is None:
            return self._emit(t, False, 'low_speed')
        transfer = self._transfer_accel(t, sample, forces)
        tyres = self.tyres
        turning = self.lateral.turning(t, sample.v)
        tyres.set_load_point(self.mass, self.estimate, self.height, transfer)
        sample = tyres.loaded_slips(sample)
        if not turning:
            tyres.learn_radius(sample)
            tyres.learn_compliance(self.mass, self.mass_stddev)
        why = self._gate(sample) or ('turning' if turning else None)
        if why:
            return self._emit(t, False, why, slip_front=sample.slip_f, slip_rear=sample.slip_r)
        tyres.learn_stiffness(t, sample, self.mass, self.speed.b + self._gyro_grade)
        tyre = tyres.tyre(sample)            # with what step 7 learned
        loads = tyres.invert_loads(sample, tyre)
        self._adaptive_R(sample, loads, tyre)
        u = self._model_inputs(transfer, sample)
        ok = self._safe_update(list(loads), u)
        if ok:
            self._carry_consider(loads, tyre, u, sample)
            self._count_transfer(transfer)
        return self._emit(t, ok, None if ok else 'filter_failure',
                          load_front=loads[0], load_rear=loads[1], slip_front=sample.slip_f,
                          slip_rear=sample.slip_r, speed=sample.v)

    def _observe(self, t: float, a_x: float) -> float:
        r"""Step 1: the road specific force; the speed observer advanced to ``t``.

        The spike check replaces up to ``spike_max_run`` IMU samples in a row
        by its prediction; when the next sample shows the run was a genuine
        step (an acceleration step of the drive), the speed the observer did
        not integrate, :math:`\sum_k (a_k^{raw} - a_k^{used})\,\Delta t_k`, is
        added to it. Without this every step of 3 m/s^2 held for 3 samples
        of 10 ms leaves the observer 0.09 m/s behind, a slip error of 0.006 at
        15 m/s (half a braking slip) that its ground-speed correction takes
        seconds to remove.
        """
        c = self.cfg
        pitch = self._gyro_pitch(t)
        if pitch is None:
            raw = a_x if not c.imu_pitch_gradient else models.road_specific_force(
                a_x, c.imu_pitch_gradient, c.gravity)
            a_x = self._road_specific_force(a_x)
            grade = 0.0
        else:                                # the gyro's angle holds grade and body pitch
            raw = a_x
            a_x = self._despike_imu_sample(a_x) if self._despike_imu else a_x
            grade = c.gravity * math.sin(pitch)
        last = self.speed._t
        self._gyro_grade = grade
        self.speed.propagate(t, a_x - grade)
        if self._despike_imu and self.speed.v is not None and last is not None:
            if raw != a_x:                   # replaced: keep what was withheld
                self._withheld += (raw - a_x) * max(t - last, 0.0)
            else:
                if self._spikes['imu'].changed[0]:
                    self.speed.v += self._withheld
                self._withheld = 0.0
        return a_x

    def _gyro_pitch(self, t: float) -> Optional[float]:
        r"""The IMU's pitch angle since the gyro's first sample (nose up, rad), or
        ``None`` without a gyro (an IMU message without its rate holds the angle).

        The accelerometer reads :math:`\dot v + g\sin(\theta + \varphi)`: the
        road's grade :math:`\theta` and the body's own pitch :math:`\varphi`
        (squat, dive, cargo settling at a stop). The gyro sees both turn:
        :math:`\psi = -\int\omega_y\,dt` (REP-103: :math:`\omega_y > 0` is nose
        down), so :math:`a_x - g\sin\psi` leaves the speed observer's offset
        only :math:`g\sin(\theta_0 + \varphi_0)` of the start, the
        accelerometer's bias and the gyro's bias integrated (slow: its random
        walk ``speed_observer_bias_drift`` follows them). Without a gyro the
        offset has to follow every grade change itself, per metre driven
        (``speed_observer_grade_drift``), and lags it. (The drift per metre is
        kept with the gyro too: the observer with it had the smaller actual
        speed error on the drive, README 'CG height'.)
        """
        pr, g = self._pitch_rate, self._gyro
        if pr is None or pr[0] != t:
            return None if g is None else g[2]    # a sample without its rate: hold
        rate = -self._body_pitch_rate(t)
        if g is None:
            self._gyro = [t, rate, 0.0]
            return 0.0
        dt = t - g[0]
        if dt > 0.0:
            g[2] += 0.5 * (rate + g[1]) * dt  # trapezoid
            g[0], g[1] = t, rate
        return g[2]

    def _omega_at(self, t: float) -> list:
        """Wheel speeds carried from their stamp to the IMU stamp ``t`` with dw/dt.

        A slip compares wheel speed with ground speed; both must be taken at
        the same instant. 7 ms between the two at 4 m/s^2 is 2.8 cm/s, a
        slip error of 0.002 at 15 m/s, a sixth of a braking slip.
        """
        lead = t - self.wheels.stamps['wheel_speed']
        (w0, w1, w2, w3), (d0, d1, d2, d3) = self._omega, self._wheel_accel()
        return [w0 + d0 * lead, w1 + d1 * lead, w2 + d2 * lead, w3 + d3 * lead]

    def _axle_sample(self, t: float, forces) -> Optional[AxleSample]:
        """Step 4: axle speeds at the IMU stamp, forces, slips; ``None`` below ``min_speed``."""
        v = self.speed.v
        v_min = self.cfg.min_speed
        if not v >= v_min:
            return None
        f_fl, f_fr, f_rl, f_rr = forces
        w_fl, w_fr, w_rl, w_rr = self._omega_at(t)
        speeds = self.lateral.wheel_ground_speeds(t, v, self.wheels.steering)
        if speeds is not None and min(speeds) > 0.0:
            # each wheel referred to the body's speed (Eq. 15.1): the same slip
            # against v as its own against its ground speed
            v_fl, v_fr, v_rl, v_rr = speeds
            w_fl, w_fr, w_rl, w_rr = (w_fl * v / v_fl, w_fr * v / v_fr,
                                      w_rl * v / v_rl, w_rr * v / v_rr)
        w_f, w_r = 0.5 * (w_fl + w_fr), 0.5 * (w_rl + w_rr)
        radius = self.tyres.radius
        s_f = models.slip_ratio(w_f, v, radius[0].used, v_min)
        s_r = models.slip_ratio(w_r, v, radius[1].used, v_min)
        return AxleSample(v, self.speed.speed_stddev, w_f, w_r, f_fl + f_fr, f_rl + f_rr,
                          s_f, s_r)

    def _transfer_accel(self, t: float, s: AxleSample, forces) -> float:
        r"""The load transfer's driver per unit mass: the ground force,
        :math:`(F_{xf} + F_{xr})/m - f_{roll}\,g`, along the body's x axis
        with the steering angle (Eq. 15.4: the front forces turned, the cornering
        drag taken off; :meth:`.LateralInputs.body_forces`).

        Moments about the contact patches: the axle loads move by
        :math:`h \sum F_{x,ground} / L`, the ground force being what the tyres
        push with (force from torque less the rolling resistance). It is
        :math:`m a_x` + drag of the road specific force :math:`a_x` (drag taken
        at CG height), and it is what the body does not change: a body-mounted
        accelerometer reads :math:`a_x (1 + g k)` of its squat and dive (h
        came out short by the fraction :math:`g k`, 2.6 % at 1.5 deg/g), plus
        its bias, the cargo's settling at a stop and 0.15 m/s^2 of noise.
        """
        c = self.cfg
        if self.wheels.steering is None:
            return (s.force_f + s.force_r) / self.mass - c.rolling_resistance * c.gravity
        front, rear, drag = self.lateral.body_forces(t, s.v, self.wheels.steering, forces,
                                                     1.0 - self.estimate / c.wheelbase)
        return (front + rear) / self.mass - drag - c.rolling_resistance * c.gravity

    def _gate(self, s: AxleSample) -> Optional[str]:
        """Step 6: the reason this sample carries no load information, or ``None``."""
        c = self.cfg
        lo, hi, f_min = c.min_slip, c.max_slip, c.min_axle_force
        for force, slip in ((s.force_f, s.slip_f), (s.force_r, s.slip_r)):
            if not abs(slip) >= lo:
                return 'small_slip'
            if abs(slip) > hi:
                return 'slip_beyond_linear_range'
            if abs(force) < f_min:
                return 'small_axle_force'
            if force * slip <= 0.0:
                return 'slip_force_sign_mismatch'
        return None

    def _adaptive_R(self, s: AxleSample, loads, tyre) -> None:
        """Step 9: the filter's R from the slip's precision (see the class docstring;
        ``tyre``: :meth:`.TyreCalibration.tyre`)."""
        sv = s.v_stddev / s.v
        var_f = var_r = sv * sv          # the radius error is a bias common to all samples
        d_f, d_r = self._slip_gains = self.tyres.load_slip_gains(s, loads, tyre)
        extra_f, extra_r = d_f * d_f * var_f, d_r * d_r * var_r
        # diagonal and > 0 by construction when finite: then taken unchecked
        self.filter.set_noise(R=self._R(extra_f, extra_r),
                              check=not math.isfinite(extra_f + extra_r))

    def _carry_consider(self, loads, tyre, u, sample: AxleSample) -> None:
        """Step 11: how much a and h follow the mass they are given, the stiffness
        scale, the tyre's load sensitivity and its radius's (Eq. S5, S6, S8, S11,
        :meth:`.ConsiderTerms.carry`), with this update's gain and H (inputs ``u``)."""
        K = getattr(self.filter, 'K_floats', None)     # the linear filter's (not the paper's)
        if K is None:
            return
        c = self.cfg
        H, _ = self.filter.h(np.array(u))
        self.consider.carry(K, H, loads, tyre, self.tyres, self.mass,
                            self.estimate, c, self._slip_gains, sample)

    def _variance(self, i: int, published: bool = True) -> float:
        r"""As the base's, plus (published) the consider terms' shares
        (:meth:`.ConsiderTerms.variance`, Eq. S5, S6, S8, S11; :math:`\sigma_m` the
        latest ``mass/stddev``, :math:`\sigma_\kappa` Eq. S13's)."""
        v = super()._variance(i, published)
        return v + self.consider.variance(i, self.mass, self.mass_stddev,
                                          self.tyres.compliance.stddev) if published else v

    # ------------------------------------------------------- diagnostics
    def _emit(self, t, updated, skipped, **extra):
        est = super()._emit(t, updated, skipped, **extra)
        est.extra['height'] = self.height
        return est

    def calibration_warnings(self) -> list[str]:
        """Learned tyre values outside their plausible band (then not used)."""
        return self.tyres.warnings()

    def diagnostics(self, now=None):
        level, msg, values = super().diagnostics(now)
        values['rear_axle_distance'] = f'{self.rear_axle_distance:.6g}'
        values['mass_used'] = f'{self.mass:.6g}' if self.mass else 'none'
        values['mass_stddev_used'] = 'none' if self.mass_stddev is None else f'{self.mass_stddev:.4g}'
        values.update(self.consider.diagnostic_values(self.tyres.compliance.stddev))
        values['height'] = f'{self.height:.6g}'
        values['height_stddev'] = f'{self.height_stddev:.6g}'
        values.update(self.tyres.diagnostic_values())
        warnings = self.calibration_warnings()
        if self.mass is None and level == 'OK':
            level, msg = 'WARN', 'no mass received yet'
        if warnings and level != 'ERROR':
            level = 'WARN'
            msg = '; '.join(warnings) if msg in ('converged', '') else msg + '; ' + '; '.join(warnings)
        return level, msg, values
