# How much delay and packet loss does the letter's controller tolerate?
# The letter's team with periodic checks every 1 ms, its states sent over
# a network sampled every 1 ms: a constant delay of 0 to 50 ms by a loss
# rate of 0 to 30 % (6 x 4 = 24 cases), 50 s each (the letter's errors decay
# slowly: at 20 s none is within 0.05 rad). tradeoff.png shows the
# consensus error against the delay, one line per loss rate, and the
# largest delay at which every case reaches 0.05 rad.
#   drake-el study examples/network_study.yaml --output results/network_study
base:
  trigger: {mode: periodic}
  network: {sample_period: 0.001, transmit: periodic, delay: 0.0, loss: 0.0, seed: 1}
t_final: 50.0
grid:
  network.delay: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
  network.loss: [0.0, 0.1, 0.2, 0.3]
consensus_tolerance: 0.05
