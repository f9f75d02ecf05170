"""The conservative inner programs of the sequential method's start (package docstring).

When the first restriction at the frozen-patch start is infeasible, the start tries
problems whose every point is exact-feasible: each variable patch's arm held at
``e(f_lo)`` with ``f ≥ f_lo`` (:func:`with_lower_bounds`), for the lower forces and
point-contact holds :func:`inner_problems` lists.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from grasp.grasping.problem import GraspProblem

#: Most subsets of variable patches held as point contacts in the fallback inner
#: approximations (:func:`inner_problems`).
MAX_POINT_SUBSETS = 16

#: Growth factor of the common lower force of the last fallback inner approximations.
INNER_FINE_FACTOR = 10.0**0.25


def inner_problems(
    problem: GraspProblem,
    start: NDArray[np.float64],
    floor: float,
    f_ref: float,
    cap: float,
    f_first: float,
) -> Iterator[tuple[GraspProblem, frozenset[int], bool]]:
    """Problems whose conservative restriction ("e held at e(f_lo), f ≥ f_lo") is tried.

    First ``f_lo`` near the start's forces (factors 1, 2, 1/2, 4, 1/4 of their minimum),
    then every variable patch at a common ``f_lo`` growing geometrically from the frozen
    start's reference force ``f_ref`` to ``cap`` [N]: a feasible grasp whose patches need
    a larger squeeze is found there; then the same with some or all variable patches held
    as point contacts (no torsion, any force down to zero), for grasps where one patch
    must press hard and another lightly; last a common ``f_lo`` from
    ``f_first`` to ``cap`` by :data:`INNER_FINE_FACTOR`. Every point of these programs is
    exact-feasible. Yields ``(problem, indices held as point contacts, whether any point
    passing the exact check is taken)`` (else only a solved program's).
    """
    none: frozenset[int] = frozenset()
    for factor in (1.0, 2.0, 0.5, 4.0, 0.25):
        yield with_lower_bounds(problem, start, factor, floor), none, False
    variable = [i for i, c in enumerate(problem.contacts) if not c.wrench_model.convex]
    subsets = [none]
    for r in range(1, len(variable) + 1):
        subsets += [frozenset(x) for x in itertools.combinations(variable, r)]
    for points in subsets[:MAX_POINT_SUBSETS]:
        f_lo = f_ref
        while f_lo <= cap:
            W = np.full_like(start, f_lo)
            yield with_lower_bounds(problem, W, 1.0, floor, points), points, False
            f_lo *= 10.0
    # last, a finer grid from the first reference force, any point passing the exact check
    # taken: the band of forces that holds a grasp can be narrow (a factor 3.3 for seed 547
    # of the survey) and its programs end unsolved (a thin feasible set)
    f_lo = f_first
    while f_lo < cap:
        W = np.full_like(start, f_lo)
        yield with_lower_bounds(problem, W, 1.0, floor), none, True
        f_lo *= INNER_FINE_FACTOR


def with_lower_bounds(
    problem: GraspProblem,
    W: NDArray[np.float64],
    factor: float,
    floor: float,
    skip: frozenset[int] = frozenset(),
) -> GraspProblem:
    """The problem with ``f_z ≥ f_lo = factor · min_k f_z^k(start)`` on variable patches.

    Contacts in ``skip`` keep their bounds.
    """
    contacts = []
    for i, c in enumerate(problem.contacts):
        if c.wrench_model.convex or i in skip:
            contacts.append(c)
            continue
        lo = max(c.normal_force_bounds[0], factor * float(np.min(W[:, i, 2])), floor)
        hi = c.normal_force_bounds[1]
        if hi is not None and lo > hi:
            lo = hi
        contacts.append(dataclasses.replace(c, model=c.wrench_model, normal_force_bounds=(lo, hi)))
    return dataclasses.replace(problem, contacts=contacts)
