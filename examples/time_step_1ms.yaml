# A 1 ms plant step: converged at the recovery edge (identical to 0.5 ms on a
# 108-cell LQR map), about 4 times slower than the default 5 ms, whose maps
# put the edge 2-4 degrees further out in most directions (README, "Time
# step and speed").  Use with any command's --config, e.g.
#   ballbot compare --config examples/time_step_1ms.yaml --alpha-step 30 \
#       --beta-max 18 --beta-step 2 --out cmp_1ms/
contact:
  time_step: 0.001
