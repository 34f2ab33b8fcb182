# The compound controller's residual on the LQR with the ball's position free
# (controllers/lqr.py, position_free_gain): the LQR about the anchor nearest
# the ball, which holds the ball where it is instead of pulling it back to the
# origin.  The base of the library's demonstrations (ballbot library clone):
# the library's recoveries travel up to a metre and end held there, which a
# residual on the LQR about the origin, blind to the ball's position, cannot
# undo (docs/training.md, "Demonstrations").
controller:
  residual_base: lqr_free
