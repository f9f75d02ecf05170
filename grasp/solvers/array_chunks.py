"""Grasps as arrays in chunks: the chunks, running them, and the Clarabel path of one chunk.

Shared by :func:`grasp.solvers.batch.solve_contact_sets` and the compiled engine
(:mod:`grasp.solvers.engine`), which uses :func:`solve_arrays` as the reference path of the
rows it does not solve; it sits below both so that neither imports the other.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp import _validation as check
from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic
from grasp.solvers.clarabel import INFEASIBLE_STATUSES, SOLVED_STATUSES, ClarabelProgram
from grasp.solvers.solution import force_scales_many, residuals_many


def chunk_slices(n: int, executor: Executor | None, chunk_size: int | None) -> list[slice]:
    """Slices of ``n`` rows: ``chunk_size`` each, or (None) two per worker of ``executor``."""
    if chunk_size is None:
        workers = getattr(executor, "_max_workers", 1) if executor is not None else 1
        chunk_size = max(1, math.ceil(n / max(1, 2 * int(workers)))) if executor else max(n, 1)
    chunk_size = int(check.positive("chunk_size", chunk_size))
    return [slice(i, min(i + chunk_size, n)) for i in range(0, n, chunk_size)]


def run_chunks(
    func: Callable[..., list], pieces: list, executor: Executor | None, *args: Any
) -> list:
    """``func(piece, *args)`` for every piece, in order, on ``executor`` (None: here)."""
    if executor is None:
        results = [func(piece, *args) for piece in pieces]
    else:
        futures = [executor.submit(func, piece, *args) for piece in pieces]
        results = [f.result() for f in futures]
    return results


def solve_arrays(
    piece: tuple[NDArray, NDArray, NDArray],
    template: GraspProblem,
    check_tol: float,
    settings: dict[str, Any] | None,
) -> dict[str, NDArray]:
    """One chunk of grasps given as arrays.

    The program's values for all grasps at once, one Clarabel solve each, then the
    wrenches, exact checks and objectives of all grasps at once.
    """
    points, frames, loads = piece
    n, k = points.shape[:2]
    K = template.n_cases
    prog = ClarabelProgram(template, settings=settings)
    o = template.origin_world
    G = conic.grasp_maps(points, frames, o)
    Ls = np.maximum(np.sqrt(np.max(np.sum((points - o[None, None, :]) ** 2, axis=2), axis=1)), 1e-3)
    A_all, b_all = conic.values_many(prog.structure, template, prog.spec_arrays, G, Ls, loads)
    status = np.empty(n, dtype=object)
    X = np.zeros((n, prog.structure.layout.n))
    solved = np.zeros(n, dtype=bool)
    iters = np.zeros(n, dtype=np.int64)
    times = np.zeros(n)
    own = np.zeros(n)
    for g in range(n):
        prog.update_values(A_all[g], b_all[g])
        raw = prog.solve()
        iters[g], times[g], own[g] = raw.iterations, raw.solve_time, raw.clarabel_time
        if raw.status in INFEASIBLE_STATUSES:
            status[g] = "infeasible"
        elif raw.status not in SOLVED_STATUSES:
            status[g] = "failed"
        else:
            solved[g] = True
            X[g] = raw.x
    # wrenches, margins, exact checks and objectives of the whole chunk
    st = prog.structure
    Wall = np.zeros((n, K * k * 6))
    Wall[:, st.w_flat] = prog.values.S.reshape(-1)[st.w_flat] * X[:, st.w_cols]
    Wall = Wall.reshape(n, K, k, 6)
    s_col = st.layout.s
    svals = X[:, s_col].copy() if s_col is not None else np.ones(n)
    svals[~solved] = 1.0
    res = residuals_many(template, Wall, svals, G, Ls, loads)
    # relative to each grasp's force scale, as Solution.verify (issue 16)
    ok = solved & (res <= check_tol * force_scales_many(Wall, svals, Ls, loads))
    status[solved & ~ok] = "failed"
    status[ok] = "optimal"
    res[~solved] = np.nan
    Wall[~ok] = 0.0
    fz = Wall[..., 2]
    objective = template.objective
    if objective == "min_normal_force":
        obj = fz.sum(axis=(1, 2))
    elif objective == "min_max_normal_force":
        obj = fz.max(axis=(1, 2))
    else:  # max_margin (min_joint_effort needs hand data, refused by the caller)
        obj = svals.copy()
    obj[~ok] = np.nan
    svals[~ok] = 1.0
    return {
        "status": status.astype(str),
        "objective": obj,
        "wrenches_local": Wall,
        "scale": svals,
        "residual": res,
        "iterations": iters,
        "solve_time": times,
        "clarabel_solve_time": own,
    }
