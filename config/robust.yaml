# The robust autopilot: beyond the paper (docs/model.md, "Beyond the paper").
/**/saccade_generator:
  ros__parameters:
    brake_time: 1.0
/**/intersaccadic:
  ros__parameters:
    blind_u_f_max: 0.3
