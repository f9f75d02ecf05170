"""How much margin a solution has: friction and load factors at its forces (theory §9).

A ``min_normal_force`` optimum puts every active contact on its friction limit: it has no
margin, and a robot that applies exactly these forces drops the object at the first
disturbance. Two factors say how much margin a solution has, both computed from its
wrenches, never guessed:

- **friction margin** ``s_μ``: the largest factor by which every contact's friction could be
  lower than its nominal μ with the solved wrenches still admissible,
  ``s_μ = min_{k,i} 1/u_i^k`` with ``u = ‖(f_t, m_z/e(f_z))‖/(μ f_z)`` at the nominal μ
  (the torsion arm ``e`` does not depend on μ, theory §5; tipping limits do not involve μ).
  A solve with a friction safety factor ``k`` has ``s_μ = k`` at a ``min_normal_force``
  optimum. It is exact for the solved wrenches; the contacts could share the load
  differently, so the true margin can only be larger.
- **load margin** ``s_w``: the largest factor by which every load case could be larger and
  still be held with the **same normal forces** (and the same joint-torque limits), the
  tangential forces and moments free: one second-order cone program per load case, since at
  fixed ``f_z`` every contact model is a convex cone (``e(f_z)`` and the tipping limits are
  then constants). ``s_w ≥ 1`` always; a zero load gives ``inf``.

:func:`margin_record` puts them, with warnings and the contact parameters used, into the
JSON of :meth:`grasp.solvers.Solution.to_dict`.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp.contact.models import RELEASED_FORCE

#: A margin factor at or below this counts as "no margin" in the warnings.
NO_MARGIN = 1.0 + 1e-3

#: Largest ``a/R`` (patch half-width over fingertip radius) inside the range the built-in
#: materials' laws were measured over (theory §2: a few mm on R = 7.6 mm tips).
MEASURED_PATCH_RATIO = 0.7


def friction_margin(problem: Any, W: NDArray[np.float64]) -> float:
    """``s_μ`` of local wrenches ``W`` (K, k, 6) (module docstring); ``inf`` if nothing slides."""
    out = math.inf
    for i, c in enumerate(problem.contacts):
        model = c.wrench_model
        k = c.friction_safety_factor  # the model carries μ/k, the nominal μ is k times more
        for w in np.asarray(W, dtype=float)[:, i]:
            if w[2] <= RELEASED_FORCE:
                continue
            u = model.utilisation(w) / k
            if u > 0.0:
                out = min(out, 1.0 / u)
    return out


def load_margin(problem: Any, W: NDArray[np.float64], scale: float = 1.0) -> float:
    """``s_w`` of local wrenches ``W`` (K, k, 6) at their normal forces (module docstring).

    The nominal friction μ of each contact is used (not ``μ/k``): the factor says how much
    larger the load may be before the contacts slide, given these normal forces. The load
    cases are independent, so one program maximises the sum of their factors.

    Returns:
        The smallest factor over the load cases, ``inf`` when every load is zero, ``nan``
        when the program fails.
    """
    import cvxpy as cp

    W = np.asarray(W, dtype=float)
    L = problem.length_scale
    rows = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    cases = [k for k in range(problem.n_cases) if np.any(problem.external_wrenches[k])]
    if not cases:
        return math.inf
    s = cp.Variable(len(cases))
    cons = [s >= 0.0]
    for n, case in enumerate(cases):
        total = s[n] * (rows * scale * problem.external_wrenches[case])
        tau = 0
        for i, c in enumerate(problem.contacts):
            lam = cp.Variable(6)
            cons += _fixed_normal_cone(c, lam, float(max(W[case, i, 2], 0.0)))
            total = total + (rows[:, None] * problem.contact_map(i)) @ lam
            if problem.torque_limits is not None:
                R = c.frame_world
                tau = tau + c.jacobian.T @ cp.hstack([R @ lam[:3], R @ lam[3:]])
        cons.append(total == 0)
        if problem.torque_limits is not None:
            # the whole torque, with the offset (the links' weight does not scale with s)
            cons.append(cp.abs(tau + problem.torque_offset) <= problem.torque_limits)
    prog = cp.Problem(cp.Maximize(cp.sum(s)), cons)
    try:
        with warnings.catch_warnings():  # an inaccurate status is handled below
            warnings.simplefilter("ignore", UserWarning)
            prog.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return math.nan
    if prog.status == cp.UNBOUNDED:
        return math.inf
    if prog.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or s.value is None:
        return math.nan
    return float(np.min(s.value))


def _fixed_normal_cone(contact: Any, lam: Any, fz: float) -> list[Any]:
    """The contact's admissible wrenches ``lam`` (a cvxpy 6-vector) at normal force ``fz``.

    With ``f_z`` fixed the torsion arm ``e(f_z)`` and the tipping limits are constants, so
    every model is a convex cone (theory §5), with the nominal friction μ.
    """
    import cvxpy as cp

    model = contact.wrench_model
    mu = contact.friction
    sel = set(model.selection)
    cons = [lam[2] == fz] + [lam[j] == 0.0 for j in range(6) if j not in sel]
    if model.has_torsion and fz > 0.0:
        e = model.torsion_arm(fz)
        cons.append(cp.norm(cp.hstack([lam[0], lam[1], lam[5] / e])) <= mu * fz)
    else:
        cons.append(cp.norm(lam[0:2]) <= mu * fz)
        if model.has_torsion:
            cons.append(lam[5] == 0.0)
    tipping = getattr(model, "tipping_limits", None)
    if tipping is not None:
        mx, my = tipping(fz)
        cons += [cp.abs(lam[3]) <= mx, cp.abs(lam[4]) <= my]
    return cons


def fingertip_record(contact: Any) -> dict[str, Any] | None:
    """The soft-contact parameters a contact was solved with (None for a bare point model).

    ``c`` [m·N^-γ] and ``gamma`` of the patch law ``a = c N^γ`` (after size scaling),
    ``c_k`` of the pressure profile (``m_max = c_k μ N a`` on a disk), the fingertip's
    ``radius`` and ``length`` [m], ``pressure``, ``material``, and ``effective_radius``
    [m]: the radius the law was scaled with, R* of the tip on the object's curvature
    (``radius`` itself on a flat plate or without curvature scaling).
    """
    tip = contact.fingertip
    if tip is None:
        return None
    law = tip.law
    return {
        "name": contact.name,
        "shape": tip.shape,
        "material": tip.material.name,
        "radius": float(tip.radius),
        "length": float(tip.length) if getattr(tip, "length", None) is not None else None,
        "pressure": tip.pressure if isinstance(tip.pressure, str) else float(tip.pressure),
        "c": float(law.c),
        "gamma": float(law.gamma),
        "c_k": _c_k(tip),
        "effective_radius": float(getattr(tip, "effective_radius", tip.radius)),
    }


def _c_k(tip: Any) -> float | None:
    try:
        return float(tip.torsion_coefficient)
    except AttributeError:
        return None


def margin_record(solution: Any) -> dict[str, Any]:
    """The margin fields of the ``grasp solve --json`` record (see the module docstring).

    Keys: ``holding_margin`` (``friction``, ``load``, ``friction_safety_factor``; null
    when not found or unbounded), ``fingertips`` (the parameters used, per contact),
    ``uncertainty`` (what the problem was made robust to, when it says) and
    ``warnings`` (a list of sentences, empty when all is well).
    """
    from grasp.solvers._json import json_value

    p = solution.problem
    warnings: list[str] = []
    factors = sorted({c.friction_safety_factor for c in p.contacts})
    record: dict[str, Any] = {
        "holding_margin": {
            "friction": None,
            "load": None,
            "friction_safety_factor": factors[0] if len(factors) == 1 else factors,
        },
        "fingertips": [r for r in (fingertip_record(c) for c in p.contacts) if r is not None],
        "warnings": warnings,
    }
    if p.uncertainty:
        record["uncertainty"] = _f_tree(p.uncertainty)
    if not solution.has_point:  # optimal or feasible: a verified point
        return record
    W = solution.wrenches_local
    cached = solution.__dict__.get("_holding_margin")
    if cached is None:  # to_dict is called several times per CLI answer; solve once
        cached = (friction_margin(p, W), load_margin(p, W, solution.scale))
        object.__setattr__(solution, "_holding_margin", cached)
    s_mu, s_w = cached
    record["holding_margin"]["friction"] = json_value(s_mu)
    record["holding_margin"]["load"] = json_value(s_w)
    if s_mu <= NO_MARGIN:
        warnings.append(
            f"no friction margin (x{s_mu:.4g}): the least forces that hold; set [problem] "
            "friction_safety_factor (e.g. 1.2) before sending them to a robot"
        )
    if s_w <= NO_MARGIN:
        warnings.append(f"no load margin (x{s_w:.4g}): a larger load slips at these normal forces")
    for i, c in enumerate(p.contacts):
        if c.fingertip is None:
            continue
        fz = float(np.max(W[:, i, 2]))
        a = c.wrench_model.half_width(fz) if fz > 0.0 else None
        ratio = None if a is None else a / c.fingertip.radius
        if ratio is not None and ratio > MEASURED_PATCH_RATIO:
            warnings.append(
                f"{c.name}: the patch grows to a/R = {ratio:.2f} at {fz:.3g} N, "
                f"past the measured range of the law (a/R <= {MEASURED_PATCH_RATIO:g}); "
                "a larger or harder fingertip keeps it inside"
            )
    warnings += patch_wrench_warnings(p, W)
    return record


#: A wrench counts as outside the rectangle's contact wrench cone beyond this fraction of
#: ``b f_z`` [N·m] (solver noise stays far below it).
PATCH_WRENCH_TOLERANCE = 1e-6


def patch_wrench_warnings(problem: Any, W: Any) -> list[str]:
    """Hemicylinder contacts whose wrench no pressure on their rectangle gives.

    The worst load case of each contact is checked with
    :func:`grasp.contact.patch.rectangle_wrench_excess` (the rectangle ``2a(f_z) × 2b``
    with the contact's friction μ, before any safety factor). The solvers keep their answers
    inside that cone (the hemicylinder's wrench set has its coupling rows, theory §4-5), so
    this names wrenches made otherwise: a solution built from wrenches of another model or
    by hand, which may ask for torsion with the centre of pressure at the patch's end, a
    wrench no real or simulated tip applies.
    """
    from grasp.contact.patch import rectangle_wrench_excess

    out = []
    for i, c in enumerate(problem.contacts):
        b = getattr(c.wrench_model, "half_length", None)
        if b is None or c.fingertip is None:
            continue
        worst, case = 0.0, 0
        for k in range(W.shape[0]):
            w = W[k, i]
            fz = float(w[2])
            if fz <= 0.0:
                continue
            a = c.wrench_model.half_width(fz)
            excess = rectangle_wrench_excess(w, a, b, c.friction) / (b * fz)
            if excess > worst:
                worst, case = excess, k
        if worst > PATCH_WRENCH_TOLERANCE:
            w = W[case, i]
            out.append(
                f"{c.name} (load case {case}): no pressure on its patch gives this wrench, "
                f"even with the full friction mu = {c.friction:.3g}: its torsion "
                f"m_z = {w[5] * 1e3:.3g} mN*m with tipping moments m_x = {w[3] * 1e3:.3g}, "
                f"m_y = {w[4] * 1e3:.3g} mN*m lies outside the rectangle's contact wrench "
                f"cone by {worst:.2g} b f_z (torsion with the pressure's centre near a corner); "
                "a real or simulated tip rolls or turns instead"
            )
    return out


def _f_tree(x: Any) -> Any:
    from grasp.solvers._json import json_value

    if isinstance(x, dict):
        return {str(k): _f_tree(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_f_tree(v) for v in x]
    if isinstance(x, str):
        return x
    return json_value(x)
