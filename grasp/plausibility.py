"""Plausibility checks: legal values that are almost certainly mistakes.

The library works in SI units, so the commonest slip is a size typed in millimetres where
metres are meant (``Hemisphere(radius=10)`` for a 10 mm tip). The checks here turn such
values into a :class:`grasp.errors.PlausibilityWarning` that gives the value, the reason
and the likely fix, or into a :class:`grasp.errors.ValidationError` where the value is
certainly wrong (a fingertip larger than 1 m).

| what | warning | error |
|---|---|---|
| fingertip radius or length | above 0.1 m or below 0.1 mm | above 1 m |
| measured patch half-widths (a fit) | above 0.1 m or all below 0.1 mm | above 1 m |
| external force / moment of a load | above 1e4 N / 1e3 N·m | |
| object size (radius, height, edge) | | above 10 m |
| contact point from the object's origin (object size) | above 1 m | |
| patch at a solution | half-width beyond the fingertip's radius | |
| fitted power law | γ ≤ 0, rms residual above the mean half-width | |

Only numpy-free Python runs here, so importing this module costs nothing.
"""

from __future__ import annotations

import functools
import logging
import math
import warnings
from collections.abc import Callable, Iterable
from typing import Any

from grasp.errors import PlausibilityWarning, ValidationError

_log = logging.getLogger("grasp.solvers")

#: Above this a fingertip size [m] is certainly wrong (an error).
TIP_SIZE_ERROR = 1.0
#: Above this a fingertip size [m] is implausible (a warning): robot fingertips are mm-cm.
TIP_SIZE_HIGH = 0.1
#: Below this a size [m] is implausible: the power laws are measured on 7.6 mm fingertips.
SIZE_LOW = 1e-4
#: External force [N] above which a load is implausible for a hand.
LOAD_FORCE_HIGH = 1e4
#: External moment [N·m] above which a load is implausible for a hand.
LOAD_MOMENT_HIGH = 1e3


def warn(message: str, stacklevel: int = 3) -> None:
    """Issue a :class:`PlausibilityWarning` (pointing at the caller's caller)."""
    warnings.warn(message, PlausibilityWarning, stacklevel=stacklevel)


def _mm_hint(value: float, high: float = TIP_SIZE_HIGH) -> str:
    """``"; did you mean mm? 10 mm = 0.01 m"`` when ``value`` read as mm is a plausible size.

    Plausible: from 1 mm to ``high`` [m] (a fingertip: 100 mm; an object: 1 m).
    """
    if 1e-3 <= value * 1e-3 <= high:  # read as mm, a plausible size
        return f"; did you mean mm? {value:g} mm = {value * 1e-3:g} m"
    return ""


#: Above this an object size [m] (radius, height, box edge) is certainly wrong (an error):
#: no hand holds a 10 m object, and a size typed in millimetres lands here.
OBJECT_SIZE_ERROR = 10.0
#: Largest object size [m] a size typed in millimetres is read as (for the hint).
OBJECT_SIZE_HIGH = 1.0


def object_size(name: str, value: float) -> None:
    """Check an object size [m] (a sphere's or cylinder's radius, a height, a box edge).

    Raises:
        ValidationError: ``value`` > 10 m (certainly not an object a hand holds; the message
            asks "did you mean mm?" when it fits).
    """
    if value > OBJECT_SIZE_ERROR:
        raise ValidationError(
            name,
            value,
            f"an object size in metres, at most {OBJECT_SIZE_ERROR:g} m",
            detail=f"grasp works in SI units{_mm_hint(value, OBJECT_SIZE_HIGH)}",
        )


def object_mm_hint(obj: Any) -> str:
    """A "did you mean mm?" note for an object whose largest size is above 1 m, or "".

    ``obj`` is a :class:`grasp.geometry.objects.GraspObject` (its ``radius``, ``height``
    or ``size`` [m] are read).
    """
    sizes = [(k, float(getattr(obj, k))) for k in ("radius", "height") if hasattr(obj, k)]
    sizes += [(f"size[{i}]", float(v)) for i, v in enumerate(getattr(obj, "size", ()))]
    if not sizes:
        return ""
    name, value = max(sizes, key=lambda kv: kv[1])
    if value > OBJECT_SIZE_HIGH and _mm_hint(value, OBJECT_SIZE_HIGH):
        return f"; the object's {name} is {value:g} m{_mm_hint(value, OBJECT_SIZE_HIGH)}"
    return ""


def tip_size(name: str, value: float) -> None:
    """Check a fingertip size [m] (radius or length).

    Raises:
        ValidationError: ``value`` > 1 m (certainly not a fingertip; the message asks
            "did you mean mm?" when it fits).

    Warns:
        PlausibilityWarning: ``value`` > 0.1 m or < 0.1 mm.
    """
    if value > TIP_SIZE_ERROR:
        raise ValidationError(
            name,
            value,
            f"a fingertip size in metres, at most {TIP_SIZE_ERROR:g} m",
            detail=f"grasp works in SI units{_mm_hint(value)}",
        )
    if value > TIP_SIZE_HIGH:
        warn(
            f"{name} = {value:g} m is a very large fingertip (above {TIP_SIZE_HIGH:g} m); "
            f"sizes are in metres{_mm_hint(value)}",
            stacklevel=5,
        )
    elif value < SIZE_LOW:
        warn(
            f"{name} = {value:g} m is below {SIZE_LOW * 1e3:g} mm; the power laws are "
            "measured on 7.6 mm fingertips and do not extend that far (sizes are in metres)",
            stacklevel=5,
        )


def patch_data(max_half_width: float, unit_hint: str = "") -> list[str]:
    """Check measured half-widths [m] of a fit; return the warnings' messages.

    Raises:
        ValidationError: a half-width > 1 m.
    """
    hint = unit_hint or f"sizes are in metres{_mm_hint(max_half_width)}"
    if max_half_width > TIP_SIZE_ERROR:
        raise ValidationError(
            "a",
            max_half_width,
            f"patch half-widths in metres, at most {TIP_SIZE_ERROR:g} m",
            detail=hint,
        )
    if max_half_width > TIP_SIZE_HIGH:
        return [
            f"the largest half-width is {max_half_width:g} m, above {TIP_SIZE_HIGH:g} m for "
            f"a fingertip's contact patch; {hint}"
        ]
    if max_half_width < SIZE_LOW:
        return [
            f"every half-width is below {SIZE_LOW * 1e3:g} mm (largest {max_half_width:g} m); "
            "sizes are in metres"
        ]
    return []


def fit_result(gamma: float, rms: float, mean_half_width: float) -> list[str]:
    """Messages for a fitted power law that cannot be a fingertip's: γ ≤ 0, a bad fit."""
    out = []
    if gamma <= 0.0:
        out.append(
            f"fitted gamma = {gamma:.4g} <= 0: the widths do not grow with the force, which "
            "no soft fingertip does (Eq. 1, Eq. 18); check the columns' order and the data"
        )
    if rms > mean_half_width:
        out.append(
            f"the rms residual {rms:.3g} m is larger than the mean half-width "
            f"{mean_half_width:.3g} m: the power law does not describe these data"
        )
    return out


def load(external_wrenches: Iterable[Iterable[float]]) -> None:
    """Warn on external wrenches [N, N·m] beyond what a hand can hold."""
    for k, w in enumerate(external_wrenches):
        w = [float(x) for x in w]
        force = math.sqrt(sum(x * x for x in w[:3]))
        moment = math.sqrt(sum(x * x for x in w[3:]))
        if force > LOAD_FORCE_HIGH:
            warn(
                f"load case {k}: external force {force:.4g} N is above {LOAD_FORCE_HIGH:g} N, "
                "implausible for a hand (forces are in N, masses in kg)",
                stacklevel=5,
            )
        if moment > LOAD_MOMENT_HIGH:
            warn(
                f"load case {k}: external moment {moment:.4g} N·m is above "
                f"{LOAD_MOMENT_HIGH:g} N·m, implausible for a hand (moments are in N·m)",
                stacklevel=5,
            )


#: Contact points farther than this from the object's origin [m] are implausible for a hand.
REACH_HIGH = 1.0


def reach(points: Iterable[Iterable[float]], origin: Iterable[float]) -> None:
    """Warn when a contact point is more than 1 m from the object's origin [m].

    Contacts lie on the object's surface, so this catches objects (and contact points)
    whose sizes were typed in millimetres.
    """
    o = [float(x) for x in origin]
    far = 0.0
    for p in points:
        far = max(far, math.dist([float(x) for x in p], o))
    if far > REACH_HIGH:
        warn(
            f"a contact point is {far:g} m from the object's origin, more than {REACH_HIGH:g} m: "
            f"too large for a hand's object; lengths are in metres{_mm_hint(far)}",
            stacklevel=5,
        )


def solution(sol: Any) -> None:
    """Warn where a solution's patch outgrows its fingertip (the law is extrapolated).

    A hemisphere's disk radius or a hemicylinder's half-width above the fingertip's radius R
    means the load (typically a torsion) needs a patch larger than the fingertip has. The
    patch grows with the normal force, so each contact is checked at its largest normal
    force over the load cases only (this runs after every ``grasp.solve``: it reads the
    wrench array instead of building the per-contact results).
    """
    W = getattr(sol, "wrenches_local", None)
    if W is None or getattr(sol, "status", None) not in ("optimal", "feasible"):
        return  # no verified point (Solution.has_point)
    contacts = sol.problem.contacts
    F = W[:, :, 2].tolist()  # (K, k) normal forces, plain floats for a handful of contacts
    one = F[0] if len(F) == 1 else None
    for i, contact in enumerate(contacts):
        tip = contact.fingertip
        if tip is None:
            continue
        if one is not None:  # one load case
            fz, k = one[i], 0
        else:
            col = [row[i] for row in F]
            fz = max(col)
            k = col.index(fz)  # the load case of its largest force
        a = contact.wrench_model.half_width(fz)
        if a is None or a <= tip.radius:
            continue
        warn(
            f"contact {contact.name!r} (load case {k}): the patch half-width "
            f"{a * 1e3:.4g} mm at N = {fz:.4g} N exceeds the "
            f"fingertip radius R = {tip.radius * 1e3:.4g} mm; the load needs a patch "
            "larger than the fingertip, where the power law does not hold",
            stacklevel=4,
        )


#: Rows named in a batch's patch-outgrows-fingertip warning (the count is always given).
BATCH_ROWS_NAMED = 5


def _outgrow_force(model: Any, radius: float, top: float) -> float | None:
    """A force [N] below which ``model``'s patch half-width is at most ``radius``.

    None when it does not exceed ``radius`` up to ``top`` (half-widths never shrink as the
    normal force grows; bisection to 1e-12 relative, callers check the rows above it).
    """
    a = model.half_width(top)
    if a is None or a <= radius:
        return None
    lo, hi = 0.0, top
    while hi - lo > 1e-12 * top:
        mid = 0.5 * (lo + hi)
        if model.half_width(mid) > radius:
            hi = mid
        else:
            lo = mid
    return lo


def _outgrown_text(c: Any, a: float, fz: float) -> str:
    return (
        f"contact {c.name!r} half-width {a * 1e3:.4g} mm at N = {fz:.4g} N > "
        f"R = {c.fingertip.radius * 1e3:.4g} mm"
    )


def _warn_batch(where: str, hits: dict[int, list[str]], n_rows: int) -> None:
    if not hits:
        return
    named = sorted(hits)[:BATCH_ROWS_NAMED]
    more = len(hits) - len(named)
    warn(
        f"{where}: in {len(hits)} of {n_rows} solved rows a patch outgrows its fingertip "
        "(the load needs a patch larger than the fingertip, where the power law does not "
        "hold): "
        + "; ".join(f"row {r}: " + ", ".join(hits[r]) for r in named)
        + (f"; and {more} more rows" if more else ""),
        stacklevel=5,  # the caller of solve_batch / solve_contact_sets
    )


def batch(where: str, contacts: Any, W: Any, rows: Any) -> None:
    """One warning for a batch whose patches outgrow their fingertips (:func:`solution`).

    Args:
        where: The function's name, for the message.
        contacts: The contacts (fingertips and models) shared by every row.
        W: Local wrenches (n, K, k, 6) [N, N·m].
        rows: Indices (an integer array) of the rows with a verified point (optimal or
            feasible).

    Vectorised over the rows: per contact, one bisection for the force where its patch
    reaches the fingertip's radius, then only the rows above it are looked at.
    """
    if len(rows) == 0 or all(c.fingertip is None for c in contacts):
        return
    top = W[..., 2][rows].max(axis=1)  # (rows, k): each contact's largest force per row
    hits: dict[int, list[str]] = {}
    for i, c in enumerate(contacts):
        tip = c.fingertip
        if tip is None:
            continue
        col = top[:, i]
        f_star = _outgrow_force(c.wrench_model, tip.radius, float(col.max()))
        if f_star is None:
            continue
        for j in (col > f_star).nonzero()[0].tolist():  # only the rows above it
            fz = float(col[j])
            a = c.wrench_model.half_width(fz)
            if a is not None and a > tip.radius:
                hits.setdefault(int(rows[j]), []).append(_outgrown_text(c, a, fz))
    _warn_batch(where, hits, len(rows))


def batch_solutions(where: str, solutions: list) -> None:
    """:func:`batch` for a list of solutions of any structures (one warning for all)."""
    hits: dict[int, list[str]] = {}
    n_rows = 0
    for r, sol in enumerate(solutions):
        if not getattr(sol, "has_point", False):
            continue
        n_rows += 1
        contacts = sol.problem.contacts
        F = sol.wrenches_local[:, :, 2].max(axis=0).tolist()
        for c, fz in zip(contacts, F, strict=True):
            if c.fingertip is None:
                continue
            a = c.wrench_model.half_width(fz)
            if a is not None and a > c.fingertip.radius:
                hits.setdefault(r, []).append(_outgrown_text(c, a, fz))
    _warn_batch(where, hits, n_rows)


def checks_solution(solve: Callable[..., Any]) -> Callable[..., Any]:
    """Decorate a solver entry point: check its result with :func:`solution` and log it.

    What the solver decided (method, status, iterations, time, message) is logged on the
    ``grasp.solvers`` logger at INFO level, which ``grasp -v`` shows.
    """

    @functools.wraps(solve)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        sol = solve(*args, **kwargs)
        if _log.isEnabledFor(logging.INFO):
            p = sol.problem
            method = kwargs.get("method", args[1] if len(args) > 1 else "auto")
            _log.info(
                "solve %r: %d contacts (%s), %d load case(s), method %s -> %s: %s after %d "
                "iteration(s), %.3g ms%s",
                getattr(p, "name", "") or "problem",
                len(p.contacts),
                "convex" if p.convex else "variable patches",
                p.n_cases,
                method,
                sol.solver,
                sol.status,
                sol.iterations,
                1e3 * (sol.build_time + sol.solve_time),
                f"; {sol.message}" if sol.message else "",
            )
        solution(sol)
        return sol

    return wrapper
