# How much delay and packet loss does the letter's controller tolerate?
# The letter's team with periodic checks every 1 ms, its states sent over
# a network sampled every 1 ms: a constant delay of 0, 5, 10 and 20 ms
# (a first grid of 50 s runs left 0.057 rad at 10 ms) by a loss rate of
# 0, 15 and 30 % (4 x 3 = 12 cases), 100 s each (the letter's errors decay
# slowly: at 20 s none is within 0.05 rad, at 50 s a 5 ms delay only from
# 44 s on; the last 10 % of 100 s is the error the network leaves).
# tradeoff.png shows the consensus error against the delay, one line per
# loss rate, and the largest delay at which every case reaches 0.05 rad.
#   drake-el study examples/network_study.yaml --output results/network_study --jobs 1
base:
  trigger: {mode: periodic}
  network: {sample_period: 0.001, transmit: periodic, delay: 0.0, loss: 0.0, seed: 1}
t_final: 100.0
grid:
  network.delay: [0.0, 0.005, 0.01, 0.02]
  network.loss: [0.0, 0.15, 0.3]
consensus_tolerance: 0.05
