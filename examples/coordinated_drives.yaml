# Coordinated drives: where the three torques the controller asks for are
# beyond the drives' limits, all three are scaled by one factor, so that the
# torque keeps its direction (motor.saturation: common_scale).  The default
# clips each motor on its own, as three independent drivers do, which turns
# the torque out of the tilt's plane where two motors saturate.  With this,
# the LQR's edge between the wheels rises from 10 to 12 deg, as the MPC's
# does (docs/results.md), e.g.
#   ballbot recovery-map --config examples/coordinated_drives.yaml --symmetry \
#       --alpha-step 15 --beta-max 20 --beta-step 1 --out map_coordinated/
motor:
  saturation: common_scale
