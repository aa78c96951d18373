"""Combined-slip tyre forces (vectorised over wheels and over a batch of states).

Pure slips: the longitudinal magic formula of :mod:`reckf_ros.sim.tyre`
(F_x0 = F_z D sin(C atan(B s'))) and a lateral one
(F_y0 = F_z D_y sin(C_y atan(B_y alpha))), each linear at the origin
(slopes C_x F_z and c_y F_z) and saturating at D F_z.

Combined slip by normalised slips (the similarity method; Pacejka, *Tyre and
Vehicle Dynamics*, 2nd ed. Sec. 4.3.2, Brach & Brach 2009): with the peak
slips s_p (of F_x0) and alpha_p (of F_y0),

    kappa_n = s' / s_p,   alpha_n = alpha / alpha_p,   rho = sqrt(kappa_n^2 + alpha_n^2)
    F_x = F_x0(rho s_p) kappa_n / rho,   F_y = F_y0(rho alpha_p) alpha_n / rho

so each force is its pure-slip curve taken at the combined slip rho and
shared by the direction of the slip vector. Pure slip is reproduced
exactly (alpha = 0: F_x = F_x0(s)); the resultant stays inside the friction
ellipse (F_x / D F_z)^2 + (F_y / D_y F_z)^2 <= 1; and since
sin(C atan(x)) / x falls with x, a wheel that also slips sideways gives less
longitudinal force at the same s (a braking or driving wheel in a curve has
less grip), and vice versa.
"""
from __future__ import annotations

import math

import numpy as np


def magic_peak(C: float) -> float:
    """B x of the peak of sin(C atan(B x)) (E = 0): tan(pi / (2 C))."""
    return math.tan(math.pi / (2.0 * C))


def _shape(z, C):
    """sin(C atan(z)) / z for z >= 0 (limit C at z = 0: the 1e-300 guard)."""
    z = z + 1e-300
    return np.sin(C * np.arctan(z)) / z


class CombinedTyre:
    """Per-wheel coefficient arrays (FL FR RL RR) of both pure-slip curves."""

    def __init__(self, Cx, Dx, Bx, s0, Cy, Dy, By):
        self.Cx, self.Dx, self.Bx, self.s0 = (np.asarray(v, dtype=float) for v in (Cx, Dx, Bx, s0))
        self.Cy, self.Dy, self.By = (np.asarray(v, dtype=float) for v in (Cy, Dy, By))
        self.sp = np.array([magic_peak(c) for c in self.Cx]) / self.Bx     # s_p
        self.ap = np.array([magic_peak(c) for c in self.Cy]) / self.By     # alpha_p
        self._zx, self._zy = self.Bx * self.sp, self.By * self.ap
        self._kx, self._ky = self.Dx * self._zx, self.Dy * self._zy

    @classmethod
    def of(cls, vehicle, chassis) -> 'CombinedTyre':
        """From :class:`VehicleParams` (longitudinal, E must be 0) and :class:`Chassis`."""
        if vehicle.tyre_E != 0.0:
            raise ValueError('the combined-slip tyre needs tyre_E = 0')
        tf, tr = vehicle.tyres()
        pick = lambda a, b: [a, a, b, b]
        Cy, Dy = chassis.tyre_Cy, chassis.tyre_Dy
        return cls(pick(tf.C, tr.C), pick(tf.D, tr.D), pick(tf.B, tr.B),
                   pick(tf.slip_offset, tr.slip_offset), [Cy] * 4, [Dy] * 4,
                   pick(chassis.cornering_front / (Cy * Dy), chassis.cornering_rear / (Cy * Dy)))

    def forces(self, s, alpha, fz, factor=1.0):
        """(F_x, F_y) in the wheel frame, N; arrays broadcast against (..., 4);
        ``factor``: the longitudinal slope's load factor (:func:`.vehicle.load_factor`)."""
        kn = (s - self.s0) * factor / self.sp
        an = alpha / self.ap
        rho = np.sqrt(kn * kn + an * an)
        # F_x0(rho s_p) / rho = F_z D B s_p sin(C atan(z)) / z with z = B s_p rho
        gx = self._kx * _shape(self._zx * rho, self.Cx)
        gy = self._ky * _shape(self._zy * rho, self.Cy)
        return fz * gx * kn, fz * gy * an

    def pure_lateral(self, alpha, fz):
        """F_y0(alpha), N."""
        return fz * self.Dy * np.sin(self.Cy * np.arctan(self.By * alpha))
