"""A Meshcat replay of a run: every follower's arm moving as logged, with
the leader's configuration drawn as a translucent ghost arm on the same base.

:func:`write_replay` writes one self-contained HTML file (Meshcat's
recording and ``StaticHtml()``: the viewer's JavaScript and the animation
inside, nothing loaded from the network); :func:`publish` sends the same
animation to a Meshcat the caller holds (live use). Meshcat's own
"Animations" panel plays, pauses and scrubs it.

The geometry (where each arm stands, how it is drawn, its kinematics,
which samples become animation keys) is in :mod:`drake_el.arm_kinematics`;
this module is the Meshcat plumbing. A follower whose robot is a model file
with visual geometry is drawn from that geometry instead: the file parsed
again into a visualization-only MultibodyPlant with a SceneGraph, posed from
the logged q and recorded by Drake's MeshcatVisualizer
(:func:`visual_followers`); a file without it, or with meshes Meshcat does
not show offline, is drawn as segments and the replay says so.
"""

import gc
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_el.arm_kinematics import (
    DEFAULT_TOLERANCE,
    ArmDrawing,
    ArmKinematics,
    arm_drawing,
    finite_array,
    grid_layout,
    grid_shape,
    keyframes,
    relative_poses,
    resample,
    segment_endpoints,
)
from drake_el.files import atomic_write_text

ROOT_PATH = "/drake_el"
DEFAULT_FPS = 30.0
MAX_FPS = 240.0
GHOST_RGBA = (0.45, 0.45, 0.45, 0.35)
BASE_RGBA = (0.2, 0.2, 0.2, 1.0)
# Follower colours (matplotlib's tab10, the figures' colours), then hues
# spaced by the golden angle.
PALETTE = (
    (0.122, 0.467, 0.706),
    (1.000, 0.498, 0.055),
    (0.173, 0.627, 0.173),
    (0.839, 0.153, 0.157),
    (0.580, 0.404, 0.741),
    (0.549, 0.337, 0.294),
    (0.890, 0.467, 0.761),
    (0.737, 0.741, 0.133),
    (0.090, 0.745, 0.812),
)
LINK_RADIUS_FRACTION = 0.025  # a link's radius, as a fraction of the largest reach
VIEW_ASPECT = 1.5  # the window shape the 2-D view is centred for (width / height)


def follower_rgb(i: int) -> tuple[float, float, float]:
    """The colour (r, g, b in [0, 1]) of follower ``i`` (0-based)."""
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
        raise ValueError(f"i: expected an integer >= 0, got {i!r}")
    if i < len(PALETTE):
        return PALETTE[i]
    import colorsys

    hue = (0.61803398875 * (i - len(PALETTE)) + 0.05) % 1.0
    return colorsys.hsv_to_rgb(hue, 0.85, 0.85)


# -------------------------------------------------------------------- math


# ------------------------------------------------------- an arm's segments


# ----------------------------------------------------------------- plumbing


@dataclass
class _Arm:
    root: str
    drawing: ArmDrawing
    frames: np.ndarray  # kept frame indices
    X_WB: np.ndarray  # (kept, B, 4, 4), relative to the arm's base
    rgba: tuple
    drawn: bool = True  # False: the file's visual geometry is drawn instead


def _check_result(result):
    from drake_el.simulate import Result

    if not isinstance(result, Result):
        raise ValueError(
            f"result: expected the drake_el.simulate.Result of a run, got {type(result).__name__}"
        )
    t, q, q0 = (np.asarray(x, dtype=float) for x in (result.t, result.q, result.q_leader))
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"result.t: expected at least one sample, got shape {t.shape}")
    if q.ndim != 3 or q.shape[0] != t.size or q0.shape != (t.size, q.shape[2]):
        raise ValueError(
            f"result: q {q.shape} and q_leader {q0.shape} do not match t ({t.size} samples)"
        )
    if not np.isfinite(t).all() or (np.diff(t) <= 0).any():
        raise ValueError("result.t: must be finite and increasing")
    # A run that diverged is drawn up to its last sample that is finite.
    finite = np.isfinite(q).all(axis=(1, 2)) & np.isfinite(q0).all(axis=1)
    last = t.size if finite.all() else int(np.argmin(finite))
    if last == 0:
        raise ValueError("result: its first sample is not finite; nothing to draw")
    return t[:last], q[:last], q0[:last]


def _check_fps(fps) -> float:
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)):
        raise ValueError(f"fps: expected a number, got {fps!r}")
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise ValueError(f"fps: must be a number in (0, {MAX_FPS:g}], got {fps!r}")
    return float(fps)


def drawable(result, arm_factory=None) -> bool:
    """Whether the replay of ``result`` can be drawn: its robot is the
    planar arm of rods or model files (a run folder rebuilds both), or a
    user's arm_factory that is given."""
    from drake_el.simulate import MODEL_FILES, PLANAR_ARM

    robot = str(getattr(result, "robot", PLANAR_ARM))
    return arm_factory is not None or robot == PLANAR_ARM or robot.startswith(f"{MODEL_FILES}:")


def _plants(result, arm_factory) -> list:
    from drake_el import arms

    if not drawable(result, arm_factory):
        raise ValueError(
            f"arm_factory: the run's robot is {result.robot}; pass the arm_factory that built it"
        )
    followers = result.scenario.followers
    if len(followers) != result.q.shape[1]:
        raise ValueError(
            f"result: {result.q.shape[1]} followers logged, its scenario has {len(followers)}"
        )
    built: dict = {}
    plants = []
    for f in followers:
        key = arms.params_key(f.actual)
        if arm_factory is not None or key not in built:
            built[key] = arms.make_arm(f.actual, arm_factory)
        plants.append(built[key])
    return plants


def _arms(result, arm_factory, fps: float, tolerance: float, visual=()):
    """The segment drawings of every follower's arm and of its leader
    ghost, with their kept frames; a follower in ``visual`` keeps its arm's
    drawing for the layout only (its file's visual geometry is drawn).
    Also returns the plants and the frames' q (F, N, n)."""
    t, q, q_leader = _check_result(result)
    plants = _plants(result, arm_factory)
    _, qf = resample(t, q, fps=fps)
    _, q0f = resample(t, q_leader, fps=fps)
    leader_keys = keyframes(q0f, tolerance=tolerance)
    kinematics: dict[int, ArmKinematics] = {}
    leader_poses: dict[int, np.ndarray] = {}
    arm_list = []
    for i, plant in enumerate(plants):
        if id(plant) not in kinematics:
            kinematics[id(plant)] = ArmKinematics(plant)
            kin = kinematics[id(plant)]
            leader_poses[id(plant)] = np.array([kin.body_poses(q0f[k]) for k in leader_keys])
        kin = kinematics[id(plant)]
        keys = keyframes(qf[:, i, :], tolerance=tolerance)
        poses = np.array([kin.body_poses(qf[k, i]) for k in keys])
        root = f"{ROOT_PATH}/follower{i + 1}"
        arm_list.append(
            _Arm(f"{root}/arm", kin.drawing, keys, poses, (*follower_rgb(i), 1.0), i not in visual)
        )
        arm_list.append(
            _Arm(f"{root}/leader", kin.drawing, leader_keys, leader_poses[id(plant)], GHOST_RGBA)
        )
    return arm_list, plants, qf


def _follower_list(indices: list[int]) -> str:
    """'follower 2' or 'followers 1, 3, 4' (0-based indices)."""
    names = ", ".join(str(i + 1) for i in indices)
    return f"follower{'s' if len(indices) > 1 else ''} {names}"


def visual_followers(result, arm_factory=None) -> tuple[dict[int, object], list[str]]:
    """Which followers the replay draws from their model file's own visual
    geometry ({0-based index: its actual arm's RobotFile}), and one line per
    robot saying how its followers are drawn (the planar arms of rods and a
    user's arm_factory say nothing: they are drawn as segments, as always).

    A model file without visual geometry, with a mesh Meshcat cannot show
    offline, or whose geometry does not load is drawn as segments between
    its joint frames (:func:`drake_el.arm_kinematics.arm_drawing`), as the
    planar arms are.
    """
    from drake_el.robot_files import visual_geometry_problem

    if arm_factory is not None:
        return {}, []
    groups: dict[tuple, list[int]] = {}
    robots = {}
    for i, follower in enumerate(result.scenario.followers):
        robot = follower.actual.robot
        if robot is None:
            continue
        key = (robot.file, robot.model)
        groups.setdefault(key, []).append(i)
        robots[key] = robot
    visual, notes = {}, []
    for key, indices in groups.items():
        robot = robots[key]
        problem = visual_geometry_problem(robot)
        who = _follower_list(indices)
        if problem is None:
            visual.update({i: result.scenario.followers[i].actual.robot for i in indices})
            notes.append(f"replay: {who}: drawn from the visual geometry of {robot.file}")
        else:
            notes.append(
                f"replay: {who}: {robot.file}: {problem}; drawn as segments between joint frames"
            )
    return visual, notes


class _VisualScene:
    """The followers drawn from their model files' visual geometry: the
    files parsed into one visualization-only MultibodyPlant with a
    SceneGraph (a model instance ``follower<i>::robot::<model>`` per
    follower), posed from the logged q and published by Drake's
    MeshcatVisualizer under /drake_el/follower<i>/robot (the follower's
    grid cell)."""

    def __init__(self, visual: dict, plants: list, meshcat, fps: float):
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        from drake_el.robot_files import add_visual_models

        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        for i, robot in visual.items():
            add_visual_models(robot, plant, scene_graph, f"follower{i + 1}::robot")
        plant.Finalize()
        self.fps = fps
        self.visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(
                prefix=ROOT_PATH,
                publish_period=1.0 / fps,
                role=Role.kIllustration,
                delete_on_initialization_event=False,
                enable_alpha_slider=False,
            ),
        )
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant = plant
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.visualizer_context = self.visualizer.GetMyContextFromRoot(self.context)
        # Where each follower's logged q goes in this plant's q (by joint name).
        self.gather = {}
        for i in visual:
            sim = plants[i]
            src, dst = [], []
            for j in sim.GetJointIndices():
                joint = sim.get_joint(j)
                if joint.num_positions() != 1:
                    continue
                model = sim.GetModelInstanceName(joint.model_instance())
                instance = plant.GetModelInstanceByName(f"follower{i + 1}::robot::{model}")
                src.append(joint.position_start())
                dst.append(plant.GetJointByName(joint.name(), instance).position_start())
            self.gather[i] = (np.array(src, dtype=int), np.array(dst, dtype=int))
        self.q = plant.GetPositions(self.plant_context).copy()

    def release(self) -> None:
        """Drops the diagram (its visualizer holds the Meshcat) now, on this
        thread: Drake's Meshcat must be destroyed on the thread that made
        it, and a diagram left to Python's cyclic garbage collector may be
        collected on another (a batch's callback thread, say)."""
        import gc

        self.diagram = self.visualizer = self.context = None
        self.plant = self.plant_context = self.visualizer_context = None
        gc.collect()

    def publish(self, qf: np.ndarray, frame: int | None) -> None:
        """Poses every follower at frame ``frame`` of ``qf`` (F, N, n) and
        publishes it: into the recording at that frame, or (``frame``
        None) the scene itself at frame 0."""
        k = 0 if frame is None else int(frame)
        for i, (src, dst) in self.gather.items():
            self.q[dst] = qf[k, i, src]
        self.plant.SetPositions(self.plant_context, self.q)
        # A quarter frame in: the recording's frame of this time is k.
        self.context.SetTime(0.0 if frame is None else (k + 0.25) / self.fps)
        self.visualizer.ForcedPublish(self.visualizer_context)


def _paths(arm: _Arm) -> list[str]:
    paths = []
    for body in arm.drawing.bodies:
        parent = arm.root if body.parent < 0 else paths[body.parent]
        paths.append(f"{parent}/{body.name}")
    return paths


def _segment_pose(start: np.ndarray, end: np.ndarray):
    from pydrake.math import RigidTransform, RotationMatrix

    d = end - start
    R = RotationMatrix.MakeFromOneVector(d / np.linalg.norm(d), 2)  # the cylinder's axis: z
    return RigidTransform(R, 0.5 * (start + end))


def publish(
    result,
    meshcat,
    *,
    arm_factory=None,
    fps: float = DEFAULT_FPS,
    tolerance: float = DEFAULT_TOLERANCE,
) -> list[str]:
    """Publishes the replay of ``result`` to ``meshcat``: the scene (under
    /drake_el, replaced if there) and its animation, which Meshcat's
    "Animations" panel plays, pauses and scrubs. A follower whose robot is
    a model file with visual geometry is drawn from that geometry
    (:func:`visual_followers`); every other arm, and every leader ghost,
    as segments between joint frames. Sets the camera too: an
    orthographic view from +z (Set2dRenderMode, which also hides the grid
    and background) when every drawn point stays in the x-y plane, as the
    planar arms' do; else a perspective view from above one corner.

    Args:
        result: the drake_el.simulate.Result of a run (a run that diverged
            is drawn up to its last finite sample).
        meshcat: a pydrake.geometry.Meshcat.
        arm_factory: the factory that built the run's robot (None for the
            planar arm of rods and model files, which a Result's scenario
            rebuilds).
        fps: frames per second of the animation (played in real time; q is
            interpolated linearly at the frame times).
        tolerance: frames that the player's interpolation between kept
            frames reproduces to within this are left out of the animation
            (rad for revolute joints, m for prismatic ones; 0 keeps every
            frame; see :func:`keyframes`).

    Returns:
        How the model files' followers are drawn, one line per robot
        (:func:`visual_followers`; empty for the planar arms of rods).
    """
    from pydrake.geometry import Meshcat

    if not isinstance(meshcat, Meshcat):
        raise ValueError(
            f"meshcat: expected a pydrake.geometry.Meshcat, got {type(meshcat).__name__}"
        )
    fps = _check_fps(fps)
    tolerance = float(finite_array("tolerance", tolerance, ndim=0))
    if tolerance < 0:
        raise ValueError(f"tolerance: must be >= 0, got {tolerance!r}")
    _check_result(result)
    visual, notes = visual_followers(result, arm_factory)
    arm_list, plants, qf = _arms(result, arm_factory, fps, tolerance, visual)

    # Sizes from what is drawn: every segment end over every kept frame.
    reach_of = []
    planar = True
    for arm in arm_list:
        ends = segment_endpoints(arm.drawing, arm.X_WB).reshape(-1, 3)
        origins = arm.X_WB[..., :3, 3].reshape(-1, 3)
        pts = np.vstack((ends, origins, np.zeros((1, 3))))
        reach_of.append(float(np.linalg.norm(pts, axis=1).max()))
        z_axes = arm.X_WB[..., :3, 2].reshape(-1, 3)
        planar &= bool(np.abs(pts[:, 2]).max() < 1e-9 * max(1.0, reach_of[-1]))
        planar &= bool(np.abs(z_axes[:, :2]).max() < 1e-9)
    size = max(max(reach_of), 1e-3)
    radius = LINK_RADIUS_FRACTION * size
    per_follower = [
        max(a, b) + 2 * radius for a, b in zip(reach_of[0::2], reach_of[1::2], strict=True)
    ]
    bases = grid_layout(per_follower)

    meshcat.Delete(ROOT_PATH)
    meshcat.DeleteRecording()
    scene = _VisualScene(visual, plants, meshcat, fps) if visual else None
    try:
        if scene is not None:
            # The files' geometry, posed at t = 0, first: the visualizer's
            # first publish clears the scene under its prefix (/drake_el).
            scene.publish(qf, None)
        _publish_arms(meshcat, arm_list, bases, radius, planar, fps, scene, qf)
    finally:
        if scene is not None:
            scene.release()
    span = bases.max(axis=0) - bases.min(axis=0) + 2 * max(per_follower)
    half = 0.5 * span * 1.05
    if planar:
        _set_2d_view(meshcat, half)
    else:
        d = 1.1 * float(max(half))
        meshcat.SetCameraPose(np.array([d, -d, 0.8 * d]), np.zeros(3))
    return notes


def _publish_arms(meshcat, arm_list, bases, radius, planar, fps, scene, qf) -> None:
    """The scene of segments and its animation, with the visual scene's
    frames recorded into the same animation (publish's plumbing)."""
    from pydrake.geometry import Cylinder, Rgba, Sphere
    from pydrake.math import RigidTransform

    ghost_depth = -4.0 * radius if planar else 0.0  # behind the followers in the 2-D view
    for i, (x, y) in enumerate(bases):
        root = f"{ROOT_PATH}/follower{i + 1}"
        meshcat.SetTransform(root, RigidTransform([x, y, 0.0]))
        meshcat.SetObject(f"{root}/base", Sphere(2.0 * radius), Rgba(*BASE_RGBA))
        meshcat.SetTransform(f"{root}/leader", RigidTransform([0.0, 0.0, ghost_depth]))
    for arm in arm_list:
        if not arm.drawn:
            continue
        rgba = Rgba(*arm.rgba)
        paths = _paths(arm)
        first = relative_poses(arm.drawing, arm.X_WB[0])
        for k, (body, path) in enumerate(zip(arm.drawing.bodies, paths, strict=True)):
            meshcat.SetTransform(path, RigidTransform(first[k]))
            if body.segments or body.parent < 0:
                meshcat.SetObject(f"{path}/joint", Sphere(1.5 * radius), rgba)
                meshcat.SetTransform(f"{path}/joint", RigidTransform(body.joint_point))
            for s, (start, end) in enumerate(body.segments):
                seg = f"{path}/segment{s}"
                meshcat.SetObject(seg, Cylinder(radius, float(np.linalg.norm(end - start))), rgba)
                meshcat.SetTransform(seg, _segment_pose(start, end))
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    animation = meshcat.get_mutable_recording()
    for arm in arm_list:
        if not arm.drawn:
            continue
        paths = _paths(arm)
        rel = relative_poses(arm.drawing, arm.X_WB)
        for key, frame in enumerate(arm.frames):
            for k, path in enumerate(paths):
                animation.SetTransform(int(frame), path, RigidTransform(rel[key, k]))
    if scene is not None:
        frames = sorted({int(f) for arm in arm_list if not arm.drawn for f in arm.frames})
        for frame in frames:
            scene.publish(qf, frame)
    meshcat.StopRecording()
    meshcat.PublishRecording()


def _set_2d_view(meshcat, half: np.ndarray) -> None:
    """An orthographic camera looking at the x-y plane from +z that shows
    the box |x| <= half[0], |y| <= half[1]. Meshcat keeps the view's left
    edge and height and takes its width from the window's: the view is
    centred for a window VIEW_ASPECT times as wide as it is high."""
    from pydrake.math import RigidTransform, RotationMatrix

    height = 2.0 * max(float(half[1]), float(half[0]) / VIEW_ASPECT)
    width = VIEW_ASPECT * height
    # Set2dRenderMode's camera looks along its +y, with its +x to the
    # picture's right and its +z up: here world -z, +x and +y.
    R_WC = RotationMatrix(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]))
    meshcat.Set2dRenderMode(
        X_WC=RigidTransform(R_WC, [0.0, 0.0, 10.0 * max(width, height)]),
        xmin=-0.5 * width,
        xmax=0.5 * width,
        ymin=-0.5 * height,
        ymax=0.5 * height,
    )


def write_replay(
    result,
    path: str | Path,
    *,
    arm_factory=None,
    fps: float = DEFAULT_FPS,
    tolerance: float = DEFAULT_TOLERANCE,
    notes: list | None = None,
) -> Path:
    """Writes the replay of ``result`` (see :func:`publish`) as one
    self-contained HTML file: Meshcat's viewer and the animation inside,
    nothing fetched from the network when it is opened. The Meshcat that
    makes it listens on 127.0.0.1 only, and only while this runs.

    Args:
        result: the drake_el.simulate.Result of a run.
        path: the HTML file to write (atomically).
        arm_factory: as for :func:`publish`.
        fps: as for :func:`publish`.
        tolerance: as for :func:`publish`.
        notes: a list that receives :func:`publish`'s lines on how the
            model files' followers are drawn (None: not kept).

    Returns:
        The path written.
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    if not isinstance(path, (str, os.PathLike)) or str(path) == "":
        raise ValueError(f"path: expected a file name, got {path!r}")
    # The Meshcat is a means to the file: its "listening at" notice would
    # name a server that is gone when this returns.
    drake_logger = logging.getLogger("drake")
    level = drake_logger.level
    drake_logger.setLevel(max(level, logging.WARNING))
    try:
        meshcat = Meshcat(MeshcatParams(host="127.0.0.1"))
    finally:
        drake_logger.setLevel(level)
    try:
        lines = publish(result, meshcat, arm_factory=arm_factory, fps=fps, tolerance=tolerance)
        html = meshcat.StaticHtml()
    finally:
        del meshcat
        gc.collect()  # the Meshcat goes on this thread, the one that made it
    written = atomic_write_text(path, html)
    if notes is not None:
        notes.extend(lines)
    return written


__all__ = [
    "ArmDrawing",
    "ArmKinematics",
    "arm_drawing",
    "drawable",
    "follower_rgb",
    "grid_layout",
    "grid_shape",
    "keyframes",
    "publish",
    "relative_poses",
    "resample",
    "segment_endpoints",
    "visual_followers",
    "write_replay",
]
