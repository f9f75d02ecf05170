"""A cheap global check for co-located variable patches (issue 16, item 2).

The exact power-law and hemicylinder models are not convex (theory §5): the torsion
capacity ``m_max ∝ N^(1+γ)`` is convex in the normal force, so where two or more patches
sit at the same point with the same normal (co-located "twins": two fingers pressing on
one spot, or a contact listed twice), concentrating the force on one of them carries more
torsion per newton than sharing it. The symmetric share is then a KKT point (what the
sequential method and its Newton polish certify, a *local* certificate) but not the
optimum: with two twins and one opposing contact under a twist, sharing needs 11.30 N and
concentrating 10.69 N (5.4 % less).

:func:`concentrate_colocated` re-solves the problem once per member of each co-located
group with the other members released (their normal force bounded by 0), checks each
answer against the original problem, and keeps the best. It costs one solve per member,
and only grasps with co-located variable patches pay it. It is decisive for this
configuration (the only way the force can be shared between identical contacts) but not a
global certificate in general: the result's certificate stays ``"local"``.

*Parallel* patches (same inward normal, different points: two fingers side by side) share
the effect while their patches overlap: with the twins 0.2 mm apart the shared KKT point
needs 11.30 N and the force on one finger 10.70 N; 4 mm apart, sharing is optimal (the
tangential forces' couple then carries the twist). :func:`parallel_groups` finds such
pairs, screened by the solution's own patch sizes (closer than the sum of their radii at
its forces), and :func:`concentrate_colocated` also re-solves with each member of a group
released in turn. Grasps whose parallel patches are apart (most box grasps: fingers on one
face centimetres apart) pay nothing.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from grasp.grasping.problem import GraspProblem
from grasp.solvers.solution import Solution, objective_value, residuals
from grasp.solvers.tolerances import RELEASE_TRY_FRACTION

#: What :func:`_releasable` returns: the releasable contacts and their points [m].
Screen = tuple[list[int], list[list[float]]]

#: Two contacts are co-located when their points are closer than this fraction of the
#: problem's length scale and their normals agree to this (1 - cos of the angle).
COLOCATED_DISTANCE = 1e-6
COLOCATED_NORMAL = 1e-9


def _free(problem: GraspProblem) -> list[int]:
    """Variable patches that may be released (lower bound 0, upper not 0)."""
    return [
        i
        for i, c in enumerate(problem.contacts)
        if not c.wrench_model.convex
        and c.normal_force_bounds[0] == 0.0
        and c.normal_force_bounds[1] != 0.0
    ]


def _releasable(problem: GraspProblem) -> tuple[list[int], list[list[float]]]:
    """:func:`_free` and their points.

    Plain floats: the checks run after every sequential solve, for a handful of contacts.
    """
    free = _free(problem)
    if len(free) < 2:
        return free, []
    contacts = problem.contacts
    return free, [contacts[i].point_world.tolist() for i in free]


def _dot(a: list[float], b: list[float]) -> float:
    """``a · b`` of two 3-vectors (plain floats; the same sum for every screen)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def colocated_groups(problem: GraspProblem, _screen: Screen | None = None) -> list[list[int]]:
    """Groups (≥ 2) of variable-patch contacts at one point with one inward normal.

    Only contacts that may be released (lower normal-force bound 0) and are not already
    (upper bound 0) are grouped.
    """
    contacts = problem.contacts
    free, P = _releasable(problem) if _screen is None else _screen
    if len(free) < 2:
        return []
    # a pair is screened coordinate by coordinate, and its normals read only if it is close
    tol = COLOCATED_DISTANCE * problem.length_scale
    n = len(free)
    close: set[tuple[int, int]] = set()
    for ia in range(n):
        xa, ya, za = P[ia]
        for ib in range(ia + 1, n):
            xb, yb, zb = P[ib]
            if abs(xa - xb) > tol or abs(ya - yb) > tol or abs(za - zb) > tol:
                continue
            if math.dist(P[ia], P[ib]) > tol:
                continue
            na = contacts[free[ia]].frame_world[:, 2].tolist()
            nb = contacts[free[ib]].frame_world[:, 2].tolist()
            if _dot(na, nb) >= 1.0 - COLOCATED_NORMAL:
                close.add((ia, ib))
    if not close:
        return []
    groups: list[list[int]] = []
    seen: set[int] = set()
    for ia, a in enumerate(free):
        if a in seen:
            continue
        group = [a] + [
            b for ib, b in enumerate(free) if ib > ia and b not in seen and (ia, ib) in close
        ]
        if len(group) > 1:
            groups.append(group)
            seen.update(group)
    return groups


#: Parallel patches: inward normals agreeing to this (1 - cos of the angle).
PARALLEL_NORMAL = 1e-6


def parallel_groups(
    problem: GraspProblem, solution: Solution, _screen: Screen | None = None
) -> list[list[int]]:
    """Groups (≥ 2) of variable patches with one inward normal whose patches overlap.

    Two contacts (releasable as in :func:`colocated_groups`, not co-located) are paired
    when their normals agree to :data:`PARALLEL_NORMAL` and their points are closer than
    the sum of their patch radii (half-widths) at ``solution``'s largest normal forces;
    groups are the connected pairs.
    """
    contacts = problem.contacts
    free, P = _releasable(problem) if _screen is None else _screen
    if len(free) < 2:
        return []
    rows = solution.wrenches_local[:, :, 2].tolist()
    top = rows[0] if len(rows) == 1 else [max(col) for col in zip(*rows, strict=True)]
    radius = []
    for i in free:
        f = top[i]
        radius.append((contacts[i].wrench_model.half_width(f) or 0.0) if f > 0.0 else 0.0)
    near = COLOCATED_DISTANCE * problem.length_scale
    n = len(free)
    link: dict[int, set[int]] = {a: set() for a in range(n)}
    for ia in range(n):
        xa, ya, za = P[ia]
        ra = radius[ia]
        for ib in range(ia + 1, n):
            xb, yb, zb = P[ib]
            reach = ra + radius[ib]
            if abs(xa - xb) > reach or abs(ya - yb) > reach or abs(za - zb) > reach:
                continue
            d = math.dist(P[ia], P[ib])
            if d > reach or d <= near:  # apart, or co-located (colocated_groups)
                continue
            na = contacts[free[ia]].frame_world[:, 2].tolist()
            nb = contacts[free[ib]].frame_world[:, 2].tolist()
            if _dot(na, nb) >= 1.0 - PARALLEL_NORMAL:
                link[ia].add(ib)
                link[ib].add(ia)
    groups = []
    seen: set[int] = set()
    for a in range(n):
        if a in seen or not link[a]:
            continue
        todo, comp = [a], set()
        while todo:
            x = todo.pop()
            if x not in comp:
                comp.add(x)
                todo.extend(link[x] - comp)
        seen |= comp
        groups.append([free[x] for x in sorted(comp)])
    return groups


def _aligned_pair(problem: GraspProblem, free: list[int]) -> bool:
    """Whether two ``free`` contacts' inward normals agree (as groups need).

    Agree: to :data:`PARALLEL_NORMAL` or :data:`COLOCATED_NORMAL`, the looser. Both
    kinds of group need such a pair, so most grasps (normals apart) are done here.
    """
    contacts = problem.contacts
    normals = [contacts[i].frame_world[:, 2].tolist() for i in free]
    close = 1.0 - max(PARALLEL_NORMAL, COLOCATED_NORMAL)
    for ia, (ax, ay, az) in enumerate(normals):
        for bx, by, bz in normals[ia + 1 :]:
            if ax * bx + ay * by + az * bz >= close:  # _dot, inline (every solve runs it)
                return True
    return False


def _released(problem: GraspProblem, released: list[int]) -> GraspProblem:
    contacts = [
        dataclasses.replace(c, model=c.wrench_model, normal_force_bounds=(0.0, 0.0))
        if i in released
        else c
        for i, c in enumerate(problem.contacts)
    ]
    return dataclasses.replace(problem, contacts=contacts)


def concentrate_colocated(
    problem: GraspProblem,
    solution: Solution,
    solve: Callable[[GraspProblem], Solution],
    check_tol: float,
) -> Solution:
    """The best of ``solution`` and the re-solves with co-located or parallel patches released.

    Args:
        problem: The problem ``solution`` answers.
        solution: The local answer (returned unchanged unless it is optimal and the
            problem has co-located variable patches, or parallel ones whose patches overlap:
            :func:`colocated_groups`, :func:`parallel_groups`).
        solve: The method (a function of a problem) used for the re-solves.
        check_tol: Tolerance of the exact check against ``problem``.

    Returns:
        ``solution``, or a better verified answer of ``problem``; ``extras["global_check"]``
        says which groups were tried and whether it helped.
    """
    if not solution.found:
        return solution
    free = _free(problem)
    if len(free) < 2 or not _aligned_pair(problem, free):
        return solution
    screen = _releasable(problem)
    groups = colocated_groups(problem, screen)
    parallel = parallel_groups(problem, solution, screen)
    if not groups and not parallel:
        return solution
    names = [c.name for c in problem.contacts]
    # (contacts released, what the message says of it)
    variants = [
        (
            [i for i in g if i != keep],
            f"force concentrated on contact {names[keep]!r} of the "
            f"co-located {[names[i] for i in g]}",
        )
        for g in groups
        for keep in g
    ] + [
        ([off], f"contact {names[off]!r} of the parallel {[names[i] for i in g]} released")
        for g in parallel
        for off in g
    ]
    sign = -1.0 if problem.objective == "max_margin" else 1.0
    best = solution
    best_cost = sign * solution.objective
    for released, what in variants:
        other = solve(_released(problem, released))
        if not other.found:
            continue
        W = other.wrenches_local.copy()
        res = residuals(problem, W, other.scale, check_tol)
        cost = sign * objective_value(problem, W, other.scale)
        if res.ok and cost < best_cost - 1e-9 * max(1.0, abs(best_cost)):
            best_cost = cost
            best = dataclasses.replace(
                other,
                problem=problem,
                message=f"{what}: {sign * cost:.6g} instead of {solution.objective:.6g} "
                "(a local certificate)",
            )
    info = {
        "groups": [[names[i] for i in g] for g in groups],
        "parallel_groups": [[names[i] for i in g] for g in parallel],
        "solves": len(variants),
        "improved": best is not solution,
        "local_objective": solution.objective,
    }
    return dataclasses.replace(best, extras={**best.extras, "global_check": info})


#: A stalled point counts as confirmed when IPOPT, started at it, converges to a KKT point
#: of the exact problem no worse than this fraction (of ``max(1, |objective|)``) above it.
CONFIRM_RTOL = 1e-6


def confirm_stalled(
    problem: GraspProblem,
    solution: Solution,
    check_tol: float,
    solve: Callable[[GraspProblem], Solution] | None = None,
) -> Solution:
    """A ``"feasible"`` (stalled, unconverged) answer confirmed or improved by IPOPT.

    With ``solve`` (the method, a function of a problem), a stalled point with contacts
    near zero force is first tried released (:func:`certify_released`); IPOPT runs only if
    that does not certify it.

    The sequential method can stall a few steps before its stopping test (Clarabel cannot
    solve the last restrictions to tolerance, e.g. hemicylinders at large forces). IPOPT
    (:func:`grasp.solvers.ipopt.solve_ipopt`, the exact constraints in smooth form) is
    started at the stalled point: if it converges to a verified KKT point that is lower,
    that point is the answer; if the KKT point is at most :data:`CONFIRM_RTOL` above it
    (the smoothing makes IPOPT's points slightly conservative), the stalled point is
    reported ``"optimal"`` (a local certificate: a KKT point within that distance);
    otherwise ``solution`` is returned unchanged. Only stalled answers pay (about 3 in
    1000 random grasps); ``extras["confirmed"]`` records what happened.
    """
    if solution.status != "feasible":
        return solution
    if solve is not None:
        released = certify_released(problem, solution, solve, check_tol)
        if released.found:
            return released
        solution = released  # with extras["release_certificate"] saying why not
    from grasp.solvers.ipopt import solve_ipopt

    ip = solve_ipopt(problem, initial=solution, check_tol=check_tol)
    sign = -1.0 if problem.objective == "max_margin" else 1.0
    info = {"by": "ipopt", "ipopt_status": ip.extras.get("ipopt_status"), "kkt_objective": None}
    if not ip.found:
        return dataclasses.replace(solution, extras={**solution.extras, "confirmed": info})
    info["kkt_objective"] = ip.objective
    own, kkt = sign * solution.objective, sign * ip.objective
    if kkt <= own:
        return dataclasses.replace(
            ip,
            message=f"IPOPT from the stalled sequential point ({solution.objective:.9g}) "
            "reached this KKT point (a local certificate)",
            extras={**ip.extras, "confirmed": info, "stalled_objective": solution.objective},
        )
    if kkt - own <= CONFIRM_RTOL * max(1.0, abs(own)):
        return dataclasses.replace(
            solution,
            status="optimal",
            message=f"the sequential steps stalled; IPOPT from this point reached a KKT point "
            f"at {ip.objective:.9g} (relative {(kkt - own) / max(1.0, abs(own)):.1e} above): "
            "a local certificate",
            # converged: the stopping test is IPOPT's at a KKT point within CONFIRM_RTOL
            # (extras["confirmed"]); "optimal" always implies converged (issue 25)
            extras={**solution.extras, "confirmed": info, "converged": True},
        )
    return dataclasses.replace(solution, extras={**solution.extras, "confirmed": info})


#: The release certificate needs each released contact's least reduced cost on its
#: zero-force cone (at unit normal force) above this fraction of ``max(1, ‖g‖)``.
RELEASE_MARGIN = 1e-4

#: The local model's optimum may lie below the released point by this fraction of
#: ``max(1, |objective|)`` (the restricted programs' accuracy) and still count as its.
RELEASE_OBJECTIVE_RTOL = 1e-7


def near_zero(problem: GraspProblem, solution: Solution) -> list[int]:
    """Releasable variable patches whose force is near zero (``RELEASE_TRY_FRACTION``)."""
    if not solution.has_point:
        return []
    free = _free(problem)
    if len(free) == 0:
        return []
    fz = solution.wrenches_local[:, :, 2]
    top = fz.max(axis=1)
    return [
        i for i in free if bool(np.all(fz[:, i] <= RELEASE_TRY_FRACTION * top)) and top.min() > 0
    ]


def _local_model(problem: GraspProblem, W: NDArray[np.float64], released: list[int]):
    """The convex local model of ``problem`` at ``W`` (program T of :func:`release_margins`)."""
    from grasp.solvers.clarabel import ClarabelProgram
    from grasp.solvers.conic import force_scale_of
    from grasp.solvers.formulations import formulation_of
    from grasp.solvers.sequential.specs import (
        POINT_MODE_FRACTION,
        SEQUENTIAL_SETTINGS,
        restriction_spec,
    )

    floor = POINT_MODE_FRACTION * force_scale_of(problem)
    specs = [
        [
            formulation_of(m).frozen_spec(m, 0.0)
            if i in released
            else restriction_spec(m, max(float(W[kk, i, 2]), 0.0), floor)
            for i, m in enumerate(problem.models)
        ]
        for kk in range(problem.n_cases)
    ]
    return ClarabelProgram(problem, specs, settings=SEQUENTIAL_SETTINGS)


def _blocks(data) -> list[tuple[int, int, tuple]]:
    """Row ranges ``(start, stop, cone)`` of the program's cone blocks."""
    out, row = [], 0
    for cone in data.cones:
        out.append((row, row + cone[1], cone))
        row += cone[1]
    return out


def _least_reduced_cost(data, cols: list[int], g, own: list) -> float | None:
    """``min gᵀx`` over the contact's own homogeneous cones with ``f_z = 1`` (or None)."""
    import clarabel
    from scipy import sparse

    from grasp.solvers.clarabel import clarabel_cones, clarabel_settings

    A = data.A.tocsr()
    pos = {c: j for j, c in enumerate(cols)}
    rows, cones = [], []
    for start, stop, cone in own:
        rows.append(A[start:stop][:, cols].toarray())
        cones.append(cone)
    unit = np.zeros((1, len(cols)))
    unit[0, pos[cols[0]]] = 1.0  # cols[0] is the normal force (caller's order)
    M = sparse.csc_matrix(np.vstack([unit, *rows]))
    b = np.zeros(M.shape[0])
    b[0] = 1.0
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix((len(cols), len(cols))),
        np.asarray(g, float),
        M,
        b,
        clarabel_cones([("zero", 1), *cones]),
        clarabel_settings(),  # the library's tolerances, as every other program
    )
    r = solver.solve()
    return float(r.obj_val) if str(r.status) == "Solved" else None


def release_margins(
    problem: GraspProblem, W: NDArray[np.float64], released: list[int]
) -> tuple[list[float] | None, str]:
    """The first-order test of the release certificate at ``W`` (:func:`certify_released`).

    Program T, convex: the contacts in ``released`` enter with their patch frozen at zero
    force (``Formulation.frozen_spec(model, 0)``: the cone of their feasible directions at
    ``N = 0``), every other contact with the sequential method's restriction at ``W``
    (tight at ``W`` to first order: the arm and its slope match, Eq. 2 of
    :mod:`grasp.solvers.sequential`). T's optimum must be ``W``'s objective (within
    :data:`RELEASE_OBJECTIVE_RTOL`); its equilibrium (and budget, epigraph, torque)
    multipliers ``y`` then give each released contact's reduced cost ``g = ∇φ + Aᵀy`` on
    its own variables, and ``δ = min gᵀx`` over its zero-force cone at unit normal force.

    Returns:
        ``(margins, why)``: per load case and released contact ``δ / max(1, ‖g‖)``, or None
        and the reason the test could not be made.
    """
    prog = _local_model(problem, W, released)
    r = prog.solver.solve()
    if str(r.status) not in ("Solved", "AlmostSolved"):
        return None, f"the local model ended {r.status}"
    x, z = np.asarray(r.x, float), np.asarray(r.z, float)
    sign = -1.0 if problem.objective == "max_margin" else 1.0
    own_cost = sign * objective_value(problem, W)
    model_cost = sign * objective_value(problem, prog.wrenches(x), prog.margin(x))
    if model_cost < own_cost - RELEASE_OBJECTIVE_RTOL * max(1.0, abs(own_cost)):
        return None, (
            f"the local model reaches {sign * model_cost:.9g} below {sign * own_cost:.9g}: "
            "pressing a released contact (or moving another) pays"
        )
    data = prog.data
    P = data.P.tocsc()
    grad = data.q + (P @ x + P.T @ x - P.diagonal() * x)  # P holds the upper triangle
    A = data.A.tocsr()
    blocks = _blocks(data)
    touched = [set(A[s:e].indices.tolist()) for s, e, _ in blocks]
    margins = []
    for kk in range(problem.n_cases):
        for i in released:
            names = data.layout.blocks[kk][i]
            cols = [names["fz"]] + sorted(c for n, c in names.items() if n != "fz")
            mine = set(cols)
            g = grad[cols].copy()
            own = []
            for (s, e, cone), cs in zip(blocks, touched, strict=True):
                if not cs & mine:
                    continue
                if cs <= mine:
                    if not np.any(data.b[s:e]):  # a homogeneous cone of its own
                        own.append((s, e, cone))
                    continue  # an upper bound: not binding at zero force
                g += A[s:e][:, cols].T @ z[s:e]
            delta = _least_reduced_cost(data, cols, g, own)
            if delta is None:
                return None, f"contact {problem.contacts[i].name!r}: its cone test failed"
            margins.append(delta / max(1.0, float(np.linalg.norm(g))))
    return margins, ""


def certify_released(
    problem: GraspProblem,
    solution: Solution,
    solve: Callable[[GraspProblem], Solution],
    check_tol: float,
) -> Solution:
    """A ``"feasible"`` answer with contacts near zero force certified at the released point.

    The sequential restriction shrinks a patch's force only geometrically, so a solve whose
    optimum releases a contact can stall with it near zero force, where the exact model is
    not differentiable (``e(N) ∝ N^γ``) and IPOPT need not converge (survey seed 611). The
    contacts ``R`` near zero force (:func:`near_zero`) are released (normal force bounded by
    0) and the released problem P_R solved by ``solve``; its answer ``w*`` (a KKT point of
    P_R) is a KKT point of the original problem P when pressing a released contact does
    not pay to first order, which :func:`release_margins` tests.

    Why (theory §5, the exact sets ``C_i`` of Eq. 1 and the restriction, Eq. 2): at ``N_i =
    0`` a power-law patch has zero size and its torsion capacity ``μ e(N) N ∝ N^(1+γ)`` is
    ``o(N)``, so the tangent cone of ``C_i`` at the zero wrench is the point-contact cone
    ``K_i = {‖f_t‖ ≤ μN, m = 0}``; a hemicylinder keeps its line contact, ``K_i =
    {‖(f_t, m_z/e(0))‖ ≤ μN, |m_x| ≤ bN, m_y = 0}`` (``|m_y| ≤ a(N) N`` is ``o(N)``); a
    convex contact is its own cone. ``K_i`` is the patch frozen at zero force, and
    ``C_i ⊂ K_i + o(N)``. Let ``y`` be a multiplier of P_R at ``w*`` (from program T,
    whose pressed contacts are tight to first order at ``w*``, so that T's KKT conditions
    at ``w*`` are those of P_R). For a direction ``d`` of P at ``w*`` (tangent to the pressed
    contacts' sets, ``d_i ∈ K_i`` for ``i ∈ R``, equilibrium kept), ``∇φ·d =
    Σ_pressed (∇φ_j + G_jᵀy)·d_j + Σ_R g_i·d_i`` with ``g_i = ∇φ_i + G_iᵀy`` the reduced
    cost: the first sum is ``≥ 0`` by P_R's KKT conditions, the second is ``≥ δ_i N_i``
    when ``g_i`` lies in the dual cone of ``K_i`` with margin ``δ_i = min{g_iᵀw : w ∈ K_i,
    N = 1} > 0``. So ``∇φ·d ≥ 0`` for every direction: ``w*`` is a KKT point of P, the
    library's local certificate. With P_R's value function ``v(u) ≥ v(0) + yᵀu −
    M‖u‖²`` near 0 (P_R's second-order sufficiency), a point of P with ``N_i > 0`` costs
    at least ``v(0) + Σ_R (δ_i − o(1)) N_i − M' N²``: ``w*`` is a strict local minimum
    in the released contacts' forces. If some ``δ_i ≤ 0`` (pressing that contact pays to
    first order) the answer is left as it is.

    Returns:
        ``solution`` unchanged (``extras["release_certificate"]`` says why when a release
        was tried), or the released answer as ``"optimal"`` for ``problem``.
    """
    released = near_zero(problem, solution) if solution.status == "feasible" else []
    if not released:
        return solution
    names = [problem.contacts[i].name for i in released]
    info: dict = {"released": names, "margins": None, "certified": False, "why": ""}

    def unchanged(why: str) -> Solution:
        info["why"] = why
        return dataclasses.replace(
            solution, extras={**solution.extras, "release_certificate": info}
        )

    sub = solve(_released(problem, released))
    if not sub.found:
        return unchanged(f"the released problem ended {sub.status!r}")
    W = sub.wrenches_local.copy()
    W[:, released] = 0.0  # released exactly (its forces were within the check's tolerance)
    if not residuals(problem, W, sub.scale, check_tol).ok:
        W = sub.wrenches_local.copy()
    sign = -1.0 if problem.objective == "max_margin" else 1.0
    cost = sign * objective_value(problem, W, sub.scale)
    own = sign * solution.objective
    if cost > own + RELEASE_OBJECTIVE_RTOL * max(1.0, abs(own)):
        return unchanged(f"the released answer {sign * cost:.9g} is above {solution.objective:.9g}")
    margins, why = release_margins(problem, W, released)
    info["margins"] = margins
    if margins is None:
        return unchanged(why)
    if min(margins) <= RELEASE_MARGIN:
        return unchanged(
            f"pressing a released contact pays to first order (margin {min(margins):.3g})"
        )
    info["certified"] = True
    return dataclasses.replace(
        sub,
        problem=problem,
        status="optimal",
        wrenches_local=W,
        message=f"contacts {names} released: a KKT point of the released problem, and "
        f"pressing a released contact does not pay (least reduced-cost margin "
        f"{min(margins):.3g}): a local certificate",
        extras={
            **sub.extras,
            "release_certificate": info,
            "stalled_objective": solution.objective,
            "converged": True,  # the release certificate is the stopping test (issue 25)
        },
    )
