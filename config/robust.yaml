# The robust autopilot for a real craft: BEYOND THE PAPER.  Not a reading of Serres & Ruffier
# (2015): mechanisms the paper does not have (each off in the defaults, config/hovercraft.yaml)
# and values searched for robustness rather than read from the text (docs/model.md, "Beyond
# the paper").  It senses what the paper's autopilot senses, the optic flow, the gyro and the
# compass (never the ground truth), and changes nothing of the craft or its eye.
#   hovercraft run --params config/robust.yaml ...
#   hovercraft robustness --world s_turn --heading-span 30 --params config/robust.yaml
#   hovercraft reproduce          (flies it as the variant `robust`)
# Relative to the shipped defaults of the trial 72 reading (zeta 0.4518 kg/s, p 1.8150,
# Coriolis factor 1.6038, forward_scale 0.3288, K_psi 0.7546, u_f_max 1): every value not
# set here is the default's, and the craft and its eye are the default ones.
# Values: bench/tune_robust.py on those defaults (CMA-ES on maps of 100-300 flights in
# s_turn, lmaze_0.8, narrow_0.7, bend120_1.2, baffles; the other ten corridors held out of
# the search): after the searches of the side weight and loop breaker (docs/model.md), a
# 70-trial search with the silent-facet and opening rules added, then 45 and 60 trials from
# its best with timeouts weighed; on the trial 72 craft, 100 more from that file; then, with
# the blind side's share added, 40 trials on the five corridor families' training corridors;
# then, with the opening's amplitude floor and the loop breaker's memory added (#24), 150
# CMA-ES trials on 30 training corridors of each family (3 starts) and the s_turn and baffles
# maps, scored by the rates' 95 % Wilson lower bounds, the best six flown on 60 validation
# corridors of each family and the best there shipped (trial 136; docs/model.md, "What fails
# on the families' training corridors"), every value given to three significant digits (the
# rounded file is the one measured).  Then the creep trigger (#24): creep_ratio and creep_time
# from a grid of six on the first 200 polyline training corridors, the best two flown on 60
# validation corridors of each family and the better there shipped (docs/model.md, "What fails
# on the families' training corridors").
/**/saccade_generator:
  ros__parameters:
    opening_ratio: 2.58  # turn towards the side whose wall has just ended (beyond the paper)
    opening_memory: 3.77  # how long an ended wall is remembered [s]
    opening_floor: 0.170  # the reading a peak is divided by at least [rad/s]
    opening_amplitude: 1.19  # a saccade towards an opening turns at least this far [rad] (68.2 deg; beyond the paper)
    creep_ratio: 0.900  # a saccade fires when the trigger signal stays above this fraction of its threshold for creep_time (a craft braked into a hairpin's closed end; beyond the paper)
    creep_time: 0.500  # [s]
    silent_flow: 0.172  # a silent +-30 deg facet counts as reading this in Eq. 15 [rad/s]
    side_weight_90: 0.236  # the +-90 deg facets' weight in the side rule
    loop_limit: 3.88  # the loop breaker's bound on the set-point's recent total turn [rad] (222 deg)
    loop_memory: 28.9  # the loop breaker forgets a turn with this time constant [s] (beyond the paper)
    brake_time: 0.237  # a saccade brakes this long before it turns [s]
    max_incidence: 1.43  # clamp of |i_hat| [rad] (default 90 deg; here 81.9 deg)
    max_amplitude: 2.03  # clamp of a saccade's amplitude [rad] (default 90 deg; here 116 deg)
    trigger_threshold: 0.648  # [rad/s] (default 35 deg/s = 0.611)
    min_isi: 1.93  # [s] (default 2.25)
    saccade_end_error: 0.0451  # [rad] (default 2 deg = 0.0349; here 2.58 deg)
/**/intersaccadic:
  ros__parameters:
    u_f_max: 0.872  # a bounded forward command (default 1: Eq. 1's full range)
    forward_scale: 0.326  # (default 0.3288)
    omega_set_side: 1.31  # [rad/s] (default 90 deg/s = 1.571)
    silent_side_share: 0.249  # the blind side: a silent side counts as this share of the seen side's flow in the forward sum (beyond the paper)
/**/heading_lock:
  ros__parameters:
    k_psi: 0.776  # (default 0.7546)
