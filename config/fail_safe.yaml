# The autopilot's answers to a craft that is not ideal: BEYOND THE PAPER.  Three mechanisms
# the paper does not have, each off in the defaults (config/hovercraft.yaml) and in the
# paper's reading (config/paper_literal.yaml), switched on here; layered over an autopilot's
# file, before the craft's:
#   hovercraft run --params config/robust.yaml --params config/fail_safe.yaml \
#       --params config/realistic_craft.yaml ...
#   hovercraft generalise --params config/robust.yaml --craft config/fail_safe.yaml \
#       --craft config/realistic_craft.yaml
# It changes no tuned value of the file under it (docs/model.md, "A craft that is not
# ideal": what each does, its test and its ablation).  The batch engine's (run, generalise,
# tolerance, robustness): the graph's heading lock refuses fused_heading with a one-line
# error, as the graph has no fused heading yet; the graph's arbiter takes battery.cutoff
# (it reads the simulator's battery topic), so `hovercraft graph` can fly this file without
# the heading_lock section's fused_heading (test/test_battery_graph.py flies the cut-off).
/**/intersaccadic:
  ros__parameters:
    eye_check:
      stuck_refreshes: 2  # a frozen eye: an optic-flow set equal bit for bit to the last two is not taken (none of the 23,169 sets of the 55 paper flights equals the last three; 2 equal the last two)
/**/heading_lock:
  ros__parameters:
    gyro_bias_bandwidth: 0.3  # [rad/s] the gyro-bias estimator from the compass: a 3 deg/s bias is learnt within 5 % in 40 s (test/test_disturbances.py)
    fused_heading: true  # the whole autopilot reads the compass filtered by the gyro: the realistic craft's largest cost was its compass noise (docs/model.md)
/**/thrust_arbiter:
  ros__parameters:
    battery:
      cutoff: 7.0  # [V] no translation below 3.5 V a cell of the 2S LiPo, latched (the flat battery of test/test_failsafe.py: every flight safe at 7.0 and 6.8 V, 2 of 35 at a wall at 6.4 V)
