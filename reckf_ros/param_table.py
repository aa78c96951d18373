"""The one table of every parameter the estimators take (no ROS imports).

Every vehicle value is strictly positive, except ``drag_coefficient``,
``frontal_area`` and ``rolling_resistance``, which may be 0 (a model or a
rig without them; the spec allows it): a zero radius, inertia, air density,
wheelbase or CG height is a typo more often than an idealisation, and is
refused.

The nodes declare exactly these (with description and range), ``evaluate
--set`` overrides exactly these, ``simulate`` writes exactly these into a
bag's ``params.yaml``, and the estimator objects read them. One table, so
the three cannot drift apart. What is made of it (typed configs, validation,
params files) is :mod:`reckf_ros.parameters`, which also re-exports these names.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any


MASS = 'mass_node'
CG = 'cg_node'
BOTH = (MASS, CG)

ALGORITHMS = ('reckf', 'ckf')
PITCH_SOURCES = ('auto', 'gyro', 'velocity', 'none')
EXECUTORS = ('events', 'single_threaded')

#: read by the node itself, never by the estimator
NODE_ONLY = ('reorder_window', 'reorder_max_messages', 'executor')

DEFAULT_WHEEL_JOINTS = ['front_left_wheel_joint', 'front_right_wheel_joint',
                        'rear_left_wheel_joint', 'rear_right_wheel_joint']


class Rebuild(enum.Flag):
    """What an estimator rebuilds when a parameter changes (``ParamSpec.rebuild``).

    Every change is re-read (the estimators' configs are rebuilt, the running
    estimate is kept); these flags name what is made anew besides.
    """

    NONE = 0
    #: the estimator's filter, re-seeded with the current estimate and covariance
    #: (its measurement model holds the vehicle values it reads)
    FILTER = enum.auto()
    #: the wheel conditioning (:class:`~reckf_ros.estimators.wheels.WheelInputs`)
    #: reads it: it is configured again, and two estimators share one only when
    #: all of these are equal
    WHEELS = enum.auto()
    #: the tyre calibrators: their learning restarts from the priors
    TYRE = enum.auto()


FILTER, WHEELS, TYRE = Rebuild.FILTER, Rebuild.WHEELS, Rebuild.TYRE


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default, unit, meaning, admissible range, owners,
    what its change rebuilds."""

    name: str
    default: Any
    unit: str
    description: str
    low: float | None = None      # inclusive unless low_open
    high: float | None = None     # inclusive
    nodes: tuple = BOTH
    low_open: bool = False        # True: value must be strictly above low
    rebuild: Rebuild = Rebuild.NONE

    @property
    def kind(self) -> type:
        return type(self.default)


def _p(*args, **kw) -> ParamSpec:
    return ParamSpec(*args, **kw)


_TABLE = [
    # --- the fixed interface (spec) -------------------------------------
    _p('wheel_joints', list(DEFAULT_WHEEL_JOINTS), '',
       'joint names of the four wheels, order front-left, front-right, '
       'rear-left, rear-right', rebuild=WHEELS),
    _p('wheel_radius', 0.31, 'm', 'effective rolling radius R', 0.05, 3.0, low_open=True,
       rebuild=WHEELS | TYRE),
    _p('wheel_inertia', 1.2, 'kg m^2', 'J: one wheel with its motor', 0.0, 100.0, low_open=True,
       rebuild=WHEELS),
    _p('drag_coefficient', 0.30, '', 'C_D', 0.0, 3.0, rebuild=FILTER),
    _p('frontal_area', 2.2, 'm^2', 'A (Table 3)', 0.0, 50.0, rebuild=FILTER),
    _p('air_density', 1.206, 'kg/m^3', 'rho_air', 0.0, 5.0, low_open=True, rebuild=FILTER),
    _p('rolling_resistance', 0.012, '', 'f_roll', 0.0, 0.5, rebuild=FILTER),
    _p('gravity', 9.81, 'm/s^2', 'g', 1.0, 30.0, low_open=True, rebuild=FILTER),
    _p('wheelbase', 2.91, 'm', 'L = a + b (Table 3)', 0.0, 20.0, low_open=True,
       rebuild=FILTER),
    _p('cg_height', 0.55, 'm', 'h: CG height above ground', 0.0, 5.0, low_open=True,
       rebuild=FILTER),
    _p('slip_stiffness_front', 28.0, '1/slip',
       'C_xf in F_x = C_x s F_z (Table 3)', 0.0, 500.0, low_open=True),
    _p('slip_stiffness_rear', 28.0, '1/slip', 'C_xr', 0.0, 500.0, low_open=True),
    _p('imu_pitch_gradient', 0.0, 'rad/(m/s^2)',
       'body pitch per unit longitudinal acceleration at the IMU (squat/dive, '
       'positive nose-up when accelerating); 0 for a road-aligned IMU',
       -0.02, 0.02),
    _p('algorithm', 'reckf', '', "'reckf' (robust embedded CKF) or 'ckf' (baseline)",
       rebuild=FILTER),
    _p('initial_mass', 1270.0, 'kg', 'mass the estimate starts from',
       0.0, 1.0e6, nodes=(MASS,), low_open=True),
    _p('mass_min', 200.0, 'kg', 'smallest mass the estimate may take (its physical range)',
       0.0, 1.0e6, nodes=(MASS,), low_open=True),
    _p('mass_max', 10000.0, 'kg', 'largest mass the estimate may take (its physical range)',
       0.0, 1.0e6, nodes=(MASS,), low_open=True),
    _p('initial_front_axle_distance', 1.455, 'm',
       'a the estimate starts from (must lie inside the wheelbase); mass_node: the a of '
       'the front tyres\' cornering drag m a_y (b/L) sin(delta) (Eq. 15.4, with '
       'steering_joints)', 0.0, 20.0, low_open=True),
    # --- filter tuning (the project's own) --------------------------------
    _p('cubature_rho', 1.5, '',
       'embedded rule free parameter rho (>= 0.5; 1.5 matches the Gaussian '
       'fourth moment)', 0.5, 100.0, rebuild=FILTER),
    _p('robust_bound', math.inf, 'kg',
       'r of Eq. (27) for the mass (in the directions the measurement informs); .inf: '
       'none (the default: measured, r = 150 kg costs the mass on a pitching body and '
       'on outliers more than it gains, docs/validation.md); RECKF keeps Huber\'s weight',
       0.0, math.inf,
       nodes=(MASS,), low_open=True),
    _p('robust_inflation_cap', 0.5, '',
       'RECKF: the robust term removes at most this fraction of the information '
       'an update brings (so weak excitation cannot inflate P); 1 allows all',
       0.0, 1.0, low_open=True),
    _p('robust_huber_k', 2.0, '',
       "RECKF, mass: an innovation beyond this many sigma of the noise seen (the NIS "
       "median's scale) is weighed down by Huber's weight k/|e| (its R raised by |e|/k); "
       ".inf: none", 0.0, math.inf, nodes=(MASS,), low_open=True),
    _p('variance_factor_cap', 100.0, '',
       "RECKF: the published variances are the filter's times the noise scale seen, "
       "max(1, NIS median / its chi-square median), at most this (Eq. S3): a noise or a "
       "model error heavier than told widens the band; 1: the filter's own (the CKF's)",
       1.0, 1.0e6),
    _p('variance_factor_batch', 100, 'updates',
       "RECKF: the noise scale seen is also read from the innovations' means over this "
       "many updates in a row (Eq. S4): a model error that keeps them on one side for "
       "seconds widens the band by the factor the filter's variance is too small by; "
       "0 or 1: per update only", 0, 1000000),
    _p('variance_factor_batch_rate', 0.1, '',
       "RECKF: step of the batch means' running median (Eq. S4), per batch (log scale)",
       0.0, 1.0, low_open=True),
    _p('initial_mass_stddev', 250.0, 'kg', 'sqrt(P0) of the mass filter',
       0.0, 1.0e5, nodes=(MASS,), low_open=True),
    _p('mass_process_noise', 0.5, 'kg/sqrt(s)',
       'random-walk intensity of the mass (Q = q^2 dt)', 0.0, 1.0e4, nodes=(MASS,)),
    _p('accel_noise_stddev', 0.10, 'm/s^2',
       'accelerometer noise the mass filter assumes (R); the true level may differ',
       0.0, 100.0, nodes=(MASS,), low_open=True),
    _p('min_tyre_force', 400.0, 'N',
       'gating: no mass update while the sum of tyre forces is smaller in magnitude',
       0.0, 1.0e6, nodes=(MASS,)),
    _p('cg_robust_bound', 1.0, 'm', 'r of Eq. (27) for the CG filter; .inf disables',
       0.0, math.inf, nodes=(CG,), low_open=True),
    _p('initial_front_axle_distance_stddev', 0.5, 'm', 'sqrt(P0) of the CG filter',
       0.0, 20.0, nodes=(CG,), low_open=True),
    _p('cg_process_noise', 0.002, 'm/sqrt(s)',
       'random-walk intensity of a (Q = q^2 dt)', 0.0, 10.0, nodes=(CG,)),
    _p('load_noise_stddev', 400.0, 'N',
       'noise of the slip-derived axle loads the CG filter assumes (R)',
       0.0, 1.0e6, nodes=(CG,), low_open=True),
    _p('min_slip', 0.001, '', 'gating: slip magnitude of both axles at least this',
       0.0, 1.0, nodes=(CG,)),
    _p('max_slip', 0.08, '', 'gating: slip magnitude beyond this leaves the linear tyre range',
       0.0, 1.0, nodes=(CG,), low_open=True),
    _p('min_speed', 0.5, 'm/s', 'gating: no CG update below this ground speed',
       0.0, 100.0, nodes=(CG,)),
    _p('min_axle_force', 300.0, 'N', 'gating: tyre force magnitude of both axles at least this',
       0.0, 1.0e6, nodes=(CG,)),
    _p('speed_noise_stddev', 0.03, 'm/s',
       'ground-speed sensor noise assumed by the speed observers (CG slips; mass: pitch gain)',
       0.0, 100.0, low_open=True),
    _p('speed_observer_accel_noise', 0.10, 'm/s^2',
       'accelerometer noise the speed observer assumes (as accel_noise_stddev; the '
       'true level may differ)', 0.0, 100.0, nodes=(CG,), low_open=True),
    _p('speed_observer_bias_stddev', 0.05, 'm/s^2',
       'speed observer: initial stddev of the accelerometer offset (bias + g sin grade)',
       0.0, 100.0, nodes=(CG,), low_open=True),
    _p('speed_observer_bias_drift', 0.01, 'm/s^2/sqrt(s)',
       'speed observer: random-walk intensity of that offset', 0.0, 100.0, nodes=(CG,)),
    _p('speed_observer_grade_drift', 0.006, 'm/s^2/sqrt(m)',
       'speed observer: random walk of that offset per metre driven (the grade '
       'changing along the road)', 0.0, 100.0, nodes=(CG,)),
    _p('max_input_age', 0.1, 's',
       'an input older than this (against the IMU stamp) is stale: no update',
       0.0, 60.0, low_open=True),
    _p('max_time_jump', 1.0, 's',
       'a stamp gap larger than this (or any backwards step) restarts the '
       'time handling', 0.0, 3600.0, low_open=True, rebuild=WHEELS),
    _p('wheel_accel_window', 5, 'samples',
       'causal least-squares slope window for dw/dt (>= 2)', 2, 200, rebuild=WHEELS),
    _p('converged_mass_stddev', 25.0, 'kg',
       'diagnostics: converged once stddev is below this', 0.0, 1.0e5,
       nodes=(MASS,), low_open=True),
    _p('converged_cg_stddev', 0.03, 'm',
       'diagnostics: converged once stddev is below this', 0.0, 20.0,
       nodes=(CG,), low_open=True),
    _p('converged_min_updates', 20, 'updates',
       'diagnostics: converged only after at least this many accepted updates', 0, 1000000),
    # --- mass engineer: standstill release, outliers, speed path --------
    _p('standstill_speed', 0.1, 'm/s',
       'standstill: speed (ground speed, else mean wheel speed x R) below this; '
       'no update while standing', 0.0, 10.0),
    _p('standstill_min_duration', 2.0, 's',
       'a standstill at least this long raises the variance back to its initial '
       'value on driving off (load may have changed); .inf disables', 0.0, math.inf),
    _p('standstill_mass_change', 50.0, 'kg/sqrt(s)',
       'while standing the published mass variance grows as a random walk of this '
       'intensity (a load may change), up to initial_mass_stddev about the estimate '
       '(the release at driving off); 50: 1 s 50 kg (a door, a bag), 3 s 87 kg (a '
       'person gets in), 10 s 158 kg, 25 s the 250 kg cap (a pallet); 0: none',
       0.0, 1.0e4, nodes=(MASS,)),
    _p('standstill_cg_change', 0.05, 'm/sqrt(s)',
       'while standing the published variances of a and h grow as a random walk of '
       'this intensity (cargo moves the CG), up to their initial stddevs; 0.05: 10 s '
       '0.16 m (250 kg put 2 m behind the CG of a 1500 kg car moves a 0.29 m), h at '
       'its 0.1 m prior after 4 s; 0: none', 0.0, 10.0, nodes=(CG,)),
    _p('offset_stddev', 0.02, 'm/s^2',
       'mass filter: initial stddev of the accelerometer offset d (bias, f_roll and '
       'drag errors); 0 pins it', 0.0, 100.0, nodes=(MASS,), low_open=True),
    _p('offset_consider_stddev', 0.05, 'm/s^2',
       'mass: the physical range (1 sigma) of the accelerometer offset d: a car IMU\'s bias '
       'after mounting (~5 mg) and a 30 % error of f_roll; where the data do not separate d '
       'from the mass (one force level), the part of it beyond offset_stddev goes into the '
       'published mass stddev, not the value (consider term, Eq. S2); 0 or <= offset_stddev '
       'adds nothing', 0.0, 100.0, nodes=(MASS,)),
    _p('coast_min_speed', 5.0, 'm/s',
       'mass filter: below min_tyre_force, update (the offset d) only above this '
       'speed (coasting at speed); .inf: never', 0.0, math.inf, nodes=(MASS,)),
    _p('offset_process_noise', 0.002, 'm/s^2/sqrt(s)',
       'random-walk intensity of d', 0.0, 100.0, nodes=(MASS,)),
    _p('kinematic_offset_stddev', 0.3, 'm/s^2',
       'kinematic observer: initial stddev of the offset g sin(grade) + bias',
       0.0, 100.0, nodes=(MASS,), low_open=True),
    _p('grade_change', 0.001, 'm/s^2/sqrt(m)',
       'kinematic observer: random walk of that offset per metre driven (grade changes)',
       0.0, 100.0, nodes=(MASS,)),
    _p('pitch_gain_stddev', 0.05, '',
       'kinematic observer: initial stddev of the pitch gain kappa = g k '
       '(1.5 deg/g: 0.026); until the data separate the gain, the published mass '
       'stddev carries it (Eq. S7)', 0.0, 10.0, nodes=(MASS,)),
    _p('pitch_gain_drift', 0.0, '1/sqrt(s)', 'random walk of the pitch gain',
       0.0, 10.0, nodes=(MASS,)),
    _p('pitch_lag', 0.1, 's',
       'time constant of the body pitch behind the tyre force (suspension)',
       0.0, 10.0, nodes=(MASS,)),
    _p('pitch_source', 'auto', '',
       "mass: body pitch gain from 'gyro' (IMU angular_velocity.y), 'velocity' (ground "
       "speed against the accelerometer), 'auto' (gyro when the IMU has one, else "
       "velocity) or 'none'", nodes=(MASS,)),
    _p('gyro_noise_stddev', 0.003, 'rad/s',
       'pitch-rate (gyro y) noise the pitch observer assumes', 0.0, 10.0,
       nodes=(MASS,), low_open=True),
    _p('road_pitch_rate_change', 0.002, 'rad/s/sqrt(s)',
       'pitch observer: random walk of the road\'s pitch rate (grade changing)',
       0.0, 10.0, nodes=(MASS,)),
    _p('pitch_model_error', 0.001, 'rad',
       'gyro pitch observer: mismatch of the body pitch model (measurement noise)',
       0.0, 1.0, nodes=(MASS,), low_open=True),
    _p('innovation_gate', 16.0, '',
       'chi-square threshold on the normalised innovation (times its running median '
       'scale); .inf disables', 0.0, math.inf, nodes=(MASS,), low_open=True),
    _p('gate_max_refusals', 25, 'updates',
       'after this many gate refusals in a row the next update is applied ungated',
       1, 1000000, nodes=(MASS,)),
    _p('gate_scale_rate', 0.01, '',
       'step of the running NIS-median tracker (the mass\'s gate; both estimators\' '
       'variance_factor_cap)', 0.0, 1.0),
    _p('noise_scale_window', 50, 'updates',
       'the mass\'s gate and Huber\'s weight also read the spread (squared MAD) of this '
       'many recent whitened innovations (Eq. S9), taken at once when above '
       'noise_scale_jump: a noise far heavier than told is seen within a few updates, '
       'not after ~1/gate_scale_rate',
       1, 100000, nodes=(MASS,)),
    _p('noise_scale_jump', 4.0, '',
       'the recent window\'s noise scale (its variance over the told one) beyond which it '
       'is taken over the slow tracker (Eq. S9); .inf: the slow tracker only',
       1.0, math.inf, nodes=(MASS,)),
    _p('standstill_settle_time', 1.0, 's',
       'mass: the accelerometer offset at a stop is averaged from this long after '
       'stopping (body settled)', 0.0, 60.0, nodes=(MASS,)),
    _p('standstill_offset_window', 3.0, 's',
       'mass: ... over this long, and compared with the same length ending '
       'standstill_offset_gap before driving off; the difference moves the offset d (a load '
       'that tilts the body)', 0.1, 60.0, nodes=(MASS,)),
    _p('standstill_change_threshold', 5.0, 'sigmas',
       'mass: a change of the standing accelerometer (a load put in), this many sigmas '
       '(accel_noise_stddev), ends the first standstill window (the latest span\'s mean, '
       'standstill_attitude.CHANGE_SPAN, against the window\'s) and starts the late one '
       'after it (a change-point split); inf: never', 1.0, math.inf, nodes=(MASS,)),
    _p('standstill_offset_gap', 0.5, 's',
       'mass: the late standstill window ends this long before driving off (the pedal\'s '
       'ramp-in is not a change of attitude)', 0.0, 60.0, nodes=(MASS,)),
    _p('spike_threshold', 8.0, 'robust sigmas',
       'raw torque, wheel-speed and IMU samples further than this from their local '
       'linear prediction are spikes and replaced by it', 1.0, 1000.0, rebuild=WHEELS),
    _p('spike_smoothing', 0.2, '',
       'weight of the newest sample in the spike check\'s running slope and scale',
       0.0, 1.0, low_open=True, rebuild=WHEELS),
    _p('spike_max_run', 3, 'samples',
       'spike check: at most this many samples in a row are replaced; the next is '
       'taken as a new level', 1, 1000, rebuild=WHEELS),
    _p('spike_common_channels', 2, 'channels',
       'spike check: a jump that at least this many wheels make in the same direction in '
       'one sample is a change (taken at once), not a spike; 0 disables', 0, 4, rebuild=WHEELS),
    _p('torque_spike_floor', 5.0, 'N m', 'spike check: never flag a torque step smaller than this',
       0.0, 1.0e5, rebuild=WHEELS),
    _p('wheel_speed_spike_floor', 0.02, 'rad/s',
       'spike check: never flag a wheel-speed step smaller than this', 0.0, 1.0e4, rebuild=WHEELS),
    _p('imu_spike_floor', 0.3, 'm/s^2',
       'spike check: never flag an accelerometer step smaller than this', 0.0, 1.0e4),
    # --- live inputs: rate, order, executor ------------------------------
    _p('filter_rate', 100.0, 'Hz',
       'updates per second: the inputs (IMU, gyro, wheel torques and speeds) are '
       'averaged over each period and the estimators update, and publish, once per '
       'period; at an input rate of filter_rate or below nothing changes; 0: one '
       'update per IMU message', 0.0, 1.0e4,
       rebuild=WHEELS),     # the wheel samples reach the estimator per period
    _p('reorder_window', 0.05, 's',
       'nodes: inputs applied in header.stamp order, each held until every input has '
       'caught up with it, at most until the stamps run this far past it; one stamped '
       'further back than this after a later one was applied is refused (late); '
       '0: applied as they arrive', 0.0, 10.0),
    _p('reorder_max_messages', 500, 'messages',
       'nodes: at most this many inputs held for reordering (the oldest goes on first)',
       1, 100000),
    _p('executor', 'events', '',
       "nodes: 'events' (rclpy's EventsExecutor, where available) or 'single_threaded'; "
       'read at start only'),
    # --- cg engineer: CG height, tyre calibration learned online ----------
    _p('cg_height_stddev', 0.1, 'm',
       'sqrt(P0) of the CG height state (cg_height is its prior); 0 keeps h fixed',
       0.0, 5.0, nodes=(CG,)),
    _p('height_min_accel', 0.5, 'm/s^2',
       'CG height estimated once the accepted CG updates include height_min_updates '
       'with the ground force per unit mass above this and as many below minus this '
       '(load transfer both ways)',
       0.0, 100.0, nodes=(CG,)),
    _p('height_min_updates', 100, 'samples',
       'see height_min_accel', 0, 1000000, nodes=(CG,)),
    _p('cg_height_process_noise', 0.0005, 'm/sqrt(s)',
       'random-walk intensity of the CG height h', 0.0, 10.0, nodes=(CG,)),
    _p('radius_prior_stddev', 0.02, '',
       'relative sqrt(P0) of the effective rolling radius learned per axle '
       '(wheel_radius is its start value); 0 disables the learning', 0.0, 0.5, nodes=(CG,),
       rebuild=TYRE),
    _p('radius_process_noise', 1.0e-5, '1/sqrt(s)',
       'relative random-walk intensity of the learned rolling radius', 0.0, 1.0, nodes=(CG,),
       rebuild=TYRE),
    _p('radius_min_speed', 3.0, 'm/s',
       'rolling radius learned only above this ground speed', 0.0, 100.0, nodes=(CG,)),
    _p('radius_max_force_ratio', 0.03, '',
       'rolling radius learned only while |slip force / axle load| of the axle is '
       'below this (free rolling: coasting, cruising)', 0.0, 1.0, nodes=(CG,), low_open=True),
    _p('free_slip_uncertainty', 0.5, '',
       'rolling radius learning: relative uncertainty of the free-rolling slip predicted '
       'from the slip force (stiffness, rolling resistance); in speed: v x this x the slip',
       0.0, 10.0, nodes=(CG,)),
    _p('radius_band', 0.05, '',
       'plausible band of the learned radius, relative to wheel_radius; outside: '
       'WARN and wheel_radius is used', 0.0, 1.0, nodes=(CG,), low_open=True, rebuild=TYRE),
    _p('stiffness_scale_stddev', 0.3, '',
       'sqrt(P0) of the common slip-stiffness scale (slip_stiffness_front/rear are '
       'its prior); until the scale is learned, a\'s and h\'s published stddev carry it '
       '(Eq. S6); 0 disables the learning and takes the stiffnesses as exact', 0.0, 10.0,
       nodes=(CG,), rebuild=TYRE),
    _p('stiffness_scale_process_noise', 0.002, '1/sqrt(s)',
       'random-walk intensity of the slip-stiffness scale', 0.0, 10.0, nodes=(CG,), rebuild=TYRE),
    _p('stiffness_max_slip_error', 0.1, '',
       'slip-stiffness scale learned only where the ground-speed error is at most this '
       'fraction of each axle slip (sigma_v / (v |s|)): the inversion 1/s is convex, '
       'so noisy slips bias the loads high', 0.0, 10.0, nodes=(CG,), low_open=True),
    _p('stiffness_max_slip', 0.015, '',
       'slip-stiffness scale learned only where both axle slips are at most this '
       '(the linear range, where a tyre curve\'s secant is its slope)', 0.0, 1.0,
       nodes=(CG,), low_open=True),
    _p('stiffness_min_steady', 0.5, 's',
       'slip-stiffness scale learned only after the slips have stayed in its window '
       'this long (not in the transient of a pedal ramp)', 0.0, 60.0, nodes=(CG,)),
    _p('stiffness_scale_band', 2.0, '',
       'plausible band of the slip-stiffness scale: [1/x, x]; outside: WARN and 1 is used',
       1.0, 100.0, nodes=(CG,), low_open=True, rebuild=TYRE),
    _p('tyre_friction', 1.0, '',
       'prior of the tyre curve\'s peak friction mu (F_x/F_z = C s / (1 + (C s / 2 mu)^2), '
       'bending below the slope C at larger slips); .inf: the linear tyre of Eq. (6)',
       0.0, math.inf, nodes=(CG,), low_open=True, rebuild=TYRE),
    _p('tyre_friction_stddev', 0.3, '',
       'sqrt(P0) of mu, learned where a slip leaves the linear window; 0 keeps the prior',
       0.0, 10.0, nodes=(CG,), rebuild=TYRE),
    _p('tyre_load_sensitivity', 0.2, '',
       'beta: the slip stiffness per load grows as (F_z / mean axle load)^beta, the '
       'configured C_x holding at the mean (magic formula: p_Kx2/p_Kx1 + p_Kx3 at the '
       'nominal load, about +0.2 for passenger tyres); 0: Eq. (6)\'s load-proportional tyre',
       -0.9, 0.9, nodes=(CG,)),
    _p('tyre_radius_compliance', 0.0, '1/N',
       'kappa_R: each wheel\'s effective rolling radius shrinks by this fraction per '
       'newton of its load above the static load (the magic formula\'s R_e slope near '
       'the nominal load, about 0.1 of the deflection: ~1.5e-6 for a passenger tyre); '
       '0: the radius does not move with the load transfer; the prior of its learning '
       'from a load change at a stop (Eq. S13)', 0.0, 1e-4, nodes=(CG,)),
    _p('tyre_load_sensitivity_stddev', 0.1, '',
       'how well tyre_load_sensitivity is known (it is not learned): a\'s and h\'s '
       'published stddev carry it (Eq. S8); 0 takes it as exact', 0.0, 1.0, nodes=(CG,)),
    _p('tyre_radius_compliance_stddev', 2e-6, '1/N',
       'how well tyre_radius_compliance is known before a load change at a stop tells '
       'it (Eq. S13; in a straight line it moves the loads from slips as a does): a\'s '
       'and h\'s published stddev carry it (Eq. S11), and after a stop the learned '
       'radii\'s variance grows with the static load change (Eq. S12); 0 takes it as '
       'exact and never learns it', 0.0, 1e-4, nodes=(CG,)),
    _p('radius_speed_scale_stddev', 2e-4, '',
       'relative error the speed reference leaves common to both learned radii (its '
       'scale over a learning): what limits the radii learned again after a load '
       'change at a stop in telling tyre_radius_compliance (Eq. S13)', 0.0, 0.1,
       nodes=(CG,)),
    _p('radius_compliance_relearned_share', 0.05, '',
       'tyre_radius_compliance learned from a load change at a stop (Eq. S13) once each '
       'radius\'s share from before the stop is below this', 0.0, 1.0, nodes=(CG,)),
    _p('tyre_friction_process_noise', 0.001, '1/sqrt(s)',
       'random-walk intensity of mu (the road changes)', 0.0, 10.0, nodes=(CG,), rebuild=TYRE),
    _p('tyre_friction_band', 3.0, '',
       'plausible band of the learned mu: [prior/x, x prior]; outside: WARN and the '
       'prior is used', 1.0, 100.0, nodes=(CG,), low_open=True, rebuild=TYRE),
    _p('calibration_gate', 16.0, '',
       'tyre calibrators refuse a sample whose normalised innovation squared '
       'exceeds this (chi-square, 1 dof)', 0.0, math.inf, nodes=(CG,), low_open=True,
       rebuild=TYRE),
    # --- turns: yaw, lateral acceleration, steering (issue 15) -------------
    _p('track_width_front', 1.55, 'm',
       'T_f, front wheel centre to wheel centre: a wheel rolls v -/+ r T/2 (left/right) '
       'in a turn of yaw rate r', 0.0, 10.0, low_open=True),
    _p('track_width_rear', 1.55, 'm', 'T_r, as track_width_front', 0.0, 10.0, low_open=True),
    _p('steering_joints', [], '',
       'the two steering joints (front-left, front-right) whose position in the wheel_speed '
       'JointState is the road-wheel angle (rad, positive left); empty: no steering angle'),
    _p('max_lateral_accel', 1.0, 'm/s^2',
       'lateral gate: no mass or CG update while the lateral excitation max(|a_y| '
       'low-passed, |r v|) exceeds this (cornering drag and load transfer); .inf disables',
       0.0, math.inf, low_open=True),
    _p('lateral_accel_lag', 0.2, 's',
       'time constant of the low-pass on the IMU\'s a_y for the lateral gate (its noise '
       'must not trip the gate)', 0.0, 10.0),
]

PARAMS: dict[str, ParamSpec] = {p.name: p for p in _TABLE}
