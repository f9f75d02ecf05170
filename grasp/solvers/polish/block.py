"""The numbers of one polished block: variables, equilibrium, limits and objective.

A *block* is the set of load cases solved together: one case for objectives whose cases are
independent (``min_normal_force``, ``min_joint_effort``), all cases for those that couple
them (``min_max_normal_force`` through the epigraph variable ``z``, ``max_margin`` through
the load scale ``s``). Its unknowns ``x`` are, per (case, contact), the scaled wrench
``(f_x, f_y, f_z, t)`` or, for a contact with tipping, ``(f_x, f_y, f_z, u_x, u_y, t)``
with ``m_z = ē t``, ``m_x = b u_x``, ``m_y = b u_y``; then ``z`` [N] or ``σ = s · F`` [N]
(``F`` the force scale). Everything the compiled Newton function needs is assembled here in
numpy: the equilibrium rows ``E x = d`` (moment rows over the length scale), the linear
limits ``C x ≤ h`` (rows of unit size), the objective ``cᵀx + ½ xᵀQx`` (scaled so that its
gradient is of order one) and the starting point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from grasp.grasping.problem import GraspProblem
from grasp.solvers.conic import Geometry
from grasp.solvers.formulations import formulation_of
from grasp.solvers.formulations.base import Formulation, PolishLaw

#: Objectives whose load cases are coupled (solved as one block) and that have an extra
#: scalar unknown (``z`` or ``σ``).
COUPLED = ("min_max_normal_force", "max_margin")

#: The proximal weight on a hemicylinder's tipping unknowns ``u = m/b``, over the force
#: scale: the objective gets ``½ (TIPPING_PROX/F) ‖u‖²``. Internal tipping moments (pairs
#: that cancel on the object) are free within their limits, so without it the optimum is
#: not unique and Newton's KKT matrix singular; with it the polish certifies the optimum
#: with the smallest tipping moments, a local minimum of the true objective to within
#: ``½ (TIPPING_PROX/F) Σ lim²`` (``lim ≤ f_z``: about 1e-8 of the objective).
TIPPING_PROX = 1e-8


@dataclass(frozen=True)
class ContactLaw:
    """A contact's formulation and :class:`PolishLaw` (its mu beside)."""

    formulation: Formulation
    law: PolishLaw
    mu: float
    model: object


def contact_laws(problem: GraspProblem) -> list[ContactLaw] | None:
    """Each contact's law, or None when a contact's kind is not polished."""
    out = []
    for c in problem.contacts:
        law = _law_of(c.wrench_model)
        if law is None:
            return None
        out.append(law)
    return out


#: Laws by model identity (models are immutable; an entry keeps its model, so an id is
#: not reused while its entry lives). Cleared when full.
_LAWS: dict[int, tuple[object, ContactLaw | None]] = {}
LAW_MEMO_SIZE = 1024


def _law_of(m) -> ContactLaw | None:
    hit = _LAWS.get(id(m))
    if hit is not None and hit[0] is m:
        return hit[1]
    form = formulation_of(m)
    law = form.polish_law(m)
    out = None if law is None else ContactLaw(form, law, m.mu, m)
    if len(_LAWS) >= LAW_MEMO_SIZE:
        _LAWS.clear()
    _LAWS[id(m)] = (m, out)
    return out


def _arm(cl: ContactLaw, f: float) -> float:
    """The torsion arm [m] at a normal force ``f`` > 0 [N] (the law's own when cheap)."""
    if cl.formulation.polish_arm_is_cheap:
        return float(cl.formulation.polish_arm(cl.law.form, f, cl.law.params))
    return float(cl.model.torsion_arm(f))


def _linear_rows(problem: GraspProblem) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The problem's linear limits ``C w ≤ h`` on each load case's local wrenches.

    ``C`` (p, k, 6) acts on each contact's ``(f, m)``; the rows are the joint torques
    ``τ_j ≤ τ_hi,j``, ``−τ_j ≤ −τ_lo,j`` (``τ = Σ_i J_iᵀ [R_i f_i; R_i m_i]``,
    :attr:`GraspProblem.torque_bounds`, the offset ``τ_0`` included), the normal-force
    bounds ``-f_z ≤ -f_min``, ``f_z ≤ f_max``, and the budget ``Σ f_z ≤ B``.
    """
    k = problem.n_contacts
    rows: list[NDArray[np.float64]] = []
    limits: list[float] = []
    if problem.torque_limits is not None:
        T = torque_map(problem)
        t_lo, t_hi = problem.torque_bounds  # τ_lo ≤ τ ≤ τ_hi
        for j in range(problem.n_joints):
            rows += [T[j], -T[j]]
            limits += [float(t_hi[j]), -float(t_lo[j])]
    for i, c in enumerate(problem.contacts):
        lo, hi = c.normal_force_bounds
        e = np.zeros((k, 6))
        e[i, 2] = 1.0
        if lo > 0.0:
            rows.append(-e)
            limits.append(-lo)
        if hi is not None:
            rows.append(e)
            limits.append(hi)
    if problem.normal_force_budget is not None:
        e = np.zeros((k, 6))
        e[:, 2] = 1.0
        rows.append(e)
        limits.append(problem.normal_force_budget)
    if not rows:
        return np.zeros((0, k, 6)), np.zeros(0)
    return np.array(rows), np.array(limits)


def torque_map(problem: GraspProblem) -> NDArray[np.float64]:
    """(n_joints, k, 6): ``τ = Σ_i T[:, i] · λ_i`` for local wrenches ``λ_i``."""
    T = np.zeros((problem.n_joints, problem.n_contacts, 6))
    for i, c in enumerate(problem.contacts):
        J, Rf = c.jacobian, c.frame_world
        T[:, i, :3] = J[:3].T @ Rf
        T[:, i, 3:] = J[3:].T @ Rf
    return T


class Layout:
    """The parts of a block that do not depend on the guess (made once per problem).

    The unknowns' torsion scaling ``ē`` is left at 1 here (``S0``, ``E0``, ``C0``, ``M0``);
    :class:`Block` multiplies the torsion columns by the guess's ``ē``.
    """

    def __init__(
        self,
        problem: GraspProblem,
        geo: Geometry,
        laws: list[ContactLaw],
        cases: list[int],
        rows: tuple[NDArray[np.float64], NDArray[np.float64]],
        scale: float,
    ) -> None:
        k = problem.n_contacts
        self.objective = problem.objective
        self.cases, self.k, self.scale = cases, k, scale
        self.laws = [laws[i] for _ in cases for i in range(k)]
        self.ne = 1 if self.objective in COUPLED else 0
        self.offsets, self.tcols, n = [], [], 0
        for cl in self.laws:
            self.offsets.append(n)
            self.tcols.append(n + (5 if cl.law.tipping else 3))
            n += 6 if cl.law.tipping else 4
        self.N = n + self.ne
        self.torsion = np.array([cl.law.torsion for cl in self.laws])
        self.mu = np.array([cl.mu for cl in self.laws])
        self.par = np.array([cl.law.params for cl in self.laws], dtype=float)
        self.zero_arm = np.array([cl.law.zero_arm for cl in self.laws])
        self.S0 = self._scaling()
        self._equilibrium(geo)
        self._limits(problem, rows)
        self._objective(problem)
        forms = tuple((cl.formulation, cl.law.form, cl.law.tipping) for cl in self.laws)
        self.key = (forms, self.E0.shape[0], self.C0.shape[0], self.ne, self.quad)

    def _scaling(self) -> NDArray[np.float64]:
        """``S0`` ((6 nb + ne) × N): raw local wrenches from the unknowns (``ē = 1``)."""
        nb = len(self.laws)
        S = np.zeros((6 * nb + self.ne, self.N))
        for j, (cl, off) in enumerate(zip(self.laws, self.offsets, strict=True)):
            r = 6 * j
            S[r, off], S[r + 1, off + 1], S[r + 2, off + 2] = 1.0, 1.0, 1.0
            if cl.law.tipping:
                b = cl.law.params[2]
                S[r + 3, off + 3] = S[r + 4, off + 4] = b
                S[r + 5, off + 5] = 1.0
            elif cl.law.torsion:
                S[r + 5, off + 3] = 1.0
        if self.ne:
            S[6 * nb, self.N - 1] = 1.0
        return S

    def _equilibrium(self, geo: Geometry) -> None:
        k, nc = self.k, len(self.cases)
        margin = self.objective == "max_margin"
        L = geo.length_scale
        rs = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
        E = np.zeros((6 * nc, self.S0.shape[0]))
        d = np.zeros(6 * nc)
        # one case's rows: [rs G_0 | rs G_1 | ...] (6 × 6k)
        rows = (geo.G * rs[None, :, None]).transpose(1, 0, 2).reshape(6, 6 * k)
        for c, kk in enumerate(self.cases):
            E[6 * c : 6 * c + 6, 6 * c * k : 6 * (c + 1) * k] = rows
            if margin:
                E[6 * c : 6 * c + 6, -1] = rs * geo.loads[kk] / self.scale
                if geo.fixed is not None:
                    d[6 * c : 6 * c + 6] = -rs * geo.fixed[kk]
            else:
                d[6 * c : 6 * c + 6] = -rs * geo.loads[kk]
        self.E0, self.d = E @ self.S0, d

    def _limits(self, problem: GraspProblem, rows) -> None:
        C0, h0 = rows
        k, nc, nb = self.k, len(self.cases), len(self.laws)
        minmax = self.objective == "min_max_normal_force"
        if not C0.shape[0] and not minmax:
            self.C0, self.h0 = np.zeros((0, self.N)), np.zeros(0)
            return
        width = self.S0.shape[0]
        blocks, limits = [], []
        for c in range(nc):
            R = np.zeros((C0.shape[0], width))
            R[:, 6 * c * k : 6 * (c + 1) * k] = C0.reshape(C0.shape[0], 6 * k)
            blocks.append(R)
            limits.append(h0)
        if minmax:  # f_z - z ≤ 0
            R = np.zeros((nb, width))
            R[np.arange(nb), 6 * np.arange(nb) + 2] = 1.0
            R[:, -1] = -1.0
            blocks.append(R)
            limits.append(np.zeros(nb))
        C = np.concatenate(blocks) @ self.S0
        keep = np.any(C != 0.0, axis=1)  # a joint no contact moves: its limit always holds
        self.C0, self.h0 = C[keep], np.concatenate(limits)[keep]

    def _objective(self, problem: GraspProblem) -> None:
        c = np.zeros(self.N)
        self.M0 = None
        if self.objective == "min_normal_force":
            c[[off + 2 for off in self.offsets]] = 1.0
        elif self.objective == "min_max_normal_force":
            c[-1] = 1.0
        elif self.objective == "max_margin":
            c[-1] = -1.0
        else:  # Σ ‖τ‖²
            T = torque_map(problem).reshape(problem.n_joints, -1)
            k6 = 6 * self.k
            M = np.zeros((self.N, self.N))
            for c_ in range(len(self.cases)):
                Tc = T @ self.S0[c_ * k6 : (c_ + 1) * k6]
                M += Tc.T @ Tc
            self.M0 = M
        self.c = c
        self.tips = [
            off + j
            for cl, off in zip(self.laws, self.offsets, strict=True)
            if cl.law.tipping
            for j in (3, 4)
        ]
        self.quad = self.M0 is not None or bool(self.tips)


class Block:
    """The assembled numbers of one block at a guess (module docstring).

    Attributes:
        layout: The guess-independent :class:`Layout` (``laws``, ``offsets``, ``N``,
            ``key``: per contact ``(formulation, form, tipping)``, then the numbers of
            equilibrium rows, linear rows, extra unknowns, and whether the objective is
            quadratic).
        E, d, C, h, c, Q: Equilibrium, linear limits (rows of unit size), objective (``Q``
            None if linear; scaled so that its gradient is of order one).
        x0: The starting point; ``ebar`` the arms of the torsion scaling.
    """

    def __init__(self, lay: Layout, W0: NDArray[np.float64], margin: float | None) -> None:
        self.layout = lay
        self.laws, self.offsets, self.N, self.ne = lay.laws, lay.offsets, lay.N, lay.ne
        self.cases, self.k, self.scale, self.key = lay.cases, lay.k, lay.scale, lay.key
        self.mu, self.par, self.c, self.d = lay.mu, lay.par, lay.c, lay.d
        w0 = W0[lay.cases].reshape(len(lay.laws), 6)
        f0 = w0[:, 2]
        top = float(f0.max())
        self.top = top
        self.check_scale = max(top, lay.scale)
        fbar = np.maximum(f0, 1e-3 * top).tolist()
        ebar = [
            _arm(cl, f) if t else 1.0 for cl, f, t in zip(lay.laws, fbar, lay.torsion, strict=True)
        ]
        self.ebar = np.array([e if e > 0.0 else 1.0 for e in ebar])
        self.kappa = lay.zero_arm / self.ebar
        cols = np.ones(self.N)
        cols[lay.tcols] = self.ebar
        self.cols = cols
        self.E = lay.E0 * cols
        C = lay.C0 * cols
        size = np.sqrt(np.einsum("ij,ij->i", C, C))
        self.C, self.h = C / size[:, None], lay.h0 / size
        self.Q = None
        if lay.M0 is not None:  # gradient Q x of order one at forces of the force scale
            M = lay.M0 * cols[:, None] * cols[None, :]
            top_q = float(np.max(np.diag(M)))
            self.Q = M / (lay.scale * (top_q if top_q > 0.0 else 1.0))
        if lay.tips:  # the proximal term on the tipping unknowns (TIPPING_PROX)
            if self.Q is None:
                self.Q = np.zeros((self.N, self.N))
            self.Q[lay.tips, lay.tips] += TIPPING_PROX / self.check_scale
        self.x0 = self._start(w0, margin)

    def _start(self, w0: NDArray[np.float64], margin: float | None) -> NDArray[np.float64]:
        """The unknowns at the guess, its torsion and tipping clipped to the exact limits."""
        x: list[float] = []
        ebar = self.ebar.tolist()
        for j, (cl, row) in enumerate(zip(self.laws, w0.tolist(), strict=True)):
            fx, fy, f, mx, my, mz = row
            x += (fx, fy, f)
            law = cl.law
            fp = max(f, 0.0)
            if law.tipping:
                c, g, b = law.params
                x += (math.copysign(min(abs(mx), b * fp), mx) / b,)
                x += (math.copysign(min(abs(my), c * fp**g * fp), my) / b,)
            t = 0.0
            if law.torsion and f > 0.0:
                spare = (cl.mu * f) ** 2 - fx * fx - fy * fy
                limit = math.sqrt(spare) * _arm(cl, f) if spare > 0.0 else 0.0
                t = math.copysign(min(abs(mz), limit), mz) / ebar[j]
            x.append(t)
        if self.ne and self.c[-1] > 0.0:  # z: the largest normal force
            x.append(self.top)
        elif self.ne:  # σ = s F: the guess's margin, else the least-squares one
            if margin is None:
                col = self.E[:, -1]
                r = self.d - self.E[:, :-1] @ np.array(x)
                margin = float(col @ r / max(col @ col, 1e-300)) / self.scale
            x.append(margin * self.scale)
        return np.array(x)

    # --- results ----------------------------------------------------------------------

    def wrenches(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The local wrenches (cases, k, 6) of the unknowns ``x``."""
        raw = self.layout.S0 @ (self.cols * x)
        return raw[: 6 * len(self.laws)].reshape(len(self.cases), self.k, 6)

    def margin(self, x: NDArray[np.float64]) -> float:
        """The margin scale ``s`` (1 unless ``max_margin``)."""
        return float(x[-1]) / self.scale if self.ne and self.c[-1] < 0.0 else 1.0
