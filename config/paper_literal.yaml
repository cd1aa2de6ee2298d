# The letter of the paper: the values as printed, where the defaults (config/hovercraft.yaml)
# read the text otherwise (docs/model.md, "Readings").  Every other parameter keeps its default.
#   hovercraft run --params config/paper_literal.yaml ...
#   hovercraft reproduce          (flies it as the variant `paper_literal`)
#   ros2 run saccadic_hovercraft <node> --ros-args --params-file config/hovercraft.yaml \
#       --params-file config/paper_literal.yaml
/**/simulator:
  ros__parameters:
    hovercraft:
      # Not printed; Table I writes G_Vf's static gain as 2 K_T U_batt, which Eq. 1a gives
      # for zeta = 1 kg/s.
      zeta: 1.0
      # Section 2.2 says the friction depends on the lift fan, but gives no law: constant.
      zeta_lift_exponent: 0.0
      # Eqs. 1a-1b as printed: 2 m V_s psi_dot, 2 m V_f psi_dot.
      coriolis_factor: 2.0
      thrusters:
        # Table II's law of u_f during saccades too (u_f = 0 there: 42 %).
        lift_fan_saccade: 0.0
/**/thrust_arbiter:
  ros__parameters:
    thrusters:
      lift_fan_saccade: 0.0
/**/saccade_generator:
  ros__parameters:
    # Eq. 10 and 'TTC = 0.82 s': 35 deg/s on the raw sum omega_15 + omega_-15.
    trigger_quantity: "sum"
    # Only the minimum ISI of 2.25 s holds a new saccade back.
    trigger_while_turning: true
/**/heading_lock:
  ros__parameters:
    k_psi: 4.0  # Table I
/**/intersaccadic:
  ros__parameters:
    forward_scale: 1.0  # K_2 = 0.14 as printed, OF in rad/s
    u_f_max: 1.0  # Eq. 1's full range of the forward signal
