"""Sensors of the turning drive: :func:`reckf_ros.sim.sensors.sample`, then
the IMU in body axes and the steering joints.

Everything but the IMU (wheel torque, wheel speed, velocity, ground truth,
their noise and outliers) is :func:`~reckf_ros.sim.sensors.sample` itself.
The IMU (:mod:`reckf_ros.sim.imu3d`) reads the roll of the turning model and
the suspension pitch of :mod:`reckf_ros.sim.body` (``pitch`` effect; else
none); it writes ``linear_acceleration`` x, y, z and, with a gyro,
``angular_velocity`` x, y, z with white noise (``gyro_noise``) and a
constant bias per axis drawn per run, uniform in +-``sensors.GYRO_BIAS_MAX``
(0.05 deg/s), from its own stream (child 6 of the seed's SeedSequence; the
noise streams are the straight drive's, so a seed fixes every byte).

Steering joints (``chassis.publish_steering``): the wheel_speed JointState
gets the two steering joints after the four wheels, as ros2_control's
joint_state_broadcaster publishes a steered vehicle: ``position`` = the
wheel angles (integrated) and the left/right road-wheel angles (rad,
positive left), ``velocity`` = the wheel speeds and the steering rates.
The steering angle is noise-free (an encoder's quantisation is far below
the tyre slip angles).
"""
from __future__ import annotations

import numpy as np

from reckf_ros.sim.body import body_pitch
from reckf_ros.sim.imu3d import body_rates, specific_force
from reckf_ros.sim.sensors import _indices, _spoil, gyro_bias, sample

def sample_turns(truth, cfg, seed: int, chassis) -> dict:
    out = sample(truth, cfg, seed)
    n, rdt = len(truth), truth.record_dt
    seqs = np.random.SeedSequence(seed).spawn(6)
    rng_imu, rng_gyro = np.random.default_rng(seqs[0]), np.random.default_rng(seqs[4])
    k = out['imu']['k']
    noise = rng_imu.standard_normal((len(k), 3)) * cfg.imu_noise
    if cfg.pitch is not None:
        eps, eps_dot = body_pitch(truth, cfg.pitch, truth.vehicle)
        eps, eps_dot = eps[k], eps_dot[k]
    else:
        eps = eps_dot = np.zeros(len(k))
    roll = truth.roll[k]
    fx, fy, fz = specific_force(truth.ax[k], truth.ay[k], truth.vehicle.gravity, roll, eps)
    imu = dict(k=k, t_ns=out['imu']['t_ns'], ax=fx + cfg.imu_bias + noise[:, 0],
               ay=fy + noise[:, 1], az=fz + noise[:, 2], pitch=eps, pitch_rate=eps_dot,
               roll=roll)
    if cfg.gyro:
        bias = gyro_bias(seed)
        rates = np.stack(body_rates(roll, truth.roll_rate[k], eps, eps_dot,
                                    truth.yaw_rate[k]), axis=1)
        imu['gyro'] = rates + bias + rng_gyro.standard_normal((len(k), 3)) * cfg.gyro_noise
        imu['gyro_var'] = cfg.gyro_noise ** 2
        imu['gyro_bias'] = bias
        imu['gyro_true'] = rates
    if cfg.outlier_fraction > 0.0:
        _spoil(imu, 'ax', None, cfg.imu_noise, cfg, seqs[5].spawn(3)[0])
    out['imu'] = imu
    if chassis.publish_steering:
        ws = out['wheel_speed']
        kw = ws['k']
        angle = np.concatenate([np.zeros((1, 4)),
                                np.cumsum(0.5 * (truth.omega[1:] + truth.omega[:-1]) * rdt,
                                          axis=0)])
        steer = truth.steer_wheels
        rate = np.gradient(steer, rdt, axis=0)
        ws['position'] = np.concatenate([angle[kw], steer[kw]], axis=1)
        ws['velocity'] = np.concatenate([ws['velocity'], rate[kw]], axis=1)
        ws['extra_joints'] = list(chassis.steering_joints)
    return out
