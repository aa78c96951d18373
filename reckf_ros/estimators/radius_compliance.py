r"""The tyre's radius compliance, learned from a load change at a stop (Eq. S13; no ROS imports).

Each wheel's effective rolling radius shrinks with its load,
:math:`R_i = R_{0i}(1 - \kappa_R F_{zi}/2)` per axle load :math:`F_{zi}`
(``tyre_radius_compliance``, :func:`.models.loaded_radius_factor`). In a
straight line κ_R moves the loads from slips as a does (Eq. S11), so driving
alone does not tell it. A load put in or taken out at a stop does: free
rolling learns both radii again at the new static loads (Eq. S12), and the sum
of their relative changes is

.. math::
    y = \sum_i \ln\frac{R_i}{R_i^{stop}} = -\kappa_R\,\frac{\Delta W}{2},
    \qquad \Delta W = g\,(m - m^{stop}),

whatever the split of the change between the axles (which a, held back by the
very radius error, does not yet know). Its noise is each radius's own
variance, now and at the stop, the part of both radii a speed reference's
scale error leaves in common (``radius_speed_scale_stddev``
:math:`\sigma_c`, in each of the two learnings, twice in the sum), the
weight change's error and the share of each radius not yet learned again
(:math:`w_i`):

.. math::
    R_y = \sum_i \Big(\frac{P_i}{R_i^2} + \frac{P_i^{stop}}{(R_i^{stop})^2}
          + \big(w_i\,\bar\kappa\,\tfrac{\Delta W}{2}\big)^2\Big)
          + 8\,\sigma_c^2 + \big(\bar\kappa\,\tfrac{g\,\sigma_{\Delta m}}{2}\big)^2,
    \qquad \bar\kappa^2 = \hat\kappa^2 + P_\kappa,

with :math:`\sigma_{\Delta m} = \sqrt2\,\sigma_m` (mass_node's stddev now, for
the mass before the stop and after). A scalar Kalman update of the value
learned before the stop (:math:`\hat\kappa`, :math:`P_\kappa`; at first
the configured value and ``tyre_radius_compliance_stddev``) by y gives κ_R and
its variance. It is evaluated again from the same prior at each free-rolling
update once each radius's share from before the stop is below
``radius_compliance_relearned_share``: the radii's latest values hold all the
data has told of the new radius, so y is one measurement refined, not many. A
y beyond ``calibration_gate`` (chi-square, 1 dof) of its prediction is
refused (a radius change the load does not explain: a tyre's pressure or
temperature): κ_R stays, and the refusal is counted.

On ``drive --with tyre_radius`` (κ_R 1.6e-6, 250 kg over the rear axle) the
radii learned again alone give 1.61–1.74e-6 at the drive's end (seeds 1–4);
the update from the prior 0 ± 2e-6, 1.48–1.70 ± 0.47e-6 (seeds 1–5), and on
the default drive (κ_R 0) −0.16 … +0.10 ± 0.47e-6.
"""
from __future__ import annotations

import math

#: the sum of the two radii's changes holds a speed scale error of each
#: learning twice (both axles), and there are two learnings (before the stop
#: and after): 2 x 2^2 times sigma_c^2. It follows from the model, not a tunable.
COMMON_IN_SUM = 8.0


class RadiusCompliance:
    r"""κ_R and its variance (module docstring). ``value`` and ``stddev`` are what
    the tyre calibration uses (Eq. S11, S12); :meth:`stop` takes the radii at a
    release, :meth:`measure` the radii learned again."""

    def __init__(self, value: float, stddev: float, common_stddev: float, gate: float):
        self.value = float(value)
        self.variance = float(stddev) ** 2
        self.common_stddev = common_stddev
        self.gate = gate
        self.measurements = 0                # evaluations applied since the start
        self.refusals = 0                    # stops whose radius change was refused
        self._prior = None                   # (value, variance) before the pending stop's y
        self._stop = None                    # (radii, variances, mass) at that stop
        self._refused = False

    @property
    def stddev(self) -> float:
        return math.sqrt(self.variance)

    @property
    def pending(self) -> bool:
        """A stop's radii are kept for a measurement."""
        return self._stop is not None

    def stop(self, radii, variances, mass: float) -> None:
        """A release after a standstill: the radii and the mass there (before any
        load put in is known); what is known of κ_R so far is this stop's prior."""
        if not self.variance:
            return                           # taken as exact: nothing to learn
        self._prior = (self.value, self.variance)
        self._stop = (tuple(radii), tuple(variances), float(mass))
        self._refused = False

    def measure(self, radii, variances, unlearned, mass: float, mass_stddev,
                gravity: float) -> float:
        """y from the radii learned again (module docstring); returns how much the
        value moved (0 when refused or uninformative)."""
        if self._stop is None:
            return 0.0
        radii0, variances0, mass0 = self._stop
        value0, var0 = self._prior
        half_dW = 0.5 * gravity * (mass - mass0)
        if not half_dW:
            return 0.0
        y = sum(math.log(R / R0) for R, R0 in zip(radii, radii0))
        k2 = value0 * value0 + var0
        R_y = (sum(P / (R * R) + P0 / (R0 * R0)
                   for R, P, R0, P0 in zip(radii, variances, radii0, variances0))
               + sum(w * w for w in unlearned) * k2 * half_dW * half_dW
               + COMMON_IN_SUM * self.common_stddev ** 2)
        if mass_stddev:
            R_y += k2 * 0.5 * (gravity * mass_stddev) ** 2     # (sqrt2 sigma_m g / 2)^2
        H = -half_dW
        S = H * H * var0 + R_y
        innovation = y - H * value0
        if innovation * innovation > self.gate * S:
            if not self._refused:
                self._refused = True
                self.refusals += 1
            return self._set(value0, var0)
        self._refused = False
        K = var0 * H / S
        self.measurements += 1
        return self._set(value0 + K * innovation, (1.0 - K * H) * var0)

    def _set(self, value: float, variance: float) -> float:
        moved = value - self.value
        self.value, self.variance = value, variance
        return moved

    def diagnostic_values(self) -> dict:
        return {'tyre_radius_compliance_learned': f'{self.value:.4g}',
                'tyre_radius_compliance_learned_stddev': f'{self.stddev:.3g}',
                'tyre_radius_compliance_refusals': str(self.refusals)}
