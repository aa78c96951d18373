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

Every scenario's accelerometer noise is larger than the 0.10 m/s^2 the
params file tells the filter (the paper's 'unknown measurement noise').
"""
from __future__ import annotations

import math

from dataclasses import dataclass, field, replace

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

    def with_(self, **kw) -> 'Scenario':
        return replace(self, **kw)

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
        s = self.sensors
        parts.append(f'imu sigma={s.imu_noise:g} bias={s.imu_bias:g} m/s^2')
        if s.imu_pitch_gradient:
            parts.append(f'imu pitch {math.degrees(s.imu_pitch_gradient) * 9.81:g} deg/g')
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
    v0=1.0 / 3.6, duration=12.0, manoeuvre=_ACCEL,
    sensors=SensorConfig(imu_pitch_gradient=math.radians(1.5) / 9.81)))

#: scenarios committed as fixture bags under bags/<name>
FIXTURES = ('acceleration', 'deceleration')


def names() -> list[str]:
    return list(SCENARIOS)


def get(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(f'unknown scenario {name!r}; known: {", ".join(SCENARIOS)}') from None
