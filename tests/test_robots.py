"""A user's robot (``arm_factory``): the plant checks, k_m by search, and a
closed loop held against an independent closed-form model of that robot."""

import math
import re

import numpy as np
import pytest
from support import EXAMPLES, load_module

from drake_el import arms, theory
from drake_el.builder import build_diagram
from drake_el.errors import ScenarioError
from drake_el.results import summary
from drake_el.scenario import ArmParameters, load_scenario, replace
from drake_el.simulate import run
from drake_el.systems.sources import disturbance_value

LETTER = load_scenario()


ROBOT = load_module(EXAMPLES / "custom_robot.py")


def point_mass_model(params: ArmParameters, q, v):
    """Closed form of the two-link arm with point masses at the link ends
    (no Drake): M(q), C(q, v) v, G(q)."""
    (m1, m2), (l1, l2), g = params.masses, params.lengths, params.gravity
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    M = np.array(
        [
            [m1 * l1**2 + m2 * (l1**2 + l2**2 + 2 * l1 * l2 * c2), m2 * (l2**2 + l1 * l2 * c2)],
            [m2 * (l2**2 + l1 * l2 * c2), m2 * l2**2],
        ]
    )
    h = m2 * l1 * l2 * s2
    Cv = np.array([-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2])
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    G = np.array([(m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12, m2 * g * l2 * c12])
    return M, Cv, G


def test_point_mass_factory_equals_its_closed_form():
    params = ArmParameters(masses=[1.3, 0.7], lengths=[0.9, 1.1])
    model = arms.nominal_model(params, ROBOT.point_mass_arm)
    assert isinstance(model, arms.PlantNominalModel)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        M, Cv, G = point_mass_model(params, q, v)
        np.testing.assert_allclose(model.mass_matrix(q), M, atol=1e-10)
        np.testing.assert_allclose(model.coriolis(q, v), Cv, atol=1e-10)
        np.testing.assert_allclose(model.gravity(q), G, atol=1e-10)


def test_k_m_of_a_user_robot_is_searched_and_matches_the_closed_form():
    # Unit masses and lengths: M(cos q2 = 1) = [[5, 2], [2, 1]], eigenvalues
    # 3 -+ 2 sqrt(2), the extremes over q.
    params = ArmParameters()
    lo, hi = arms.mass_bounds(params, ROBOT.point_mass_arm)
    np.testing.assert_allclose([lo, hi], [3 - 2 * math.sqrt(2), 3 + 2 * math.sqrt(2)], rtol=1e-6)
    assert arms.mass_bounds_source(params, ROBOT.point_mass_arm) == "plant search, an estimate"
    report = theory.theory_report(LETTER, arm_factory=ROBOT.point_mass_arm)
    p2 = report["property2"]
    np.testing.assert_allclose(p2["k_m_lower"], lo, rtol=1e-12)
    assert all(r["k_m_source"] == "plant search, an estimate" for r in p2["followers"])
    assert report["scenario"]["arm_factory"].endswith("point_mass_arm")
    assert "arms: built by custom_robot.point_mass_arm" in theory.format_report(report)
    built = build_diagram(LETTER, arm_factory=ROBOT.point_mass_arm)
    np.testing.assert_allclose(built.k_m_lower, lo, rtol=1e-12)


def test_closed_loop_with_a_user_robot_logs_the_true_lumped_disturbance():
    """tau_i of eq. (3) from the independent closed form of the point-mass
    arm (actual and nominal masses of the letter's scenario), against the
    monitor's log of a run whose plants the factory built."""
    r = run(LETTER, t_final=0.1, arm_factory=ROBOT.point_mass_arm)
    assert r.complete, r.reason
    assert r.robot.endswith("custom_robot.point_mass_arm")
    assert summary(r, None)["robot"] == r.robot
    for i, fc in enumerate(LETTER.followers):
        tau_star = disturbance_value(fc.disturbance, r.t)
        for k in range(0, len(r.t), 3):
            q, v, u = r.q[k, i], r.v[k, i], r.u[k, i]
            Ma, Ca, Ga = point_mass_model(fc.actual, q, v)
            Mn, Cn, Gn = point_mass_model(fc.nominal, q, v)
            qdd = np.linalg.solve(Ma, u + tau_star[k] - Ca - Ga)
            expected = qdd - np.linalg.solve(Mn, u - Cn - Gn)
            np.testing.assert_allclose(r.tau[k, i], expected, atol=1e-8)
    assert run(LETTER, t_final=0.01).robot.startswith("planar arm of uniform rods")


def test_a_model_file_robot_runs_with_its_damping_in_the_nominal_model():
    """Drake's Acrobot URDF has joint damping 0.1: the nominal model must
    carry it (its bias is every force the plant's elements apply), so that
    with the same plant as nominal and actual and no disturbance the true
    lumped disturbance of eq. (3) is zero, and Assumption 2 sees no model
    error (the factory ignores masses and lengths: judged on the plants)."""
    import copy

    still = copy.deepcopy(LETTER)
    for f in still.followers:
        f.disturbance = [[], []]
    r = run(still, t_final=0.05, arm_factory=ROBOT.acrobot_arm)
    assert r.complete, r.reason
    assert all(len(e) > 0 for e in r.events)
    assert np.abs(r.v).max() > 0.5  # the arms move, so damping acts
    np.testing.assert_allclose(r.tau, 0.0, atol=1e-9)
    a2 = theory.theory_report(still, arm_factory=ROBOT.acrobot_arm)["assumption2"]
    assert a2["model_error_followers"] == [] and a2["holds"] is True
    # The planar rods of the letter's scenario differ (actual masses), and
    # the point-mass factory reads them: a model error, judged on the plants.
    a2 = theory.theory_report(LETTER, arm_factory=ROBOT.point_mass_arm)["assumption2"]
    assert a2["model_error_followers"] == [1, 2, 3, 4]


def _unfinalized(params):
    from pydrake.multibody.plant import MultibodyPlant

    return MultibodyPlant(0.0)


def _discrete(params):
    return ROBOT.point_mass_arm(params, time_step=0.001)


def _three_links(params):
    return arms.make_planar_arm(ArmParameters(masses=[1, 1, 1], lengths=[1, 1, 1]))


def _acrobot_as_shipped(params):
    from pydrake.common import FindResourceOrThrow
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(FindResourceOrThrow("drake/examples/acrobot/Acrobot.urdf"))
    plant.Finalize()
    return plant


def _with_scene_graph(params):
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    return arms.make_planar_arm(params, plant=plant)


_MASSLESS_TIP = """<?xml version="1.0"?>
<robot name="massless_tip">
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"/>
  <joint name="j1" type="revolute"><parent link="world"/><child link="l1"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
  <transmission type="SimpleTransmission"><joint name="j1"/><actuator name="a1"/></transmission>
  <transmission type="SimpleTransmission"><joint name="j2"/><actuator name="a2"/></transmission>
</robot>"""


def _massless_tip(params):
    """A URDF whose last link has no <inertial> (a common tool link):
    M-hat is singular."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(_MASSLESS_TIP, "urdf")
    plant.Finalize()
    return plant


_ONE_PLANT = []


def _same_plant(params):
    if not _ONE_PLANT:
        _ONE_PLANT.append(arms.make_planar_arm(params))
    return _ONE_PLANT[0]


def _two_argument_factory(params, seed):
    return arms.make_planar_arm(params)


def _no_argument_factory():
    return arms.make_planar_arm(ArmParameters())


@pytest.mark.parametrize(
    "factory, fragment",
    [
        (lambda params: None, "returned None; expected a MultibodyPlant"),
        (_unfinalized, "returned a plant that is not finalized"),
        (_discrete, "returned a discrete plant (time_step 0.001)"),
        (_three_links, "3 positions and 3 velocities; expected 2 joints"),
        (_acrobot_as_shipped, "actuation matrix is not the identity (1 actuators for 2 joints)"),
        (_same_plant, "returned the same plant for follower2 as for an earlier follower"),
        ("arm.urdf", "arm_factory: expected a function params -> MultibodyPlant"),
        ([1], "arm_factory: expected a function params -> MultibodyPlant"),
        (_with_scene_graph, "returned a plant registered with a SceneGraph"),
        (_massless_tip, "followers[0].nominal: the nominal mass matrix M-hat (arm_factory"),
        (
            lambda: None,
            "arm_factory: test_robots.<lambda> cannot be called as arm_factory(params): "
            "too many positional arguments",
        ),
        (
            _two_argument_factory,
            "arm_factory: test_robots._two_argument_factory cannot be called as "
            "arm_factory(params): missing a required argument: 'seed'",
        ),
    ],
)
def test_bad_robots_are_refused_in_one_line(factory, fragment):
    _ONE_PLANT.clear()
    with pytest.raises(ScenarioError, match=re.escape(fragment)) as info:
        build_diagram(LETTER, arm_factory=factory)
    assert "\n" not in str(info.value)
    if factory is _massless_tip:  # and the theory report says the same
        with pytest.raises(ScenarioError, match=re.escape(fragment)):
            theory.theory_report(LETTER, arm_factory=factory)


def test_run_checks_the_arm_factory_signature_before_it_simulates():
    """run() builds through the same check: one line naming arm_factory, not
    the TypeError of the call itself."""
    with pytest.raises(
        ScenarioError,
        match=re.escape(
            "arm_factory: test_robots._no_argument_factory cannot be called as "
            "arm_factory(params): too many positional arguments"
        ),
    ) as info:
        run(LETTER, t_final=0.01, arm_factory=_no_argument_factory)
    assert "\n" not in str(info.value)


def _plant_with_a_link1():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import SpatialInertia

    plant = MultibodyPlant(0.0)
    plant.AddRigidBody("link1", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    return plant


@pytest.mark.parametrize(
    "plant, fragment",
    [
        ("x", "plant: expected a continuous-time MultibodyPlant"),
        ("discrete", "plant: expected a continuous-time MultibodyPlant"),
        ("finalized", "plant: expected a continuous-time MultibodyPlant"),
        ("has link1", "plant: already has a body link1 or joint joint1"),
    ],
)
def test_make_planar_arm_refuses_a_plant_it_cannot_build_into(plant, fragment):
    from pydrake.multibody.plant import MultibodyPlant

    given = {
        "x": lambda: "x",
        "discrete": lambda: MultibodyPlant(0.001),
        "finalized": lambda: arms.make_planar_arm(ArmParameters()),
        "has link1": _plant_with_a_link1,
    }[plant]()
    with pytest.raises(ScenarioError, match=re.escape(fragment)):
        arms.make_planar_arm(ArmParameters(), plant=given)


def test_a_plant_based_model_refuses_wrong_sizes_in_python():
    """Drake would abort the process on a wrong-size q (a C++ assert)."""
    model = arms.nominal_model(ArmParameters(masses=[1.0] * 3, lengths=[1.0] * 3))
    with pytest.raises(ValueError, match=re.escape("expected q and v of 3 values, got q (2,)")):
        model.f(np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="expected q and v of 3 values"):
        arms.mass_matrix_bounds(model, 2)


def test_a_diverging_run_with_a_plant_based_model_stops_as_divergence():
    """Non-finite q reaching Drake's SetPositions ended the process with
    SystemExit; the model refuses it as a RuntimeError, which run() reports
    as divergence, with the results so far."""
    model = arms.nominal_model(ArmParameters(masses=[1.0] * 3, lengths=[1.0] * 3))
    with pytest.raises(RuntimeError, match=re.escape("non-finite state (q [nan  0.  0.])")):
        model.f(np.array([np.nan, 0.0, 0.0]), np.zeros(3))
    s = load_scenario(EXAMPLES / "three_link.yaml")
    s = replace(s, **{"simulation.integration_scheme": "runge_kutta2", "controller.k1": 5000.0})
    r = run(s, t_final=0.1)
    assert r.stop_kind == "divergence" and not r.complete
    # Where the state is when the run stops (nan, or huge numbers just
    # before) depends on the trajectory; the follower and the cause do not.
    assert "non-finite state" in r.reason and "divergence: follower1 state [" in r.reason
    assert r.t_reached < 0.1 and len(r.t) >= 1


def _n_link_yaml(n: int) -> str:
    ones = "[" + ", ".join(["1"] * n) + "]"
    zeros = "[" + ", ".join(["0"] * n) + "]"
    lengths = "[" + ", ".join(["0.5"] * n) + "]"
    follower = (
        f"  - {{nominal: {{masses: {ones}, lengths: {lengths}}}, "
        f"actual: {{masses: {ones}, lengths: {lengths}}}, q0: {zeros}, v0: {zeros}}}\n"
    )
    return (
        f"leader: {{amplitude: {ones}, frequency: {ones}, phase: {zeros}, offset: {zeros}}}\n"
        "graph: {adjacency: [[0, 1], [1, 0]], pinning: [1, 0]}\n"
        "followers:\n" + follower * 2
    )


@pytest.mark.parametrize("n", [1, 4])
def test_arms_of_other_link_counts_run_end_to_end(n, tmp_path, capsys):
    from drake_el import cli

    path = tmp_path / f"n{n}.yaml"
    path.write_text(_n_link_yaml(n))
    out = tmp_path / "out"
    assert cli.main(["simulate", str(path), "--output", str(out), "--t-final", "0.05"]) == 0
    data = np.load(out / "trajectories.npz")
    assert data["q"].shape[1:] == (2, n) and data["q_leader"].shape[1] == n
    for name in ("tracking.png", "observer.png", "triggers.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    err = capsys.readouterr().err
    assert ("Property 2 by search for 1 distinct 4-link nominal arm" in err) is (n == 4)


def test_an_unhashable_callable_object_is_a_factory_too():
    from dataclasses import dataclass

    @dataclass
    class Factory:  # a dataclass with eq=True has no __hash__
        scale: float = 1.0

        def __call__(self, params):
            return ROBOT.point_mass_arm(params)

    built = build_diagram(LETTER, arm_factory=Factory())
    np.testing.assert_allclose(
        built.k_m_lower, arms.mass_bounds(ArmParameters(), ROBOT.point_mass_arm)[0], rtol=1e-12
    )
    report = theory.theory_report(LETTER, arm_factory=Factory())
    assert report["scenario"]["arm_factory"].endswith("Factory instance")


def seven_joint_arm(params: ArmParameters):
    """A spatial 7-joint chain, axes alternating z, y as on a 7-joint
    industrial arm, one uniform rod per link along z (ignores the
    parameters' lengths: 0.3 m links, masses from ``params``)."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

    plant = MultibodyPlant(time_step=0.0)
    parent = plant.world_frame()
    for k, m in enumerate(params.masses, start=1):
        body = plant.AddRigidBody(
            f"link{k}",
            SpatialInertia.SolidCylinderWithMass(float(m), 0.04, 0.3, [0, 0, 1]).Shift(
                [0, 0, -0.15]
            ),
        )
        axis = [0, 0, 1] if k % 2 else [0, 1, 0]
        joint = plant.AddJoint(RevoluteJoint(f"joint{k}", parent, body.body_frame(), axis))
        plant.AddJointActuator(f"motor{k}", joint)
        parent = plant.AddFrame(
            FixedOffsetFrame(f"link{k}_end", body.body_frame(), RigidTransform([0, 0, 0.3]))
        )
    plant.Finalize()
    return plant


def test_a_seven_joint_robot_runs_and_eight_joints_are_refused(tmp_path):
    """7 joints is the scenario's upper end (a 7-joint robot arm through
    arm_factory). Same plant as nominal and actual, no disturbance: the
    true lumped disturbance of eq. (3) is zero, with gravity acting about
    the y joints; k_m is the plant search's."""
    path = tmp_path / "seven.yaml"
    path.write_text(_n_link_yaml(7))
    scenario = load_scenario(path)
    assert scenario.num_joints == 7
    r = run(scenario, t_final=0.02, arm_factory=seven_joint_arm)
    assert r.complete, r.reason
    assert r.q.shape[1:] == (2, 7) and np.isfinite(r.q).all()
    assert np.abs(r.v).max() > 1e-3  # the arms move
    np.testing.assert_allclose(r.tau, 0.0, atol=1e-8)
    built = build_diagram(scenario, arm_factory=seven_joint_arm)
    model = arms.PlantNominalModel(seven_joint_arm(scenario.followers[0].nominal))
    np.testing.assert_allclose(built.k_m_lower, arms.mass_matrix_bounds(model, 7)[0], rtol=1e-12)
    path.write_text(_n_link_yaml(8))
    with pytest.raises(ScenarioError, match="leader.amplitude: expected 1 to 7 joints, got 8"):
        load_scenario(path)
