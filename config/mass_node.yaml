# Parameters of mass_node (reckf_ros): online vehicle mass estimation.
#
# Usage: ros2 run reckf_ros mass_node --ros-args --params-file config/mass_node.yaml
# Every key: meaning [unit]; default. Units are SI. Every parameter can be
# changed at run time with `ros2 param set /mass_node NAME VALUE`; a value that
# makes no sense is refused with a reason and the estimate is kept.
# Generated from reckf_ros/param_table.py (the one parameter table) by
# `python -c "from reckf_ros.nodes.node_common import write_configs; write_configs('config')"`;
# a test checks that this file still matches the table.
mass_node:
  ros__parameters:
    # joint names of the four wheels, order front-left, front-right, rear-left, rear-right; default ['front_left_wheel_joint', 'front_right_wheel_joint', 'rear_left_wheel_joint', 'rear_right_wheel_joint']
    wheel_joints: ['front_left_wheel_joint', 'front_right_wheel_joint', 'rear_left_wheel_joint', 'rear_right_wheel_joint']
    # effective rolling radius R [m]; default 0.31
    wheel_radius: 0.31
    # J: one wheel with its motor [kg m^2]; default 1.2
    wheel_inertia: 1.2
    # C_D; default 0.3
    drag_coefficient: 0.3
    # A (Table 3) [m^2]; default 2.2
    frontal_area: 2.2
    # rho_air [kg/m^3]; default 1.206
    air_density: 1.206
    # f_roll; default 0.012
    rolling_resistance: 0.012
    # g [m/s^2]; default 9.81
    gravity: 9.81
    # L = a + b (Table 3) [m]; default 2.91
    wheelbase: 2.91
    # h: CG height above ground [m]; default 0.55
    cg_height: 0.55
    # C_xf in F_x = C_x s F_z (Table 3) [1/slip]; default 28.0
    slip_stiffness_front: 28.0
    # C_xr [1/slip]; default 28.0
    slip_stiffness_rear: 28.0
    # body pitch per unit longitudinal acceleration at the IMU (squat/dive, positive nose-up when accelerating); 0 for a road-aligned IMU [rad/(m/s^2)]; default 0.0
    imu_pitch_gradient: 0.0
    # 'reckf' (robust embedded CKF) or 'ckf' (baseline); default 'reckf'
    algorithm: 'reckf'
    # mass the estimate starts from [kg]; default 1270.0
    initial_mass: 1270.0
    # smallest mass the estimate may take (its physical range) [kg]; default 200.0
    mass_min: 200.0
    # largest mass the estimate may take (its physical range) [kg]; default 10000.0
    mass_max: 10000.0
    # a the estimate starts from (must lie inside the wheelbase); mass_node: the a of the front tyres' cornering drag m a_y (b/L) sin(delta) (Eq. 15.4, with steering_joints) [m]; default 1.455
    initial_front_axle_distance: 1.455
    # embedded rule free parameter rho (>= 0.5; 1.5 matches the Gaussian fourth moment); default 1.5
    cubature_rho: 1.5
    # r of Eq. (27) for the mass (in the directions the measurement informs); .inf: none (the default: measured, r = 150 kg costs the mass on a pitching body and on outliers more than it gains, docs/validation.md); RECKF keeps Huber's weight [kg]; default .inf
    robust_bound: .inf
    # RECKF: the robust term removes at most this fraction of the information an update brings (so weak excitation cannot inflate P); 1 allows all; default 0.5
    robust_inflation_cap: 0.5
    # RECKF, mass: an innovation beyond this many sigma of the noise seen (the NIS median's scale) is weighed down by Huber's weight k/|e| (its R raised by |e|/k); .inf: none; default 2.0
    robust_huber_k: 2.0
    # RECKF: the published variances are the filter's times the noise scale seen, max(1, NIS median / its chi-square median), at most this (Eq. S3): a noise or a model error heavier than told widens the band; 1: the filter's own (the CKF's); default 100.0
    variance_factor_cap: 100.0
    # RECKF: the noise scale seen is also read from the innovations' means over this many updates in a row (Eq. S4): a model error that keeps them on one side for seconds widens the band by the factor the filter's variance is too small by; 0 or 1: per update only [updates]; default 100
    variance_factor_batch: 100
    # RECKF: step of the batch means' running median (Eq. S4), per batch (log scale); default 0.1
    variance_factor_batch_rate: 0.1
    # sqrt(P0) of the mass filter [kg]; default 250.0
    initial_mass_stddev: 250.0
    # random-walk intensity of the mass (Q = q^2 dt) [kg/sqrt(s)]; default 0.5
    mass_process_noise: 0.5
    # accelerometer noise the mass filter assumes (R); the true level may differ [m/s^2]; default 0.1
    accel_noise_stddev: 0.1
    # gating: no mass update while the sum of tyre forces is smaller in magnitude [N]; default 400.0
    min_tyre_force: 400.0
    # ground-speed sensor noise assumed by the speed observers (CG slips; mass: pitch gain) [m/s]; default 0.03
    speed_noise_stddev: 0.03
    # an input older than this (against the IMU stamp) is stale: no update [s]; default 0.1
    max_input_age: 0.1
    # a stamp gap larger than this (or any backwards step) restarts the time handling [s]; default 1.0
    max_time_jump: 1.0
    # causal least-squares slope window for dw/dt (>= 2) [samples]; default 5
    wheel_accel_window: 5
    # diagnostics: converged once stddev is below this [kg]; default 25.0
    converged_mass_stddev: 25.0
    # diagnostics: converged only after at least this many accepted updates [updates]; default 20
    converged_min_updates: 20
    # standstill: speed (ground speed, else mean wheel speed x R) below this; no update while standing [m/s]; default 0.1
    standstill_speed: 0.1
    # a standstill at least this long raises the variance back to its initial value on driving off (load may have changed); .inf disables [s]; default 2.0
    standstill_min_duration: 2.0
    # while standing the published mass variance grows as a random walk of this intensity (a load may change), up to initial_mass_stddev about the estimate (the release at driving off); 50: 1 s 50 kg (a door, a bag), 3 s 87 kg (a person gets in), 10 s 158 kg, 25 s the 250 kg cap (a pallet); 0: none [kg/sqrt(s)]; default 50.0
    standstill_mass_change: 50.0
    # mass filter: initial stddev of the accelerometer offset d (bias, f_roll and drag errors); 0 pins it [m/s^2]; default 0.02
    offset_stddev: 0.02
    # mass: the physical range (1 sigma) of the accelerometer offset d: a car IMU's bias after mounting (~5 mg) and a 30 % error of f_roll; where the data do not separate d from the mass (one force level), the part of it beyond offset_stddev goes into the published mass stddev, not the value (consider term, Eq. S2); 0 or <= offset_stddev adds nothing [m/s^2]; default 0.05
    offset_consider_stddev: 0.05
    # mass filter: below min_tyre_force, update (the offset d) only above this speed (coasting at speed); .inf: never [m/s]; default 5.0
    coast_min_speed: 5.0
    # random-walk intensity of d [m/s^2/sqrt(s)]; default 0.002
    offset_process_noise: 0.002
    # kinematic observer: initial stddev of the offset g sin(grade) + bias [m/s^2]; default 0.3
    kinematic_offset_stddev: 0.3
    # kinematic observer: random walk of that offset per metre driven (grade changes) [m/s^2/sqrt(m)]; default 0.001
    grade_change: 0.001
    # kinematic observer: initial stddev of the pitch gain kappa = g k (1.5 deg/g: 0.026); until the data separate the gain, the published mass stddev carries it (Eq. S7); default 0.05
    pitch_gain_stddev: 0.05
    # random walk of the pitch gain [1/sqrt(s)]; default 0.0
    pitch_gain_drift: 0.0
    # time constant of the body pitch behind the tyre force (suspension) [s]; default 0.1
    pitch_lag: 0.1
    # mass: body pitch gain from 'gyro' (IMU angular_velocity.y), 'velocity' (ground speed against the accelerometer), 'auto' (gyro when the IMU has one, else velocity) or 'none'; default 'auto'
    pitch_source: 'auto'
    # pitch-rate (gyro y) noise the pitch observer assumes [rad/s]; default 0.003
    gyro_noise_stddev: 0.003
    # pitch observer: random walk of the road's pitch rate (grade changing) [rad/s/sqrt(s)]; default 0.002
    road_pitch_rate_change: 0.002
    # gyro pitch observer: mismatch of the body pitch model (measurement noise) [rad]; default 0.001
    pitch_model_error: 0.001
    # chi-square threshold on the normalised innovation (times its running median scale); .inf disables; default 16.0
    innovation_gate: 16.0
    # after this many gate refusals in a row the next update is applied ungated [updates]; default 25
    gate_max_refusals: 25
    # step of the running NIS-median tracker (the mass's gate; both estimators' variance_factor_cap); default 0.01
    gate_scale_rate: 0.01
    # the mass's gate and Huber's weight also read the spread (squared MAD) of this many recent whitened innovations (Eq. S9), taken at once when above noise_scale_jump: a noise far heavier than told is seen within a few updates, not after ~1/gate_scale_rate [updates]; default 50
    noise_scale_window: 50
    # the recent window's noise scale (its variance over the told one) beyond which it is taken over the slow tracker (Eq. S9); .inf: the slow tracker only; default 4.0
    noise_scale_jump: 4.0
    # mass: the accelerometer offset at a stop is averaged from this long after stopping (body settled) [s]; default 1.0
    standstill_settle_time: 1.0
    # mass: ... over this long, and compared with the same length ending standstill_offset_gap before driving off; the difference moves the offset d (a load that tilts the body) [s]; default 3.0
    standstill_offset_window: 3.0
    # mass: a change of the standing accelerometer (a load put in), this many sigmas (accel_noise_stddev), ends the first standstill window (the latest span's mean, standstill_attitude.CHANGE_SPAN, against the window's) and starts the late one after it (a change-point split); inf: never [sigmas]; default 5.0
    standstill_change_threshold: 5.0
    # mass: the late standstill window ends this long before driving off (the pedal's ramp-in is not a change of attitude) [s]; default 0.5
    standstill_offset_gap: 0.5
    # raw torque, wheel-speed and IMU samples further than this from their local linear prediction are spikes and replaced by it [robust sigmas]; default 8.0
    spike_threshold: 8.0
    # weight of the newest sample in the spike check's running slope and scale; default 0.2
    spike_smoothing: 0.2
    # spike check: at most this many samples in a row are replaced; the next is taken as a new level [samples]; default 3
    spike_max_run: 3
    # spike check: a jump that at least this many wheels make in the same direction in one sample is a change (taken at once), not a spike; 0 disables [channels]; default 2
    spike_common_channels: 2
    # spike check: never flag a torque step smaller than this [N m]; default 5.0
    torque_spike_floor: 5.0
    # spike check: never flag a wheel-speed step smaller than this [rad/s]; default 0.02
    wheel_speed_spike_floor: 0.02
    # spike check: never flag an accelerometer step smaller than this [m/s^2]; default 0.3
    imu_spike_floor: 0.3
    # updates per second: the inputs (IMU, gyro, wheel torques and speeds) are averaged over each period and the estimators update, and publish, once per period; at an input rate of filter_rate or below nothing changes; 0: one update per IMU message [Hz]; default 100.0
    filter_rate: 100.0
    # nodes: inputs applied in header.stamp order, each held until every input has caught up with it, at most until the stamps run this far past it; one stamped further back than this after a later one was applied is refused (late); 0: applied as they arrive [s]; default 0.05
    reorder_window: 0.05
    # nodes: at most this many inputs held for reordering (the oldest goes on first) [messages]; default 500
    reorder_max_messages: 500
    # nodes: 'events' (rclpy's EventsExecutor, where available) or 'single_threaded'; read at start only; default 'events'
    executor: 'events'
    # T_f, front wheel centre to wheel centre: a wheel rolls v -/+ r T/2 (left/right) in a turn of yaw rate r [m]; default 1.55
    track_width_front: 1.55
    # T_r, as track_width_front [m]; default 1.55
    track_width_rear: 1.55
    # the two steering joints (front-left, front-right) whose position in the wheel_speed JointState is the road-wheel angle (rad, positive left); empty: no steering angle; default []
    steering_joints: []
    # lateral gate: no mass or CG update while the lateral excitation max(|a_y| low-passed, |r v|) exceeds this (cornering drag and load transfer); .inf disables [m/s^2]; default 1.0
    max_lateral_accel: 1.0
    # time constant of the low-pass on the IMU's a_y for the lateral gate (its noise must not trip the gate) [s]; default 0.2
    lateral_accel_lag: 0.2
