"""Exact variable patches by sequential convex programming with feasible iterates (THEORY §5).

The power-law soft finger ``‖(f_t, m_z/e(f_z))‖ ≤ μ f_z`` and the hemicylinder are not
convex. With the scaled torsion ``t = m_z/ē``, ``ē = e(f̄)`` the arm at the current normal
force ``f̄``, and a lower bound of the arm ``e(f) ≥ ē (f/f̄)^g`` (0 ≤ g < 1/2), the exact
limit surface is implied by (docs/solvers.md)

    ‖f_t‖² f^−(1−2g) f̄^−2g  +  t²/f  ≤  μ² f^(1+2g) f̄^−2g.                     (1)

Two bounds, each tight at ``f = f̄`` with the same gradient, give a convex restriction with
second-order cones only:

- weighted AM–GM, ``x^−s ≤ (1−s) + s/x`` for ``x = f/f̄`` and ``s = 1−2g``:
  ``f^−(1−2g) f̄^−2g ≤ 2g/f̄ + (1−2g)/f``;
- the right side of (1) is convex in ``f``, so its tangent at ``f̄`` is a lower bound:
  ``μ² f^(1+2g) f̄^−2g ≥ μ²((1+2g) f − 2g f̄)``.

Hence the restriction (two second-order cones, ``"ccp"`` in :mod:`grasp.solvers.conic`)

    2g ‖f_t‖²/f̄ + w ≤ μ²((1+2g) f − 2g f̄),      w f ≥ (1−2g)‖f_t‖² + t².       (2)
 Every point of (2) satisfies (1), hence the
exact model: **every iterate is feasible** for the exact model. The previous iterate
satisfies (2) (both bounds are tight at ``f̄``), so the objective never increases, and at
a fixed point the restriction has the exact constraint's value and gradient: the limit is
a KKT point of the exact problem (the convex-concave procedure). With ``g = 0``, (2) is
the fixed patch ``‖(f_t, t)‖ ≤ μ f`` exactly, and with ``g = 0`` and no torsion it is the
point contact; so the frozen-patch start, the point-contact holds and every step share
one program structure and are loaded with value-only updates. (The first version used a
generalised power cone for ``‖f_t‖² f^−(1−2g)``; it needs the same number of steps, and
each took about twice as long in Clarabel.)

- Power law: ``e = c_k c f^γ`` so ``g = γ`` and the bound is exact.
- Hemicylinder: ``e(f) = b·ratio(a(f)/b)``; ``ln e`` is convex in ``ln f``, so the tangent
  in log-log axes, slope ``g = d ln e / d ln f`` at ``f̄``, is a lower bound. Tipping
  ``|m_y| ≤ a(f) f = c f^(1+γ)`` (convex right side) is replaced by its tangent
  ``c f̄^γ((1+γ) f - γ f̄)``; ``|m_x| ≤ b f`` is convex and kept.
- A contact whose normal force has dropped to (almost) zero is held as a point contact
  (``m = 0``, ``‖f_t‖ ≤ μ f``), which is exact-feasible and first-order exact there (the
  torsion capacity grows as ``f^(1+γ)``).

The first iterate comes from the fixed-patch program at a reference force (cheap, not
exact); if the first restriction is infeasible, the conservative restriction "hold
``e = e(f_lo)`` with ``f ≥ f_lo``" supplies a feasible start. Infeasibility is certified
by outer approximations (:func:`grasp.solvers.clarabel.certify_infeasible`): torsion
unlimited, then every patch frozen at its size at the largest force it can carry.

Programs can be kept between solves in a :class:`ProgramCache` (one program per
structure; a program is checked out while a solve uses it, so one cache can serve several
threads).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import threading
import time
from collections import OrderedDict
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp.contact.models import HemicylinderPatch, PowerLawPatch
from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic, polish
from grasp.solvers.clarabel import (
    INFEASIBLE_STATUSES,
    SOLVED_STATUSES,
    ClarabelProgram,
    RawResult,
    certify_infeasible,
    convex_spec,
    finish,
    force_cap,
    frozen_spec,
)
from grasp.solvers.conic import ContactSpec, Geometry
from grasp.solvers.solution import Solution, objective_value, residuals

#: A contact whose normal force is below this fraction of the problem's force scale is held
#: as a point contact in the next step.
POINT_MODE_FRACTION = 1e-7

#: ... or below this fraction of the largest normal force of its load case: its torsion
#: capacity (∝ f^(1+γ)) is then negligible, and the restriction lets it drop to zero at once.
POINT_MODE_RELATIVE = 1e-4

#: A contact shrinking below this fraction of the largest force is tried as a point contact.
TRIAL_POINT_RELATIVE = 0.05

#: ... when its force fell below this factor of the previous iterate's in one step.
SHRINK_FACTOR = 0.99

#: A restricted program that stalls (Clarabel cannot solve it to tolerance) after a
#: decrease below this fraction of the objective ends the method as converged: the
#: programs are solved to a relative gap of 1e-9, so smaller decreases are at their noise.
SOLVER_FLOOR = 1e-8

#: Evaluations of the linearisation point's map used by the extrapolation (Anderson).
ANDERSON_MEMORY = 4

#: Most subsets of variable patches held as point contacts in the fallback inner
#: approximations (:func:`_inner_problems`).
MAX_POINT_SUBSETS = 16

#: Largest exponent g of the restriction (it needs g < 1/2).
MAX_SLOPE = 0.5 - 1e-9

#: Clarabel settings of the restricted programs (every accepted iterate is checked against
#: the exact model anyway).
SEQUENTIAL_SETTINGS: dict[str, Any] = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}


#: Clarabel tolerances of the frozen-patch start: its point is only a linearisation point
#: (not an iterate), so it needs no more accuracy than the restriction's first step uses.
START_SETTINGS: dict[str, Any] = {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-7}


def frozen_guess_spec(model: Any, f_ref: float) -> ContactSpec:
    """The variable patch frozen at ``f_ref`` [N], in the restriction's form (``g = 0``).

    Not exact (a starting guess): the fixed patch ``‖(f_t, m_z/e(f_ref))‖ ≤ μ f``, with the
    hemicylinder's ``|m_y| ≤ a(f_ref) f``.
    """
    if model.convex:
        return convex_spec(model)
    e = model.torsion_arm(f_ref)
    if isinstance(model, HemicylinderPatch):
        b = model.half_length
        return ContactSpec(
            "ccp", arm=e, tip_x=b, tip_y=b, tip_slope=model.half_width(f_ref) / b, fbar=f_ref
        )
    return ContactSpec("ccp", arm=e, fbar=f_ref)


def point_spec(model: Any, floor: float) -> ContactSpec:
    """A variable patch held as a point contact (m = 0), exact-feasible for every patch."""
    if model.convex:
        return convex_spec(model)
    b = model.half_length or 0.0
    slope = model.gamma if isinstance(model, PowerLawPatch) else 0.25
    return ContactSpec("ccp", tip_x=b, fbar=floor, slope=min(slope, MAX_SLOPE), point_mode=True)


def restriction_spec(model: Any, fbar: float, floor: float) -> ContactSpec:
    """The restriction (2) of the module docstring at ``f̄ = fbar`` [N].

    Every point of it is feasible for the exact model, and it is tight at ``f̄``; at or
    below ``floor`` [N] the contact is held as a point contact (:func:`point_spec`).
    """
    if model.convex:
        return convex_spec(model)
    if fbar <= floor:
        return point_spec(model, floor)
    e = model.torsion_arm(fbar)
    if isinstance(model, PowerLawPatch):
        return ContactSpec("ccp", arm=e, fbar=fbar, slope=min(model.gamma, MAX_SLOPE))
    g = model.gamma
    b = model.half_length
    kappa = model.fingertip.law.c * fbar**g / b
    return ContactSpec(
        "ccp",
        arm=e,
        tip_x=b,
        tip_y=b,
        tip_slope=kappa * (1.0 + g),
        tip_offset=-kappa * g * fbar,
        fbar=fbar,
        slope=min(model.arm_log_slope(fbar), MAX_SLOPE),
    )


class Restrictions:
    """The restriction (2) of every contact and load case as conic spec arrays, vectorised.

    :meth:`arrays` gives what :func:`grasp.solvers.conic.spec_arrays` gives for the specs
    ``restriction_spec(model_i, max(F[k, i], 0), small[k])``, without making them: power-law
    patches in a few numpy expressions, other variable patches (hemicylinders) per contact,
    convex contacts as constants.

    Args:
        models: The contacts' models.
        n_cases: Number of load cases K.
        force_scale: The program's force scale [N] (the constant of point-mode cones).
    """

    def __init__(self, models: list, n_cases: int, force_scale: float) -> None:
        self.models = list(models)
        self.K = n_cases
        self.force_scale = float(force_scale)
        self.variable_index = [i for i, m in enumerate(models) if not m.convex]
        self.other = [
            i for i, m in enumerate(models) if not m.convex and not isinstance(m, PowerLawPatch)
        ]
        template = [restriction_spec(m, 1.0, 0.0) for m in models]
        base = conic.spec_arrays([template] * n_cases, self.models, self.force_scale)
        self._S0, self._C0 = base["S"], base["coef"]
        # per power-law contact: (index, c_k c, γ, μ², μ²(1+2g), √(2g), √(1−2g), 2g μ²)
        self._power = []
        for i, m in enumerate(models):
            if isinstance(m, PowerLawPatch):
                g2 = 2.0 * min(m.gamma, MAX_SLOPE)
                mu2 = m.mu * m.mu
                self._power.append(
                    (
                        i,
                        m.coefficient,
                        m.gamma,
                        mu2,
                        mu2 * (1.0 + g2),
                        math.sqrt(g2),
                        math.sqrt(max(1.0 - g2, 0.0)),
                        mu2 * g2,
                    )
                )

    def arrays(
        self, F: NDArray[np.float64], small: list[float]
    ) -> tuple[dict[str, NDArray[np.float64]], tuple[bool, ...]]:
        """Spec arrays at linearisation forces ``F`` (K, k) [N], and the point-mode pattern.

        ``small`` (K values) [N]: a variable patch at or below it is held as a point
        contact. The pattern has one entry per load case and variable patch. (Plain floats:
        with a handful of contacts this is several times faster than numpy expressions.)
        """
        S = self._S0.copy()
        C = self._C0.copy()
        fs = self.force_scale
        rows = F.tolist()
        point: list[bool] = []
        for kk in range(self.K):
            row, sm = rows[kk], small[kk]
            for i, coef, gam, mu2, a, r, q, t in self._power:
                f = row[i] if row[i] > 0.0 else 0.0
                if f <= sm:
                    S[kk, i, 5] = 0.0
                    C[:5, kk, i] = (mu2, 0.0, 1.0, fs, fs)
                else:
                    S[kk, i, 5] = coef * f**gam
                    C[:5, kk, i] = (a, r, q, f - t * f, f + t * f)
            for i in self.other:
                m = self.models[i]
                f = row[i] if row[i] > 0.0 else 0.0
                spec = restriction_spec(m, f, sm)
                one = conic.spec_arrays([[spec]], [m], fs)
                S[kk, i] = one["S"][0, 0]
                C[:, kk, i] = one["coef"][:, 0, 0]
            point.extend((row[i] if row[i] > 0.0 else 0.0) <= sm for i in self.variable_index)
        return {"S": S, "coef": C}, tuple(point)


class ProgramCache:
    """Conic programs kept between sequential solves, one per structure (LRU).

    A solve checks a program out (no other solve can use it meanwhile) and puts it back
    when done, so one cache can serve several threads; the lock guards only the table.
    A reused solver keeps Clarabel's equilibration of the first problem it was built
    for, so where an optimum is not unique the wrenches may differ (on the optimal face)
    from those of a fresh program; every result is checked against the exact models.

    Args:
        maxsize: Largest number of programs kept.
    """

    def __init__(self, maxsize: int = 8) -> None:
        self.maxsize = int(maxsize)
        self._programs: OrderedDict[tuple, list[ClarabelProgram]] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def take(
        self,
        problem: GraspProblem,
        specs: list,
        settings: dict[str, Any] | None,
        geometry: Geometry | None = None,
    ) -> ClarabelProgram:
        """A program loaded with ``problem`` and ``specs`` (reused if one is free).

        ``geometry`` (the problem's, if already computed) only saves time.
        """
        key = (conic.structure_key(problem, specs), _settings_key(settings))
        with self._lock:
            free = self._programs.get(key)
            prog = free.pop() if free else None
            if prog is not None:
                self.hits += 1
            else:
                self.misses += 1
        if prog is None:
            return ClarabelProgram(problem, specs, settings=settings, geometry=geometry)
        prog.update(problem, specs, geometry=geometry)
        return prog

    def give(self, prog: ClarabelProgram, settings: dict[str, Any] | None) -> None:
        """Put ``prog`` back for later solves."""
        key = (prog.structure.key, _settings_key(settings))
        with self._lock:
            self._programs.setdefault(key, []).append(prog)
            self._programs.move_to_end(key)
            while sum(len(v) for v in self._programs.values()) > self.maxsize:
                oldest = next(iter(self._programs))
                self._programs[oldest].pop(0)
                if not self._programs[oldest]:
                    del self._programs[oldest]


def _settings_key(settings: dict[str, Any] | None) -> tuple:
    return tuple(sorted((settings or {}).items()))


def solve_sequential(problem: GraspProblem, **options: Any) -> Solution:
    """Sequential conic programs, then the global check of co-located patches.

    :func:`solve_sequential_local` gives a local answer; where variable patches are
    co-located, :func:`grasp.solvers.global_check.concentrate_colocated` re-solves with
    the force concentrated on each (same options) and keeps the best verified answer.

    Args:
        problem: The problem.
        options: Those of :func:`solve_sequential_local`.
    """
    from grasp.solvers.global_check import concentrate_colocated

    sol = solve_sequential_local(problem, **options)
    return concentrate_colocated(
        problem,
        sol,
        lambda p: solve_sequential_local(p, **options),
        options.get("check_tol", 1e-7),
    )


def solve_sequential_local(
    problem: GraspProblem,
    *,
    max_iter: int = 100,
    rtol: float = 1e-9,
    accelerate: bool = True,
    check_tol: float = 1e-7,
    settings: dict[str, Any] | None = None,
    cache: ProgramCache | None = None,
    newton: bool = True,
) -> Solution:
    """Solve a problem with variable patches (or any models) by sequential conic programs.

    Args:
        problem: The problem; convex contacts enter exactly, variable patches by (2).
        max_iter: Largest number of conic programs.
        rtol: Stop when the estimated distance of the objective to its limit (the last
            decrease times ``rate/(1 - rate)``, the rate from the force residuals and the
            last two decreases) is below ``rtol·max(1, |objective|)``.
        accelerate: Try an extrapolated linearisation point (Anderson, from the last
            evaluations of ``f̄ ↦ f*(f̄)``); kept only when it lowers the objective.
        check_tol: Tolerance [N] of the final exact check.
        settings: Clarabel settings (see :data:`grasp.solvers.clarabel.DEFAULT_SETTINGS`).
        cache: A :class:`ProgramCache` to reuse programs across solves (default: a program
            made for this solve).
        newton: Try the Newton polish of the exact KKT system
            (:mod:`grasp.solvers.polish`) from the frozen-patch start, and once more from
            the first restricted step; a certified point ends the solve. Problems outside
            the polish's scope, and guesses it cannot certify, go on with the sequential
            steps.

    Returns:
        A :class:`Solution`; ``iterations`` counts every conic program solved,
        ``extras["objective_history"]`` the objective after each accepted step and
        ``extras["converged"]`` whether the stopping test was met (an "optimal" result that
        was not converged says so in ``message``); ``extras["newton"]`` describes the
        polish when it ended the solve (iterations, active-set rounds, KKT residual,
        released contacts), else None.
    """
    t_start = time.perf_counter()
    settings = {**SEQUENTIAL_SETTINGS, **(settings or {})}
    models = problem.models
    K = problem.n_cases
    geometry = Geometry.of(problem)
    scale = conic.force_scale_of(problem, geometry)
    floor = POINT_MODE_FRACTION * scale
    solve_t = 0.0
    n_solves = 0
    history: list[float] = []
    held: list[ClarabelProgram] = []
    retries = 0  # non-improving steps retried without a point-contact switch

    def program(p: GraspProblem, specs: list, settings_=None) -> ClarabelProgram:
        """The program of ``specs`` (one per structure for this solve, maybe from the cache).

        ``settings_``: its Clarabel settings (default: the solve's).
        """
        settings_ = settings if settings_ is None else settings_
        key = conic.structure_key(p, specs)
        for prog_ in held:
            if prog_.structure.key == key:
                if prog_.problem is p:
                    prog_.update(specs=specs)
                else:
                    prog_.update(p, specs, geometry=geometry if p is problem else None)
                if prog_.settings != settings_:
                    prog_.set_settings(settings_)
                return prog_
        geo = geometry if p is problem else None
        prog_ = (
            cache.take(p, specs, settings_, geo)
            if cache is not None
            else ClarabelProgram(p, specs, settings=settings_, geometry=geo, key=key)
        )
        held.append(prog_)
        return prog_

    def usable(prog_: ClarabelProgram, raw_: RawResult) -> bool:
        """Solved, or any status whose point passes the exact check.

        Such a point is a valid exact-feasible iterate even if the restricted program was
        not solved to tolerance.
        """
        if raw_.status in SOLVED_STATUSES:
            return True
        if raw_.status in INFEASIBLE_STATUSES or not np.all(np.isfinite(raw_.x)):
            return False
        return residuals(
            problem, prog_.wrenches(raw_.x), prog_.margin(raw_.x), check_tol, geometry
        ).ok

    def run(prog_: ClarabelProgram) -> RawResult:
        nonlocal solve_t, n_solves
        raw_ = prog_.solve()
        solve_t += raw_.solve_time
        n_solves += 1
        return raw_

    def done(
        status: str,
        W=None,
        s: float = 1.0,
        message: str = "",
        converged=False,
        newton_=None,
        only_if_found: bool = False,
    ) -> Solution | None:
        """The result; with ``only_if_found``, None (and the solve goes on) if not verified."""
        total = time.perf_counter() - t_start
        extras = {
            "objective_history": history,
            "conic_programs": n_solves,
            "converged": bool(converged),
            "point_switch_retries": retries,
            "newton": newton_,
        }
        common = {
            "solver": "sequential",
            "iterations": n_solves,
            "build_time": total - solve_t,
            "solve_time": solve_t,
            "extras": extras,
        }
        if status != "optimal":
            sol = Solution(problem, status, message, **common)
        else:
            sol = finish(problem, "Solved", W, s, check_tol=check_tol, geometry=geometry, **common)
            if only_if_found and not sol.found:
                return None
            if sol.found and not converged:
                # a verified point, but not a certified optimum: its own status, so that
                # a program reading only the status is not misled (issue 16)
                sol = dataclasses.replace(
                    sol,
                    status="feasible",
                    message=f"feasible but not converged after {n_solves} conic programs "
                    "(a verified exact-feasible point, maybe not stationary; try a larger "
                    "max_iter or method='ipopt')",
                )
        if cache is not None:
            for prog_ in held:
                cache.give(prog_, prog_.settings)
        return sol

    use_newton = newton and polish.applicable(problem)

    def polished(W_guess: NDArray[np.float64]) -> Solution | None:
        """The solve's result if the Newton polish from ``W_guess`` is certified and exact."""
        pol = polish.polish(problem, W_guess, geometry, checked=True)
        if pol is None:
            return None
        info = {
            "iterations": pol.newton_iterations,
            "rounds": pol.rounds,
            "kkt_residual": pol.kkt_residual,
            "released": [list(r) for r in pol.released],
        }
        history.append(float(pol.wrenches[:, :, 2].sum()))  # min_normal_force (its scope)
        sol = done("optimal", pol.wrenches, converged=True, newton_=info, only_if_found=True)
        if sol is None:
            history.pop()
        return sol

    def not_feasible(default: str) -> Solution:
        why = certify_infeasible(problem)
        if why is not None:
            return done("infeasible", message=why)
        return done("failed", message=default)

    # --- a starting point: the patches frozen at a reference force --------------------
    k = problem.n_contacts
    mu_min = min(m.mu for m in models)
    f_ref = scale / (k * mu_min)
    start = None
    start_settings = {**settings, **START_SETTINGS}
    # with the polish, the start is the plain fixed-patch program (one cone per contact,
    # about a quarter faster than the restriction's structure); the restricted steps then
    # get their own program if the polish cannot certify
    guess = frozen_spec if use_newton else frozen_guess_spec
    cap = force_cap(problem)
    while True:
        prog = program(problem, [guess(m, f_ref) for m in models], start_settings)
        raw = run(prog)
        if raw.status in SOLVED_STATUSES:
            start = prog.wrenches(raw.x)
            break
        # infeasible or not solved: a larger frozen patch may do, up to the forces the
        # infeasibility certificates consider (some grasps need a large squeeze before
        # the torsion capacity ∝ f^(1+γ) carries the load)
        if f_ref >= cap:
            break
        f_ref = min(f_ref * (10.0 if f_ref < 1e3 * scale else 100.0), cap)
    if start is None:
        return not_feasible(
            "no starting point: the frozen-patch programs failed up to "
            f"{f_ref:.3g} N, and no outer approximation proves the problem infeasible "
            "(try method='ipopt')"
        )
    if use_newton:
        sol = polished(start)
        if sol is not None:
            return sol

    point_relative = POINT_MODE_RELATIVE  # 0 once a switch to a point contact did not pay
    variable = np.array([not m.convex for m in models], dtype=bool)

    def ccp_specs(W: NDArray[np.float64], relative: float | None = None):
        relative = point_relative if relative is None else relative
        out = []
        for kk in range(K):
            small = max(floor, relative * float(np.max(W[kk, :, 2])))
            out.append(
                [
                    restriction_spec(m, max(float(W[kk, i, 2]), 0.0), small)
                    for i, m in enumerate(models)
                ]
            )
        return out

    restrictions = Restrictions(models, K, scale)

    def restriction_at(F: NDArray[np.float64], relative: float | None = None):
        """The restriction at normal forces ``F`` (K, k): spec arrays and point-mode pattern.

        The same program as :func:`ccp_specs`, vectorised.
        """
        relative = point_relative if relative is None else relative
        small = [max(floor, relative * top) for top in np.max(F, axis=1).tolist()]
        return restrictions.arrays(F, small)

    def shrinking(W_old, W_new) -> bool:
        """Whether a variable patch is shrinking towards release.

        Its force fell by SHRINK_FACTOR in one step, to below TRIAL_POINT_RELATIVE of the max.
        """
        for kk in range(K):
            top = float(np.max(W_new[kk, :, 2]))
            for i, m in enumerate(models):
                f0, f1 = float(W_old[kk, i, 2]), float(W_new[kk, i, 2])
                low = POINT_MODE_RELATIVE * top < f1 < TRIAL_POINT_RELATIVE * top
                if not m.convex and low and f1 < SHRINK_FACTOR * f0:
                    return True
        return False

    # --- the restricted steps --------------------------------------------------------
    y_first = start[:, :, 2].copy()  # linearisation point of the first restricted program
    if use_newton:
        prog = program(problem, ccp_specs(start))
    else:
        # the same structure as the frozen start (every variable patch is a "ccp" contact)
        prog.set_settings(settings)
        prog.update_arrays(restriction_at(start[:, :, 2])[0])
    raw = run(prog)
    if not usable(prog, raw):
        y_first = None
        # conservative restriction: e held at e(f_lo) with f ≥ f_lo, f_lo from the start
        W = None
        for bounded, points in _inner_problems(problem, start, floor, f_ref, cap):
            specs = [
                point_spec(m, floor)
                if i in points
                else frozen_guess_spec(m, c.normal_force_bounds[0])
                for i, (m, c) in enumerate(zip(models, bounded.contacts, strict=True))
            ]
            p_cons = program(bounded, specs)
            r_cons = run(p_cons)
            if r_cons.status in SOLVED_STATUSES:
                W = p_cons.wrenches(r_cons.x)
                break
        if W is None:
            return not_feasible(
                "no exact-feasible starting point was found, and no outer approximation "
                "proves the problem infeasible"
            )
        prog = program(problem, ccp_specs(W))
        raw = run(prog)
        if not usable(prog, raw):
            return done("failed", message=f"restricted program failed: {raw.status}")
    sign = -1.0 if problem.objective == "max_margin" else 1.0

    def cost_of(W_: NDArray[np.float64], s_: float) -> float:
        return sign * objective_value(problem, W_, s_)

    W = prog.wrenches(raw.x)
    s = prog.margin(raw.x)
    if use_newton:
        sol = polished(W)  # the first exact-feasible iterate: closer than the start
        if sol is not None:
            return sol
    cost = cost_of(W, s)
    history.append(sign * cost)
    converged = False

    def fz(W_: NDArray[np.float64]) -> NDArray[np.float64]:
        """Normal forces of the variable patches, flat (the linearisation point's space)."""
        return W_[:, variable, 2].ravel()

    def at(W_: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        out = W_.copy()
        out[:, variable, 2] = y.reshape(K, -1)
        return out

    # evaluations x = Φ(y) of the restriction's map (linearisation point -> normal forces),
    # with the point-contact pattern they were made with: the extrapolation's data
    evals: list[tuple[tuple, NDArray[np.float64], NDArray[np.float64]]] = []
    g_cur = None  # residual Φ(y) - y of the accepted iterate's linearisation point y
    if y_first is not None:
        y0 = y_first[:, variable].ravel()
        evals.append((restriction_at(start[:, :, 2])[1], y0, fz(W)))
        g_cur = fz(W) - y0
    last_dec: float | None = None
    n_steps = 0
    rescued = False

    def remaining_of(dec: float, g_new: NDArray[np.float64]) -> float:
        """Estimated distance of the new iterate's cost to the limit.

        The cost at a linearisation point y exceeds the limit by a quadratic form in
        y - f*, i.e. in the residual Φ(y) - y: it falls by r = ‖g_new‖²/‖g_cur‖² from the
        last iterate to the new one, and dec = (1 - r) · gap(last), so the new gap is
        dec · r / (1 - r). The quadratic model fails for a patch creeping towards zero
        force (the curvature of f^(1+γ) grows without bound there), so r is at least the
        ratio of the last two decreases when there is one. Without a previous residual:
        the decrease itself.
        """
        if g_cur is None or g_cur.size == 0:
            return dec
        n_old = float(g_cur @ g_cur)
        if n_old <= 0.0:
            return dec
        r = float(g_new @ g_new) / n_old
        if last_dec is not None and last_dec > 0.0:
            r = max(r, dec / last_dec)
        r = min(r, 0.99)
        return dec * r / (1.0 - r)

    while n_solves < max_iter:
        n_steps += 1
        tol = rtol * max(1.0, abs(cost))
        arrays, mode = restriction_at(W[:, :, 2])
        y_plain = fz(W)
        # an extrapolated linearisation point (Anderson type II on the fixed-point map of the
        # linearisation point): any f̄ gives a valid restriction, so its result is
        # exact-feasible; it is kept only if it lowers the cost
        if accelerate:
            run_ = []
            for ev in reversed(evals):
                if ev[0] != mode:
                    break
                run_.append(ev)
            run_.reverse()
            y_e = _anderson(run_, ANDERSON_MEMORY, 1e-9 * scale) if len(run_) >= 2 else None
            if y_e is not None:
                arrays_e, mode_e = restriction_at(at(W, y_e)[:, :, 2])
                if mode_e == mode:
                    prog.update_arrays(arrays_e)
                    raw = run(prog)
                    if usable(prog, raw):
                        W_try, s_try = prog.wrenches(raw.x), prog.margin(raw.x)
                        evals.append((mode, y_e, fz(W_try)))
                        c_try = cost_of(W_try, s_try)
                        if c_try < cost:
                            g_new = fz(W_try) - y_e
                            dec = cost - c_try
                            remaining = remaining_of(dec, g_new)
                            W, s, cost, g_cur, last_dec = W_try, s_try, c_try, g_new, dec
                            history.append(sign * cost)
                            if remaining <= tol:
                                converged = True
                                break
                            continue
                    if n_solves >= max_iter:
                        break
        prog.update_arrays(arrays)
        raw = run(prog)
        stalled = not usable(prog, raw) or cost_of(prog.wrenches(raw.x), prog.margin(raw.x)) > (
            cost + tol
        )
        if stalled and not rescued and n_solves < max_iter:
            # Clarabel stalled (e.g. InsufficientProgress) or lost accuracy: once per solve,
            # the same restriction in a fresh solver (its own equilibration)
            rescued = True
            fresh = ClarabelProgram(problem, ccp_specs(W), settings=settings, geometry=geometry)
            raw_f = run(fresh)
            if usable(fresh, raw_f):
                prog, raw = fresh, raw_f
        if not usable(prog, raw):
            # keep the last iterate: it is exact-feasible; it counts as converged only if
            # the last decrease was already at the restricted programs' accuracy
            converged = last_dec is not None and last_dec <= SOLVER_FLOOR * max(1.0, abs(cost))
            break
        W_new, s_new = prog.wrenches(raw.x), prog.margin(raw.x)
        c_new = cost_of(W_new, s_new)
        y_new, mode_new = y_plain, mode
        if c_new > cost + tol and n_solves < max_iter:
            # not an improvement: the restriction at W contains W unless a contact was
            # just switched to a point contact (dropping its torsion); retry without it
            plain, mode_plain = restriction_at(W[:, :, 2], 0.0)
            if mode_plain != mode:
                retries += 1
                point_relative = 0.0  # no more automatic switches (trials still run)
                prog.update_arrays(plain)
                raw = run(prog)
                if usable(prog, raw):
                    W_new, s_new = prog.wrenches(raw.x), prog.margin(raw.x)
                    c_new = cost_of(W_new, s_new)
                    mode_new = mode_plain
        evals.append((mode_new, y_new, fz(W_new)))
        if n_steps > 1 and shrinking(W, W_new) and n_solves < max_iter:
            # a contact creeping towards zero force: try holding it as a point contact,
            # which lets it drop at once (the restriction (2) only shrinks f geometrically)
            arrays_p, mode_p = restriction_at(W_new[:, :, 2], TRIAL_POINT_RELATIVE)
            prog.update_arrays(arrays_p)
            raw_p = run(prog)
            if usable(prog, raw_p):
                W_p, s_p = prog.wrenches(raw_p.x), prog.margin(raw_p.x)
                c_p = cost_of(W_p, s_p)
                y_p = fz(W_new)
                evals.append((mode_p, y_p, fz(W_p)))
                if c_p < c_new:
                    W_new, s_new, c_new, y_new = W_p, s_p, c_p, y_p
        dec = cost - c_new
        if dec < -tol:
            # still worse than the last iterate, after the retry without a point switch:
            # no evidence of convergence unless the increase is at the restricted programs'
            # accuracy (the linearisation point then reproduces itself: a fixed point to
            # solver accuracy); stop with the last iterate
            noise = SOLVER_FLOOR * max(1.0, abs(cost))
            converged = -dec <= noise and (last_dec is None or last_dec <= noise)
            break
        g_new = fz(W_new) - y_new
        dec = max(dec, 0.0)
        remaining = remaining_of(dec, g_new) if c_new <= cost else 0.0
        if c_new <= cost:
            W, s, cost, g_cur = W_new, s_new, c_new, g_new
            history.append(sign * cost)
        last_dec = dec
        if remaining <= tol:
            converged = True
            break
    if not converged and use_newton:
        # the steps stalled before their stopping test (e.g. at the programs' accuracy for
        # a grasp that needs a large squeeze): the polish from the last iterate may
        # certify it
        sol = polished(W)
        if sol is not None:
            return sol
    return done("optimal", W, s, converged=converged)


def _anderson(evals, memory: int, noise: float) -> NDArray[np.float64] | None:
    """Anderson (type II) estimate of the fixed point of ``y ↦ Φ(y)`` from evaluations.

    ``evals`` holds ``(mode, y_j, Φ(y_j))``; the last ``memory + 1`` are used. The estimate
    is kept within ``[x/2, 2x]`` of the last evaluation ``x``; None when the last residual
    is at the programs' noise (``noise`` [N]).
    """
    ev = evals[-(memory + 1) :]
    Y = np.array([e[1] for e in ev])
    X = np.array([e[2] for e in ev])
    G = X - Y
    g = G[-1]
    if float(np.max(np.abs(g), initial=0.0)) <= noise:
        return None
    dG = G[1:] - G[:-1]  # (m, n): rows are differences of residuals
    dX = X[1:] - X[:-1]
    # least squares min ‖g − dGᵀγ‖ by the normal equations (m ≤ ANDERSON_MEMORY, tiny),
    # with a relative ridge for nearly parallel differences
    M = dG @ dG.T
    M[np.diag_indices_from(M)] += 1e-9 * float(np.trace(M)) + 1e-300
    try:
        gamma = np.linalg.solve(M, dG @ g)
    except np.linalg.LinAlgError:
        return None
    y = X[-1] - gamma @ dX
    x = np.maximum(X[-1], 0.0)
    return np.clip(y, 0.5 * x, 2.0 * x)


def _inner_problems(
    problem: GraspProblem, start: NDArray[np.float64], floor: float, f_ref: float, cap: float
):
    """Problems whose conservative restriction ("e held at e(f_lo), f ≥ f_lo") is tried.

    First ``f_lo`` near the start's forces (factors 1, 2, 1/2, 4, 1/4 of their minimum),
    then every variable patch at a common ``f_lo`` growing geometrically from the frozen
    start's reference force ``f_ref`` to ``cap`` [N]: a feasible grasp whose patches need
    a larger squeeze is found there; then the same with some variable patches held as
    point contacts (no torsion, any force down to zero), for grasps where one patch must
    press hard and another lightly. Every point of these programs is exact-feasible.
    Yields ``(problem, indices held as point contacts)``.
    """
    none: frozenset[int] = frozenset()
    for factor in (1.0, 2.0, 0.5, 4.0, 0.25):
        yield _with_lower_bounds(problem, start, factor, floor), none
    variable = [i for i, c in enumerate(problem.contacts) if not c.wrench_model.convex]
    subsets = [none]
    for r in range(1, len(variable)):
        subsets += [frozenset(x) for x in itertools.combinations(variable, r)]
    for points in subsets[:MAX_POINT_SUBSETS]:
        f_lo = f_ref
        while f_lo <= cap:
            W = np.full_like(start, f_lo)
            yield _with_lower_bounds(problem, W, 1.0, floor, points), points
            f_lo *= 10.0


def _with_lower_bounds(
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
