"""The lateral half of the vehicle: track widths, yaw and roll, cornering tyres.

Used only by the turning model (:mod:`reckf_ros.sim.turning`); the straight
scenarios never read it. Axes REP-103 (x forward, y left, z up); roll phi
positive left side up, so a left turn (a_y > 0) rolls the body to the right:
phi > 0.

**Roll** about a roll axis at height h_rc = (b z_f + a z_r) / L under the CG
(z_f, z_r: the axles' roll-centre heights), the whole mass taken as sprung::

    I_phi phi'' = m a_y (h - h_rc) cos(phi) + m g (h - h_rc) sin(phi)
                  - k_phi phi - c_phi phi'
    I_phi = I_xx + m (h - h_rc)^2            (parallel axis)

The roll stiffness follows from the steady roll gradient G (rad per m/s^2):
phi_ss = m (h - h_rc) a_y / (k_phi - m g (h - h_rc)) = G a_y, so
``k_phi = m (h - h_rc) (1/G + g)`` (5 deg/g: 85 kN m/rad for the Table 3
car, a compact car's value); c_phi = 2 zeta sqrt(k_phi I_phi).

**Lateral load transfer** per axle (left to right for a_y > 0), the
geometric part through the roll centre plus the elastic part through the
springs and dampers, shared by the axles' roll stiffness::

    dF_zf = (F_yf z_f + s_f (k_phi phi + c_phi phi')) / T_f
    dF_zr = (F_yr z_r + (1 - s_f) (k_phi phi + c_phi phi')) / T_r
    F_z,FL -= dF_zf, F_z,FR += dF_zf (same on the rear)

The axle sums are unchanged; in steady state the moments add up to
m a_y h + m g (h - h_rc) phi, the full vehicle's roll balance about the
ground (the classic dF_z = m a_y h_roll / T split by roll stiffness).

**Cornering**: F_y0 = F_z D_y sin(C_y atan(B_y alpha)) with
B_y = c_y / (C_y D_y), so dF_y/d alpha = c_y F_z at alpha = 0 (c_y per unit
load, 1/rad); c_yf = 13, c_yr = 20 make the car understeer by
K = (1/c_yf - 1/c_yr) / g = 1.6 deg/g.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: 5 deg of roll per g of lateral acceleration
ROLL_GRADIENT = math.radians(5.0) / 9.81


@dataclass(frozen=True)
class Chassis:
    track_width_front: float = 1.54        # m, wheel centre to wheel centre
    track_width_rear: float = 1.53         # m
    yaw_inertia: float = 1536.7            # I_z, kg m^2 (Table 3)
    roll_inertia: float = 420.0            # I_xx about the CG, kg m^2
    roll_gradient: float = ROLL_GRADIENT   # G, rad per m/s^2
    roll_damping: float = 0.5              # zeta of the roll mode
    roll_stiffness_front_share: float = 0.60   # s_f of k_phi on the front axle
    roll_centre_front: float = 0.05        # z_f, m above the ground (MacPherson)
    roll_centre_rear: float = 0.10         # z_r, m (twist beam / multilink)
    cornering_front: float = 13.0          # c_yf, 1/rad (per unit load)
    cornering_rear: float = 20.0           # c_yr, 1/rad
    tyre_Cy: float = 1.3                   # lateral magic-formula shape factor
    tyre_Dy: float = 1.0                   # lateral friction coefficient
    steering_joints: tuple = ('front_left_steering_joint', 'front_right_steering_joint')
    publish_steering: bool = True          # steering joints in the wheel_speed JointState

    def roll_axis_height(self, a: float, L: float) -> float:
        """h_rc under the CG: (b z_f + a z_r) / L."""
        return ((L - a) * self.roll_centre_front + a * self.roll_centre_rear) / L

    def roll_arm(self, a: float, h: float, L: float) -> float:
        """h - h_rc, m."""
        return h - self.roll_axis_height(a, L)

    def roll_stiffness(self, m: float, a: float, h: float, L: float, g: float) -> float:
        """k_phi, N m/rad, from the roll gradient: m (h - h_rc) (1/G + g)."""
        return m * self.roll_arm(a, h, L) * (1.0 / self.roll_gradient + g)

    def roll_axis_inertia(self, m: float, a: float, h: float, L: float) -> float:
        """I_phi = I_xx + m (h - h_rc)^2."""
        return self.roll_inertia + m * self.roll_arm(a, h, L) ** 2

    def roll_damping_coefficient(self, m, a, h, L, g) -> float:
        """c_phi = 2 zeta sqrt(k_phi I_phi), N m s/rad."""
        return 2.0 * self.roll_damping * math.sqrt(
            self.roll_stiffness(m, a, h, L, g) * self.roll_axis_inertia(m, a, h, L))

    def understeer_gradient(self, g: float) -> float:
        """K = (1/c_yf - 1/c_yr) / g, rad per m/s^2 (linear, load transfer ignored)."""
        return (1.0 / self.cornering_front - 1.0 / self.cornering_rear) / g
