# The reference of docs/time_step.md: a plant step 4 times finer than the
# default 2 ms.  The default gives the same outcomes at the recovery edge
# (benchmarks/edge_convergence.py); use this to check a result of your own,
# e.g.
#   ballbot recovery-map --config examples/reference_step.yaml --alpha-step 30 \
#       --beta-max 18 --beta-step 2 --out map_ref/
contact:
  time_step: 0.0005
