# Girard's dynamic triggering rule on the letter's scenario with a boundary
# layer (compare's variant 8): eta_i integrates d/dt eta_i = -lambda_i eta_i - h_i
# and an event comes when theta_i h_i >= eta_i. Its events against the static
# rule's with the same boundary layer (variant 3): docs/results.md.
controller: {switching: saturation, boundary_layer: 0.05}
trigger:
  mode: dynamic
  min_interval: 0.0
  rate: [1.0]   # lambda_i, one value for every follower (or one per follower)
  theta: [1.0]
  eta0: [1.0]   # eta_i(0) >= 0
