# The autopilot's answers to a craft that is not ideal: BEYOND THE PAPER.  Three mechanisms
# the paper does not have, each off in the defaults (config/hovercraft.yaml) and in the
# paper's reading (config/paper_literal.yaml), switched on here; layered over an autopilot's
# file, before the craft's:
#   hovercraft run --params config/robust.yaml --params config/fail_safe.yaml \
#       --params config/realistic_craft.yaml ...
#   hovercraft generalise --params config/robust.yaml --craft config/fail_safe.yaml \
#       --craft config/realistic_craft.yaml
# It changes no tuned value of the file under it (docs/model.md, "A craft that is not
# ideal": what each does, its test and its ablation).  The batch engine and the graph fly
# it alike: the graph's heading lock publishes its fused heading (heading_lock/heading),
# which the saccade generator and the intersaccadic node read in place of the compass
# (their fused_heading, which hovercraft graph and the launch file set from the heading
# lock's; test/test_fused_graph.py), and its arbiter reads the simulator's battery topic
# for the cut-off (test/test_battery_graph.py).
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
