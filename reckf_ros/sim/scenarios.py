"""Named scenarios: vehicle, powertrain, driver inputs, road and sensors.

``SCENARIOS[name]`` (or :func:`get`) gives a :class:`Scenario`; ``simulate
--list`` prints them. The two fixtures reproduce the paper's virtual tests
(Section 4) on the Table 3 vehicle:

``acceleration``
    start at 1 km/h, 40 % throttle on all four in-wheel motors (pedal ramped
    in over 0.3 s: 160 N m per wheel, ~530 N m/s at most), 12 s, flat road.
    Gives ~1.45 m/s^2 falling to ~1.36 m/s^2 as drag grows; ends ~62 km/h.
``deceleration``
    start at 80 km/h, coast (no torque) for 1 s, then a 1600 N m total
    friction-brake torque ramped in over 0.3 s and split 65/35 front/rear
    (a fixed brake-force distribution: front and rear torques and slips
    differ), ~4.2 m/s^2; the run ends at the first 0.1 s mark after the
    speed drops below 2.5 m/s (~6 s).

Variants (acceleration manoeuvre unless stated):

``loaded``     1500 kg, a = 1.25 m (luggage/passengers behind the CG).
``grade``      5 % uphill (theta = atan 0.05): the accelerometer reads
               g sin(theta) ~ 0.49 m/s^2 on top of dv/dt.
``noisy_imu``  accelerometer noise sigma 0.5 m/s^2 and a 0.05 m/s^2 bias.
``pitch``      the ``pitch`` effect: IMU on the sprung body, 1.5 deg/g.

``drive`` (:data:`DRIVE_PLAN`, :data:`DRIVE_ROAD`): ~145 s of mixed driving
with every effect of :mod:`reckf_ros.sim.effects` on: coasting, throttle at
15-60 %, cruising, friction braking at 700-2200 N m and motor (regenerative)
braking, a stop of 12 s during which 250 kg of cargo is put in over the rear
axle (0.8 m high: a 1270 -> 1520 kg, 1.015 -> 1.327 m, h 0.55 -> 0.591 m),
then driving on; the grade follows the distance between -6 % and +6 % (level
where it stops). ``deceleration_pitch`` and ``deceleration_bias``: the
deceleration test with the ``pitch`` or the ``bias`` effect alone.

``turns`` (:data:`TURNS_PLAN`): ~110 s on a level road with the two-track
model of :mod:`reckf_ros.sim.turning` (a plan that steers selects it): two
lane changes, a long curve at 3.5 m/s^2 while coasting, braking in it,
S-bends under throttle, accelerating out of a right-hand curve, straights;
every effect but ``grade``; a gyro with a per-run bias; the steering joints
in the wheel_speed JointState.

Any scenario takes other effects (``Scenario.with_effects``; ``simulate
--with / --without / --effects``); ``grade`` needs the drive's road.

Every scenario's accelerometer noise is larger than the 0.10 m/s^2 the
params file tells the filter (the paper's 'unknown measurement noise').
"""
from __future__ import annotations

import math

from dataclasses import dataclass, field, replace

from reckf_ros.sim import effects as fx
from reckf_ros.sim.chassis import Chassis
from reckf_ros.sim.drive import LoadChange
from reckf_ros.sim.driver import DrivePlan, Phase
from reckf_ros.sim.road import GradeProfile
from reckf_ros.sim.sensors import SensorConfig
from reckf_ros.sim.vehicle import Manoeuvre, Powertrain, VehicleParams

DEFAULT_SEED = 1


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    v0: float                                  # initial speed, m/s
    duration: float                            # s (upper bound when stop_speed is set)
    manoeuvre: Manoeuvre
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    powertrain: Powertrain = field(default_factory=Powertrain)
    grade: float = 0.0                         # rise/run, uphill positive
    stop_speed: float | None = None            # m/s: end the run below this speed
    sensors: SensorConfig = field(default_factory=SensorConfig)
    effects: frozenset = frozenset()           # names of reckf_ros.sim.effects
    gyro: bool = False                         # IMU carries angular velocity
    plan: DrivePlan | None = None              # a phased drive (then manoeuvre unused)
    road: GradeProfile | None = None           # grade along the distance (drive)
    load: LoadChange | None = None             # cargo put in at the stop (drive)
    #: track widths, yaw/roll, cornering tyres: used when the plan steers (turns)
    chassis: Chassis | None = None

    def __post_init__(self):
        unknown = set(self.effects) - fx.KNOWN
        if unknown:
            raise ValueError(f'unknown effects {sorted(unknown)}')
        if 'grade' in self.effects and self.road is None:
            raise ValueError(f'the grade effect needs a road profile; scenario '
                             f'{self.name!r} has none (its grade is constant: '
                             f'{self.grade:g})')

    def with_(self, **kw) -> 'Scenario':
        return replace(self, **kw)

    def with_effects(self, effects) -> 'Scenario':
        return replace(self, effects=frozenset(effects))

    @property
    def true_vehicle(self) -> VehicleParams:
        """The simulated vehicle (``vehicle`` is the nominal one params.yaml states)."""
        return fx.true_vehicle(self.vehicle, self.effects)

    @property
    def sensor_config(self) -> SensorConfig:
        return fx.sensors(self.sensors, self.effects, self.gyro)

    @property
    def chassis_params(self) -> Chassis:
        return Chassis() if self.chassis is None else self.chassis

    @property
    def road_profile(self) -> GradeProfile:
        if self.road is not None and 'grade' in self.effects:
            return self.road
        return GradeProfile()

    def summary(self) -> str:
        v, man = self.vehicle, self.manoeuvre
        parts = [f'm={v.mass:g} kg', f'a={v.front_axle_distance:g} m',
                 f'v0={self.v0 * 3.6:g} km/h', f'duration<={self.duration:g} s']
        if man.throttle:
            parts.append(f'throttle={man.throttle:.0%} from {man.throttle_start:g} s')
        if man.brake_torque:
            parts.append(f'brake={man.brake_torque:g} N m from {man.brake_start:g} s, '
                         f'front share {self.powertrain.brake_front_share:.0%}')
        if self.grade:
            parts.append(f'grade={self.grade:.0%}')
        if self.stop_speed is not None:
            parts.append(f'stop below {self.stop_speed:g} m/s')
        if self.plan is not None:
            parts.append(f'{len(self.plan.phases)} phases')
        if self.load is not None:
            parts.append(f'+{self.load.mass:g} kg at the stop')
        s = self.sensor_config
        parts.append(f'imu sigma={s.imu_noise:g} bias={s.imu_bias:g} m/s^2')
        if s.pitch is not None:
            parts.append(f'imu pitch {math.degrees(s.pitch.pitch_gradient) * 9.81:g} deg/g')
        if self.effects:
            parts.append('effects: ' + ','.join(sorted(self.effects)))
        return ', '.join(parts)


_ACCEL = Manoeuvre(throttle=0.40, throttle_start=0.0, throttle_ramp=0.3)
_BRAKE = Manoeuvre(brake_torque=1600.0, brake_start=1.0, brake_ramp=0.3)

SCENARIOS: dict[str, Scenario] = {}


def register(s: Scenario) -> Scenario:
    SCENARIOS[s.name] = s
    return s


register(Scenario(
    'acceleration',
    "paper Sec. 4.1: 1 km/h start, 40 % throttle, four-wheel drive, 12 s",
    v0=1.0 / 3.6, duration=12.0, manoeuvre=_ACCEL))
register(Scenario(
    'deceleration',
    "paper Sec. 4.2: 80 km/h, coast 1 s, then braking 65/35 front/rear to ~4.2 m/s^2",
    v0=80.0 / 3.6, duration=8.0, manoeuvre=_BRAKE, stop_speed=2.5))
register(Scenario(
    'loaded',
    "acceleration manoeuvre, 1500 kg with the CG moved back to a = 1.25 m",
    v0=1.0 / 3.6, duration=12.0, manoeuvre=_ACCEL,
    vehicle=VehicleParams(mass=1500.0, front_axle_distance=1.25)))
register(Scenario(
    'grade',
    "acceleration manoeuvre on a 5 % uphill grade",
    v0=1.0 / 3.6, duration=12.0, manoeuvre=_ACCEL, grade=0.05))
register(Scenario(
    'noisy_imu',
    "acceleration manoeuvre, accelerometer sigma 0.5 m/s^2 and bias 0.05 m/s^2",
    v0=1.0 / 3.6, duration=12.0, manoeuvre=_ACCEL,
    sensors=SensorConfig(imu_noise=0.5, imu_bias=0.05)))
register(Scenario(
    'pitch',
    "acceleration manoeuvre, IMU on the body with 1.5 deg/g of pitch (squat)",
    v0=1.0 / 3.6, duration=12.0, manoeuvre=_ACCEL, effects=frozenset({'pitch'})))
register(Scenario(
    'deceleration_pitch',
    "deceleration test, IMU on the body with 1.5 deg/g of pitch (dive)",
    v0=80.0 / 3.6, duration=8.0, manoeuvre=_BRAKE, stop_speed=2.5,
    effects=frozenset({'pitch'})))
register(Scenario(
    'deceleration_bias',
    "deceleration test, accelerometer bias 0.05 m/s^2",
    v0=80.0 / 3.6, duration=8.0, manoeuvre=_BRAKE, stop_speed=2.5,
    effects=frozenset({'bias'})))

# The mixed drive. Levels: throttle as the pedal fraction (40 % ~ 1.45 m/s^2
# at 1270 kg), brakes as total torque (1000 N m ~ 2.5 m/s^2 at 1270 kg).
KMH = 1.0 / 3.6
DRIVE_PLAN = DrivePlan(phases=(
    Phase('cruise', 6.0),                                   # 43 km/h
    Phase('coast', 4.0),
    Phase('throttle', 15.0, 0.25, until=65 * KMH),
    Phase('cruise', 8.0),
    Phase('brake', 8.0, 700.0, until=35 * KMH),
    Phase('throttle', 15.0, 0.55, until=80 * KMH),
    Phase('cruise', 8.0),
    Phase('coast', 4.0),
    Phase('regen', 8.0, -600.0, until=45 * KMH),
    Phase('throttle', 12.0, 0.15, until=55 * KMH),
    Phase('cruise', 6.0),
    Phase('stop', 15.0, 1300.0, hold=12.0),                 # load change in the hold
    Phase('throttle', 15.0, 0.40, until=50 * KMH),
    Phase('cruise', 6.0),
    Phase('throttle', 15.0, 0.60, until=85 * KMH),
    Phase('cruise', 6.0),
    Phase('coast', 4.0),
    Phase('brake', 8.0, 2200.0, until=35 * KMH),
    Phase('throttle', 12.0, 0.20, until=50 * KMH),
    Phase('cruise', 6.0),
    Phase('brake', 8.0, 1000.0, until=20 * KMH),
    Phase('throttle', 12.0, 0.30, until=50 * KMH),
    Phase('coast', 4.0),
))
#: grade (rise/run) against distance (m); level around the stop
DRIVE_ROAD = GradeProfile(knots=(
    (0.0, 0.0), (80.0, 0.0), (200.0, 0.04), (350.0, 0.04), (500.0, -0.02),
    (600.0, -0.02), (800.0, 0.06), (900.0, 0.06), (1080.0, 0.0),
    (1260.0, 0.0), (1440.0, -0.06), (1560.0, -0.06), (1800.0, 0.02),
    (1950.0, 0.02), (2050.0, 0.0)))

register(Scenario(
    'drive',
    "mixed drive with every real-sensor effect: coast, accelerate, cruise, brake, "
    "a 12 s stop with 250 kg loaded over the rear axle, grade -6 .. +6 %",
    v0=12.0, duration=400.0, manoeuvre=Manoeuvre(), plan=DRIVE_PLAN, road=DRIVE_ROAD,
    load=LoadChange(), effects=fx.ALL, gyro=True))

# The drive with turns (two-track model, level road). ``lateral``: the
# driver's target lateral acceleration, m/s^2, positive to the left.
TURNS_PLAN = DrivePlan(phases=(
    Phase('cruise', 6.0),                                            # 54 km/h, straight
    Phase('throttle', 10.0, 0.30, until=80 * KMH),
    Phase('cruise', 4.0),
    Phase('cruise', 1.2, lateral=2.5, steer_ramp=0.6),               # lane change
    Phase('cruise', 1.6, lateral=-2.5, steer_ramp=1.2),
    Phase('cruise', 1.2, lateral=0.0, steer_ramp=0.6),
    Phase('cruise', 5.0),
    Phase('coast', 12.0, lateral=3.5, steer_ramp=2.0),               # long curve, coasting
    Phase('brake', 5.0, 1000.0, until=40 * KMH, lateral=3.0, steer_ramp=1.0),  # braking in it
    Phase('cruise', 3.0, lateral=0.0, steer_ramp=1.5),
    Phase('cruise', 4.0),
    Phase('throttle', 3.0, 0.25, lateral=3.0, steer_ramp=1.0),      # S-bends under throttle
    Phase('throttle', 3.0, 0.25, lateral=-3.0, steer_ramp=1.5),
    Phase('throttle', 3.0, 0.25, lateral=3.0, steer_ramp=1.5),
    Phase('throttle', 2.0, 0.25, lateral=0.0, steer_ramp=1.0),
    Phase('cruise', 4.0),
    Phase('brake', 4.0, 800.0, until=45 * KMH),
    Phase('cruise', 5.0, lateral=-3.5, steer_ramp=1.5),             # right-hand curve
    Phase('throttle', 3.0, 0.50, lateral=-2.5, steer_ramp=0.5),     # accelerating out
    Phase('throttle', 6.0, 0.50, until=80 * KMH, lateral=0.0, steer_ramp=3.0),
    Phase('cruise', 6.0),
    Phase('cruise', 1.0, lateral=-3.0, steer_ramp=0.5),             # fast lane change
    Phase('cruise', 1.4, lateral=3.0, steer_ramp=1.0),
    Phase('cruise', 1.0, lateral=0.0, steer_ramp=0.5),
    Phase('brake', 5.0, 1200.0, until=40 * KMH),                    # straight braking
    Phase('cruise', 12.0),
))

register(Scenario(
    'turns',
    "drive with curves on the two-track model: lane changes, a long 3.5 m/s^2 curve "
    "coasting, braking in it, S-bends under throttle, accelerating out of a curve; "
    "body IMU with roll and pitch, gyro with a bias, steering joints",
    v0=15.0, duration=400.0, manoeuvre=Manoeuvre(), plan=TURNS_PLAN,
    effects=fx.ALL - {'grade'}, gyro=True, chassis=Chassis()))

#: scenarios committed as fixture bags under bags/<name>
FIXTURES = ('acceleration', 'deceleration')


def names() -> list[str]:
    return list(SCENARIOS)


def get(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(f'unknown scenario {name!r}; known: {", ".join(SCENARIOS)}') from None
