# The ball's contact mesh made by the project (ballbot_drake/ball_mesh.py):
# a geodesic icosphere, 20 x 14^2 = 3920 triangles fanned to the centre,
# in place of Drake's 0.01 m sphere mesh (8192).  Its patch on the floor
# has 32-42 polygons along a recovery where Drake's has 42-92: about a
# tenth faster a plant step.  Not the default: off the convergence grid
# (alpha 105, beta 11 deg) the LQR recovers at 2 ms and falls at 0.5 ms
# (docs/time_step.md#the-balls-mesh).  Compare the speed with
#   python benchmarks/sim_speed.py --config examples/ball_icosphere.yaml
contact:
  ball_mesh: icosphere
  ball_icosphere_frequency: 14
