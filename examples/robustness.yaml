# How robust is the letter's controller? 64 Monte Carlo draws of the
# letter's scenario with periodic checks every 1 ms, 50 s each (the
# tracking errors decay slowly, kappa = 0.1: about 0.3 rad are left at
# 20 s): every actual link mass within +-30 % of the letter's (the nominal
# model stays), and every disturbance phase uniform on [0, 2 pi).
#   drake-el study examples/robustness.yaml --output results/robustness
base: letter.yaml
t_final: 50.0
grid:
  trigger.mode: [periodic]
random:
  samples: 64
  seed: 2026
  draws:
    followers[*].actual.masses: {distribution: uniform, low: -0.3, high: 0.3, apply: relative}
    followers[*].disturbance[*][*].phase: {distribution: uniform, low: 0.0, high: 6.283185307179586}
consensus_tolerance: 0.05
