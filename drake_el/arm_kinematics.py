"""The geometry of a replay, apart from Meshcat: where each arm stands, how
an arm is drawn, its kinematics, and which samples become animation keys.

:func:`grid_layout` places the arms, :func:`arm_drawing` reads an arm's
segments from its plant, :class:`ArmKinematics` and
:func:`segment_endpoints` are the kinematics, :func:`keyframes` and
:func:`resample` the choice of animation keys.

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

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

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
GAP_FRACTION = 0.25  # room between two arms' discs, as a fraction of the largest reach


def finite_array(name: str, value, ndim: int | None = None) -> np.ndarray:
    """``value`` as a float array of ``ndim`` dimensions (any if None), refused
    (ValueError naming ``name``) when it is not numbers or holds a NaN or an
    infinity."""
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
    r = finite_array("reaches", reaches, ndim=1)
    if r.size == 0 or (r <= 0).any():
        raise ValueError(f"reaches: expected one radius > 0 per arm, got {r.tolist()}")
    gap = finite_array("gap_fraction", gap_fraction, ndim=0)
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
    q = finite_array("q", q, ndim=2)
    tol = float(finite_array("tolerance", tolerance, ndim=0))
    step = float(finite_array("max_step", max_step, ndim=0))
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
    t = finite_array("t", t, ndim=1)
    q = finite_array("q", q)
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
        q = finite_array("q", q, ndim=1)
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
