# The robust autopilot for a real craft: BEYOND THE PAPER.  Not a reading of Serres & Ruffier
# (2015): mechanisms the paper does not have (each off in the defaults, config/hovercraft.yaml)
# and values searched for robustness rather than read from the text (docs/model.md, "Beyond
# the paper").  It senses what the paper's autopilot senses, the optic flow, the gyro and the
# compass (never the ground truth), and changes nothing of the craft or its eye.
#   hovercraft run --params config/robust.yaml ...
#   hovercraft robustness --world s_turn --heading-span 30 --params config/robust.yaml
#   hovercraft reproduce          (flies it as the variant `robust`)
# Relative to the shipped defaults of the trial 208 reading (zeta 0.4468 kg/s, p 1.8765,
# Coriolis factor 1.7595, forward_scale 0.3276, K_psi 0.7099, u_f_max 0.8617): every value not
# set here is the default's, and the craft and its eye are the default ones.
# Values: bench/tune_robust.py on those defaults (CMA-ES on maps of 100-200 flights in
# s_turn, lmaze_0.8, narrow_0.7, bend120_1.2, baffles; the other ten corridors held out of
# the search): a 45-trial search (its trial 36), then 70 trials from it and 83 more from the
# best of those (trial 29 of the last; docs/model.md, "How the values were found").
/**/saccade_generator:
  ros__parameters:
    side_weight_90: 1.0794  # the side rule weighs the +-90 deg facets (beyond the paper)
    loop_limit: 4.0908  # the loop breaker's bound on the set-point's total turn [rad] (234 deg)
    brake_time: 0.5395  # a saccade brakes this long before it turns [s]
    max_incidence: 1.2210  # clamp of |i_hat| [rad] (default 90 deg; here 70 deg)
    max_amplitude: 1.6708  # clamp of a saccade's amplitude [rad] (default 90 deg; here 95.7 deg)
    trigger_threshold: 0.6774  # [rad/s] (default 35 deg/s = 0.611)
    min_isi: 1.7474  # [s] (default 2.25)
/**/intersaccadic:
  ros__parameters:
    u_f_max: 0.7051  # a bounded forward command (default 0.8617)
    forward_scale: 0.2603  # (default 0.3276)
    omega_set_side: 1.1842  # [rad/s] (default 90 deg/s = 1.571)
/**/heading_lock:
  ros__parameters:
    k_psi: 0.7258  # (default 0.7099)
