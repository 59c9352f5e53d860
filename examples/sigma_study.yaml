# The event-triggering trade-off on the letter's scenario: sigma and a of
# eq. (10) on a 3 x 3 grid, periodic checks every 1 ms (the letter's
# trigger with witness detection piles up events; see compare), 20 s each.
#   drake-el study examples/sigma_study.yaml --output results/sigma_study
base: letter.yaml
t_final: 20.0
grid:
  trigger.sigma: [0.1, 0.3, 0.6]
  trigger.a: [0.1, 1.0, 10.0]
  trigger.mode: [periodic]
