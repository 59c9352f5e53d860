"""Robot models: MultibodyPlant builders and the nominal model the observer
and controller use (M-hat, C-hat v, G-hat, f_i, g_i of eq. (3)).

``make_planar_arm`` builds a planar arm in the vertical plane (the letter's
two-link arm, or any number of links in JOINTS_RANGE): gravity along -y,
joint axes along +z, q1 measured from +x, q_k relative to link k - 1. Links
are uniform rods (centre of mass at mid-length, inertia m l^2 / 12 about it).

:func:`nominal_model` and :func:`mass_bounds` choose, for an arm's
parameters, the closed form when it exists (two links) and the plant
otherwise.

:class:`PlantNominalModel` evaluates any finalized MultibodyPlant
(``CalcMassMatrix``, ``CalcBiasTerm``, ``CalcGravityGeneralizedForces``).
:class:`TwoLinkNominalModel` is the closed-form fast path; the test suite
checks it against the plant to 1e-10.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drake_el.names import cache_for_planar_arms, callable_name, check_call_signature
from drake_el.scenario import ArmParameters, ScenarioError, validate_arm
from drake_el.text import shown


def make_planar_arm(params: ArmParameters, plant=None):
    """A finalized, continuous-time MultibodyPlant of the planar arm of
    ``params`` (one uniform rod per entry of ``params.masses``, each joint a
    revolute joint about +z at the end of the previous link, every joint
    actuated: actuation input = joint torques). With two links it is the
    letter's two-link arm."""
    from pydrake.multibody.plant import MultibodyPlant

    validate_arm(params, "params")
    if params.robot is not None:
        raise ScenarioError(
            "params.robot: names a model file; make_planar_arm builds rods (use make_arm)"
        )
    if plant is None:
        plant = MultibodyPlant(time_step=0.0)
    elif not isinstance(plant, MultibodyPlant) or plant.is_finalized() or plant.time_step() != 0:
        raise ScenarioError(
            f"plant: expected a continuous-time MultibodyPlant not yet finalized, got {shown(plant)}"
        )
    for k in range(1, len(params.masses) + 1):
        if plant.HasBodyNamed(f"link{k}") or plant.HasJointNamed(f"joint{k}"):
            raise ScenarioError(
                f"plant: already has a body link{k} or joint joint{k}; make_planar_arm adds "
                f"link1..link{len(params.masses)} and joint1..joint{len(params.masses)}"
            )
    add_planar_arm(plant, params)
    plant.mutable_gravity_field().set_gravity_vector([0.0, -float(params.gravity), 0.0])
    plant.Finalize()
    return plant


def add_planar_arm(plant, params: ArmParameters, model_instance=None) -> None:
    """Adds the links, joints and actuators of the planar arm of ``params``
    (as :func:`make_planar_arm` builds it) to ``plant``, in ``model_instance``
    (None: the default instance); gravity and Finalize are the caller's."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import RevoluteJoint, RotationalInertia, SpatialInertia

    instance = () if model_instance is None else (model_instance,)
    z = np.array([0.0, 0.0, 1.0])
    parent = plant.world_frame()
    joints = []
    for k, (m, length) in enumerate(zip(params.masses, params.lengths), start=1):
        m, length = float(m), float(length)
        inertia = SpatialInertia.MakeFromCentralInertia(
            mass=m,
            p_PScm_E=np.array([length / 2, 0.0, 0.0]),
            I_SScm_E=RotationalInertia(0.0, m * length**2 / 12, m * length**2 / 12),
        )
        body = plant.AddRigidBody(f"link{k}", *instance, inertia)
        joints.append(
            plant.AddJoint(RevoluteJoint(f"joint{k}", parent, body.body_frame(), z, damping=0.0))
        )
        # The next joint sits at this link's far end (the letter's "elbow").
        parent = plant.AddFrame(
            _fixed_offset_frame(f"link{k}_end", body.body_frame(), RigidTransform([length, 0, 0]))
        )
    for j in joints:
        plant.AddJointActuator(f"{j.name()}_actuator", j)


def _fixed_offset_frame(name, parent, X):
    from pydrake.multibody.tree import FixedOffsetFrame

    return FixedOffsetFrame(name, parent, X)


class PlantNominalModel:
    """Nominal model from a finalized MultibodyPlant.

    Holds its own plant Context as a scratch pad: the values it returns are
    functions of (q, v) only, so this is not simulation state.
    """

    def __init__(self, plant):
        from pydrake.multibody.tree import MultibodyForces

        self.plant = plant
        self._context = plant.CreateDefaultContext()
        self._forces = MultibodyForces(plant)  # scratch pad, as the Context
        self.num_joints = plant.num_velocities()

    def _set(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        # Drake asserts the sizes in C++ (an abort of the process): check here.
        n = self.num_joints
        if np.shape(q) != (n,) or (v is not None and np.shape(v) != (n,)):
            shapes = f"q {np.shape(q)}" + ("" if v is None else f", v {np.shape(v)}")
            raise ValueError(f"nominal model: expected q and v of {n} values, got {shapes}")
        # ... and that they are finite (a diverging run): Drake's SetPositions
        # would end the process with SystemExit. A RuntimeError is what the
        # simulator's other numerical failures raise, and run() reports it.
        if not (np.isfinite(q).all() and (v is None or np.isfinite(v).all())):
            state = f"q {np.asarray(q)}" + ("" if v is None else f", v {np.asarray(v)}")
            raise RuntimeError(f"nominal model: non-finite state ({state}): the run diverged")
        self.plant.SetPositions(self._context, q)
        if v is not None:
            self.plant.SetVelocities(self._context, v)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M-hat(q)."""
        self._set(q)
        return self.plant.CalcMassMatrix(self._context)

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C-hat(q, v) v + G-hat(q), and every other force the plant's own
        elements apply (joint damping, springs of a model file): the
        generalized force that gives zero acceleration with u = 0. For the
        planar arms of rods (no such elements) it is C-hat v + G-hat."""
        self._set(q, v)
        self.plant.CalcForceElementsContribution(self._context, self._forces)
        return self.plant.CalcInverseDynamics(
            self._context, np.zeros(self.num_joints), self._forces
        )

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C-hat(q, v) v."""
        self._set(q, v)
        return self.plant.CalcBiasTerm(self._context)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G-hat(q) (the generalized force gravity demands, left side of (1))."""
        self._set(q)
        return -self.plant.CalcGravityGeneralizedForces(self._context)

    def mass_and_bias(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.mass_matrix(q), self.bias(q, v)

    def f(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """f_i = -M-hat^-1 (C-hat v + G-hat), eq. (3)."""
        M, b = self.mass_and_bias(q, v)
        return -np.linalg.solve(M, b)

    def nominal_acceleration(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """f_i + g_i u_i = M-hat^-1 (u - C-hat v - G-hat)."""
        M, b = self.mass_and_bias(q, v)
        return np.linalg.solve(M, u - b)


@dataclass(frozen=True)
class TwoLinkConstants:
    """theta_1..theta_5 of the closed-form two-link model."""

    t1: float
    t2: float
    t3: float
    t4: float
    t5: float
    g: float

    @staticmethod
    def from_parameters(params: ArmParameters) -> "TwoLinkConstants":
        validate_arm(params, "params", 2, " (a two-link model)")
        m1, m2 = (float(m) for m in params.masses)
        l1, l2 = (float(x) for x in params.lengths)
        lc1, lc2 = l1 / 2, l2 / 2
        I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
        return TwoLinkConstants(
            t1=m1 * lc1**2 + m2 * l1**2 + I1,
            t2=m2 * lc2**2 + I2,
            t3=m2 * l1 * lc2,
            t4=m1 * lc1 + m2 * l1,
            t5=m2 * lc2,
            g=float(params.gravity),
        )


class TwoLinkNominalModel:
    """Closed-form M, C v, G of the two-link arm (same interface as
    :class:`PlantNominalModel`)."""

    num_joints = 2

    def __init__(self, params: ArmParameters):
        self.k = TwoLinkConstants.from_parameters(
            validate_arm(params, "params", 2, " (a two-link model)")
        )

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        k = self.k
        c2 = np.cos(q[1])
        m12 = k.t2 + k.t3 * c2
        return np.array([[k.t1 + k.t2 + 2 * k.t3 * c2, m12], [m12, k.t2]])

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        h = self.k.t3 * np.sin(q[1])
        return np.array([-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2])

    def gravity(self, q: np.ndarray) -> np.ndarray:
        k = self.k
        c12 = np.cos(q[0] + q[1])
        return np.array([k.t4 * k.g * np.cos(q[0]) + k.t5 * k.g * c12, k.t5 * k.g * c12])

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.coriolis(q, v) + self.gravity(q)

    def mass_and_bias(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M and C v + G in one pass over Python floats (the hot path)."""
        m11, m12, m22, b1, b2 = self._terms(q, v)
        return np.array(((m11, m12), (m12, m22))), np.array((b1, b2))

    def _terms(self, q: np.ndarray, v: np.ndarray) -> tuple[float, float, float, float, float]:
        """(M11, M12, M22, b1, b2) as Python floats, b = C v + G."""
        q1, q2 = q.tolist()
        v1, v2 = v.tolist()
        return self.terms_2(q1, q2, v1, v2)

    def terms_2(
        self, q1: float, q2: float, v1: float, v2: float
    ) -> tuple[float, float, float, float, float]:
        """(M11, M12, M22, b1, b2) from Python floats, b = C v + G (the
        controllers' and observers' two-joint path)."""
        k = self.k
        c2 = math.cos(q2)
        m12 = k.t2 + k.t3 * c2
        h = k.t3 * math.sin(q2)
        g2 = k.t5 * k.g * math.cos(q1 + q2)
        b1 = -h * (2 * v1 * v2 + v2 * v2) + k.t4 * k.g * math.cos(q1) + g2
        return k.t1 + k.t2 + 2 * k.t3 * c2, m12, k.t2, b1, h * v1 * v1 + g2

    def f(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """f_i = -M-hat^-1 (C-hat v + G-hat): the nominal acceleration at u = 0."""
        return self.nominal_acceleration(q, v, np.zeros(2))

    def nominal_acceleration(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """M^-1 (u - C v - G) by Cramer's rule on Python floats (hot path)."""
        q1, q2 = q.tolist()
        v1, v2 = v.tolist()
        u1, u2 = u.tolist()
        return np.array(self.nominal_acceleration_2(q1, q2, v1, v2, u1, u2))

    def nominal_acceleration_2(
        self, q1: float, q2: float, v1: float, v2: float, u1: float, u2: float
    ) -> tuple[float, float]:
        """:meth:`nominal_acceleration` from and to Python floats."""
        m11, m12, m22, b1, b2 = self.terms_2(q1, q2, v1, v2)
        r1, r2 = u1 - b1, u2 - b2
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


def two_link_mass_bounds(params: ArmParameters) -> tuple[float, float]:
    """k_m-lower and k_m-upper of Property 2 for the two-link arm, closed form.

    M depends on q2 only, through c = cos q2 in [-1, 1], and M(c) is affine in
    c, so lambda_min is concave and lambda_max convex in c: both extremes sit
    at c = +-1, which the dense grid over c includes.
    """
    k = TwoLinkConstants.from_parameters(params)
    c = np.linspace(-1.0, 1.0, 20001)
    a = k.t1 + k.t2 + 2 * k.t3 * c
    b = k.t2 + k.t3 * c
    d = k.t2
    mean = 0.5 * (a + d)
    rad = np.sqrt(0.25 * (a - d) ** 2 + b**2)
    lam_max = mean + rad
    # lambda_min = det M / lambda_max: mean - rad cancels for extreme masses
    # and lengths. det M = t1 t2 - t3^2 c^2 = D + t3^2 (1 - c^2), with
    # D = t1 t2 - t3^2 written without cancellation (uniform rods).
    (m1, m2), (l1, l2) = (float(m) for m in params.masses), (float(x) for x in params.lengths)
    D = (m1 * m2 / 9.0 + m2 * m2 / 12.0) * (l1 * l2) ** 2
    lam_min = (D + k.t3**2 * (1.0 - c * c)) / lam_max
    return float(lam_min.min()), float(lam_max.max())


def maximize_over_q(
    fun: Callable[[np.ndarray], float],
    candidates: np.ndarray,
    coarse: Callable[[np.ndarray], float] | None = None,
    starts: int = 3,
) -> tuple[float, np.ndarray]:
    """max_q fun(q): ``coarse`` (default ``fun``) on every candidate, then a
    coordinate search with ``fun`` from the best ``starts`` candidates."""
    coarse = coarse or fun
    vals = np.array([coarse(q) for q in candidates])
    best, best_q = -math.inf, candidates[0]
    n = candidates.shape[1]
    for i in np.argsort(vals)[::-1][:starts]:
        q = candidates[i].copy()
        val = fun(q)
        for step in (0.05, 0.01, 1e-3, 1e-4, 1e-5, 1e-6):
            for _ in range(40):
                improved = False
                for axis in range(n):
                    for sgn in (-1.0, 1.0):
                        cand = q.copy()
                        cand[axis] += sgn * step
                        w = fun(cand)
                        if w > val:
                            val, q, improved = w, cand, True
                if not improved:
                    break
        if val > best:
            best, best_q = val, q
    return float(best), best_q


def mass_matrix_bounds(model, num_joints: int, samples: int = 4000, seed: int = 0):
    """k_m-lower and k_m-upper of Property 2 for any nominal model, by a
    search over q in [-pi, pi]^n (random samples plus a grid on each axis),
    refined by a coordinate search around the extremes. An estimate: the
    true bounds are at least as extreme."""
    rng = np.random.default_rng(seed)
    qs = [rng.uniform(-np.pi, np.pi, size=(samples, num_joints))]
    grid = np.linspace(-np.pi, np.pi, 73)
    for axis in range(num_joints):
        Q = np.zeros((grid.size, num_joints))
        Q[:, axis] = grid
        qs.append(Q)
    candidates = np.vstack(qs)

    def eig(q):
        return np.linalg.eigvalsh(model.mass_matrix(q))

    neg_lo, _ = maximize_over_q(lambda q: -eig(q)[0], candidates)
    hi, _ = maximize_over_q(lambda q: eig(q)[-1], candidates)
    return float(-neg_lo), float(hi)


# A user's robot: a function of an arm's parameters (the scenario's
# ``followers[i].nominal`` or ``.actual``) returning a new, finalized,
# continuous-time MultibodyPlant with one actuated joint per entry of
# ``params.masses`` (actuation matrix B = I). It may read the parameters or
# ignore them (a model file loaded with pydrake's Parser, say).
ArmFactory = Callable[[ArmParameters], object]


def check_arm_plant(plant, num_joints: int, what: str = "arm_factory"):
    """``plant`` is a finalized continuous-time MultibodyPlant with
    ``num_joints`` joints, each with one actuator (in joint order: the
    actuation matrix is the identity); returns it or raises ScenarioError."""
    from pydrake.multibody.plant import MultibodyPlant

    n = num_joints
    if not isinstance(plant, MultibodyPlant):
        raise ScenarioError(f"{what}: returned {shown(plant)}; expected a MultibodyPlant")
    if not plant.is_finalized():
        raise ScenarioError(f"{what}: returned a plant that is not finalized (call Finalize())")
    if plant.time_step() != 0:
        raise ScenarioError(
            f"{what}: returned a discrete plant (time_step {plant.time_step():g}); "
            "expected a continuous-time one (time_step 0)"
        )
    nq, nv = plant.num_positions(), plant.num_velocities()
    if nq != n or nv != n:
        raise ScenarioError(
            f"{what}: returned a plant with {nq} positions and {nv} velocities; expected "
            f"{n} joints (one per entry of masses, as many as the leader's)"
        )
    if plant.geometry_source_is_registered():
        raise ScenarioError(
            f"{what}: returned a plant registered with a SceneGraph; drake_el adds each plant "
            "to its own diagram: build it with MultibodyPlant(time_step=0.0) alone"
        )
    B = plant.MakeActuationMatrix()
    if B.shape != (n, n) or not np.array_equal(B, np.eye(n)):
        raise ScenarioError(
            f"{what}: the plant's actuation matrix is not the identity ({plant.num_actuators()} "
            f"actuators for {n} joints): every joint needs one actuator, in joint order"
        )
    return plant


def _check_factory(arm_factory) -> None:
    """A user's arm factory: callable as ``arm_factory(params)`` (checked
    before it is called, as the trigger law's signature is)."""
    if not callable(arm_factory):
        raise ScenarioError(
            f"arm_factory: expected a function params -> MultibodyPlant, got {shown(arm_factory)}"
        )
    check_call_signature(arm_factory, 1, "arm_factory", "arm_factory(params)")


def arm_num_joints(params: ArmParameters) -> int:
    """The number of joints of an arm: its model file's (``params.robot``)
    or one per entry of ``params.masses``."""
    if params.robot is not None:
        from drake_el.robot_files import robot_num_joints

        return robot_num_joints(params.robot, params.gravity)
    return len(params.masses)


def _check_one_robot_source(params: ArmParameters, arm_factory) -> None:
    if arm_factory is not None and params.robot is not None:
        raise ScenarioError(
            f"arm_factory: the scenario names a model file ({params.robot.file}) for this "
            "arm; give either the robot key or an arm_factory, not both"
        )


def make_arm(params: ArmParameters, arm_factory: ArmFactory | None = None):
    """The plant of an arm: :func:`make_planar_arm` (None), the model file
    of ``params.robot`` (:func:`drake_el.robot_files.load_robot`), or a
    user's ``arm_factory(params)``, checked by :func:`check_arm_plant`."""
    validate_arm(params, "params")
    _check_one_robot_source(params, arm_factory)
    if params.robot is not None:
        from drake_el.robot_files import load_robot

        plant = load_robot(params.robot, params.gravity)
        return check_arm_plant(plant, plant.num_velocities(), f"robot {params.robot.file}")
    if arm_factory is None:
        return make_planar_arm(params)
    _check_factory(arm_factory)
    plant = arm_factory(params)
    return check_arm_plant(plant, len(params.masses), f"arm_factory {callable_name(arm_factory)}")


def nominal_model(params: ArmParameters, arm_factory: ArmFactory | None = None):
    """The nominal model of an arm for the observer and the controller: the
    closed form (:class:`TwoLinkNominalModel`, checked against the plant to
    1e-10) for the two-link planar arm, :class:`PlantNominalModel` of
    :func:`make_arm` otherwise (other link counts, a user's robot)."""
    validate_arm(params, "params")
    _check_one_robot_source(params, arm_factory)
    if mass_bounds_source(params, arm_factory) == CLOSED_FORM:
        return TwoLinkNominalModel(params)
    return PlantNominalModel(make_arm(params, arm_factory))


# Where mass_bounds takes k_m from.
CLOSED_FORM = "closed form"
CONSTANT_M = "exact, constant M"
PLANT_SEARCH = "plant search, an estimate"


def mass_bounds_source(params: ArmParameters, arm_factory: ArmFactory | None = None) -> str:
    """Where :func:`mass_bounds` takes k_m from: CLOSED_FORM, CONSTANT_M or
    PLANT_SEARCH (their values are words, for reports)."""
    if arm_factory is None and params.robot is None and len(params.masses) == 2:
        return CLOSED_FORM
    if arm_factory is None and params.robot is None and len(params.masses) == 1:
        return CONSTANT_M
    return PLANT_SEARCH


# M-hat with k_m-lower below this fraction of k_m-upper is singular to
# working precision: eq. (10)'s ||WH|| / k_m and the solves with M-hat
# would be meaningless.
MIN_MASS_RATIO = 1e-12


def params_key(params: ArmParameters) -> tuple:
    """(masses, lengths, gravity, robot) as a hashable tuple: the arms with
    equal keys are the same arm. ``robot`` is None for the planar arms of
    rods; for a model file it is
    :func:`drake_el.robot_files.robot_identity` (the file's path and
    SHA-256 hash, model, actuate, mass_scale), and masses and lengths are
    empty (the file gives them)."""
    if params.robot is not None:
        from drake_el.robot_files import robot_identity

        return ((), (), float(params.gravity), robot_identity(params.robot))
    return (
        tuple(float(m) for m in params.masses),
        tuple(float(x) for x in params.lengths),
        float(params.gravity),
        None,
    )


def arm_from_key(key: tuple) -> ArmParameters:
    """The ArmParameters of a :func:`params_key` (a model file by its
    absolute path)."""
    from drake_el.scenario import RobotFile

    masses, lengths, gravity, robot = key
    if robot is None:
        return ArmParameters(masses=list(masses), lengths=list(lengths), gravity=gravity)
    path, _, model, actuate, mass_scale = robot
    return ArmParameters(
        gravity=gravity,
        robot=RobotFile(file=path, model=model, actuate=actuate, mass_scale=mass_scale),
    )


def per_distinct_nominal_arm(followers, compute: Callable) -> list:
    """``compute(params, key)`` for each follower's nominal arm, called once
    per distinct arm (:func:`params_key`; ``key`` names the first follower
    with it, ``followers[i].nominal``). One result per follower, the same
    object for equal arms. A user's arm_factory is never cached across
    calls, so a build or a report computes each arm once this way."""
    done = {}
    results = []
    for i, follower in enumerate(followers):
        k = params_key(follower.nominal)
        if k not in done:
            done[k] = compute(follower.nominal, f"followers[{i}].nominal")
        results.append(done[k])
    return results


def mass_bounds(
    params: ArmParameters, arm_factory: ArmFactory | None = None, key: str = "params"
) -> tuple[float, float]:
    """k_m-lower and k_m-upper of Property 2 for an arm: for the planar arm
    of rods, closed form for two links (:func:`two_link_mass_bounds`) and
    exact for one (M = m l^2 / 3 is constant); for more links or a user's
    robot the search :func:`mass_matrix_bounds` (an estimate: the true
    bounds are at least as extreme). Raises ScenarioError, naming ``key``,
    when M-hat is singular (k_m-lower <= MIN_MASS_RATIO k_m-upper)."""
    validate_arm(params, key)
    _check_one_robot_source(params, arm_factory)
    if arm_factory is not None:
        _check_factory(arm_factory)
    lo, hi = _mass_bounds(*params_key(params), arm_factory)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo > MIN_MASS_RATIO * hi):
        robot = (
            f" (arm_factory {callable_name(arm_factory)})"
            if arm_factory is not None
            else f" (model file {params.robot.file})"
            if params.robot is not None
            else ""
        )
        hint = (
            "a body without mass or inertia?"
            if arm_factory is not None or params.robot is not None
            else ("masses and lengths too far apart")
        )
        raise ScenarioError(
            f"{key}: the nominal mass matrix M-hat{robot} is singular to working precision "
            f"(k_m-lower {lo:.3g}, k_m-upper {hi:.3g}; Property 2 needs k_m-lower > "
            f"{MIN_MASS_RATIO:g} k_m-upper): {hint}"
        )
    return lo, hi


@cache_for_planar_arms(maxsize=64)
def _mass_bounds(
    masses: tuple, lengths: tuple, gravity: float, robot, arm_factory
) -> tuple[float, float]:
    # A model file's key holds its hash: an edited file is a new entry.
    params = arm_from_key((masses, lengths, gravity, robot))
    source = mass_bounds_source(params, arm_factory)
    if source == CLOSED_FORM:
        return two_link_mass_bounds(params)
    if source == CONSTANT_M:
        k = masses[0] * lengths[0] ** 2 / 3.0
        return k, k
    model = nominal_model(params, arm_factory)
    return mass_matrix_bounds(model, model.num_joints)
