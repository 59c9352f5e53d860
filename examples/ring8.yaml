# Eight followers: a directed ring 1->2->...->8->1 plus chords 1->5 and 4->8,
# the leader pins followers 1 and 5. Followers alternate the letter's four arms
# (actual masses) and start spread out.
t_final: 30.0
graph:
  adjacency:
    - [0, 0, 0, 0, 0, 0, 0, 1]
    - [1, 0, 0, 0, 0, 0, 0, 0]
    - [0, 1, 0, 0, 0, 0, 0, 0]
    - [0, 0, 1, 0, 0, 0, 0, 0]
    - [0.5, 0, 0, 1, 0, 0, 0, 0]
    - [0, 0, 0, 0, 1, 0, 0, 0]
    - [0, 0, 0, 0, 0, 1, 0, 0]
    - [0, 0, 0, 0.5, 0, 0, 1, 0]
  pinning: [1, 0, 0, 0, 1, 0, 0, 0]
followers:
  - actual: {masses: [1.2, 1.1]}
    q0: [-1.10, 1.10]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.1, frequency: 0.3, phase: 0.0}], [{amplitude: 0.2, frequency: 0.5, phase: 0.0}]]
  - actual: {masses: [0.9, 1.2]}
    q0: [-0.90, 1.00]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.2, frequency: 0.5, phase: 1.5707963267948966}], [{amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]]
  - actual: {masses: [1.1, 0.9]}
    q0: [-0.70, 0.90]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.75, frequency: 0.5, phase: 0.12}], [{amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]]
  - actual: {masses: [1.3, 1.25]}
    q0: [-0.50, 0.80]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.4, frequency: 0.45, phase: 0.7}], [{amplitude: 0.4, frequency: 0.5, phase: 1.5707963267948966}]]
  - actual: {masses: [1.2, 1.1]}
    q0: [-0.30, 0.70]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.1, frequency: 0.3, phase: 0.0}], [{amplitude: 0.2, frequency: 0.5, phase: 0.0}]]
  - actual: {masses: [0.9, 1.2]}
    q0: [-0.10, 0.60]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.2, frequency: 0.5, phase: 1.5707963267948966}], [{amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]]
  - actual: {masses: [1.1, 0.9]}
    q0: [0.10, 0.50]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.75, frequency: 0.5, phase: 0.12}], [{amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]]
  - actual: {masses: [1.3, 1.25]}
    q0: [0.30, 0.40]
    v0: [-0.8, 0.8]
    disturbance: [[{amplitude: 0.4, frequency: 0.45, phase: 0.7}], [{amplitude: 0.4, frequency: 0.5, phase: 1.5707963267948966}]]
