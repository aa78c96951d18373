r"""Biases an estimator takes as exact, in its published stddev (Eq. S5–S7; no ROS imports).

The CG estimator takes mass_node's mass and the slip-stiffness scale it has
learned so far as exact, and the mass estimator the body's pitch gain. The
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
    h]/\\partial\\ln m` (Eq. S5) and ``scale`` = T, the error of [a, h] the
    stiffness scale leaves (Eq. S6, m), one entry per CG state."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        """x = [a], nothing carried."""
        self.mass = [0.0]
        self.scale = [0.0]

    def resize(self, n: int) -> None:
        """The CG's state became n long: h's entries start at 0 (h from its prior,
        which holds neither bias) or are dropped (h fixed again)."""
        self.mass = (self.mass + [0.0] * n)[:n]
        self.scale = (self.scale + [0.0] * n)[:n]

    def carry(self, K, H, loads, tyre, stiffness, mass: float, a: float, cfg) -> None:
        """Both terms after one applied update (module docstring): the update's gain
        ``K`` (n x 2) and ``H`` (2 x n), the loads from slips, the tyre
        (:meth:`.TyreCalibration.tyre`), the stiffness-scale calibrator, the mass and a."""
        L, g, f_roll = cfg.wheelbase, cfg.gravity, cfg.rolling_resistance
        shares = _load_shares(loads, tyre, f_roll)
        dc = stiffness.mass_sensitivity / stiffness.used if stiffness.in_band else 0.0
        self.mass = carry(self.mass, K, H, [s * dc for s in shares],
                          (mass * g * (L - a) / L, mass * g * a / L))
        sigma = (stiffness.stddev / stiffness.used if stiffness.in_band
                 else cfg.stiffness_scale_stddev)
        self.scale = carry(self.scale, K, H, [s * sigma for s in shares], (0.0, 0.0))

    def variance(self, i: int, mass, mass_stddev) -> float:
        """What state i's published variance adds: :math:`(S_i\\,\\sigma_m/m)^2`
        (none without a ``mass/stddev``) and :math:`T_i^2`."""
        v = self.scale[i] ** 2
        if mass_stddev and mass:
            s = self.mass[i] * mass_stddev / mass
            v += s * s
        return v

    def diagnostic_values(self) -> dict:
        """The stiffness scale's shares T of a and h (m; h's 0 while h is fixed)."""
        T = self.scale + [0.0]
        return {'stiffness_share_a': f'{T[0]:.3g}', 'stiffness_share_h': f'{T[1]:.3g}'}
