# Parameters of cg_node (reckf_ros): online CG position (distance to the front axle).
#
# Usage: ros2 run reckf_ros cg_node --ros-args --params-file config/cg_node.yaml
# Every key: meaning [unit]; default. Units are SI. Every parameter can be
# changed at run time with `ros2 param set /cg_node NAME VALUE`; a value that
# makes no sense is refused with a reason and the estimate is kept.
# Generated from reckf_ros/param_table.py (the one parameter table) by
# `python -c "from reckf_ros.nodes.node_common import write_configs; write_configs('config')"`;
# a test checks that this file still matches the table.
cg_node:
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
    # a the estimate starts from (must lie inside the wheelbase); mass_node: the a of the front tyres' cornering drag m a_y (b/L) sin(delta) (Eq. 15.4, with steering_joints) [m]; default 1.455
    initial_front_axle_distance: 1.455
    # embedded rule free parameter rho (>= 0.5; 1.5 matches the Gaussian fourth moment); default 1.5
    cubature_rho: 1.5
    # RECKF: the robust term removes at most this fraction of the information an update brings (so weak excitation cannot inflate P); 1 allows all; default 0.5
    robust_inflation_cap: 0.5
    # RECKF: the published variances are the filter's times the noise scale seen, max(1, NIS median / its chi-square median), at most this (Eq. S3): a noise or a model error heavier than told widens the band; 1: the filter's own (the CKF's); default 100.0
    variance_factor_cap: 100.0
    # RECKF: the noise scale seen is also read from the innovations' means over this many updates in a row (Eq. S4): a model error that keeps them on one side for seconds widens the band by the factor the filter's variance is too small by; 0 or 1: per update only [updates]; default 100
    variance_factor_batch: 100
    # RECKF: step of the batch means' running median (Eq. S4), per batch (log scale); default 0.1
    variance_factor_batch_rate: 0.1
    # r of Eq. (27) for the CG filter; .inf disables [m]; default 1.0
    cg_robust_bound: 1.0
    # sqrt(P0) of the CG filter [m]; default 0.5
    initial_front_axle_distance_stddev: 0.5
    # random-walk intensity of a (Q = q^2 dt) [m/sqrt(s)]; default 0.002
    cg_process_noise: 0.002
    # noise of the slip-derived axle loads the CG filter assumes (R) [N]; default 400.0
    load_noise_stddev: 400.0
    # gating: slip magnitude of both axles at least this; default 0.001
    min_slip: 0.001
    # gating: slip magnitude beyond this leaves the linear tyre range; default 0.08
    max_slip: 0.08
    # gating: no CG update below this ground speed [m/s]; default 0.5
    min_speed: 0.5
    # gating: tyre force magnitude of both axles at least this [N]; default 300.0
    min_axle_force: 300.0
    # ground-speed sensor noise assumed by the speed observers (CG slips; mass: pitch gain) [m/s]; default 0.03
    speed_noise_stddev: 0.03
    # accelerometer noise the speed observer assumes (as accel_noise_stddev; the true level may differ) [m/s^2]; default 0.1
    speed_observer_accel_noise: 0.1
    # speed observer: initial stddev of the accelerometer offset (bias + g sin grade) [m/s^2]; default 0.05
    speed_observer_bias_stddev: 0.05
    # speed observer: random-walk intensity of that offset [m/s^2/sqrt(s)]; default 0.01
    speed_observer_bias_drift: 0.01
    # speed observer: random walk of that offset per metre driven (the grade changing along the road) [m/s^2/sqrt(m)]; default 0.006
    speed_observer_grade_drift: 0.006
    # an input older than this (against the IMU stamp) is stale: no update [s]; default 0.1
    max_input_age: 0.1
    # a stamp gap larger than this (or any backwards step) restarts the time handling [s]; default 1.0
    max_time_jump: 1.0
    # causal least-squares slope window for dw/dt (>= 2) [samples]; default 5
    wheel_accel_window: 5
    # diagnostics: converged once stddev is below this [m]; default 0.03
    converged_cg_stddev: 0.03
    # diagnostics: converged only after at least this many accepted updates [updates]; default 20
    converged_min_updates: 20
    # standstill: speed (ground speed, else mean wheel speed x R) below this; no update while standing [m/s]; default 0.1
    standstill_speed: 0.1
    # a standstill at least this long raises the variance back to its initial value on driving off (load may have changed); .inf disables [s]; default 2.0
    standstill_min_duration: 2.0
    # while standing the published variances of a and h grow as a random walk of this intensity (cargo moves the CG), up to their initial stddevs; 0.05: 10 s 0.16 m (250 kg put 2 m behind the CG of a 1500 kg car moves a 0.29 m), h at its 0.1 m prior after 4 s; 0: none [m/sqrt(s)]; default 0.05
    standstill_cg_change: 0.05
    # step of the running NIS-median tracker (the mass's gate; both estimators' variance_factor_cap); default 0.01
    gate_scale_rate: 0.01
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
    # sqrt(P0) of the CG height state (cg_height is its prior); 0 keeps h fixed [m]; default 0.1
    cg_height_stddev: 0.1
    # CG height estimated once the accepted CG updates include height_min_updates with the ground force per unit mass above this and as many below minus this (load transfer both ways) [m/s^2]; default 0.5
    height_min_accel: 0.5
    # see height_min_accel [samples]; default 100
    height_min_updates: 100
    # random-walk intensity of the CG height h [m/sqrt(s)]; default 0.0005
    cg_height_process_noise: 0.0005
    # relative sqrt(P0) of the effective rolling radius learned per axle (wheel_radius is its start value); 0 disables the learning; default 0.02
    radius_prior_stddev: 0.02
    # relative random-walk intensity of the learned rolling radius [1/sqrt(s)]; default 1e-05
    radius_process_noise: 1e-05
    # rolling radius learned only above this ground speed [m/s]; default 3.0
    radius_min_speed: 3.0
    # rolling radius learned only while |slip force / axle load| of the axle is below this (free rolling: coasting, cruising); default 0.03
    radius_max_force_ratio: 0.03
    # rolling radius learning: relative uncertainty of the free-rolling slip predicted from the slip force (stiffness, rolling resistance); in speed: v x this x the slip; default 0.5
    free_slip_uncertainty: 0.5
    # plausible band of the learned radius, relative to wheel_radius; outside: WARN and wheel_radius is used; default 0.05
    radius_band: 0.05
    # sqrt(P0) of the common slip-stiffness scale (slip_stiffness_front/rear are its prior); until the scale is learned, a's and h's published stddev carry it (Eq. S6); 0 disables the learning and takes the stiffnesses as exact; default 0.3
    stiffness_scale_stddev: 0.3
    # random-walk intensity of the slip-stiffness scale [1/sqrt(s)]; default 0.002
    stiffness_scale_process_noise: 0.002
    # slip-stiffness scale learned only where the ground-speed error is at most this fraction of each axle slip (sigma_v / (v |s|)): the inversion 1/s is convex, so noisy slips bias the loads high; default 0.1
    stiffness_max_slip_error: 0.1
    # slip-stiffness scale learned only where both axle slips are at most this (the linear range, where a tyre curve's secant is its slope); default 0.015
    stiffness_max_slip: 0.015
    # slip-stiffness scale learned only after the slips have stayed in its window this long (not in the transient of a pedal ramp) [s]; default 0.5
    stiffness_min_steady: 0.5
    # plausible band of the slip-stiffness scale: [1/x, x]; outside: WARN and 1 is used; default 2.0
    stiffness_scale_band: 2.0
    # prior of the tyre curve's peak friction mu (F_x/F_z = C s / (1 + (C s / 2 mu)^2), bending below the slope C at larger slips); .inf: the linear tyre of Eq. (6); default 1.0
    tyre_friction: 1.0
    # sqrt(P0) of mu, learned where a slip leaves the linear window; 0 keeps the prior; default 0.3
    tyre_friction_stddev: 0.3
    # beta: the slip stiffness per load grows as (F_z / mean axle load)^beta, the configured C_x holding at the mean (magic formula: p_Kx2/p_Kx1 + p_Kx3 at the nominal load, about +0.2 for passenger tyres); 0: Eq. (6)'s load-proportional tyre; default 0.2
    tyre_load_sensitivity: 0.2
    # kappa_R: each wheel's effective rolling radius shrinks by this fraction per newton of its load above the static load (the magic formula's R_e slope near the nominal load, about 0.1 of the deflection: ~1.5e-6 for a passenger tyre); 0: the radius does not move with the load transfer; the prior of its learning from a load change at a stop (Eq. S13) [1/N]; default 0.0
    tyre_radius_compliance: 0.0
    # how well tyre_load_sensitivity is known (it is not learned): a's and h's published stddev carry it (Eq. S8); 0 takes it as exact; default 0.1
    tyre_load_sensitivity_stddev: 0.1
    # how well tyre_radius_compliance is known before a load change at a stop tells it (Eq. S13; in a straight line it moves the loads from slips as a does): a's and h's published stddev carry it (Eq. S11), and after a stop the learned radii's variance grows with the static load change (Eq. S12); 0 takes it as exact and never learns it [1/N]; default 2e-06
    tyre_radius_compliance_stddev: 2e-06
    # relative error the speed reference leaves common to both learned radii (its scale over a learning): what limits the radii learned again after a load change at a stop in telling tyre_radius_compliance (Eq. S13); default 0.0002
    radius_speed_scale_stddev: 0.0002
    # tyre_radius_compliance learned from a load change at a stop (Eq. S13) once each radius's share from before the stop is below this; default 0.05
    radius_compliance_relearned_share: 0.05
    # random-walk intensity of mu (the road changes) [1/sqrt(s)]; default 0.001
    tyre_friction_process_noise: 0.001
    # plausible band of the learned mu: [prior/x, x prior]; outside: WARN and the prior is used; default 3.0
    tyre_friction_band: 3.0
    # tyre calibrators refuse a sample whose normalised innovation squared exceeds this (chi-square, 1 dof); default 16.0
    calibration_gate: 16.0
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
