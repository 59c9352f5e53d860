# Girard's dynamic triggering rule on the letter's scenario with a boundary
# layer (compare's variant 8): eta_i integrates d/dt eta_i = -lambda_i eta_i - h_i
# and an event comes when theta_i h_i >= eta_i. It takes fewer events than the
# static rule with the same boundary layer (compare's variant 3), but with
# min_interval 0 both pile up after about 5 s until the stall detection stops
# the run (docs/results.md); a min_interval > 0 bounds them.
controller: {switching: saturation, boundary_layer: 0.05}
trigger:
  mode: dynamic
  min_interval: 0.0
  rate: [1.0]   # lambda_i, one value for every follower (or one per follower)
  theta: [1.0]
  eta0: [1.0]   # eta_i(0) >= 0
