r"""The tyre calibration the CG estimator learns online (no ROS imports).

:class:`TyreCalibration` holds the calibrators of :mod:`.tyre` (the rolling
radius per axle, the common slip-stiffness scale, the curve's peak friction)
and the two learning steps of :class:`~reckf_ros.estimators.cg.CGEstimator`
that feed them (steps 5 and 7 of its docstring): the rolling radius where an
axle rolls freely, and the stiffness scale or the friction from the sum of the
two axle loads, which must add up to the weight. It gives the CG estimator
the tyre to invert (:meth:`TyreCalibration.tyre`) and the slip variances the
learned radius adds; it reads its parameters from the CG estimator's config.
"""
from __future__ import annotations

import math

from .. import models, parameters
from .radius_compliance import RadiusCompliance
from .tyre import (RollingRadius, SlipStiffnessScale, TyreFriction, effective_slip,
                   effective_slip_derivative, free_slip)

#: the weight measured by the sum of the two axle loads carries the load noise of
#: both (``load_noise_stddev`` each, independent): its variance is this many times
#: theirs. It follows from the model (two axles), so it is not a tunable.
AXLES_IN_WEIGHT = 2.0

#: the parameters :class:`.RadiusCompliance` starts from: a live change of one
#: starts κ_R's learning again from them (the radii are kept).
COMPLIANCE_PARAMS = ('tyre_radius_compliance', 'tyre_radius_compliance_stddev',
                     'radius_speed_scale_stddev')


class TyreCalibration:
    """Rolling radius (front, rear), slip-stiffness scale and tyre friction, learned.

    ``cfg`` is the CG estimator's config (:func:`~reckf_ros.parameters.config_class`);
    :meth:`configure` takes a new one, and a change of a parameter the table
    flags :attr:`~reckf_ros.parameters.Rebuild.TYRE` starts the calibrators
    again from their priors.
    """

    def __init__(self, cfg):
        self.cfg = cfg
        self._since = None                   # (window, stamp) the slips entered it
        self.loads = (math.nan, math.nan)    # this sample's model loads (set_load_point)
        self.load_factors = (1.0, 1.0)
        self.load_logs = (0.0, 0.0)          # ln(F_z / mean), d ln(factor) / d beta
        self.radius_factors = (1.0, 1.0)     # loaded / static rolling radius per axle
        self.inversion_gains = (1.0, 1.0)
        self.static_loads = (math.nan, math.nan)   # this sample's static axle loads
        self._make_calibrators()

    def _make_calibrators(self) -> None:
        c = self.cfg
        R0 = c.wheel_radius
        self.radius = tuple(RollingRadius(R0, c.radius_prior_stddev, c.radius_process_noise,
                                          c.radius_band, c.calibration_gate)
                            for _ in range(2))
        self.stiffness = SlipStiffnessScale(c.stiffness_scale_stddev,
                                            c.stiffness_scale_process_noise,
                                            c.stiffness_scale_band, c.calibration_gate)
        self.friction = TyreFriction(c.tyre_friction, c.tyre_friction_stddev,
                                     c.tyre_friction_process_noise, c.tyre_friction_band,
                                     c.calibration_gate)
        self.calibrators = (*self.radius, self.stiffness, self.friction)
        self._make_compliance()
        self._carried_from = None            # static loads the radii were last carried at
        self._stop_loads = (0.0, 0.0)        # static loads at the last release (Eq. S12)
        self.unlearned = [0.0, 0.0]          # share of each radius from before it
        self._widened = [0.0, 0.0]           # radius variance added since it (Eq. S12)
        self._widen_by = 0.0                 # its sigma, fixed at the release
        self._radius_learned = False         # a free-rolling update since the last Eq. S13

    def _make_compliance(self) -> None:
        c = self.cfg
        self.compliance = RadiusCompliance(c.tyre_radius_compliance,
                                           c.tyre_radius_compliance_stddev,
                                           c.radius_speed_scale_stddev, c.calibration_gate)

    def configure(self, cfg) -> None:
        """New parameters; the calibrators start again only when a TYRE-flagged one changed
        (the steady-window clock is the time handling's, and kept)."""
        old, self.cfg = self.cfg, cfg
        if parameters.rebuilds(old, cfg) & parameters.TYRE:
            self._make_calibrators()
        elif any(getattr(old, k) != getattr(cfg, k) for k in COMPLIANCE_PARAMS):
            self._make_compliance()          # the value set is the new prior (Eq. S13)
            if self._widen_by:
                self._widen_by = self._widening_sigma()

    def restart(self) -> None:
        """A time restart: the slips' steady-window clock starts again."""
        self._since = None

    def predict(self, dt: float) -> None:
        """The calibrators' random walks over ``dt``."""
        for calibrator in self.calibrators:
            calibrator.predict(dt)

    # ----------------------------------------------------------- learning
    def set_load_point(self, mass: float, a: float, h: float, a_x: float) -> None:
        """This sample's model loads, Eq. (4-5) at the CG estimate (mass, a, h, load
        transfer driver a_x), and the load-sensitive tyre's stiffness factor on each
        axle there (:func:`models.load_sensitivity_factor`, ``tyre_load_sensitivity``)."""
        c = self.cfg
        self.loads = models.axle_loads(mass, a, a_x, c.wheelbase, h, c.gravity)
        beta = c.tyre_load_sensitivity
        mean = 0.5 * (self.loads[0] + self.loads[1])
        self.load_factors = tuple(models.load_sensitivity_factor(F, mean, beta)
                                  for F in self.loads)
        self.load_logs = tuple(math.log(F / mean) if F > 0.0 and mean > 0.0 else 0.0
                               for F in self.loads)
        kappa, sigma = self.compliance.value, self.compliance.stddev
        if kappa or sigma:
            self.static_loads = models.axle_loads(mass, a, 0.0, c.wheelbase, h, c.gravity)
        if self._widen_by:
            self._widen_radii(self._widen_by)
        if kappa:
            self._carry_radii(kappa)
            self.radius_factors = tuple(models.loaded_radius_factor(0.5 * (F - F0), kappa)
                                        for F, F0 in zip(self.loads, self.static_loads))
        else:                                # (also after a live change to 0)
            self.radius_factors = (1.0, 1.0)

    def release(self, mass: float, a: float) -> None:
        r"""Driving off after a standstill: a load may have changed, and each wheel's
        radius with it (Eq. S12, :meth:`_carry_radii`). The static axle loads at the
        stop, with the mass and a the estimators hold there, are where the radii
        are carried from as those estimates follow the new load; the radii there
        are what Eq. S13 compares the ones learned again with."""
        c = self.cfg
        self._stop_loads = self._carried_from = models.axle_loads(
            mass, a, 0.0, c.wheelbase, 0.0, c.gravity)
        self.unlearned = [1.0, 1.0]
        self._widened = [0.0, 0.0]
        self._widen_by = self._widening_sigma()
        if all(r.in_band for r in self.radius):
            self.compliance.stop([r.value for r in self.radius], [r.P for r in self.radius],
                                 mass)

    def learn_compliance(self, mass: float, mass_stddev) -> float:
        """Eq. S13 (:class:`.RadiusCompliance`) once free rolling has learned both
        radii again after a stop (each share from before it at most
        ``radius_compliance_relearned_share``), at each free-rolling update from
        then on; returns how much κ_R moved."""
        comp = self.compliance
        if not (self._radius_learned and comp.pending):
            return 0.0
        self._radius_learned = False
        if (max(self.unlearned) > self.cfg.radius_compliance_relearned_share
                or not all(r.in_band for r in self.radius)):
            return 0.0
        return comp.measure([r.value for r in self.radius], [r.P for r in self.radius],
                            self.unlearned, mass, mass_stddev, self.cfg.gravity)

    def _widening_sigma(self) -> float:
        r"""σ of :meth:`_widen_radii`, :math:`\sqrt{\sigma_\kappa^2 + \kappa_R^2}`."""
        return math.hypot(self.compliance.stddev, self.compliance.value)

    def _widen_radii(self, sigma: float) -> None:
        r"""Eq. S12's uncertainty: after a stop each radius's variance grows to hold
        what the compliance and the carry leave of the static load change,

        .. math::
            P_i \leftarrow P_i + \max\big(0,\ (\sigma R_i\,\tfrac12
            \max(|F_{0i} - F_{0i}^{stop}|, |\Delta W|))^2 - V_i\big),
            \qquad \sigma^2 = \sigma_\kappa^2 + \kappa_R^2

        (:math:`V_i` what was added since the stop, :math:`\sigma_\kappa` the
        compliance's stddev, Eq. S13). The carry (:meth:`_carry_radii`) reads
        the split of the change at a, which the radius error holds back, so even
        an exact κ_R carries the radius by up to :math:`\kappa_R R_i \Delta W/2`
        wrong: told 1.6e-6 exactly, ``drive --with tyre_radius`` ended h −6 …
        −15 cm with σ = σ_κ = 0 (seeds 1–5), −4.9 … +6.9 cm with κ_R in σ. So
        free rolling learns a radius a load change has moved at the pace its
        uncertainty asks for, not at the pace of a radius already learned. The weight's change :math:`\Delta W
        = \sum_i (F_{0i} - F_{0i}^{stop})` bounds each axle's: where the load
        sits is known only once a has converged again, and a is held back by
        the very radius error (the rear's radius too large reads the cargo
        over it as a smaller rear load). With the axle's own estimated change
        in place of the bound, ``drive --with tyre_radius`` told 0 ended a
        −7.1 / −11.7 cm, h −9.6 / −12.4 cm (seeds 1–2); with it, −6.2 / −7.6
        and −3.2 / −3.9 cm."""
        if self._carried_from is None:
            return
        weight = abs(sum(self.static_loads) - sum(self._stop_loads))
        for i, (radius, F, F_s) in enumerate(zip(self.radius, self.static_loads,
                                                  self._stop_loads)):
            target = (sigma * radius.used * 0.5 * max(abs(F - F_s), weight)) ** 2
            if target > self._widened[i]:
                radius.P = radius.P + (target - self._widened[i])
                self._widened[i] = target

    def _carry_radii(self, kappa: float) -> None:
        r"""Eq. S12: each learned radius follows its wheel's static load once the
        vehicle has stopped,

        .. math::
            R_i \leftarrow R_i\,\big(1 - \kappa_R\,w_i\,\tfrac12 (F_{0i} - F'_{0i})\big)

        :math:`F_{0i}` the axle's static load at this sample's estimates,
        :math:`F'_{0i}` the one the radius was last carried at (from the stop's,
        :meth:`release`), :math:`w_i` the share of the radius learned before the
        stop (1 at the release, times :math:`1 - KH` at each free-rolling update).
        Only that share is carried: the share learned since is the new load's
        already, and carrying all of it would feed a's own convergence back
        into the radii (a moves the static loads, the radii the loads from
        slips: on ``drive --with tyre_radius`` seeds 1–2, told the compliance
        exactly, carrying all of it ended a +8.0 / +7.2 cm, the share −0.6 /
        −1.3 cm, none −4.7 … −5.4 cm). Before the first stop the static load
        estimate moves only as the mass estimate converges, not the wheel's
        load, so the radius learned in free rolling is taken as the static
        load's (Eq. S11's reference); after a stop its change is a load put in
        or taken out, which free rolling learns again only slowly."""
        start = self._carried_from
        if start is None:
            return
        now = self.static_loads
        for radius, w, F0, F1 in zip(self.radius, self.unlearned, start, now):
            if F1 != F0 and w and radius.in_band:
                radius.value = radius.value * models.loaded_radius_factor(
                    0.5 * w * (F1 - F0), kappa)
        self._carried_from = now

    @property
    def unlearned_load_change(self) -> tuple[float, float]:
        r"""Each wheel's static load change since the last stop that free rolling has
        not yet learned its radius at: :math:`w_i\,\tfrac12 (F_{0i} - F_{0i}^{stop})`
        (the consider term's, Eq. S11; 0 before the first stop)."""
        return tuple(w * 0.5 * (F - F_s) if w else 0.0
                     for w, F, F_s in zip(self.unlearned, self.static_loads, self._stop_loads))

    @property
    def unlearned_weight_change(self) -> tuple[tuple[float, float], tuple[float, float]]:
        r"""The static change not yet learned if the weight's whole change sat on the
        front axle, and if on the rear: :math:`(w_f\,\Delta W/2, 0)`, :math:`(0,
        w_r\,\Delta W/2)` (Eq. S11's bounds while a has not found where it sits)."""
        if not any(self.unlearned):
            return (0.0, 0.0), (0.0, 0.0)
        half = 0.5 * (sum(self.static_loads) - sum(self._stop_loads))
        return (self.unlearned[0] * half, 0.0), (0.0, self.unlearned[1] * half)

    def loaded_slips(self, s):
        """``s`` with each axle's slip taken with its radius at the model's load
        (``tyre_radius_compliance``): the learned radius is taken as the static
        load's (the free rolling it is learned in is near it), so a static load
        that changes at a stop (cargo) has the radius learned again."""
        if not self.compliance.value:
            return s
        (k_f, k_r), v_min = self.radius_factors, self.cfg.min_speed
        return s._replace(
            slip_f=models.slip_ratio(s.omega_f, s.v, k_f * self.radius[0].used, v_min),
            slip_r=models.slip_ratio(s.omega_r, s.v, k_r * self.radius[1].used, v_min))

    def learn_radius(self, s) -> None:
        """Step 5: where an axle rolls freely, learn its effective rolling radius.

        Free rolling: speed at least ``radius_min_speed`` and the axle's slip
        force (force from torque less the rolling resistance) at most
        ``radius_max_force_ratio`` of its load, the model's load
        (:meth:`set_load_point`). The slip there, predicted from that force
        (:func:`~.tyre.free_slip`), is not zero.
        """
        c = self.cfg
        if not s.v >= c.radius_min_speed:
            return
        f_roll, max_ratio = c.rolling_resistance, c.radius_max_force_ratio
        (k_f, k_r), loads, (r_f, r_r) = self.load_factors, self.loads, self.radius_factors
        for radius, force, omega, load, C in (
                (self.radius[0], s.force_f, r_f * s.omega_f, loads[0],
                 k_f * c.slip_stiffness_front),
                (self.radius[1], s.force_r, r_r * s.omega_r, loads[1],
                 k_r * c.slip_stiffness_rear)):
            if not load > 0.0:
                continue
            ratio = force / load - f_roll
            if abs(ratio) > max_ratio:
                continue
            slip = free_slip(ratio, self.stiffness.used * C)
            # the predicted free-rolling slip is uncertain by a fraction of itself
            # (stiffness, rolling resistance): in speed, v * that * |slip|
            prior = radius.P
            if (radius.update(s.v, omega, slip, c.speed_noise_stddev ** 2
                              + (c.free_slip_uncertainty * slip * s.v) ** 2)
                    and prior > 0.0):
                i = 0 if radius is self.radius[0] else 1
                self.unlearned[i] *= radius.P / prior      # the prior's share, (1 - K H)
                self._radius_learned = True

    def load_slip_gains(self, s, loads, tyre) -> tuple[float, float]:
        r""":math:`d_i = -\partial z_i/\partial s_i = z_i\,C_i\,s_e'(s_i) / (C_i s_{e,i} +
        f_{roll})` (signed: negative in braking), times the inversion's gain on a
        load-sensitive tyre: how much each axle's load from slips
        (:meth:`invert_loads`) moves per unit of its slip (``tyre``: :meth:`tyre`)."""
        f_roll = self.cfg.rolling_resistance
        C_f, C_r, u, e_f, e_r = tyre
        d_f = loads[0] * C_f / (C_f * e_f + f_roll)
        d_r = loads[1] * C_r / (C_r * e_r + f_roll)
        if u:                            # (ds_e/ds = 1 for the linear tyre)
            d_f *= effective_slip_derivative(s.slip_f, C_f, u)
            d_r *= effective_slip_derivative(s.slip_r, C_r, u)
        if self.cfg.tyre_load_sensitivity:
            d_f, d_r = d_f * self.inversion_gains[0], d_r * self.inversion_gains[1]
        return d_f, d_r

    def radius_loop_gains(self, s, slip_gains) -> tuple[float, float]:
        r""":math:`G_i = \tfrac12\kappa_R\,d_i (1 + s_i)/k_i` of Eq. S14
        (:func:`.models.radius_feedback_model`): how much each load from slips moves
        with the model's load transfer through the loaded radius, per newton of
        the model's (``slip_gains`` :math:`d_i`, :meth:`load_slip_gains`)."""
        kappa = self.compliance.value
        if not kappa:
            return 0.0, 0.0
        return tuple(0.5 * kappa * d * (1.0 + slip) / k for d, slip, k
                     in zip(slip_gains, (s.slip_f, s.slip_r), self.radius_factors))

    def slip_variances(self, s) -> tuple[float, float]:
        """Variance of each axle's slip: ground speed and learned radius."""
        sv = s.v_stddev / s.v
        return tuple(sv * sv + (r.stddev / r.used) ** 2 if r.in_band else sv * sv
                     for r in self.radius)

    def learn_stiffness(self, t: float, s, mass: float, offset: float) -> None:
        """Step 7: the tyre from the sum of the two loads: the common slip-stiffness
        scale where both slips are in the linear window, the curve's bend
        (:class:`~.tyre.TyreFriction`) where one leaves it. ``offset`` is
        :math:`g\\sin\\theta` (+ the accelerometer's offset) of the speed observer
        and the gyro: the weight is :math:`m g\\cos\\theta`."""
        c = self.cfg
        # Jensen: E[1/(C s)] > 1/(C E[s]); only precise slips (the radius error is
        # a bias, not noise: it is in R, via the slip variances)
        lim = c.stiffness_max_slip_error * s.v / s.v_stddev
        if not (abs(s.slip_f) * lim >= 1.0 and abs(s.slip_r) * lim >= 1.0):
            self._since = None
            return
        hi = c.stiffness_max_slip        # above: the tyre's secant leaves its slope
        window = 'linear' if abs(s.slip_f) <= hi and abs(s.slip_r) <= hi else 'bend'
        if self._since is None or self._since[0] != window:
            self._since = (window, t)
        if t - self._since[1] < c.stiffness_min_steady:
            return                       # a pedal ramp passes through the window
        g = c.gravity
        cos_theta = math.sqrt(max(0.0, 1.0 - (offset / g) ** 2))
        weight, forces = mass * g * cos_theta, (s.force_f, s.force_r)
        f_roll, slip_vars = c.rolling_resistance, self.slip_variances(s)
        weight_var = AXLES_IN_WEIGHT * c.load_noise_stddev ** 2
        C_f, C_r, _, e_f, e_r = self.tyre(s)
        if window == 'linear':
            k_f, k_r = self.load_factors
            self.stiffness.update(weight, forces, (e_f, e_r),
                                  (k_f * c.slip_stiffness_front, k_r * c.slip_stiffness_rear),
                                  f_roll, slip_vars, weight_var)
        else:
            self.friction.update(weight, forces, (s.slip_f, s.slip_r), (C_f, C_r),
                                 f_roll, slip_vars, weight_var)

    def tyre(self, s) -> tuple[float, float, float, float, float]:
        r"""The tyre with the learned calibration, for this sample:
        :math:`(c k_f C_{xf}, c k_r C_{xr}, u, s_{e,f}, s_{e,r})`, the axles'
        stiffnesses (k: the load factors of :meth:`set_load_point`), the curve's
        bend :math:`u = 1/\mu^2` and the effective slips, the slips of the linear
        tyre that give the curved tyre's forces (:func:`~.tyre.effective_slip`;
        u = 0: the slips themselves)."""
        c, u = self.stiffness.used, self.friction.used
        k_f, k_r = self.load_factors
        C_f, C_r = c * k_f * self.cfg.slip_stiffness_front, c * k_r * self.cfg.slip_stiffness_rear
        if not u:
            return C_f, C_r, u, s.slip_f, s.slip_r
        return C_f, C_r, u, effective_slip(s.slip_f, C_f, u), effective_slip(s.slip_r, C_r, u)

    def invert_loads(self, s, tyre) -> tuple[float, float]:
        r"""Step 8: Eq. (6) inverted per axle, with the rolling resistance (``tyre``:
        :meth:`tyre`).

        With a load-sensitive tyre the stiffness is taken at the model's load
        :math:`\hat F_z` (:meth:`set_load_point`), not at the load being
        measured: the inverted load :math:`\tilde F_z` then moves
        :math:`1 + \beta w` times as far from :math:`\hat F_z` as the true one,
        :math:`w = \frac{C s_e}{C s_e + f_{roll}} \frac{1 - q}{1 + q}`,
        :math:`q = u (C s)^2 / 4` (the force's elasticity in the stiffness). The
        load returned is :math:`\hat F_z + (\tilde F_z - \hat F_z)/(1 + \beta w)`,
        exact to first order; its gain :math:`1/(1 + \beta w)` is kept in
        ``inversion_gains`` for the slip noise's share of R.
        """
        f_roll, beta = self.cfg.rolling_resistance, self.cfg.tyre_load_sensitivity
        C_f, C_r, u, e_f, e_r = tyre
        loads = (models.normal_load_from_slip(s.force_f, e_f, C_f, f_roll),
                 models.normal_load_from_slip(s.force_r, e_r, C_r, f_roll))
        if not beta:
            return loads
        out, gains = [], []
        for load, model, C, slip, e in zip(loads, self.loads, (C_f, C_r),
                                           (s.slip_f, s.slip_r), (e_f, e_r)):
            q = 0.25 * u * (C * slip) ** 2
            w = C * e / (C * e + f_roll) * (1.0 - q) / (1.0 + q)
            gain = 1.0 / (1.0 + beta * w)
            gains.append(gain)
            out.append(model + gain * (load - model))
        self.inversion_gains = tuple(gains)
        return tuple(out)

    # -------------------------------------------------------- diagnostics
    def warnings(self) -> list[str]:
        """Learned tyre values outside their plausible band (then not used)."""
        out = []
        for name, r in zip(('front', 'rear'), self.radius):
            if not r.in_band:
                out.append(f'learned {name} rolling radius {r.value:.4f} m is outside '
                           f'+-{100 * r.band:g} % of wheel_radius; wheel_radius used')
        st = self.stiffness
        if not st.in_band:
            out.append(f'learned slip-stiffness scale {st.value:.3f} is outside '
                       f'[1/{st.band:g}, {st.band:g}]; configured stiffnesses used')
        fr = self.friction
        if not fr.in_band:
            out.append(f'learned tyre friction {fr.friction:.3f} is outside '
                       f'[1/{fr.band:g}, {fr.band:g}] x tyre_friction; tyre_friction used')
        return out

    def diagnostic_values(self) -> dict:
        """The calibration's key/values for /diagnostics."""
        values = {}
        for name, r in zip(('front', 'rear'), self.radius):
            values[f'rolling_radius_{name}'] = f'{r.value:.6g}'
            values[f'rolling_radius_{name}_stddev'] = f'{r.stddev:.3g}'
            values[f'rolling_radius_{name}_updates'] = str(r.updates)
        values['stiffness_scale'] = f'{self.stiffness.value:.6g}'
        values['stiffness_scale_stddev'] = f'{self.stiffness.stddev:.3g}'
        values['stiffness_scale_updates'] = str(self.stiffness.updates)
        values['tyre_friction'] = f'{self.friction.friction:.6g}'
        values['tyre_friction_stddev'] = f'{self.friction.friction_stddev:.3g}'
        values['tyre_friction_updates'] = str(self.friction.updates)
        values['calibration_rejections'] = str(sum(c.rejections for c in self.calibrators))
        values.update(self.compliance.diagnostic_values())
        return values
