"""Robots from model files (followers[i].nominal.robot / .actual.robot)."""

import hashlib
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from drake_el import arms, cli
from drake_el.scenario import (
    ArmParameters,
    RobotFile,
    ScenarioError,
    load_scenario,
    replace,
)
from drake_el.simulate import run

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TWO_LINK = EXAMPLES / "models" / "two_link.urdf"
ACROBOT = "package://drake/examples/acrobot/Acrobot.urdf"


def _link(name: str) -> str:
    return (
        f'<link name="{name}"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
    )


def _joint(name: str, parent: str, child: str, extra: str = "", kind="continuous") -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="1 0 0"/><axis xyz="0 -1 0"/>{extra}</joint>'
    )


def _actuator(joint: str) -> str:
    return (
        f'<transmission type="SimpleTransmission" name="{joint}_t"><actuator name="{joint}_a"/>'
        f'<joint name="{joint}"/><mechanicalReduction>1</mechanicalReduction></transmission>'
    )


def _urdf(body: str) -> str:
    return f'<robot name="r" xmlns:drake="http://drake.mit.edu">{body}</robot>'


CHAIN = _link("a") + _link("b") + _joint("j1", "world", "a") + _joint("j2", "a", "b")
ACTUATED = _actuator("j1") + _actuator("j2")
BALL = (
    "<drake:ball_constraint><drake:ball_constraint_body_A name='b'/>"
    "<drake:ball_constraint_body_B name='a'/><drake:ball_constraint_p_AP value='1 0 0'/>"
    "<drake:ball_constraint_p_BQ value='0 0 0'/></drake:ball_constraint>"
)
THREE = CHAIN + _link("c") + _joint("j3", "b", "c") + ACTUATED + _actuator("j3")


def _team_yaml(nominal: dict, actual: dict | None = None, **top) -> str:
    """A one-follower scenario (2 joints) with these robots, as YAML text."""
    actual = nominal if actual is None else actual
    follower = {"nominal": nominal, "actual": actual, "disturbance": [[], []]}
    data = {
        "graph": {"adjacency": [[0.0]], "pinning": [1.0]},
        "followers": [follower],
        **top,
    }
    return json.dumps(data)  # JSON is YAML


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _letter_with(nominal_actual, t_final: float = 1.0, mode: str = "periodic"):
    """The letter's scenario, periodic trigger, with the follower arms
    ``nominal_actual(i) -> (nominal, actual)``."""
    base = load_scenario()
    followers = []
    for i, fol in enumerate(base.followers):
        fol.nominal, fol.actual = nominal_actual(i)
        followers.append(fol)
    return replace(base, followers=followers, t_final=t_final, **{"trigger.mode": mode})


def test_the_two_link_urdf_simulates_as_the_planar_arm_of_rods():
    """examples/models/two_link.urdf (x-z plane, joints about -y, gravity
    along -z) is the letter's arm of rods (x-y plane, gravity along -y):
    the closed loops agree to 1e-8 over 1 s, actual arms heavier by a
    mass_scale of 1.2 (all masses and inertias) on both sides."""
    scale = [1.2, 0.9, 1.1, 1.3]
    rods = _letter_with(
        lambda i: (ArmParameters(), ArmParameters(masses=[scale[i]] * 2)),
    )
    urdf = _letter_with(
        lambda i: (
            ArmParameters(robot=RobotFile(file=str(TWO_LINK))),
            ArmParameters(robot=RobotFile(file=str(TWO_LINK), mass_scale=scale[i])),
        )
    )
    a, b = run(rods), run(urdf)
    assert a.complete and b.complete
    assert a.q.shape == b.q.shape
    assert np.abs(a.q).max() > 0.5  # the arms moved
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-7)
    assert b.robot.startswith("model files: ") and str(TWO_LINK) in b.robot


def test_a_model_file_nominal_model_equals_the_rods_and_includes_joint_damping():
    rods = arms.PlantNominalModel(arms.make_planar_arm(ArmParameters()))
    urdf = arms.nominal_model(ArmParameters(robot=RobotFile(file=str(TWO_LINK))))
    acro = arms.nominal_model(ArmParameters(robot=RobotFile(file=ACROBOT, actuate="all")))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = rng.uniform(-3, 3, 2), rng.normal(size=2)
        np.testing.assert_allclose(urdf.mass_matrix(q), rods.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(urdf.bias(q, v), rods.bias(q, v), atol=1e-12)
        # The Acrobot's joints are damped (0.1 N m s/rad): bias - C v - G.
        damping = acro.bias(q, v) - acro.coriolis(q, v) - acro.gravity(q)
        np.testing.assert_allclose(damping, 0.1 * v, atol=1e-12)


def test_actuate_all_gives_one_actuator_per_joint_in_joint_order():
    plant = arms.make_arm(ArmParameters(robot=RobotFile(file=ACROBOT, actuate="all")))
    np.testing.assert_array_equal(plant.MakeActuationMatrix(), np.eye(2))
    names = [plant.get_joint_actuator(i).name() for i in plant.GetJointActuatorIndices()]
    assert names == ["shoulder_actuator", "elbow"]  # the file's elbow actuator kept
    np.testing.assert_array_equal(plant.gravity_field().gravity_vector(), [0, 0, -9.81])


@pytest.mark.parametrize("file", [ACROBOT, ACROBOT.replace(".urdf", ".sdf")])
def test_mass_scale_scales_every_mass_and_inertia(file):
    nominal = arms.nominal_model(ArmParameters(robot=RobotFile(file=file, actuate="all")))
    heavy = arms.nominal_model(
        ArmParameters(robot=RobotFile(file=file, actuate="all", mass_scale=1.5))
    )
    q = np.array([0.3, -0.7])
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.5 * nominal.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(heavy.gravity(q), 1.5 * nominal.gravity(q), rtol=1e-12)


def test_relative_files_are_relative_to_the_scenario_file(tmp_path, monkeypatch):
    (tmp_path / "robots").mkdir()
    shutil.copy(TWO_LINK, tmp_path / "robots" / "arm.urdf")
    robot = {"robot": {"file": "robots/arm.urdf"}}
    scen = _write(tmp_path, "team.yaml", _team_yaml(robot))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    s = load_scenario(scen)
    assert s.followers[0].nominal.robot.file == str(tmp_path / "robots" / "arm.urdf")
    # YAML text: relative to ``folder`` (default: the current folder).
    assert load_scenario(data=_team_yaml(robot), folder=tmp_path) == s
    with pytest.raises(ScenarioError, match="no such model file"):
        load_scenario(data=_team_yaml(robot))


def _refusal_cases(tmp: Path, write: bool = True):
    """(scenario YAML text, fragment of the one-line message) per refusal;
    the model files written into ``tmp``."""
    files = {
        "garbage.urdf": "this is <not a robot",
        "floating.urdf": _urdf(_link("a") + _link("b") + _joint("j1", "a", "b") + _actuator("j1")),
        "ball.urdf": _urdf(CHAIN + ACTUATED + BALL),
        "mimic.urdf": _urdf(
            _link("a")
            + _link("b")
            + _joint("j1", "world", "a")
            + _joint("j2", "a", "b", '<mimic joint="j1"/>')
            + ACTUATED
        ),
        "three.urdf": _urdf(THREE),
        "unactuated.urdf": _urdf(CHAIN + _actuator("j2")),
        "reversed.urdf": _urdf(CHAIN + _actuator("j2") + _actuator("j1")),
        "planar.urdf": _urdf(_link("a") + _joint("j1", "world", "a", kind="planar")),
        "ok.urdf": _urdf(CHAIN + ACTUATED),
        "ok.dmd.yaml": "directives: []\n",
    }
    for name, text in files.items():
        if write:
            _write(tmp, name, text)

    def robot(file, **more):
        return {"robot": {"file": str(tmp / file) if "://" not in file else file, **more}}

    key = re.escape("followers[0].nominal.robot")
    return {
        "missing": (_team_yaml(robot("nowhere.urdf")), f"{key}.file: '.*nowhere.urdf': no such"),
        "unparsable": (_team_yaml(robot("garbage.urdf")), f"{key}.file: .*does not parse: "),
        "drake_models": (
            _team_yaml(robot("package://drake_models/iiwa_description/urdf/iiwa14.urdf")),
            f"{key}.file: .*package 'drake_models' is not accepted .*network",
        ),
        "other_package": (
            _team_yaml(robot("package://mine/arm.urdf")),
            f"{key}.file: .*package 'mine' is not accepted",
        ),
        "floating": (_team_yaml(robot("floating.urdf")), f"{key}.file: .*floating base"),
        "ball_constraint": (_team_yaml(robot("ball.urdf")), f"{key}.file: .*constraint"),
        "mimic_constraint": (_team_yaml(robot("mimic.urdf")), f"{key}.file: .*constraint"),
        "three_joints": (
            _team_yaml(robot("three.urdf")),
            f"{key}.file: .*has 3 joints; expected 2",
        ),
        "b_not_identity": (_team_yaml(robot("unactuated.urdf")), f"{key}.actuate: .*B != I"),
        "actuators_out_of_order": (_team_yaml(robot("reversed.urdf")), f"{key}.actuate: .*B != I"),
        "acrobot_as_in_file": (_team_yaml(robot(ACROBOT)), f"{key}.actuate: .*set actuate: all"),
        "multi_dof_joint": (
            _team_yaml(robot("planar.urdf", actuate="all")),
            f"{key}.actuate: all: joint 'j1' has 3 degrees of freedom",
        ),
        "bad_actuate": (
            _team_yaml(robot("ok.urdf", actuate="some")),
            f"{key}.actuate: 'some' is not one of as_in_file, all",
        ),
        "bad_mass_scale": (
            _team_yaml(robot("ok.urdf", mass_scale=0.0)),
            rf"{key}.mass_scale: 0(\.0)? is outside the allowed range \[0.001, 1000\]",
        ),
        "mass_scale_of_directives": (
            _team_yaml(robot("ok.dmd.yaml", mass_scale=2.0)),
            f"{key}.mass_scale: supported for URDF and SDFormat",
        ),
        "unknown_model": (
            _team_yaml(robot("ok.urdf", model="arm")),
            f"{key}.model: 'arm' is not a model of .*it has: r",
        ),
        "masses_with_robot": (
            _team_yaml({**robot("ok.urdf"), "masses": [1.0, 1.0]}),
            re.escape("followers[0].nominal.masses: not used with robot"),
        ),
        "actual_without_robot": (
            _team_yaml(robot("ok.urdf"), {"gravity": 9.81}),
            re.escape("followers[0].actual.robot: missing, while followers[0].nominal.robot"),
        ),
    }


REFUSALS = sorted(_refusal_cases(Path("unused"), write=False))


@pytest.mark.parametrize("case", REFUSALS)
def test_bad_model_files_are_refused_in_one_line_naming_the_key(case, tmp_path):
    text, fragment = _refusal_cases(tmp_path)[case]
    with pytest.raises(ScenarioError, match=fragment) as info:
        load_scenario(data=text)
    assert "\n" not in str(info.value)


def test_the_refusals_accept_a_good_file(tmp_path):
    """The cases' files differ from one that loads in the refused part only."""
    _refusal_cases(tmp_path)
    s = load_scenario(data=_team_yaml({"robot": {"file": str(tmp_path / "ok.urdf")}}))
    assert arms.arm_num_joints(s.followers[0].nominal) == 2
    named = {"robot": {"file": str(tmp_path / "ok.urdf"), "model": "r"}}
    assert arms.arm_num_joints(load_scenario(data=_team_yaml(named)).followers[0].actual) == 2


@pytest.mark.parametrize("case", ["missing", "floating", "b_not_identity"])
def test_the_cli_refuses_a_bad_model_file_with_exit_2(case, tmp_path, capsys):
    text, fragment = _refusal_cases(tmp_path)[case]
    scen = _write(tmp_path, "bad.yaml", text)
    assert cli.main(["check", str(scen)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "followers[0].nominal.robot" in err


def _two_link_team(tmp_path: Path) -> Path:
    shutil.copy(TWO_LINK, tmp_path / "arm.urdf")
    nominal = {"robot": {"file": "arm.urdf"}}
    actual = {"robot": {"file": "arm.urdf", "mass_scale": 1.1}}
    return _write(tmp_path, "team.yaml", _team_yaml(nominal, actual))


def test_check_judges_a_model_file_robot_by_the_plant_search(tmp_path, capsys):
    scen = _two_link_team(tmp_path)
    code = cli.main(["check", str(scen), "--json"])
    assert code in (0, 1)  # 1: a sufficient condition fails (Assumption 2, say)
    report = json.loads(capsys.readouterr().out)
    row = report["property2"]["followers"][0]
    assert row["k_m_source"] == arms.PLANT_SEARCH
    assert row["nominal"]["robot"]["path"] == str(tmp_path / "arm.urdf")
    # The search finds the rods' closed-form bounds (the file is that arm).
    lo, hi = arms.two_link_mass_bounds(ArmParameters())
    assert row["k_m_lower"] == pytest.approx(lo, rel=1e-6)
    assert row["k_m_upper"] == pytest.approx(hi, rel=1e-6)
    assert report["scenario"]["model_files"] == [str(tmp_path / "arm.urdf")]
    assert report["assumption2"]["followers"][0]["model_error"] is True  # mass_scale 1.1


def test_summary_names_each_model_file_and_its_hash(tmp_path, capsys):
    scen = _two_link_team(tmp_path)
    out = tmp_path / "out"
    code = cli.main(["simulate", str(scen), "--output", str(out), "--t-final", "0.05"])
    assert code == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    digest = hashlib.sha256((tmp_path / "arm.urdf").read_bytes()).hexdigest()
    (row,) = summary["robot_files"]
    assert row["follower"] == 1
    for which, scale in (("nominal", 1.0), ("actual", 1.1)):
        assert row[which]["path"] == str(tmp_path / "arm.urdf")
        assert row[which]["sha256"] == digest
        assert row[which]["mass_scale"] == scale
    assert summary["robot"] == f"model files: {tmp_path / 'arm.urdf'}"
    assert "loaded from model files" in summary["choices"]
    assert (out / "trajectories.npz").is_file()


def test_an_edited_model_file_is_a_new_robot(tmp_path):
    path = tmp_path / "arm.urdf"
    shutil.copy(TWO_LINK, path)
    params = ArmParameters(robot=RobotFile(file=str(path)))
    before = arms.mass_bounds(params)
    text = TWO_LINK.read_text().replace('<mass value="1"/>', '<mass value="2"/>')
    path.write_text(text.replace("0.08333333333333333", "0.16666666666666666"))
    after = arms.mass_bounds(params)
    assert after[1] == pytest.approx(2 * before[1], rel=1e-6)


def test_a_factory_and_a_model_file_are_not_both_accepted():
    params = ArmParameters(robot=RobotFile(file=str(TWO_LINK)))
    with pytest.raises(ScenarioError, match="arm_factory: .*not both"):
        arms.make_arm(params, arms.make_planar_arm)


def test_a_heterogeneous_team_runs():
    """Followers with different robots of the leader's number of joints."""
    s = _letter_with(
        lambda i: (
            (ArmParameters(), ArmParameters())
            if i % 2
            else (
                ArmParameters(robot=RobotFile(file=ACROBOT, actuate="all")),
                ArmParameters(robot=RobotFile(file=ACROBOT, actuate="all", mass_scale=1.1)),
            )
        ),
        t_final=0.1,
    )
    result = run(s)
    assert result.complete, result.reason
    assert np.isfinite(result.q).all()
    assert result.robot == f"model files: {ACROBOT} and planar arms of rods"


def test_the_acrobot_example_runs_briefly():
    s = load_scenario(EXAMPLES / "acrobot_team.yaml")
    assert s.num_followers == 4
    assert all(f.nominal.robot.file == ACROBOT for f in s.followers)
    result = run(s, t_final=0.2)
    assert result.complete, result.reason
    assert result.t_reached == pytest.approx(0.2)
    assert all(len(ev) > 0 for ev in result.events)
