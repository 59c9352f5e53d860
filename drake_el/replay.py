"""A Meshcat replay of a run: every follower's arm moving as logged, with
the leader's configuration drawn as a translucent ghost arm on the same base.

:func:`write_replay` writes one self-contained HTML file (Meshcat's
recording and ``StaticHtml()``: the viewer's JavaScript and the animation
inside, nothing loaded from the network); :func:`publish` sends the same
animation to a Meshcat the caller holds (live use). Meshcat's own
"Animations" panel plays, pauses and scrubs it.

The geometry (where each arm stands, how it is drawn, its kinematics,
which samples become animation keys) is in :mod:`drake_el.arm_kinematics`;
this module is the Meshcat plumbing.
"""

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


def _plants(result, arm_factory) -> list:
    from drake_el import arms
    from drake_el.simulate import PLANAR_ARM

    if arm_factory is None and result.robot != PLANAR_ARM:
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


def _arms(result, arm_factory, fps: float, tolerance: float):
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
        arm_list.append(_Arm(f"{root}/arm", kin.drawing, keys, poses, (*follower_rgb(i), 1.0)))
        arm_list.append(
            _Arm(f"{root}/leader", kin.drawing, leader_keys, leader_poses[id(plant)], GHOST_RGBA)
        )
    return arm_list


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
) -> None:
    """Publishes the replay of ``result`` to ``meshcat``: the scene (under
    /drake_el, replaced if there) and its animation, which Meshcat's
    "Animations" panel plays, pauses and scrubs. Sets the camera too: an
    orthographic view from +z (Set2dRenderMode, which also hides the grid
    and background) when every drawn point stays in the x-y plane, as the
    planar arms' do; else a perspective view from above one corner.

    Args:
        result: the drake_el.simulate.Result of a run (a run that diverged
            is drawn up to its last finite sample).
        meshcat: a pydrake.geometry.Meshcat.
        arm_factory: the factory that built the run's robot (None for the
            planar arm of rods, the only robot a Result can be drawn
            without).
        fps: frames per second of the animation (played in real time; q is
            interpolated linearly at the frame times).
        tolerance: frames that the player's interpolation between kept
            frames reproduces to within this are left out of the animation
            (rad for revolute joints, m for prismatic ones; 0 keeps every
            frame; see :func:`keyframes`).
    """
    from pydrake.geometry import Cylinder, Meshcat, Rgba, Sphere
    from pydrake.math import RigidTransform

    if not isinstance(meshcat, Meshcat):
        raise ValueError(
            f"meshcat: expected a pydrake.geometry.Meshcat, got {type(meshcat).__name__}"
        )
    fps = _check_fps(fps)
    tolerance = float(finite_array("tolerance", tolerance, ndim=0))
    if tolerance < 0:
        raise ValueError(f"tolerance: must be >= 0, got {tolerance!r}")
    arm_list = _arms(result, arm_factory, fps, tolerance)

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
    ghost_depth = -4.0 * radius if planar else 0.0  # behind the followers in the 2-D view
    for i, (x, y) in enumerate(bases):
        root = f"{ROOT_PATH}/follower{i + 1}"
        meshcat.SetTransform(root, RigidTransform([x, y, 0.0]))
        meshcat.SetObject(f"{root}/base", Sphere(2.0 * radius), Rgba(*BASE_RGBA))
        meshcat.SetTransform(f"{root}/leader", RigidTransform([0.0, 0.0, ghost_depth]))
    for arm in arm_list:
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
        paths = _paths(arm)
        rel = relative_poses(arm.drawing, arm.X_WB)
        for key, frame in enumerate(arm.frames):
            for k, path in enumerate(paths):
                animation.SetTransform(int(frame), path, RigidTransform(rel[key, k]))
    meshcat.StopRecording()
    meshcat.PublishRecording()
    span = bases.max(axis=0) - bases.min(axis=0) + 2 * max(per_follower)
    half = 0.5 * span * 1.05
    if planar:
        _set_2d_view(meshcat, half)
    else:
        d = 1.1 * float(max(half))
        meshcat.SetCameraPose(np.array([d, -d, 0.8 * d]), np.zeros(3))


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
        publish(result, meshcat, arm_factory=arm_factory, fps=fps, tolerance=tolerance)
        html = meshcat.StaticHtml()
    finally:
        del meshcat
    return atomic_write_text(path, html)


__all__ = [
    "ArmDrawing",
    "ArmKinematics",
    "arm_drawing",
    "follower_rgb",
    "grid_layout",
    "grid_shape",
    "keyframes",
    "publish",
    "relative_poses",
    "resample",
    "segment_endpoints",
    "write_replay",
]
