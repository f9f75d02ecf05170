"""The numbers of one polished block: variables, equilibrium, limits and objective.

A *block* is the set of load cases solved together: one case for objectives whose cases are
independent (``min_normal_force``, ``min_joint_effort``), all cases for those that couple
them (``min_max_normal_force`` through the epigraph variable ``z``, ``max_margin`` through
the load scale ``s``). Its unknowns ``x`` are, per (case, contact), the scaled wrench
``(f_x, f_y, f_z, t)`` or, for a contact with tipping, ``(f_x, f_y, f_z, u_x, u_y, t)``
with ``m_z = ē t``, ``m_x = b u_x``, ``m_y = b u_y``; then ``z`` [N] or ``σ = s · F`` [N]
(``F`` the force scale). The compiled Newton function (``newton.py``) builds the
equilibrium rows ``E x = d`` itself (moment rows over the length scale) from the raw
grasp-map blocks, ``1/L`` and ``ē``; everything else it needs is assembled here: the
right-hand side ``d`` and the column of ``z``/``σ`` (floats, once per problem,
:class:`Layout`), the torsion scaling ``ē``, the linear limits ``C x ≤ h`` (rows of unit
size, numpy), the objective ``cᵀx + ½ xᵀQx`` (scaled so that its gradient is of order
one) and the clipped starting point (floats, once per guess, :class:`Block`), written
into the function's input buffer with a few copies (:meth:`Block.write`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from grasp.grasping.problem import GraspProblem
from grasp.solvers.conic import Geometry
from grasp.solvers.formulations import formulation_of
from grasp.solvers.formulations.base import Formulation, PolishLaw
from grasp.solvers.polish.newton import BlockKey
from grasp.solvers.tolerances import TIPPING_PROX

if TYPE_CHECKING:
    from grasp.solvers.polish.newton import Evaluator

#: Objectives whose load cases are coupled (solved as one block) and that have an extra
#: scalar unknown (``z`` or ``σ``).
COUPLED = ("min_max_normal_force", "max_margin")


class ContactLaw(NamedTuple):
    """A contact's formulation and :class:`PolishLaw` (its mu beside).

    A named tuple: one is made for every contact model (:func:`_law_of`). ``arm``: the
    torsion arm [m] at a normal force ``f`` > 0 [N], as a float (the law's own
    :meth:`Formulation.polish_arm` when cheap, else :meth:`Formulation.arm_of_float`).
    """

    formulation: Formulation
    law: PolishLaw
    mu: float
    model: object
    arm: Callable[[float], float]


def contact_laws(problem: GraspProblem) -> list[ContactLaw] | None:
    """Each contact's law, or None when a contact's kind is not polished."""
    out = []
    for c in problem.contacts:
        m = c.wrench_model
        hit = _LAWS.get(id(m))
        law = hit[1] if hit is not None and hit[0] is m else _law_of(m)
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
    out = None if law is None else ContactLaw(form, law, m.mu, m, _arm_of(form, law, m))
    if len(_LAWS) >= LAW_MEMO_SIZE:
        _LAWS.clear()
    _LAWS[id(m)] = (m, out)
    return out


def _arm_of(form: Formulation, law: PolishLaw, m) -> Callable[[float], float]:
    """``ContactLaw.arm``: the torsion arm [m] at ``f`` > 0 [N] (the law's own when cheap)."""
    if form.polish_arm_is_cheap:
        return form.polish_arm_of_float(law.form, law.params)
    return form.arm_of_float(m)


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
        if lo <= 0.0 and hi is None:
            continue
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
        return _no_linear_rows(k)
    return np.array(rows), np.array(limits)


@functools.lru_cache(maxsize=64)
def _no_linear_rows(k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """No linear limits on ``k`` contacts: ``C`` (0, k, 6) and ``h`` (0,), read-only."""
    C, h = np.zeros((0, k, 6)), np.zeros(0)
    C.flags.writeable = h.flags.writeable = False
    return C, h


def torque_map(problem: GraspProblem) -> NDArray[np.float64]:
    """(n_joints, k, 6): ``τ = Σ_i T[:, i] · λ_i`` for local wrenches ``λ_i``."""
    T = np.zeros((problem.n_joints, problem.n_contacts, 6))
    for i, c in enumerate(problem.contacts):
        J, Rf = c.jacobian, c.frame_world
        T[:, i, :3] = J[:3].T @ Rf
        T[:, i, 3:] = J[3:].T @ Rf
    return T


@dataclass(frozen=True)
class Shape:
    """What a block's layout takes from its contacts' kinds alone (one per kind pattern).

    Attributes:
        offsets, tcols, widths: Each contact's first unknown, its torsion unknown's column
            and its number of unknowns (6 with tipping, else 4).
        N, ne: Unknowns in all, and the extra ones (``z`` or ``σ``: 1 for
            :data:`COUPLED` objectives).
        S0: ((6 nb + ne) × N) raw local wrenches from the unknowns, with ``ē = 1`` and
            ``b = 1`` (read-only; :class:`Layout` multiplies the tipping columns by ``b``).
        tips: The tipping unknowns' columns (``u_x``, ``u_y`` of each tipping contact).
        c: The linear objective's gradient (read-only; zero for ``min_joint_effort``).
        c_list: ``c`` as floats.
        no_rows, no_limits: The empty linear limits ``C0`` (0 × N) and ``h0`` (read-only).
        held: The unknowns held at zero when every contact presses (floats, 1 at the
            torsion unknown of a contact without torsion; a copy is the mask ``R``).
        fz_at: The normal forces' entries of the unknowns: a slice when every contact has
            as many unknowns, else None (at ``offsets`` + 2).
    """

    offsets: list[int]
    tcols: list[int]
    widths: list[int]
    N: int
    ne: int
    S0: NDArray[np.float64]
    tips: list[int]
    c: NDArray[np.float64]
    c_list: list[float]
    no_rows: NDArray[np.float64]
    no_limits: NDArray[np.float64]
    held: list[float]
    fz_at: slice | None


@functools.lru_cache(maxsize=256)
def shape_of(kinds: tuple[tuple[bool, bool], ...], objective: str) -> Shape:
    """The :class:`Shape` of a block whose contacts are ``(tipping, torsion)`` ``kinds``."""
    ne = 1 if objective in COUPLED else 0
    offsets, tcols, n = [], [], 0
    for tipping, _ in kinds:
        offsets.append(n)
        tcols.append(n + (5 if tipping else 3))
        n += 6 if tipping else 4
    N = n + ne
    nb = len(kinds)
    S = np.zeros((6 * nb + ne, N))
    for j, ((tipping, torsion), off) in enumerate(zip(kinds, offsets, strict=True)):
        r = 6 * j
        S[r, off], S[r + 1, off + 1], S[r + 2, off + 2] = 1.0, 1.0, 1.0
        if tipping:
            S[r + 3, off + 3] = S[r + 4, off + 4] = 1.0
            S[r + 5, off + 5] = 1.0
        elif torsion:
            S[r + 5, off + 3] = 1.0
    if ne:
        S[6 * nb, N - 1] = 1.0
    c = np.zeros(N)
    if objective == "min_normal_force":
        c[[off + 2 for off in offsets]] = 1.0
    elif objective == "min_max_normal_force":
        c[-1] = 1.0
    elif objective == "max_margin":
        c[-1] = -1.0
    tips = [
        off + j for (tipping, _), off in zip(kinds, offsets, strict=True) if tipping for j in (3, 4)
    ]
    no_rows, no_limits = np.zeros((0, N)), np.zeros(0)
    for a in (S, c, no_rows, no_limits):
        a.flags.writeable = False
    widths = [6 if tipping else 4 for tipping, _ in kinds]
    held = [0.0] * N
    for (_, torsion), tc in zip(kinds, tcols, strict=True):
        if not torsion:
            held[tc] = 1.0
    w = widths[0] if widths else 4
    fz_at = slice(2, w * nb, w) if widths.count(w) == nb else None
    return Shape(
        offsets, tcols, widths, N, ne, S, tips, c, c.tolist(), no_rows, no_limits, held, fz_at
    )


class Parts(NamedTuple):
    """What a block's layout takes from its contacts' laws alone (:func:`_parts_of`).

    Attributes:
        shape: The block's :class:`Shape`.
        torsion, mu, par, zero_arm: Per contact: transmits ``m_z``, friction coefficient,
            the law's three parameters (flat, floats), the zero-force torsion arm [m].
        S0: ((6 nb + ne) × N) raw local wrenches from the unknowns (``ē = 1``; the
            tipping columns carry ``b``; read-only).
        forms: Per contact ``(formulation, form, tipping)`` (part of ``Layout.key``).
    """

    shape: Shape
    torsion: tuple[bool, ...]
    mu: list[float]
    par: list[float]
    zero_arm: list[float]
    S0: NDArray[np.float64]
    forms: tuple


#: Parts by the laws' identities and the objective; an entry keeps its laws (so an id is
#: not reused while its entry lives; laws are immutable). Cleared when full.
_PARTS: dict[tuple, tuple[list[ContactLaw], Parts]] = {}


def _parts_of(laws: list[ContactLaw], objective: str) -> Parts:
    """The :class:`Parts` of a block whose contacts have ``laws`` (made once per pattern)."""
    key = (objective, *map(id, laws))
    hit = _PARTS.get(key)
    if hit is not None:  # the entry's laws are alive: the same ids are the same laws
        return hit[1]
    sh = shape_of(tuple([(cl.law.tipping, cl.law.torsion) for cl in laws]), objective)
    S0 = sh.S0
    if sh.tips:  # u = m/b: the tipping columns carry b
        colb = np.ones(sh.N)
        for cl, off in zip(laws, sh.offsets, strict=True):
            if cl.law.tipping:
                colb[off + 3] = colb[off + 4] = cl.law.params[2]
        S0 = sh.S0 * colb
        S0.flags.writeable = False
    out = Parts(
        sh,
        tuple([cl.law.torsion for cl in laws]),
        [cl.mu for cl in laws],
        [float(v) for cl in laws for v in cl.law.params],
        [cl.law.zero_arm for cl in laws],
        S0,
        tuple([(cl.formulation, cl.law.form, cl.law.tipping) for cl in laws]),
    )
    if len(_PARTS) >= LAW_MEMO_SIZE:
        _PARTS.clear()
    _PARTS[key] = (list(laws), out)
    return out


class Layout:
    """The parts of a block that do not depend on the guess (made once per problem).

    The unknowns' torsion scaling ``ē`` is left at 1 here (``S0``, ``C0``, ``M0``);
    :class:`Block` multiplies the torsion columns by the guess's ``ē``. What depends only
    on the contacts' kinds is shared (:func:`shape_of`), what depends only on their laws
    too (:class:`Parts`, read-only: ``torsion``, ``mu``, ``par``, ``zero_arm``, ``S0``).
    The equilibrium rows are not made here: the compiled function builds them from the
    grasp maps, ``1/L``, the right-hand side ``d`` and the extra unknown's column ``e_col``
    (:func:`~grasp.solvers.polish.newton.equilibrium_rows`); :meth:`equilibrium` makes the
    same rows in numpy where they are needed outside it. The compiled function also reads
    the block's wrenches off its unknowns
    (:func:`~grasp.solvers.polish.newton.wrench_entries`: ``S0 (ē x)``, one product per
    entry).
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
        self.cases, self.k, self.scale, self.geo = cases, k, scale, geo
        self.laws = laws * len(cases)
        parts = _parts_of(self.laws, self.objective)
        sh = parts.shape
        self.ne, self.offsets, self.tcols, self.N = sh.ne, sh.offsets, sh.tcols, sh.N
        self.widths = sh.widths
        self.shape = sh
        self.fz_at = sh.fz_at  # the normal forces' entries of the unknowns
        #: The shape of the block's wrenches ``(cases, k, 6)``.
        self.wshape = (len(cases), k, 6)
        self.torsion, self.mu, self.par = parts.torsion, parts.mu, parts.par
        self.zero_arm = parts.zero_arm
        self.S0 = parts.S0
        self._right_hand_side(geo)
        self._limits(problem, rows)
        self.tips, self.c, self.M0 = sh.tips, sh.c, None
        self.c_last = sh.c_list[-1]  # z: 1, σ: −1
        if self.objective == "min_joint_effort":  # Σ ‖τ‖²
            self.M0 = self._effort(problem)
        self.quad = self.M0 is not None or bool(self.tips)
        m_eq = 6 * len(cases)
        self.key = BlockKey(parts.forms, m_eq, self.C0.shape[0], self.ne, self.quad, parts.torsion)
        #: The compiled function's inputs ``inv_L`` to ``mu`` (floats; :class:`Block` adds
        #: ``ebar``, ``par`` and ``kappa``).
        self.head = [self.inv_L, 0.0, *self.d, *self.e_col, *sh.c_list, *self.mu]

    def _right_hand_side(self, geo: Geometry) -> None:
        """``d`` and ``e_col`` as floats: ``E x = d`` with ``E``'s column of ``z``/``σ``.

        Per case, ``rs = (1, 1, 1, 1/L, 1/L, 1/L)``: ``d = −rs w_k`` (``max_margin``:
        ``−rs w_fixed``, or 0), ``e_col = rs w_k / F`` (``max_margin``; 0 for ``z``).
        """
        inv_L = self.inv_L = 1.0 / geo.length_scale
        rs = (1.0, 1.0, 1.0, inv_L, inv_L, inv_L)
        loads = geo.loads.tolist()
        d: list[float] = []
        e_col: list[float] = []
        if self.objective == "max_margin":
            fixed = geo.fixed.tolist() if geo.fixed is not None else None
            for kk in self.cases:
                e_col += [r * w / self.scale for r, w in zip(rs, loads[kk], strict=True)]
                d += [-r * w for r, w in zip(rs, fixed[kk], strict=True)] if fixed else [0.0] * 6
        else:
            for kk in self.cases:
                fx, fy, fz, mx, my, mz = loads[kk]
                d += (-fx, -fy, -fz, -inv_L * mx, -inv_L * my, -inv_L * mz)  # −rs w_k
            e_col = [0.0] * (6 * len(self.cases) * self.ne)
        self.d, self.e_col = d, e_col

    def equilibrium(self) -> NDArray[np.float64]:
        """``E0`` (m_eq × N): the equilibrium rows at ``ē = 1`` in numpy (moment rows / L).

        The same numbers as the compiled function's rows (times ``ē`` there): the least-
        squares margin of a guess needs them outside it.
        """
        k, nc, geo = self.k, len(self.cases), self.geo
        # one case's rows: [rs G_0 | rs G_1 | ...] (6 × 6k), rs = (1, 1, 1, 1/L, 1/L, 1/L)
        rows = np.array(geo.G.transpose(1, 0, 2), order="C").reshape(6, 6 * k)  # a copy
        rows[3:] *= self.inv_L
        E = np.zeros((6 * nc, self.S0.shape[0]))
        for c in range(nc):
            E[6 * c : 6 * c + 6, 6 * c * k : 6 * (c + 1) * k] = rows
        if self.ne:
            E[:, -1] = self.e_col
        return E @ self.S0

    def _limits(self, problem: GraspProblem, rows) -> None:
        C0, h0 = rows
        k, nc, nb = self.k, len(self.cases), len(self.laws)
        minmax = self.objective == "min_max_normal_force"
        if not C0.shape[0] and not minmax:
            self.C0, self.h0 = self.shape.no_rows, self.shape.no_limits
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

    def _effort(self, problem: GraspProblem) -> NDArray[np.float64]:
        """``M0`` (N × N): ``Σ ‖τ‖² = xᵀ M0 x`` over the block's cases (``ē = 1``)."""
        T = torque_map(problem).reshape(problem.n_joints, -1)
        k6 = 6 * self.k
        M = np.zeros((self.N, self.N))
        for c_ in range(len(self.cases)):
            Tc = T @ self.S0[c_ * k6 : (c_ + 1) * k6]
            M += Tc.T @ Tc
        return M


class Block:
    """The assembled numbers of one block at a guess (module docstring).

    Attributes:
        layout: The guess-independent :class:`Layout` (``laws``, ``offsets``, ``N``,
            ``key``: the :class:`~grasp.solvers.polish.newton.BlockKey` of its compiled
            function; ``d``, ``mu``, ``par``, ``c``).
        laws, offsets, N, key: The layout's.
        top, check_scale: The guess's largest normal force, and the larger of it and the
            force scale [N] (the scale of the checks).
        C, h, Q: The linear limits (rows of unit size) and the quadratic objective (None
            if linear; scaled so that its gradient is of order one).
        ebar, kappa: Per contact (lists of floats): the arm of the torsion scaling [m], the
            zero-force arm over it.
        cols: The column scaling (floats): ``ē`` at the torsion unknowns, 1 elsewhere.
        x0_list: The starting point (floats; :attr:`x0` as an array).
    """

    def __init__(self, lay: Layout, W0: NDArray[np.float64], margin: float | None) -> None:
        self.layout = lay
        self.laws, self.offsets, self.N, self.key = lay.laws, lay.offsets, lay.N, lay.key
        cases = lay.cases
        w0 = W0[cases[0]] if len(cases) == 1 else W0[cases].reshape(len(lay.laws), 6)
        rows = w0.tolist()
        f0 = [r[2] for r in rows]
        top = max(f0) if all(map(math.isfinite, f0)) else math.nan
        self.top = top
        self.check_scale = max(top, lay.scale)
        self.cols = cols = [1.0] * lay.N
        self.x0_list = self._start(rows, cols, margin)
        if lay.C0.shape[0]:
            C = lay.C0 * cols
            size = np.sqrt(np.einsum("ij,ij->i", C, C))
            self.C, self.h = C / size[:, None], lay.h0 / size
        else:
            self.C, self.h = lay.C0, lay.h0
        self.Q = None
        if lay.M0 is not None:  # gradient Q x of order one at forces of the force scale
            cv = np.array(cols)
            M = lay.M0 * cv[:, None] * cv[None, :]
            top_q = float(np.max(np.diag(M)))
            self.Q = M / (lay.scale * (top_q if top_q > 0.0 else 1.0))
        if lay.tips:  # the proximal term on the tipping unknowns (TIPPING_PROX)
            if self.Q is None:
                self.Q = np.zeros((lay.N, lay.N))
            self.Q[lay.tips, lay.tips] += TIPPING_PROX / self.check_scale

    def _start(self, w0: list, cols: list[float], margin: float | None) -> list[float]:
        """The unknowns at the guess, its torsion and tipping clipped to the exact limits.

        ``w0``: the guess's local wrenches as rows of floats. Sets ``ebar`` (the torsion
        arms at the guess's normal forces floored at 1e-3 of the largest, 1 where zero or
        without torsion), ``kappa`` and the torsion columns of ``cols``; one pass over the
        contacts.
        """
        lay = self.layout
        floor = 1e-3 * self.top
        x: list[float] = []
        self.ebar = ebar = []
        self.kappa = kappa = []
        for cl, row, torsion, zero, tc in zip(
            lay.laws, w0, lay.torsion, lay.zero_arm, lay.tcols, strict=True
        ):
            fx, fy, f, mx, my, mz = row
            t = 0.0
            if torsion:
                arm = cl.arm(f if f > floor else floor)
                e = arm if arm > 0.0 else 1.0
                cols[tc] = e
                if f > 0.0:
                    spare = (cl.mu * f) ** 2 - fx * fx - fy * fy
                    if f <= floor:  # the arm at f itself
                        arm = cl.arm(f)
                    limit = math.sqrt(spare) * arm if spare > 0.0 else 0.0
                    t = math.copysign(min(abs(mz), limit), mz) / e
            else:
                e = 1.0
            ebar.append(e)
            kappa.append(zero / e)
            law = cl.law
            if not law.tipping:
                x += (fx, fy, f, t)
            else:
                fp = max(f, 0.0)
                c, g, b = law.params
                ux = math.copysign(min(abs(mx), b * fp), mx) / b
                uy = math.copysign(min(abs(my), c * fp**g * fp), my) / b
                x += (fx, fy, f, ux, uy, t)
        if lay.ne and lay.c_last > 0.0:  # z: the largest normal force
            x.append(self.top)
        elif lay.ne:  # σ = s F: the guess's margin, else the least-squares one
            if margin is None:
                E = lay.equilibrium() * cols
                col = E[:, -1]
                r = np.array(lay.d) - E[:, :-1] @ np.array(x)
                margin = float(col @ r / max(col @ col, 1e-300)) / lay.scale
            x.append(margin * lay.scale)
        return x

    @property
    def x0(self) -> NDArray[np.float64]:
        """The starting point (array)."""
        return np.array(self.x0_list)

    def write(self, ev: Evaluator, masks: list | None = None) -> None:
        """Write the block's numbers into the inputs of ``ev``.

        ``ev``: the :class:`~grasp.solvers.polish.newton.Evaluator` of :attr:`key`; the
        grasp maps, the linear limits and ``Q`` through its views, the rest in one copy;
        ``masks``: the active-set masks ``R``, ``a``, ``at``, ``ac`` (the inputs after the
        numbers), written in the same copy if given.
        """
        lay = self.layout
        ev.G[...] = lay.geo.G
        if self.h.shape[0]:
            ev.C[...] = self.C
            ev.h[...] = self.h
        if self.Q is not None:
            ev.Q[...] = self.Q
        numbers = [*lay.head, *self.ebar, *lay.par, *self.kappa, 1e-15 * self.check_scale]
        if masks is None:
            ev.numbers[...] = numbers
        else:
            numbers += masks
            ev.tail[...] = numbers

    # --- results ----------------------------------------------------------------------

    def margin(self, x: Sequence[float]) -> float:
        """The margin scale ``s`` (1 unless ``max_margin``) of the unknowns ``x``."""
        lay = self.layout
        return float(x[-1]) / lay.scale if lay.ne and lay.c_last < 0.0 else 1.0
