"""MJCF scenes of a solved grasp: the object, fingertips on slide joints, motors, contacts.

Pinches and tripods (contacts without a hand): each fingertip is a sphere of the fingertip's
radius on a body with one slide joint along the contact's inward normal, pushed by a motor
with the solved normal force times a scale S (the fingertip bodies are gravity-compensated).
The object is a free body, its centre of mass at its origin. With gravity on (the default)
MuJoCo's gravity gives it its weight and the rest of the problem's load is applied at the
origin; with gravity off the whole external wrench, weight included, is applied there.
Hands: :mod:`grasp.sim.hand`.

Each fingertip-object pair is an explicit ``<pair>`` (:func:`contact_pair`) with
``condim="4"`` and the nominal friction μ; the torsional coefficient is ``m_max/N`` of the
solved patch, ``μ e(f_z)`` [m] (theory §5: MuJoCo's elliptic cone with condim 4 is the
fixed-patch ellipsoid ``‖(f_t, m_z/e)‖ ≤ μ f_z``); condim 6 adds rolling. A point contact
gets ``condim="3"``. A hemicylinder tip is a row of spheres along its axis, each with
condim 3: the line contact then carries its torsion and tipping moments as the real shape.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from grasp import _validation as check
from grasp.contact.kinds import find as find_kind
from grasp.errors import ValidationError
from grasp.sim.mesh_assets import object_geom_names

#: Fingertip radius [m] used for a point contact that has no fingertip.
POINT_TIP_RADIUS = 5e-3


@dataclass(frozen=True)
class SimOptions:
    """MuJoCo settings and the test schedule of :func:`grasp.sim.simulate`.

    Attributes:
        timestep: Integration step [s].
        impratio: Ratio of frictional to normal constraint impedance (MuJoCo ``impratio``;
            large values make friction hard).
        noslip_iterations: MuJoCo's no-slip solver iterations (> 0 removes the creep of
            soft friction).
        solref: Contact time constant [s] and damping ratio.
        duration: Simulated time [s].
        settle: Time [s] during which the contacts form under the squeeze alone (the object
            held still by the opposite of the normal forces' wrench).
        ramp: Time [s] over which the applied wrench then moves to the problem's load.
        held_translation_mm: Largest object translation [mm] that still counts as held.
        held_rotation_deg: Largest object rotation [deg] that still counts as held.
        object_mass: Mass [kg] given to a massless object (its weight is in the load anyway).
        tip_mass: Mass of each fingertip body [kg].
        tip_damping: Damping of each fingertip slide joint [N·s/m].
        gravity: MuJoCo's gravity on (the problem's gravity acts on the object, the links
            and nothing else; pinch fingertips are gravity-compensated). Off: the whole
            load, weight included, is applied at the object's origin.
        condim: Contact dimension of a soft (torsion-carrying) fingertip: 4 (force and
            torsion) or 6 (and rolling, with the patch's half-width as rolling length).
        segments: Spheres along a hemicylinder fingertip's axis (its line contact).
        row_torsion: Give each sphere of a hemicylinder's row condim 4 with the torsional
            friction of the patch's width, ``μ a(f_z)`` (:func:`row_torsion_coefficient`),
            instead of condim 3 (off: the row is a line, without width).
        dampratio: Damping ratio of the hands' position actuators (MuJoCo ``dampratio``).
    """

    timestep: float = 1e-3
    impratio: float = 20.0
    noslip_iterations: int = 30
    solref: tuple[float, float] = (0.004, 1.0)
    duration: float = 2.0
    settle: float = 0.3
    ramp: float = 0.5
    held_translation_mm: float = 1.0
    held_rotation_deg: float = 1.0
    object_mass: float = 0.1
    tip_mass: float = 0.02
    tip_damping: float = 2.0
    gravity: bool = True
    condim: int = 4
    segments: int = 5
    dampratio: float = 1.0
    row_torsion: bool = False

    def __post_init__(self) -> None:
        for name in ("timestep", "impratio", "duration", "held_translation_mm"):
            check.positive(f"SimOptions.{name}", getattr(self, name))
        for name in ("held_rotation_deg", "object_mass", "tip_mass", "tip_damping"):
            check.positive(f"SimOptions.{name}", getattr(self, name))
        check.nonnegative("SimOptions.settle", self.settle, "s")
        check.nonnegative("SimOptions.ramp", self.ramp, "s")
        if self.settle + self.ramp >= self.duration:
            raise ValidationError(
                "SimOptions.duration",
                self.duration,
                f"> settle + ramp = {self.settle + self.ramp} s",
            )
        if int(self.condim) not in (4, 6):
            raise ValidationError("SimOptions.condim", self.condim, "4 or 6")
        if int(self.segments) < 2:
            raise ValidationError("SimOptions.segments", self.segments, "an integer >= 2")
        check.nonnegative("SimOptions.dampratio", self.dampratio)
        if int(self.noslip_iterations) < 0:
            raise ValidationError("SimOptions.noslip_iterations", self.noslip_iterations, ">= 0")

    def mujoco_options(self, problem: Any = None) -> dict[str, Any]:
        """The MuJoCo options reported with a result.

        With the simulated ``problem``, ``condim`` is the one its scene uses
        (:func:`scene_condim`: 3 for point contacts and hemicylinder rows, one number per
        contact when they differ) rather than the option asked for.
        """
        out = asdict(self)
        if problem is not None:
            out["condim"] = scene_condim(problem, self)
        out["cone"] = "elliptic"
        out["integrator"] = "implicitfast"
        out["solref"] = list(self.solref)
        return out


def _v(x: Any) -> str:
    return " ".join(f"{float(v):.10g}" for v in np.ravel(x))


def _quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(R, dtype=float))
    q.normalize()
    return np.array([q.w, q.x, q.y, q.z])


def object_geom(obj: Any, name: str = "object") -> str:
    """The ``<geom>`` of a grasp object in its own frame (box, sphere or cylinder along z)."""
    if obj.shape == "mesh":  # one geom per convex piece: grasp.sim.mesh_assets
        from grasp.sim.mesh_assets import mesh_geom

        return mesh_geom(obj, name)
    if obj.shape == "box":
        return f'<geom name="{name}" type="box" size="{_v(np.asarray(obj.size) / 2)}"/>'
    if obj.shape == "sphere":
        return f'<geom name="{name}" type="sphere" size="{obj.radius:.10g}"/>'
    if obj.shape == "cylinder":
        return (
            f'<geom name="{name}" type="cylinder" size="{obj.radius:.10g} {obj.height / 2:.10g}"/>'
        )
    raise ValidationError("object.shape", obj.shape, "a box, sphere, cylinder or mesh")


def is_row(contact: Any) -> bool:
    """Whether the contact's tip is a row of spheres (its kind's ``mujoco_row``)."""
    kind = find_kind(contact.wrench_model.name)
    return kind is not None and kind.mujoco_row


def row_carries(contact: Any, wrench: Any, segments: int, torsion: bool = False) -> bool:
    """Whether a hemicylinder's simulated row can push the solved wrench (but ``m_y``).

    The row is ``segments`` condim-3 spheres whose contacts lie on the contact line, at
    ``y_k`` evenly over ``[−b, b]`` of the contact frame (z = 0): what it pushes is a sum of
    point forces ``F_k`` there, each in its cone ``‖(F_kx, F_ky)‖ ≤ μ F_kz`` at the
    contact's nominal μ (MuJoCo's). The wrench ``(f, m)`` [N, N·m] (contact frame, about its
    origin) is carried when ``Σ F_k = f``, ``Σ y_k F_kz = m_x`` and ``−Σ y_k F_kx = m_z``
    have such a solution: a small SOCP, solved with Clarabel. ``m_y`` (about the line's own
    axis) is left out: a line has no width, which the scene's note says anyway. With
    ``torsion`` (:attr:`SimOptions.row_torsion`) each sphere also turns with ``τ_k``,
    ``‖(F_kx, F_ky, τ_k/a)‖ ≤ μ F_kz`` (:func:`row_torsion_coefficient`), and
    ``m_z = Σ (τ_k − y_k F_kx)``.

    The solve keeps a hemicylinder's wrench inside its 2a × 2b rectangle's contact wrench
    cone (theory §5), which has a width; the line has none, so a wrench that carries torsion
    through the patch's width at a tipping limit is one no pressure on the line gives
    (docs/simulate.md, Hemicylinder tips).
    """
    import cvxpy as cp

    w = np.asarray(wrench, dtype=float)
    if w[2] <= 0.0:
        return bool(np.allclose(w[[0, 1, 3, 5]], 0.0))
    b = float(contact.wrench_model.half_length)
    y = np.linspace(-1.0, 1.0, max(int(segments), 2))  # in units of b
    F = cp.Variable((y.size, 3))  # in units of f_z
    T = cp.Variable(y.size)  # each sphere's torsion / a(f_z), in units of f_z
    target = np.array([w[0], w[1], w[2], w[3] / b, w[5] / b]) / w[2]
    mu = float(contact.friction)
    arm = row_torsion_coefficient(contact, w[2]) / mu if torsion else 0.0  # a(f_z) [m]
    rows = [cp.SOC(mu * F[k, 2], cp.hstack([F[k, :2], T[k : k + 1]])) for k in range(y.size)]
    spin = (arm / b) * cp.sum(T) - y @ F[:, 0]
    rows.append(cp.hstack([cp.sum(F, axis=0), y @ F[:, 2], spin]) == target)
    program = cp.Problem(cp.Minimize(0), rows)
    try:
        program.solve(solver="CLARABEL")
    except cp.error.SolverError:
        return False
    return program.status == "optimal"


def torsion_coefficient(contact: Any, normal_force: float) -> float | None:
    """MuJoCo's torsional friction ``m_max/N`` [m] of a solved contact, or None (condim 3).

    The contact kind's (:attr:`grasp.contact.kinds.ContactKind.mujoco_torsion`): ``μ e(N)``
    of a patch at the solved force, μ_t of ``linear_torsion``. A model of no registered
    kind with torsion gets ``μ e(N)``.
    """
    model = contact.wrench_model
    if not model.has_torsion:
        return None
    kind = find_kind(model.name)
    if kind is None:
        return float(contact.friction * model.torsion_arm(max(normal_force, 1e-12)))
    if kind.mujoco_torsion is None:
        return None
    return kind.mujoco_torsion(model, contact.friction, normal_force)


def row_torsion_coefficient(contact: Any, normal_force: float) -> float:
    """Torsional friction of each sphere of a hemicylinder's row, ``μ a(f_z)`` [m].

    ``a(f_z)`` is the patch's half-width at the contact's solved normal force: a strip of
    width ``2a`` with its pressure on its two ends turns against friction with up to
    ``μ a f`` (the rectangle's contact wrench cone on an end edge). Each sphere gets it
    per newton of its own normal force, shared with sliding in MuJoCo's elliptic cone
    ``‖(f_x, f_y, m_z/a)‖ ≤ μ f_n``; used with :attr:`SimOptions.row_torsion`.
    """
    a = contact.wrench_model.half_width(max(float(normal_force), 1e-12)) or 0.0
    return float(contact.friction) * float(a)


def contact_condim(contact: Any, options: SimOptions) -> int:
    """The MuJoCo ``condim`` of a contact's pairs.

    3 for a point contact and for each sphere of a hemicylinder's row (4 with
    :attr:`SimOptions.row_torsion`), else the options' ``condim`` (4, or 6 with rolling).
    """
    if is_row(contact):
        return 4 if options.row_torsion else 3
    if torsion_coefficient(contact, 1.0) is None:
        return 3
    return int(options.condim)


def scene_condim(problem: Any, options: SimOptions) -> int | list[int]:
    """The ``condim`` the scene of ``problem`` uses (a result's ``mujoco["condim"]``).

    One number, or one per contact when they differ.
    """
    used = [contact_condim(c, options) for c in problem.contacts]
    return used[0] if len(set(used)) == 1 else used


def contact_pair(
    contact: Any, normal_force: float, geom: str, options: SimOptions, body: str = "object"
) -> str:
    """The ``<pair>`` of a fingertip geom with the object's geom ``body`` (module docstring).

    A mesh object has one geom per convex piece
    (``grasp.sim.mesh_assets.object_geom_names``): a tip gets a pair with each.

    A soft tip gets ``condim`` 4 with its torsion coefficient ``μ e(f_z)``, or 6 with also
    the rolling length ``a(f_z)`` (the centre of pressure can move across the patch); a
    point contact and each sphere of a hemicylinder's row get condim 3 (the row's spread
    carries its torsion and tipping moments).
    """
    mu = contact.friction
    mt = torsion_coefficient(contact, normal_force)
    if is_row(contact) and options.row_torsion:
        mt = row_torsion_coefficient(contact, normal_force)
    condim = contact_condim(contact, options)
    if mt is None or condim == 3:
        friction = f"{mu:.10g} {mu:.10g} 0 0 0"
    elif condim == 6:
        a = contact.wrench_model.half_width(max(normal_force, 1e-12)) or 0.0
        friction = f"{mu:.10g} {mu:.10g} {mt:.10g} {a:.10g} {a:.10g}"
    else:
        friction = f"{mu:.10g} {mu:.10g} {mt:.10g} 0 0"
    return (
        f'<pair geom1="{body}" geom2="{geom}" condim="{condim}" friction="{friction}" '
        f'solref="{_v(options.solref)}"/>'
    )


def _pinch_geom_names(i: int, contact: Any, options: SimOptions) -> list[str]:
    if not is_row(contact):
        return [f"tip{i}"]
    return [f"tip{i}_{k}" for k in range(max(int(options.segments), 2))]


def _pinch_geoms(i: int, contact: Any, R: float, options: SimOptions) -> str:
    """A sphere, or a hemicylinder's row of spheres along the contact frame's y axis."""
    names = _pinch_geom_names(i, contact, options)
    if len(names) == 1:
        return f'<geom name="{names[0]}" type="sphere" size="{R:.10g}" mass="{options.tip_mass}"/>'
    b = float(contact.wrench_model.half_length)
    y = contact.frame_world[:, 1]
    m = options.tip_mass / len(names)
    return "".join(
        f'<geom name="{g}" type="sphere" size="{R:.10g}" pos="{_v(s * y)}" mass="{m:.10g}"/>'
        for g, s in zip(names, np.linspace(-b, b, len(names)), strict=True)
    )


def tip_radius(contact: Any) -> float:
    """Radius [m] of the sphere that stands for the fingertip."""
    tip = contact.fingertip
    return float(tip.radius) if tip is not None else POINT_TIP_RADIUS


def _object_body(obj: Any, problem: Any, options: SimOptions) -> str:
    mass = obj.mass if obj.mass > 0.0 else options.object_mass
    # the inertia of a solid of that mass, at the origin (the load acts there)
    if obj.shape == "mesh":
        from grasp.sim.mesh_assets import mesh_asset

        S = obj._second_moment * (mass / obj.volume)  # ∫ρ x xᵀ dV at that mass
        full = np.trace(S) * np.eye(3) - S
        inertial = f'fullinertia="{_v(full[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])}"'
        return (
            f'{mesh_asset(obj)}<body name="object" pos="{_v(problem.origin_world)}" '
            f'quat="{_v(_quat(obj.rotation))}"><freejoint name="object"/>'
            f'<inertial pos="0 0 0" mass="{mass:.10g}" {inertial}/>{object_geom(obj)}</body>'
        )
    if obj.shape == "box":
        lx, ly, lz = obj.size
        inertia = mass / 12.0 * np.array([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])
    elif obj.shape == "sphere":
        inertia = np.full(3, 0.4 * mass * obj.radius**2)
    else:
        r, h = obj.radius, obj.height
        side = mass * (3 * r**2 + h**2) / 12.0
        inertia = np.array([side, side, 0.5 * mass * r**2])
    return (
        f'<body name="object" pos="{_v(problem.origin_world)}" quat="{_v(_quat(obj.rotation))}">'
        f'<freejoint name="object"/>'
        f'<inertial pos="0 0 0" mass="{mass:.10g}" diaginertia="{_v(inertia)}"/>'
        f"{object_geom(obj)}</body>"
    )


def build_pinch_scene(
    obj: Any,
    solution: Any,
    *,
    case: int = 0,
    scale: float = 1.0,
    options: SimOptions | None = None,
    grip: Any = None,
) -> str:
    """The MJCF of a solved pinch or tripod (module docstring) for one load case.

    :func:`grasp.sim.build_scene` calls this for a problem without a hand and
    :func:`grasp.sim.hand.build_hand_scene` for one on a hand.

    Args:
        obj: The grasped :class:`~grasp.geometry.objects.GraspObject` (shape and pose).
        solution: An optimal :class:`~grasp.solvers.Solution` of a problem without a hand.
        case: Load case index.
        scale: Factor S on the solved normal forces (the motors push ``S f_z``).
        options: :class:`SimOptions`.
        grip: (k, 6) local wrenches that replace the case's solved ones (one grip for
            several load cases).

    Returns:
        The scene as an MJCF string; the motors' controls are set by :func:`simulate`.
    """
    options = options or SimOptions()
    problem = solution.problem
    if problem.has_hand:
        raise ValidationError(
            "solution.problem", problem.hand, "a problem without a hand (grasp.sim.build_scene)"
        )
    check.positive("scale", scale)
    bodies, pairs, motors = [], [], []
    W = solution.wrenches_local[case] if grip is None else np.asarray(grip, dtype=float)
    for i, c in enumerate(problem.contacts):
        n = c.frame_world[:, 2]
        R = tip_radius(c)
        centre = c.point_world - R * n
        bodies.append(
            f'<body name="tip{i}" pos="{_v(centre)}" gravcomp="1">'
            f'<joint name="slide{i}" type="slide" axis="{_v(n)}" damping="{options.tip_damping}"/>'
            f"{_pinch_geoms(i, c, R, options)}</body>"
        )
        for g in _pinch_geom_names(i, c, options):
            pairs.extend(
                contact_pair(c, float(W[i, 2]), g, options, piece)
                for piece in object_geom_names(obj)
            )
        motors.append(f'<motor name="push{i}" joint="slide{i}" gear="1"/>')
    return mjcf(
        problem, options, _object_body(obj, problem, options) + "".join(bodies), pairs, motors
    )


def mjcf(
    problem: Any,
    options: SimOptions,
    bodies: str,
    pairs: list,
    motors: list,
    equalities: list | None = None,
) -> str:
    """The MJCF document of a scene: options, world bodies, contact pairs and motors.

    ``equalities``: MuJoCo ``<equality>`` children (a hand's coupled joints,
    :func:`grasp.sim.hand.coupling_constraints`), none by default.
    """
    from grasp.sim.mesh_assets import split_assets

    assets, bodies = split_assets(bodies)  # a mesh object's <asset> leads its body
    gravity = np.asarray(problem.gravity, dtype=float) if options.gravity else np.zeros(3)
    return (
        f'<mujoco model="{_xml_name(problem.name)}">{assets}'
        f'<option timestep="{options.timestep}" gravity="{_v(gravity)}" cone="elliptic" '
        f'impratio="{options.impratio}" noslip_iterations="{int(options.noslip_iterations)}" '
        f'integrator="implicitfast"/>'
        '<default><geom contype="0" conaffinity="0"/></default>'
        f"<worldbody>{bodies}</worldbody>"
        f"<contact>{''.join(pairs)}</contact>"
        f"<actuator>{''.join(motors)}</actuator>"
        + (f"<equality>{''.join(equalities)}</equality>" if equalities else "")
        + "</mujoco>"
    )


def _xml_name(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in (name or "grasp"))
