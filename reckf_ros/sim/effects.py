"""Real-sensor and real-vehicle effects, each one switchable by name.

A scenario carries a set of effect names (the ``drive`` has all of them,
the paper's fixtures none); ``simulate --effects / --with / --without``
changes it. Vehicle effects make the *simulated* vehicle differ from the
nominal one the bag's ``params.yaml`` states (what a user would configure);
sensor effects change what the sensors report. The true values go to the
bag's ``truth.yaml`` and to the ground-truth topics, never to params.yaml.

=========== ================================================================
name        effect (on)
=========== ================================================================
pitch       IMU on the sprung body: 1.5 deg/g of pitch from the load
            transfer, 1.5 Hz / zeta 0.5 pitch mode (:mod:`.body`); the
            gyro's ``angular_velocity.y`` carries the pitch rate
settle      the cargo of a load change settles the body (rear springs):
            static nose-up pitch the IMU reads as g sin(phi) (needs pitch;
            off: the IMU is re-levelled after loading)
bias        accelerometer bias +0.05 m/s^2 on x
outliers    1 % of the IMU, wheel-torque and wheel-speed messages off by
            20-100 sigma (random sign; one value per message)
radius      effective rolling radius 1.5 % below ``wheel_radius`` (worn,
            warm-soft tyre): wheel speed = v (1 + s) / R_eff; the torque
            lever stays ``wheel_radius``
stiffness   the tyres' slip stiffness 20 % below the configured one (both axles)
rolling     rolling resistance 30 % above the configured one (0.0156 for 0.012)
drag        drag coefficient 15 % above the configured one (0.345 for 0.30)
grade       road grade following the distance, -6 % ... +6 % (drive only;
            off: a level road)
tyre_load   load-sensitive tyres: the slip stiffness per load grows as
            (F_z / mean wheel load)^0.2 (Pacejka's 205/60 R15 reference tyre:
            +0.22); params.yaml keeps ``tyre_load_sensitivity`` 0. Not in
            ``all`` (the drive's set): asked for by name
gyro_bias   the gyro's constant bias per axis, drawn per run uniform in +-0.05
            deg/s (the turns' gyro always has one; :func:`.sensors.gyro_bias`).
            Not in ``all``
tyre_radius the effective rolling radius shrinks with the load: 1.6e-6 of itself
            per newton above the static wheel load (the magic formula's R_e
            slope near the nominal load, 0.1 of the deflection at
            C_z = 210 kN/m, R = 0.31 m); straight-line and drive models;
            params.yaml keeps ``tyre_radius_compliance`` 0. Not in ``all``
=========== ================================================================

With ``pitch`` off and ``grade`` on the gyro still reads the road's pitch
rate v kappa (plus noise); with both off, noise only.
"""
from __future__ import annotations

from dataclasses import replace

from reckf_ros.sim.body import Suspension
from reckf_ros.sim.sensors import SensorConfig
from reckf_ros.sim.vehicle import VehicleParams

EFFECTS = {
    'pitch': 'IMU on the sprung body, 1.5 deg/g, 1.5 Hz / zeta 0.5 pitch mode; '
             'gyro y = pitch rate',
    'settle': 'cargo settles the body: static nose-up pitch after the load change',
    'bias': 'accelerometer bias +0.05 m/s^2',
    'outliers': '1 % of IMU, torque, wheel-speed messages off by 20-100 sigma',
    'radius': 'effective rolling radius 1.5 % below wheel_radius (lever unchanged)',
    'stiffness': 'tyre slip stiffness 20 % below the configured',
    'rolling': 'rolling resistance 30 % above the configured',
    'drag': 'drag coefficient 15 % above the configured',
    'grade': 'road grade along the distance, -6 % .. +6 % (drive only)',
    'tyre_load': 'load-sensitive tyres, slip stiffness per load x (F_z / mean)^0.2 '
                 '(not in "all")',
    'gyro_bias': 'gyro bias per axis drawn per run, up to 0.05 deg/s (not in "all"; '
                 'turns always has one)',
    'tyre_radius': 'rolling radius shrinks 1.6e-6 of itself per N of load above static '
                   '(not in "all"; not in turns)',
}
KNOWN = frozenset(EFFECTS)
#: the drive's set, "all": every effect but the ones asked for by name
ALL = KNOWN - {'tyre_load', 'tyre_radius', 'gyro_bias'}

ACCEL_BIAS = 0.05          # m/s^2
OUTLIER_FRACTION = 0.01
RADIUS_FACTOR = 0.985      # R_eff / wheel_radius
STIFFNESS_FACTOR = 0.80
ROLLING_FACTOR = 1.30
DRAG_FACTOR = 1.15
TYRE_LOAD_SENSITIVITY = 0.2
TYRE_RADIUS_COMPLIANCE = 1.6e-6     # 1/N


def parse(text: str) -> frozenset:
    """'pitch,bias' -> {'pitch', 'bias'}; 'all' and 'none' as said."""
    text = text.strip()
    if text == 'all':
        return ALL
    if text in ('none', ''):
        return frozenset()
    names = frozenset(n.strip() for n in text.split(',') if n.strip())
    unknown = sorted(names - KNOWN)
    if unknown:
        raise ValueError(f'unknown effect(s) {", ".join(unknown)}; known: {", ".join(EFFECTS)}')
    return names


def true_vehicle(nominal: VehicleParams, effects) -> VehicleParams:
    """The simulated vehicle: the nominal one with the vehicle effects applied."""
    kw = {}
    if 'radius' in effects:
        kw['rolling_radius'] = nominal.wheel_radius * RADIUS_FACTOR
    if 'stiffness' in effects:
        kw['slip_stiffness_front'] = nominal.slip_stiffness_front * STIFFNESS_FACTOR
        kw['slip_stiffness_rear'] = nominal.slip_stiffness_rear * STIFFNESS_FACTOR
    if 'rolling' in effects:
        kw['rolling_resistance'] = nominal.rolling_resistance * ROLLING_FACTOR
    if 'drag' in effects:
        kw['drag_coefficient'] = nominal.drag_coefficient * DRAG_FACTOR
    if 'tyre_load' in effects:
        kw['tyre_load_sensitivity'] = TYRE_LOAD_SENSITIVITY
    if 'tyre_radius' in effects:
        kw['tyre_radius_compliance'] = TYRE_RADIUS_COMPLIANCE
    return replace(nominal, **kw) if kw else nominal


def sensors(base: SensorConfig, effects, gyro: bool) -> SensorConfig:
    """The sensor configuration with the sensor effects applied."""
    kw = {}
    if 'pitch' in effects:
        kw['pitch'] = Suspension(settle='settle' in effects)
    if 'bias' in effects:
        kw['imu_bias'] = ACCEL_BIAS
    if 'outliers' in effects:
        kw['outlier_fraction'] = OUTLIER_FRACTION
    if gyro or effects:
        kw['gyro'] = True
    if 'gyro_bias' in effects:
        kw['gyro_bias'] = True
    return replace(base, **kw) if kw else base
