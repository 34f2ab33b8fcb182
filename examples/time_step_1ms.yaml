# A 1 ms plant step: converged at the recovery edge for the LQR (identical
# to 0.5 ms on a 108-cell map), about 4 times slower than the default 5 ms,
# whose maps put the edge 2-4 degrees further out in most directions.  A
# trained policy needs 0.5 ms (time_step_0p5ms.yaml).  README, "Time step
# and speed".  Use with any command's --config, e.g.
#   ballbot recovery-map --config examples/time_step_1ms.yaml --alpha-step 30 \
#       --beta-max 18 --beta-step 2 --out map_1ms/
contact:
  time_step: 0.001
