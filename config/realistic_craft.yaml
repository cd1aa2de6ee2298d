# A realistic craft: the disturbances a small real hovercraft of this size (0.857 kg,
# 0.36 m x 0.21 m, 2S battery, hobby thrusters, MEMS gyro and compass, 8 LMS facets) would
# see indoors, layered over an autopilot's file:
#   hovercraft run --params config/robust.yaml --params config/realistic_craft.yaml ...
#   hovercraft generalise --params config/robust.yaml --craft config/realistic_craft.yaml
# It changes the simulated craft, its sensors and the air only (the simulator's section),
# never the autopilot.  Each value says where it comes from: the paper (Serres & Ruffier
# 2015) and the real LORA hovercraft it models (Roubieu et al. 2014, its ref. [18]), the LMS
# characterisation in real light (Expert et al. 2011, its ref. [43]), a datasheet class
# (the kind of part, not a part number), or a stated assumption; SI units (rad, rad/s).
# The names are the simulator's disturbances (docs/model.md, "A craft that is not ideal").
/**/simulator:
  ros__parameters:
    disturbances:
      # --- the craft ---
      mass_scale: 1.05  # assumption: +5 % (a heavier battery pack or the wiring the model leaves out; Roubieu et al. 2014 weigh one craft, not the spread)
      inertia_scale: 1.05  # assumption: follows the mass (the same added mass at the same places)
      friction_scale: 1.1  # assumption: +10 %: zeta is calibrated on the paper's figures (docs/model.md), not measured on a floor; another floor differs
      thrust_gain_left: 0.97  # assumption: +-3 % between two hobby motor-propeller pairs of one batch (datasheet class: brushed coreless motors)
      thrust_gain_right: 1.03  # assumption: the other rear thruster of the pair (an asymmetric pair yaws the craft: the heading lock's integral holds it)
      thrust_gain_lateral: 0.97  # assumption: as the rear pair's spread
      thruster_lag: 0.03  # [s] assumption: a small motor's spin-up time constant (tens of ms for a coreless motor with a 5 cm propeller); the paper's thrust follows at once
      battery_start: 8.2  # [V] the paper's U_batt (Eq. 1, Table I), a charged 2S LiPo under load
      battery_end: 7.6  # [V] datasheet class: a 2S LiPo (4.2 V a cell full, 3.7 V nominal) after a few minutes of a ~10-minute pack
      battery_duration: 120.0  # [s] assumption: the sag reached over two minutes, the longest test-corridor flight
      # --- the eye ---
      eye_drop_rate: 0.05  # assumption: 5 % of a facet's refreshes lost; Expert et al. 2011: the LMS refresh rate depends on the light, 12 Hz being its average under good indoor lighting (the paper, section 2.2)
      eye_latency: 0.02  # [s] assumption: one processing frame of the LMS microcontroller before a reading is sent
      eye_azimuth_error: 0.017453292519943295  # [rad] 1 deg, assumption: the tolerance of hand-mounted facets
      # --- the gyro and the compass ---
      gyro_bias: 0.008726646259971648  # [rad/s] 0.5 deg/s, datasheet class: a MEMS rate gyro's residual bias after a start-up calibration (its raw turn-on bias is several deg/s)
      gyro_random_walk: 3.490658503988659e-05  # [rad/s/sqrt(s)] 0.002 deg/s/sqrt(s), datasheet class: a consumer MEMS gyro's bias drift
      gyro_noise: 0.0017453292519943296  # [rad/s] 0.1 deg/s per 100 Hz sample, datasheet class: a noise density of about 0.015 deg/s/sqrt(Hz)
      compass_noise: 0.017453292519943295  # [rad] 1 deg, datasheet class: a 3-axis magnetometer's heading noise indoors
      compass_bias: 0.08726646259971647  # [rad] 5 deg, assumption: the pull of steel in an indoor floor or wall
      compass_bias_distance: 5.0  # [m] assumption: reached over 5 m of travel
      # --- the air ---
      wind_force: 0.003  # [N] assumption: an indoor draught of 0.5 m/s on the hull's 0.36 m x 0.06 m side: 0.5 rho Cd A v^2 = 0.5 * 1.2 * 1.0 * 0.02 * 0.25
      wind_direction: 0.0  # [rad] assumption: across the first legs of most corridors (world frame, REP 103)
      gust_force: 0.002  # [N] assumption: gusts of two thirds of the draught (standard deviation)
      gust_time_constant: 2.0  # [s] assumption: a room's slow draught
