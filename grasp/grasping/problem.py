"""The grip-force problem: contacts, loads, hand limits and an objective (theory §6).

A :class:`GraspProblem` is validated when it is made and never changes. It says which
wrenches the object must resist (load cases), where the contacts are and what each can
transmit (a :mod:`grasp.contact.models` model), optionally the hand's Jacobians and torque
limits, and what to optimise. Each load case gets its own contact wrenches; the torque
limits and normal-force bounds apply to every case.

Equilibrium of load case k (theory §6): ``Σ_i G_i λ_i^k + w_k = 0``, with ``G_i`` from
:func:`grasp.geometry.grasp_map.contact_wrench_map` and ``λ_i^k`` the local wrench of
contact i, which the finger applies on the object.

Objectives (all normal forces in N):

- ``"min_normal_force"``: ``Σ_k Σ_i f_z,i^k`` [N];
- ``"min_max_normal_force"``: ``max_{k,i} f_z,i^k`` [N];
- ``"min_joint_effort"``: ``Σ_k ‖τ^k‖²`` [N²·m²], ``τ^k = Σ_i J_iᵀ λ_i^k,world``
  (needs Jacobians);
- ``"max_margin"``: the largest scale ``s`` (dimensionless) such that every load case
  scaled to ``s w_k`` is resisted within the normal-force bounds, the total normal-force
  budget (:attr:`GraspProblem.normal_force_budget`, per load case) and the torque limits.
  ``s ≥ 1`` means the loads are resisted with a safety factor ``s``. It needs at least one
  of those limits, otherwise ``s`` is unbounded.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp import plausibility
from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.kinds import kind as contact_kind
from grasp.contact.kinds import make_model
from grasp.contact.kinds import names as contact_kinds
from grasp.contact.models import ContactModel, friction_coefficient
from grasp.errors import UnknownNameError, ValidationError
from grasp.geometry import FRAME_TOLERANCE, contact_frame, contact_wrench_map

OBJECTIVES: tuple[str, ...] = (
    "min_normal_force",
    "min_max_normal_force",
    "min_joint_effort",
    "max_margin",
)

#: Tolerance on ``RᵀR = I`` and on unit normals (dimensionless).

STANDARD_GRAVITY = (0.0, 0.0, -9.81)


def safety_factor(where: str, value: Any) -> float:
    """A friction safety factor ``k`` as a float > 0, or a :class:`ValidationError`."""
    try:
        k = float(value)
    except (TypeError, ValueError):
        k = math.nan
    if isinstance(value, bool) or not math.isfinite(k) or k <= 0.0:
        raise ValidationError(
            where,
            value,
            "a finite number > 0 (friction is divided by it; 1 = no margin, 1.2 = 20 % margin)",
        )
    return k


def _frame(where: str, value: ArrayLike) -> NDArray[np.float64]:
    try:
        R = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError(where, value, "a 3x3 rotation matrix") from None
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValidationError(where, value, "a finite 3x3 rotation matrix")
    nz = np.linalg.norm(R[:, 2])
    if abs(nz - 1.0) > FRAME_TOLERANCE:
        raise ValidationError(
            where, R.tolist(), "a unit normal in column z", detail=f"|z| = {nz:.6g}"
        )
    err = np.max(np.abs(R.T @ R - np.eye(3)))
    if err > FRAME_TOLERANCE:
        raise ValidationError(
            where, R.tolist(), "orthonormal columns (x, y, z)", detail=f"max |RᵀR - I| = {err:.3g}"
        )
    if np.linalg.det(R) < 0.0:
        raise ValidationError(where, R.tolist(), "a right-handed frame (det = +1)")
    return R


@dataclass(frozen=True)
class Contact:
    """One contact between a fingertip and the object.

    Attributes:
        name: Contact (or finger) name, used in messages and results.
        point_world: Contact point [m], world frame, on the object's surface.
        frame_world: 3×3 rotation, columns = contact x, y, z axes in world; z is the inward
            normal. A hemicylinder's axis is y.
        friction: Friction coefficient μ > 0.
        model: A name from ``grasp.contact.kinds.names()``, or a model instance.
            Without it, a contact without a fingertip is a point contact; a contact with a
            ``fingertip`` must name its model (no silent choice between a point, a fixed
            patch and the power law).
        fingertip: A :class:`Hemisphere` or :class:`Hemicylinder` (all models but "point").
        patch_force: Normal force [N] at which ``"fixed_patch"`` freezes the patch.
        parameters: The other parameters of the model's kind by file key (e.g.
            ``{"torsion_coefficient": 0.002}`` for ``"linear_torsion"``, μ_t [m]); a
            ``friction_safety_factor`` k divides the kind's friction-like ones like μ.
        normal_force_bounds: ``(f_min, f_max)`` [N]; ``f_max`` may be None (unbounded).
        jacobian: Optional 6×nv world-aligned frame Jacobian of the finger at the contact
            point (rows: linear, angular), so that ``τ = Jᵀ λ^world``.
        friction_safety_factor: ``k > 0``: the contact is solved with ``μ/k`` for sliding
            and torsion alike (theory §9), so its forces still hold when the true friction
            is only ``μ/k``. ``friction`` stays the nominal μ; :attr:`wrench_model` carries
            ``μ/k``.
    """

    name: str
    point_world: Any
    frame_world: Any
    friction: float = 1.0
    model: Any = None
    fingertip: Hemisphere | Hemicylinder | None = None
    patch_force: float | None = None
    parameters: Mapping[str, float] | None = None
    normal_force_bounds: tuple[float, float | None] = (0.0, None)
    jacobian: Any = None
    friction_safety_factor: float = 1.0
    wrench_model: ContactModel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        where = f"contacts[{self.name!r}]"
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValidationError(
                "Contact.name", self.name, "a non-empty string (the name results and messages use)"
            )
        k = safety_factor(f"{where}.friction_safety_factor", self.friction_safety_factor)
        object.__setattr__(self, "friction_safety_factor", k)
        object.__setattr__(
            self, "point_world", check.vector(f"{where}.point_world", self.point_world, 3)
        )
        object.__setattr__(self, "frame_world", _frame(f"{where}.frame_world", self.frame_world))
        mu = friction_coefficient(f"{where}.friction", self.friction)
        if k != 1.0:  # the friction the contact is solved with
            friction_coefficient(f"{where}.friction / friction_safety_factor", mu / k)
        object.__setattr__(self, "friction", mu)
        if self.model is None:
            if self.fingertip is not None:
                raise ValidationError(
                    f"{where}.model",
                    None,
                    "a contact model for the fingertip, one of "
                    + ", ".join(repr(n) for n in contact_kinds()),
                    detail="a fingertip without model= would silently be a point contact",
                )
            object.__setattr__(self, "model", "point")
        if isinstance(self.model, ContactModel):
            wm = self.model
            if abs(wm.mu - mu / k) <= 1e-12 * mu:
                pass  # already the design friction (e.g. this contact's own wrench_model)
            elif abs(wm.mu - mu) <= 1e-12 * mu:
                wm = dataclasses.replace(wm, mu=mu / k, **_friction_scaled(wm.name, wm, k))
            else:
                raise ValidationError(f"{where}.friction", mu, f"the model's friction {wm.mu:g}")
            object.__setattr__(self, "model", wm.name)
        else:
            try:
                params = dict(self.parameters or {})
                if k != 1.0 and self.model in contact_kinds():
                    params.update(_friction_scaled(self.model, params, k))
                wm = make_model(
                    self.model,
                    mu / k,
                    self.fingertip,
                    patch_force=self.patch_force,
                    parameters=params,
                    where=f"{where}.model",
                )
            except UnknownNameError as exn:
                raise UnknownNameError(f"contact model for {where}", exn.name, exn.known) from None
        object.__setattr__(self, "wrench_model", wm)
        bounds = self.normal_force_bounds
        if isinstance(bounds, (str, bytes)) or not hasattr(bounds, "__len__") or len(bounds) != 2:
            raise ValidationError(
                f"{where}.normal_force_bounds",
                bounds,
                "a pair (f_min, f_max) [N], f_max None for no upper bound",
            )
        lo, hi = tuple(bounds)
        lo = check.nonnegative(f"{where}.normal_force_bounds[0]", 0.0 if lo is None else lo, "N")
        if hi is not None:
            hi = check.finite_float(f"{where}.normal_force_bounds[1]", hi)
            if hi < lo:
                raise ValidationError(
                    f"{where}.normal_force_bounds[1]", hi, f"f_max >= f_min = {lo:g} N"
                )
        object.__setattr__(self, "normal_force_bounds", (lo, hi))
        if self.jacobian is not None:
            try:
                J = np.asarray(self.jacobian, dtype=float)
            except (TypeError, ValueError):
                raise ValidationError(
                    f"{where}.jacobian", self.jacobian, "a 6 x nv array"
                ) from None
            if J.ndim != 2 or J.shape[0] != 6 or not np.all(np.isfinite(J)):
                raise ValidationError(f"{where}.jacobian", J.shape, "a finite 6 x nv array")
            object.__setattr__(self, "jacobian", J)


@dataclass(frozen=True)
class GraspProblem:
    """A validated grip-force problem (theory §6).

    Attributes:
        contacts: The contacts (at least one), names unique.
        origin_world: Object origin o [m], world; wrenches are about it, in world axes.
        wrench: Extra external wrench(es) on the object [N, N·m], world, about o: shape (6,)
            for one load case or (K, 6) for K cases, each added to gravity.
        mass: Object mass [kg]; gravity ``m g`` acts at the origin.
        gravity: Gravity acceleration [m/s²], world.
        objective: One of :data:`OBJECTIVES`.
        torque_limits: Joint torque limits ``τ_max`` [N·m] (nv,), needs Jacobians. They apply
            to the motors' whole torque, ``|Σ_i J_iᵀ λ_i + τ_0| ≤ τ_max`` with τ_0 the
            :attr:`joint_torque_offset` (:attr:`torque_bounds`).
        normal_force_budget: Upper bound on ``Σ_i f_z,i`` per load case [N] (optional).
        name: Free text.
        hand: Optional hand metadata for reports (``name``, ``q``, ``base_position``,
            ``base_rpy``); not used by the solvers.
        friction_safety_factor: If given (``k > 0``), every contact is solved with ``μ/k``
            (:attr:`Contact.friction_safety_factor`); None keeps each contact's own factor.
        uncertainty: What the problem was made robust to, for reports (friction ranges,
            power-law regions, load vertices; see :mod:`grasp.grasping.uncertainty`); not
            used by the solvers.
        joint_torque_offset: ``τ_0`` [N·m] (nv,), Pinocchio joint order: the torque each
            motor supplies besides the contacts' part ``Σ_i J_iᵀ λ_i`` (same sign convention:
            positive along the joint's axis), e.g. the links' own weight ``g(q)``
            (:mod:`grasp.hands.gravity`). The torque limits bound the sum; it does not scale
            with a ``max_margin`` load scale or enter ``min_joint_effort``. None: zero.
            Needs Jacobians.
    """

    contacts: Sequence[Contact]
    origin_world: Any = (0.0, 0.0, 0.0)
    wrench: Any = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    mass: float = 0.0
    gravity: Any = STANDARD_GRAVITY
    objective: str = "min_normal_force"
    torque_limits: Any = None
    normal_force_budget: float | None = None
    name: str = ""
    hand: Mapping[str, Any] | None = None
    friction_safety_factor: float | None = None
    uncertainty: Mapping[str, Any] | None = None
    joint_torque_offset: Any = None
    external_wrenches: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        contacts = tuple(self.contacts)
        if not contacts:
            raise ValidationError("contacts", [], "at least one contact")
        for i, c in enumerate(contacts):
            if not isinstance(c, Contact):
                raise ValidationError(f"contacts[{i}]", c, "a grasp.grasping.problem.Contact")
        if self.friction_safety_factor is not None:
            k = safety_factor("friction_safety_factor", self.friction_safety_factor)
            object.__setattr__(self, "friction_safety_factor", k)
            contacts = tuple(
                c
                if c.friction_safety_factor == k
                else dataclasses.replace(
                    c,
                    friction_safety_factor=k,
                    model=dataclasses.replace(c.wrench_model, mu=c.friction / k),
                )
                for c in contacts
            )
        names = [c.name for c in contacts]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValidationError("contacts.name", sorted(dup)[0], "unique contact names")
        object.__setattr__(self, "contacts", contacts)
        object.__setattr__(self, "origin_world", check.vector("origin_world", self.origin_world, 3))
        mass = check.nonnegative("mass", self.mass, "kg")
        object.__setattr__(self, "mass", mass)
        g = check.vector("gravity", self.gravity, 3)
        object.__setattr__(self, "gravity", g)
        try:
            W = np.asarray(self.wrench, dtype=float)
        except (TypeError, ValueError):
            raise ValidationError("wrench", self.wrench, "6 numbers or a (K, 6) array") from None
        W = np.atleast_2d(W)
        if W.ndim != 2 or W.shape[1] != 6 or W.shape[0] < 1 or not np.all(np.isfinite(W)):
            raise ValidationError("wrench", np.shape(self.wrench), "finite 6 numbers or (K, 6)")
        object.__setattr__(self, "wrench", W)
        gravity_wrench = np.concatenate([mass * g, np.zeros(3)])
        object.__setattr__(self, "external_wrenches", W + gravity_wrench)
        plausibility.load(self.external_wrenches)  # loads beyond a hand's: a warning
        plausibility.reach([c.point_world for c in contacts], self.origin_world)
        if self.objective not in OBJECTIVES:
            raise UnknownNameError("objective", self.objective, OBJECTIVES)
        self._check_hand()
        if self.normal_force_budget is not None:
            object.__setattr__(
                self,
                "normal_force_budget",
                check.positive("normal_force_budget", self.normal_force_budget, "N"),
            )
        if self.objective == "max_margin":
            bounded = (
                self.normal_force_budget is not None
                or self.torque_limits is not None
                or all(c.normal_force_bounds[1] is not None for c in contacts)
            )
            if not bounded:
                raise ValidationError(
                    "objective",
                    "max_margin",
                    "a normal_force_budget, f_max on every contact, or torque limits",
                    detail="otherwise the margin is unbounded",
                )
            if not np.any(self.external_wrenches):
                raise ValidationError("wrench", W.tolist(), "a non-zero load for max_margin")

    def _check_hand(self) -> None:
        jac = [c.jacobian for c in self.contacts]
        has = [j is not None for j in jac]
        if any(has) and not all(has):
            missing = [c.name for c, h in zip(self.contacts, has, strict=True) if not h][0]
            raise ValidationError(
                f"contacts[{missing!r}].jacobian", None, "a Jacobian on every contact, or on none"
            )
        if all(has):
            nv = jac[0].shape[1]
            for c in self.contacts:
                if c.jacobian.shape[1] != nv:
                    raise ValidationError(
                        f"contacts[{c.name!r}].jacobian",
                        c.jacobian.shape,
                        f"6 x {nv}, like the first contact",
                    )
        if self.torque_limits is not None:
            if not all(has):
                raise ValidationError(
                    "torque_limits",
                    self.torque_limits,
                    "no torque limits without contact Jacobians",
                )
            t = check.vector("torque_limits", self.torque_limits, jac[0].shape[1])
            if np.any(t <= 0.0):
                raise ValidationError("torque_limits", t.tolist(), "limits > 0 N·m")
            object.__setattr__(self, "torque_limits", t)
        if self.joint_torque_offset is not None:
            if not all(has):
                raise ValidationError(
                    "joint_torque_offset",
                    self.joint_torque_offset,
                    "no joint torque offset without contact Jacobians",
                )
            t0 = check.vector("joint_torque_offset", self.joint_torque_offset, jac[0].shape[1])
            object.__setattr__(self, "joint_torque_offset", t0)
        if self.objective == "min_joint_effort" and not all(has):
            raise ValidationError("objective", self.objective, "contact Jacobians (hand data)")

    # --- derived quantities -------------------------------------------------------------

    @property
    def n_contacts(self) -> int:
        """Number of contacts."""
        return len(self.contacts)

    @property
    def n_cases(self) -> int:
        """Number of load cases K."""
        return int(self.external_wrenches.shape[0])

    @property
    def has_hand(self) -> bool:
        """Whether the contacts carry Jacobians."""
        return self.contacts[0].jacobian is not None

    @property
    def n_joints(self) -> int:
        """nv, the number of joints (0 without hand data)."""
        return int(self.contacts[0].jacobian.shape[1]) if self.has_hand else 0

    @property
    def torque_offset(self) -> NDArray[np.float64] | None:
        """``τ_0`` [N·m] (nv,): :attr:`joint_torque_offset` (zeros if not given), or None.

        None without hand data.
        """
        if not self.has_hand:
            return None
        if self.joint_torque_offset is None:
            return np.zeros(self.n_joints)
        return self.joint_torque_offset

    @property
    def torque_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """``(τ_lo, τ_hi)`` [N·m] on the contacts' part ``Σ_i J_iᵀ λ_i`` of every load case.

        ``τ_lo = −τ_max − τ_0`` and ``τ_hi = τ_max − τ_0``, so that the whole torque obeys
        ``|Σ_i J_iᵀ λ_i + τ_0| ≤ τ_max`` (theory §6); None without torque limits.
        """
        if self.torque_limits is None:
            return None
        t0 = self.torque_offset
        return -self.torque_limits - t0, self.torque_limits - t0

    @property
    def convex(self) -> bool:
        """Whether every contact model is convex (then one conic program is exact)."""
        return all(c.wrench_model.convex for c in self.contacts)

    @property
    def models(self) -> tuple[ContactModel, ...]:
        """The contact models, in contact order."""
        return tuple([c.wrench_model for c in self.contacts])

    def contact_map(self, i: int) -> NDArray[np.float64]:
        """6×6 ``G_i``: local wrench of contact i to the object wrench about o (theory §6)."""
        c = self.contacts[i]
        return contact_wrench_map(c.point_world, c.frame_world, self.origin_world)

    @functools.cached_property
    def length_scale(self) -> float:
        """``r = max_i ‖p_i - o‖`` [m] (≥ 1 mm): turns moment residuals into newtons.

        Computed once per problem (the problem is frozen; every exact check reads it).
        """
        r = max(float(np.linalg.norm(c.point_world - self.origin_world)) for c in self.contacts)
        return max(r, 1e-3)

    def world_wrench(self, i: int, wrench_local: ArrayLike) -> NDArray[np.float64]:
        """Contact i's wrench in world axes about its contact point, ``[R f; R m]``."""
        R = self.contacts[i].frame_world
        w = np.asarray(wrench_local, dtype=float).reshape(6)
        return np.concatenate([R @ w[:3], R @ w[3:]])

    def joint_torques(self, wrenches_local: ArrayLike) -> NDArray[np.float64] | None:
        """``τ = Σ_i J_iᵀ λ_i^world`` [N·m] for one load case ((k, 6) local wrenches)."""
        if not self.has_hand:
            return None
        W = np.asarray(wrenches_local, dtype=float).reshape(self.n_contacts, 6)
        tau = np.zeros(self.n_joints)
        for i, c in enumerate(self.contacts):
            tau += c.jacobian.T @ self.world_wrench(i, W[i])
        return tau

    def equilibrium_residual(
        self, wrenches_local: ArrayLike, case: int = 0, scale: float = 1.0
    ) -> NDArray[np.float64]:
        """``Σ_i G_i λ_i + s w_case`` [N, N·m] (6,), zero at equilibrium."""
        W = np.asarray(wrenches_local, dtype=float).reshape(self.n_contacts, 6)
        out = scale * self.external_wrenches[case].copy()
        for i in range(self.n_contacts):
            out += self.contact_map(i) @ W[i]
        return out

    def describe(self) -> str:
        """A short human summary."""
        kinds = ", ".join(f"{c.name}: {c.wrench_model.describe()}" for c in self.contacts)
        return (
            f"GraspProblem {self.name!r}: {self.n_contacts} contacts ({kinds}); "
            f"{self.n_cases} load case(s); objective {self.objective}"
        )


def _friction_scaled(name: str, values: Any, k: float) -> dict[str, float]:
    """The friction-like parameters of kind ``name`` (from a mapping or a model) over k."""
    if k == 1.0 or name not in contact_kinds():
        return {}
    out = {}
    for p in contact_kind(name).parameters:
        if not p.friction_scaled:
            continue
        v = values.get(p.key) if isinstance(values, Mapping) else getattr(values, p.key)
        if v is not None:
            out[p.key] = v / k
    return out


def pinch(
    width: float,
    *,
    friction: float = 1.0,
    model: str = "point",
    fingertip: Hemisphere | Hemicylinder | None = None,
    patch_force: float | None = None,
    parameters: Mapping[str, float] | None = None,
    mass: float = 0.0,
    wrench: ArrayLike = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    objective: str = "min_normal_force",
    **kwargs: Any,
) -> GraspProblem:
    """Two opposing contacts at ``x = ±width/2`` squeezing along x (a sample problem).

    Gravity is along -z; the contacts' y axes are world z (a hemicylinder's axis vertical).
    """
    h = check.positive("width", width, "m") / 2.0
    contacts = []
    for name, sign in (("left", 1.0), ("right", -1.0)):
        normal = np.array([sign, 0.0, 0.0])
        contacts.append(
            Contact(
                name,
                [-sign * h, 0.0, 0.0],
                contact_frame(normal, [0.0, 0.0, 1.0]),
                friction=friction,
                model=model,
                fingertip=fingertip,
                patch_force=patch_force,
                parameters=parameters,
            )
        )
    if not math.isfinite(mass):
        raise ValidationError("mass", mass, "a finite mass")
    return GraspProblem(contacts, mass=mass, wrench=wrench, objective=objective, **kwargs)
