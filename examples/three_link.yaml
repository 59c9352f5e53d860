# The letter's loop with three-link arms in place of two-link ones: the
# letter's graph (ring 1->2->3->4->1, the leader pins 1 and 3), gains,
# observer and trigger; only the robot changes. The third joint's leader
# trajectory, the arms' parameters and the third joint's disturbances are
# ours. Every arm has as many joints as the leader has amplitudes.
t_final: 60.0  # kappa = 0.1: the position errors decay like e^(-0.1 t)
leader:
  amplitude: [1.0, 1.0, 0.5]
  frequency: [1.0, 1.0, 0.5]
  phase: [0.0, 1.5707963267948966, 0.0]
  offset: [0.0, 0.0, 0.0]
followers:
  - nominal: {masses: [1.0, 0.8, 0.5], lengths: [1.0, 0.8, 0.5]}
    actual: {masses: [1.2, 0.9, 0.55], lengths: [1.0, 0.8, 0.5]}
    q0: [-1.1, 1.1, 0.3]
    v0: [-0.8, 0.8, 0.0]
    disturbance:
      - [{amplitude: 0.1, frequency: 0.3, phase: 0.0}]
      - [{amplitude: 0.2, frequency: 0.5, phase: 0.0}]
      - [{amplitude: 0.05, frequency: 0.4, phase: 0.0}]
  - nominal: {masses: [1.0, 0.8, 0.5], lengths: [1.0, 0.8, 0.5]}
    actual: {masses: [0.9, 0.95, 0.45], lengths: [1.0, 0.8, 0.5]}
    q0: [-1.1, 1.1, 0.3]
    v0: [-0.8, 0.8, 0.0]
    disturbance:
      - [{amplitude: 0.2, frequency: 0.5, phase: 1.5707963267948966}]
      - [{amplitude: 0.05, frequency: 0.53, phase: 1.5707963267948966}]
      - [{amplitude: 0.05, frequency: 0.2, phase: 0.5}]
  - nominal: {masses: [1.0, 0.8, 0.5], lengths: [1.0, 0.8, 0.5]}
    actual: {masses: [1.1, 0.7, 0.6], lengths: [1.0, 0.8, 0.5]}
    q0: [-1.1, 1.1, 0.3]
    v0: [-0.8, 0.8, 0.0]
    disturbance:
      - [{amplitude: 0.75, frequency: 0.5, phase: 0.12}]
      - [{amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]
      - [{amplitude: 0.1, frequency: 0.3, phase: 0.0}]
  - nominal: {masses: [1.0, 0.8, 0.5], lengths: [1.0, 0.8, 0.5]}
    actual: {masses: [1.3, 1.0, 0.5], lengths: [1.0, 0.8, 0.5]}
    q0: [-1.1, 1.1, 0.3]
    v0: [-0.8, 0.8, 0.0]
    disturbance:
      - [{amplitude: 0.3, frequency: 0.1, phase: 1.5707963267948966}]
      - [{amplitude: 0.2, frequency: 0.5, phase: 0.0}]
      - [{amplitude: 0.05, frequency: 0.6, phase: 1.5707963267948966}]
