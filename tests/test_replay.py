"""The Meshcat replay: its layout and kinematics on their own, the HTML it
writes (nothing loaded from the network), what headless Chromium shows of
it, and `drake-el replay`."""

import base64
import copy
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from drake_el import arm_kinematics, cli, replay
from drake_el.arms import make_planar_arm
from drake_el.scenario import ArmParameters, load_scenario, replace
from drake_el.simulate import PLANAR_ARM, Result, run

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"


# ------------------------------------------------------------------ layout


def assert_centred_without_overlap(bases: np.ndarray, reaches: np.ndarray) -> None:
    np.testing.assert_allclose(bases.min(axis=0) + bases.max(axis=0), 0.0, atol=1e-9)
    gaps = np.linalg.norm(bases[:, None] - bases[None], axis=2) - (reaches[:, None] + reaches)
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() > 0


@pytest.mark.parametrize("count", [1, 4, 5, 64])
def test_the_grid_is_centred_near_square_and_arms_do_not_overlap(count):
    reaches = np.full(count, 2.0)
    bases = arm_kinematics.grid_layout(reaches)
    assert bases.shape == (count, 2)
    assert_centred_without_overlap(bases, reaches)
    low, high = (bases - 2.0).min(axis=0), (bases + 2.0).max(axis=0)
    np.testing.assert_allclose(low + high, 0.0, atol=1e-9)  # the discs too
    rows, cols = arm_kinematics.grid_shape(count)
    assert rows * cols >= count and 0 <= cols - rows <= 1
    row_heights, per_row = np.unique(bases[:, 1], return_counts=True)
    assert len(row_heights) == rows and per_row.max() == cols


@pytest.mark.parametrize("count", [2, 5, 64])
def test_arms_of_different_reach_do_not_overlap(count):
    reaches = np.random.default_rng(count).uniform(0.2, 5.0, count)
    assert_centred_without_overlap(arm_kinematics.grid_layout(reaches), reaches)


@pytest.mark.parametrize(
    "reaches, fragment",
    [([], "reaches"), ([1.0, -1.0], "reaches"), ([1.0, np.nan], "non-finite"), ("ab", "reaches")],
)
def test_the_layout_refuses_bad_reaches(reaches, fragment):
    with pytest.raises(ValueError, match=fragment):
        arm_kinematics.grid_layout(reaches)


# -------------------------------------------------------------- kinematics


def rod_joint_positions(lengths, q) -> np.ndarray:
    """(n + 1, 2): the base, each joint and the tip of the planar rod arm,
    closed form (q_1 from +x, q_k relative to link k - 1)."""
    angles = np.cumsum(q)
    steps = np.array(lengths)[:, None] * np.stack((np.cos(angles), np.sin(angles)), axis=1)
    return np.vstack((np.zeros(2), np.cumsum(steps, axis=0)))


@pytest.mark.parametrize("lengths", [[1.0, 1.0], [0.7, 1.3, 0.4], [0.5], [0.3] * 7])
def test_segments_are_the_rod_arms_closed_form_kinematics(lengths):
    n = len(lengths)
    plant = make_planar_arm(ArmParameters(masses=[1.0] * n, lengths=lengths))
    kinematics = arm_kinematics.ArmKinematics(plant)
    assert [len(b.segments) for b in kinematics.drawing.bodies] == [1] * n  # one rod each
    for q in np.random.default_rng(n).uniform(-3, 3, size=(5, n)):
        ends = arm_kinematics.segment_endpoints(kinematics.drawing, kinematics.body_poses(q))
        joints = rod_joint_positions(lengths, q)
        np.testing.assert_allclose(ends[:, 0, :2], joints[:-1], atol=1e-12)  # starts
        np.testing.assert_allclose(ends[:, 1, :2], joints[1:], atol=1e-12)  # ends
        np.testing.assert_allclose(ends[..., 2], 0.0, atol=1e-12)  # in the x-y plane


def test_relative_poses_rebuild_the_world_poses():
    plant = make_planar_arm(ArmParameters(masses=[1.0] * 3, lengths=[1.0, 0.5, 0.8]))
    kinematics = arm_kinematics.ArmKinematics(plant)
    X_WB = kinematics.body_poses(np.array([0.3, -1.2, 2.0]))
    X_PB = arm_kinematics.relative_poses(kinematics.drawing, X_WB)
    np.testing.assert_allclose(X_WB[0], X_PB[0])
    np.testing.assert_allclose(X_WB[1] @ X_PB[2], X_WB[2], atol=1e-12)


def test_a_model_files_arm_is_drawn_to_the_tip_of_its_last_link():
    """Drake's Acrobot (a URDF): the lower link's segment ends at the
    file's frame "hand", the frame on it that no joint uses."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from custom_robot import acrobot_arm
    finally:
        sys.path.pop(0)
    plant = acrobot_arm(ArmParameters())
    kinematics = arm_kinematics.ArmKinematics(plant)
    ends = arm_kinematics.segment_endpoints(kinematics.drawing, kinematics.body_poses(np.zeros(2)))
    context = plant.CreateDefaultContext()
    elbow = plant.GetJointByName("elbow").frame_on_child().CalcPoseInWorld(context).translation()
    shoulder = plant.GetJointByName("shoulder").frame_on_parent().CalcPoseInWorld(context)
    assert ends.shape[0] == 3  # base_link (welded to the world) to the shoulder, then two links
    np.testing.assert_allclose(ends[0, 1], shoulder.translation(), atol=1e-12)
    np.testing.assert_allclose(ends[-1, 0], elbow, atol=1e-12)
    hand = plant.GetFrameByName("hand").CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(ends[-1, 1], hand, atol=1e-12)


def test_a_link_without_a_tip_frame_ends_at_twice_its_centre_of_mass():
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

    plant = MultibodyPlant(time_step=0.0)
    rod = plant.AddRigidBody(
        "rod", SpatialInertia.SolidCylinderWithMass(1.0, 0.01, 0.8, [1.0, 0.0, 0.0])
    )
    # The rod's frame is at its centre: its centre of mass 0.4 m past the joint.
    joint_on_rod = plant.AddFrame(
        FixedOffsetFrame("pin", rod.body_frame(), RigidTransform([-0.4, 0, 0]))
    )
    plant.AddJoint(RevoluteJoint("joint", plant.world_frame(), joint_on_rod, [0, 0, 1]))
    plant.Finalize()
    kinematics = arm_kinematics.ArmKinematics(plant)
    ends = arm_kinematics.segment_endpoints(
        kinematics.drawing, kinematics.body_poses(np.array([0.5]))
    )
    np.testing.assert_allclose(ends[0, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(ends[0, 1], [0.8 * np.cos(0.5), 0.8 * np.sin(0.5), 0.0], atol=1e-12)


# --------------------------------------------------------------- keyframes


def test_keyframes_reproduce_every_frame_to_within_the_tolerance():
    t = np.linspace(0, 10, 1001)
    q = np.stack((np.sin(t), 0.3 * np.cos(3 * t) + t), axis=1)
    for tolerance in (1e-3, 1e-2):
        keys = arm_kinematics.keyframes(q, tolerance=tolerance)
        assert keys[0] == 0 and keys[-1] == len(t) - 1 and (np.diff(keys) > 0).all()
        assert len(keys) < len(t) / 2
        between = np.stack([np.interp(np.arange(len(t)), keys, q[keys, j]) for j in (0, 1)], 1)
        assert np.abs(between - q).max() <= tolerance
    np.testing.assert_array_equal(arm_kinematics.keyframes(q, tolerance=0.0), np.arange(len(t)))
    straight = np.linspace(0, 10 * np.pi, 100)[:, None]  # uniform spin: one key per quarter turn
    assert np.abs(np.diff(straight[arm_kinematics.keyframes(straight)], axis=0)).max() <= np.pi / 2


def test_resample_interpolates_at_the_frame_times():
    t = np.array([0.0, 0.1, 0.25])
    q = np.array([[0.0], [1.0], [4.0]])
    frames, qf = arm_kinematics.resample(t, q, fps=20.0)
    np.testing.assert_allclose(frames, [0.0, 0.05, 0.1, 0.15, 0.2, 0.25])
    np.testing.assert_allclose(qf[:, 0], [0.0, 0.5, 1.0, 2.0, 3.0, 4.0])


# --------------------------------------------------------------- the HTML


@pytest.fixture(scope="module")
def short_run() -> Result:
    return run(replace(load_scenario(), **{"trigger.mode": "periodic"}), t_final=0.5)


@pytest.fixture(scope="module")
def short_replay(short_run, tmp_path_factory) -> Path:
    return replay.write_replay(short_run, tmp_path_factory.mktemp("replay") / "replay.html")


# Loads in the page's markup or style: <script src>, <link href>, <img
# src>, CSS url(...). (Meshcat's script holds URLs it uses only inside a
# WebXR (virtual reality) mode, a link and controller models; the Chromium test checks
# that opening the page requests nothing.)
MARKUP_LOAD = re.compile(r"<[a-z]+\s[^<>]*\b(?:src|href|data|poster)\s*=", re.IGNORECASE)
STYLE_LOAD = re.compile(r"url\(\s*[\"']?\s*(?:https?:)?//", re.IGNORECASE)
SCRIPT_LOAD = re.compile(
    r"(?:fetch|import|importScripts)\s*\(\s*[\"'](?:https?:)?//", re.IGNORECASE
)


def embedded_data(html: str) -> list[bytes]:
    return [base64.b64decode(b) for b in re.findall(r"base64,([A-Za-z0-9+/=]+)", html)]


def test_the_replay_loads_nothing_from_the_network(short_replay):
    html = short_replay.read_text()
    for pattern in (MARKUP_LOAD, STYLE_LOAD, SCRIPT_LOAD):
        assert pattern.findall(html) == []
    assert re.search(r"fetch\(\s*\"data:", html)  # the scene comes from inside the file


def test_the_replay_animates_every_follower_and_its_ghost(short_run, short_replay):
    data = b"".join(embedded_data(short_replay.read_text()))
    assert b"set_animation" in data
    for i in range(1, short_run.num_followers + 1):
        for arm in ("arm", "leader"):
            assert f"/drake_el/follower{i}/{arm}/link1/link2".encode() in data


def test_a_diverged_run_is_drawn_up_to_its_last_finite_sample(short_run, tmp_path):
    diverged = copy.copy(short_run)
    diverged.q = short_run.q.copy()
    diverged.q[-5:, 1, 0] = np.nan
    assert replay.write_replay(diverged, tmp_path / "r.html").stat().st_size > 0


@pytest.mark.parametrize(
    "change, fragment",
    [
        (dict(fps=0.0), "fps"),
        (dict(fps=float("nan")), "fps"),
        (dict(fps="30"), "fps"),
        (dict(tolerance=-1.0), "tolerance"),
        (dict(result="run"), "result"),
        (dict(robot="examples.custom_robot.acrobot_arm"), "arm_factory"),
    ],
)
def test_write_replay_refuses_bad_input_in_one_line(short_run, tmp_path, change, fragment):
    result = copy.copy(short_run)
    kwargs = {}
    for key, value in change.items():
        if key == "result":
            result = value
        elif key == "robot":
            result.robot = value
        else:
            kwargs[key] = value
    with pytest.raises(ValueError, match=fragment) as error:
        replay.write_replay(result, tmp_path / "r.html", **kwargs)
    assert "\n" not in str(error.value)
    assert not (tmp_path / "r.html").exists()


def test_a_users_3d_robot_gets_a_replay(tmp_path):
    """Drake's Acrobot (a model file, no SceneGraph) drawn from its plant."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from custom_robot import acrobot_arm
    finally:
        sys.path.pop(0)
    result = synthetic_run(load_scenario(), robot="custom_robot.acrobot_arm")
    path = replay.write_replay(result, tmp_path / "acrobot.html", arm_factory=acrobot_arm)
    data = b"".join(embedded_data(path.read_text()))
    assert b"/drake_el/follower4/leader/" in data


def synthetic_run(scenario, seconds: float = 1.0, robot: str = PLANAR_ARM) -> Result:
    """A Result of ``scenario`` without simulating: followers 0.1 rad off
    a leader that moves, every 10 ms."""
    t = np.linspace(0.0, seconds, int(round(seconds * 100)) + 1)
    q_leader = np.stack((np.sin(2 * t), np.cos(2 * t)), axis=1)
    q = np.repeat(q_leader[:, None, :], scenario.num_followers, axis=1) + 0.1
    zeros = np.zeros_like(q)
    return Result(
        scenario=scenario,
        t=t,
        q=q,
        v=zeros,
        u=zeros,
        tau=zeros,
        tau_hat=zeros,
        q_leader=q_leader,
        v_leader=np.zeros_like(q_leader),
        events=[np.zeros(0)] * scenario.num_followers,
        complete=True,
        reason="finished",
        t_reached=seconds,
        wall_time_s=0.0,
        robot=robot,
    )


ACROBOT = "package://drake/examples/acrobot/Acrobot.urdf"


@pytest.fixture(scope="module")
def acrobot_run() -> Result:
    from drake_el.simulate import robot_name

    scenario = load_scenario(ROOT / "examples" / "acrobot_team.yaml")
    return synthetic_run(scenario, robot=robot_name(scenario))


@pytest.fixture(scope="module")
def acrobot_replay(acrobot_run, tmp_path_factory) -> tuple[Path, list[str]]:
    notes = []
    path = replay.write_replay(
        acrobot_run, tmp_path_factory.mktemp("acrobot") / "replay.html", notes=notes
    )
    return path, notes


def test_a_model_file_is_drawn_from_its_own_visual_geometry(acrobot_replay):
    path, notes = acrobot_replay
    assert notes == [f"replay: followers 1, 2, 3, 4: drawn from the visual geometry of {ACROBOT}"]
    data = b"".join(embedded_data(path.read_text()))
    for i in range(1, 5):
        # The file's own shapes, posed by MeshcatVisualizer in the follower's cell ...
        assert f"/drake_el/follower{i}/robot/Acrobot/upper_link".encode() in data
        # ... and the leader's ghost as segments; no segment arm for the follower.
        assert f"/drake_el/follower{i}/leader/base_link/upper_link".encode() in data
        assert f"/drake_el/follower{i}/arm/".encode() not in data
    assert b"Cylinder" in data and b"Box" in data
    for pattern in (MARKUP_LOAD, STYLE_LOAD, SCRIPT_LOAD):
        assert pattern.findall(path.read_text()) == []


def test_a_model_file_without_visual_geometry_is_drawn_as_segments_and_says_so(tmp_path):
    from drake_el.simulate import robot_name

    two_link = str(ROOT / "examples" / "models" / "two_link.urdf")
    scenario = load_scenario()
    for f in scenario.followers[:2]:
        f.nominal = ArmParameters(robot=replay_robot(two_link))
        f.actual = ArmParameters(robot=replay_robot(two_link))
    notes = []
    result = synthetic_run(scenario, 0.3, robot_name(scenario))
    path = replay.write_replay(result, tmp_path / "r.html", notes=notes)
    assert notes == [
        f"replay: followers 1, 2: {two_link}: it has no visual geometry; drawn as segments "
        "between joint frames"
    ]
    data = b"".join(embedded_data(path.read_text()))
    assert b"/drake_el/follower1/arm/link1/link2" in data  # the file's links
    assert b"/drake_el/follower4/arm/link1/link2" in data  # the rods of the others
    assert b"/robot/" not in data


def test_a_model_files_replay_written_on_another_thread_does_not_abort(tmp_path):
    """A batch writes its runs' folders on a callback thread: Drake's
    Meshcat (held by the visual geometry's visualizer too) must be gone
    before that thread ends, or the process aborts when it is collected."""
    script = f"""
import gc, sys, threading
sys.path.insert(0, {str(ROOT / "tests")!r})
from test_replay import synthetic_run, ROOT
from drake_el import replay
from drake_el.scenario import load_scenario
from drake_el.simulate import robot_name
s = load_scenario(ROOT / "examples" / "acrobot_team.yaml")
r = synthetic_run(s, 0.2, robot_name(s))
t = threading.Thread(target=lambda: replay.write_replay(r, {str(tmp_path / "r.html")!r}))
t.start(); t.join()
gc.collect()
print("survived")
"""
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "survived", proc.stderr[-1000:]


def replay_robot(file: str):
    from drake_el.scenario import RobotFile

    return RobotFile(file=file)


@pytest.mark.parametrize(
    "mesh, problem",
    [
        ("arm.stl", "its mesh arm.stl is of a format Meshcat does not show offline"),
        ("missing.obj", "which does not exist"),
        ("arm.obj", None),
    ],
)
def test_meshes_meshcat_cannot_show_offline_fall_back_to_segments(tmp_path, mesh, problem):
    from drake_el.robot_files import visual_geometry_problem

    (tmp_path / "arm.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "arm.stl").write_text("solid a\nendsolid a\n")
    urdf = (ROOT / "examples" / "models" / "two_link.urdf").read_text()
    visual = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
    (tmp_path / "arm.urdf").write_text(urdf.replace("</inertial>", "</inertial>" + visual, 1))
    found = visual_geometry_problem(replay_robot(str(tmp_path / "arm.urdf")))
    if problem is None:
        assert found is None
    else:
        assert problem in found


# ------------------------------------------------------- headless Chromium


def chromium_or_skip() -> str:
    if Path(CHROMIUM).is_file():
        return CHROMIUM
    if os.environ.get("CI"):
        pytest.fail("chromium is not installed (Debian package chromium); CI must install it")
    pytest.skip("chromium is not installed (Debian package chromium)")


def seeking_copy(html: str, seconds: float) -> str:
    """The replay with a script that pauses its animation at ``seconds``
    once the animation is loaded (Meshcat's viewer.animator)."""
    script = (
        "<script>(function seek() { if (window.viewer && viewer.animator.actions.length) {"
        f" viewer.animator.pause(); viewer.animator.seek({float(seconds)!r}); }}"
        " else { setTimeout(seek, 20); } })();</script>"
    )
    head, _, tail = html.rpartition("</body>")
    return head + script + "</body>" + tail


class RecordingProxy:
    """A proxy on 127.0.0.1 that answers nothing and records the first
    line of every request sent to it (the browser's network: nothing gets
    through)."""

    def __init__(self):
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.requests: list[str] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.server.accept()
            except OSError:
                return
            with conn:
                conn.settimeout(5)
                try:
                    self.requests.append(conn.recv(4096).decode("latin-1").split("\r\n")[0])
                except OSError as e:
                    self.requests.append(f"unread request ({e})")

    def close(self):
        self.server.close()


# What Chromium asks for itself, page or not (time, updates, accounts).
CHROMIUM_OWN = re.compile(
    r"^\S+ (?:https?://)?[a-z0-9.-]*\b(?:google\.com|googleapis\.com|gvt1\.com)\b"
)


def screenshot(chromium: str, html_path: Path, png: Path) -> tuple[np.ndarray, list[str]]:
    """The page as headless Chromium draws it, and the requests it sent
    (Chromium's own left out)."""
    from matplotlib.image import imread

    proxy = RecordingProxy()
    try:
        with tempfile.TemporaryDirectory() as profile:
            proc = subprocess.run(
                [
                    chromium,
                    "--headless",
                    "--no-sandbox",
                    "--disable-gpu",
                    "--enable-unsafe-swiftshader",
                    "--host-resolver-rules=MAP * ~NOTFOUND",  # no network
                    f"--proxy-server=http://127.0.0.1:{proxy.port}",
                    "--proxy-bypass-list=<-loopback>",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                    "--no-first-run",
                    f"--user-data-dir={profile}",
                    f"--screenshot={png}",
                    "--window-size=1200,800",
                    "--virtual-time-budget=5000",
                    html_path.as_uri(),
                ],
                capture_output=True,
                text=True,
                timeout=120,
            )
    finally:
        proxy.close()
    assert proc.returncode == 0 and png.is_file(), proc.stderr[-2000:]
    return imread(png)[..., :3], [r for r in proxy.requests if not CHROMIUM_OWN.match(r)]


def pixels_of_hue(image: np.ndarray, rgb) -> np.ndarray:
    """Where the picture has ``rgb``'s hue, saturated (lit or in shade)."""
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(image)
    hue = rgb_to_hsv(np.array(rgb, dtype=float))[0]
    distance = np.abs((hsv[..., 0] - hue + 0.5) % 1.0 - 0.5)
    return (distance < 0.03) & (hsv[..., 1] > 0.4) & (hsv[..., 2] > 0.1)


def test_chromium_shows_every_arm_in_its_cell_and_the_arms_move(short_run, short_replay, tmp_path):
    chromium = chromium_or_skip()
    html = short_replay.read_text()
    shots = []
    for k, seconds in enumerate((0.0, short_run.t[-1])):
        page = tmp_path / f"at{k}.html"
        page.write_text(seeking_copy(html, seconds))
        image, requests = screenshot(chromium, page, tmp_path / f"at{k}.png")
        assert requests == []  # the page loads nothing from the network
        shots.append(image)
    height, width = shots[0].shape[:2]
    rows, cols = arm_kinematics.grid_shape(short_run.num_followers)
    for image in shots:
        for i in range(short_run.num_followers):
            mask = pixels_of_hue(image, replay.follower_rgb(i))
            assert mask.sum() > 200, f"follower {i + 1}: {mask.sum()} pixels of its colour"
            ys, xs = np.nonzero(mask)
            row, col = divmod(i, cols)  # row 0 at the top, column 0 on the left
            assert (xs.mean() > width / 2) == (col == 1) and (ys.mean() > height / 2) == (row == 1)
    changed = np.abs(shots[0] - shots[1]).max(axis=2) > 0.1
    assert changed.mean() > 0.002


def test_chromium_shows_every_acrobot_in_its_cell_and_they_move(
    acrobot_run, acrobot_replay, tmp_path
):
    chromium = chromium_or_skip()
    html = acrobot_replay[0].read_text()
    shots = []
    for k, seconds in enumerate((0.0, acrobot_run.t[-1])):
        page = tmp_path / f"at{k}.html"
        page.write_text(seeking_copy(html, seconds))
        image, requests = screenshot(chromium, page, tmp_path / f"at{k}.png")
        assert requests == []
        shots.append(image)
    height, width = shots[0].shape[:2]
    for image in shots:
        # The file's own colours: a red upper link, a blue lower link, in each
        # quarter of the view (the grid seen from above one corner).
        for rgb in ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)):
            ys, xs = np.nonzero(pixels_of_hue(image, rgb))
            quarter = {(bool(x > width / 2), bool(y > height / 2)) for x, y in zip(xs, ys)}
            assert len(quarter) == 4 or len(xs) > 400, (rgb, len(xs))
            assert len(xs) > 200, (rgb, len(xs))
    changed = np.abs(shots[0] - shots[1]).max(axis=2) > 0.1
    assert changed.mean() > 0.002


# -------------------------------------------------------------------- CLI


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "run"
    assert cli.main(["simulate", "--output", str(out), "--t-final", "0.3"]) == 0
    return out


def test_simulate_writes_the_replay_and_replay_rebuilds_it(run_folder, tmp_path, capsys):
    summary = json.loads((run_folder / "summary.json").read_text())
    assert "replay.html" in summary["files"] and (run_folder / "replay.html").is_file()
    out = tmp_path / "again.html"
    assert cli.main(["replay", str(run_folder), "--output", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert b"/drake_el/follower4/arm/link1/link2" in b"".join(embedded_data(out.read_text()))


def test_no_figures_writes_no_replay(tmp_path):
    out = tmp_path / "plain"
    assert cli.main(["simulate", "--output", str(out), "--t-final", "0.05", "--no-figures"]) == 0
    assert not (out / "replay.html").exists()


def _broken_copy(run_folder: Path, tmp_path: Path, what: str) -> Path:
    folder = tmp_path / what
    shutil.copytree(run_folder, folder)
    if what == "no_trajectories":
        (folder / "trajectories.npz").unlink()
    elif what == "corrupt_trajectories":
        (folder / "trajectories.npz").write_bytes(b"not a zip file")
    elif what == "corrupt_summary":
        (folder / "summary.json").write_text("{")
    elif what == "factory_robot":
        summary = json.loads((folder / "summary.json").read_text())
        summary["robot"] = "custom_robot.acrobot_arm"
        (folder / "summary.json").write_text(json.dumps(summary))
    return folder


@pytest.mark.parametrize(
    "what, fragment",
    [
        ("missing", "no such run folder"),
        ("no_trajectories", "trajectories.npz: missing"),
        ("corrupt_trajectories", "trajectories.npz: not readable"),
        ("corrupt_summary", "summary.json: not readable JSON"),
        ("factory_robot", "custom_robot.acrobot_arm, which a run folder cannot rebuild"),
    ],
)
def test_replay_refuses_in_one_line(run_folder, tmp_path, capsys, what, fragment):
    folder = tmp_path / "nowhere" if what == "missing" else _broken_copy(run_folder, tmp_path, what)
    before = sorted(p.name for p in folder.iterdir()) if folder.exists() else None
    assert cli.main(["replay", str(folder), "--output", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "r.html").exists()
    if before is not None:
        assert sorted(p.name for p in folder.iterdir()) == before
    assert PLANAR_ARM not in err or what != "factory_robot"


def test_replay_meshcat_serves_on_loopback_until_ctrl_c(run_folder):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    written = (run_folder / "replay.html").stat().st_mtime_ns
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_el.cli", "replay", str(run_folder), "--meshcat"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        line = proc.stdout.readline()
        url = re.search(r"http://127\.0\.0\.1:\d+", line)
        assert url, (line, proc.stderr.read() if proc.poll() is not None else "")
        with urllib.request.urlopen(url.group(0), timeout=30) as page:
            assert b"<html" in page.read().lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert (run_folder / "replay.html").stat().st_mtime_ns == written  # no file without --output


def test_publish_refuses_what_is_not_a_meshcat(short_run):
    with pytest.raises(ValueError, match="meshcat: expected a pydrake.geometry.Meshcat"):
        replay.publish(short_run, "http://127.0.0.1:7000")
