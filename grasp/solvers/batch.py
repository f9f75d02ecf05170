"""Many candidate grasps in one call, reusing the program's structure (theory §7).

A planner evaluates hundreds of candidate grasps that differ in where the contacts are and
what load they carry, not in what the contacts are. For those, the conic program of
:mod:`grasp.solvers.conic` has the same sparsity pattern, and only a few of its numbers
change: the grasp-map entries of the equilibrium rows (and their right-hand side, the load).
This module keeps one :class:`~grasp.solvers.clarabel.ClarabelProgram` per structure
and loads each grasp with its value-only ``update`` (the same code as one-by-one solves).

- :func:`solve_batch`: a list of :class:`GraspProblem` s → one :class:`Solution` each, the
  same answers as :func:`grasp.solvers.solve` one by one (checked against the exact models
  by the same code). Convex problems take the fast path above (or one cvxpy DPP model per
  structure with ``method="cvxpy"``); variable patches are solved by the sequential method
  with one :class:`~grasp.solvers.sequential.ProgramCache` per chunk.
- :func:`solve_contact_sets`: a template problem and arrays of contact points, frames and
  loads → a :class:`BatchResult` of arrays, without building a problem per grasp (the
  fastest path: no per-grasp validation or Solution objects; every result is still checked
  against the exact contact models).
- :func:`~grasp.grasping.build.problems_from_hand` (re-exported here): hand configurations
  → problems (contact kinematics), for :func:`solve_batch`.

Everything is a pure function of its arguments (no module state): programs are made per
call and per chunk, so the functions are safe to call from several threads. With an
``executor`` (``concurrent.futures``), chunks run in parallel; Clarabel holds the GIL while
it solves (measured: two threads gave 1.17× on two cores), so use a ``ProcessPoolExecutor``
for parallel speed-up and a ``ThreadPoolExecutor`` only to overlap with other work.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import plausibility
from grasp.errors import SolverError, UnknownNameError, ValidationError
from grasp.geometry import FRAME_TOLERANCE
from grasp.grasping.build import problems_from_hand  # noqa: F401 (re-exported)
from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic
from grasp.solvers.array_chunks import chunk_slices, run_chunks
from grasp.solvers.clarabel import (
    ClarabelProgram,
    convex_specs,
)
from grasp.solvers.fallback import settle
from grasp.solvers.registry import METHODS, resolve, solver
from grasp.solvers.scaling import WELL_SCALED, needs_rescaling
from grasp.solvers.sequential import ProgramCache
from grasp.solvers.solution import CHECK_TOL, Solution

# --- list of problems -----------------------------------------------------------------------


def _cvxpy_reuse(models: list[Any], problem: GraspProblem) -> Any:
    """A cvxpy DPP model of the problem's structure, loaded with it (reused if one exists)."""
    from grasp.solvers.cvxpy_model import CvxpyModel

    for model in models:
        try:
            model.update(problem)
        except SolverError:  # another structure
            continue
        return model
    model = CvxpyModel(problem)
    models.append(model)
    return model


def _fast_program(programs: list[ClarabelProgram], problem: GraspProblem, settings) -> Any:
    """A Clarabel program loaded with ``problem``.

    One of ``programs`` of its structure (value-only update), or a new one added to the list.
    """
    key = conic.structure_key(problem, convex_specs(problem))
    for prog in programs:
        if prog.structure.key == key:
            prog.update(problem)
            return prog
    prog = ClarabelProgram(problem, settings=settings)
    programs.append(prog)
    return prog


def _solve_chunk(
    problems: Sequence[GraspProblem],
    method: str,
    check_tol: float,
    settings: dict[str, Any] | None,
) -> list[Solution]:
    """Solve a chunk in order, one program per structure (module-level: picklable)."""
    fast: list[ClarabelProgram] = []
    models: list[Any] = []
    cache = ProgramCache()
    out = []
    for p in problems:
        m = resolve(method, p)
        if needs_rescaling(p):  # solved in other force units, as solve does
            from grasp.solvers import solve

            opts = {"settings": settings} if settings and m in ("clarabel", "sequential") else {}
            out.append(solve(p, method, check_tol=check_tol, **opts))
            continue
        elif m == "clarabel" and p.convex:
            t0 = time.perf_counter()
            prog = _fast_program(fast, p, settings)
            load = time.perf_counter() - t0
            raw = prog.solve()
            sol = prog.to_solution(raw, check_tol=check_tol)
            sol.extras["batch"] = True
            out.append(dataclasses.replace(sol, build_time=load))
        elif m == "cvxpy" and p.convex:
            out.append(_cvxpy_reuse(models, p).solve(check_tol=check_tol))
        elif m == "sequential":
            out.append(solver(m)(p, check_tol=check_tol, settings=settings, cache=cache))
        else:
            opts = {"settings": settings} if settings and m == "clarabel" else {}
            out.append(solver(m)(p, check_tol=check_tol, **opts))
        # the status rules of solve (fallback.settle): the same answers as one by one
        out[-1] = settle(p, out[-1], check_tol, rescue=method == "auto")
    return out


def solve_batch(
    problems: Iterable[GraspProblem],
    method: str = "auto",
    *,
    executor: Executor | None = None,
    chunk_size: int | None = None,
    check_tol: float = CHECK_TOL,
    settings: dict[str, Any] | None = None,
) -> list[Solution]:
    """Solve many problems; one :class:`Solution` each, in order (module docstring).

    Args:
        problems: Grasp problems. Those of one structure (same models, bounds, budget,
            objective, number of load cases) share one prebuilt program per chunk.
        method: As :func:`grasp.solvers.solve`; ``"auto"``: the fast Clarabel path for convex
            problems, sequential otherwise.
        executor: Optional ``concurrent.futures.Executor``; chunks are submitted to it.
        chunk_size: Problems per chunk (default: all in one chunk without an executor, else
            two chunks per worker).
        check_tol: Tolerance [N, N·m] of the exact check of an optimal result.
        settings: Clarabel settings.

    Returns:
        One :class:`Solution` per problem, the same answers as solving them one by one.
    """
    if method not in METHODS:
        raise UnknownNameError("solver method", method, METHODS)
    items = list(problems)
    for i, p in enumerate(items):
        if not isinstance(p, GraspProblem):
            raise ValidationError(f"problems[{i}]", type(p).__name__, "a GraspProblem")
    if not items:
        return []
    pieces = [items[s] for s in chunk_slices(len(items), executor, chunk_size)]
    results = run_chunks(_solve_chunk, pieces, executor, method, check_tol, settings)
    out = [sol for part in results for sol in part]
    plausibility.batch_solutions("solve_batch", out)  # one warning, naming the rows
    return out


# --- arrays of contact sets -----------------------------------------------------------------


@dataclass(frozen=True)
class BatchResult:
    """Results of :func:`solve_contact_sets`, as arrays over the n grasps.

    Attributes:
        status: (n,) each row's status, with the meaning it has for
            :func:`grasp.solvers.solve` (docs/reliability.md): ``"optimal"`` (verified and
            certified), ``"feasible"`` (verified, not certified: variable patches only, where
            the sequential method stopped before its stopping test), ``"infeasible"``
            (certified by an outer approximation) or ``"failed"`` (no verified point, not
            proven infeasible).
        objective: (n,) objective value of a verified point (``"optimal"`` or
            ``"feasible"``; NaN otherwise), units of the objective.
        wrenches_local: (n, K, k, 6) contact wrenches [N, N·m] of a verified point (zeros
            for ``"infeasible"`` and ``"failed"`` rows).
        scale: (n,) margin s (``max_margin``; 1 otherwise).
        residual: (n,) worst exact residual [N]: equilibrium (moments over the length
            scale), contact-model violation, bounds, budget (NaN without a verified point).
        iterations: (n,) interior-point iterations.
        solve_time: (n,) seconds in ``DefaultSolver.solve`` (wall clock).
        clarabel_solve_time: (n,) Clarabel's own reported ``solve_time`` [s].
        check_tol: Tolerance of the exact check [N].
        engine: Which path solved the batch: ``"batched"`` (the compiled core of
            :mod:`grasp.solvers.engine`), ``"clarabel"`` or ``"sequential"`` (reference).
        fallback_rows: Indices of the rows the batched core handed to the reference path.
        d_objective_d_points: (n, k, 3) ``∂J*/∂p_i`` [N/m] (``gradients=True``; NaN
            unless optimal), theory §8.
        d_objective_d_frames: (n, k, 3, 3) ``∂J*/∂R_i`` [N] as a free matrix.
        d_objective_d_wrenches: (n, K, 6) ``∂J*/∂w_k`` (the equilibrium multipliers ν).
        degenerate: (n,) the optimum is degenerate (a released contact, a limit active
            with a zero multiplier, or a non-unique multiplier): the gradient is one-sided
            there; True where not optimal.
    """

    status: NDArray[np.str_]
    objective: NDArray[np.float64]
    wrenches_local: NDArray[np.float64]
    scale: NDArray[np.float64]
    residual: NDArray[np.float64]
    iterations: NDArray[np.int64]
    solve_time: NDArray[np.float64]
    clarabel_solve_time: NDArray[np.float64]
    check_tol: float
    engine: str = "clarabel"
    fallback_rows: NDArray[np.int64] | None = None
    d_objective_d_points: NDArray[np.float64] | None = None
    d_objective_d_frames: NDArray[np.float64] | None = None
    d_objective_d_wrenches: NDArray[np.float64] | None = None
    degenerate: NDArray[np.bool_] | None = None

    @property
    def found(self) -> NDArray[np.bool_]:
        """(n,) whether each grasp was solved, verified and certified (``"optimal"``)."""
        return self.status == "optimal"

    @property
    def has_point(self) -> NDArray[np.bool_]:
        """(n,) whether each grasp has a verified point (``"optimal"`` or ``"feasible"``)."""
        return np.isin(self.status, ("optimal", "feasible"))

    def __len__(self) -> int:
        return int(self.status.shape[0])


def _check_frames(R: NDArray[np.float64]) -> None:
    """Raise unless every frame of ``R`` (n, k, 3, 3) is a rotation (``RᵀR = I``, det +1).

    A frame with tangent axes of length 2 would scale the friction cone (issue 16), so
    frames are checked here as :class:`~grasp.grasping.problem.Contact` checks its own.
    """
    if R.size == 0:
        return
    err = np.abs(np.einsum("nkab,nkac->nkbc", R, R) - np.eye(3)).max(axis=(2, 3))
    det = np.linalg.det(R)
    bad = (err > FRAME_TOLERANCE) | (det < 0.0)
    if np.any(bad):
        g, i = (int(v) for v in np.argwhere(bad)[0])
        raise ValidationError(
            f"frames_world[{g}, {i}]",
            R[g, i].tolist(),
            "a right-handed rotation (orthonormal columns x, y, z, det = +1)",
            detail=f"max |RᵀR - I| = {err[g, i]:.3g}, det = {det[g, i]:.6g}",
        )


def solve_contact_sets(
    template: GraspProblem,
    points_world: ArrayLike,
    frames_world: ArrayLike,
    wrenches: ArrayLike | None = None,
    *,
    executor: Executor | None = None,
    chunk_size: int | None = None,
    check_tol: float = CHECK_TOL,
    settings: dict[str, Any] | None = None,
    gradients: bool = False,
    engine: str = "auto",
    rescue: bool = True,
) -> BatchResult:
    """Solve n grasps given as arrays, on the structure of ``template`` (module docstring).

    Args:
        template: A problem without hand data: its contact models, friction, bounds,
            budget, objective and origin are used for every grasp. Templates with
            power-law or hemicylinder patches need ``min_normal_force``.
        points_world: (n, k, 3) contact points [m], world.
        frames_world: (n, k, 3, 3) contact frames (columns x, y, z; z the inward normal),
            right-handed and orthonormal within
            :data:`grasp.geometry.FRAME_TOLERANCE` (as a :class:`Contact`'s);
            others raise :class:`~grasp.errors.ValidationError` naming the first bad one.
        wrenches: (n, 6) or (n, K, 6) total external wrenches [N, N·m] (world, about the
            origin, gravity included); default: the template's, for every grasp.
        executor: Optional executor for parallel chunks.
        chunk_size: Grasps per chunk (default: two chunks per worker).
        check_tol: Tolerance [N] of the exact check.
        settings: Clarabel settings.
        gradients: Also return ``∂J*/∂p``, ``∂J*/∂R``, ``∂J*/∂w`` and ``degenerate``
            (:mod:`grasp.solvers.engine.gradients`; ``min_normal_force`` templates).
        engine: ``"auto"`` (the compiled batched core where it applies, else the
            reference path), ``"batched"`` (require it) or ``"clarabel"`` (reference:
            one Clarabel program per grasp, or the sequential method for variable
            patches). See :mod:`grasp.solvers.engine`.
        rescue: Variable patches: the one-by-one solves of the rows the compiled core does
            not certify (or of every row, off the core) use ``solve``'s IPOPT fallbacks
            before ``"failed"``; False leaves them out (``method="sequential"``), for
            callers to whom a ``"failed"`` row is cheaper than a rescue (the synthesis'
            trial steps).
    """
    if not isinstance(template, GraspProblem):
        raise ValidationError("template", type(template).__name__, "a GraspProblem")
    if template.has_hand or template.objective == "min_joint_effort":
        raise ValidationError(
            "template",
            template.name or template.describe(),
            "a problem without hand data (point, fixed-patch, power-law or hemicylinder contacts)",
        )
    k, K = template.n_contacts, template.n_cases
    P = np.asarray(points_world, dtype=float)
    if P.ndim != 3 or P.shape[1:] != (k, 3) or not np.all(np.isfinite(P)):
        raise ValidationError("points_world", P.shape, f"finite (n, {k}, 3) contact points")
    n = P.shape[0]
    R = np.asarray(frames_world, dtype=float)
    if R.shape != (n, k, 3, 3) or not np.all(np.isfinite(R)):
        raise ValidationError("frames_world", R.shape, f"finite ({n}, {k}, 3, 3) frames")
    _check_frames(R)
    if wrenches is None:
        Wx = np.broadcast_to(template.external_wrenches, (n, K, 6)).copy()
    else:
        Wx = np.asarray(wrenches, dtype=float)
        if Wx.shape == (n, 6):
            Wx = Wx[:, None, :]
        if Wx.shape != (n, K, 6) or not np.all(np.isfinite(Wx)):
            raise ValidationError("wrenches", Wx.shape, f"finite ({n}, 6) or ({n}, {K}, 6)")
    if template.objective == "max_margin" and np.any(~np.any(Wx, axis=2)):
        raise ValidationError("wrenches", "a zero load", "non-zero loads for max_margin")
    if n == 0:
        empty = np.zeros(0)
        return BatchResult(
            np.zeros(0, dtype=str),
            empty,
            np.zeros((0, K, k, 6)),
            empty,
            empty,
            np.zeros(0, dtype=np.int64),
            empty,
            empty,
            check_tol,
        )
    from grasp.solvers.engine import solve_sets

    cat = solve_sets(
        template,
        P,
        R,
        Wx,
        executor=executor,
        chunk_size=chunk_size,
        check_tol=check_tol,
        settings=settings,
        gradients_=gradients,
        engine=engine,
        rescue=rescue,
    )
    cat["status"] = cat["status"].astype("<U10")  # room for every status
    if template.convex:  # (variable patches: the sequential path is solve's own already)
        _resolve_badly_scaled(cat, template, P, R, Wx, check_tol, settings)
    solved = np.flatnonzero(np.isin(cat["status"], ("optimal", "feasible")))
    plausibility.batch("solve_contact_sets", template.contacts, cat["wrenches_local"], solved)
    return BatchResult(check_tol=check_tol, **cat)


def _resolve_badly_scaled(cat, template, P, R, Wx, check_tol, settings) -> None:
    """Solve again, one by one, the grasps whose loads are far from 1 N, and failed rows.

    :func:`grasp.solvers.solve` solves the first in other force units
    (:mod:`grasp.solvers.scaling`) and tries its fallbacks on the second
    (:mod:`grasp.solvers.fallback`); so that both paths give the same status, such grasps
    are replaced by its answers (rare in practice: loads below 0.1 N or above 1e4 N, and
    Clarabel breakdowns).
    """
    from grasp.solvers import solve

    o = template.origin_world
    Ls = np.maximum(np.sqrt(np.max(np.sum((P - o[None, None, :]) ** 2, axis=2), axis=1)), 1e-3)
    f = np.sqrt((Wx[..., :3] ** 2).sum(axis=2)).max(axis=1)
    m = np.sqrt((Wx[..., 3:] ** 2).sum(axis=2)).max(axis=1) / Ls
    s = np.maximum(f, m)
    lo, hi = WELL_SCALED
    redo = ((s > 0.0) & ((s < lo) | (s > hi))) | (cat["status"] == "failed")
    for g in np.flatnonzero(redo).tolist():
        contacts = [
            dataclasses.replace(c, model=c.wrench_model, point_world=P[g, i], frame_world=R[g, i])
            for i, c in enumerate(template.contacts)
        ]
        p = dataclasses.replace(template, contacts=contacts, mass=0.0, wrench=Wx[g])
        sol = solve(p, check_tol=check_tol, settings=settings)  # with its fallbacks
        cat["status"][g] = sol.status
        has = sol.has_point  # optimal or feasible: a verified point and its objective
        cat["wrenches_local"][g] = sol.wrenches_local if has else 0.0
        cat["scale"][g] = sol.scale if has else 1.0
        cat["objective"][g] = sol.objective if has else np.nan
        res = sol.verify(check_tol)
        cat["residual"][g] = max(res.equilibrium, res.contact) if has else np.nan
        cat["iterations"][g] = sol.iterations
        cat["solve_time"][g] = sol.solve_time
        cat["clarabel_solve_time"][g] = sol.extras.get("clarabel_solve_time", sol.solve_time)
        for key in ("d_objective_d_points", "d_objective_d_frames", "d_objective_d_wrenches"):
            if key in cat:  # not recomputed for these rows
                cat[key][g] = np.nan
        if "degenerate" in cat:
            cat["degenerate"][g] = True
