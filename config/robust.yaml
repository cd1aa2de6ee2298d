# The robust autopilot for a real craft: BEYOND THE PAPER.  Not a reading of Serres & Ruffier
# (2015): mechanisms the paper does not have (each off in the defaults, config/hovercraft.yaml)
# and values searched for robustness rather than read from the text (docs/model.md, "Beyond
# the paper").  It senses what the paper's autopilot senses, the optic flow, the gyro and the
# compass (never the ground truth), and changes nothing of the craft or its eye.
#   hovercraft run --params config/robust.yaml ...
#   hovercraft robustness --world s_turn --heading-span 30 --params config/robust.yaml
#   hovercraft reproduce          (flies it as the variant `robust`)
# Relative to the shipped defaults: every value not set here is the default's.
# Values: trial 23 of bench/tune_robust.py (CMA-ES, 30 trials, maps of 100 flights in s_turn,
# lmaze_0.8, narrow_0.7, bend120_1.2, baffles; the other ten corridors held out).
/**/saccade_generator:
  ros__parameters:
    side_weight_90: 2.475  # the side rule weighs the +-90 deg facets (beyond the paper)
    loop_limit: 4.057  # the loop breaker's bound on the set-point's total turn [rad] (232 deg)
    brake_time: 0.077  # a saccade brakes this long before it turns [s]
    max_incidence: 1.367  # clamp of |i_hat| [rad] (default 90 deg; here 78 deg)
    max_amplitude: 1.709  # clamp of a saccade's amplitude [rad] (default 90 deg; here 98 deg)
    trigger_threshold: 0.648  # [rad/s] (default 35 deg/s = 0.611)
    min_isi: 2.198  # [s] (default 2.25)
/**/intersaccadic:
  ros__parameters:
    blind_u_f_max: 0.814  # cap of u_f while no frontolateral facet reads flow
    forward_scale: 0.393  # (default 0.378)
    omega_set_side: 1.241  # [rad/s] (default 90 deg/s = 1.571)
/**/heading_lock:
  ros__parameters:
    k_psi: 0.599  # (default 0.578)
