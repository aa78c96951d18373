r"""Tyre calibration learned online: rolling radius per axle, slip-stiffness scale.

Two small scalar Kalman filters that feed the CG estimator
(:class:`~reckf_ros.estimators.cg.CGEstimator`). No ROS imports.

Why: the CG estimate inverts the linear tyre, Eq. (6),
:math:`\tilde F_z = F_x / (C_x s + f_{roll})`, at slips of 0.005-0.02, so a
1 % error of the effective rolling radius (a 0.01 slip error) or a 20 % error
of :math:`C_x` moves the 'measured' loads by tens of per cent. Both are what
tread wear, pressure, temperature and load change on a real car (Carlson &
Gerdes, IEEE TCST 13(6), 2005), so the configured values are priors here.

:class:`RollingRadius`
    The effective rolling radius :math:`R_e` of one axle, from the wheel speed
    against the fused ground speed where the tyre carries little force
    (coasting, cruising). Its slip there is not zero: the free-rolling tyre
    still transmits the rolling resistance and the wheel's own inertia, and
    its slip is predicted from the slip force,
    :math:`s_0 = (F_x / F_z - f_{roll}) / C_x` (``free_slip``), rather than
    assumed 0. Measurement :math:`z = v`, model
    :math:`h(R_e) = \omega R_e\,g(s_0)` with
    :math:`g(s) = 1 - s` (driving, Eq. 7 with :math:`\omega R \ge v`) or
    :math:`1/(1+s)` (braking): linear in :math:`R_e`, so the scalar Kalman
    filter is exact. Errors-in-variables: a least-squares slope of v on
    :math:`\omega` is biased when both are noisy (Carlson & Gerdes); the bias
    is the regressor's noise variance over its mean square,
    :math:`\sigma_{\omega R}^2 / (\omega R)^2`, here
    :math:`(1.6\,\mathrm{mm/s} / 10\,\mathrm{m/s})^2 \approx 3\cdot10^{-8}`
    (the axle mean of two wheel speeds is far cleaner than the ground
    speed), so the filter treats :math:`\omega` as exact and puts the noise
    on v.
:class:`SlipStiffnessScale`
    A common scale c of both axles' slip stiffness (the front/rear ratio stays
    as configured). With the mass known the two 'measured' loads must add up
    to the weight:

    .. math::
        z = m g \cos\theta, \qquad
        h(c) = \frac{F_{xf}}{c\,C_{xf} s_f + f_{roll}} + \frac{F_{xr}}{c\,C_{xr} s_r + f_{roll}}

    (the axle loads of Eq. 4-5 always add up to :math:`m g\cos\theta`, whatever
    a and h). Each sample's c is solved for (h is monotone in c) and filtered,
    its variance the sample's slip noise carried through
    :math:`H = dh/dc = -\sum_i F_{xi} C_{xi} s_i / (c C_{xi} s_i + f_{roll})^2`.

    Learned only in the linear window (small slips), where the tyre curve's
    secant is its slope; beyond it the curve's bend is learned instead:
:class:`TyreFriction`
    The tyre curve bends below its slope long before its peak: the Pacejka
    curve of a 20 %-soft passenger tyre gives 3 % less force than
    :math:`C_x s` at s = 0.015, 8 % at 0.025 (both within the slips of a
    hard stop), and the loads inverted with the linear tyre come out as
    much too low on the axle that slips more. A one-parameter curve with the
    slope :math:`C_x` at s = 0 and its peak :math:`\mu` (the friction
    coefficient) at :math:`s^* = 2\mu / C_x`,

    .. math::
        \frac{F_x}{F_z} = \frac{C_x s}{1 + u\,(C_x s)^2 / 4} = C_x\,s_e,
        \qquad u = 1/\mu^2,

    is the linear tyre of Eq. (6) in the *effective slip* :math:`s_e`
    (:func:`effective_slip`), so every inversion keeps its form. (Against the
    magic formula with shape C = 1.65, E = 0, D = 1 its secant is within 0.6 %
    up to s = 0.04 at :math:`\mu` = 0.93, whatever :math:`C_x`; the prior
    :math:`\mu` = 1 is within 1 % of it up to s = 0.02.) The bend is learned where the slips leave the linear window, from
    the same sum of the loads as c: with u in the state the sum
    :math:`h(u) = \sum_i F_{xi} / (c C_{xi} s_{e,i}(u) + f_{roll})` is nearly
    linear in u (an extended Kalman step), its prior ``tyre_friction`` (dry
    asphalt: 1) \pm ``tyre_friction_stddev``.

Each refuses an update whose normalised innovation squared exceeds ``gate``
(a chi-square test with one degree of freedom; a wheel-speed or IMU outlier),
counted in ``rejections``. A learned value outside its plausible band
(``in_band``) is not used by the CG estimator, which falls back to the
configured value and reports WARN.
"""
from __future__ import annotations

import math

from ..filters import LinearKF


def free_slip(slip_force_ratio: float, stiffness: float) -> float:
    r"""Slip of a tyre transmitting :math:`F_x / F_z` = ``slip_force_ratio``, linear tyre.

    .. math:: s_0 = \frac{F_x / F_z}{C_x}

    The caller passes the slip force, i.e. the force from torque less the
    rolling resistance, :math:`F_x/F_z - f_{roll}` (:func:`models.normal_load_from_slip`).
    """
    return slip_force_ratio / stiffness


def effective_slip(slip: float, stiffness: float, u: float) -> float:
    r"""The slip of the linear tyre that gives the curved tyre's force (:class:`TyreFriction`).

    .. math:: s_e = \frac{s}{1 + u\,(C_x s)^2 / 4}, \qquad u = 1/\mu^2

    ``stiffness`` is the axle's :math:`C_x` (scaled); ``u`` = 0: the linear
    tyre, :math:`s_e = s`.
    """
    x = stiffness * slip
    return slip / (1.0 + 0.25 * u * x * x)


def effective_slip_derivative(slip: float, stiffness: float, u: float) -> float:
    """:math:`ds_e/ds` of :func:`effective_slip`."""
    q = 0.25 * u * (stiffness * slip) ** 2
    return (1.0 - q) / ((1.0 + q) ** 2)


def speed_factor(slip: float) -> float:
    r""":math:`v / (\omega R)` at slip s, Eq. (7): :math:`1 - s` (s >= 0), :math:`1/(1+s)` (s < 0)."""
    return 1.0 - slip if slip >= 0.0 else 1.0 / (1.0 + slip)


class _ScalarRandomWalk:
    """A scalar random walk learned by a linear Kalman step with a chi-square gate:
    what the calibrators share.

    The filter is :class:`~reckf_ros.filters.LinearKF` (``filter``: the random
    walk, Q = q dt per step, H, c and R given per sample, its gate ``gate`` on the
    NIS; semi-definite, so a zero prior stddev is a value not learned).
    ``in_band`` and ``used`` are read several times per IMU sample and change
    only with ``value``: its setter evaluates them (:meth:`_in_band`,
    :meth:`_fallback`), as does every applied step. What they depend on besides
    (``band``, the nominal or prior value) is fixed at construction; a parameter
    change makes new calibrators.
    """

    def __init__(self, value: float, stddev: float, process_noise: float, band: float,
                 gate: float):
        self.band = band
        self.gate = gate
        self.q = process_noise ** 2
        self.filter = LinearKF([float(value)], [[stddev ** 2]], None, [[1.0]], gate=gate,
                               semidefinite=True)
        self._keep(float(value))
        self.updates = 0
        self.rejections = 0

    @property
    def value(self) -> float:
        """The learned value."""
        return self._value

    @value.setter
    def value(self, value: float) -> None:
        self.filter.x = [value]
        self._keep(value)

    def _keep(self, value: float) -> None:
        """The value read, and what depends on it."""
        self._value = value
        self._in = self._in_band(value)
        self._used = value if self._in else self._fallback()

    def _in_band(self, value: float) -> bool:
        raise NotImplementedError

    def _fallback(self) -> float:
        """What is used while the learned value is outside its band."""
        raise NotImplementedError

    @property
    def in_band(self) -> bool:
        """The learned value is inside its plausible band."""
        return self._in

    @property
    def used(self) -> float:
        """The learned value while inside its band, else the configured one."""
        return self._used

    @property
    def P(self) -> float:
        """The value's variance."""
        return self.filter.P_floats[0][0]

    @P.setter
    def P(self, value: float) -> None:
        self.filter.P = [[value]]

    @property
    def stddev(self) -> float:
        return math.sqrt(self.filter.P_floats[0][0])

    def predict(self, dt: float) -> None:
        if self.filter.P_floats[0][0] > 0.0:
            self.filter.predict(Q=[[self.q * dt]], check=False)

    def _correct(self, z: float, H: float, R: float, c: float = 0.0) -> bool:
        """The Kalman step on z = H value + c (S = H P H + R), unless the gate
        refuses y^2 > gate S (counted) or the step fails; True when applied."""
        try:
            applied = self.filter.update([z], H=[[H]], c=[c], R=[[R]], check=False)
        except ValueError:
            return False
        if not applied:
            self.rejections += 1
            return False
        self._keep(self.filter.x_floats[0])
        self.updates += 1
        return True


class RollingRadius(_ScalarRandomWalk):
    """Effective rolling radius of one axle (m), a random walk learned from free rolling."""

    def __init__(self, nominal: float, rel_stddev: float, rel_process_noise: float,
                 band: float, gate: float):
        self.nominal = float(nominal)
        super().__init__(nominal, rel_stddev * nominal, rel_process_noise * nominal,
                         band, gate)

    def _in_band(self, value: float) -> bool:
        return abs(value / self.nominal - 1.0) <= self.band

    def _fallback(self) -> float:
        """The configured radius."""
        return self.nominal

    def update(self, v: float, omega: float, slip: float, speed_var: float) -> bool:
        """One free-rolling sample: ground speed v (variance ``speed_var``), axle-mean
        wheel speed omega (rad/s), predicted slip ``slip``. True when applied."""
        if not self.P > 0.0:
            return False
        H = omega * speed_factor(slip)
        return self._correct(v, H, speed_var)


class SlipStiffnessScale(_ScalarRandomWalk):
    """Common scale c of the configured slip stiffnesses, from the sum of the axle loads."""

    def __init__(self, stddev: float, process_noise: float, band: float, gate: float):
        super().__init__(1.0, stddev, process_noise, band, gate)
        #: dc/d(ln m): how the learned scale follows the mass it is given
        #: (:meth:`update`; the CG's mass consider term)
        self.mass_sensitivity = 0.0

    def _in_band(self, value: float) -> bool:
        return 1.0 / self.band <= value <= self.band

    def _fallback(self) -> float:
        """1: the configured stiffnesses."""
        return 1.0

    def update(self, weight: float, forces, slips, stiffnesses, rolling_resistance: float,
               slip_vars, weight_var: float) -> bool:
        """One loaded sample: ``weight`` = m g cos(theta) (variance ``weight_var``),
        axle forces from torque, slips and their variances, configured C_x. True when applied.

        The scale that makes this sample's loads add up to the weight is solved
        for (:func:`solve_scale`; h(c) is monotone), and that value is the
        measurement of a linear Kalman step, its variance the sample's noise
        carried through :math:`1/H^2`. (An extended step on h(c) itself
        overshoots: 1/(c C s + f) is strongly curved.)
        """
        if not self.P > 0.0:
            return False
        c, H = solve_scale(weight, forces, slips, stiffnesses, rolling_resistance)
        if c is None:
            return False
        f = rolling_resistance
        R = weight_var
        for F, s, C, s_var in zip(forces, slips, stiffnesses, slip_vars):
            den = c * C * s + f
            dF_ds = F * c * C / (den * den)
            R += dF_ds * dF_ds * s_var
        P_prior = self.P
        if not self._correct(c, 1.0, R / (H * H)):
            return False
        # the sensitivity to the mass through the weight, carried by the same step:
        # dc/d(ln m) <- (1 - K) dc/d(ln m) + K dz/d(ln m), dz/d(ln m) = W / h'(c)
        gain = 1.0 - self.P / P_prior
        self.mass_sensitivity += gain * (weight / H - self.mass_sensitivity)
        return True


class TyreFriction(_ScalarRandomWalk):
    r"""The tyre curve's bend, :math:`u = 1/\mu^2` (:class:`TyreFriction` in the module
    docstring), from the sum of the axle loads where the slips leave the linear window.

    ``friction`` = inf is the linear tyre (u = 0, nothing learned).
    """

    def __init__(self, friction: float, stddev: float, process_noise: float, band: float,
                 gate: float):
        self.prior = 0.0 if math.isinf(friction) else 1.0 / (friction * friction)
        learn = stddev > 0.0 and self.prior > 0.0
        # the friction's stddev and process noise carried to u = 1/mu^2: du = -2 u^1.5 dmu
        k = 2.0 * self.prior ** 1.5
        super().__init__(self.prior, k * stddev if learn else 0.0,
                         k * process_noise if learn else 0.0, band, gate)

    @property
    def friction(self) -> float:
        """The learned peak friction coefficient mu (inf: no bend)."""
        return 1.0 / math.sqrt(self.value) if self.value > 0.0 else math.inf

    @property
    def friction_stddev(self) -> float:
        """Its stddev, carried from u: sigma_u / (2 u^1.5)."""
        return self.stddev / (2.0 * self.value ** 1.5) if self.value > 0.0 else math.inf

    def _in_band(self, value: float) -> bool:
        """Its friction inside the band (u within the prior's u times band^-2 .. band^2)."""
        if self.prior == 0.0:
            return value == 0.0
        return self.prior / self.band ** 2 <= value <= self.prior * self.band ** 2

    def _fallback(self) -> float:
        """The prior's u."""
        return self.prior

    def update(self, weight: float, forces, slips, stiffnesses, rolling_resistance: float,
               slip_vars, weight_var: float) -> bool:
        r"""One sample beyond the linear window: ``weight`` = m g cos(theta) (variance
        ``weight_var``), axle forces from torque, slips and their variances, the
        axles' stiffnesses :math:`c C_{xi}`. True when applied.

        Extended Kalman step on
        :math:`h(u) = \sum_i F_i / (C_i s_i / (1 + q_i u) + f)`,
        :math:`q_i = (C_i s_i)^2 / 4`, nearly linear in u (the rolling
        resistance is small against :math:`C_i s_i` here):
        :math:`H = \sum_i F_i C_i s_i q_i / ((1 + q_i u)^2 d_i^2)`.
        """
        if not self.P > 0.0:
            return False
        u, f = self.value, rolling_resistance
        h = H = 0.0
        R = weight_var
        for F, s, C, s_var in zip(forces, slips, stiffnesses, slip_vars):
            if F * s <= 0.0:
                return False
            x = C * s
            q = 0.25 * x * x
            e = 1.0 + q * u
            d = x / e + f
            if d * F <= 0.0:
                return False
            h += F / d
            H += F * x * q / (e * e * d * d)
            dF_ds = F * C * (1.0 - q * u) / (e * e * d * d)
            R += dF_ds * dF_ds * s_var
        if not H > 0.0:
            return False
        return self._correct(weight, H, R, c=h - H * u)   # h linearised at u


#: :func:`solve_scale`'s numerics, not tunings (the root is found far more precisely
#: than the data know c): at most this many Newton steps, stopped at a relative step
#: below NEWTON_RTOL; the root is accepted when the loads add up to the weight within
#: ROOT_RTOL; a step beyond SCALE_MAX (stiffnesses 1000x the configured) has no root
NEWTON_STEPS = 30
NEWTON_RTOL = 1e-9
ROOT_RTOL = 1e-6
SCALE_MAX = 1e3


def solve_scale(weight: float, forces, slips, stiffnesses, rolling_resistance: float,
                iterations: int = NEWTON_STEPS):
    r"""(c, dh/dc) with :math:`\sum_i F_i / (c C_i s_i + f) = W`, or (None, None).

    Each term falls monotonically, and is convex, in c where its denominator has
    the sign of its force (:math:`c > c_{min}`), so Newton's method converges
    (monotonically once left of the root); no root above :math:`c_{min}` (the
    loads cannot add up to W with a linear tyre) gives None.
    """
    f = rolling_resistance
    terms = list(zip(forces, slips, stiffnesses))
    c_min = 0.0
    for F, s, C in terms:
        if F * s <= 0.0:
            return None, None
        if s < 0.0:                       # braking: den = c C s + f < 0 needs c > f / (C |s|)
            c_min = max(c_min, f / (C * -s))

    def h_and_slope(c):
        h = H = 0.0
        for F, s, C in terms:
            den = c * C * s + f
            h += F / den
            H -= F * C * s / (den * den)
        return h, H

    c = max(1.0, 2.0 * c_min + 1e-9)
    for _ in range(iterations):
        h, H = h_and_slope(c)
        c_new = c - (h - weight) / H
        if c_new > SCALE_MAX:
            return None, None
        if c_new <= c_min:
            c_new = 0.5 * (c + c_min)
        if abs(c_new - c) < NEWTON_RTOL * c:
            c = c_new
            break
        c = c_new
    h, H = h_and_slope(c)
    if not abs(h - weight) <= ROOT_RTOL * abs(weight) or not H < 0.0:
        return None, None
    return c, H
