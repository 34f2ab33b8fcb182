# The project's earlier default, for comparison only: a 5 ms "lagged" step,
# 5 rollers a row, the ball's 0.04 m mesh in Drake's default pose.  Not
# converged at the recovery edge (its edge lies 2 deg too far out toward
# alpha 0, 60, 120, ...) and not three-fold symmetric; about 3x faster
# (docs/time_step.md).  The estimator's tilt vector and the residual gate
# are today's.
contact:
  time_step: 0.005
  discrete_contact_approximation: lagged
  ball_resolution_hint: 0.04
  ball_mesh_diagonal_up: false
robot:
  rollers_per_row: 5
