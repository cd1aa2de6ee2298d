# The robust autopilot for a real craft: BEYOND THE PAPER.  Not a reading of Serres & Ruffier
# (2015): mechanisms the paper does not have (each off in the defaults, config/hovercraft.yaml)
# and values searched for robustness rather than read from the text (docs/model.md, "Beyond
# the paper").  It senses what the paper's autopilot senses, the optic flow, the gyro and the
# compass (never the ground truth), and changes nothing of the craft or its eye.
#   hovercraft run --params config/robust.yaml ...
#   hovercraft robustness --world s_turn --heading-span 30 --params config/robust.yaml
#   hovercraft reproduce          (flies it as the variant `robust`)
# Values: trial 7 of bench/tune_robust.py (CMA-ES from the defaults with a 0.5 s brake,
# 11 trials, maps of 120 flights in s_turn, u_turn, lmaze_1.0, lmaze_right_0.9, narrow_0.7;
# the other corridors held out).
/**/saccade_generator:
  ros__parameters:
    brake_time: 0.477  # a saccade brakes this long before it turns [s]
    trigger_threshold: 0.621  # [rad/s] (default 35 deg/s = 0.611)
    min_isi: 2.405  # [s] (default 2.25)
/**/intersaccadic:
  ros__parameters:
    blind_u_f_max: 0.814  # cap of u_f while no frontolateral facet reads flow
    u_f_max: 0.912  # a bounded forward command (default 1)
    forward_scale: 0.367  # (default 0.378)
    omega_set_side: 1.527  # [rad/s] (default 90 deg/s = 1.571)
/**/heading_lock:
  ros__parameters:
    k_psi: 0.566  # (default 0.578)
