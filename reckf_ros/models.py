r"""Vehicle physics of the paper as plain functions (no ROS, numpy only).

Equation numbers are the paper's; where its print is wrong the corrected form
is used (see the spec's 'Known slips'). Symbols: torque T, wheel speed
:math:`\omega`, rolling radius R, wheel inertia J, mass m, CG-to-front-axle
distance a, wheelbase L = a + b, CG height h, longitudinal specific force
:math:`a_x` (what a road-aligned accelerometer reads), ground speed v.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np


def tyre_force(torque, wheel_accel, wheel_radius: float, wheel_inertia: float):
    r"""Longitudinal tyre force from wheel torque, Eq. (1)-(2) corrected.

    .. math:: F_x = \frac{T - J\,\dot\omega}{R}

    (the paper prints :math:`J\omega`; the wheel's angular momentum balance
    :math:`J\dot\omega = T - R F_x` needs the angular acceleration).
    Works elementwise on arrays (one entry per wheel), and on plain floats
    (one wheel) without numpy.
    """
    if torque.__class__ is float and wheel_accel.__class__ is float:
        return (torque - wheel_inertia * wheel_accel) / wheel_radius
    return (np.asarray(torque, dtype=float) - wheel_inertia * np.asarray(wheel_accel, dtype=float)
            ) / wheel_radius


def drag_force(v: float, drag_coefficient: float, frontal_area: float,
               air_density: float) -> float:
    r"""Aerodynamic drag :math:`\tfrac12 \rho C_D A v |v|` (the v² term of Eq. 3, signed)."""
    return 0.5 * air_density * drag_coefficient * frontal_area * v * abs(v)


def longitudinal_acceleration(m, total_tyre_force, v, drag_coefficient: float,
                              frontal_area: float, air_density: float,
                              rolling_resistance: float, gravity: float):
    r"""Longitudinal dynamics, Eq. (3), solved for :math:`a_x`.

    .. math:: a_x = \frac{F_{xf} + F_{xr} - \tfrac12 C_D \rho A v_x^2}{m} - g f_{roll}

    With :math:`a_x` the accelerometer's specific force this also holds on a
    grade: the :math:`g\sin\theta` the accelerometer reads is the grade force
    per unit mass, so the grade cancels. Written once, through
    :func:`longitudinal_acceleration_inverse_mass` (the mass filter's h).
    """
    return longitudinal_acceleration_inverse_mass(
        1.0 / np.asarray(m, dtype=float) if np.ndim(m) else 1.0 / m, total_tyre_force, v,
        drag_coefficient, frontal_area, air_density, rolling_resistance, gravity)


def longitudinal_acceleration_inverse_mass(inverse_mass, total_tyre_force, v,
                                           drag_coefficient: float, frontal_area: float,
                                           air_density: float, rolling_resistance: float,
                                           gravity: float):
    r"""Eq. (3) in the inverse mass :math:`\mu = 1/m`: linear in :math:`\mu`.

    .. math:: a_x = \mu\,(F_{xf} + F_{xr} - \tfrac12 C_D \rho A v_x^2) - g f_{roll}

    The mass filter's h (:class:`~reckf_ros.estimators.MassEstimator`): in
    :math:`\mu` the measurement is linear, so a broad prior on the mass
    (any plausible load) costs the cubature rule nothing. Works elementwise.
    """
    drag = drag_force(v, drag_coefficient, frontal_area, air_density)
    return (total_tyre_force - drag) * inverse_mass - gravity * rolling_resistance


def inverse_mass_regressor(total_tyre_force: float, v: float, drag_coefficient: float,
                           frontal_area: float, air_density: float,
                           rolling_resistance: float, gravity: float) -> tuple[float, float]:
    r"""Eq. (3) in :math:`\mu = 1/m` as slope and intercept: :math:`a_x = k\,\mu + c`.

    .. math:: k = F_{xf} + F_{xr} - \tfrac12 C_D \rho A v_x^2, \qquad c = -g f_{roll}

    :func:`longitudinal_acceleration_inverse_mass` is :math:`k\mu + c`; the
    mass filter's linear measurement (``hx_linear``) takes the two numbers.
    """
    return (total_tyre_force - drag_force(v, drag_coefficient, frontal_area, air_density),
            -gravity * rolling_resistance)


def axle_loads_linear(m: float, a_x: float, wheelbase: float, gravity: float,
                      cg_height: Optional[float] = None) -> tuple[list, list]:
    r"""Eq. (4)-(5) as linear in the CG state: ``(H, c)`` with :math:`[F_{zf}, F_{zr}] = H x + c`.

    For x = [a, h] (``cg_height`` None):

    .. math::
        H = \frac{m}{L}\begin{bmatrix} -g & -a_x \\ g & a_x \end{bmatrix}, \qquad
        c = \begin{bmatrix} m g \\ 0 \end{bmatrix}

    for x = [a] with h fixed at ``cg_height``:
    :math:`H = \frac{m}{L}[-g, g]^T`, :math:`c = [m g - m h a_x / L,\; m h a_x / L]`.
    :func:`axle_loads` is :math:`H x + c` to round-off; lists of floats.
    """
    k = m / wheelbase
    if cg_height is None:
        return [[-k * gravity, -k * a_x], [k * gravity, k * a_x]], [m * gravity, 0.0]
    transfer = k * cg_height * a_x
    return [[-k * gravity], [k * gravity]], [m * gravity - transfer, transfer]


def axle_loads(m: float, a: float, a_x: float, wheelbase: float, cg_height: float,
               gravity: float):
    r"""Axle loads with load transfer, Eq. (4)-(5) with the corrected sign of (5).

    .. math::
        F_{zf} = \frac{m g b - m h a_x}{a + b}, \qquad
        F_{zr} = \frac{m g a + m h a_x}{a + b}, \qquad b = L - a

    Under acceleration (:math:`a_x > 0`) load moves from the front to the rear
    axle; the two always add up to :math:`m g`. Returns ``(F_zf, F_zr)``.
    """
    b = wheelbase - a
    transfer = m * cg_height * a_x
    return ((m * gravity * b - transfer) / wheelbase,
            (m * gravity * a + transfer) / wheelbase)


def slip_ratio(omega: float, v: float, wheel_radius: float, min_speed: float = 0.5) -> float:
    r"""Longitudinal slip, Eq. (7), with a guard at standstill.

    .. math:: s = \frac{\omega R - v_x}{\max(\omega R, v_x)}

    Positive when driving, negative when braking. At standstill both
    :math:`\omega R` and :math:`v_x` are zero and the slip is undefined; below
    ``min_speed`` (m/s) of :math:`\max(\omega R, v_x)` the function returns
    ``nan`` so that callers skip the sample instead of dividing by ~0.
    """
    wheel_speed = omega * wheel_radius
    denominator = max(wheel_speed, v)
    if not denominator >= min_speed:
        return math.nan
    return (wheel_speed - v) / denominator


def linear_tyre_force(slip_stiffness: float, slip: float, normal_load: float) -> float:
    r"""Linear tyre, Eq. (6): :math:`F_x = C_x\, s\, F_z` (per axle or per wheel)."""
    return slip_stiffness * slip * normal_load


def normal_load_from_slip(force: float, slip: float, slip_stiffness: float,
                          rolling_resistance: float = 0.0) -> float:
    r"""Eq. (6) inverted, the 'measured' load, with the rolling resistance.

    .. math:: F_z = \frac{F_x}{C_x s + f_{roll}}

    :math:`F_x` from torque (Eq. 1-2) is the ground force of the slip model
    *plus* the rolling resistance :math:`f_{roll} F_z`, the moment the rolling
    tyre takes from the wheel (Eq. 3 counts it as :math:`m g f_{roll}`). Left
    out, it makes the loads too large by :math:`f_{roll}/(C_x s)`: 7-9 % at the
    slips of a moderate acceleration. ``rolling_resistance=0`` is the paper's
    plain :math:`F_x / (C_x s)`.
    """
    return force / (slip_stiffness * slip + rolling_resistance)


def load_sensitivity_factor(load: float, mean_load: float, sensitivity: float) -> float:
    r"""The slip stiffness's load sensitivity: :math:`C_x(F_z) = C_x\,(F_z/\bar F_z)^\beta`.

    Eq. (6) takes the force proportional to the load at a given slip
    (:math:`F_x = C_x s F_z`). A real tyre's slip stiffness
    :math:`K_x = \partial F_x/\partial s` grows faster or slower than its
    load: :math:`\beta = \partial\ln(K_x/F_z)/\partial\ln F_z`, in the
    magic formula's coefficients :math:`p_{Kx2}/p_{Kx1} + p_{Kx3}` at the
    nominal load (+0.22 for Pacejka's 205/60 R15 reference tyre: 21.69, 13.73,
    -0.41). The configured :math:`C_x` holds at the mean axle load
    :math:`\bar F_z = m g \cos\theta / 2`; this is the factor on it at
    ``load``. Left out (:math:`\beta = 0`, the paper's tyre) where it is
    not, the loads inverted from the slips of the heavier axle come out
    :math:`(F_z/\bar F_z)^\beta` too large: a is biased towards the heavier
    axle, and a load transfer comes out :math:`1 + \beta` times too large
    (h too).
    """
    if not sensitivity or not (load > 0.0 and mean_load > 0.0):
        return 1.0
    return (load / mean_load) ** sensitivity


def loaded_radius_factor(load_change: float, compliance: float) -> float:
    r"""The effective rolling radius at a wheel load ``load_change`` (N) above the
    static one, over the static radius: :math:`1 - \kappa_R\,\Delta F_z`.

    A tyre's effective rolling radius shrinks with its load. For a radial tyre
    the change is small against the deflection (the magic formula's
    :math:`R_e`: about 0.1 of it near the nominal load, 0.17 at half of it),
    but a slip is small too: with :math:`\kappa_R` = 1.6e-6 /N (0.1 of the
    deflection at :math:`C_z` = 210 kN/m, R = 0.31 m) the 450 N a wheel gains
    at 3 m/s^2 of braking make a slip error of 0.0007, 6 % of its braking slip,
    one way in braking and the other in driving. The radius learned where the
    tyre rolls freely is the static load's.
    """
    return 1.0 - compliance * load_change


def radius_feedback_model(H, c, gains, height: float) -> tuple[list, list]:
    r"""Eq. S14: the CG's linear model (:func:`axle_loads_linear`, x = [a, h]) with
    the loads from slips' own dependence on h.

    Each wheel's radius is taken at the model's load transfer, :math:`k_i = 1 -
    \kappa_R\,\tfrac12 (\hat F_{zi} - \hat F_{0i})` (:func:`loaded_radius_factor`),
    which holds :math:`\hat h`: the load from slips then moves with it as
    :math:`\partial z_i/\partial h = G_i H_{ih}`, :math:`G_i = \tfrac12\kappa_R
    d_i (1 + s_i)/k_i` (``gains``, :math:`d_i = -\partial z_i/\partial s_i`). The
    innovation :math:`z(\hat x) - h(\hat x)` follows h by :math:`(1 - G_i)
    H_{ih}`, so

    .. math::
        H_{ih} \leftarrow (1 - G'_i) H_{ih}, \qquad c_i \leftarrow c_i + G'_i H_{ih}\hat h,
        \qquad G'_i = \min(G_i, 1),

    the prediction at :math:`\hat h` unchanged. In traction, at a slip near
    :math:`\kappa_R F_{zi}/2`, the radius's shrinking under the gained load
    cancels the stiffness's share of the transfer in the wheel speed
    (:math:`G_i \approx 1`): the slips then tell nothing of h, and at smaller
    slips they tell it the other way (:math:`G_i > 1`); in braking the two add
    (:math:`G_i < 0`). That reversed reading rests on κ_R and on slips of a few
    per mille, where a radius error of 1e-4 (a bias R does not hold) is of its
    size: it is not taken (:math:`G'_i`). Told 1.6e-6 exactly with
    ``tyre_radius_compliance_stddev`` 0, ``drive --with tyre_radius`` ended h
    −4.9 … +6.9 cm taking it, −5.0 … +3.4 cm without (seeds 1–5); told 0,
    alike. Without Eq. S14, a κ_R learned after the stop (Eq. S13) took
    ``drive --with tyre_radius``'s h to +8 … +28 cm (told 0, seeds 1–5,
    ``tyre_radius_compliance_stddev`` 1e-6; with it −5.6 … +1.4 cm).
    """
    H = [list(row) for row in H]
    c = list(c)
    for i, G in enumerate(gains):
        G = min(G, 1.0)
        c[i] += G * H[i][1] * height
        H[i][1] *= 1.0 - G
    return H, c


def road_specific_force(body_specific_force: float, pitch_gradient: float,
                        gravity: float) -> float:
    r"""Specific force along the road from a body-mounted accelerometer.

    On the sprung mass the accelerometer also reads :math:`g \sin\varphi` of
    the body's own pitch (squat when accelerating, dive when braking). With a
    quasi-static pitch :math:`\varphi = k\,a_x` (``pitch_gradient`` k, rad per
    m/s²) it reads :math:`a_x (1 + g k)` for small angles, so

    .. math:: a_x = \frac{f_{body}}{1 + g k}

    Left in, it biases the mass by :math:`-g k` (1.5 deg/g: -2.6 %); the grade
    part of the specific force is kept, as Eq. (3) needs it. ``k = 0``: a
    road-aligned (or pitch-free) IMU.
    """
    return body_specific_force / (1.0 + gravity * pitch_gradient)
