"""What a synthesis returns: a ranked :class:`GraspSet` of :class:`SynthesizedGrasp`."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from grasp._tomlfile import tomllib
from grasp.geometry import rpy_to_matrix
from grasp.grasping.problem import GraspProblem
from grasp.solvers.solution import Solution

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Optimality:
    """How the grasp was checked to be a local optimum of the soft-contact objective.

    Attributes:
        projected_gradient: ``‖P ∇_u J‖ / J`` [1 per scaled unit: rad, or the object's
            bounding radius for the base position] at the end of the search: the objective's
            gradient projected on the tangent space of the active constraints (gaps,
            clearances, pads, joint limits).
        perturbation_decrease: Largest relative decrease ``(J − J') / J`` over the feasible
            perturbations tried (``≤ 0``: none lowered J).
        perturbations: How many feasible perturbations were solved.
        size: Their size (scaled units).
        local_optimum: ``perturbation_decrease ≤`` :data:`grasp.synthesis.LOCAL_TOL`.
    """

    projected_gradient: float
    perturbation_decrease: float
    perturbations: int
    size: float
    local_optimum: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "projected_gradient": self.projected_gradient,
            "perturbation_decrease": self.perturbation_decrease,
            "perturbations": self.perturbations,
            "size": self.size,
            "local_optimum": self.local_optimum,
        }


@dataclass(frozen=True)
class SynthesizedGrasp:
    """One grasp of a synthesis.

    Attributes:
        rank: 0 for the best.
        fingers: Contacting fingers, in contact order.
        base_position: Hand base position [m], world.
        base_rpy: Hand base orientation (roll, pitch, yaw) [rad], world.
        q: Joint configuration [rad or m], Pinocchio order.
        points: (k, 3) contact points [m], world.
        frames: (k, 3, 3) contact frames (columns x, y, z; z the inward normal), world.
        solution: The exact, verified :class:`~grasp.solvers.Solution` of :meth:`to_problem`
            by :func:`grasp.solve` (torque limits and the links' weight included).
        link_clearance: Least signed distance [m] of a link (or free tip) to the object.
        self_clearance: Least signed distance [m] between the hand's own pieces.
        clearances: Link name → least signed distance to the object [m].
        optimality: The local-optimality check (:class:`Optimality`).
        start: Index of the start it came from; ``start_class`` that start's class.
        iterations: Accepted steps of the search.
        objective_search: The search's last objective (no torque limits) [N].
        tables: The problem tables (:meth:`to_toml` writes them).
        object_transform: 4×4 object → world (for :attr:`base_in_object`).
    """

    rank: int
    fingers: tuple[str, ...]
    base_position: FloatArray
    base_rpy: FloatArray
    q: FloatArray
    points: FloatArray
    frames: FloatArray
    solution: Solution
    link_clearance: float
    self_clearance: float
    clearances: dict[str, float]
    optimality: Optimality
    start: int
    start_class: str
    iterations: int
    objective_search: float
    tables: Mapping[str, Any] = field(repr=False)
    object_transform: FloatArray = field(repr=False)

    @property
    def objective(self) -> float:
        """The verified total normal force Σ f_z [N] (sum over load cases)."""
        return float(self.solution.objective)

    @property
    def base_pose(self) -> pin.SE3:
        """Hand base → world."""
        return pin.SE3(rpy_to_matrix(self.base_rpy), self.base_position)

    @property
    def base_in_object(self) -> FloatArray:
        """4×4 hand base → object frame (the object-relative base pose)."""
        return np.linalg.inv(self.object_transform) @ self.base_pose.homogeneous

    def to_toml(self) -> str:
        """The grasp's problem file (``grasp solve`` reproduces :attr:`solution`).

        A mesh object's ``file`` is absolute here; :meth:`write` makes it relative.
        """
        from grasp.synthesis.inputs import dump_toml

        return dump_toml(self.tables, self._header())

    def _header(self) -> str:
        return (
            f"Synthesised grasp {self.rank} (start {self.start}, {self.start_class}): "
            f"sum of normal forces {self.objective:.6g} N."
        )

    def to_problem(self) -> GraspProblem:
        """The grasp's :class:`GraspProblem`, built from :meth:`to_toml`'s text."""
        from grasp.grasping.build import build_problem
        from grasp.grasping.problem_file import parse_problem

        return build_problem(parse_problem(tomllib.loads(self.to_toml())))

    def write(self, path: str | Path) -> Path:
        """Write :meth:`to_toml` to ``path``; the path.

        A mesh object's ``file`` is written relative to the folder of ``path`` (the file
        reads back from any working directory, and with the mesh when both are moved).
        """
        from grasp.synthesis.inputs import dump_toml, relative_mesh_file

        p = Path(path)
        tables = relative_mesh_file(self.tables, p.parent)
        p.write_text(dump_toml(tables, self._header()), encoding="utf-8")
        return p

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the ``grasps`` items of ``summary.json``)."""
        sol = self.solution
        return {
            "rank": self.rank,
            "fingers": list(self.fingers),
            "objective": self.objective,
            "objective_search": self.objective_search,
            "status": sol.status,
            "normal_forces": np.asarray(sol.normal_forces, dtype=float).tolist(),
            "base_position": self.base_position.tolist(),
            "base_rpy": self.base_rpy.tolist(),
            "q": self.q.tolist(),
            "points": self.points.tolist(),
            "normals": self.frames[:, :, 2].tolist(),
            # inf (nothing to check, e.g. a gripper with no link pairs) is null in JSON
            "link_clearance": _finite_or_none(self.link_clearance),
            "self_clearance": _finite_or_none(self.self_clearance),
            "optimality": self.optimality.to_dict(),
            "start": self.start,
            "start_class": self.start_class,
            "iterations": self.iterations,
        }


@dataclass(frozen=True)
class GraspSet:
    """Ranked grasps of a synthesis (best first) and what became of every start.

    Attributes:
        grasps: The distinct verified grasps, least total normal force first.
        outcomes: Start class → outcome → number of starts. Outcomes: ``"grasp"`` (kept),
            ``"duplicate"`` (within the distance of a better one), and the reasons of
            :data:`grasp.synthesis.search.REASONS`.
        starts: Number of starts.
        seconds: Wall time [s].
        evaluations: Kinematic evaluations; ``batch_calls`` batched solves.
        least_violated: For an empty set whose starts were infeasible under the loads: the
            load case index that failed on fewest of them, with the count (else None).
    """

    grasps: tuple[SynthesizedGrasp, ...]
    outcomes: dict[str, dict[str, int]]
    starts: int
    seconds: float
    evaluations: int = 0
    batch_calls: int = 0
    least_violated: dict[str, int] | None = None

    def __len__(self) -> int:
        return len(self.grasps)

    def __iter__(self) -> Iterator[SynthesizedGrasp]:
        return iter(self.grasps)

    def __getitem__(self, i: int) -> SynthesizedGrasp:
        return self.grasps[i]

    @property
    def found(self) -> bool:
        """Whether there is at least one grasp."""
        return bool(self.grasps)

    @property
    def best(self) -> SynthesizedGrasp | None:
        """The best grasp, or None."""
        return self.grasps[0] if self.grasps else None

    @property
    def reasons(self) -> str:
        """One line per start class: how many starts ended how (the "no grasp" answer)."""
        lines = []
        for klass, counts in self.outcomes.items():
            parts = ", ".join(f"{n} {what}" for what, n in counts.items() if n)
            lines.append(f"{klass}: {parts}")
        if self.least_violated:
            lines.append(
                f"least-violated load case: {self.least_violated['case']} (infeasible for "
                f"{self.least_violated['starts']} of the starts that reached the object)"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``summary.json`` without the run's file names)."""
        return {
            "found": self.found,
            "grasps": [g.to_dict() for g in self.grasps],
            "outcomes": self.outcomes,
            "starts": self.starts,
            "seconds": self.seconds,
            "evaluations": self.evaluations,
            "batch_calls": self.batch_calls,
            "least_violated": self.least_violated,
        }


def _finite_or_none(x: float) -> float | None:
    """``x``, or None where it is not finite (JSON has no inf)."""
    return float(x) if np.isfinite(x) else None
