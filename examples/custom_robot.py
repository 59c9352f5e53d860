"""Give the letter's loop your own robot: any MultibodyPlant, built by a function.

``run(scenario, arm_factory=f)`` (and ``build_diagram``, ``theory.theory_report``)
build each follower's plant as ``f(followers[i].actual)`` and its nominal
model from ``f(followers[i].nominal)``. Two robots here:

- ``point_masses`` (default): a planar two-link arm whose masses sit at the
  ends of massless links (the textbook model, e.g. Spong's), built from the
  scenario's masses and lengths: the letter's scenario with another robot;
- ``acrobot``: Drake's Acrobot model file (drake/examples/acrobot/Acrobot.urdf,
  loaded with pydrake's Parser) with both joints actuated. The file fixes
  masses and lengths, so this factory reads only ``gravity``: the nominal and
  the actual arm are the same (the file's joint damping is part of both), and
  tau_i is the external disturbance alone.

A model file needs no Python: a scenario can name it per follower
(``robot: {file: ..., actuate: all}``, see docs/model-files.md and
examples/acrobot_team.yaml).

python examples/custom_robot.py                    # 10 s, point masses
python examples/custom_robot.py --robot acrobot    # 10 s, Drake's Acrobot
python examples/custom_robot.py --short            # 0.2 s (what the tests run)
"""

import argparse

import numpy as np

from drake_el import theory
from drake_el.cli import positive_time
from drake_el.scenario import ArmParameters, load_scenario
from drake_el.simulate import run


def point_mass_arm(params: ArmParameters, time_step: float = 0.0):
    """Planar arm in the vertical plane (gravity along -y, joints about +z),
    link k a point mass ``masses[k]`` at distance ``lengths[k]`` from its
    joint; every joint actuated. (``time_step`` > 0 gives a discrete plant,
    which drake_el refuses: the tests use it.)"""
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import (
        FixedOffsetFrame,
        RevoluteJoint,
        RotationalInertia,
        SpatialInertia,
    )

    plant = MultibodyPlant(time_step=time_step)
    parent = plant.world_frame()
    for k, (m, length) in enumerate(zip(params.masses, params.lengths), start=1):
        inertia = SpatialInertia.MakeFromCentralInertia(
            mass=float(m), p_PScm_E=[float(length), 0.0, 0.0], I_SScm_E=RotationalInertia(0, 0, 0)
        )
        body = plant.AddRigidBody(f"link{k}", inertia)
        joint = plant.AddJoint(RevoluteJoint(f"joint{k}", parent, body.body_frame(), [0, 0, 1]))
        plant.AddJointActuator(f"joint{k}_actuator", joint)
        parent = plant.AddFrame(
            FixedOffsetFrame(f"link{k}_end", body.body_frame(), RigidTransform([length, 0, 0]))
        )
    plant.mutable_gravity_field().set_gravity_vector([0.0, -float(params.gravity), 0.0])
    plant.Finalize()
    return plant


def acrobot_arm(params: ArmParameters):
    """Drake's Acrobot URDF with one actuator per joint, in joint order (the
    file actuates the elbow only); gravity from ``params`` (along -z, the
    model's vertical)."""
    from pydrake.common import FindResourceOrThrow
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    Parser(plant).AddModels(FindResourceOrThrow("drake/examples/acrobot/Acrobot.urdf"))
    for index in list(plant.GetJointActuatorIndices()):
        plant.RemoveJointActuator(plant.get_joint_actuator(index))
    for name in ("shoulder", "elbow"):
        plant.AddJointActuator(f"{name}_torque", plant.GetJointByName(name))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -float(params.gravity)])
    plant.Finalize()
    return plant


ROBOTS = {"point_masses": point_mass_arm, "acrobot": acrobot_arm}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--short", action="store_true", help="a 0.2 s run")
    parser.add_argument("--t-final", type=positive_time, default=10.0)
    parser.add_argument("--robot", choices=sorted(ROBOTS), default="point_masses")
    args = parser.parse_args(argv)
    t_final = 0.2 if args.short else args.t_final
    factory = ROBOTS[args.robot]

    scenario = load_scenario()  # the letter's scenario: only the robot changes
    p2 = theory.theory_report(scenario, arm_factory=factory)["property2"]
    print(
        f"robot: {args.robot}; k_m in [{p2['k_m_lower']:.4g}, {p2['k_m_upper']:.4g}] "
        f"({p2['followers'][0]['k_m_source']}), trigger gain ||WH||/k_m = {p2['trigger_gain']:.4g}"
    )
    result = run(scenario, t_final=t_final, arm_factory=factory)
    print(f"complete: {result.complete} ({result.reason}); wall time {result.wall_time_s:.2f} s")
    for i in range(result.num_followers):
        err = np.abs(result.q[-1, i] - result.q_leader[-1]).max()
        rms = np.sqrt(np.mean((result.tau[:, i] - result.tau_hat[:, i]) ** 2))
        print(
            f"follower{i + 1}: {len(result.events[i])} events, "
            f"|q - q0| at t = {result.t[-1]:.3g} s: {err:.3g} rad, "
            f"RMS observer error {rms:.3g}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
