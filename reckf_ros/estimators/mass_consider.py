r"""The mass's uncertainty in the CG's published stddev (Eq. S5; no ROS imports).

The CG estimator takes mass_node's mass as exact. Its error is a bias for the
CG: a Schmidt consider parameter :math:`\mu = \ln m`. The sensitivity
:math:`S = \partial[a, h]/\partial\mu` is carried through each measurement
update with that update's own gain K and H (a random walk's predict leaves it):

.. math::
    S \leftarrow S + K\,(d - H S), \qquad
    d = \frac{\partial z}{\partial\mu} - \frac{\partial h}{\partial\mu}

- The model's loads (Eq. 4-5) move by their static part,
  :math:`\partial h/\partial\mu = m g\,[b, a]/L`: the load transfer
  :math:`h \sum F_x / L` does not hold m.
- The loads from slips, :math:`z_i = F_i / (c C_i s_{e,i} + f_{roll})`, move
  as the stiffness scale c follows the weight it is fitted to:
  :math:`\partial z_i/\partial\mu = -z_i\,\frac{c C_i s_{e,i}}{c C_i s_{e,i}
  + f_{roll}}\,\frac{1}{c}\frac{dc}{d\mu}`, with :math:`dc/d\mu` carried by
  the scale's own updates (:attr:`.SlipStiffnessScale.mass_sensitivity`); 0
  while c is out of its band (the configured stiffnesses are used then).
- Left out: the friction's and the rolling radius's own dependence on the mass.

The published variances of a and h add :math:`(S_i\,\sigma_m/m)^2`, with
:math:`\sigma_m` mass_node's ``mass/stddev``. On the tests' synthetic mixed
drive S matches the finite difference of two runs given the mass 1 % off either
way (h +0.52 m per unit of :math:`\mu`); on ``noisy_imu`` (mass −5 %) a's
S = −0.35 m against −0.34 m.
"""
from __future__ import annotations


def carry(S, K, H, loads, tyre, scale, mass: float, a: float, cfg) -> list:
    """The sensitivity after one applied update (module docstring): ``S`` (n,), the
    gain ``K`` (n x 2) and ``H`` (2 x n) of the update, the loads from slips, the tyre
    (:meth:`.TyreCalibration.tyre`), the stiffness-scale calibrator, the mass and a."""
    L, g, f_roll = cfg.wheelbase, cfg.gravity, cfg.rolling_resistance
    C_f, C_r, _, e_f, e_r = tyre
    dc = scale.mass_sensitivity / scale.used if scale.in_band else 0.0
    dz = [-load * C * e / (C * e + f_roll) * dc
          for load, C, e in zip(loads, (C_f, C_r), (e_f, e_r))]
    dh = (mass * g * (L - a) / L, mass * g * a / L)
    d = [dz_i - dh_i - sum(Hij * Sj for Hij, Sj in zip(Hi, S))
         for dz_i, dh_i, Hi in zip(dz, dh, H)]
    return [Sj + sum(Kji * di for Kji, di in zip(Kj, d)) for Sj, Kj in zip(S, K)]
