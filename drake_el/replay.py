"""A Meshcat replay of a run: every follower's arm moving as logged, with
the leader's configuration drawn as a translucent ghost arm on the same base.

:func:`write_replay` writes one self-contained HTML file (Meshcat's
recording and ``StaticHtml()``: the viewer's JavaScript and the animation
inside, nothing loaded from the network); :func:`publish` sends the same
animation to a Meshcat the caller holds (live use). Meshcat's own
"Animations" panel plays, pauses and scrubs it.

The math is apart from the plumbing: :func:`grid_layout` places the arms,
:func:`arm_drawing` reads an arm's segments from its plant,
:func:`segment_endpoints` and :func:`keyframes` are the kinematics and the
choice of animation keys.

How an arm is drawn (any MultibodyPlant, no SceneGraph needed): each body
carries rigid segments (cylinders) in its own frame, from the origin of the
frame of its inboard joint (the joint's frame on the child body) to the
origin of each outboard joint's frame on that body. A body with no
outboard joint (the end of a chain) gets one segment to its tip: the origin
of the frame fixed to it that no joint uses and that lies farthest from its
joint (make_planar_arm's ``link<n>_end``); a body without such a frame gets
one to twice its centre of mass's offset from its joint (the end of a
uniform rod); a body whose centre of mass is at its joint gets a sphere
only. The animation moves each body's frame relative to its parent body's
frame, so that a revolute or prismatic joint's motion between two keys is
what the player's interpolation draws.
"""

import logging
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_el.files import atomic_write_text

ROOT_PATH = "/drake_el"
DEFAULT_FPS = 30.0
MAX_FPS = 240.0
# Frames the player's interpolation between the kept keys reproduces to
# within this (rad for a revolute joint, m for a prismatic one) are left
# out (see keyframes()): at the tip of the letter's arm (links of 1 m) the
# drawn arm is then within 5e-3 (2 + 1) m = 1.5 cm of the logged one, under
# a third of the links' drawn radius (5 cm). 100 s of 64 followers at
# 30 fps keep about a sixth of the frames (benchmarks/replay_cost.py).
DEFAULT_TOLERANCE = 5e-3
# Largest joint motion between two keys: the player turns a body the short
# way round between two keys, so a key is kept at least every quarter turn.
MAX_KEY_STEP = 0.5 * math.pi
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
GAP_FRACTION = 0.25  # room between two arms' discs, as a fraction of the largest reach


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


def _finite_array(name: str, value, ndim: int | None = None) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected numbers, got {type(value).__name__}") from None
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-d array, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: has non-finite values")
    return array


def grid_shape(count: int) -> tuple[int, int]:
    """(rows, columns) of the near-square grid for ``count`` arms: columns =
    ceil(sqrt(count)), as few rows as that needs."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ValueError(f"count: expected an integer >= 1, got {count!r}")
    cols = math.isqrt(int(count) - 1) + 1
    return -(-int(count) // cols), cols


def grid_layout(reaches: Sequence[float], *, gap_fraction: float = GAP_FRACTION) -> np.ndarray:
    """The bases of arms on a near-square grid centred at the origin of the
    x-y plane, row by row from the top left (a last row that is not full is
    centred too). Arm i sweeps at most the disc of radius ``reaches[i]``
    about its base; the grid's pitch is 2 max(reaches) (1 + gap_fraction),
    so no two discs overlap.

    Args:
        reaches: one radius > 0 per arm [m].
        gap_fraction: room between neighbouring discs, a fraction >= 0 of
            the largest reach.

    Returns:
        (N, 2) base positions (x, y) [m].
    """
    r = _finite_array("reaches", reaches, ndim=1)
    if r.size == 0 or (r <= 0).any():
        raise ValueError(f"reaches: expected one radius > 0 per arm, got {r.tolist()}")
    gap = _finite_array("gap_fraction", gap_fraction, ndim=0)
    if gap < 0:
        raise ValueError(f"gap_fraction: must be >= 0, got {float(gap)!r}")
    rows, cols = grid_shape(r.size)
    pitch = 2.0 * r.max() * (1.0 + float(gap))
    bases = np.empty((r.size, 2))
    for i in range(r.size):
        row, col = divmod(i, cols)
        in_row = min(cols, r.size - row * cols)
        bases[i] = ((col - (in_row - 1) / 2) * pitch, ((rows - 1) / 2 - row) * pitch)
    return bases


def keyframes(
    q: np.ndarray, *, tolerance: float = DEFAULT_TOLERANCE, max_step: float = MAX_KEY_STEP
) -> np.ndarray:
    """The frames to keep as animation keys: the first and the last, and
    enough between them that linear interpolation between kept frames
    reproduces every frame's q to within ``tolerance`` (max over joints)
    and no joint moves more than ``max_step`` from one key to the next.

    Args:
        q: (F, n) joint positions, one row per frame.
        tolerance: >= 0; 0 keeps every frame.
        max_step: > 0, the largest change of one joint between two keys.

    Returns:
        The kept frame indices, increasing.
    """
    q = _finite_array("q", q, ndim=2)
    tol = float(_finite_array("tolerance", tolerance, ndim=0))
    step = float(_finite_array("max_step", max_step, ndim=0))
    if tol < 0:
        raise ValueError(f"tolerance: must be >= 0, got {tol!r}")
    if step <= 0:
        raise ValueError(f"max_step: must be > 0, got {step!r}")
    F = q.shape[0]
    if F <= 2 or tol == 0:
        return np.arange(F)

    def fits(a: int, b: int) -> bool:
        if np.abs(q[b] - q[a]).max() > step:
            return False
        if b - a < 2:
            return True
        s = (np.arange(a + 1, b) - a)[:, None] / (b - a)
        between = q[a] + s * (q[b] - q[a])
        return bool(np.abs(q[a + 1 : b] - between).max() <= tol)

    keep = [0]
    a = 0
    while a < F - 1:
        good = a + 1  # one frame on always fits (a key per frame)
        bad = None
        while good < F - 1:  # double the span while it fits
            b = min(a + 2 * (good - a), F - 1)
            if fits(a, b):
                good = b
            else:
                bad = b
                break
        if bad is not None:  # the last span that fits, between good and bad
            while bad - good > 1:
                mid = (good + bad) // 2
                if fits(a, mid):
                    good = mid
                else:
                    bad = mid
        keep.append(good)
        a = good
    return np.array(keep)


def resample(t: np.ndarray, q: np.ndarray, *, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """q (K, ...) sampled at ``t`` (K,), interpolated linearly at the frame
    times 0, 1/fps, ... up to t[-1].

    Returns:
        (frame times (F,), q at them (F, ...)).
    """
    t = _finite_array("t", t, ndim=1)
    q = _finite_array("q", q)
    if q.shape[:1] != t.shape or t.size == 0:
        raise ValueError(f"q: expected one row per time of t ({t.size}), got shape {q.shape}")
    if (np.diff(t) <= 0).any():
        raise ValueError("t: must be increasing")
    count = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    frames = t[0] + np.arange(count) / fps
    flat = q.reshape(t.size, -1)
    out = np.empty((count, flat.shape[1]))
    for j in range(flat.shape[1]):
        out[:, j] = np.interp(frames, t, flat[:, j])
    return frames, out.reshape((count,) + q.shape[1:])


# ------------------------------------------------------- an arm's segments


@dataclass(frozen=True)
class BodyDrawing:
    """One body of an arm: its name in the scene tree, the index in
    ArmDrawing.bodies of its parent (-1: the world), and its segments as
    (start, end) points in its own frame [m]."""

    body_index: int  # the plant's BodyIndex, as an int
    name: str
    parent: int
    segments: tuple[tuple[np.ndarray, np.ndarray], ...]
    joint_point: np.ndarray  # the inboard joint's origin, in the body's frame


@dataclass(frozen=True)
class ArmDrawing:
    """How to draw an arm: its bodies, parents before children."""

    bodies: tuple[BodyDrawing, ...]
    num_positions: int


def _scene_name(name: str, taken: set[str]) -> str:
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "body"
    out, k = base, 2
    while out in taken:
        out, k = f"{base}_{k}", k + 1
    taken.add(out)
    return out


def arm_drawing(plant) -> ArmDrawing:
    """The segments of every body of ``plant`` (a finalized MultibodyPlant;
    the rules are in this module's docstring).

    Args:
        plant: a finalized MultibodyPlant (it needs no SceneGraph).

    Returns:
        The ArmDrawing, bodies in order from the world outwards.
    """
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import BodyIndex, FrameIndex

    if not isinstance(plant, MultibodyPlant):
        raise ValueError(f"plant: expected a MultibodyPlant, got {type(plant).__name__}")
    if not plant.is_finalized():
        raise ValueError("plant: must be finalized (call Finalize())")
    world = int(plant.world_body().index())
    inboard = {}  # body -> its joint to its parent
    outboard: dict[int, list] = {}
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        child, parent = int(joint.child_body().index()), int(joint.parent_body().index())
        inboard[child] = joint
        outboard.setdefault(parent, []).append(joint)
    joint_frames = set()
    for joint in inboard.values():
        joint_frames.add(int(joint.frame_on_parent().index()))
        joint_frames.add(int(joint.frame_on_child().index()))
    spare_frames: dict[int, list[np.ndarray]] = {}  # fixed frames no joint uses
    for f in range(plant.num_frames()):
        frame = plant.get_frame(FrameIndex(f))
        b = int(frame.body().index())
        if f in joint_frames or frame.index() == frame.body().body_frame().index():
            continue
        spare_frames.setdefault(b, []).append(
            np.asarray(frame.GetFixedPoseInBodyFrame().translation(), dtype=float)
        )
    # Parents before children: a walk out from the world.
    order, position = [], {world: -1}
    frontier = [world]
    while frontier:
        nxt = []
        for p in frontier:
            for joint in outboard.get(p, []):
                c = int(joint.child_body().index())
                if c not in position:
                    position[c] = len(order)
                    order.append(c)
                    nxt.append(c)
        frontier = nxt
    for b in range(plant.num_bodies()):  # bodies with no joint: free
        if b != world and b not in position:
            position[b] = len(order)
            order.append(b)
    taken: set[str] = set()
    bodies = []
    for b in order:
        body = plant.get_body(BodyIndex(b))
        joint = inboard.get(b)
        if joint is not None:
            start = np.asarray(joint.frame_on_child().GetFixedPoseInBodyFrame().translation())
            parent = position[int(joint.parent_body().index())]
        else:
            start, parent = np.zeros(3), -1
        ends = [
            np.asarray(j.frame_on_parent().GetFixedPoseInBodyFrame().translation())
            for j in outboard.get(b, [])
        ]
        if not ends:
            ends = _tip(body, start, spare_frames.get(b, []))
        segments = tuple(
            (start.astype(float).copy(), e.astype(float).copy())
            for e in ends
            if np.linalg.norm(e - start) > 1e-12
        )
        bodies.append(
            BodyDrawing(
                body_index=b,
                name=_scene_name(body.name(), taken),
                parent=parent,
                segments=segments,
                joint_point=start.astype(float).copy(),
            )
        )
    return ArmDrawing(bodies=tuple(bodies), num_positions=plant.num_positions())


def _tip(body, start: np.ndarray, spare: list[np.ndarray]) -> list[np.ndarray]:
    """The end point of a body no joint continues (module docstring)."""
    if spare:
        return [max(spare, key=lambda p: float(np.linalg.norm(p - start)))]
    try:
        com = np.asarray(body.default_com(), dtype=float)
    except (AttributeError, RuntimeError):
        return []
    if not np.isfinite(com).all():
        return []
    return [start + 2.0 * (com - start)]


class ArmKinematics:
    """Forward kinematics of an arm's drawing: one plant Context, reused.

    Args:
        plant: the finalized MultibodyPlant drawn.
        drawing: its :func:`arm_drawing` (computed if None).
    """

    def __init__(self, plant, drawing: ArmDrawing | None = None):
        from pydrake.multibody.tree import BodyIndex

        self.drawing = drawing if drawing is not None else arm_drawing(plant)
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self._bodies = [plant.get_body(BodyIndex(b.body_index)) for b in self.drawing.bodies]

    def body_poses(self, q: np.ndarray) -> np.ndarray:
        """(B, 4, 4) poses X_WB of the drawing's bodies at ``q``."""
        q = _finite_array("q", q, ndim=1)
        if q.size != self.drawing.num_positions:
            raise ValueError(
                f"q: expected {self.drawing.num_positions} joint positions, got {q.size}"
            )
        self.plant.SetPositions(self.context, q)
        return np.array(
            [self.plant.EvalBodyPoseInWorld(self.context, b).GetAsMatrix4() for b in self._bodies]
        )


def relative_poses(drawing: ArmDrawing, X_WB: np.ndarray) -> np.ndarray:
    """(..., B, 4, 4) poses of each body in its parent body's frame, from
    the world poses ``X_WB`` (..., B, 4, 4)."""
    out = X_WB.copy()
    for k, body in enumerate(drawing.bodies):
        if body.parent >= 0:
            out[..., k, :, :] = np.linalg.inv(X_WB[..., body.parent, :, :]) @ X_WB[..., k, :, :]
    return out


def segment_endpoints(drawing: ArmDrawing, X_WB: np.ndarray) -> np.ndarray:
    """(..., S, 2, 3) world positions of the start and end of every
    segment (bodies in order, each body's segments in order), from the body
    poses ``X_WB`` (..., B, 4, 4) of :meth:`ArmKinematics.body_poses`."""
    points, owner = [], []
    for k, body in enumerate(drawing.bodies):
        for start, end in body.segments:
            points.append(np.stack((start, end)))
            owner.append(k)
    if not points:
        return np.zeros(X_WB.shape[:-3] + (0, 2, 3))
    P = np.array(points)  # (S, 2, 3)
    R = X_WB[..., owner, :3, :3]  # (..., S, 3, 3)
    p = X_WB[..., owner, :3, :][..., 3]  # (..., S, 3)
    return np.einsum("...sij,skj->...ski", R, P) + p[..., :, None, :]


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
    tolerance = float(_finite_array("tolerance", tolerance, ndim=0))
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
