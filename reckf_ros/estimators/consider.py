r"""Biases an estimator takes as exact, in its published stddev (Eq. S5–S8, S11; no ROS imports).

The CG estimator takes mass_node's mass, the slip-stiffness scale it has
learned so far and the tyre's configured load sensitivity and radius
compliance as exact, and the mass estimator the body's pitch gain. The
error of each is a bias, a Schmidt consider parameter: it moves every update
the same way, so no measurement noise R could average it away. How much the
state follows each is carried through every applied measurement update with
that update's own gain K and H (:func:`carry`; a random walk's predict leaves
it):

.. math::
    S \leftarrow S + K\,(d - H S), \qquad
    d = \frac{\partial z}{\partial p} - \frac{\partial h}{\partial p}

for the CG with z the loads from slips, :math:`z_i = F_i / (c C_i s_{e,i} +
f_{roll})`, and h the model's loads (Eq. 4-5).

**The mass, Eq. S5** (:math:`p = \mu = \ln m`).

- The model's loads move by their static part,
  :math:`\partial h/\partial\mu = m g\,[b, a]/L`: the load transfer
  :math:`h \sum F_x / L` does not hold m.
- The loads from slips move as the stiffness scale c follows the weight it
  is fitted to: :math:`\partial z_i/\partial\mu = -z_i\,\frac{c C_i
  s_{e,i}}{c C_i s_{e,i} + f_{roll}}\,\frac{1}{c}\frac{dc}{d\mu}`, with
  :math:`dc/d\mu` carried by the scale's own updates
  (:attr:`.SlipStiffnessScale.mass_sensitivity`); 0 while c is out of its
  band (the configured stiffnesses are used then).
- Left out: the friction's and the rolling radius's own dependence on the mass.

The published variances add :math:`(S_i\,\sigma_m/m)^2`, with :math:`\sigma_m`
mass_node's ``mass/stddev``. On the tests' synthetic mixed drive S matches the
finite difference of two runs given the mass 1 % off either way (h +0.52 m per
unit of :math:`\mu`); on ``noisy_imu`` (mass −5 %) a's S = −0.35 m against
−0.34 m.

**The stiffness scale, Eq. S6** (:math:`p = \ln c`). The loads from slips move
as :math:`\partial z_i/\partial\ln c = -z_i\,\frac{c C_i s_{e,i}}{c C_i s_{e,i}
+ f_{roll}}` (the bend's own share through :math:`s_{e,i}` left out); the model's
loads do not hold c. Unlike the mass's, the scale's uncertainty changes by
orders of magnitude within a run: ``stiffness_scale_stddev`` (0.3) until the
first steady braking or driving in the linear window, 1–2 % after. So what is
carried is not the unit sensitivity but the error itself,
:math:`T \leftarrow T + K\,(\sigma_{\ln c}\,\partial z/\partial\ln c - H T)`:
each update's share of [a, h] taken with the scale's stddev at that update,
and the shares of all updates taken as fully correlated (one tyre's error,
shrinking as it is learned). That is exact for a scale that is not learned
and an upper bound for one that is. The published variances add
:math:`T_i^2`. With the scale out of its band, :math:`\sigma_{\ln c}` is the
prior ``stiffness_scale_stddev``: the configured stiffnesses are used then,
no better known than before the learning. On the acceleration fixture (the
scale never learned in its 12 s) a's T / 0.3 is +0.52 m per unit of ln c,
against +0.50 m from runs told the stiffness 22.4 and 35 instead of 28.

**The tyre's load sensitivity, Eq. S8** (:math:`p = \beta`,
``tyre_load_sensitivity``, configured and never learned: the data confound it
with a and h). Each axle's stiffness carries the factor
:math:`(\hat F_{zi}/\bar F_z)^\beta` (:meth:`.TyreCalibration.set_load_point`),
so the loads from slips move as
:math:`\partial z_i/\partial\beta = g_i\,\ln(\hat F_{zi}/\bar F_z)\,
\partial z_i/\partial\ln c`, :math:`g_i` the inversion's gain
(:meth:`.TyreCalibration.invert_loads`). Carried like the scale's, with the
constant :math:`\sigma_\beta` = ``tyre_load_sensitivity_stddev``:
:math:`T_\beta \leftarrow T_\beta + K\,(\sigma_\beta\,\partial z/\partial\beta
- H T_\beta)`, the published variances adding :math:`T_{\beta,i}^2`. On the
drive's car (65 % of the weight on the front axle) β 0.1 off moves the final a
by 1.1–1.5 cm and h by 4.2–4.5 cm.

**The tyre's radius compliance, Eq. S11** (:math:`p = \kappa_R`,
``tyre_radius_compliance``, configured, learned only from a load change at a
stop, Eq. S13). Each wheel's effective rolling radius is taken as
:math:`R_i (1 - \kappa_R \Delta F_{zi})`, :math:`\Delta F_{zi}` its load above
the static one (half the axle's transfer, :func:`.models.loaded_radius_factor`),
so a slip moves by
:math:`\partial s_i/\partial\kappa_R = -(1 + s_i)\,\Delta F_{zi}` and the load
from slips by :math:`\partial z_i/\partial\kappa_R = d_i\,(1 + s_i)\,\Delta
F_{zi}`, :math:`d_i = -\partial z_i/\partial s_i`
(:meth:`.TyreCalibration.load_slip_gains`). In a straight line the error it
leaves is a constant fraction of each axle's load (:math:`\Delta F_{zi}` and
the slip force grow together with the acceleration, in braking as in
driving), so the data cannot tell it from a.
After a stop a load change moves each wheel's static load and its radius
(:meth:`.TyreCalibration.release`, Eq. S12), until free rolling learns the
radius again: :math:`\Delta F_{zi}` then adds the static change the radius
has not yet been learned at (:attr:`.TyreCalibration.unlearned_load_change`).
Where that change sits is read at a, which the very radius error holds back:
the share is also carried with all of the weight's change on the front and
all on the rear (:attr:`.TyreCalibration.unlearned_weight_change`), and the
band takes the largest of the three. Unlike the others its stddev
:math:`\sigma_\kappa` changes only where a load change at a stop tells κ_R
(:class:`.RadiusCompliance`, Eq. S13; ``tyre_radius_compliance_stddev``
before), and then for every update made before as well: what is carried is
the unit sensitivity :math:`S_\kappa \leftarrow S_\kappa + K(\partial
z/\partial\kappa_R - H S_\kappa)`, the published variances adding
:math:`(S_{\kappa,i}\,\sigma_\kappa)^2` with the current
:math:`\sigma_\kappa`. A κ_R learned anew does not move the state (the
Schmidt correction :math:`S_\kappa\,\Delta\kappa_R` was not measured
against leaving it; the data after the stop pull a and h along).

**The pitch gain, Eq. S7** (the mass estimator, x = [μ, d], z = f − κ p; see
:class:`.MassEstimator`). The body's pitch gain κ comes from the gyro's bank
or the ground speed with a variance that shrinks as it is learned, and its
error shifts every update's measurement by :math:`\delta\kappa\,p` alike.
Its variance already enters R (:math:`p^2\sigma_\kappa^2`, which weighs a
pitched sample less); as a bias it is carried like the scale's,
:math:`T \leftarrow T + K\,(\sigma_\kappa p - H T)`, and the published
variance of μ adds :math:`T_\mu^2`.
"""
from __future__ import annotations


def carry(S, K, H, dz, dh) -> list:
    """:math:`S + K (d - H S)`, :math:`d = dz - dh`: ``S`` (n,), ``K`` (n x m),
    ``H`` (m x n), ``dz`` and ``dh`` (m,)."""
    d = [dz_i - dh_i - sum(Hij * Sj for Hij, Sj in zip(Hi, S))
         for dz_i, dh_i, Hi in zip(dz, dh, H)]
    return [Sj + sum(Kji * di for Kji, di in zip(Kj, d)) for Sj, Kj in zip(S, K)]


def _load_shares(loads, tyre, f_roll: float) -> list:
    """:math:`-z_i\\,c C_i s_{e,i} / (c C_i s_{e,i} + f_{roll})`: each load from
    slips per unit of ln c (the module docstring)."""
    C_f, C_r, _, e_f, e_r = tyre
    return [-load * C * e / (C * e + f_roll) for load, C, e in zip(loads, (C_f, C_r), (e_f, e_r))]


class ConsiderTerms:
    """The CG's consider terms (module docstring): ``mass`` = :math:`\\partial[a,
    h]/\\partial\\ln m` (Eq. S5), ``scale`` = T, the error of [a, h] the
    stiffness scale leaves (Eq. S6, m), ``tyre_load`` = :math:`T_\\beta`, the
    error the tyre's load sensitivity leaves (Eq. S8, m), and ``radius`` =
    :math:`S_\\kappa = \\partial[a, h]/\\partial\\kappa_R`, how they follow its
    radius compliance (Eq. S11, m N), one entry per CG state."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        """x = [a], nothing carried."""
        self.mass = [0.0]
        self.scale = [0.0]
        self.tyre_load = [0.0]
        self.radius_splits = [[0.0], [0.0], [0.0]]

    def resize(self, n: int) -> None:
        """The CG's state became n long: h's entries start at 0 (h from its prior,
        which holds none of the biases) or are dropped (h fixed again)."""
        self.mass = (self.mass + [0.0] * n)[:n]
        self.scale = (self.scale + [0.0] * n)[:n]
        self.tyre_load = (self.tyre_load + [0.0] * n)[:n]
        self.radius_splits = [(T + [0.0] * n)[:n] for T in self.radius_splits]

    def configure(self, cfg) -> None:
        """A live parameter change: a stddev set to 0 takes its parameter as exact,
        so its share is dropped at once (not left at what was carried)."""
        n = len(self.scale)
        if not cfg.tyre_load_sensitivity_stddev:
            self.tyre_load = [0.0] * n
        if not cfg.tyre_radius_compliance_stddev:
            self.radius_splits = [[0.0] * n for _ in range(3)]

    def carry(self, K, H, loads, tyre, tyres, mass: float, a: float, cfg,
              slip_gains=(0.0, 0.0), sample=None) -> None:
        """The terms after one applied update (module docstring): the update's gain
        ``K`` (n x 2) and ``H`` (2 x n), the loads from slips, the tyre
        (:meth:`.TyreCalibration.tyre`), the calibration (:class:`.TyreCalibration`),
        the mass, a, each load's :math:`|\\partial z_i/\\partial s_i|` and the
        axle sample (its slips)."""
        L, g, f_roll = cfg.wheelbase, cfg.gravity, cfg.rolling_resistance
        stiffness = tyres.stiffness
        shares = _load_shares(loads, tyre, f_roll)
        dc = stiffness.mass_sensitivity / stiffness.used if stiffness.in_band else 0.0
        self.mass = carry(self.mass, K, H, [s * dc for s in shares],
                          (mass * g * (L - a) / L, mass * g * a / L))
        sigma = (stiffness.stddev / stiffness.used if stiffness.in_band
                 else cfg.stiffness_scale_stddev)
        self.scale = carry(self.scale, K, H, [s * sigma for s in shares], (0.0, 0.0))
        sigma = cfg.tyre_load_sensitivity_stddev
        if sigma:
            gains = tyres.inversion_gains if cfg.tyre_load_sensitivity else (1.0, 1.0)
            self.tyre_load = carry(self.tyre_load, K, H,
                                   [s * k * l * sigma for s, k, l
                                    in zip(shares, gains, tyres.load_logs)], (0.0, 0.0))
        if tyres.compliance.stddev and sample is not None:
            slips = (sample.slip_f, sample.slip_r)
            base = [d * (1.0 + s) for d, s in zip(slip_gains, slips)]
            moved = [0.5 * (F - F0) for F, F0 in zip(tyres.loads, tyres.static_loads)]
            if any(tyres.unlearned):
                splits = (tyres.unlearned_load_change, *tyres.unlearned_weight_change)
                self.radius_splits = [
                    carry(T, K, H, [b * (m + dF) for b, m, dF in zip(base, moved, split)],
                          (0.0, 0.0))
                    for T, split in zip(self.radius_splits, splits)]
            else:                            # no stop yet: the three splits are one
                T = carry(self.radius_splits[0], K, H, [b * m for b, m in zip(base, moved)],
                          (0.0, 0.0))
                self.radius_splits = [T, T, T]

    @property
    def radius(self) -> list:
        """:math:`T_\\kappa` per state: of the three splits (module docstring) the
        one farthest from 0, which the band takes."""
        return [max(values, key=abs) for values in zip(*self.radius_splits)]

    def variance(self, i: int, mass, mass_stddev, radius_stddev: float) -> float:
        """What state i's published variance adds: :math:`(S_i\\,\\sigma_m/m)^2`
        (none without a ``mass/stddev``), :math:`T_i^2`, :math:`T_{\\beta,i}^2` and
        :math:`(S_{\\kappa,i}\\,\\sigma_\\kappa)^2`, the largest of its three splits
        (``radius_stddev`` :math:`\\sigma_\\kappa`)."""
        r = max(abs(T[i]) for T in self.radius_splits) * radius_stddev
        v = self.scale[i] ** 2 + self.tyre_load[i] ** 2 + r * r
        if mass_stddev and mass:
            s = self.mass[i] * mass_stddev / mass
            v += s * s
        return v

    def diagnostic_values(self, radius_stddev: float) -> dict:
        """The stiffness scale's, the tyre load sensitivity's and the radius
        compliance's shares of a and h (m; h's 0 while h is fixed)."""
        T, B = self.scale + [0.0], self.tyre_load + [0.0]
        R = [S * radius_stddev for S in self.radius] + [0.0]
        return {'stiffness_share_a': f'{T[0]:.3g}', 'stiffness_share_h': f'{T[1]:.3g}',
                'tyre_load_share_a': f'{B[0]:.3g}', 'tyre_load_share_h': f'{B[1]:.3g}',
                'radius_compliance_share_a': f'{R[0]:.3g}',
                'radius_compliance_share_h': f'{R[1]:.3g}'}
