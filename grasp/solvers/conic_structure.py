"""The conic program's structure: columns, sparsity pattern, cones, value maps (memoised).

The first pass of :mod:`grasp.solvers.conic` (see there for the program and the contact
kinds): :func:`structure` fixes, once per structure (contacts' models and
:class:`~grasp.solvers.spec.ContactSpec` kinds, which bounds exist, load cases, objective,
hand), the sparsity pattern of ``A`` and ``P``, the cones, and for every stored entry of
``A``, ``b`` and ``P`` a coefficient and the index of the value of θ it multiplies. The
second pass (the values) is :func:`grasp.solvers.conic.values`. Everything here is
importable from :mod:`grasp.solvers.conic` too.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from grasp.grasping.problem import GraspProblem
from grasp.solvers.formulations import formulation_of
from grasp.solvers.spec import ContactSpec

if TYPE_CHECKING:
    from collections.abc import Sequence

    from grasp.contact.models import ContactModel

    #: Contact specs: one list shared by every load case, or one list per load case.
    SpecsIn = Sequence[ContactSpec] | Sequence[Sequence[ContactSpec]]


@dataclass
class Layout:
    """Column indices of the variables."""

    n: int
    blocks: list[list[dict[str, int]]]  # [case][contact] -> {"fx":..,"t":..,"w1":..}
    z: int | None = None  # min-max epigraph variable
    s: int | None = None  # margin scale


@dataclass
class ConicData:
    """Clarabel data: ``P`` (upper triangle, CSC), ``q``, ``A`` (CSC), ``b``, cones."""

    P: sparse.csc_matrix
    q: NDArray[np.float64]
    A: sparse.csc_matrix
    b: NDArray[np.float64]
    cones: list[tuple]
    layout: Layout
    pattern: tuple = field(default=())


def _names(model, spec: ContactSpec) -> list[str]:
    out = ["fx", "fy", "fz"]
    if formulation_of(model).tipping:
        out += ["ux", "uy"]
    if model.has_torsion:
        out.append("t")
    if spec.kind == "ccp":
        out.append("w2")
        if formulation_of(model).tipping:  # the coupling rows' v_+, v_-, u
            out += ["cv1", "cv2", "cu"]
    return out


def per_case(problem: GraspProblem, specs: SpecsIn) -> list[list[ContactSpec]]:
    """Specs as ``[case][contact]``: one list per contact is shared by every load case."""
    specs = list(specs)
    if specs and isinstance(specs[0], ContactSpec):
        return [specs] * problem.n_cases
    if len(specs) != problem.n_cases:
        raise ValueError(f"{len(specs)} spec lists for {problem.n_cases} load cases")
    return [list(s) for s in specs]


def layout_for(problem: GraspProblem, specs: SpecsIn) -> Layout:
    """Assign columns: per load case, per contact, then z / s."""
    specs = per_case(problem, specs)
    n = 0
    blocks = []
    for k in range(problem.n_cases):
        case = []
        for c, spec in zip(problem.contacts, specs[k], strict=True):
            idx = {}
            for name in _names(c.wrench_model, spec):
                idx[name] = n
                n += 1
            case.append(idx)
        blocks.append(case)
    lay = Layout(n=n, blocks=blocks)
    if problem.objective == "min_max_normal_force":
        lay.z = n
        n += 1
    if problem.objective == "max_margin":
        lay.s = n
        n += 1
    lay.n = n
    return lay


#: Wrench component j of a contact -> its variable name (``λ_j = scale_j · x_name``).
_COMPONENT = {0: "fx", 1: "fy", 2: "fz", 3: "ux", 4: "uy", 5: "t"}


def local_map(
    model: ContactModel, spec: ContactSpec, idx: dict[str, int]
) -> list[tuple[int, int, float]]:
    """Entries ``(wrench component j, column, scale)``: ``λ_j = scale · x_col``."""
    scales = (1.0, 1.0, 1.0, spec.tip_x, spec.tip_y, spec.arm)
    return [(j, idx[name], scales[j]) for j, name in _COMPONENT.items() if name in idx]


def structure_key(problem: GraspProblem, specs: SpecsIn) -> tuple:
    """What fixes the pattern and the cones: equal keys share one :class:`Structure`."""
    specs = per_case(problem, specs)
    per_contact = tuple(
        (
            type(c.wrench_model),
            c.wrench_model.has_torsion,
            c.normal_force_bounds[0] > 0.0,
            c.normal_force_bounds[1] is not None,
        )
        for c in problem.contacts
    )
    kinds = tuple(tuple(s.kind for s in case) for case in specs)
    return (
        per_contact,
        kinds,
        problem.n_cases,
        problem.objective,
        problem.normal_force_budget is not None,
        problem.n_joints if problem.torque_limits is not None else -1,
        problem.n_joints if problem.objective == "min_joint_effort" else -1,
    )


class _Offsets:
    """Where each kind of value sits in θ (:func:`values`)."""

    PER_CONTACT = ("mu", "lo", "hi")
    PER_SPEC = (
        "ccp_a",
        "ccp_r",
        "ccp_s",
        "ccp_p",
        "ccp_m",
        "tip_s",
        "tip_o",
        "ccp_w",
        "cpl_k",
        "cpl_m",
        "cpl_e",
        "cpl_o",
        "cpl_v1",
        "cpl_v2",
        "cpl_u1",
        "cpl_u2",
        "cpl_f2",
        "cpl_y",
    )

    def __init__(self, K: int, k: int, n: int, nv_tau: int, nv_eff: int) -> None:
        self.K, self.k, self.n = K, k, n
        pos = 1  # θ[0] = 1: constants
        self.eq = pos
        pos += K * k * 36
        self.load = pos
        pos += 6 * K
        self.fixed = pos
        pos += 6 * K
        for name in self.PER_CONTACT:
            setattr(self, name, pos)
            pos += k
        for name in self.PER_SPEC:
            setattr(self, name, pos)
            pos += K * k
        self.budget = pos
        pos += 1
        self.tau_b = pos  # the torque rows' right-hand sides 1 ∓ τ_0/τ_max, (2 nv)
        pos += 2 * max(nv_tau, 0)
        self.tau = pos
        pos += K * max(nv_tau, 0) * n
        self.eff = pos
        pos += K * n * n if nv_eff >= 0 else 0
        self.size = pos

    def of_eq(self, k: int, i: int, r: int, j: int) -> int:
        return self.eq + ((k * self.k + i) * 6 + r) * 6 + j

    def of_spec(self, name: str, k: int, i: int) -> int:
        return getattr(self, name) + k * self.k + i


class _Rows:
    """Rows of ``A`` with ``b``: every entry is ``coef · θ[src]`` (src 0: the constant 1)."""

    def __init__(self) -> None:
        self.r: list[int] = []
        self.c: list[int] = []
        self.coef: list[float] = []
        self.src: list[int] = []
        self.b_coef: list[float] = []
        self.b_src: list[int] = []
        self.cones: list[tuple] = []

    def add(self, rows: list[list[tuple]], rhs: list, cone: tuple) -> None:
        """``rows``: per row ``(col, coef)`` or ``(col, coef, src)``; ``rhs`` likewise."""
        for entries, bb in zip(rows, rhs, strict=True):
            m = len(self.b_coef)
            for e in entries:
                self.r.append(m)
                self.c.append(e[0])
                self.coef.append(float(e[1]))
                self.src.append(e[2] if len(e) > 2 else 0)
            bc, bs = bb if isinstance(bb, tuple) else (bb, 0)
            self.b_coef.append(float(bc))
            self.b_src.append(bs)
        self.cones.append(cone)


def _contact_rows(rows: _Rows, model, kind: str, idx, o: _Offsets, k: int, i: int) -> None:
    fx, fy, fz = idx["fx"], idx["fy"], idx["fz"]
    mu = o.mu + i
    if kind == "ellipsoid":
        t = idx["t"]
        rows.add([[(fz, -1.0, mu)], [(fx, -1.0)], [(fy, -1.0)], [(t, -1.0)]], [0.0] * 4, ("soc", 4))
    elif kind != "ccp":  # the restriction implies ‖f_t‖ ≤ μ f_z
        rows.add([[(fz, -1.0, mu)], [(fx, -1.0)], [(fy, -1.0)]], [0.0] * 3, ("soc", 3))
    if kind == "linear":
        t = idx["t"]
        rows.add(
            [[(fz, -1.0, mu), (t, 1.0)], [(fz, -1.0, mu), (t, -1.0)]], [0.0, 0.0], ("nonneg", 2)
        )
    if kind == "ccp":
        # (sequential.py, Eq. 2) in ω = w/σ (column "w2", σ = leg_scale(μ)), with
        # V = (μ²/σ)((1+2g) f − 2g f̄) − ω and C0 = σ f̄ (point mode: the force scale):
        # 2g ‖f_t‖² ≤ C0 V  as  ‖(2√(2g) f_t, C0 − V)‖ ≤ C0 + V
        t, w2 = idx["t"], idx["w2"]
        a, r, sq, bp, bm, sg = (
            o.of_spec(n, k, i) for n in ("ccp_a", "ccp_r", "ccp_s", "ccp_p", "ccp_m", "ccp_w")
        )
        rows.add(
            [
                [(fz, -1.0, a), (w2, 1.0)],
                [(fz, 1.0, a), (w2, -1.0)],
                [(fx, -2.0, r)],
                [(fy, -2.0, r)],
            ],
            [(1.0, bp), (1.0, bm), 0.0, 0.0],
            ("soc", 4),
        )
        # w f = ω (σ f) ≥ (1−2g)‖f_t‖² + t²  as  ‖(2√(1−2g) f_t, 2t, ω − σ f)‖ ≤ ω + σ f
        rows.add(
            [
                [(w2, -1.0), (fz, -1.0, sg)],
                [(fx, -2.0, sq)],
                [(fy, -2.0, sq)],
                [(t, -2.0)],
                [(w2, -1.0), (fz, 1.0, sg)],
            ],
            [0.0] * 5,
            ("soc", 5),
        )
    if "ux" in idx:
        ux, uy = idx["ux"], idx["uy"]
        rows.add([[(fz, -1.0), (ux, 1.0)], [(fz, -1.0), (ux, -1.0)]], [0.0, 0.0], ("nonneg", 2))
        if kind != "relaxed":
            ks, ko = o.of_spec("tip_s", k, i), o.of_spec("tip_o", k, i)
            rows.add(
                [[(fz, -1.0, ks), (uy, 1.0)], [(fz, -1.0, ks), (uy, -1.0)]],
                [(1.0, ko), (1.0, ko)],
                ("nonneg", 2),
            )
            _coupling_rows(rows, idx, o, k, i)


def _coupling_rows(rows: _Rows, idx, o: _Offsets, k: int, i: int) -> None:
    """The hemicylinder's eight coupling rows, over ``b``, in the scaled unknowns.

    :func:`grasp.contact.patch.rectangle_coupling_rows` with ``a = κ b``, ``m_x = b u_x``,
    ``m_y = b u_y``, ``m_z = e_s t``: the coefficient of ``f_x`` is ``s1``, of ``f_y``
    ``s2 κ``, of ``f_z`` ``−μ(1+κ)``, of ``u_x, u_y`` ``σ s1 μ, σ s2 μ s_y/b`` and of ``t``
    ``σ e_s/b``; ``κ``, ``μ(1+κ)``, ``μ s_y/b``, ``e_s/b`` and the offset are values
    (:class:`~grasp.solvers.spec.ContactSpec`: ``couple_kappa``, ``couple_offset``). The
    restriction (``"ccp"``) adds to the row of sign ``s2`` the terms ``c_v v_s2 + c_u u``
    with the cones ``v_s2 f_z ≥ p_s2²`` (``p_s2 = μ f_z − s2 f_y``) and ``u f_z ≥ f̄²``
    (:meth:`~grasp.solvers.formulations.hemicylinder.HemicylinderFormulation.restriction_spec`).
    """
    from grasp.contact.patch import rectangle_coupling_rows

    cols = [idx["fx"], idx["fy"], idx["fz"], idx["ux"], idx["uy"], idx.get("t")]
    # each coefficient's size is a value: 1, κ, μ(1+κ), μ, μ s_y/b, e_s/b (m_y = s_y u_y:
    # 0 in point mode); its sign the rows' own (the rows at a = b = μ = 1)
    size = [0, o.of_spec("cpl_k", k, i), o.of_spec("cpl_m", k, i), o.mu + i]
    size += [o.of_spec("cpl_y", k, i), o.of_spec("cpl_e", k, i)]
    entries, rhs = [], []
    for signs in rectangle_coupling_rows(1.0, 1.0, 1.0):
        row = [
            (col, 1.0 if c > 0 else -1.0, src)
            for col, c, src in zip(cols, signs, size, strict=True)
            if col is not None
        ]
        if "cu" in idx:  # the restriction's v_s2 and u (s2 = signs[1])
            one = signs[1] > 0
            row.append(
                (idx["cv1" if one else "cv2"], 1.0, o.of_spec("cpl_v1" if one else "cpl_v2", k, i))
            )
            row.append((idx["cu"], 1.0, o.of_spec("cpl_u1" if one else "cpl_u2", k, i)))
        entries.append(row)
        rhs.append((-1.0, o.of_spec("cpl_o", k, i)))
    rows.add(entries, rhs, ("nonneg", 8))
    if "cu" in idx:
        fy, fz = idx["fy"], idx["fz"]
        for name, s2 in (("cv1", 1.0), ("cv2", -1.0)):
            v = idx[name]
            # v f ≥ p² as ‖(2p, v − f)‖ ≤ v + f, p = μ f − s2 f_y
            rows.add(
                [
                    [(v, -1.0), (fz, -1.0)],
                    [(fz, -2.0, o.mu + i), (fy, 2.0 * s2)],
                    [(v, -1.0), (fz, 1.0)],
                ],
                [0.0, 0.0, 0.0],
                ("soc", 3),
            )
        u = idx["cu"]
        # u f ≥ f̄² as ‖(2 f̄, u − f)‖ ≤ u + f
        rows.add(
            [[(u, -1.0), (fz, -1.0)], [], [(u, -1.0), (fz, 1.0)]],
            [0.0, (1.0, o.of_spec("cpl_f2", k, i)), 0.0],
            ("soc", 3),
        )


@dataclass
class Structure:
    """The value-independent part of a conic program (module docstring).

    Attributes:
        key: :func:`structure_key` of the problem and specs it was made for.
        layout: Column indices.
        offsets: Where each value sits in θ.
        A_pattern: ``(indptr, indices, shape)`` of ``A`` (CSC, explicit zeros kept).
        a_coef, a_src: ``A.data = a_coef · θ[a_src]``.
        b_coef, b_src: ``b = b_coef · θ[b_src]``.
        P_pattern, p_coef, p_src: the same for ``P`` (upper triangle; empty unless
            ``min_joint_effort``).
        q: The linear objective (structure only).
        cones: ``(kind, size)`` per cone.
            w_flat, w_cols: ``W.flat[w_flat] = S.flat[w_flat] · x[w_cols]`` gives the local
            wrenches from a solution (``S`` the per-component scales).
    """

    key: tuple
    layout: Layout
    offsets: _Offsets
    A_pattern: tuple
    a_coef: NDArray[np.float64]
    a_src: NDArray[np.int64]
    b_coef: NDArray[np.float64]
    b_src: NDArray[np.int64]
    P_pattern: tuple
    p_coef: NDArray[np.float64]
    p_src: NDArray[np.int64]
    q: NDArray[np.float64]
    cones: list[tuple]
    w_flat: NDArray[np.int64]
    w_cols: NDArray[np.int64]

    @functools.cached_property
    def pattern_lists(self) -> tuple[tuple[list[int], list[int]], tuple[list[int], list[int]]]:
        """``((indptr, indices) of A, (indptr, indices) of P)`` as Python lists (made once).

        What :mod:`grasp.solvers.clarabel` hands to Clarabel with each new solver.
        """
        return (
            (self.A_pattern[0].tolist(), self.A_pattern[1].tolist()),
            (self.P_pattern[0].tolist(), self.P_pattern[1].tolist()),
        )

    @property
    def pattern(self) -> tuple:
        """Hashable pattern of ``A``, ``P`` and the cones."""
        return (
            tuple(self.A_pattern[0]),
            tuple(self.A_pattern[1]),
            tuple(self.P_pattern[0]),
            tuple(self.P_pattern[1]),
            tuple(self.cones),
        )


#: Structures made so far, by :func:`structure_key` (a memo of a pure function: a structure
#: depends on its key alone and is never modified, so sharing one is safe across threads).
_STRUCTURES: dict[tuple, Structure] = {}

#: Largest number of memoised structures (the memo is cleared when it is full).
STRUCTURE_MEMO_SIZE = 256


def structure(problem: GraspProblem, specs: SpecsIn, key: tuple | None = None) -> Structure:
    """The pattern, cones and value maps of the program for ``problem`` entered as ``specs``.

    Memoised by :func:`structure_key` (the structure depends on nothing else); the arrays of
    the returned structure are read-only. ``key``: the structure key, if already computed.
    """
    specs = per_case(problem, specs)
    if key is None:
        key = structure_key(problem, specs)
    st = _STRUCTURES.get(key)
    if st is None:
        st = _build_structure(problem, specs, key)
        if len(_STRUCTURES) >= STRUCTURE_MEMO_SIZE:
            _STRUCTURES.clear()
        _STRUCTURES[key] = st
    return st


def _build_structure(problem: GraspProblem, specs, key: tuple) -> Structure:
    lay = layout_for(problem, specs)
    K, k, n = problem.n_cases, problem.n_contacts, lay.n
    has_tau = problem.torque_limits is not None
    effort = problem.objective == "min_joint_effort"
    nv = problem.n_joints
    o = _Offsets(K, k, n, nv if has_tau else -1, nv if effort else -1)
    rows = _Rows()
    models = problem.models
    # equilibrium, one 6-row zero cone per load case: Σ_i rs G_i S_i x_i (+ rs w s) = -rs w
    for kk in range(K):
        eq: list[list[tuple]] = [[] for _ in range(6)]
        for i, (model, spec) in enumerate(zip(models, specs[kk], strict=True)):
            for j, col, _ in local_map(model, spec, lay.blocks[kk][i]):
                for r in range(6):
                    eq[r].append((col, 1.0, o.of_eq(kk, i, r, j)))
        if lay.s is not None:  # s·w scaled, a fixed load w_ext (default 0) on the right
            for r in range(6):
                eq[r].append((lay.s, 1.0, o.load + 6 * kk + r))
            rhs: list = [(-1.0, o.fixed + 6 * kk + r) for r in range(6)]
        else:
            rhs = [(-1.0, o.load + 6 * kk + r) for r in range(6)]
        rows.add(eq, rhs, ("zero", 6))
    # contact constraints and bounds
    for kk in range(K):
        for i, (c, spec) in enumerate(zip(problem.contacts, specs[kk], strict=True)):
            idx = lay.blocks[kk][i]
            _contact_rows(rows, c.wrench_model, spec.kind, idx, o, kk, i)
            lo, hi = c.normal_force_bounds
            if lo > 0.0:
                rows.add([[(idx["fz"], -1.0)]], [(-1.0, o.lo + i)], ("nonneg", 1))
            if hi is not None:
                rows.add([[(idx["fz"], 1.0)]], [(1.0, o.hi + i)], ("nonneg", 1))
            if lay.z is not None:
                rows.add([[(idx["fz"], 1.0), (lay.z, -1.0)]], [0.0], ("nonneg", 1))
        if problem.normal_force_budget is not None:
            rows.add(
                [[(lay.blocks[kk][i]["fz"], 1.0) for i in range(k)]],
                [(1.0, o.budget)],
                ("nonneg", 1),
            )
    # joint torques within the bounds (GraspProblem.torque_bounds), rows of unit size:
    # H_k x / τ_max ≤ 1 − τ_0/τ_max and −H_k x / τ_max ≤ 1 + τ_0/τ_max
    if has_tau:
        rhs_t = [(1.0, o.tau_b + j) for j in range(2 * nv)]
        for kk in range(K):
            cols = sorted({col for blk in lay.blocks[kk] for col in blk.values()})
            base = o.tau + kk * nv * n
            plus = [[(col, 1.0, base + j * n + col) for col in cols] for j in range(nv)]
            minus = [[(col, -1.0, base + j * n + col) for col in cols] for j in range(nv)]
            rows.add(plus + minus, rhs_t, ("nonneg", 2 * nv))
    # objective
    q = np.zeros(n)
    pr: list[int] = []
    pc: list[int] = []
    psrc: list[int] = []
    if problem.objective == "min_normal_force":
        for kk in range(K):
            for blk in lay.blocks[kk]:
                q[blk["fz"]] = 1.0
    elif problem.objective == "min_max_normal_force":
        q[lay.z] = 1.0
    elif problem.objective == "max_margin":
        q[lay.s] = -1.0
    else:  # min_joint_effort: Σ_k ‖H_k x‖², ½ xᵀ(2 HᵀH)x
        for kk in range(K):
            cols = sorted({col for blk in lay.blocks[kk] for col in blk.values()})
            for a_, ca in enumerate(cols):
                for cb in cols[a_:]:
                    pr.append(ca)
                    pc.append(cb)
                    psrc.append(o.eff + (kk * n + ca) * n + cb)
    m = len(rows.b_coef)
    A_pattern, order = _csc_pattern(rows.r, rows.c, m, n)
    P_pattern, porder = _csc_pattern(pr, pc, n, n)
    # wrench gather: W[k, i, j] = S[k, i, j] · x[col]
    w_flat, w_cols = [], []
    for kk in range(K):
        for i, (model, spec) in enumerate(zip(models, specs[kk], strict=True)):
            for j, col, _ in local_map(model, spec, lay.blocks[kk][i]):
                w_flat.append((kk * k + i) * 6 + j)
                w_cols.append(col)
    w_flat_a = np.array(w_flat, dtype=np.int64)
    st = Structure(
        key=key,
        layout=lay,
        offsets=o,
        A_pattern=A_pattern,
        a_coef=np.asarray(rows.coef)[order],
        a_src=np.asarray(rows.src, dtype=np.int64)[order],
        b_coef=np.asarray(rows.b_coef),
        b_src=np.asarray(rows.b_src, dtype=np.int64),
        P_pattern=P_pattern,
        p_coef=np.ones(len(psrc))[porder],
        p_src=np.asarray(psrc, dtype=np.int64)[porder] if psrc else np.zeros(0, dtype=np.int64),
        q=q,
        cones=rows.cones,
        w_flat=w_flat_a,
        w_cols=np.array(w_cols, dtype=np.int64),
    )
    for arr in (*st.A_pattern[:2], *st.P_pattern[:2], st.a_coef, st.a_src, st.b_coef, st.b_src):
        arr.setflags(write=False)
    for arr in (st.p_coef, st.p_src, st.q, st.w_flat, st.w_cols):
        arr.setflags(write=False)
    return st


def _csc_pattern(r, c, m: int, n: int) -> tuple[tuple, NDArray[np.int64]]:
    """CSC ``(indptr, indices, shape)`` of entries (r, c), and the order that sorts them."""
    r = np.asarray(r, dtype=np.int64)
    c = np.asarray(c, dtype=np.int64)
    order = np.lexsort((r, c))
    counts = np.bincount(c, minlength=n)
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return (indptr, r[order], (m, n)), order
