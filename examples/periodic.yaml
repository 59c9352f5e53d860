# Periodic event-triggered control: h_i of eq. (10) is checked every 1 ms
# (no witness); inter-event times are multiples of the period.
trigger: {mode: periodic, period: 0.001, min_interval: 0.0}
