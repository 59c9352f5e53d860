# Girard's dynamic triggering rule (trigger.mode: dynamic) on the letter's
# scenario with a boundary layer: eta_i integrates
# d/dt eta_i = -lambda_i eta_i - h_i, and an event comes when
# theta_i h_i >= eta_i (docs/modelling-choices.md, "Where events are detected").
#
# The settings, and why:
# - controller.switching: saturation (boundary layer 0.05): with the letter's
#   sign(s) both rules are Zeno from t = 0 (compare's variants 1 and 7).
# - trigger.min_interval: 0.001 s, drake_el's default time regularization:
#   with 0 both rules pile up events after about 4.4-4.9 s until the stall
#   detection stops the run (compare's variants 3 and 8, docs/results.md).
# - t_final: 5 s, what fits in 2 minutes on 2 cores (the run costs about
#   90 s of CPU time; it is single-threaded).
# - rate, theta, eta0: 1, 1, 1, as in compare's variant 8 (not tuned).
#
# Measured here (drake 1.51.1, on 2 cores shared with other jobs, so the wall
# times are longer than on an idle machine; CPU time is user + sys):
#   drake-el simulate examples/dynamic.yaml --output DIR --no-figures
#     events per follower [3533, 3556, 3539, 3545]; 91 s CPU (511 s wall);
#     without --no-figures the same events, 86 s CPU (278 s wall)
#   the static rule in the same settings: this file with mode: witness
#   (rate, theta, eta0 unused), the same command
#     events per follower [3816, 3838, 3816, 3867]; 54 s CPU (204 s wall)
#   The dynamic rule takes 7.6 % fewer events; the tracking is the same
#   (RMS position error 1.07-1.22 rad under both: kappa = 0.1 converges
#   slowly, the arms are still far from the leader at 5 s).
#
# The saving is the first seconds'. Events of follower 1 up to t (dynamic /
# static): 1 s: 260 / 485, 2 s: 735 / 1123, 3 s: 1534 / 1972, 4 s: 2534 /
# 2972, 5 s: 3533 / 3816. The dynamic rule fires at every 1 ms check from
# about 2.6 s on, the static one from about 4.6 s on; from then on both take
# the 1000 events per second that min_interval allows, and the dynamic rule
# keeps its lead of about 280 events per follower and gains nothing more:
# over 12 s (t_final: 12 in this file and its static copy) 10533-10556
# against 10816-10867 events, 2.7 % fewer (113 s and 70 s CPU). eta_i turns
# negative at about 3.4 s and stays there (-0.34 at 5 s, -0.46 at 12 s):
# in the blackout after each event h_i > 0 goes on being integrated, so the
# rule theta_i h_i >= eta_i no longer waits for h_i >= 0.
t_final: 5.0
controller: {switching: saturation, boundary_layer: 0.05}
trigger:
  mode: dynamic
  min_interval: 0.001
  rate: [1.0]   # lambda_i, one value for every follower (or one per follower)
  theta: [1.0]
  eta0: [1.0]   # eta_i(0) >= 0
