"""Sensor models: sample the simulator's truth onto the bag's topics.

Deterministic: every noise stream comes from ``numpy.random.SeedSequence(seed)``
spawned into one child per sensor, so a seed fixes every byte, and changing
one sensor's settings leaves the other sensors' noise unchanged.

Real-sensor effects (:mod:`reckf_ros.sim.effects` switches them): a body
IMU (``pitch``: :mod:`reckf_ros.sim.body`), an accelerometer bias, and
heavy-tailed errors: ``outlier_fraction`` of the IMU, wheel-torque and
wheel-speed messages carry one value off by ``outlier_sigmas`` (uniform,
random sign) times that sensor's noise sigma (the IMU on
``linear_acceleration.x``, a JointState on one random wheel), as a loose
connector or a pothole gives. A scenario with ``gyro`` writes the IMU's
angular velocity (covariance diag(gyro_noise^2)); without it the message
says it carries none (``angular_velocity_covariance[0] = -1``), as the
paper's fixtures.

Time: all sample instants lie on the truth's 1 ms record grid and are kept
as integer nanoseconds ``start_ns + k * 1 ms`` (no float drift). The bag's
header stamps and log times are these instants.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reckf_ros.sim.body import Suspension, body_pitch, imu_kinematics
from reckf_ros.sim.vehicle import Truth

#: bag time of simulation t = 0: 2023-11-14T22:13:20Z (fixed, so bags are
#: reproducible; far from 0 so no stamp reads as 'unset')
DEFAULT_START_NS = 1_700_000_000 * 1_000_000_000

TOPIC_ORDER = ('imu', 'wheel_torque', 'wheel_speed', 'velocity',
               'ground_truth/mass', 'ground_truth/front_axle_distance',
               'ground_truth/cg_height')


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
    #: IMU on the sprung body (squat nose-up when accelerating, dive when
    #: braking, with the suspension's dynamics); None: the IMU stays level
    pitch: Suspension | None = None
    gyro: bool = False                  # write angular_velocity (else marked absent)
    gyro_noise: float = 0.002           # rad/s (0.11 deg/s: a MEMS gyro at 100 Hz)
    gyro_bias: bool = False             # a constant bias per axis, drawn per run (gyro_bias())
    outlier_fraction: float = 0.0       # of the IMU, torque and wheel-speed messages
    outlier_sigmas: tuple = (20.0, 100.0)
    wheel_speed_noise: float = 0.005    # rad/s
    torque_noise: float = 1.0           # N m
    speed_noise: float = 0.02           # m/s
    start_ns: int = DEFAULT_START_NS


GYRO_BIAS_MAX = math.radians(0.05)      # rad/s per axis


def gyro_bias(seed: int) -> np.ndarray:
    """The run's constant gyro bias (x, y, z), rad/s, uniform in +-GYRO_BIAS_MAX, from
    its own stream (child 6 of the seed's SeedSequence: the noise streams are kept)."""
    seq = np.random.SeedSequence(seed).spawn(7)[6]
    return np.random.default_rng(seq).uniform(-GYRO_BIAS_MAX, GYRO_BIAS_MAX, 3)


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
    ground_truth/front_axle_distance, ground_truth/cg_height (data). Each
    entry also carries the truth index ``k`` of every sample; imu has
    ``gyro`` ((N, 3) rad/s) and ``gyro_var`` when ``cfg.gyro``, and every
    topic with outliers ``outliers`` (indices of the spoilt samples).
    """
    n = len(truth)
    rdt = truth.record_dt
    step_ns = int(round(rdt * 1e9))
    # the first four streams are those of every earlier bag (spawn is by index)
    seqs = np.random.SeedSequence(seed).spawn(6)
    rng_imu, rng_ws, rng_tq, rng_v, rng_gyro = (np.random.default_rng(s) for s in seqs[:5])
    out_imu, out_tq, out_ws = seqs[5].spawn(3)
    g = truth.vehicle.gravity
    varying = 'theta' in truth.data           # the drive: road angle along the way
    out = {}

    def stamp(k):
        return cfg.start_ns + k.astype(np.int64) * step_ns

    k = _indices(n, rdt, cfg.imu_rate, 0.0)
    noise = rng_imu.standard_normal((len(k), 3)) * cfg.imu_noise
    if cfg.pitch is None and not varying:
        # level IMU on a constant grade (the paper's fixtures, byte for byte)
        cos_t = 1.0 / np.sqrt(1.0 + truth.grade ** 2)
        fx, fz, wy = truth.specific_force[k], np.full(len(k), g * cos_t), np.zeros(len(k))
        imu = dict(k=k, t_ns=stamp(k), ax=fx + cfg.imu_bias + noise[:, 0], ay=noise[:, 1],
                   az=fz + noise[:, 2])
    else:
        if cfg.pitch is not None:
            phi, phi_dot = body_pitch(truth, cfg.pitch, truth.vehicle)
            phi, phi_dot = phi[k], phi_dot[k]
        else:
            phi = phi_dot = np.zeros(len(k))
        if varying:
            theta, kappa = truth.theta[k], truth.kappa[k]
        else:
            theta, kappa = np.full(len(k), np.arctan(truth.grade)), np.zeros(len(k))
        fx, fz, wy = imu_kinematics(truth.v[k], truth.v_dot[k], theta, kappa, phi, phi_dot, g)
        imu = dict(k=k, t_ns=stamp(k), ax=fx + cfg.imu_bias + noise[:, 0], ay=noise[:, 1],
                   az=fz + noise[:, 2], pitch=phi, pitch_rate=phi_dot)
    if cfg.gyro:
        gyro = rng_gyro.standard_normal((len(k), 3)) * cfg.gyro_noise
        gyro[:, 1] += wy
        if cfg.gyro_bias:
            imu['gyro_bias'] = gyro_bias(seed)
            gyro += imu['gyro_bias']
        imu['gyro'] = gyro
        imu['gyro_var'] = cfg.gyro_noise ** 2
    out['imu'] = imu
    k = _indices(n, rdt, cfg.wheel_rate, cfg.wheel_offset)
    out['wheel_torque'] = dict(k=k, t_ns=stamp(k), effort=truth.torque[k]
                               + rng_tq.standard_normal((len(k), 4)) * cfg.torque_noise)
    out['wheel_speed'] = dict(k=k, t_ns=stamp(k), velocity=truth.omega[k]
                              + rng_ws.standard_normal((len(k), 4)) * cfg.wheel_speed_noise)
    if cfg.outlier_fraction > 0.0:
        _spoil(out['imu'], 'ax', None, cfg.imu_noise, cfg, out_imu)
        _spoil(out['wheel_torque'], 'effort', 4, cfg.torque_noise, cfg, out_tq)
        _spoil(out['wheel_speed'], 'velocity', 4, cfg.wheel_speed_noise, cfg, out_ws)
    k = _indices(n, rdt, cfg.velocity_rate, cfg.velocity_offset)
    out['velocity'] = dict(k=k, t_ns=stamp(k), vx=truth.v[k]
                           + rng_v.standard_normal(len(k)) * cfg.speed_noise)
    k = _indices(n, rdt, cfg.truth_rate, 0.0)
    p = truth.vehicle
    for topic, name, const in (('ground_truth/mass', 'mass', p.mass),
                               ('ground_truth/front_axle_distance', 'front_axle_distance',
                                p.front_axle_distance),
                               ('ground_truth/cg_height', 'cg_height', p.cg_height)):
        data = truth.data[name][k] if name in truth.data else np.full(len(k), float(const))
        out[topic] = dict(k=k, t_ns=stamp(k), data=data)
    return out


def _spoil(entry: dict, key: str, width, sigma: float, cfg: SensorConfig,
           seq: np.random.SeedSequence) -> None:
    """Heavy tails: add +-U(outlier_sigmas) * sigma to ``outlier_fraction`` of the
    samples (one random channel of a ``width``-channel sample). One stream per
    draw, one draw per sample: a shorter run spoils a prefix of the same samples."""
    values = entry[key]
    n = len(values)
    r_hit, r_size, r_sign, r_chan = (np.random.default_rng(s) for s in seq.spawn(4))
    hit = r_hit.random(n) < cfg.outlier_fraction
    lo, hi = cfg.outlier_sigmas
    size = r_size.uniform(lo, hi, n) * sigma * np.where(r_sign.random(n) < 0.5, -1.0, 1.0)
    chan = r_chan.integers(0, width or 1, n)
    values = values.copy()
    idx = np.flatnonzero(hit)
    if width is None:
        values[idx] += size[idx]
    else:
        values[idx, chan[idx]] += size[idx]
    entry[key] = values
    entry['outliers'] = idx
