"""Design tasks: an object held against one external wrench, by explicit contacts or a hand.

Explicit contacts are given as world points, inward normals and, for hemicylinders, axes;
every contact uses the design's fingertip, and the task asks for the grip that balances the
external wrench (gravity on the object plus an extra wrench). The contact frames follow
theory §1: ``z`` the inward normal, ``y`` the cylinder axis, and ``x = y × z``.

A hand task (:class:`HandTask`) names a registered hand and its fingers instead: the
contacts then depend on the design (the fingertip is mounted on each finger and placed on
the object), so they are computed per design by :meth:`HandTask.build`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from grasp.errors import ValidationError
from grasp.geometry import contact_frame
from grasp.grasping.problem import GraspProblem
from grasp.grasping.problem_file import ProblemSpec, parse_problem

if TYPE_CHECKING:
    from grasp.design.space import Design


@dataclass(frozen=True)
class HandTask:
    """The hand of a hand-based task, kept as its problem-file tables (hashable JSON).

    Attributes:
        tables: Canonical JSON of the ``object``, ``load``, ``hand`` (and ``problem``)
            tables in the problem-file format (docs/formats.md).
        case: Load case of the problem this task is.
        fingers: The hand's fingers in contact, in contact order.
        synthesis: JSON of the ``synthesize`` options (``starts``, ``max_iter``, ``seed``)
            when the task chooses the grasp per design with :func:`grasp.synthesize`
            (docs/design.md), else None (``place_fingertips`` from the pre-shape).
    """

    tables: str
    case: int
    fingers: tuple[str, ...]
    synthesis: str | None = None

    def spec(self) -> ProblemSpec:
        """The problem file these tables describe."""
        return parse_problem(json.loads(self.tables), fingertip_required=False)

    def build(self, design: Design, normal_force_bounds: tuple[float, float]) -> GraspProblem:
        """The hand's grip problem with ``design``'s fingertip on every finger in contact.

        :func:`grasp.grasping.build.build_problem` mounts the fingertip
        (:func:`grasp.hands.hand.mount`), places the fingertips on the object unless the
        tables give ``q`` (:func:`grasp.hands.placement.place_fingertips`), takes contacts
        and Jacobians from :func:`grasp.hands.kinematics.contact_kinematics` and the joint
        torque limits from the registry (or ``hand.torque_limit``).

        Raises:
            KinematicsError: the fingertips cannot be put on the object.
        """
        from grasp.grasping.build import build_problem

        spec = self.spec() if self.synthesis is None else self._synthesized(design)
        tip = replace(
            spec.fingertip,
            shape=design.shape,
            radius=design.radius,
            length=design.length,
            material=design.material,
            friction=design.friction,
            pressure=design.pressure,
            model="power_law",
            patch_force=None,
            min_force=normal_force_bounds[0],
            max_force=normal_force_bounds[1],
        )
        case = self.case if self.synthesis is None else 0  # a synthesis keeps this case only
        spec = replace(spec, fingertip=tip, wrenches=spec.wrenches[case : case + 1])
        return build_problem(spec)

    def _synthesized(self, design: Design) -> ProblemSpec:
        """The problem file of the best synthesised grasp with ``design``'s tip, this case.

        The load case is the task's external wrench (gravity on the object's mass folded
        in; the hand's links keep their weight under the problem's gravity).

        Raises:
            ValidationError: a hemicylinder ``design`` on a sphere (no straight line on its
                surface for the line contact, :func:`grasp.synthesis.inputs.check_tables`).
            KinematicsError: no start gave a grasp (the reasons per start class).
        """
        from grasp.errors import KinematicsError
        from grasp.synthesis import synthesize_tables

        spec = self.spec()
        tables = json.loads(self.tables)
        wrench = spec.external_wrenches()[self.case]
        obj = {k: v for k, v in tables["object"].items() if k != "center_of_mass"}
        obj["mass"] = 0.0  # its weight is in the wrench
        tables["object"] = obj
        tables["load"] = {
            "gravity": [float(v) for v in spec.gravity],
            "wrench": [float(v) for v in wrench],
        }
        tables["fingertip"] = {
            "shape": design.shape,
            "radius": float(design.radius),
            "material": design.material,
            "friction": float(design.friction),
            "model": "power_law",
        }
        if design.shape == "hemicylinder":
            tables["fingertip"]["length"] = float(design.length)
        opts = json.loads(self.synthesis or "{}")
        gs = synthesize_tables(
            tables,
            n_grasps=1,
            starts=int(opts.get("starts", 8)),
            seed=int(opts.get("seed", 0)),
            max_iter=int(opts.get("max_iter", 60)),
        )
        if not gs.found:
            raise KinematicsError(f"synthesis found no grasp: {gs.reasons}")
        return parse_problem(dict(gs.best.tables), fingertip_required=False)


@dataclass(frozen=True)
class Task:
    """An explicit-contact grasp task (all vectors world frame, SI units).

    Attributes:
        name: Task name (unique within a study).
        points: Contact points, one (x, y, z) tuple per contact [m].
        frames: Contact frames, one 3×3 rotation per contact as nested tuples (columns x, y, z).
        origin: Object origin (centre of mass) [m]; wrenches are about it.
        external_wrench: Total external wrench on the object (gravity + extra) [N, N·m].
        has_axes: Whether every contact was given a cylinder axis (a hand's tips have one).
        hand: The hand of a hand-based task (then ``points`` and ``frames`` are empty: the
            contacts depend on the design), or None.
    """

    name: str
    points: tuple[tuple[float, float, float], ...]
    frames: tuple[tuple[tuple[float, ...], ...], ...]
    origin: tuple[float, float, float]
    external_wrench: tuple[float, ...]
    has_axes: bool = True
    hand: HandTask | None = None

    @property
    def n_contacts(self) -> int:
        """Number of contacts."""
        return len(self.hand.fingers) if self.hand is not None else len(self.points)

    @property
    def key(self) -> str:
        """Name plus a hash of the geometry and load (a changed task gets a new key)."""
        parts: list[Any] = [self.points, self.frames, self.origin, self.external_wrench]
        if self.hand is not None:
            parts += [self.hand.tables, self.hand.case]
            if self.hand.synthesis is not None:  # only then: older keys stay as they were
                parts.append(self.hand.synthesis)
        blob = json.dumps(parts, default=float)
        return f"{self.name}#{hashlib.sha1(blob.encode()).hexdigest()[:12]}"


def _tuple3(a: ArrayLike) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in np.asarray(a, dtype=float).reshape(3))
    return (x, y, z)


def make_task(
    name: str,
    points: ArrayLike,
    normals: ArrayLike,
    external_wrench: ArrayLike,
    origin: ArrayLike = (0.0, 0.0, 0.0),
    axes: ArrayLike | None = None,
) -> Task:
    """Build a task from arrays (world frame).

    Args:
        name: Task name.
        points: (k, 3) contact points [m].
        normals: (k, 3) inward unit normals.
        external_wrench: (6,) total external wrench on the object about ``origin`` [N, N·m].
        origin: Object origin [m].
        axes: (k, 3) cylinder axes, or None (each contact then gets an arbitrary tangent).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    N = np.asarray(normals, dtype=float).reshape(-1, 3)
    if P.shape != N.shape or P.shape[0] < 1:
        raise ValidationError("normals", N.shape, f"one normal per point, shape {P.shape}")
    A = None if axes is None else np.asarray(axes, dtype=float).reshape(-1, 3)
    frames = tuple(
        tuple(tuple(float(v) for v in row) for row in contact_frame(n, None if A is None else A[i]))
        for i, n in enumerate(N)
    )
    w = np.asarray(external_wrench, dtype=float).reshape(6)
    if not np.all(np.isfinite(w)):
        raise ValidationError("external_wrench", w.tolist(), "6 finite numbers")
    return Task(
        name=name,
        points=tuple(_tuple3(p) for p in P),
        frames=frames,
        origin=_tuple3(origin),
        external_wrench=tuple(float(v) for v in w),
        has_axes=A is not None,
    )


def _task_name(base: str, k: int, n: int) -> str:
    return base if n == 1 else f"{base}[{k}]"


def hand_tasks(
    tables: dict[str, Any], name: str | None = None, synthesis: dict[str, int] | None = None
) -> list[Task]:
    """One hand task per load case of the problem-file tables ``tables`` (with a ``hand``).

    ``tables`` holds ``object``, ``load`` and ``hand`` in the problem-file format (a
    ``fingertip`` table, if any, is replaced by each design's). Names as
    :func:`tasks_from_problem`. ``synthesis``: the ``synthesize`` options of a task that
    chooses its grasp per design (:attr:`HandTask.synthesis`), or None.

    Raises:
        UnknownNameError: a registered hand's unknown name or finger (key
            ``hand.fingers[i]``), found here rather than in every design's solve.
    """
    keep = {k: tables[k] for k in ("problem", "object", "load", "hand") if k in tables}
    blob = json.dumps(keep, sort_keys=True, default=float)
    spec = parse_problem(json.loads(blob), fingertip_required=False)
    if spec.hand is None:
        raise ValidationError("problem", spec.name, "a problem with a [hand]")
    if spec.hand.urdf is None:  # a registered hand: its name and fingers now, not per design
        from grasp.errors import UnknownNameError
        from grasp.hands import registry

        desc = registry.hand(spec.hand.name)  # an unknown hand raises, listing the known
        for i, finger in enumerate(spec.hand.fingers):
            try:
                desc.tip_frame(finger)
            except UnknownNameError as exn:
                raise exn.at(key=f"hand.fingers[{i}]") from None
    base = name or spec.name
    wrenches = spec.external_wrenches()
    return [
        Task(
            name=_task_name(base, k, len(wrenches)),
            points=(),
            frames=(),
            origin=_tuple3(spec.object.origin_world),
            external_wrench=tuple(float(v) for v in w),
            hand=HandTask(
                blob,
                k,
                tuple(spec.hand.fingers),
                None if synthesis is None else json.dumps(synthesis, sort_keys=True),
            ),
        )
        for k, w in enumerate(wrenches)
    ]


def tasks_from_problem(spec: ProblemSpec, name: str | None = None) -> list[Task]:
    """One task per load case of an explicit-contact problem (its fingertip is ignored).

    Task names are ``name`` (default: the problem's name), with ``[k]`` appended when the
    problem has several load cases.
    """
    if spec.hand is not None or not spec.contacts:
        raise ValidationError("problem", spec.name, "a problem with explicit [[contacts]]")
    base = name or spec.name
    has_axes = all(c.axis is not None for c in spec.contacts)
    axes = [c.axis for c in spec.contacts] if has_axes else None
    wrenches = spec.external_wrenches()
    out = []
    for k, w in enumerate(wrenches):
        out.append(
            make_task(
                _task_name(base, k, len(wrenches)),
                [c.point for c in spec.contacts],
                [c.normal for c in spec.contacts],
                w,
                origin=spec.object.origin_world,
                axes=axes,
            )
        )
    return out
