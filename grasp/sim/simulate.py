"""Running a solved grasp in MuJoCo: is the object held? (optional extra ``grasp[sim]``).

Schedule (:class:`~grasp.sim.scene.SimOptions`): during the first ``settle`` seconds the
actuators grow to S times their solved command within :data:`GROW_TIME` and the object gets
the opposite of the wrench they push with (:func:`commanded_wrench`; zero for a symmetric
pinch), so that it sits still while the contacts form; over the next ``ramp`` seconds the
applied wrench moves linearly to the problem's external wrench, which then stays until
``duration``. The object's pose at the end of the settle phase is the reference:
``translation_mm`` and ``rotation_deg`` are its largest displacement from it afterwards
(checked every 10 steps, so that a box slipping through a full turn is not taken for held),
and the grasp is ``held`` when both stay within the options' bounds. An object that slips
keeps accelerating under the unbalanced load, so a slip shows as centimetres or tens of
degrees.

A scale S ≠ 1 changes the squeeze only. When the load has a component along the contact
normals (a push into one finger), the scaled normal forces no longer balance it and the
object drifts whatever the friction: force margin comes from a friction safety factor in the
problem, not from squeezing harder (theory §9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasp import _validation as check
from grasp.errors import MissingDependencyError, ValidationError
from grasp.sim.scene import SimOptions, build_pinch_scene, is_row, row_carries

#: Time [s] over which the actuators (and the wrench that holds the object still meanwhile)
#: grow from zero at the start of the settle phase, so the contacts form without a jolt.
GROW_TIME = 0.1


def require_mujoco() -> Any:
    """Import and return ``mujoco``, or raise ``MissingDependencyError`` naming the extra."""
    try:
        import mujoco
    except ImportError as exn:
        raise MissingDependencyError("simulating a grasp", "mujoco", "sim") from exn
    return mujoco


@dataclass(frozen=True)
class SimResult:
    """Outcome of :func:`simulate`.

    Attributes:
        held: Every load case held (translation and rotation within the bounds).
        translation_mm: Largest object translation over the load cases and time [mm].
        rotation_deg: Largest object rotation over the load cases and time [deg].
        scale: Factor S on the solved normal forces.
        cases: Per load case ``{"held", "translation_mm", "rotation_deg"}``.
        options: The MuJoCo options and schedule used.
        notes: What the scene does not model (e.g. a hemicylinder's patch width).
        gravity: Whether MuJoCo's gravity acted (on the object and the hand's links).
    """

    held: bool
    translation_mm: float
    rotation_deg: float
    scale: float
    cases: tuple[dict[str, Any], ...]
    options: dict[str, Any]
    notes: tuple[str, ...] = field(default=())
    gravity: bool = True

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record."""
        return {
            "held": self.held,
            "translation_mm": self.translation_mm,
            "rotation_deg": self.rotation_deg,
            "scale": self.scale,
            "gravity": self.gravity,
            "cases": list(self.cases),
            "mujoco": self.options,
            "notes": list(self.notes),
        }


def _rotation_deg(q0: np.ndarray, q1: np.ndarray) -> float:
    """Angle [deg] between two unit quaternions (w, x, y, z)."""
    d = abs(float(np.dot(q0, q1)))
    return math.degrees(2.0 * math.acos(min(1.0, d)))


def _object_weight(obj: Any, problem: Any, options: SimOptions) -> np.ndarray:
    """The wrench [N, N·m] MuJoCo's gravity puts on the object at its origin (zero if off)."""
    if not options.gravity:
        return np.zeros(6)
    mass = obj.mass if obj.mass > 0.0 else options.object_mass
    return np.concatenate([mass * np.asarray(problem.gravity, dtype=float), np.zeros(3)])


def build_scene(
    obj: Any,
    solution: Any,
    *,
    case: int = 0,
    scale: float = 1.0,
    options: SimOptions | None = None,
    grip: Any = None,
) -> str:
    """The MJCF of a solved grasp for one load case, on a hand or not.

    A problem on a hand goes to :func:`grasp.sim.hand.build_hand_scene`, one without to
    :func:`grasp.sim.scene.build_pinch_scene` (arguments as there: the grasped object, an
    optimal solution, the load case, the factor S on the solved normal forces, the
    :class:`~grasp.sim.scene.SimOptions` and an optional (k, 6) grip of local wrenches).

    Returns:
        The scene as an MJCF string; the motors' controls are set by :func:`simulate`.
    """
    options = options or SimOptions()
    build = build_pinch_scene
    if solution.problem.has_hand:
        from grasp.sim.hand import build_hand_scene as build
    return build(obj, solution, case=case, scale=scale, options=options, grip=grip)


def run_case(
    obj: Any,
    solution: Any,
    case: int,
    scale: float,
    options: SimOptions,
    *,
    grip: Any = None,
    load: Any = None,
    probe: Any = (),
    settle: bool = False,
) -> dict[str, Any]:
    """Simulate one load case; returns ``{"held", "translation_mm", "rotation_deg"}``.

    ``grip`` (k, 6) replaces the case's solved wrenches as the commanded squeeze, ``load``
    (6,) [N, N·m] the problem's external wrench of the case (world, about the origin).
    ``probe``: times [s] from the start at which MuJoCo's contact forces are recorded
    (:func:`contact_forces`, :func:`contact_wrenches`); when given, the result also has
    ``"probe"``, one ``{"time", "normal", "tangential", "wrench"}`` per time (``wrench``:
    (k, 6) as a list, comparable to the solved local wrenches). With ``settle``, also
    ``"settle_translation_mm"`` and ``"settle_rotation_deg"``: how far the object moved
    from its placed pose during the settle phase (the reference pose's own offset).
    """
    mujoco = require_mujoco()
    xml = build_scene(obj, solution, case=case, scale=scale, options=options, grip=grip)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    problem = solution.problem
    W = solution.wrenches_local[case] if grip is None else np.asarray(grip, dtype=float)
    controller = _controller(problem, solution, case, scale, model, grip)
    body = model.body("object").id
    qadr = model.jnt_qposadr[model.joint("object").id]
    if load is None:
        load = solution.scale * problem.external_wrenches[case]
    load = np.asarray(load, dtype=float)
    squeeze = scale * commanded_wrench(problem, W)
    weight = _object_weight(obj, problem, options)  # applied by MuJoCo itself
    n_grow = max(int(round(GROW_TIME / options.timestep)), 1)
    n_settle = int(round(options.settle / options.timestep))
    n_ramp = max(int(round(options.ramp / options.timestep)), 1)
    n_total = int(round(options.duration / options.timestep))
    p0 = q0 = None
    translation = rotation = 0.0
    start = data.qpos[qadr : qadr + 7].copy()  # the object's placed pose, before any step
    probe_steps = {int(round(t / options.timestep)): float(t) for t in probe}
    probed = []
    tips = _tip_geoms(model, problem, options) if probe_steps else None
    for step in range(n_total):
        if step == n_settle:
            getattr(controller, "freeze", lambda d: None)(data)
            p0 = data.qpos[qadr : qadr + 3].copy()
            q0 = data.qpos[qadr + 3 : qadr + 7].copy()
            settle_translation = 1e3 * float(np.linalg.norm(p0 - start[:3]))
            settle_rotation = _rotation_deg(start[3:], q0)
        grow = min((step + 1) / n_grow, 1.0)
        r = min(max(step - n_settle, 0) / n_ramp, 1.0)
        data.xfrc_applied[body] = (1.0 - r) * grow * (-squeeze) + r * load - weight
        controller(data, grow)
        mujoco.mj_step(model, data)
        if step + 1 in probe_steps:
            normal, tangential = contact_forces(model, data, tips)
            probed.append(
                {
                    "time": probe_steps[step + 1],
                    "normal": normal,
                    "tangential": tangential,
                    "wrench": contact_wrenches(model, data, problem, tips).tolist(),
                }
            )
        if p0 is not None and (step % 10 == 0 or step == n_total - 1):
            # the largest displacement so far: a slip that turns a full circle back stays seen
            translation = max(
                translation, 1e3 * float(np.linalg.norm(data.qpos[qadr : qadr + 3] - p0))
            )
            rotation = max(rotation, _rotation_deg(q0, data.qpos[qadr + 3 : qadr + 7]))
    finite = math.isfinite(translation) and math.isfinite(rotation)
    held = (
        finite
        and translation <= options.held_translation_mm
        and rotation <= options.held_rotation_deg
    )
    out = {"held": bool(held), "translation_mm": translation, "rotation_deg": rotation}
    if settle and p0 is not None:
        out["settle_translation_mm"] = settle_translation
        out["settle_rotation_deg"] = settle_rotation
    if probe_steps:
        out["probe"] = probed
    return out


def _tip_geoms(model: Any, problem: Any, options: SimOptions) -> list[set[int]]:
    """Per contact, the MuJoCo ids of its fingertip's geoms (one sphere or a row)."""
    from grasp.sim.hand import tip_geom_names

    return [{model.geom(g).id for g in names} for names in tip_geom_names(problem, options)]


def contact_forces(model: Any, data: Any, tips: list[set[int]]) -> tuple[list, list]:
    """Per contact, MuJoCo's normal force and tangential force magnitude [N] now.

    Sums over every MuJoCo contact of the contact's fingertip geoms (``tips``: geom ids
    per contact) with the object (``mj_contactForce``, in each contact's own frame).
    """
    import mujoco

    normal = [0.0] * len(tips)
    tangential = [np.zeros(3) for _ in tips]
    out = np.zeros(6)
    for c in range(data.ncon):
        con = data.contact[c]
        for i, ids in enumerate(tips):
            if con.geom1 in ids or con.geom2 in ids:
                mujoco.mj_contactForce(model, data, c, out)
                frame = np.asarray(con.frame, dtype=float).reshape(3, 3)  # rows: n, t1, t2
                normal[i] += float(out[0])
                tangential[i] += out[1] * frame[1] + out[2] * frame[2]
    return normal, [float(np.linalg.norm(t)) for t in tangential]


def contact_wrenches(model: Any, data: Any, problem: Any, tips: list[set[int]]) -> np.ndarray:
    """(k, 6) MuJoCo's wrench of each contact on the object now, as the solve writes it.

    Per contact, the sum over every MuJoCo contact of its fingertip geoms (``tips``: geom
    ids per contact) with the object: the force on the object [N] and its moment [N·m]
    about the solved contact point (the lever ``p − p_i`` of each MuJoCo contact point p,
    plus the torsion and rolling torques of condim 4 and 6), both in the solved contact
    frame: ``(f_x, f_y, f_z, m_x, m_y, m_z)``, comparable to the solution's
    ``wrenches_local`` (e.g. ``m_x / (b f_z)``, a hemicylinder's tipping ratio, is where
    along the line the simulated tip presses).
    """
    import mujoco

    out = np.zeros((len(tips), 6))
    f6 = np.zeros(6)
    for c in range(data.ncon):
        con = data.contact[c]
        for i, ids in enumerate(tips):
            if con.geom1 not in ids and con.geom2 not in ids:
                continue
            mujoco.mj_contactForce(model, data, c, f6)
            frame = np.asarray(con.frame, dtype=float).reshape(3, 3)  # rows: n, t1, t2
            # f6 acts on geom2 (the normal points from geom1 to geom2): the object's share
            sign = 1.0 if con.geom2 not in ids else -1.0
            force, torque = sign * (frame.T @ f6[:3]), sign * (frame.T @ f6[3:])
            contact = problem.contacts[i]
            R = contact.frame_world
            moment = np.cross(np.asarray(con.pos) - contact.point_world, force) + torque
            out[i] += np.concatenate([R.T @ force, R.T @ moment])
    return out


def commanded_wrench(problem: Any, W: Any) -> np.ndarray:
    """Wrench [N, N·m] (about the object origin, world) that the actuators push with at S = 1.

    Pinches: the normal forces only (the motors push along the normals; tangential forces
    and torsion come from friction). Hands: the whole solved contact wrenches (at q* the
    joints push ``τ = Σ J_iᵀ λ_i``: all of them).
    """
    W = np.asarray(W, dtype=float)
    out = np.zeros(6)
    for i in range(problem.n_contacts):
        lam = W[i] if problem.has_hand else np.array([0.0, 0.0, W[i, 2], 0.0, 0.0, 0.0])
        out += problem.contact_map(i) @ lam
    return out


def _controller(problem: Any, solution: Any, case: int, scale: float, model: Any, grip: Any = None):
    """A function setting the actuator controls before each step."""
    if problem.has_hand:
        from grasp.sim.hand import hand_controller

        return hand_controller(problem, solution, case, scale, model, grip)
    W = solution.wrenches_local[case] if grip is None else np.asarray(grip, dtype=float)
    ctrl = scale * np.asarray(W[:, 2], dtype=float)

    def push(data: Any, grow: float) -> None:
        data.ctrl[:] = grow * ctrl

    return push


def _notes(problem: Any, options: SimOptions) -> tuple[str, ...]:
    notes = []
    if any(is_row(c) for c in problem.contacts):
        notes.append(
            f"hemicylinder tips are simulated as {int(options.segments)} spheres along their "
            "axis (condim 3 each): the line carries torsion and tipping moments, the width of "
            "the patch is not modelled"
            if not options.row_torsion
            else f"hemicylinder tips are simulated as {int(options.segments)} spheres along "
            "their axis, each with condim 4 and the torsional friction of the patch's width "
            "(mu a(f_z)): the line carries torsion and tipping moments, the moment about "
            "its axis is not modelled"
        )
    hand = problem.hand or {}
    coupled = [j for j in hand.get("q_joint_names", []) if j not in hand.get("joint_names", [])]
    if coupled:
        notes.append(
            f"coupled joints (URDF <mimic>) {', '.join(coupled)} are MuJoCo joint equality "
            "constraints without actuators: the joint each mimics drives it"
        )
    return tuple(notes)


def _line_notes(solution: Any, options: SimOptions) -> tuple[str, ...]:
    """The hemicylinder contacts whose solved wrench the simulated row cannot push.

    One note naming them (any load case; :func:`grasp.sim.scene.row_carries`), or none.
    """
    problem = solution.problem
    off = [
        c.name
        for i, c in enumerate(problem.contacts)
        if is_row(c)
        and not all(
            row_carries(c, W[i], options.segments, options.row_torsion)
            for W in solution.wrenches_local
        )
    ]
    if not off:
        return ()
    return (
        f"{', '.join(off)}: no pressure along the simulated line ({int(options.segments)} "
        "spheres at the nominal friction) gives the solved force, tipping moment along the "
        "line and torsion together, so MuJoCo's contact forces cannot be the solve's; the "
        "object holds only if other forces balance the load (the solve's patch 2a x 2b has "
        "a width, the simulated line has none)",
    )


def _settle_notes(cases: Any, options: SimOptions) -> tuple[str, ...]:
    """A note when the object did not sit still while the contacts formed.

    The settle phase holds the object with the opposite of the squeeze: when the scene's
    contacts push the solved wrenches it stays where it was placed. When it moves beyond
    the held bounds before the reference instant, the scene's contacts did not push the
    solve's wrenches at the placed posture, and the verdict after it is about the grasp
    it settled into, not the solved one.
    """
    moved = [
        (k, c["settle_translation_mm"], c["settle_rotation_deg"])
        for k, c in enumerate(cases)
        if "settle_translation_mm" in c
        and (
            c["settle_translation_mm"] > options.held_translation_mm
            or c["settle_rotation_deg"] > options.held_rotation_deg
        )
    ]
    if not moved:
        return ()
    where = ", ".join(f"case {k}: {t:.3g} mm, {r:.3g} deg" for k, t, r in moved)
    return (
        f"the object moved while the contacts formed, before the reference pose ({where}): "
        "the scene's contacts did not push the solved wrenches at the placed posture",
    )


def simulate(
    obj: Any,
    solution: Any,
    *,
    scale: float = 1.0,
    options: SimOptions | None = None,
) -> SimResult:
    """Run a solved grasp in MuJoCo under its load (module docstring).

    Args:
        obj: The grasped object (:class:`~grasp.geometry.objects.GraspObject`).
        solution: An optimal :class:`~grasp.solvers.Solution`.
        scale: Factor S > 0 on the solved normal forces (and, on a hand, joint torques).
        options: :class:`~grasp.sim.scene.SimOptions`.

    Raises:
        MissingDependencyError: MuJoCo is not installed (``pip install 'grasp[sim]'``).
        ValidationError: the solution is not optimal, or S is not a number > 0.
    """
    require_mujoco()
    scale = check.positive("scale", scale)
    if not solution.found:
        raise ValidationError("solution.status", solution.status, "an optimal solution to simulate")
    options = options or SimOptions()
    cases = tuple(
        run_case(obj, solution, k, scale, options, settle=True)
        for k in range(solution.problem.n_cases)
    )
    return SimResult(
        held=all(c["held"] for c in cases),
        translation_mm=max(c["translation_mm"] for c in cases),
        rotation_deg=max(c["rotation_deg"] for c in cases),
        scale=scale,
        cases=cases,
        options=options.mujoco_options(solution.problem),
        notes=_notes(solution.problem, options)
        + _line_notes(solution, options)
        + _settle_notes(cases, options),
        gravity=bool(options.gravity),
    )


def threshold(
    obj: Any,
    solution: Any,
    *,
    low: float = 0.8,
    high: float = 1.25,
    tol: float = 2e-3,
    options: SimOptions | None = None,
    lowest: float | None = None,
) -> float:
    """Smallest force scale S that holds, by bisection on :func:`simulate` (dimensionless).

    ``low`` must slip and ``high`` must hold (checked). With ``lowest`` (0 < lowest ≤ low),
    a grasp that still holds at ``low`` moves the bracket down instead: ``low`` becomes
    the new ``high`` and ``low`` is halved, down to ``lowest``. The result is the smallest
    scale seen to hold: the threshold lies less than ``tol`` below it (a scale between the
    two is not a tested one, and may slip).

    Raises:
        ValidationError: the bracket does not bracket the threshold (``name`` ``"low"``:
            it holds at ``value``, the lowest scale tried; ``"high"``: it slips there).
    """
    options = options or SimOptions()
    if lowest is not None and not (0.0 < lowest <= low):
        raise ValidationError("lowest", lowest, f"a scale in (0, low = {low:g}]")
    if not simulate(obj, solution, scale=high, options=options).held:
        raise ValidationError("high", high, "a scale at which the grasp holds")
    while simulate(obj, solution, scale=low, options=options).held:
        if lowest is None or low <= lowest:
            raise ValidationError("low", low, "a scale at which the grasp slips")
        high, low = low, max(0.5 * low, lowest)
    while high - low > tol:
        mid = 0.5 * (low + high)
        if simulate(obj, solution, scale=mid, options=options).held:
            high = mid
        else:
            low = mid
    return high
