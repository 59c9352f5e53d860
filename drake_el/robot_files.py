"""Robots from model files: a scenario's ``followers[i].nominal.robot`` and
``followers[i].actual.robot`` (:class:`drake_el.scenario.RobotFile`) loaded
with pydrake's Parser into a continuous-time MultibodyPlant.

Rules (each refused in one line naming the key, see docs/model-files.md):

- ``file`` is a path (relative paths are relative to the scenario file, see
  :func:`drake_el.scenario.load_scenario`) or a ``package://drake/...`` URL
  of a file that the installed Drake ships. ``package://drake_models/...``
  is refused: Drake would fetch it from the network at run time.
- The plant has one single-degree-of-freedom joint per joint of the leader,
  no floating base and no constraint (no closed loop).
- The actuation matrix is the identity (one actuator per joint, in joint
  order, as eq. (1) needs). ``actuate: all`` makes it so: every joint that
  lacks an actuator gets one, and the actuators are renumbered in joint
  order (keeping each one's name, effort limit, rotor inertia and gear
  ratio). ``actuate: as_in_file`` takes the file's actuators as they are.
- Joint damping and the file's other force elements are part of the model
  (the nominal model's bias term includes them).
- Gravity is the arm's ``gravity`` along -z of the file's world frame: model
  files (URDF, SDFormat) are written z up. (The planar arms of rods of
  :func:`drake_el.arms.make_planar_arm` move in the x-y plane with gravity
  along -y; a two-link arm in the x-z plane with joints about -y is the same
  arm, see examples/models/two_link.urdf.)
- ``mass_scale`` multiplies every link's mass and rotational inertia (the
  same shapes, a denser material): URDF and SDFormat files without
  ``<include>`` only, the file's text scaled before it is parsed.

The simulated plants load no geometry (drake_el adds no SceneGraph), so
the file's meshes need not exist; the SHA-256 hash recorded in summary.json
is the model file's own. Only a replay parses the file again with a
SceneGraph (:func:`add_visual_models`), to draw its visual geometry when
:func:`visual_geometry_problem` finds none.
"""

import functools
import hashlib
import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

from drake_el.scenario_error import ScenarioError

DRAKE_PACKAGE = "package://drake/"
PACKAGE_SCHEME = "package://"
# Message texts of the parser are cut to this many characters (one line).
MAX_PARSER_MESSAGE = 300
SCALABLE_SUFFIXES = (".urdf", ".sdf")


def resolve_file(file: str, key: str) -> Path:
    """The path of ``file`` on this machine: a ``package://drake/...`` URL
    resolved in the installed Drake, or the path itself (relative paths
    against the current folder: :func:`drake_el.scenario.load_scenario`
    makes a scenario file's relative paths absolute).

    Args:
        file: The ``file`` key of a RobotFile.
        key: The key's name in error messages.

    Returns:
        The absolute path of an existing file.

    Raises:
        ScenarioError: an empty name, another package than drake's, or a
            missing file.
    """
    if not file:
        raise ScenarioError(f"{key}: expected a model file name or a package://drake/ URL")
    if file.startswith(PACKAGE_SCHEME):
        if not file.startswith(DRAKE_PACKAGE):
            package = file[len(PACKAGE_SCHEME) :].split("/", 1)[0]
            fetched = " (Drake fetches it from the network at run time)" * (
                package == "drake_models"
            )
            raise ScenarioError(
                f"{key}: {file!r}: package {package!r} is not accepted{fetched}; use a file "
                "path or a package://drake/ URL of a file the installed Drake ships"
            )
        from pydrake.multibody.parsing import PackageMap

        path = (Path(PackageMap().GetPath("drake")) / file[len(DRAKE_PACKAGE) :]).resolve()
    else:
        path = Path(file)
    path = path.absolute()
    if not path.is_file():
        raise ScenarioError(f"{key}: {file!r}: no such model file")
    return path


def file_sha256(path: Path) -> str:
    """The SHA-256 hash of the file at ``path`` (hex digits), read anew on
    each call (a file's time stamps may not change with a quick edit)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def robot_identity(robot, key: str = "robot") -> tuple:
    """What makes two robots the same: (absolute path, SHA-256 of the file,
    model, actuate, mass_scale), hashable (the file's content, not only its
    name: an edited file is another robot)."""
    path = resolve_file(robot.file, f"{key}.file")
    return (str(path), file_sha256(path), robot.model, robot.actuate, float(robot.mass_scale))


def robot_description(robot) -> dict:
    """The robot's file, hash and settings, for summary.json and reports."""
    path = resolve_file(robot.file, "robot.file")
    return {
        "file": robot.file,
        "path": str(path),
        "sha256": file_sha256(path),
        "model": robot.model or None,
        "actuate": robot.actuate,
        "mass_scale": float(robot.mass_scale),
    }


def _one_line(text: str) -> str:
    text = " ".join(str(text).split())
    if len(text) > MAX_PARSER_MESSAGE:
        text = text[: MAX_PARSER_MESSAGE - 3] + "..."
    return text


def _scaled_xml(path: Path, scale: float, key: str) -> str:
    """The text of a URDF or SDFormat file with every link's mass and
    rotational inertia multiplied by ``scale``."""
    if path.suffix.lower() not in SCALABLE_SUFFIXES:
        raise ScenarioError(
            f"{key}.mass_scale: supported for URDF and SDFormat files (.urdf, .sdf), "
            f"not {path.name}"
        )
    try:
        tree = ElementTree.parse(path)
    except ElementTree.ParseError as e:
        raise ScenarioError(f"{key}.file: {path.name} does not parse: {_one_line(e)}") from None
    root = tree.getroot()
    if any(True for _ in root.iter("include")):
        raise ScenarioError(
            f"{key}.mass_scale: {path.name} has <include> elements; scale a file without them"
        )
    inertia_keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    for inertial in root.iter("inertial"):
        for mass in inertial.iter("mass"):
            if "value" in mass.attrib:  # URDF
                mass.set("value", repr(float(mass.get("value")) * scale))
            elif mass.text and mass.text.strip():  # SDFormat
                mass.text = repr(float(mass.text) * scale)
        for inertia in inertial.iter("inertia"):
            for name in inertia_keys:
                if name in inertia.attrib:
                    inertia.set(name, repr(float(inertia.get(name)) * scale))
                child = inertia.find(name)
                if child is not None and child.text and child.text.strip():
                    child.text = repr(float(child.text) * scale)
    return ElementTree.tostring(root, encoding="unicode")


def _parse(plant, path: Path, robot, key: str, prefix: str = "") -> list:
    """Adds the file's models to ``plant`` (their names scoped by ``prefix``
    if given); returns their instances."""
    from pydrake.multibody.parsing import Parser

    parser = Parser(plant, prefix) if prefix else Parser(plant)
    try:
        if robot.mass_scale != 1.0:
            text = _scaled_xml(path, float(robot.mass_scale), key)
            return parser.AddModelsFromString(text, path.suffix.lower().lstrip("."))
        return parser.AddModels(str(path))
    except ScenarioError:
        raise
    except (RuntimeError, ValueError) as e:
        # The parser's message starts with the file's name: "line 3: ..." is enough.
        message = str(e)
        for name in (str(path), f"<literal-string>{path.suffix.lower()}"):
            message = message.replace(f"{name}:", "line ", 1)
        raise ScenarioError(
            f"{key}.file: {robot.file} does not parse: {_one_line(message)}"
        ) from None


def _actuate_all(plant, key: str, instances=None) -> None:
    """One actuator per single-dof joint, renumbered in joint order: the
    file's actuators keep their names, effort limits, rotor inertias and
    gear ratios; joints without one get ``<joint>_actuator``. With
    ``instances``, the joints and actuators of those model instances only."""
    if instances is None:
        actuators, joints = plant.GetJointActuatorIndices(), plant.GetJointIndices()
    else:
        # (Not GetJointActuatorIndices(instance): empty before Finalize.)
        mine = set(instances)
        actuators = [
            a
            for a in plant.GetJointActuatorIndices()
            if plant.get_joint_actuator(a).model_instance() in mine
        ]
        joints = [j for j in plant.GetJointIndices() if plant.get_joint(j).model_instance() in mine]
    existing = {}
    for index in list(actuators):
        act = plant.get_joint_actuator(index)
        existing[act.joint().index()] = (
            act.name(),
            act.effort_limit(),
            act.default_rotor_inertia(),
            act.default_gear_ratio(),
        )
        plant.RemoveJointActuator(act)
    for index in joints:
        joint = plant.get_joint(index)
        if joint.num_velocities() == 0:
            continue
        if joint.num_velocities() != 1:
            raise ScenarioError(
                f"{key}.actuate: all: joint {joint.name()!r} has {joint.num_velocities()} "
                "degrees of freedom; drake_el needs joints of one degree of freedom"
            )
        name, limit, rotor, gear = existing.get(
            index, (f"{joint.name()}_actuator", math.inf, 0.0, 1.0)
        )
        act = plant.AddJointActuator(name, joint, limit)
        act.set_default_rotor_inertia(rotor)
        act.set_default_gear_ratio(gear)


def load_robot(robot, gravity: float, key: str = "robot"):
    """A finalized continuous-time MultibodyPlant of the model file of
    ``robot`` (the rules of the module docstring), with gravity ``gravity``
    along -z.

    Args:
        robot: The RobotFile (its values already checked by
            :func:`drake_el.scenario.validate_robot`).
        gravity: The magnitude of gravity (m/s^2).
        key: The robot's key in error messages (``followers[0].actual.robot``).

    Returns:
        The plant (a new one on each call).

    Raises:
        ScenarioError: a missing or unparsable file, a floating base, a
            constraint, a joint of several degrees of freedom, or an
            actuation matrix that is not the identity with ``actuate:
            as_in_file``.
    """
    import numpy as np
    from pydrake.multibody.plant import MultibodyPlant

    path = resolve_file(robot.file, f"{key}.file")
    plant = MultibodyPlant(time_step=0.0)
    instances = _parse(plant, path, robot, key)
    names = [plant.GetModelInstanceName(m) for m in instances]
    if robot.model:
        if robot.model not in names:
            raise ScenarioError(
                f"{key}.model: {robot.model!r} is not a model of {robot.file} "
                f"(it has: {', '.join(names) or 'none'})"
            )
    if plant.num_constraints() > 0:
        raise ScenarioError(
            f"{key}.file: {robot.file} has {plant.num_constraints()} constraint(s) (a closed "
            "loop?); drake_el needs an open chain of joints without constraints"
        )
    if robot.actuate == "all":
        _actuate_all(plant, key)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -float(gravity)])
    try:
        plant.Finalize()
    except RuntimeError as e:
        raise ScenarioError(f"{key}.file: {robot.file}: {_one_line(e)}") from None
    floating = sorted(plant.get_body(b).name() for b in plant.GetFloatingBaseBodies())
    if floating:
        raise ScenarioError(
            f"{key}.file: {robot.file} has a floating base (bodies {', '.join(floating)} are "
            "not joined to the world); weld its base to the world"
        )
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() > 1 or joint.num_positions() != joint.num_velocities():
            raise ScenarioError(
                f"{key}.file: joint {joint.name()!r} of {robot.file} has "
                f"{joint.num_velocities()} degrees of freedom; drake_el needs joints of one"
            )
    if robot.model:
        chosen = plant.GetModelInstanceByName(robot.model)
        other = plant.num_velocities() - plant.num_velocities(chosen)
        if other:
            raise ScenarioError(
                f"{key}.model: the other models of {robot.file} add {other} degrees of "
                f"freedom; only {robot.model!r} may move"
            )
    n = plant.num_velocities()
    B = plant.MakeActuationMatrix()
    if B.shape != (n, n) or not np.array_equal(B, np.eye(n)):
        raise ScenarioError(
            f"{key}.actuate: {robot.file} has {plant.num_actuators()} actuator(s) for {n} "
            "joints, or not in joint order (actuation matrix B != I); set actuate: all"
        )
    return plant


def add_robot_instance(plant, robot, gravity: float, prefix: str, key: str = "robot"):
    """Parses the model file of ``robot`` into ``plant`` (not finalized; a
    team's plant, simulation.layout: team), its models scoped by ``prefix``
    (``follower2::...``), with the rules of :func:`load_robot` (checked on a
    plant of its own, built first). Returns (the model instance that moves,
    its joint names in the order of its own plant's velocities).
    """
    own = load_robot(robot, gravity, key)
    moving = [own.get_joint(j) for j in own.GetJointIndices() if own.get_joint(j).num_velocities()]
    names = [j.name() for j in sorted(moving, key=lambda j: j.velocity_start())]
    instances = _parse(plant, resolve_file(robot.file, f"{key}.file"), robot, key, prefix)
    if robot.actuate == "all":
        _actuate_all(plant, key, instances)
    if robot.model:
        chosen = plant.GetModelInstanceByName(f"{prefix}::{robot.model}")
    else:  # the one model with joints that move (load_robot refuses more)
        moving_instances = {
            plant.get_joint(j).model_instance()
            for j in plant.GetJointIndices()
            if plant.get_joint(j).num_velocities()
        } & set(instances)
        chosen = moving_instances.pop() if len(moving_instances) == 1 else instances[0]
    return chosen, names


# Mesh files that Drake's Meshcat puts inside a replay's HTML with their
# materials and textures. Drake 1.51's Meshcat shows .obj, .gltf and .dae
# only (it warns and skips .stl and others); a .dae goes in without the
# images it names, which the page would then fetch: not offline.
MESHCAT_MESH_SUFFIXES = (".obj", ".gltf")


def add_visual_models(robot, plant, scene_graph, prefix: str) -> list:
    """Parses the model file of ``robot`` into ``plant`` (not finalized)
    with its geometry registered in ``scene_graph``, its model instances
    named ``<prefix>::<model>``: for drawing only (no mass_scale, no
    actuators added, gravity left alone). Returns the instances.

    Raises:
        ScenarioError: the file (or one of its meshes) does not load.
    """
    from pydrake.multibody.parsing import Parser

    path = resolve_file(robot.file, "robot.file")
    try:
        return Parser(plant, scene_graph, prefix).AddModels(str(path))
    except (RuntimeError, ValueError) as e:
        raise ScenarioError(f"robot.file: {robot.file}: {_one_line(e)}") from None


def visual_geometry_problem(robot) -> str | None:
    """Why the visual geometry of ``robot``'s model file cannot be drawn in
    an offline replay (none, a mesh that is missing or of a format Meshcat
    does not show offline, a file whose geometry does not load), or None
    when it can."""
    from pydrake.geometry import Convex, Mesh, Role, SceneGraph
    from pydrake.multibody.plant import MultibodyPlant

    plant, scene_graph = MultibodyPlant(time_step=0.0), SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    try:
        add_visual_models(robot, plant, scene_graph, "check")
    except ScenarioError as e:
        return f"its geometry does not load ({str(e).split(': ', 2)[-1]})"
    inspector = scene_graph.model_inspector()
    ids = inspector.GetAllGeometryIds(Role.kIllustration)
    if not ids:
        return "it has no visual geometry"
    for gid in ids:
        shape = inspector.GetShape(gid)
        if not isinstance(shape, (Mesh, Convex)):
            continue
        source = shape.source()
        if not source.is_path():
            continue
        mesh = Path(str(source.path()))
        if mesh.suffix.lower() not in MESHCAT_MESH_SUFFIXES:
            return f"its mesh {mesh.name} is of a format Meshcat does not show offline"
        if not mesh.is_file():
            return f"its mesh {mesh} is missing"
    return None


@dataclass(frozen=True)
class _Robot:
    """The keys of a RobotFile (drake_el.scenario), hashable."""

    file: str
    model: str
    actuate: str
    mass_scale: float


@functools.lru_cache(maxsize=64)
def _num_joints(file: str, identity: tuple, gravity: float, key: str) -> int:
    _, _, model, actuate, mass_scale = identity
    return load_robot(_Robot(file, model, actuate, mass_scale), gravity, key).num_velocities()


def robot_num_joints(robot, gravity: float, key: str = "robot") -> int:
    """The number of joints of ``robot``'s plant (the plant is loaded and
    checked once per version of its file).

    Args:
        robot: The RobotFile.
        gravity: The magnitude of gravity (m/s^2).
        key: The robot's key in error messages.

    Returns:
        The number of joints.

    Raises:
        ScenarioError: the file is refused (see :func:`load_robot`).
    """
    return _num_joints(robot.file, robot_identity(robot, key), float(gravity), key)


__all__ = [
    "add_visual_models",
    "file_sha256",
    "load_robot",
    "resolve_file",
    "robot_description",
    "robot_identity",
    "robot_num_joints",
    "visual_geometry_problem",
]
