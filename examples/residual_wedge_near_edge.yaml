# The shipped policy's training env (examples/residual_wedge.yaml: the canonical
# wedge) with the initial tilts drawn nearer the recovery edge: beta uniform in
# [8, 18] deg rather than the default [4, 18].  Below 8 deg the LQR recovers in
# every direction and the gated residual barely matters, so those episodes teach
# the residual little; the paper does not say how its initial tilts were drawn.
# A training experiment (docs/results.md, "How the policy was chosen").
controller:
  residual_wedge_deg: 120.0
gym:
  reset_beta_min_deg: 8.0
  reset_beta_max_deg: 18.0
