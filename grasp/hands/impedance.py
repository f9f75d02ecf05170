"""What a position/impedance-controlled hand executes: joint targets and the grasp's stiffness.

A hand under joint impedance control exerts ``τ = K (q_cmd − q) − D q̇`` (theory §10). To
squeeze with the solved contact torques ``τ_c = Σ_i J_iᵀ λ_i`` at the solved posture q* and
hold its links up (``τ_g = g(q*)``, :mod:`grasp.hands.gravity`), it commands

    q_cmd = q* + K⁻¹ (s τ_c + τ_g)                                        (joint_targets)

with ``s`` the squeeze scale (1: the solved forces). At equilibrium the joints then push
exactly the solved torques; a disturbance of the object is resisted by the joint springs
in series with the contacts:

    K_g = G (J K⁻¹ Jᵀ + C)⁻¹ Gᵀ                                         (grasp_stiffness)

[N/m, N/rad, N·m/rad] about the object's origin, in world axes (Cutkosky & Kao 1989). Each
contact transmits its force and its torsion about the normal (4 rows; 3 for a point
contact); G stacks their grasp-map columns, J the same rows of the fingertip Jacobians
(world-aligned at the contact point), K the joint stiffness (diagonal), and C the contacts'
own compliance (:func:`contact_stiffness`): the soft fingertip pressed to its solved force,
with the normal stiffness of the power-law patch (``δ = a²/R``, ``a = c N^γ``:
``k_n = R N / (2 γ a²)``), the tangential ``k_t = (2/3) k_n`` (Mindlin, ν = 1/2) and the
torsional ``k_θ = a² k_t`` (Lubkin, ν = 1/2). An extra object wrench ``w`` then moves the
object by ``x = K_g⁻¹ w`` and changes the contact wrenches by
``δλ = −(J K⁻¹ Jᵀ + C)⁻¹ Gᵀ x`` (:func:`wrench_response`; ``G δλ = −w``), what the
six-direction protocol's grip is solved against (:mod:`grasp.sim.grip`).

Left out (stated, not hidden): the geometric term of the squeeze (the change of the contact
forces' directions and lever arms as the object turns, Cutkosky & Kao's second term), the
rolling of the tips on the object, the hemicylinder's tipping moments, and coupling through
the hand's joint limits. Without the geometric term K_g is positive semi-definite; a zero
(or relatively tiny) eigenvalue is a direction the grasp does not resist elastically: such a
grasp is not stable under impedance control (:func:`is_stable`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.errors import ValidationError

FloatArray = NDArray[np.float64]

#: Per hand: (stiffness of each revolute joint [N·m/rad], of each prismatic joint [N/m],
#: where the numbers come from). Override with ``[hand] joint_stiffness``.
HAND_JOINT_STIFFNESS: dict[str, tuple[float, float, str]] = {
    "allegro_right": (
        10.0,
        0.0,
        "MuJoCo Menagerie's wonik_allegro model (position actuators kp = 10 N·m/rad); a "
        "simulation model's gain, not a Wonik datasheet value",
    ),
    "allegro_left": (
        10.0,
        0.0,
        "MuJoCo Menagerie's wonik_allegro model (position actuators kp = 10 N·m/rad); a "
        "simulation model's gain, not a Wonik datasheet value",
    ),
    "trifinger": (
        10.0,
        0.0,
        "trifinger_simulation's SimFinger default PD gains for the finger_edu "
        "(kp = 10 N·m/rad per joint)",
    ),
    "panda_hand": (
        0.0,
        100.0,
        "MuJoCo Menagerie's franka_emika_panda finger actuator (kp = 100 N/m), applied to "
        "each finger joint here (the coupled pair's one actuator: 2 x 100 N/m); a "
        "simulation model's gain, not a Franka datasheet value",
    ),
}

#: Labelled default for any other hand: revolute [N·m/rad], prismatic [N/m].
GENERIC_JOINT_STIFFNESS = (
    5.0,
    500.0,
    "generic default of this library (not a product's gain): give [hand] joint_stiffness",
)

#: Ratio of damping to stiffness [s] of the joint controller (D = ratio · K).
DAMPING_RATIO_S = 0.01

#: Normal stiffness [N/m] of a point contact (no patch model): nearly rigid.
POINT_CONTACT_STIFFNESS = 1e5

#: Smallest normal force [N] at which a contact's stiffness is evaluated.
MIN_STIFFNESS_FORCE = 1e-3

#: An eigenvalue of K_g below this fraction of the largest one counts as zero.
STABLE_RTOL = 1e-6


def prismatic_joints(model: Any) -> list[bool]:
    """Per joint of a Pinocchio model (Pinocchio order), whether it is prismatic."""
    out = []
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        out.append("Prismatic" in kind or kind[-2:] in ("PX", "PY", "PZ"))
    return out


def stiffness_source(hand_name: str) -> str:
    """Where the default joint stiffness of a hand comes from (a sentence)."""
    return HAND_JOINT_STIFFNESS.get(hand_name, GENERIC_JOINT_STIFFNESS)[2]


def joint_stiffness(
    hand_name: str,
    prismatic: Sequence[bool],
    override: float | Sequence[float] | Mapping[str, float] | None = None,
    joint_names: Sequence[str] | None = None,
) -> FloatArray:
    """Diagonal joint stiffness K [N·m/rad or N/m] (nv,), Pinocchio order.

    Args:
        hand_name: Registry name (defaults: :data:`HAND_JOINT_STIFFNESS`, else
            :data:`GENERIC_JOINT_STIFFNESS`).
        prismatic: Per joint, whether it is prismatic (a force per metre).
        override: One value for every joint, a list (one per joint), or a mapping
            joint name → value (the others keep the default).
        joint_names: Joint names (needed for a mapping).

    Raises:
        ValidationError: a value that is not a finite number > 0, a list of the wrong
            length, or an unknown joint name.
    """
    rev, pri, _ = HAND_JOINT_STIFFNESS.get(hand_name, GENERIC_JOINT_STIFFNESS)
    K = np.array([pri if p else rev for p in prismatic], dtype=float)
    if override is None:
        return K
    if isinstance(override, Mapping):
        names = list(joint_names or ())
        for name, value in override.items():
            if name not in names:
                raise ValidationError("joint_stiffness", name, f"a joint of the hand ({names})")
            K[names.index(name)] = check.positive(f"joint_stiffness.{name}", value)
        return K
    if np.ndim(override) == 0:
        return np.full(len(K), check.positive("joint_stiffness", override))
    values = check.vector("joint_stiffness", override, len(K))
    for j, v in enumerate(values):
        check.positive(f"joint_stiffness[{j}]", v)
    return values


def joint_targets(q: ArrayLike, K: ArrayLike, tau: ArrayLike) -> FloatArray:
    """``q_cmd = q + K⁻¹ τ`` [rad or m] (module docstring); τ the torque to exert [N·m, N]."""
    q = np.asarray(q, dtype=float)
    return q + np.asarray(tau, dtype=float) / np.asarray(K, dtype=float)


def contact_stiffness(model: Any, radius: float | None, normal_force: float) -> FloatArray:
    """Stiffnesses ``(k_t, k_t, k_n, k_θ)`` [N/m, N/m, N/m, N·m/rad] of a pressed fingertip.

    ``model`` is the contact's wrench model (its ``half_width(f_z)`` and ``gamma`` when it
    has them), ``radius`` the fingertip radius R [m] (None: a point contact). Module
    docstring for the formulas; a patch that does not grow (fixed patch) uses γ = 1/3
    (Hertz). A point contact is nearly rigid (:data:`POINT_CONTACT_STIFFNESS`, no torsion).
    """
    N = max(float(normal_force), MIN_STIFFNESS_FORCE)
    a = model.half_width(N) if hasattr(model, "half_width") else None
    if radius is None or a is None or a <= 0.0:
        k_n = POINT_CONTACT_STIFFNESS
        return np.array([2.0 / 3.0 * k_n, 2.0 / 3.0 * k_n, k_n, 0.0])
    gamma = float(getattr(model, "gamma", 1.0 / 3.0))
    k_n = float(radius) * N / (2.0 * gamma * a * a)
    k_t = 2.0 / 3.0 * k_n
    k_theta = a * a * k_t if model.has_torsion else 0.0
    return np.array([k_t, k_t, k_n, k_theta])


def _rows(frame: FloatArray, torsion: bool) -> FloatArray:
    """Selection (3 or 4, 6) of a contact's transmitted motions from a 6-vector (v; ω)."""
    S = np.zeros((4 if torsion else 3, 6))
    S[:3, :3] = np.eye(3)
    if torsion:
        S[3, 3:] = frame[:, 2]
    return S


def _chain(
    points: Sequence[ArrayLike],
    frames: Sequence[ArrayLike],
    jacobians: Sequence[ArrayLike],
    K: ArrayLike,
    contact_stiffnesses: Sequence[ArrayLike],
    origin: ArrayLike,
) -> tuple[FloatArray, FloatArray, list[int]]:
    """``G`` (6, m), the compliance ``J K⁻¹ Jᵀ + C`` (m, m) and each contact's row count.

    The m rows are the contacts' transmitted motions, stacked: 3 of force (world axes) and,
    for a contact with torsion, the rotation about its normal (module docstring).
    """
    o = np.asarray(origin, dtype=float)
    Kinv = 1.0 / np.asarray(K, dtype=float)
    G_cols, J_rows, C_blocks = [], [], []
    for p, R, J, ks in zip(points, frames, jacobians, contact_stiffnesses, strict=True):
        R = np.asarray(R, dtype=float)
        ks = np.asarray(ks, dtype=float)
        torsion = ks[3] > 0.0
        S = _rows(R, torsion)
        r = np.asarray(p, dtype=float) - o
        # the motion of the object's material point at p_i for an object twist (δp, δθ)
        T = np.zeros((6, 6))
        T[:3, :3] = np.eye(3)
        T[:3, 3:] = -np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        T[3:, 3:] = np.eye(3)
        G_cols.append((S @ T).T)
        J_rows.append(S @ np.asarray(J, dtype=float))
        Cl = R @ np.diag(1.0 / ks[:3]) @ R.T
        C = np.zeros((len(S), len(S)))
        C[:3, :3] = Cl
        if torsion:
            C[3, 3] = 1.0 / ks[3]
        C_blocks.append(C)
    G = np.hstack(G_cols)
    Js = np.vstack(J_rows)
    m = G.shape[1]
    C = np.zeros((m, m))
    at = 0
    for B in C_blocks:
        C[at : at + len(B), at : at + len(B)] = B
        at += len(B)
    return G, (Js * Kinv[None, :]) @ Js.T + C, [len(B) for B in C_blocks]


def grasp_stiffness(
    points: Sequence[ArrayLike],
    frames: Sequence[ArrayLike],
    jacobians: Sequence[ArrayLike],
    K: ArrayLike,
    contact_stiffnesses: Sequence[ArrayLike],
    origin: ArrayLike = (0.0, 0.0, 0.0),
) -> FloatArray:
    """The object's 6×6 stiffness ``K_g = G (J K⁻¹ Jᵀ + C)⁻¹ Gᵀ`` (module docstring).

    Args:
        points: Contact points p_i [m], world.
        frames: Contact frames R_i (columns: tangent, tangent, inward normal), world.
        jacobians: Fingertip Jacobians J_i (6, nv) at the contact points, world-aligned
            (linear rows first), Pinocchio joint order.
        K: Joint stiffness (nv,) [N·m/rad or N/m].
        contact_stiffnesses: Per contact ``(k_t, k_t, k_n, k_θ)`` (:func:`contact_stiffness`);
            ``k_θ = 0`` means the contact transmits no torsion.
        origin: Object origin o [m], world (the stiffness is about it).

    Returns:
        (6, 6) symmetric stiffness, rows/columns ``(x, y, z, θx, θy, θz)``: force [N] and
        moment [N·m] on the object per translation [m] and rotation [rad] of it.
    """
    G, compliance, _ = _chain(points, frames, jacobians, K, contact_stiffnesses, origin)
    Kg = G @ np.linalg.solve(compliance, G.T)
    return 0.5 * (Kg + Kg.T)


def wrench_response(
    points: Sequence[ArrayLike],
    frames: Sequence[ArrayLike],
    jacobians: Sequence[ArrayLike],
    K: ArrayLike,
    contact_stiffnesses: Sequence[ArrayLike],
    wrenches: ArrayLike,
    origin: ArrayLike = (0.0, 0.0, 0.0),
) -> FloatArray:
    """Contact wrench changes (n, k, 6) that resist extra object wrenches (n, 6) elastically.

    An extra wrench ``w`` [N, N·m] on the object (world, about o) displaces it by
    ``x = K_g⁻¹ w`` (:func:`grasp_stiffness`); the joint springs in series with the
    contacts then change the contacts' transmitted wrenches by

        δλ = −(J K⁻¹ Jᵀ + C)⁻¹ Gᵀ x,      so that  G δλ = −K_g x = −w       (linear response)

    and the object is again in equilibrium. Each contact's change is returned in its own
    frame, as the solver's local wrench ``(f_x, f_y, f_z, m_x, m_y, m_z)`` [N, N·m] (the
    tipping moments m_x, m_y are not in the model: 0; m_z is 0 for a contact without
    torsion). Arguments as :func:`grasp_stiffness`.

    Raises:
        ValidationError: ``K_g`` does not resist a given wrench (a direction of zero
            stiffness, :func:`is_stable`).
    """
    G, compliance, sizes = _chain(points, frames, jacobians, K, contact_stiffnesses, origin)
    W = np.atleast_2d(np.asarray(wrenches, dtype=float))
    Kg = G @ np.linalg.solve(compliance, G.T)
    Kg = 0.5 * (Kg + Kg.T)
    X, *_ = np.linalg.lstsq(Kg, W.T, rcond=STABLE_RTOL)
    rows = -np.linalg.solve(compliance, G.T @ X)  # (m, n)
    miss = np.abs(G @ rows + W.T).max(axis=0)
    scale = np.maximum(np.abs(W).max(axis=1), 1e-12)
    bad = np.nonzero(miss > 1e-6 * scale)[0]
    if bad.size:
        raise ValidationError(
            "wrench",
            W[bad[0]].tolist(),
            "a wrench the grasp's stiffness resists (K_g is singular along it)",
        )
    out = np.zeros((W.shape[0], len(sizes), 6))
    at = 0
    for i, (R, n) in enumerate(zip(frames, sizes, strict=True)):
        R = np.asarray(R, dtype=float)
        out[:, i, :3] = (R.T @ rows[at : at + 3]).T
        if n == 4:
            out[:, i, 5] = rows[at + 3]
        at += n
    return out


def is_stable(Kg: ArrayLike, rtol: float = STABLE_RTOL) -> bool:
    """Whether every eigenvalue of K_g is > ``rtol`` times the largest (module docstring).

    Translations [N/m] and rotations [N·m/rad] have different units: the test is on the
    matrix as given, so a grasp whose rotational stiffness vanishes is flagged.
    """
    w = np.linalg.eigvalsh(np.asarray(Kg, dtype=float))
    return bool(w[0] > rtol * max(float(w[-1]), 0.0)) if w[-1] > 0.0 else False
