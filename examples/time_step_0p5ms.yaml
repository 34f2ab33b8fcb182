# A 0.5 ms plant step: converged at the recovery edge for the LQR and, to 2
# cells of 108 against 0.25 ms, for the shipped compound policy, whose kicks
# are faster than the LQR's swing (1 ms still differs from 0.5 ms in 7
# cells).  About 8 times slower than the default 5 ms.  README, "Time step
# and speed".  Use with any command's --config, e.g.
#   ballbot compare --config examples/time_step_0p5ms.yaml --alpha-step 30 \
#       --beta-max 18 --beta-step 2 --out cmp_0p5ms/
contact:
  time_step: 0.0005
