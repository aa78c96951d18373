"""Longitudinal tyre: slip definition and a Pacejka magic-formula force curve.

Pure numpy, no ROS. Everything here works element-wise on arrays.

Slip (the paper's Eq. (7) with a standstill guard)::

    s = (omega R - v) / max(|omega R|, |v|, v_eps)

``v_eps`` (default 0.1 m/s) only matters below 0.1 m/s, where the textbook
definition is 0/0; there the slip degrades smoothly to (omega R - v)/v_eps,
so a vehicle at rest with locked-still wheels has s = 0 and no force. Above
v_eps the definition is the usual one (drive: 1 - v/(omega R), brake:
omega R / v - 1) and is continuously differentiable across s = 0.

Force (magic formula, pure longitudinal slip)::

    F_x = F_z D sin(C atan(B s' - E (B s' - atan(B s')))),  s' = s - s_0

with B = C_x / (C D), so that dF_x/ds at s' = 0 is exactly C_x F_z: the
linear model the estimators use (F_x = C_x s F_z, Table 3's C_xf = 28) is
the tangent of this curve at the origin. D = mu = 1.0, C = 1.65, E = 0.0
(dry asphalt, passenger-car shape: peak at s ~ 0.082 for C_x = 28). The
optional zero-force slip offset s_0 (default 0) models the small
ply-steer/rolling offset a real tyre has.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

V_EPS = 0.1   # m/s, standstill guard of the slip definition


def slip(omega, v, radius, v_eps: float = V_EPS):
    """Longitudinal slip of wheels turning at ``omega`` on a vehicle at ``v``."""
    wr = np.asarray(omega, dtype=float) * radius
    den = np.maximum(np.maximum(np.abs(wr), np.abs(v)), v_eps)
    return (wr - v) / den


def slip_partials(omega, v, radius, v_eps: float = V_EPS):
    """(s, ds/domega, ds/dv) element-wise (one-sided where max() switches)."""
    omega = np.asarray(omega, dtype=float)
    wr = omega * radius
    awr, av = np.abs(wr), np.abs(np.broadcast_to(v, wr.shape))
    den = np.maximum(np.maximum(awr, av), v_eps)
    s = (wr - v) / den
    # d/d(omega): numerator R; denominator R sign(wr) when |wr| is the max
    # d/dv: numerator -1; denominator sign(v) when |v| is the max
    use_wr = (awr >= av) & (awr >= v_eps)
    use_v = (~use_wr) & (av >= v_eps)
    dden_dw = np.where(use_wr, radius * np.sign(wr), 0.0)
    dden_dv = np.where(use_v, np.sign(np.broadcast_to(v, wr.shape)), 0.0)
    ds_dw = (radius - s * dden_dw) / den
    ds_dv = (-1.0 - s * dden_dv) / den
    return s, ds_dw, ds_dv


@dataclass(frozen=True)
class Pacejka:
    """Magic-formula longitudinal tyre with slope ``stiffness`` (C_x) at s' = 0."""

    stiffness: float = 28.0     # C_x, 1/slip
    C: float = 1.65             # shape factor
    D: float = 1.0              # peak factor = friction coefficient mu
    E: float = 0.0              # curvature factor
    slip_offset: float = 0.0    # s_0: slip at zero force

    @property
    def B(self) -> float:
        return self.stiffness / (self.C * self.D)

    def mu(self, s):
        """F_x / F_z at slip ``s``."""
        x = self.B * (np.asarray(s, dtype=float) - self.slip_offset)
        phi = x - self.E * (x - np.arctan(x))
        return self.D * np.sin(self.C * np.arctan(phi))

    def dmu_ds(self, s):
        """d(F_x / F_z)/ds."""
        x = self.B * (np.asarray(s, dtype=float) - self.slip_offset)
        phi = x - self.E * (x - np.arctan(x))
        dphi_dx = 1.0 - self.E * (1.0 - 1.0 / (1.0 + x * x))
        return (self.D * np.cos(self.C * np.arctan(phi)) * self.C
                / (1.0 + phi * phi) * dphi_dx * self.B)

    def force(self, s, fz):
        """F_x = F_z mu(s), N."""
        return np.asarray(fz, dtype=float) * self.mu(s)

    def peak_slip(self) -> float:
        """Slip of the force peak (bisection on dmu/ds; E = 0: B s' = tan(pi/(2C)))."""
        lo, hi = self.slip_offset, self.slip_offset + 10.0 / self.B
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if float(self.dmu_ds(mid)) > 0.0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def inverse(self, mu_target, iterations: int = 30):
        """Slip giving F_x / F_z = ``mu_target`` on the rising branch (Newton)."""
        mu_target = np.asarray(mu_target, dtype=float)
        s = mu_target / self.stiffness + self.slip_offset
        for _ in range(iterations):
            d = self.dmu_ds(s)
            s = s - (self.mu(s) - mu_target) / np.where(np.abs(d) > 1e-9, d, 1e-9)
        return s
