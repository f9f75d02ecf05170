"""The planner engine: many grasps per call for every contact model, with gradients.

:func:`grasp.solvers.batch.solve_contact_sets` hands its validated arrays to
:func:`solve_sets`, which picks the path:

- **batched** (``engine="batched"``, or ``"auto"`` where it applies): convex templates
  (point, fixed-patch and ``linear_torsion`` contacts: the kinds whose
  :attr:`~grasp.contact.kinds.ContactKind.batched` says so; ``min_normal_force``, no
  bounds or budget) go to a
  compiled primal-dual interior-point method over the whole batch
  (:mod:`grasp.solvers.engine.convex`, :mod:`grasp.solvers.engine._ipm`; needs the
  ``grasp[engine]`` extra, numba); templates with power-law patches go to the batched
  exact path (:mod:`grasp.solvers.engine.exact`: frozen-patch sweeps on the same core and
  a batched Newton polish of the exact KKT system), and templates with hemicylinder
  patches to its variant with tipping limits and the coupling rows of the patch's contact
  wrench cone (:mod:`grasp.solvers.engine.tipping`). Rows
  it does not solve, or whose answer fails the exact check, are solved again by the
  reference path below.
- **reference** (``engine="clarabel"``, and every template the batched core does not take):
  convex templates one Clarabel program per grasp with value-only updates; templates with
  power-law or hemicylinder patches one :func:`grasp.solvers.solve` (the sequential method
  with its Newton polish) per grasp, sharing a program cache.

With ``gradients=True`` the result also carries ``∂J*/∂p``, ``∂J*/∂R`` and ``∂J*/∂w``
(:mod:`grasp.solvers.engine.gradients`, theory §8) and a per-row ``degenerate`` flag.
"""

from __future__ import annotations

import dataclasses
import logging
from concurrent.futures import Executor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp.contact.kinds import find as find_kind
from grasp.errors import MissingDependencyError, SolverError, UnknownNameError, ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.solvers.engine import convex, exact, gradients, kkt, tipping
from grasp.solvers.tolerances import RELEASED_FRACTION

#: Values of ``solve_contact_sets(..., engine=...)``.
ENGINES = ("auto", "batched", "clarabel")

_log = logging.getLogger(__name__)

#: The sets of contact models whose compiled kernels this process has called (a first
#: call loads them from numba's disk cache, or compiles them after an install).
_CALLED: set[frozenset[str]] = set()

#: A first call slower than this [s] says so afterwards (it compiled the kernels).
COMPILE_NOTE_AFTER = 2.0


def _kernels_first_call(elapsed: float | None = None) -> None:
    """Log, at INFO on ``grasp.solvers.engine``, a first compiled call for some models.

    Before the call (``elapsed`` None): that the kernels load now, and how long compiling
    takes after an install; after it: the time, when it compiled (over
    :data:`COMPILE_NOTE_AFTER`).
    """
    if elapsed is None:
        _log.info(
            "first batched call for these contact models: loading the compiled kernels "
            "(after an install numba compiles them first, 10-40 s; then cached on disk)"
        )
    elif elapsed > COMPILE_NOTE_AFTER:
        _log.info("the compiled kernels were ready after %.1f s (now cached on disk)", elapsed)


__all__ = ["ENGINES", "available", "solve_sets"]


def available() -> bool:
    """Whether the compiled core can be used (numba installed)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def _threads() -> int:
    from grasp.solvers.engine.threads import available_threads

    return available_threads()


def _exact_path(template: GraspProblem) -> Any:
    """The module of the batched exact path for a non-convex template.

    :mod:`~grasp.solvers.engine.exact` where no contact has tipping limits
    (:func:`grasp.solvers.engine.kkt.power_arrays`), else (hemicylinders)
    :mod:`~grasp.solvers.engine.tipping`.
    """
    return exact if kkt.power_arrays(template.models) is not None else tipping


def _not_in_batch(template: GraspProblem) -> str:
    """The first contact whose kind declares it is not in the batched engine ("" if none).

    The declaration is the kind's (:attr:`grasp.contact.kinds.ContactKind.batched`); such a
    template goes to the reference path (one program per grasp) under ``engine="auto"``.
    """
    for c in template.contacts:
        k = find_kind(c.wrench_model.name)
        if k is not None and not k.batched:
            return f"contact {c.name!r} with model {k.name!r} (declared not in the batch)"
    return ""


def _use_engine(template: GraspProblem, engine: str) -> bool:
    """Whether the compiled core takes ``template`` (convex or batched exact path).

    The convex path serves point and fixed-patch contacts, the batched exact path
    (:mod:`grasp.solvers.engine.exact`) power-law and hemicylinder ones.

    ``engine="batched"`` insists (an unsupported template or a missing numba is an error);
    ``"auto"`` takes the core where it can; ``"clarabel"`` never does.
    """
    if engine not in ENGINES:
        raise UnknownNameError("engine", engine, ENGINES)
    if engine == "clarabel":
        return False
    if template.convex:
        why, what, scope = convex.unsupported(template), "the batched core", _SCOPE
    else:
        why = _exact_path(template).unsupported(template)
        what, scope = "the batched exact path", _SCOPE_EXACT
    why = _not_in_batch(template) or why
    if engine == "batched":
        if why:
            raise ValidationError("template", why, f"a template {what} solves", detail=scope)
        if not available():
            raise SolverError(
                "engine='batched' needs numba: pip install 'grasp[engine]' "
                "(or use engine='clarabel', the reference path)"
            )
        return True
    return not why and available()


_SCOPE_EXACT = (
    "point / fixed-patch / power-law / hemicylinder (Hertz or uniform pressure) contacts, "
    "min_normal_force, "
    "no bounds, budget or hand"
)


_SCOPE = (
    "point / fixed-patch / linear_torsion contacts (kinds declared in the batch), "
    "min_normal_force, no bounds, budget or hand data"
)


def _exact_chunk(
    piece, template: GraspProblem, check_tol: float, settings, rescue: bool = True
) -> dict[str, NDArray]:
    """Reference path for variable patches: one checked :func:`solve` per grasp.

    ``rescue`` False: ``method="sequential"`` (what ``"auto"`` runs for these models)
    without ``solve``'s IPOPT fallbacks, so a grasp it fails stays ``"failed"``.
    """
    from grasp.solvers import solve

    points, frames, loads = piece
    n, k = points.shape[:2]
    K = template.n_cases
    status = np.empty(n, dtype=object)
    W = np.zeros((n, K, k, 6))
    obj = np.full(n, np.nan)
    res = np.full(n, np.nan)
    iters = np.zeros(n, dtype=np.int64)
    times = np.zeros(n)
    for g in range(n):
        contacts = [
            dataclasses.replace(c, model=c.wrench_model, point_world=p, frame_world=R)
            for c, p, R in zip(template.contacts, points[g], frames[g], strict=True)
        ]
        p = dataclasses.replace(
            template, contacts=contacts, wrench=loads[g], mass=0.0, name=template.name
        )
        # no shared ProgramCache: a cached program can end a hard grasp elsewhere than a
        # fresh solve does, and the statuses must be those of one-by-one solve()
        # "auto" (the sequential method for these models) with solve's own fallbacks
        sol = solve(p, "auto" if rescue else "sequential", check_tol=check_tol, settings=settings)
        status[g] = sol.status
        iters[g] = sol.iterations
        times[g] = sol.solve_time
        if sol.has_point:  # optimal or feasible: a verified point and its objective
            W[g] = sol.wrenches_local
            obj[g] = sol.objective
            r = sol.verify(check_tol)
            res[g] = max(r.equilibrium, r.contact, r.torque)
    return {
        "status": status.astype(str),
        "objective": obj,
        "wrenches_local": W,
        "scale": np.ones(n),
        "residual": res,
        "iterations": iters,
        "solve_time": times,
        "clarabel_solve_time": times.copy(),
    }


def _batched(
    template: GraspProblem,
    P: NDArray,
    R: NDArray,
    Wx: NDArray,
    check_tol: float,
    settings: dict[str, Any] | None,
    G: NDArray | None = None,
    rescue: bool = True,
) -> tuple[dict[str, NDArray], NDArray, NDArray, NDArray]:
    """The compiled core (convex, or sweeps + polish), then the reference on the rest.

    ``G`` (n, k, 6, 6): the grasp maps, if the caller has them already; ``rescue``:
    :func:`_exact_chunk`'s.
    """
    import time

    from grasp.solvers import array_chunks, conic
    from grasp.solvers.solution import force_scales_many, residuals_many

    n = P.shape[0]
    o = template.origin_world
    if G is None:
        G = conic.grasp_maps(P, R, o)
    Ls = np.maximum(np.sqrt(np.max(np.sum((P - o) ** 2, axis=2), axis=1)), 1e-3)
    kinds = frozenset(m.name for m in template.models)
    first = kinds not in _CALLED
    _CALLED.add(kinds)
    if first:
        _kernels_first_call()
    t0 = time.perf_counter()
    solver = convex.solve_rows if template.convex else _exact_path(template).solve_rows
    rows = solver(template, G, Ls, Wx, threads=_threads())
    elapsed = time.perf_counter() - t0
    if first:
        _kernels_first_call(elapsed)
    W = rows["wrenches"]
    res = residuals_many(template, W, np.ones(n), G, Ls, Wx)
    # the reference path's rule: the tolerance relative to each grasp's force scale
    ok = rows["solved"] & (res <= check_tol * force_scales_many(W, np.ones(n), Ls, Wx))
    W[~ok] = 0.0
    obj = np.where(ok, W[..., 2].sum(axis=(1, 2)), np.nan)
    out = {
        "status": np.where(ok, "optimal", "failed").astype("<U10"),
        "objective": obj,
        "wrenches_local": W,
        "scale": np.ones(n),
        "residual": np.where(ok, res, np.nan),
        "iterations": rows["iterations"],
        "solve_time": np.full(n, elapsed / max(n, 1)),
        "clarabel_solve_time": np.zeros(n),
    }
    nu = np.where(ok[:, None, None], rows["nu"], np.nan)
    degenerate = rows["degenerate"] | ~ok
    redo = np.flatnonzero(~ok)
    if redo.size:  # the reference path decides these rows (infeasible stays infeasible)
        piece = (P[redo], R[redo], Wx[redo])
        if template.convex:
            ref = array_chunks.solve_arrays(piece, template, check_tol, settings)
        else:
            ref = _exact_chunk(piece, template, check_tol, settings, rescue)
        for key, val in ref.items():
            out[key][redo] = val
        found = ref["status"] == "optimal"
        if np.any(found):
            idx = redo[found]
            nu[idx], degenerate[idx] = gradients.recover_multipliers(
                template, G[idx], ref["wrenches_local"][found]
            )
    return out, nu, degenerate, redo


def _batched_piece(piece, template, check_tol, settings, rescue=True):
    """:func:`_batched` on one chunk ``(P, R, Wx)`` (module-level: picklable)."""
    return _batched(template, *piece, check_tol, settings, rescue=rescue)


def solve_sets(
    template: GraspProblem,
    P: NDArray[np.float64],
    R: NDArray[np.float64],
    Wx: NDArray[np.float64],
    *,
    executor: Executor | None,
    chunk_size: int | None,
    check_tol: float,
    settings: dict[str, Any] | None,
    gradients_: bool,
    engine: str,
    rescue: bool = True,
) -> dict[str, Any]:
    """The fields of a :class:`~grasp.solvers.batch.BatchResult` (module docstring).

    ``P`` (n, k, 3), ``R`` (n, k, 3, 3), ``Wx`` (n, K, 6), validated by the caller.

    Raises:
        MissingDependencyError: ``gradients_`` of a template without tipping limits and no
            numba: their KKT polish is compiled code on every path (checked first).
    """
    from grasp.solvers import array_chunks, conic

    if gradients_ and not available() and kkt.power_arrays(template.models) is not None:
        raise MissingDependencyError(
            "gradients of the optimal grip force (solve_contact_sets(..., gradients=True), "
            "grasp.synthesize)",
            "numba",
            "engine",
        )
    n = P.shape[0]
    nu = None
    degenerate = None
    fallback = np.zeros(0, dtype=np.int64)
    G = None
    if _use_engine(template, engine):
        if executor is None:
            G = conic.grasp_maps(P, R, template.origin_world)
            cat, nu, degenerate, fallback = _batched(
                template, P, R, Wx, check_tol, settings, G, rescue
            )
        else:  # chunks on the executor's workers (processes, a Dask cluster, ...)
            slices = array_chunks.chunk_slices(n, executor, chunk_size)
            pieces = [(P[s], R[s], Wx[s]) for s in slices]
            parts = array_chunks.run_chunks(
                _batched_piece, pieces, executor, template, check_tol, settings, rescue
            )
            cat = {key: np.concatenate([p[0][key] for p in parts]) for key in parts[0][0]}
            nu = np.concatenate([p[1] for p in parts])
            degenerate = np.concatenate([p[2] for p in parts])
            fallback = np.concatenate(
                [p[3] + s.start for p, s in zip(parts, slices, strict=True)]
            ).astype(np.int64)
        used = "batched"
    else:
        if template.objective != "min_normal_force" and not template.convex:
            raise ValidationError(
                "template",
                template.objective,
                "min_normal_force for templates with power-law or hemicylinder patches "
                "(only convex templates take the other objectives)",
            )
        func = array_chunks.solve_arrays if template.convex else _exact_chunk
        args = (template, check_tol, settings) + (() if template.convex else (rescue,))
        slices = array_chunks.chunk_slices(n, executor, chunk_size)
        pieces = [(P[s], R[s], Wx[s]) for s in slices]
        parts = array_chunks.run_chunks(func, pieces, executor, *args)
        cat = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        used = "clarabel" if template.convex else "sequential"
    cat["engine"] = used
    cat["fallback_rows"] = fallback
    if gradients_:
        if template.objective != "min_normal_force":
            raise ValidationError(
                "gradients", True, "a min_normal_force template (gradients of Σ f_z)"
            )
        found = cat["status"] == "optimal"
        if G is None:
            G = conic.grasp_maps(P, R, template.origin_world)
        K = Wx.shape[1]
        Wg = cat["wrenches_local"].copy()
        if nu is None:
            nu = np.full((n, K, 6), np.nan)
            degenerate = np.ones(n, dtype=bool)
            if np.any(found):
                nu[found], degenerate[found] = gradients.recover_multipliers(
                    template, G[found], Wg[found]
                )
        C = kkt.power_arrays(template.models)
        if np.any(found) and C is not None:
            # Newton on the exact KKT system at the solution's active set: multipliers
            # (and wrenches) to machine precision for the envelope formulas
            # (a slice, not a copy, when every row is optimal)
            idx = slice(None) if found.all() else np.flatnonzero(found)
            fz = Wg[idx][..., 2]
            rel = fz <= RELEASED_FRACTION * np.maximum(fz.max(axis=2, keepdims=True), 1e-300)
            Wp, nup, ok, zero, _ = kkt.polish(C, G[idx], Wg[idx], Wx[idx], rel, nu[idx])
            good = np.all(ok, axis=1)
            rows = np.arange(n)[idx][good]
            Wg[rows] = Wp[good]
            nu[rows] = nup[good]
            degenerate[idx] = ~good | np.any(zero | np.any(rel, axis=2), axis=1)
        nu = np.where(found[:, None, None], nu, np.nan)
        dp, dR = gradients.envelope(P, R, template.origin_world, Wg, nu)
        cat["d_objective_d_points"] = dp
        cat["d_objective_d_frames"] = dR
        cat["d_objective_d_wrenches"] = nu
        cat["degenerate"] = np.asarray(degenerate, dtype=bool) | ~found
    return cat
