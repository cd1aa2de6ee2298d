# The reading the golden flights were recorded with (test/data/golden/record.py,
# test/test_golden.py).  The goldens are the engines' reference, not the model's best
# reading: they fly under these values whatever the shipped defaults become, so that a
# change of the defaults does not move them.  Every parameter not named here is the
# dataclasses' default.
/**/simulator:
  ros__parameters:
    hovercraft:
      zeta: 1.11
      zeta_lift_exponent: 1.15
      coriolis_factor: 2.0
/**/intersaccadic:
  ros__parameters:
    forward_scale: 0.378
    u_f_max: 1.0
/**/heading_lock:
  ros__parameters:
    k_psi: 0.578
