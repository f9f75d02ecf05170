"""The sequential method as one small class: a state dataclass and one method per phase.

:func:`solve_sequential` makes a :class:`SequentialMethod` and runs its phases: the start
(:meth:`~SequentialMethod.start`), the Newton polish (:meth:`~SequentialMethod.polished`),
the first restricted step (:meth:`~SequentialMethod.first_step`), then restricted steps
(:meth:`~SequentialMethod.step`) with the extrapolated trial
(:meth:`~SequentialMethod.accelerated`), the point-contact trial and the stopping test
(:meth:`~SequentialMethod.remaining_of`). The restricted steps are the base class
:class:`~grasp.solvers.sequential.steps.RestrictedSteps` (:mod:`.steps`), the start's
conservative inner programs :mod:`.inner`. The mathematics is in
:mod:`grasp.solvers.sequential`.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic, polish
from grasp.solvers.clarabel import (
    FORCE_CAP_RATIO,
    INFEASIBLE_STATUSES,
    SOLVED_STATUSES,
    ClarabelProgram,
    RawResult,
    certify_infeasible,
    finish,
    frozen_spec,
)
from grasp.solvers.conic import Geometry
from grasp.solvers.global_check import concentrate_colocated, confirm_stalled
from grasp.solvers.sequential import specs
from grasp.solvers.sequential.cache import ProgramCache
from grasp.solvers.sequential.inner import inner_problems
from grasp.solvers.sequential.specs import (
    POINT_MODE_FRACTION,
    SEQUENTIAL_SETTINGS,
    START_SETTINGS,
    Restrictions,
    coupling_binds,
    frozen_guess_spec,
    point_spec,
    restriction_spec,
)
from grasp.solvers.sequential.steps import RestrictedSteps
from grasp.solvers.solution import CHECK_TOL, Solution, objective_value, residuals
from grasp.solvers.spec import ContactSpec

if TYPE_CHECKING:
    from clarabel import DefaultSettings


class _Done(Exception):  # noqa: N818 (control flow: a phase ended the solve)
    """Raised by a phase that ended the solve with ``solution``."""

    def __init__(self, solution: Solution) -> None:
        super().__init__()
        self.solution = solution


@dataclass
class State:
    """What the phases share while a solve runs.

    Attributes:
        n_solves: Conic programs solved so far.
        solve_time: Seconds inside Clarabel.
        history: The objective after each accepted step.
        held: Programs made or taken for this solve (one per structure).
        retries: Non-improving steps retried without a point-contact switch.
        point_relative: Relative threshold of the point-contact hold (0 once a switch did
            not pay).
        W, s, cost: The accepted iterate: (K, k, 6) wrenches, margin scale, signed cost.
        g_cur: Residual ``Φ(y) - y`` at the accepted iterate's linearisation point.
        last_dec: The last decrease of the cost, or None.
        evals: ``(mode, y, Φ(y))`` evaluations of the restriction's map (extrapolation).
        converged: Whether the stopping test was met.
        n_steps: Restricted steps taken.
        rescued: Whether the once-per-solve fresh-solver retry was used.
    """

    n_solves: int = 0
    solve_time: float = 0.0
    history: list[float] = field(default_factory=list)
    held: list[ClarabelProgram] = field(default_factory=list)
    retries: int = 0
    point_relative: float = 0.0
    W: Any = None
    s: float = 1.0
    cost: float = 0.0
    g_cur: Any = None
    last_dec: float | None = None
    evals: list = field(default_factory=list)
    converged: bool = False
    n_steps: int = 0
    rescued: bool = False


class SequentialMethod(RestrictedSteps):
    """One sequential solve of ``problem`` (arguments as :func:`solve_sequential`).

    ``geometry`` (a :class:`~grasp.solvers.conic.Geometry`, default the problem's) is the
    hook for a caller's own objective: the programs, the exact checks and the stopping
    test use its loads, e.g. :mod:`grasp.quality`'s disturbance direction (scaled by the
    margin ``s``) with a fixed load beside it. Such a caller runs only the restricted
    steps, from its own first program, with :meth:`refine`.
    """

    def __init__(
        self,
        problem: GraspProblem,
        *,
        max_iter: int,
        rtol: float,
        accelerate: bool,
        check_tol: float,
        settings: dict[str, Any] | None,
        cache: ProgramCache | None,
        newton: bool,
        geometry: Geometry | None = None,
    ) -> None:
        self.t_start = time.perf_counter()
        self.problem = problem
        self.max_iter, self.rtol, self.accelerate = max_iter, rtol, accelerate
        self.check_tol, self.cache = check_tol, cache
        self.settings = {**SEQUENTIAL_SETTINGS, **(settings or {})}
        self.models = problem.models
        self.K = problem.n_cases
        self.geometry = Geometry.of(problem) if geometry is None else geometry
        self.scale = conic.force_scale_of(problem, self.geometry)
        self.floor = POINT_MODE_FRACTION * self.scale
        # the polish's laws and layouts for this solve, while the geometry is at hand
        self.polish_context = polish.prepare(problem, self.geometry, self.scale) if newton else None
        self.use_newton = self.polish_context is not None
        self.sign = -1.0 if problem.objective == "max_margin" else 1.0
        # read at run time: the thresholds are module constants tests may patch
        self.st = State(point_relative=specs.POINT_MODE_RELATIVE)

    @functools.cached_property
    def f_first(self) -> float:
        """The start's first reference force [N]: the force scale over n_contacts · min μ."""
        return self.scale / (self.problem.n_contacts * min([m.mu for m in self.models]))

    @functools.cached_property
    def variable(self) -> NDArray[np.bool_]:
        """Which contacts are variable patches (made on first use, as :attr:`restrictions`)."""
        return np.array([not m.convex for m in self.models], dtype=bool)

    @functools.cached_property
    def restrictions(self) -> Restrictions:
        """The vectorised restriction (made on first use: a polished start never needs it)."""
        return Restrictions(self.models, self.K, self.scale)

    # --- programs -------------------------------------------------------------------

    def program(
        self, p: GraspProblem, specs: list, settings_: DefaultSettings | None = None
    ) -> ClarabelProgram:
        """The program of ``specs`` (one per structure for this solve, maybe from the cache).

        ``settings_``: its Clarabel settings (default: the solve's).
        """
        settings_ = self.settings if settings_ is None else settings_
        geometry, problem = self.geometry, self.problem
        key = conic.structure_key(p, specs)
        for prog_ in self.st.held:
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
            self.cache.take(p, specs, settings_, geo)
            if self.cache is not None
            else ClarabelProgram(p, specs, settings=settings_, geometry=geo, key=key)
        )
        self.st.held.append(prog_)
        return prog_

    def usable(self, prog_: ClarabelProgram, raw_: RawResult) -> bool:
        """Solved, or any status whose point passes the exact check.

        Such a point is a valid exact-feasible iterate even if the restricted program was
        not solved to tolerance.
        """
        if raw_.status in SOLVED_STATUSES:
            return True
        if raw_.status in INFEASIBLE_STATUSES or not np.all(np.isfinite(raw_.x)):
            return False
        W, s = prog_.wrenches(raw_.x), prog_.margin(raw_.x)
        return residuals(self.problem, W, s, self.check_tol, self.geometry).ok

    def run(self, prog_: ClarabelProgram) -> RawResult:
        """Solve ``prog_`` once, counting it."""
        raw_ = prog_.solve()
        self.st.solve_time += raw_.solve_time
        self.st.n_solves += 1
        return raw_

    def cost_of(self, W_: NDArray[np.float64], s_: float) -> float:
        """The signed cost (minimised) of wrenches ``W_`` and margin ``s_``."""
        return self.sign * objective_value(self.problem, W_, s_)

    def fz(self, W_: NDArray[np.float64]) -> NDArray[np.float64]:
        """Normal forces of the variable patches, flat (the linearisation point's space)."""
        return W_[:, self.variable, 2].ravel()

    def at(self, W_: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``W_`` with the variable patches' normal forces set to ``y``."""
        out = W_.copy()
        out[:, self.variable, 2] = y.reshape(self.K, -1)
        return out

    def ccp_specs(
        self, W: NDArray[np.float64], relative: float | None = None
    ) -> list[list[ContactSpec]]:
        """The restriction's specs at wrenches ``W`` (one list per load case)."""
        relative = self.st.point_relative if relative is None else relative
        out = []
        for kk in range(self.K):
            small = max(self.floor, relative * float(np.max(W[kk, :, 2])))
            out.append(
                [
                    restriction_spec(m, max(float(W[kk, i, 2]), 0.0), small, float(W[kk, i, 1]))
                    for i, m in enumerate(self.models)
                ]
            )
        return out

    def restriction_at(
        self, W: NDArray[np.float64], relative: float | None = None
    ) -> tuple[dict[str, NDArray[np.float64]], tuple[bool, ...]]:
        """The restriction at wrenches ``W`` (K, k, 6): spec arrays and point-mode pattern.

        The same program as :meth:`ccp_specs`, vectorised (at the normal forces and the
        tangential forces along y of ``W``).
        """
        F = W[:, :, 2]
        relative = self.st.point_relative if relative is None else relative
        small = [max(self.floor, relative * top) for top in np.max(F, axis=1).tolist()]
        return self.restrictions.arrays(F, small, W[:, :, 1])

    # --- results --------------------------------------------------------------------

    def done(
        self,
        status: str,
        W: NDArray[np.float64] | None = None,
        s: float = 1.0,
        message: str = "",
        converged: bool = False,
        newton_: dict[str, Any] | None = None,
        only_if_found: bool = False,
    ) -> Solution | None:
        """The result; with ``only_if_found``, None (and the solve goes on) if not verified."""
        st, problem = self.st, self.problem
        total = time.perf_counter() - self.t_start
        extras = {
            "objective_history": st.history,
            "conic_programs": st.n_solves,
            "converged": bool(converged),
            "point_switch_retries": st.retries,
            "newton": newton_,
        }
        common = {
            "solver": "sequential",
            "iterations": st.n_solves,
            "build_time": total - st.solve_time,
            "solve_time": st.solve_time,
            "extras": extras,
        }
        if status != "optimal":
            sol = Solution(problem, status, message, **common)
        else:
            sol = finish(
                problem, "Solved", W, s, check_tol=self.check_tol, geometry=self.geometry, **common
            )
            if only_if_found and not sol.found:
                return None
            if sol.found and not converged:
                # a verified point, but not a certified optimum: its own status, so that
                # a program reading only the status is not misled (issue 16)
                sol = dataclasses.replace(
                    sol,
                    status="feasible",
                    message=f"feasible but not converged after {st.n_solves} conic programs "
                    "(a verified exact-feasible point, maybe not stationary; try a larger "
                    "max_iter or method='ipopt')",
                )
        self.release()
        return sol

    def release(self) -> None:
        """Give the programs this solve holds back to the cache (if there is one)."""
        if self.cache is not None:
            for prog_ in self.st.held:
                self.cache.give(prog_, prog_.settings)
            self.st.held = []

    def not_feasible(self, default: str) -> Solution:
        """Infeasible with a certificate, else failed with ``default`` as the reason."""
        why = certify_infeasible(self.problem)
        if why is not None:
            return self.done("infeasible", message=why)
        return self.done("failed", message=default)

    def polished(
        self, W_guess: NDArray[np.float64], s_guess: float | None = None
    ) -> Solution | None:
        """The solve's result if the Newton polish from ``W_guess`` is certified and exact.

        ``s_guess``: the guess's margin scale (``max_margin``).
        """
        pol = polish.polish(
            self.problem,
            W_guess,
            self.geometry,
            checked=True,
            margin=s_guess,
            scale=self.scale,
            context=self.polish_context,
        )
        if pol is None:
            return None
        info = {
            "iterations": pol.newton_iterations,
            "rounds": pol.rounds,
            "kkt_residual": pol.kkt_residual,
            "released": [list(r) for r in pol.released],
        }
        self.st.history.append(objective_value(self.problem, pol.wrenches, pol.margin))
        sol = self.done(
            "optimal", pol.wrenches, pol.margin, converged=True, newton_=info, only_if_found=True
        )
        if sol is None:
            self.st.history.pop()
        return sol

    # --- phases -----------------------------------------------------------------------

    def start(self) -> tuple[NDArray[np.float64], float, float, ClarabelProgram]:
        """The frozen-patch start at a reference force, grown until a program solves.

        Returns ``(W_start, f_ref, cap, program)``; ends the solve (``_Done``) when no start
        exists, or when the polish certifies the start's neighbourhood.
        """
        problem, models = self.problem, self.models
        f_ref = self.f_first
        start = None
        start_settings = {**self.settings, **START_SETTINGS}
        # with the polish, the start is the plain fixed-patch program (one cone per contact,
        # about a quarter faster than the restriction's structure); the restricted steps then
        # get their own program if the polish cannot certify
        guess = frozen_spec if self.use_newton else frozen_guess_spec
        cap = FORCE_CAP_RATIO * self.scale  # clarabel.force_cap, from the scale made above
        while True:
            prog = self.program(problem, [guess(m, f_ref) for m in models], start_settings)
            raw = self.run(prog)
            if raw.status in SOLVED_STATUSES:
                start = prog.wrenches(raw.x)
                break
            # infeasible or not solved: a larger frozen patch may do, up to the forces the
            # infeasibility certificates consider (some grasps need a large squeeze before
            # the torsion capacity ∝ f^(1+γ) carries the load)
            if f_ref >= cap:
                break
            f_ref = min(f_ref * (10.0 if f_ref < 1e3 * self.scale else 100.0), cap)
        if start is None:
            raise _Done(
                self.not_feasible(
                    "no starting point: the frozen-patch programs failed up to "
                    f"{f_ref:.3g} N, and no outer approximation proves the problem infeasible "
                    "(try method='ipopt')"
                )
            )
        if self.use_newton:
            sol = self.polished(start, prog.margin(raw.x))
            if sol is not None:
                raise _Done(sol)
        return start, f_ref, cap, prog

    def first_step(
        self, start: NDArray[np.float64], f_ref: float, cap: float, prog: ClarabelProgram
    ) -> tuple[ClarabelProgram, RawResult, NDArray[np.float64] | None]:
        """The first restricted program at the start (or at a conservative inner start).

        Returns ``(program, raw, y_first)``, ``y_first`` the linearisation point (None when
        the conservative start was needed).
        """
        problem, models = self.problem, self.models
        y_first = start[:, :, 2].copy()
        if self.use_newton:
            prog = self.program(problem, self.ccp_specs(start))
        else:
            # the same structure as the frozen start (every variable patch is a "ccp" contact)
            prog.set_settings(self.settings)
            prog.update_arrays(self.restriction_at(start)[0])
        raw = self.run(prog)
        if self.usable(prog, raw):
            return prog, raw, y_first
        # conservative restriction: e held at e(f_lo) with f ≥ f_lo, f_lo from the start
        W = None
        inner = inner_problems(problem, start, self.floor, f_ref, cap, self.f_first)
        for bounded, points, checked in inner:
            specs = [
                point_spec(m, self.floor)
                if i in points
                else frozen_guess_spec(m, c.normal_force_bounds[0])
                for i, (m, c) in enumerate(zip(models, bounded.contacts, strict=True))
            ]
            p_cons = self.program(bounded, specs)
            r_cons = self.run(p_cons)
            # the fine grid's programs may end unsolved on a thin feasible set
            if r_cons.status in SOLVED_STATUSES or (checked and self.usable(p_cons, r_cons)):
                W = p_cons.wrenches(r_cons.x)
                break
        if W is None:
            raise _Done(
                self.not_feasible(
                    "no exact-feasible starting point was found, and no outer approximation "
                    "proves the problem infeasible (numerical breakdown of the conic "
                    "programs; try method='ipopt')"
                )
            )
        prog = self.program(problem, self.ccp_specs(W))
        raw = self.run(prog)
        if not self.usable(prog, raw):
            raise _Done(
                self.done(
                    "failed",
                    message=f"restricted program failed: {raw.status} "
                    "(numerical breakdown; try method='ipopt')",
                )
            )
        return prog, raw, None

    def begin(self, prog: ClarabelProgram, W_lin: NDArray[np.float64] | None) -> None:
        """Take the first restricted program's point (in ``st.W``, ``st.s``) as the iterate.

        ``W_lin`` (K, k, 6): the wrenches the program was linearised at, which seed the
        extrapolation and the stopping test's rate; None for an inner program that is not a
        restriction at a point (e.g. every variable patch held as a point contact).
        """
        st = self.st
        st.cost = self.cost_of(st.W, st.s)
        st.history.append(self.sign * st.cost)
        if W_lin is not None:
            y0 = self.fz(W_lin)
            st.evals.append((self.restriction_at(W_lin)[1], y0, self.fz(st.W)))
            st.g_cur = self.fz(st.W) - y0
        self.prog = prog

    def iterate(self) -> None:
        """Restricted steps until the stopping test, a stall or ``max_iter`` programs."""
        while self.st.n_solves < self.max_iter:
            if self.step():
                break

    def refine(self, first_specs: list, W_lin: NDArray[np.float64] | None = None) -> State | None:
        """The restricted steps from a caller's first program (the hook of other objectives).

        ``first_specs`` (one list of specs per load case, in the restriction's structure):
        an inner program every point of which is exact-feasible, e.g. every variable patch
        held as a point contact (:func:`~grasp.solvers.sequential.point_spec`), or the
        restriction linearised at ``W_lin`` (K, k, 6) [N]. The steps, trials, extrapolation
        and stopping test are those of :meth:`solve`. Returns the final :class:`State`
        (``st.W``, ``st.s``: the best exact-feasible iterate; ``st.history[0]``: the first
        program's objective), or None when the first program has no exact-feasible point.
        The programs go back to the cache.
        """
        st = self.st
        try:
            prog = self.program(self.problem, first_specs)
            raw = self.run(prog)
            if not self.usable(prog, raw):
                return None
            st.W, st.s = prog.wrenches(raw.x), prog.margin(raw.x)
            self.begin(prog, W_lin)
            self.iterate()
            return st
        finally:
            self.release()

    def solve(self) -> Solution:
        """Run the phases; the result as :func:`solve_sequential` describes."""
        st = self.st
        try:
            start, f_ref, cap, prog = self.start()
            prog, raw, y_first = self.first_step(start, f_ref, cap, prog)
        except _Done as end:
            return end.solution
        st.W, st.s = prog.wrenches(raw.x), prog.margin(raw.x)
        if self.use_newton:
            sol = self.polished(st.W, st.s)  # the first exact-feasible iterate: closer
            if sol is not None:
                return sol
        self.begin(prog, None if y_first is None else start)
        self.iterate()
        if self.use_newton and (not st.converged or coupling_binds(self.problem, st.W)):
            # the steps stalled before their stopping test (e.g. at the programs' accuracy
            # for a grasp that needs a large squeeze), or converged onto a hemicylinder's
            # coupling rows (piecewise linear: the start's pattern of them is seldom the
            # answer's): the polish from the last iterate may certify it
            sol = self.polished(st.W, st.s)
            if sol is not None:
                return sol
        return self.done("optimal", st.W, st.s, converged=st.converged)


def solve_sequential(problem: GraspProblem, **options: Any) -> Solution:
    """Sequential conic programs, then the global check of co-located patches.

    :func:`solve_sequential_local` gives a local answer (one that stalled before
    ``max_iter`` is certified with its contacts near zero force released, or confirmed or
    improved by IPOPT: :func:`grasp.solvers.global_check.confirm_stalled`); where variable
    patches are co-located, :func:`grasp.solvers.global_check.concentrate_colocated`
    re-solves with the force concentrated on each (same options) and keeps the best
    verified answer.

    Args:
        problem: The problem.
        options: Those of :func:`solve_sequential_local`.
    """
    tol = options.get("check_tol", CHECK_TOL)
    sol = solve_sequential_local(problem, **options)
    local = functools.partial(solve_sequential_local, **options)
    if sol.extras.get("conic_programs", 0) < options.get("max_iter", 100):
        sol = confirm_stalled(problem, sol, tol, local)  # stalled, not stopped by max_iter
    return concentrate_colocated(problem, sol, local, tol)


def solve_sequential_local(
    problem: GraspProblem,
    *,
    max_iter: int = 100,
    rtol: float = 1e-9,
    accelerate: bool = True,
    check_tol: float = CHECK_TOL,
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
    return SequentialMethod(
        problem,
        max_iter=max_iter,
        rtol=rtol,
        accelerate=accelerate,
        check_tol=check_tol,
        settings=settings,
        cache=cache,
        newton=newton,
    ).solve()
