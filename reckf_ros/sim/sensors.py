"""Sensor models: sample the simulator's truth onto the bag's topics.

Deterministic: every noise stream comes from ``numpy.random.SeedSequence(seed)``
spawned into one child per sensor, so a seed fixes every byte, and changing
one sensor's settings leaves the other sensors' noise unchanged.

Time: all sample instants lie on the truth's 1 ms record grid and are kept
as integer nanoseconds ``start_ns + k * 1 ms`` (no float drift). The bag's
header stamps and log times are these instants.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reckf_ros.sim.vehicle import Truth

#: bag time of simulation t = 0: 2023-11-14T22:13:20Z (fixed, so bags are
#: reproducible; far from 0 so no stamp reads as 'unset')
DEFAULT_START_NS = 1_700_000_000 * 1_000_000_000

TOPIC_ORDER = ('imu', 'wheel_torque', 'wheel_speed', 'velocity',
               'ground_truth/mass', 'ground_truth/front_axle_distance')


@dataclass(frozen=True)
class SensorConfig:
    """Rates (Hz), offsets (s, from the IMU grid) and noise (1-sigma)."""

    imu_rate: float = 100.0
    wheel_rate: float = 100.0           # both JointState topics (one motor-controller frame)
    wheel_offset: float = 0.003         # wheel messages 3 ms after the IMU ones
    velocity_rate: float = 50.0
    velocity_offset: float = 0.0
    truth_rate: float = 10.0
    imu_noise: float = 0.15             # m/s^2, true white noise (filter is told 0.10)
    imu_bias: float = 0.0               # m/s^2, constant accelerometer bias (x)
    #: rad of body pitch per m/s^2 of load transfer (IMU on the sprung mass:
    #: squat nose-up when accelerating, dive when braking); 0: IMU stays level
    imu_pitch_gradient: float = 0.0
    wheel_speed_noise: float = 0.005    # rad/s
    torque_noise: float = 1.0           # N m
    speed_noise: float = 0.02           # m/s
    start_ns: int = DEFAULT_START_NS


def _indices(n: int, record_dt: float, rate: float, offset: float) -> np.ndarray:
    period = 1.0 / (rate * record_dt)
    off = offset / record_dt
    if abs(period - round(period)) > 1e-9 or abs(off - round(off)) > 1e-9:
        raise ValueError(f'rate {rate} Hz / offset {offset} s not on the {record_dt} s grid')
    return np.arange(int(round(off)), n, int(round(period)))


def sample(truth: Truth, cfg: SensorConfig = SensorConfig(), seed: int = 1) -> dict:
    """Noisy measurements: ``{topic: {'t_ns': int64 (N,), field: array}}``.

    Topics (relative names): imu (ax, ay, az), wheel_torque (effort (N, 4)),
    wheel_speed (velocity (N, 4)), velocity (vx), ground_truth/mass (data),
    ground_truth/front_axle_distance (data). Each entry also carries the
    truth index ``k`` of every sample.
    """
    n = len(truth)
    rdt = truth.record_dt
    step_ns = int(round(rdt * 1e9))
    rng_imu, rng_ws, rng_tq, rng_v = (np.random.default_rng(s)
                                      for s in np.random.SeedSequence(seed).spawn(4))
    g = truth.vehicle.gravity
    cos_t = 1.0 / np.sqrt(1.0 + truth.grade ** 2)
    out = {}

    def stamp(k):
        return cfg.start_ns + k.astype(np.int64) * step_ns

    k = _indices(n, rdt, cfg.imu_rate, 0.0)
    noise = rng_imu.standard_normal((len(k), 3)) * cfg.imu_noise
    # body pitch follows the (lagged) load transfer dF = m h a / L, quasi-static
    p = truth.vehicle
    pitch = cfg.imu_pitch_gradient * truth.load_transfer[k] * p.wheelbase / (p.mass * p.cg_height)
    out['imu'] = dict(k=k, t_ns=stamp(k),
                      ax=truth.specific_force[k] + g * np.sin(pitch) + cfg.imu_bias + noise[:, 0],
                      ay=noise[:, 1],
                      az=g * cos_t + noise[:, 2])
    k = _indices(n, rdt, cfg.wheel_rate, cfg.wheel_offset)
    out['wheel_torque'] = dict(k=k, t_ns=stamp(k), effort=truth.torque[k]
                               + rng_tq.standard_normal((len(k), 4)) * cfg.torque_noise)
    out['wheel_speed'] = dict(k=k, t_ns=stamp(k), velocity=truth.omega[k]
                              + rng_ws.standard_normal((len(k), 4)) * cfg.wheel_speed_noise)
    k = _indices(n, rdt, cfg.velocity_rate, cfg.velocity_offset)
    out['velocity'] = dict(k=k, t_ns=stamp(k), vx=truth.v[k]
                           + rng_v.standard_normal(len(k)) * cfg.speed_noise)
    k = _indices(n, rdt, cfg.truth_rate, 0.0)
    out['ground_truth/mass'] = dict(k=k, t_ns=stamp(k),
                                    data=np.full(len(k), truth.vehicle.mass))
    out['ground_truth/front_axle_distance'] = dict(
        k=k, t_ns=stamp(k), data=np.full(len(k), truth.vehicle.front_axle_distance))
    return out
