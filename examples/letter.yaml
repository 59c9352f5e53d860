# The letter's simulation (Sec. "Simulation"), with our choices where it is
# silent (see docs/modelling-choices.md, "Where the letter is silent").
# Every key is optional: omitted keys take exactly these defaults.
# robot: null: the arms are planar arms of rods (a model file instead: see
# docs/model-files.md and examples/acrobot_team.yaml).
# max_steps_per_second: null: the stall limit follows the scenario (its
# periods; see docs/scenario.md).
t_final: 100.0
leader: {amplitude: [1.0, 1.0], frequency: [1.0, 1.0], phase: [0.0, 1.5707963267948966], offset: [0.0, 0.0]}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]   # row i: whom follower i receives from
  pinning: [1, 0, 1, 0]
  schedule: []          # a switching graph: [{start, adjacency, pinning}, ...] (docs/scenario.md)
  schedule_period: 0.0  # > 0: the schedule repeats with this period
followers:
  - nominal: {masses: [1.0, 1.0], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    actual: {masses: [1.2, 1.1], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:   # tau*_1: one list per joint, sum of amplitude*sin(frequency*t + phase)
      - [{amplitude: 0.1, frequency: 0.3, phase: 0.0}, {amplitude: 0.04, frequency: 0.6, phase: 1.5707963267948966}]
      - [{amplitude: 0.2, frequency: 0.5, phase: 0.0}, {amplitude: 0.2, frequency: 0.3, phase: 0.5}]
  - nominal: {masses: [1.0, 1.0], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    actual: {masses: [0.9, 1.2], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:
      - [{amplitude: 0.2, frequency: 0.5, phase: 1.5707963267948966}]
      - [{amplitude: 0.05, frequency: 0.53, phase: 1.5707963267948966}, {amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]
  - nominal: {masses: [1.0, 1.0], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    actual: {masses: [1.1, 0.9], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:
      - [{amplitude: 0.75, frequency: 0.5, phase: 0.12}]
      - [{amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]
  - nominal: {masses: [1.0, 1.0], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    actual: {masses: [1.3, 1.25], lengths: [1.0, 1.0], gravity: 9.81, robot: null}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:
      - [{amplitude: 0.3, frequency: 0.1, phase: 1.5707963267948966}, {amplitude: 0.4, frequency: 0.45, phase: 0.7}]
      - [{amplitude: 0.2, frequency: 0.5, phase: 0.0}, {amplitude: 0.4, frequency: 0.5, phase: 1.5707963267948966}]
observer: {kind: hodo, order: 3, gains: [20.0, 100.0, 50.0], gain_matrices: [], period: 0.001}
controller: {law: smc, kappa: 0.1, k1: 0.9, k2: 1.2, switching: sign, boundary_layer: 0.05,
             kp: 25.0, kd: 10.0}
trigger: {mode: witness, sigma: 0.3, a: 1.0, c: 0.5, min_interval: 0.001, period: 0.001,
          zeno_events: 20, zeno_window: 0.001}
simulation: {integration_scheme: runge_kutta3, max_step_size: 0.001, accuracy: 1.0e-6,
             use_error_control: true, log_period: 0.01, divergence_bound: 1000.0,
             max_steps_per_second: null, layout: per_follower}
network: null   # the letter's ideal network (docs/modelling-choices.md, "The network")
