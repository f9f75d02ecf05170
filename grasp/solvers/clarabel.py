"""The fast path: Clarabel called directly with prebuilt sparse data (theory §7).

:class:`ClarabelProgram` builds the program's structure once (:func:`conic.structure`:
pattern, cones and the index maps of every value), makes a ``clarabel.DefaultSolver``, and
loads new data of the same structure by computing only the values
(:func:`conic.values`, vectorised) and passing them to ``DefaultSolver.update``. Presolve
and the dropping of structural zeros are off so that updates are allowed. The torsion
variable is ``m_z/e`` (theory §7). Convex models enter exactly (point, fixed patch); the
variable patches enter through the restrictions of :mod:`grasp.solvers.sequential`, which
uses this class for every step.

Infeasibility is certified by outer approximations (:func:`certify_infeasible`): torsion
unlimited, then every variable patch frozen at its size at the largest normal force it can
carry.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic

# Clarabel's settings, statuses, cones and solvers, re-exported (the public path)
from grasp.solvers.clarabel_backend import (  # noqa: F401
    _LISTS_ACCEPTED,
    DEFAULT_SETTINGS,
    INFEASIBLE_STATUSES,
    SOLVED_STATUSES,
    UNBOUNDED_STATUSES,
    RawResult,
    _CscLists,
    _default_solver,
    _settings_for,
    _shared_settings,
    _update_values,
    clarabel_cones,
    clarabel_settings,
)
from grasp.solvers.conic import ContactSpec, Geometry
from grasp.solvers.formulations import formulation_of
from grasp.solvers.solution import CHECK_TOL, Residuals, Solution, residuals


def convex_spec(model: Any, name: str = "") -> ContactSpec:
    """How a convex model enters the conic program (raises SolverError otherwise)."""
    return formulation_of(model).convex_spec(model, name)


def convex_specs(problem: GraspProblem) -> list[ContactSpec]:
    """Contact specs for the convex models (raises SolverError for variable patches)."""
    return [convex_spec(c.wrench_model, c.name) for c in problem.contacts]


def relaxed_spec(model: Any) -> ContactSpec:
    """Outer approximation of one contact.

    A convex model as it is, a variable patch with unlimited torsion (and free ``m_y`` for a
    hemicylinder).
    """
    return formulation_of(model).relaxed_spec(model)


def relaxed_specs(problem: GraspProblem) -> list[ContactSpec]:
    """Outer approximation: convex models as they are, variable patches with free torsion."""
    return [relaxed_spec(c.wrench_model) for c in problem.contacts]


def frozen_spec(model: Any, f_top: float) -> ContactSpec:
    """A variable patch frozen at its size at normal force ``f_top`` [N] (a fixed patch).

    For normal forces ``f ≤ f_top`` this is an *outer* approximation of the exact patch:
    the arm grows with ``f`` (``e(f) ≤ e(f_top)``), so ``‖(f_t, m_z/e(f))‖ ≤ μ f`` implies
    ``‖(f_t, m_z/e(f_top))‖ ≤ μ f``, and likewise ``|m_y| ≤ a(f) f ≤ a(f_top) f``. At
    ``f_top`` equal to the current force it is also the usual frozen-patch guess. An
    infinite ``f_top`` gives :func:`relaxed_spec`.
    """
    return formulation_of(model).frozen_spec(model, f_top)


class ClarabelProgram:
    """A grip-force conic program held by a Clarabel solver, re-solvable with new data.

    Args:
        problem: The problem (convex models unless ``specs`` is given).
        specs: How each contact enters (default :func:`convex_specs`); one list per
            contact, or one list per load case.
        settings: Clarabel settings overriding :data:`DEFAULT_SETTINGS`.

    Attributes:
        structure: The :class:`~grasp.solvers.conic.Structure` (pattern, cones, value maps).
        values: The current :class:`~grasp.solvers.conic.Values`.
        geometry: The current grasp maps, length scale and loads.
        build_time: Seconds spent building structures, values and solvers.
        updates: How many times data was updated in place (without rebuilding).
        rebuilds: How many times the solver was rebuilt for another structure.

    Not thread-safe: use one program per thread.
    """

    def __init__(
        self,
        problem: GraspProblem,
        specs: list | None = None,
        *,
        settings: dict[str, Any] | None = None,
        geometry: Geometry | None = None,
        key: tuple | None = None,
    ) -> None:
        t0 = time.perf_counter()
        self.problem = problem
        self.specs = list(specs) if specs is not None else convex_specs(problem)
        self._settings = settings
        self.updates = 0
        self.rebuilds = 0
        self.geometry = geometry if geometry is not None else Geometry.of(problem)
        self._force_scale: float | None = None
        self._build(key)
        self.build_time = time.perf_counter() - t0

    @property
    def force_scale(self) -> float:
        """The problem's force scale [N] (:func:`grasp.solvers.conic.force_scale_of`)."""
        if self._force_scale is None:
            self._force_scale = conic.force_scale_of(self.problem, self.geometry)
        return self._force_scale

    def _arrays(self) -> dict[str, NDArray[np.float64]]:
        specs = conic.per_case(self.problem, self.specs)
        ccp = any(sp.kind == "ccp" for case in specs for sp in case)
        # the force scale enters only the point-mode "ccp" cones
        return conic.spec_arrays(specs, self.problem.models, self.force_scale if ccp else 1.0)

    def _build(self, key: tuple | None = None) -> None:
        self.structure = conic.structure(self.problem, self.specs, key)
        self._spec_arrays = self._arrays()
        self.values = conic.values(
            self.structure, self.problem, self.specs, self.geometry, arrays=self._spec_arrays
        )
        st = self.structure
        self._q = st.q.copy()
        self.solver = _default_solver(
            st, self.values, self._q, clarabel_cones(st.cones), _shared_settings(self._settings)
        )

    @property
    def data(self) -> conic.ConicData:
        """The current program as :class:`~grasp.solvers.conic.ConicData` (inspectable)."""
        d = conic.to_data(self.structure, self.values)
        d.q = self._q.copy()
        return d

    def update(
        self,
        problem: GraspProblem | None = None,
        specs: list | None = None,
        *,
        geometry: Geometry | None = None,
    ) -> bool:
        """Load new data; value-only with ``DefaultSolver.update`` when the structure is the same.

        Args:
            problem: A new problem (default: keep the current one). Its specs are
                :func:`convex_specs` for a convex problem unless ``specs`` is given.
            specs: New contact specs (default: keep, or the convex ones of ``problem``).
            geometry: Grasp maps, length scale and loads to use instead of the problem's
                (the array path of :mod:`grasp.solvers.batch`: contact points, frames and
                loads change, the rest of the problem is kept).

        Returns True when updated in place, False when the solver had to be rebuilt (a
        different structure, e.g. other contact kinds or bounds).
        """
        t0 = time.perf_counter()
        old_specs = self.specs
        if problem is not None:
            self.problem = problem
            if specs is None and problem.convex:
                specs = convex_specs(problem)
            self.geometry = geometry or Geometry.of(problem)
            self._force_scale = None  # computed when a spec needs it
        elif geometry is not None:
            self.geometry = geometry
            self._force_scale = None
        if specs is not None:
            self.specs = list(specs)
        if problem is None and specs is None:
            same = True  # new geometry only: the structure and the specs' values stay
        else:
            same = conic.structure_key(self.problem, self.specs) == self.structure.key
            if same and not self._same_convex_specs(old_specs):
                self._spec_arrays = self._arrays()
        if same:
            old = self.values
            new = conic.values(
                self.structure, self.problem, self.specs, self.geometry, arrays=self._spec_arrays
            )
            self.values = new
            _update_values(self.solver, new, old)
            self.updates += 1
        else:
            self._build()
            self.rebuilds += 1
        self.build_time += time.perf_counter() - t0
        return same

    def _same_convex_specs(self, old_specs: list) -> bool:
        """Whether the specs are the same convex spec objects as before (arrays unchanged).

        Convex specs are memoised (:func:`convex_spec`), and their arrays depend on the
        specs alone (not on the force scale or the models), so equal objects give equal
        arrays.
        """
        new = self.specs
        return (
            len(new) == len(old_specs)
            and all(a is b for a, b in zip(new, old_specs, strict=True))
            and all(isinstance(sp, ContactSpec) and sp.kind != "ccp" for sp in new)
        )

    def update_arrays(self, arrays: dict[str, NDArray[np.float64]]) -> None:
        """Value-only update from new spec arrays of the same structure (a fast path).

        ``arrays`` is what :func:`grasp.solvers.conic.spec_arrays` gives for specs of the
        same kinds as the current ones (:mod:`grasp.solvers.sequential` computes them
        vectorised). ``specs`` keeps the last specs passed to the constructor or
        :meth:`update`: the structure's kinds, not these values.
        """
        t0 = time.perf_counter()
        self._spec_arrays = arrays
        old = self.values
        new = conic.values(self.structure, self.problem, self.specs, self.geometry, arrays=arrays)
        self.values = new
        _update_values(self.solver, new, old)
        self.updates += 1
        self.build_time += time.perf_counter() - t0

    @property
    def spec_arrays(self) -> dict[str, NDArray[np.float64]]:
        """The current specs' arrays (:func:`grasp.solvers.conic.spec_arrays`; read-only)."""
        return self._spec_arrays

    def update_values(self, A: NDArray[np.float64], b: NDArray[np.float64]) -> None:
        """Load new ``A.data`` and ``b`` of the same structure and specs (the batch path).

        From :func:`grasp.solvers.conic.values_many`; ``P`` and the component scales are
        kept, and :attr:`geometry` is not updated (the caller holds the grasps' geometry).
        """
        t0 = time.perf_counter()
        old = self.values
        new = conic.Values(A, b, old.P, old.S)
        self.values = new
        _update_values(self.solver, new, old)
        self.updates += 1
        self.build_time += time.perf_counter() - t0

    @property
    def settings(self) -> dict[str, Any] | None:
        """The Clarabel settings overrides this program was built or last set with."""
        return self._settings

    def set_settings(self, settings: dict[str, Any] | None) -> None:
        """Replace the Clarabel settings (:data:`DEFAULT_SETTINGS` with ``settings``)."""
        self._settings = settings
        self.solver.update(settings=_shared_settings(settings))

    def set_objective(self, q: ArrayLike) -> None:
        """Replace the linear objective ``q`` (e.g. to maximise one normal force)."""
        self._q = np.asarray(q, dtype=float)
        self.solver.update(q=self._q)

    def solve(self) -> RawResult:
        """Run Clarabel on the current data."""
        t0 = time.perf_counter()
        r = self.solver.solve()
        elapsed = time.perf_counter() - t0
        return RawResult(
            str(r.status),
            np.asarray(r.x, dtype=float),
            int(r.iterations),
            elapsed,
            float(r.obj_val),
            float(r.solve_time),
        )

    def wrenches(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Local wrenches (K, k, 6) [N, N·m] from a solution vector."""
        return conic.wrenches_of(self.structure, self.values.S, x)

    def margin(self, x: NDArray[np.float64]) -> float:
        """The margin scale s (1 unless the objective is max_margin)."""
        s = self.structure.layout.s
        return float(x[s]) if s is not None else 1.0

    def residual(self, x: NDArray[np.float64], tol: float = 1e-7) -> Residuals:
        """Exact residuals (:func:`grasp.solvers.solution.residuals`) of a solution vector."""
        return residuals(self.problem, self.wrenches(x), self.margin(x), tol, self.geometry)

    def to_solution(
        self, raw: RawResult, *, solver: str = "clarabel", check_tol: float = CHECK_TOL
    ) -> Solution:
        """Turn a raw result into a checked :class:`Solution`."""
        return finish(
            self.problem,
            raw.status,
            self.wrenches(raw.x),
            self.margin(raw.x),
            solver=solver,
            iterations=raw.iterations,
            build_time=self.build_time,
            solve_time=raw.solve_time,
            check_tol=check_tol,
            extras={"clarabel_status": raw.status, "clarabel_solve_time": raw.clarabel_time},
            geometry=self.geometry,
        )


def finish(
    problem: GraspProblem,
    raw_status: str,
    W: NDArray[np.float64] | None,
    scale: float,
    *,
    solver: str,
    iterations: int,
    build_time: float,
    solve_time: float,
    check_tol: float,
    extras: dict[str, Any] | None = None,
    geometry: Geometry | None = None,
) -> Solution:
    """Map a conic solver's status to a Solution, checking "optimal" against the exact models.

    ``geometry`` (the problem's grasp maps, if already computed) only saves time.
    """
    extras = dict(extras or {})
    common = {
        "solver": solver,
        "iterations": iterations,
        "build_time": build_time,
        "solve_time": solve_time,
        "extras": extras,
    }
    if raw_status in INFEASIBLE_STATUSES:
        return Solution(problem, "infeasible", diagnose_infeasible(problem), **common)
    if raw_status in UNBOUNDED_STATUSES:
        return Solution(
            problem, "failed", "unbounded: the objective has no finite optimum", **common
        )
    if raw_status not in SOLVED_STATUSES:
        return Solution(problem, "failed", f"solver status {raw_status}", **common)
    res = residuals(problem, W, scale, check_tol, geometry)
    msg = "reduced accuracy (AlmostSolved), verified" if raw_status == "AlmostSolved" else ""
    if not res.ok:
        msg = (
            f"solver returned a point that fails the exact check at {check_tol:g}: {res.to_dict()}"
        )
        return Solution(problem, "failed", msg, wrenches_local=W, scale=scale, **common)
    return Solution(problem, "optimal", msg, wrenches_local=W, scale=scale, **common)


# --- certified infeasibility -----------------------------------------------------------


def force_tops(
    problem: GraspProblem, specs: list, settings: dict[str, Any] | None = None
) -> NDArray[np.float64] | None:
    """Largest normal force (K, k) [N] of every contact over the program of ``specs``.

    One small SOCP per (load case, contact): maximise ``f_z`` over the program (with
    ``problem``'s bounds, budget and torque limits). ``inf`` where unbounded; None if the
    program itself is infeasible. Variable patches' upper bounds and the budget give
    ``min(f_max, budget)`` directly.
    """
    base = dataclasses.replace(problem, objective="min_normal_force")
    prog = ClarabelProgram(base, specs, settings=settings)
    lay = prog.structure.layout
    K, k = base.n_cases, base.n_contacts
    tops = np.full((K, k), np.inf)
    for i, c in enumerate(base.contacts):
        caps = [x for x in (c.normal_force_bounds[1], base.normal_force_budget) if x is not None]
        if caps:
            tops[:, i] = min(caps)
    first = prog.solve()
    if first.status in INFEASIBLE_STATUSES:
        return None
    for kk in range(K):
        for i, m in enumerate(base.models):
            if m.convex:
                continue
            q = np.zeros(lay.n)
            q[lay.blocks[kk][i]["fz"]] = -1.0
            prog.set_objective(q)
            raw = prog.solve()
            if raw.status in SOLVED_STATUSES:
                # an interior-point optimum is within its tolerance of the true maximum
                f = float(raw.x[lay.blocks[kk][i]["fz"]])
                tops[kk, i] = min(tops[kk, i], f * (1.0 + 1e-7) + 1e-9)
            elif raw.status in INFEASIBLE_STATUSES:
                return None
    return tops


#: The largest normal force of a variable patch that a certificate considers, as a multiple
#: of the problem's force scale (:func:`grasp.solvers.conic.force_scale_of`). Where the
#: outer approximation with unlimited torsion lets the forces grow without bound, some
#: grasps become feasible only at forces of this order, where the torsion capacity
#: ``∝ f^(1+γ)`` finally outgrows the squeeze: "infeasible" then means "no exact-feasible
#: point with every variable patch's normal force up to this cap" (and the message says
#: so). 1e6 times the load is far beyond any useful grasp and the measured power laws.
FORCE_CAP_RATIO = 1e6


def force_cap(problem: GraspProblem) -> float:
    """The cap [N] on variable patches' normal forces of the certificates (FORCE_CAP_RATIO)."""
    return FORCE_CAP_RATIO * conic.force_scale_of(problem)


def outer_certificate(problem: GraspProblem, rounds: int = 3) -> str | None:
    """Which outer approximation of the exact problem is infeasible, or None if none is.

    First every variable patch with unlimited torsion (:func:`relaxed_specs`); then every
    patch frozen at its size at the largest normal force it can carry
    (:func:`frozen_spec` at :func:`force_tops`, per load case), which contains every
    exact-feasible point because ``e(f)`` and ``a(f)`` increase with ``f``. Each round's
    forces bound the next round's (a smaller frozen patch), and every round is an outer
    approximation. Returns a short description of the certificate.

    A variable patch whose force is unbounded over the first approximation (or larger than
    the cap) is capped at :func:`force_cap`: the certificate then holds for normal forces up
    to the cap, and its description says so.
    """
    specs: list = relaxed_specs(problem)
    what = "outer approximation with unlimited torsion infeasible"
    cap = force_cap(problem)
    capped = ""
    for _ in range(rounds + 1):
        tops = force_tops(problem, specs)
        if tops is None:
            return what + capped
        if problem.convex:
            return None
        variable = np.array([not m.convex for m in problem.models])
        # unbounded, or beyond the cap (an interior-point "optimum" of a program whose
        # forces are unbounded can be any huge number: not a bound to trust)
        unbounded = (tops >= cap) & variable[None, :]
        if np.any(unbounded):
            tops = np.where(unbounded, cap, tops)
            capped = (
                f", for normal forces up to {cap:.3g} N ({FORCE_CAP_RATIO:g} times the "
                "load's force scale) on the variable patches; larger squeezes are not "
                "considered"
            )
        specs = [
            [frozen_spec(m, tops[kk, i]) for i, m in enumerate(problem.models)]
            for kk in range(problem.n_cases)
        ]
        problem = _capped(problem, tops)
        what = (
            "frozen-patch outer approximation infeasible: every patch at its size at the "
            "largest normal force it can carry"
        )
    base = dataclasses.replace(problem, objective="min_normal_force")
    if ClarabelProgram(base, specs).solve().status in INFEASIBLE_STATUSES:
        return what + capped
    return None


def _capped(problem: GraspProblem, tops: NDArray[np.float64]) -> GraspProblem:
    """``problem`` with ``f_z ≤ max_k tops[k, i]`` on each variable patch.

    Valid for the outer approximation: no exact-feasible point has a larger force.
    """
    contacts = []
    for i, c in enumerate(problem.contacts):
        top = float(np.max(tops[:, i]))
        lo, hi = c.normal_force_bounds
        if c.wrench_model.convex or not math.isfinite(top):
            contacts.append(c)
            continue
        hi = top if hi is None else min(hi, top)
        contacts.append(
            dataclasses.replace(c, model=c.wrench_model, normal_force_bounds=(min(lo, hi), hi))
        )
    return dataclasses.replace(problem, contacts=contacts)


def unheld_joints(problem: GraspProblem) -> str | None:
    """Joints no contact moves whose torque offset (the links' weight) exceeds the limit.

    Such a joint breaks ``|Σ_i J_iᵀ λ_i + τ_0| ≤ τ_max`` whatever the grip (its column of
    every contact Jacobian is zero); returns a reason naming the joints, or None.
    """
    if problem.torque_limits is None or problem.joint_torque_offset is None:
        return None
    J = np.array([c.jacobian for c in problem.contacts])  # (k, 6, nv)
    t0, tmax = problem.joint_torque_offset, problem.torque_limits
    bad = np.flatnonzero(~np.any(J != 0.0, axis=(0, 1)) & (np.abs(t0) > tmax))
    if not bad.size:
        return None
    names = list((problem.hand or {}).get("joint_names") or [])
    if len(names) != problem.n_joints:
        names = [f"joint {j}" for j in range(problem.n_joints)]
    listed = "; ".join(
        f"{names[j]} needs {abs(t0[j]):.4g} N·m for the links' weight, its limit is "
        f"{tmax[j]:.4g} N·m"
        for j in bad
    )
    return (
        f"torque limits too low: joints no contact moves cannot hold the links' weight "
        f"within their limits ({listed}); raise the limits ([hand] torque_limit), turn the "
        f"base, or leave the links' weight out ([hand] gravity_torques = false)"
    )


def certify_infeasible(problem: GraspProblem) -> str | None:
    """Why ``problem`` is infeasible, proved by an outer approximation, or None.

    First the joints that no grip can help hold their torque offset (:func:`unheld_joints`);
    then each load case alone, without and then with the torque limits
    (:func:`outer_certificate`), so that the reason names the case and whether the torque
    limits are the cause.
    """
    why = unheld_joints(problem)
    if why is not None:
        return why
    base = dataclasses.replace(problem, objective="min_normal_force")
    bounds = any(c.normal_force_bounds != (0.0, None) for c in problem.contacts)
    extra = " within the normal-force bounds" if bounds else ""
    if problem.normal_force_budget is not None:
        extra += f" and the budget {problem.normal_force_budget:g} N"
    for k in range(problem.n_cases):
        one = dataclasses.replace(base, wrench=problem.wrench[k : k + 1], torque_limits=None)
        w = np.round(problem.external_wrenches[k], 6).tolist()
        why = outer_certificate(one)
        if why is not None:
            return (
                f"load case {k} (external wrench {w}) cannot be resisted by the "
                f"contacts{extra} ({why})"
            )
        if problem.torque_limits is not None:
            limited = dataclasses.replace(one, torque_limits=problem.torque_limits)
            why = outer_certificate(limited)
            if why is not None:
                return (
                    f"torque limits too low: load case {k} (external wrench {w}) can be "
                    f"resisted by the contacts but not within the joint torque limits ({why})"
                )
    return None


def diagnose_infeasible(problem: GraspProblem) -> str:
    """Say which load case cannot be resisted, and whether torque limits are the reason.

    Uses the outer approximations of :func:`certify_infeasible`, so "cannot be resisted" is a
    certificate for the exact models too.
    """
    why = certify_infeasible(problem)
    if why is not None:
        return why
    return "infeasible (solver certificate); no single load case was found infeasible alone"


def solve_clarabel(
    problem: GraspProblem, *, settings: dict[str, Any] | None = None, check_tol: float = CHECK_TOL
) -> Solution:
    """Build and solve a convex problem with Clarabel directly."""
    prog = ClarabelProgram(problem, settings=settings)
    return prog.to_solution(prog.solve(), check_tol=check_tol)
