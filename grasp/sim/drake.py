"""Drake's hydroelastic contact as an independent soft-contact engine (extra ``grasp[drake]``).

Two scenes, both with Drake's hydroelastic contact and its SAP solver (docs/fidelity.md):

- :func:`press_and_spin`: a compliant sphere (the fingertip, radius R, hydroelastic modulus
  E) pushed with a constant force N on a rigid plate while it turns slowly about the plate's
  normal. It returns the contact surface's area, the patch radius ``a = √(area/π)`` and the
  friction moment about the normal at that steady spin.
- :func:`pinch_hold`: two such tips on slide joints squeeze a rigid box with a given normal
  force each, under the box's weight and a twist about the pinch axis; it returns how far the
  box moved.

Drake's compliant sphere has the linear pressure field ``p = E (R - ρ)/R`` (ρ the distance
from the centre). On a plane at depth δ it gives a disk of radius ``a² = 2Rδ - δ²`` carrying
``N = (2πE/R)(R³/6 - R h²/2 + h³/3)``, ``h = R - δ`` (:func:`field_depth`,
:func:`field_radius`); for δ ≪ R the pressure is the paraboloid ``p ∝ 1 - r²/a²`` and
``a = (4R²N/(πE))^¼`` (γ = 1/4). Each run starts at that depth so the press settles within
a few steps; the answer is Drake's own equilibrium, which moves a few µm from it.

The spin must be slow (0.03 rad/s): at 1 rad/s SAP's sliding contact is 2-5 % smaller
and carries 6-12 % more moment per patch radius (measured at 20 N and 2 N,
docs/fidelity.md). SAP's ``relaxation_time`` is 1 ms; Drake's default 0.1 s gives the
same radius and torsion within 0.5 % here, because each run starts at the field's depth.

pydrake is imported only when a scene is built; without it these raise
``grasp.errors.MissingDependencyError`` naming the extra.
"""

from __future__ import annotations

import logging
import math
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from grasp import _validation as check
from grasp.errors import MissingDependencyError

#: Standard gravity [m/s²] of the pinch scene (weight along -z).
GRAVITY = 9.81


def require_drake() -> Any:
    """Import and return ``pydrake.all``, or raise ``MissingDependencyError`` naming the extra."""
    try:
        import pydrake.all as drake
    except ImportError as exn:
        raise MissingDependencyError("the Drake fidelity check", "drake", "drake") from exn
    return drake


@dataclass(frozen=True)
class DrakeOptions:
    """The Drake tip, its contact settings and the time stepping (SI units).

    Attributes:
        radius: Tip sphere radius R [m].
        modulus: Hydroelastic modulus E of the tip [Pa].
        resolution: Resolution hint of the tip's tetrahedral mesh [m].
        friction: Coulomb friction μ of tip and plate/object (static = dynamic).
        time_step: Discrete time step of the plant [s].
        relaxation_time: SAP's linear dissipation time of the tip [s].
        spin_rate: Steady spin of the tip about the plate normal [rad/s].
        press_time: Simulated time of one press-and-spin run [s]; the moment is averaged
            over its last 10 steps.
    """

    radius: float = 7.6e-3
    modulus: float = 1.0e6
    resolution: float = 0.5e-3
    friction: float = 1.0
    time_step: float = 1.0e-3
    relaxation_time: float = 1.0e-3
    spin_rate: float = 0.03
    press_time: float = 0.06

    def __post_init__(self) -> None:
        for name in ("radius", "modulus", "resolution", "friction", "time_step"):
            check.positive(name, getattr(self, name))
        check.nonnegative("relaxation_time", self.relaxation_time, "s")
        check.positive("spin_rate", self.spin_rate, "rad/s")
        steps = 20 * self.time_step  # the moment is averaged over the last 10 of them
        check.in_range("press_time", self.press_time, steps, math.inf, "at least 20 time steps")
        check.in_range("resolution", self.resolution, 0.0, self.radius, "at most the tip radius")

    def to_dict(self) -> dict[str, float]:
        """The options as a plain dict (SI)."""
        return asdict(self)


def field_force(depth: float, radius: float, modulus: float) -> float:
    """Normal force [N] of Drake's linear field of a sphere at ``depth`` into a plane.

    ``N = ∫ E (R - ρ)/R dA = (2πE/R)(R³/6 - R h²/2 + h³/3)``, ``h = R - δ`` (docs/fidelity.md);
    ``≈ π E δ²`` for ``δ ≪ R``.
    """
    h = radius - depth
    return 2.0 * math.pi * modulus / radius * (radius**3 / 6 - radius * h * h / 2 + h**3 / 3)


def field_depth(force: float, radius: float, modulus: float) -> float:
    """Depth δ [m] at which the linear field carries ``force`` (inverse of :func:`field_force`)."""
    force = check.positive("force", force, "N")
    top = field_force(radius, radius, modulus)
    if force >= top:
        check.in_range("force", force, 0.0, top)
    return float(brentq(lambda d: field_force(d, radius, modulus) - force, 0.0, radius, xtol=1e-15))


def field_radius(force: float, radius: float, modulus: float) -> float:
    """Patch radius ``a = √(2Rδ - δ²)`` [m] of the linear field at ``force`` [N]."""
    d = field_depth(force, radius, modulus)
    return math.sqrt(2.0 * radius * d - d * d)


def field_torsion(force: float, radius: float, modulus: float, friction: float) -> float:
    """Largest friction moment [N·m] of the linear field's disk at ``force`` [N].

    ``m_max = μ ∫ p r dA = (2πμE/R) ∫_0^a (R - √(h² + r²)) r² dr``, ``h = R - δ``, by
    Gauss-Legendre quadrature (48 nodes; the integrand is smooth). ``(8/15) μ a N`` while
    δ ≪ R; deeper the pressure is flatter than a paraboloid and the moment a little lower
    (0.978 of it at δ = 0.39 R).
    """
    friction = check.positive("friction", friction)
    h = radius - field_depth(force, radius, modulus)
    a = math.sqrt(radius * radius - h * h)
    z, w = np.polynomial.legendre.leggauss(48)
    r = 0.5 * a * (z + 1.0)
    integrand = (radius - np.sqrt(h * h + r * r)) * r * r
    return float(friction * 2.0 * math.pi * modulus / radius * 0.5 * a * np.dot(w, integrand))


@dataclass(frozen=True)
class TipSample:
    """One press-and-spin run (:func:`press_and_spin`), SI units.

    Attributes:
        force: Commanded normal force [N].
        normal_force: Normal force of the contact surface at the end [N].
        area: Contact surface area [m²] (mean of the last 10 steps).
        radius: Patch radius ``√(area/π)`` [m].
        torsion: Friction moment about the normal at the steady spin [N·m].
    """

    force: float
    normal_force: float
    area: float
    radius: float
    torsion: float


def _contact_props(drake: Any, options: DrakeOptions, compliant: bool) -> Any:
    props = drake.ProximityProperties()
    if compliant:
        drake.AddCompliantHydroelasticProperties(options.resolution, options.modulus, props)
        props.AddProperty("material", "relaxation_time", options.relaxation_time)
    else:
        drake.AddRigidHydroelasticProperties(props)
    mu = options.friction
    drake.AddContactMaterial(friction=drake.CoulombFriction(mu, mu), properties=props)
    return props


def _plant(drake: Any, options: DrakeOptions, gravity: bool) -> tuple[Any, Any, Any]:
    builder = drake.DiagramBuilder()
    config = drake.MultibodyPlantConfig(
        time_step=options.time_step,
        contact_model="hydroelastic",
        discrete_contact_approximation="sap",
    )
    plant, scene_graph = drake.AddMultibodyPlant(config, builder)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -GRAVITY if gravity else 0.0])
    return builder, plant, scene_graph


@contextmanager
def _quiet_drake() -> Any:
    """Hide Drake's warning that rigid half spaces have no deformable contact (none here)."""
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def _half_space(drake: Any, normal: Any, point: Any) -> Any:
    """Pose of a half space whose outward normal is ``normal`` through ``point``."""
    return drake.HalfSpace.MakePose(np.asarray(normal, dtype=float), np.asarray(point, dtype=float))


def _surface(plant: Any, context: Any) -> list[tuple[float, Any, Any, Any]]:
    """(area, force, moment, centroid) of each hydroelastic contact, in the world frame."""
    results = plant.get_contact_results_output_port().Eval(context)
    out = []
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        F = info.F_Ac_W()
        out.append(
            (surface.total_area(), F.translational(), F.rotational(), np.array(surface.centroid()))
        )
    return out


def press_and_spin(force: float, options: DrakeOptions | None = None) -> TipSample:
    """Press the tip on a rigid plate with ``force`` [N] while it spins; measure the patch.

    The tip hangs from a vertical slide (the force is its actuator's) and turns on a
    revolute joint about the plate normal at ``options.spin_rate``; a large polar inertia
    keeps the spin steady (it slows by < 0.1 %). Gravity is off. The torsion is the contact
    moment about the tip's axis.
    """
    drake = require_drake()
    options = options or DrakeOptions()
    force = check.positive("force", force, "N")
    R = options.radius
    builder, plant, _ = _plant(drake, options, gravity=False)
    plate = _contact_props(drake, options, compliant=False)
    X_plate = _half_space(drake, [0, 0, 1], [0, 0, 0])  # the plate's surface is z = 0
    plant.RegisterCollisionGeometry(plant.world_body(), X_plate, drake.HalfSpace(), "plate", plate)
    unit = drake.UnitInertia.SolidSphere(R)
    slider = plant.AddRigidBody("slider", drake.SpatialInertia(0.05, np.zeros(3), unit))
    flywheel = drake.UnitInertia(1e3, 1e3, 1e3)  # I = 10 kg·m²: the spin stays steady
    tip = plant.AddRigidBody("tip", drake.SpatialInertia(0.01, np.zeros(3), flywheel))
    slide = plant.AddJoint(
        drake.PrismaticJoint(
            "slide", plant.world_frame(), slider.body_frame(), [0, 0, 1], damping=1.0
        )
    )
    spin = plant.AddJoint(
        drake.RevoluteJoint("spin", slider.body_frame(), tip.body_frame(), [0, 0, 1])
    )
    plant.AddJointActuator("push", slide)
    props = _contact_props(drake, options, compliant=True)
    plant.RegisterCollisionGeometry(tip, drake.RigidTransform(), drake.Sphere(R), "tip", props)
    with _quiet_drake():
        plant.Finalize()
        simulator = drake.Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.get_actuation_input_port().FixValue(context, [-force])
    slide.set_translation(context, R - field_depth(force, R, options.modulus))
    spin.set_angular_rate(context, options.spin_rate)
    steps = int(round(options.press_time / options.time_step))
    rows = []
    for k in range(1, steps + 1):
        simulator.AdvanceTo(k * options.time_step)
        if k > steps - 10:
            area, F, M, centroid = _surface(plant, context)[0]
            arm = np.array([centroid[0], centroid[1], 0.0])  # moment about the tip's axis
            rows.append((area, abs(F[2]), abs((M + np.cross(arm, F))[2])))
    area, normal, torsion = np.mean(rows, axis=0)
    return TipSample(force, float(normal), float(area), math.sqrt(area / math.pi), float(torsion))


@dataclass(frozen=True)
class PinchRun:
    """Outcome of :func:`pinch_hold` (SI, with the displacement in mm and degrees).

    Attributes:
        normal_force: Squeeze of each tip [N].
        held: ``translation_mm`` and ``rotation_deg`` within the bounds.
        translation_mm: Largest box translation after the load was applied [mm].
        rotation_deg: Largest box rotation about the pinch axis after that [deg].
    """

    normal_force: float
    held: bool
    translation_mm: float
    rotation_deg: float


#: Bounds of a held box in :func:`pinch_hold`. Measured (docs/fidelity.md): a squeeze 0.3 %
#: or more above its limit moves < 5e-5 mm and < 0.001° in 0.3 s; one 1.6 % short turns
#: 1.6°, 10 % short it falls (20-34 mm). Within 0.3 % of the limit SAP's regularised
#: stiction creeps (0.004 mm, 0.06° just above it; 0.01-0.02 mm, 0.2-0.3° just below), so
#: these bounds place the hold threshold to about 0.2 %.
HELD_TRANSLATION_MM = 0.1
HELD_ROTATION_DEG = 0.1


def pinch_hold(
    normal_force: float,
    mass: float,
    twist: float,
    *,
    width: float = 0.04,
    options: DrakeOptions | None = None,
    settle: float = 0.05,
    ramp: float = 0.05,
    hold: float = 0.3,
    weight: bool = True,
) -> PinchRun:
    """Squeeze a box of ``width`` [m] along x with two tips under its weight and a twist.

    The tips slide on x and push with ``normal_force`` [N] each; the box (``mass`` [kg],
    gravity along -z) is free. For ``settle`` seconds an applied wrench cancels the weight
    while the contacts form; over ``ramp`` seconds it moves linearly to the twist ``twist``
    [N·m] about x alone, which then stays for ``hold`` seconds. The box's displacement after
    the settle phase decides ``held`` (:data:`HELD_TRANSLATION_MM`, :data:`HELD_ROTATION_DEG`).
    With ``weight=False`` the applied wrench keeps cancelling the weight: the load is the
    twist alone (pure torsion at the tips).
    """
    drake = require_drake()
    options = options or DrakeOptions()
    normal_force = check.positive("normal_force", normal_force, "N")
    mass = check.positive("mass", mass, "kg")
    width = check.positive("width", width, "m")
    R = options.radius
    builder, plant, scene_graph = _plant(drake, options, gravity=True)
    unit = drake.UnitInertia.SolidBox(width, width, width)
    box = plant.AddRigidBody("box", drake.SpatialInertia(mass, np.zeros(3), unit))
    rigid = _contact_props(drake, options, compliant=False)
    depth = field_depth(normal_force, R, options.modulus)
    joints, faces, tips = [], [], []
    for name, sign in (("left", -1.0), ("right", 1.0)):
        X_face = _half_space(drake, [sign, 0, 0], [sign * width / 2, 0, 0])
        faces.append(
            plant.RegisterCollisionGeometry(box, X_face, drake.HalfSpace(), f"{name} face", rigid)
        )
        tip = plant.AddRigidBody(name, drake.SpatialInertia.SolidSphereWithMass(0.01, R))
        joint = plant.AddJoint(
            drake.PrismaticJoint(name, plant.world_frame(), tip.body_frame(), [1, 0, 0])
        )
        plant.AddJointActuator(name, joint)
        props = _contact_props(drake, options, compliant=True)
        X_tip = drake.RigidTransform()
        tips.append(plant.RegisterCollisionGeometry(tip, X_tip, drake.Sphere(R), name, props))
        joints.append((joint, sign))
    for face, tip in ((faces[0], tips[1]), (faces[1], tips[0])):  # a face meets its own tip only
        scene_graph.collision_filter_manager().Apply(
            drake.CollisionFilterDeclaration().ExcludeBetween(
                drake.GeometrySet(face), drake.GeometrySet(tip)
            )
        )
    with _quiet_drake():
        plant.Finalize()
        simulator = drake.Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.get_actuation_input_port().FixValue(context, [normal_force, -normal_force])
    for joint, sign in joints:
        joint.set_translation(context, sign * (width / 2 + R - depth))
    port = plant.get_applied_spatial_force_input_port()
    dt = options.time_step
    steps = int(round((settle + ramp + hold) / dt))
    ref, moved, turned = None, 0.0, 0.0
    for k in range(1, steps + 1):
        t = k * dt
        s = min(max((t - settle) / ramp, 0.0), 1.0)  # 0 while settling, 1 once loaded
        applied = drake.ExternallyAppliedSpatialForce()
        applied.body_index = box.index()
        applied.p_BoBq_B = np.zeros(3)
        lift = (1 - s) * mass * GRAVITY if weight else mass * GRAVITY
        applied.F_Bq_W = drake.SpatialForce([s * twist, 0, 0], [0, 0, lift])
        port.FixValue(context, [applied])
        simulator.AdvanceTo(t)
        pose = plant.EvalBodyPoseInWorld(context, box)
        if t >= settle and ref is None:
            ref = pose
        elif ref is not None:
            moved = max(moved, float(np.linalg.norm(pose.translation() - ref.translation())))
            rel = ref.rotation().inverse().multiply(pose.rotation())
            turned = max(turned, abs(float(rel.ToAngleAxis().angle())))
    mm, deg = 1e3 * moved, math.degrees(turned)
    held = mm <= HELD_TRANSLATION_MM and deg <= HELD_ROTATION_DEG
    return PinchRun(normal_force, held, mm, deg)
