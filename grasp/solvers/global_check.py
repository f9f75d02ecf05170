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

from grasp.grasping.problem import GraspProblem
from grasp.solvers.solution import Solution, objective_value, residuals

#: Two contacts are co-located when their points are closer than this fraction of the
#: problem's length scale and their normals agree to this (1 - cos of the angle).
COLOCATED_DISTANCE = 1e-6
COLOCATED_NORMAL = 1e-9


def _releasable(problem: GraspProblem) -> tuple[list[int], list[list[float]]]:
    """Variable patches that may be released (lower bound 0, upper not 0), and their points.

    Plain floats: the checks run after every sequential solve, for a handful of contacts.
    """
    contacts = problem.contacts
    free = [
        i
        for i, c in enumerate(contacts)
        if not c.wrench_model.convex
        and c.normal_force_bounds[0] == 0.0
        and c.normal_force_bounds[1] != 0.0
    ]
    if len(free) < 2:
        return free, []
    return free, [contacts[i].point_world.tolist() for i in free]


def _dot(a: list[float], b: list[float]) -> float:
    """``a · b`` of two 3-vectors (plain floats; the same sum for every screen)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def colocated_groups(problem: GraspProblem, _screen=None) -> list[list[int]]:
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


def parallel_groups(problem: GraspProblem, solution: Solution, _screen=None) -> list[list[int]]:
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
    for ia, na in enumerate(normals):
        for nb in normals[ia + 1 :]:
            if _dot(na, nb) >= close:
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
    screen = _releasable(problem)
    if len(screen[0]) < 2 or not _aligned_pair(problem, screen[0]):
        return solution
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


def confirm_stalled(problem: GraspProblem, solution: Solution, check_tol: float) -> Solution:
    """A ``"feasible"`` (stalled, unconverged) answer confirmed or improved by IPOPT.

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
            extras={**solution.extras, "confirmed": info},
        )
    return dataclasses.replace(solution, extras={**solution.extras, "confirmed": info})
