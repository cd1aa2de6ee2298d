# Every parameter of every node of the saccadic_hovercraft graph, at its default
# (the paper's values; SI units, radians).  The thrusters are written once, in the
# simulator's hovercraft.thrusters: the batch runner and hovercraft graph give them to the
# autopilot nodes (their thrusters.*); a ROS parameter file cannot alias one block into
# several sections (rcl's parser refuses YAML aliases), so a node run alone with this file
# takes the thrusters' defaults, the same values, unless its section is given its own.
# Load it into any node with
#   ros2 run saccadic_hovercraft <node> --ros-args --params-file config/hovercraft.yaml
# or give it to `hovercraft run --params` / `hovercraft graph --params`.
/**:
  ros__parameters:
    use_sim_time: true
/**/simulator:
  ros__parameters:
    autostart: true  # configure and activate the node at start (false: wait, unconfigured, for a lifecycle manager or ros2 lifecycle set)
    await_subscribers: ""  # before tick 0 (lockstep mode, wait_for_graph): comma-separated names of nodes whose subscription on every sensor topic and the ground truth the simulator must see and its publisher must have matched, with every other compatible subscription it sees (hovercraft graph names its recorder, so that the bag holds tick 0); empty: one matched subscriber a topic
    clock_origin: 1.0  # simulated time of tick 0 [s]
    command_timeout: 0.1  # realtime mode: zero thrust when the newest command is older (simulated time) [s]
    compass_noise: 0.0  # std of white noise on the compass (not in the paper) [rad]
    control_rate: 100.0  # control (and gyro/compass) rate [Hz]
    duration: 0.0  # flight duration, then timed_out (0: no limit) [s]
    gyro_noise: 0.0  # std of white noise on the gyro (not in the paper) [rad/s]
    lockstep_timeout: 1.0  # lockstep mode: wall time to wait for a tick's command before the flight fails (a node died or hangs; hovercraft graph sets 30 s) [s]
    mode: "realtime"  # realtime (paced by the wall clock) or lockstep (waits for each tick's command)
    paused: false  # hold the simulation (no tick 0, no step) while true
    real_time_factor: 1.0  # realtime mode: simulated seconds per wall second
    seed: 0  # seed of the eye's and the sensors' noise
    start_delay: 0.3  # wall time between the graph being connected and tick 0 [s]
    start_psi: 0.7853981633974483  # start heading (REP 103) [rad]
    start_setpoint: 1.5707963267948966  # initial heading set-point (the corridor axis); the saccade_generator's initial_setpoint [rad]
    start_timeout: 20.0  # wall time to wait for every sensor topic and the ground truth to have a subscriber and the commands a publisher before tick 0 (lockstep mode, wait_for_graph) [s]
    start_x: 0.5  # start position, x (east) [m]
    start_y: 0.35  # start position, y (north) [m]
    wait_for_graph: false  # realtime mode: wait, as lockstep mode does, until the graph is connected before tick 0, and for tick 0's command before the pacing starts
    wait_for_intersaccadic: true  # lockstep mode: after an eye refresh, also wait for the intersaccadic/cmd stamped like it, so that the arbiter holds it at the next tick whatever the machine's load
    world: "s_turn"  # world: a shipped world's name or a world YAML path
    disturbances:  # a craft that is not ideal (docs/model.md): every one off by default
      battery_duration: 60.0  # time over which the battery falls from battery_start to battery_end [s]
      battery_end: 0.0  # battery voltage after battery_duration (0: battery_start's) [V]
      battery_start: 0.0  # battery voltage at the start of the flight, falling linearly to battery_end (0: off, U_batt of Eq. 1) [V]
      compass_bias: 0.0  # compass bias reached over compass_bias_distance of the path flown (a steel beam's pull) [rad]
      compass_bias_distance: 0.0  # path over which compass_bias grows linearly (0: the whole bias from the start) [m]
      compass_failure: "none"  # compass failure type: none, off, stuck, garbage, wrong, slow, delayed or intermittent
      compass_failure_offset: 0.5  # offset of a wrong compass [rad]
      compass_failure_time: 0.0  # flight time at which compass_failure starts [s]
      compass_noise: 0.0  # std of white noise on the compass (its own stream, added to SimParams.compass_noise's) [rad]
      eye_azimuth_error: 0.0  # error of the facets' azimuths: each a seeded uniform draw within +-this, or eye_azimuth_facet's alone by +this [rad]
      eye_azimuth_facet: "all"  # facet whose azimuth is off by +eye_azimuth_error (a facet name), or all (each by its own draw)
      eye_drop_rate: 0.0  # probability that a facet's reading of a refresh is lost (the last one is held)
      eye_fail_facet: "none"  # facet that fails (none, a facet name such as left_45, or all)
      eye_fail_mode: "stuck_zero"  # how eye_fail_facet fails when eye_failure is none: stuck_zero (reads 0) or stuck_last (repeats its last reading)
      eye_fail_time: 0.0  # flight time at which eye_fail_facet fails [s]
      eye_failure: "none"  # failure type of eye_fail_facet: none (eye_fail_mode applies), off, stuck, garbage, wrong, slow, delayed or intermittent
      eye_failure_offset: 1.0  # offset of a wrong facet [rad/s]
      eye_failure_time: 0.0  # flight time at which eye_failure starts [s]
      eye_latency: 0.0  # age of the state the eye's readings are of (rounded to control periods) [s]
      failure_delay: 0.05  # age of a delayed sensor's readings (rounded to control periods) [s]
      failure_slowdown: 4  # a slow sensor refreshes every this many times
      friction_scale: 1.0  # surge and sway friction zeta of Eqs. 1a-1b times this
      gust_force: 0.0  # std of the gusts' force on each world axis (first-order Dryden / Ornstein-Uhlenbeck) [N]
      gust_time_constant: 1.0  # time constant of the gusts [s]
      gyro_bias: 0.0  # constant bias of the gyro [rad/s]
      gyro_failure: "none"  # gyro failure type: none, off, stuck, garbage, wrong, slow, delayed or intermittent
      gyro_failure_offset: 0.2  # offset of a wrong gyro [rad/s]
      gyro_failure_time: 0.0  # flight time at which gyro_failure starts [s]
      gyro_noise: 0.0  # std of white noise on the gyro (its own stream, added to SimParams.gyro_noise's) [rad/s]
      gyro_random_walk: 0.0  # gyro bias random walk: std of its growth per square root of time [rad/s/sqrt(s)]
      inertia_scale: 1.0  # moment of inertia J of Eq. 1c times this (the yaw friction mu = J / tau_psi follows)
      mass_scale: 1.0  # mass m of Eq. 1 times this
      thrust_gain_lateral: 1.0  # thrust of the lateral thrusters (F_y) times this
      thrust_gain_left: 1.0  # thrust of the left rear thruster times this
      thrust_gain_right: 1.0  # thrust of the right rear thruster times this
      thruster_lag: 0.0  # time constant of the thrusters' first-order lag (0: thrust follows the command at once) [s]
      wind_arm: 0.0  # centre of pressure of the wind and the gusts ahead of the centre of mass on the body's x axis (negative: behind), the arm of their yaw moment (0: no moment) [m]
      wind_direction: 0.0  # direction the wind blows towards, world frame, counter-clockwise from east [rad]
      wind_force: 0.0  # steady wind force on the hull [N]
    eye:
      delta_phi_90: 0.061086523819801536  # inter-receptor angle at +-90 deg (Eq. 3) [rad]
      dt_max: 0.14  # longest measurable Delta_t (bottom of the OF band) [s]
      dt_min: 0.01  # shortest measurable Delta_t (top of the OF band) [s]
      max_range: 20.0  # ray length beyond which no wall is seen [m]
      noise_sigma: 0.00055  # std of the Gaussian noise on Delta_t [s]
      quantum: 0.0005  # temporal resolution of Delta_t (0: none) [s]
      refresh_rate: 12.0  # LMS refresh rate [Hz]
    hovercraft:
      coriolis_factor: 1.6038  # factor of the Coriolis terms of Eqs. 1a-1b (printed: 2; a rigid body: 1; calibrated between them, docs/model.md)
      dt: 0.0005  # integration step (2 kHz) [s]
      inertia: 0.0125  # moment of inertia J about the yaw axis [kg m^2]
      length: 0.36  # hull length (collision box) [m]
      mass: 0.857  # mass m [kg]
      width: 0.21  # hull width (collision box) [m]
      zeta: 0.4518  # surge and sway viscous friction zeta_f = zeta_s at the nominal lift fan, 42 % (not in the paper: calibrated, see docs/model.md) [kg/s]
      zeta_lift_exponent: 1.8150  # zeta follows the lift fan as (mu / mu_42)^p (2.2; the law is an assumption, p calibrated); 0: constant
      thrusters:
        arm: 0.095  # moment arm r of the rear thrusters [m]
        k_t: 0.094  # static gain thrust/voltage K_T [N/V]
        lift_fan_min: 0.36  # lift fan signal at u_f <= -6 % (Table II)
        lift_fan_nominal: 0.42  # lift fan signal for u_f >= 0 (Table II)
        lift_fan_saccade: 0.36  # lift fan signal while the saccade lock holds (3.2.1: tau_psi ~ 72 ms under u_LiftFan = 36 %); 0: follow u_f
        u_batt: 8.2  # battery voltage U_batt [V]
/**/saccade_generator:
  ros__parameters:
    brake_time: 0.0  # beyond the paper (config/robust.yaml): hold the lock and the old set-point this long after a trigger, so the craft brakes before it turns; 0: off [s]
    creep_ratio: 0.0  # beyond the paper (config/robust.yaml): a saccade fires when the trigger signal has stayed above this fraction of trigger_threshold for creep_time (a craft braked into the closed end of a hairpin); 0: off
    creep_time: 1.0  # beyond the paper (config/robust.yaml): how long the trigger signal stays above creep_ratio times the threshold before the creeping craft's saccade fires (acts only with creep_ratio) [s]
    # fused_heading: the heading lock's (hovercraft graph and the launch file set it from heading_lock.fused_heading; a file that gives another value is refused, so a file layered under one that fuses leaves it out)
    initial_setpoint: 1.5707963267948966  # heading set-point before the first saccade (the corridor axis; REP 103, counter-clockwise from east) [rad]
    loop_limit: 0.0  # beyond the paper (config/robust.yaml): a saccade that would take the set-point's total turn since the start beyond +- this turns to the other side; 0: off [rad]
    loop_memory: 0.0  # beyond the paper (config/robust.yaml): the loop breaker's total turn decays with this time constant between saccades; 0: the total since the start [s]
    max_amplitude: 1.5707963267948966  # clamp of |amplitude| of a saccade (1: 'from -90 deg to +90 deg'; Fig. 6f) [rad]
    max_incidence: 1.5707963267948966  # clamp of |i_hat| [rad]
    min_isi: 2.25  # minimum inter-saccadic interval [s]
    opening_amplitude: 0.0  # beyond the paper (config/robust.yaml): a saccade whose side opening_ratio chose turns at least this far towards the opening (at most max_amplitude); 0: off [rad]
    opening_floor: 0.436  # beyond the paper (config/robust.yaml): opening_ratio divides a peak by the current +-90 deg reading or this, whichever is larger (the +-90 deg LMS band's bottom) [rad/s]
    opening_memory: 3.0  # beyond the paper (config/robust.yaml): decay time of opening_ratio's peaks [s]
    opening_ratio: 0.0  # beyond the paper (config/robust.yaml): a saccade turns towards the side whose +-90 deg reading fell below its recent peak / this (the wall it saw has ended); 0: off
    saccade_end_error: 0.03490658503988659  # heading error below which a saccade ends and the intersaccadic layer resumes [rad]
    side_weight_90: 0.0  # beyond the paper (config/robust.yaml): the side rule compares omega_45 + w omega_90 of each side; 0: the paper's omega_45 - omega_-45
    silent_flow: 0.0  # beyond the paper (config/robust.yaml): in Eq. 15 a silent +-30 deg facet beside one reading flow is taken to read this (at most its band's bottom, 0.218); 0: reads 0 (Eq. 15 as it is) [rad/s]
    startup_as_saccade: true  # start the ISI timer at t = 0 (start-up treated as a saccade)
    trigger_quantity: "inverse_ttc"  # 'inverse_ttc': Eq. 9's 1/TTC = (omega_15 + omega_-15) / sin 30 deg (3.2.1's example); 'sum': Eq. 10's raw sum
    trigger_threshold: 0.6108652381980153  # threshold of the saccade trigger (3.2.1: 35 deg/s) [rad/s]
    trigger_one_facet: false  # beyond the paper (config/robust.yaml): a +-15 deg facet reading 0 beside one reading flow counts as reading the same
    trigger_while_turning: false  # allow a new trigger while the previous saccade still turns the body (3.2.2: ISI >= Tr)
    turn_base: 1.5707963267948966  # angle added to the incidence to update the set-point [rad]
/**/intersaccadic:
  ros__parameters:
    blind_u_f_max: 1.0  # beyond the paper (config/robust.yaml): cap of u_f (integral held) while no frontolateral facet reads flow; u_f_max or more: off
    eye_check:
      stuck_refreshes: 0  # beyond the paper (config/fail_safe.yaml): an optic-flow set equal, bit for bit, to each of the last this many sets (not all 0) is frozen: the intersaccadic regulators do not take it; 0: off
    eye_rate: 12.0  # refresh rate of the eye whose optic flow the node receives: the regulators' first step is one period of it (the simulator's eye.refresh_rate) [Hz]
    forward_scale: 0.3288  # factor on C_Vf's gain (calibrated: docs/model.md); 1: K_2 in 1/rad as printed
    # fused_heading: the heading lock's (hovercraft graph and the launch file set it from heading_lock.fused_heading; a file that gives another value is refused, so a file layered under one that fuses leaves it out)
    inhibit: "outputs"  # what the saccadic lock clamps to zero: 'setpoints' (the OF set-points: the regulators brake and back off during a saccade), 'forward_setpoint' (forward set-point only, side output zero) or 'outputs' (u_f = u_s = 0, states frozen)
    k2: 0.14  # forward PI gain K_2 (Table I) [1/(rad)]
    k3: 0.15  # side lead gain K_3 (Table I) [s/rad]
    lead_a: 6.0  # side lead ratio a (Table I)
    lead_t: 0.2  # side lead time constant T (Table I) [s]
    max_dt: 0.5  # longest OF interval integrated; longer gaps restart the regulators' sampling [s]
    omega_set_fwd: 2.2689280275926285  # forward OF set-point (sum of both sides) [rad/s]
    omega_set_side: 1.5707963267948966  # side OF set-point (larger side) [rad/s]
    saccade_end_error: 0.03490658503988659  # heading error below which a saccade ends and the intersaccadic layer resumes [rad]
    silent_side_share: 0.0  # beyond the paper (config/robust.yaml): while one side reads no flow and the other does, the forward loop counts the silent side as this share of the seen one; 0: off (Eq. 6)
    tau2: 7.0  # forward PI zero tau_2 (Table I) [s]
    u_f_max: 1.0  # forward control saturation, forward thrust: Eq. 1's full range (the calibration's 0.8898 gains nothing, docs/model.md); lower: a bounded forward command
    u_f_min: -1.0  # forward control saturation, braking (reverse) thrust
    u_f_min_saccade: -1.0  # forward control saturation, braking, while the saccadic lock holds (set-point modes)
    u_s_max: 1.0  # side control saturation |u_s|
    # thrusters.*: the simulator's hovercraft.thrusters (written once, above)
/**/heading_lock:
  ros__parameters:
    control_period: 0.01  # control period: the heading lock's sample time [s]
    fused_heading: false  # beyond the paper (config/fail_safe.yaml): the whole autopilot reads the estimator's heading psi_hat (the compass filtered by the gyro) and rate instead of the raw readings (needs gyro_bias_bandwidth > 0)
    gyro_bias_bandwidth: 0.0  # beyond the paper (config/fail_safe.yaml): bandwidth of the gyro-bias estimator from the compass; 0: off [rad/s]
    k1: 30.0  # inner rate PI gain K_1 [1/(V s)]
    k_c: 0.5254022981349649  # compass gain K_c (9.17e-3 V/deg) [V/rad]
    k_g: 0.2864788975654116  # gyro gain K_g (5e-3 V/(deg/s)) [V/(rad/s)]
    k_psi: 0.7546  # outer heading loop gain K_psi (Table I prints 4; 4.1's timeline needs ~0.55-0.75; calibrated)
    max_yaw_rate: 0.8726646259971648  # yaw-rate set-point limit (section 5.3) [rad/s]
    tau1: 0.33  # inner rate PI zero tau_1 [s]
    sensor_tolerance: 0.005  # largest stamp difference between a compass reading and the gyro reading paired with it [s]
    u_psi_max: 1.0  # yaw control saturation |u_psi|
    # thrusters.*: the simulator's hovercraft.thrusters (written once, above)
/**/thrust_arbiter:
  ros__parameters:
    autostart: true  # configure and activate the node at start (false: wait, unconfigured, for a lifecycle manager or ros2 lifecycle set)
    control_period: 0.01  # control period: the watchdog's period; the default heading-lock timeout is 1.5 of it [s]
    battery:
      cutoff: 0.0  # beyond the paper (config/fail_safe.yaml): battery voltage below which the arbiter commands no translation, latched (a 2S LiPo at 3.5 V a cell: 7.0 V); 0: off (the graph's arbiter reads the simulator's battery topic) [V]
    input_names: ["heading_lock", "intersaccadic"]  # names of the command inputs; each has topics.<name>.* parameters
    lock_names: ["saccade"]  # names of the locks; each has locks.<name>.* parameters
    stall_timeout: 2.0  # wall time without any command after which one zero command is published (time the node's process was not run is not counted) [s]
    locks:
      saccade:
        priority: 150  # while engaged, masks every input of lower priority
        timeout: 0.0  # the lock expires when not refreshed for longer (0: never) [s]
        topic: "saccade/active"  # topic of this lock (Bool)
    # thrusters.*: the simulator's hovercraft.thrusters (written once, above)
    topics:
      heading_lock:
        axes: ["tz"]  # axes it commands, a subset of ['fx', 'fy', 'tz']
        priority: 200  # priority, higher wins
        required: true  # nothing is commanded while this input is not live
        strict: false  # use only commands stamped strictly before the arbitration time
        timeout: 0.015  # the input is live while its newest command is no older [s]
        topic: "heading_lock/cmd"  # topic of this input (WrenchStamped)
      intersaccadic:
        axes: ["fx", "fy"]  # axes it commands, a subset of ['fx', 'fy', 'tz']
        priority: 100  # priority, higher wins
        required: false  # nothing is commanded while this input is not live
        strict: true  # use only commands stamped strictly before the arbitration time
        timeout: 0.20833333333333331  # the input is live while its newest command is no older [s]
        topic: "intersaccadic/cmd"  # topic of this input (WrenchStamped)
