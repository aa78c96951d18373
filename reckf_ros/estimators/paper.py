r"""The paper's filters as printed, on the production signal chain (``evaluate --paper``).

Zhang, Yin, Wu (Sensors 2022) estimate the mass with x = [m], z = [a_x]
and the CG with x = [a], z = [F_zf, F_zr], both by the RECKF (or the CKF)
of Sec. 3.1: the embedded rule with :math:`\rho`, the SVD square root and
Eq. (27) as printed, :math:`-r^{-2} I` with no cap. The production
estimators (:mod:`.mass`, :mod:`.cg`) reparametrise both filters so that h
is linear in the state, and there neither the rule nor the square root runs
(``cubature_rho`` cannot act). These two classes keep the paper's model:

* :class:`PaperMassEstimator`: a random walk :math:`m_{k+1} = m_k + w`,

  .. math:: a_x = \frac{F_{xf} + F_{xr} - \tfrac12 C_D \rho A v_x^2}{m} - g f_{roll}

  (Eq. 3 corrected, :func:`~reckf_ros.models.longitudinal_acceleration`;
  nonlinear in m, so the cubature points and ``cubature_rho`` matter), run
  by :class:`~reckf_ros.filters.CKF` or :class:`~reckf_ros.filters.RECKF`
  with r = ``robust_bound`` in kg (:data:`PAPER_ROBUST_BOUND_KG` when that
  is .inf, the production default that would switch Eq. 27 off).
* :class:`PaperCGEstimator`: :math:`a_{k+1} = a_k + w`, z the axle loads of
  Eq. (4)-(5) corrected, :func:`~reckf_ros.models.axle_loads`, with h fixed
  at ``cg_height`` (the paper's h is a known parameter) and the mass of the
  paper-mode mass filter (the dual scheme); r = ``cg_robust_bound``.

Everything else is the production estimators' own code, inherited: the tyre
forces of Eq. (1)-(2), the wheel acceleration, the speed, the pitch
correction of the accelerometer, the slips and the 'measured' loads of
Eq. (6) inverted, R, Q and the sample selection (standstill, low
excitation, turns, slip window), so that the comparison differs only in the
filter model. What the paper's filter has not: the accelerometer offset d,
the innovation gate and Huber's weight (mass), the inflation cap and the CG
height state. The physical-range projection stays (a cubature point at
m <= 0 would leave h undefined) and is counted (``constrained``).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .. import models
from ..filters import identity
from .base import _Estimator
from .cg import CGEstimator
from .mass import MassEstimator

__all__ = ['PaperMassEstimator', 'PaperCGEstimator', 'PAPER_ROBUST_BOUND_KG',
           'PAPER_IGNORED']

#: r of Eq. (27) for the paper-mode mass when ``robust_bound`` is .inf (the paper
#: leaves r "to be determined according to the specific object of study"). Measured
#: on the fixtures (docs/validation.md, 'The paper's filter as printed'): it acts on
#: every bag; below about 700 kg the printed Eq. (27) inflates P without bound in the
#: first second of ``deceleration`` (prior 250 kg: the bracket nears singular)
PAPER_ROBUST_BOUND_KG = 1000.0

#: parameters of the production filter model that the paper-mode filters do not have:
#: name -> what the paper mode does instead (``evaluate --paper`` reports a changed one)
PAPER_IGNORED = {
    'robust_inflation_cap': 'Eq. (27) as printed, no cap',
    'robust_huber_k': 'no Huber weight in the paper\'s update',
    'innovation_gate': 'no innovation gate in the paper\'s update',
    'gate_max_refusals': 'no innovation gate in the paper\'s update',
    'gate_scale_rate': 'no innovation gate in the paper\'s update',
    'offset_stddev': 'no offset state (x = [m])',
    'offset_process_noise': 'no offset state (x = [m])',
    'offset_consider_stddev': 'no offset state (x = [m])',
    'cg_height_stddev': 'h fixed at cg_height (x = [a])',
    'cg_height_process_noise': 'h fixed at cg_height (x = [a])',
    'height_min_accel': 'h fixed at cg_height (x = [a])',
    'height_min_updates': 'h fixed at cg_height (x = [a])',
}


class _PaperFilter:
    """The paper's filter on an estimator's inputs: h through the cubature points
    (no closed form), Eq. (27) without the inflation cap."""

    def _linear_model(self):
        return None

    def _inflation_cap(self) -> Optional[float]:
        return None


class PaperMassEstimator(_PaperFilter, MassEstimator):
    r"""The paper's mass filter, x = [m], z = [a_x] (see the module docstring).

    The measurement is the production one (the accelerometer less the applied
    pitch, :meth:`MassEstimator.add_imu`), its model
    :math:`h(m) = (\sum F_x - F_{drag})/m - g f_{roll}`; every update is
    applied (no gate). Q = ``mass_process_noise``:sup:`2` dt in kg².
    """

    def _initial_state(self):
        c = self.cfg
        if not hasattr(self, '_m_ref'):
            self._m_ref = c.initial_mass     # the unit of the pitch regressor (as in mass.py)
        return np.array([c.initial_mass]), np.array([[c.initial_mass_stddev ** 2]])

    def _released_variances(self):
        return np.array([self.cfg.initial_mass_stddev ** 2])

    def _physical_range(self):
        return ((self.cfg.mass_min, self.cfg.mass_max),)

    def _robust_bound(self) -> float:
        r = self.cfg.robust_bound
        return r if math.isfinite(r) else PAPER_ROBUST_BOUND_KG

    estimate = _Estimator.estimate
    stddev = _Estimator.stddev
    _stddev_of = _Estimator._stddev_of

    @property
    def offset(self) -> float:
        """0: the paper's model has no accelerometer offset."""
        return 0.0

    def _shift_offset(self, shift: float) -> None:
        """No offset state to move (the kinematic observer's offset still moves)."""

    def _models(self):
        c = self.cfg
        consts = (c.drag_coefficient, c.frontal_area, c.air_density,
                  c.rolling_resistance, c.gravity)

        def hx(X, u):
            # all points at once: X (k, 1) = [m]; u = [sum of tyre forces, speed]
            return models.longitudinal_acceleration(X[:, 0], u[0], u[1], *consts)[:, None]

        return identity, hx

    def _set_process_noise(self, dt: float, q) -> None:
        # add_imu passes (q_m, q_d); q_m = mass_process_noise (kg/sqrt(s)) in x = [m]
        super()._set_process_noise(dt, q[0])

    def _gated_update(self, z, u) -> Optional[str]:
        """Eq. (19)-(27) on every sample the signal chain lets through: no gate."""
        return None if self._safe_update(z, u) else 'filter_failure'


class PaperCGEstimator(_PaperFilter, CGEstimator):
    r"""The paper's CG filter, x = [a], z = [F_zf, F_zr] (see the module docstring).

    .. math::
        F_{zf} = \frac{m (g (L - a) - h\,a_G)}{L}, \qquad
        F_{zr} = \frac{m (g a + h\,a_G)}{L}

    with m the paper-mode mass, h = ``cg_height`` and :math:`a_G` the
    production's load-transfer input (:meth:`CGEstimator._transfer_accel`);
    the measured loads are the production's (:meth:`.TyreCalibration.invert_loads`).
    """

    def _activate_height(self) -> None:
        """h stays the known ``cg_height`` (the paper estimates a only)."""
