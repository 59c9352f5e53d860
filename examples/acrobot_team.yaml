# Four followers that are Drake's Acrobot (package://drake/examples/acrobot/Acrobot.urdf:
# two links, 1 kg each, joint damping 0.1 N m s/rad), fully actuated
# (actuate: all adds a shoulder actuator to the file's elbow actuator), on
# the letter's graph and leader, with the letter's disturbances. Each actual
# arm is the same file with its masses and inertias scaled (mass_scale).
# q = 0 hangs down: the file's links point along -z, gravity is along -z.
#
# Gains retuned from the letter's (kappa 0.1, k1 0.9, k2 1.2: after 20 s the
# position errors were still 0.26-0.30 rad, the surface's slope kappa = 0.1
# being slow): kappa = 1 (errors decay like e^-t on the surface), k1 = 8
# (above Theorem 2's (2 sigma + ||WH||^2) / lambda_min(R) = 7.71 for this
# graph), k2 = 2.5 (above varphi02 + kappa phi02 = 2). Measured with
#   drake-el simulate examples/acrobot_team.yaml --output /tmp/acro --t-final 20
# final position errors |q_i - q_0| 0.0024, 0.0036, 0.0026, 0.0031 rad and
# velocity errors 0.0042, 0.0081, 0.0028, 0.0060 rad/s (followers 1-4).
t_final: 20.0
controller: {kappa: 1.0, k1: 8.0, k2: 2.5}
followers:
  - nominal: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all}}
    actual: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all, mass_scale: 1.2}}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:
      - [{amplitude: 0.1, frequency: 0.3, phase: 0.0}, {amplitude: 0.04, frequency: 0.6, phase: 1.5707963267948966}]
      - [{amplitude: 0.2, frequency: 0.5, phase: 0.0}, {amplitude: 0.2, frequency: 0.3, phase: 0.5}]
  - nominal: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all}}
    actual: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all, mass_scale: 0.9}}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:
      - [{amplitude: 0.2, frequency: 0.5, phase: 1.5707963267948966}]
      - [{amplitude: 0.05, frequency: 0.53, phase: 1.5707963267948966}, {amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]
  - nominal: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all}}
    actual: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all, mass_scale: 1.1}}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:
      - [{amplitude: 0.75, frequency: 0.5, phase: 0.12}]
      - [{amplitude: 0.1, frequency: 0.1, phase: 1.5707963267948966}]
  - nominal: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all}}
    actual: {robot: {file: "package://drake/examples/acrobot/Acrobot.urdf", actuate: all, mass_scale: 1.3}}
    q0: [-1.1, 1.1]
    v0: [-0.8, 0.8]
    disturbance:
      - [{amplitude: 0.3, frequency: 0.1, phase: 1.5707963267948966}, {amplitude: 0.4, frequency: 0.45, phase: 0.7}]
      - [{amplitude: 0.2, frequency: 0.5, phase: 0.0}, {amplitude: 0.4, frequency: 0.5, phase: 1.5707963267948966}]
