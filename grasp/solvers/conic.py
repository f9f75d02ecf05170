"""The grip-force problem as one conic program in Clarabel's standard form.

``min ½ xᵀPx + qᵀx  s.t.  A x + s = b,  s ∈ K`` (K a product of zero, non-negative and
second-order cones). The program is built in two passes:

- :func:`structure` (once per structure: contacts' models and :class:`ContactSpec` kinds,
  which bounds exist, load cases, objective, hand): the sparsity pattern of ``A`` and ``P``,
  the cones, and for every stored entry of ``A``, ``b`` and ``P`` a coefficient and the
  index of the *value* it multiplies (a flat vector θ of grasp-map entries, loads, friction
  coefficients, bounds, torsion arms, linearisation points, torque maps);
- :func:`values` (per grasp or step, vectorised): θ from the problem and the specs, then
  ``A.data = coef_A · θ[src_A]``, likewise ``b`` and ``P.data``.

:func:`assemble` is the two together. :class:`grasp.solvers.clarabel.ClarabelProgram`
keeps the structure and re-solves new values with ``DefaultSolver.update``; every explicit
zero is kept, so the pattern is fixed by the structure alone.

Variables per load case and contact are the *scaled* local wrench (theory §7: optimise
``m/e``, not ``m``): ``(f_x, f_y, f_z)`` in N, the torsion ``t = m_z/e_s`` in N with a
scaling arm ``e_s`` [m], and for a hemicylinder the tipping moments ``u_x = m_x/b``,
``u_y = m_y/s_y`` in N. Equilibrium rows for moments are divided by the problem's length
scale so that every row is in newtons.

Contact kinds (how a contact enters the program):

- ``"point"``: ``‖(f_x, f_y)‖ ≤ μ f_z``;
- ``"ellipsoid"``: ``‖(f_x, f_y, t)‖ ≤ μ f_z`` with ``m_z = e t`` (fixed patch, theory §5);
- ``"linear"``: ``‖f_t‖ ≤ μ f_z`` and ``|t| ≤ μ f_z``;
- ``"ccp"``: the convex restriction of the exact variable patch used by
  :mod:`grasp.solvers.sequential` (see there), with two second-order cones:
  ``2g‖f_t‖²/f̄ + w ≤ μ²((1+2g) f − 2g f̄)`` and ``w f ≥ (1−2g)‖f_t‖² + t²``, written in
  ``ω = w/σ`` with the legs' scale σ of :func:`grasp.solvers.spec.leg_scale` (σ = μ for a
  friction coefficient far from 1, so that no cone carries μ²);
- ``"relaxed"``: ``‖f_t‖ ≤ μ f_z`` with free torsion (and free ``m_y`` for a
  hemicylinder): an outer approximation used to certify infeasibility.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import sparse

from grasp.grasping.problem import GraspProblem

# the first pass (the structure), re-exported: grasp.solvers.conic is the public path
from grasp.solvers.conic_structure import (  # noqa: F401
    STRUCTURE_MEMO_SIZE,
    ConicData,
    Layout,
    Structure,
    layout_for,
    local_map,
    per_case,
    structure,
    structure_key,
)
from grasp.solvers.equilibrium import Geometry, force_scale_of, grasp_maps  # noqa: F401
from grasp.solvers.spec import KINDS, ContactSpec, leg_scale  # noqa: F401 (KINDS re-exported)

if TYPE_CHECKING:
    from collections.abc import Sequence

    from grasp.contact.models import ContactModel

    #: Contact specs: one list shared by every load case, or one list per load case.
    SpecsIn = Sequence[ContactSpec] | Sequence[Sequence[ContactSpec]]


def spec_arrays(
    specs: list[list[ContactSpec]], models: Sequence[ContactModel], force_scale: float = 1.0
) -> dict[str, NDArray[np.float64]]:
    """Per (case, contact) values of the specs.

    Returns the component scales ``S`` (K, k, 6) and the ``"ccp"``, tipping and coupling
    coefficients (18, K, k) that θ holds: ``(μ²/σ)(1+2g)``, ``√(2g)``, ``√(1−2g)``,
    ``C0 ∓ (μ²/σ) 2g f̄`` with ``C0 = σ f̄``, the two tipping values, σ, and the coupling
    rows' ``κ``, ``μ(1+κ)``, ``e_s/b``, offset, the coefficients of ``v_±``, ``u``,
    ``2 f̄`` and ``μ s_y/b`` (the rows of
    :func:`grasp.solvers.conic_structure._contact_rows`, σ =
    :func:`~grasp.solvers.spec.leg_scale` of μ). A point-mode
    ``"ccp"`` contact is the restriction with ``g = 0`` and no torsion (``m_z = 0``,
    ``‖f_t‖ ≤ μ f``, exact for every patch), its cone constant ``force_scale`` [N].
    """
    K, k = len(specs), len(models)
    S = np.ones((K, k, 6))
    # ccp_a, ccp_r, ccp_s, ccp_p, ccp_m, tip_s, tip_o, ccp_w, cpl_k, cpl_m, cpl_e, cpl_o,
    # cpl_v1, cpl_v2, cpl_u1, cpl_u2, cpl_f2, cpl_y (_Offsets.PER_SPEC)
    vals = np.zeros((18, K, k))
    vals[7] = 1.0
    for kk, case in enumerate(specs):
        for i, (spec, model) in enumerate(zip(case, models, strict=True)):
            S[kk, i, 3] = spec.tip_x
            S[kk, i, 4] = spec.tip_y
            S[kk, i, 5] = spec.arm
            vals[5, kk, i] = spec.tip_slope
            vals[6, kk, i] = spec.tip_offset
            if spec.tip_x > 0.0:  # the coupling rows of a hemicylinder, over b
                vals[8, kk, i] = spec.couple_kappa
                vals[9, kk, i] = model.mu * (1.0 + spec.couple_kappa)
                vals[10, kk, i] = 0.0 if spec.point_mode else spec.arm / spec.tip_x
                vals[11, kk, i] = spec.couple_offset
                vals[12:14, kk, i] = spec.couple_v
                vals[14:16, kk, i] = spec.couple_u
                vals[16, kk, i] = 2.0 * spec.couple_fbar
                vals[17, kk, i] = model.mu * spec.tip_y / spec.tip_x
            if spec.kind == "ccp":
                g2 = 0.0 if spec.point_mode else 2.0 * spec.slope
                sigma = leg_scale(model.mu)
                c0 = force_scale if spec.point_mode else sigma * spec.fbar
                m2 = model.mu * model.mu / sigma
                tangent = m2 * g2 * spec.fbar
                vals[7, kk, i] = sigma
                vals[0, kk, i] = m2 * (1.0 + g2)
                vals[1, kk, i] = math.sqrt(g2)
                vals[2, kk, i] = math.sqrt(max(1.0 - g2, 0.0))
                vals[3, kk, i] = c0 - tangent
                vals[4, kk, i] = c0 + tangent
                if spec.point_mode:
                    S[kk, i, 5] = 0.0
    return {"S": S, "coef": vals}


def theta(
    st: Structure,
    problem: GraspProblem,
    arrays: dict[str, NDArray[np.float64]],
    geometry: Geometry,
) -> NDArray[np.float64]:
    """The value vector θ of ``problem`` (module docstring)."""
    o = st.offsets
    K, k = o.K, o.k
    th = np.empty(o.size)
    th[0] = 1.0
    L = geometry.length_scale
    rs = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    S = arrays["S"]
    # written in place (θ's slices are contiguous): (rs G_i) S, as one product per entry
    np.multiply(
        rs[:, None] * geometry.G,
        S[:, :, None, :],
        out=th[o.eq : o.eq + K * k * 36].reshape(K, k, 6, 6),
    )
    np.multiply(rs, geometry.loads, out=th[o.load : o.load + 6 * K].reshape(K, 6))
    fixed = geometry.fixed
    th[o.fixed : o.fixed + 6 * K] = 0.0 if fixed is None else (rs[None, :] * fixed).ravel()
    mu, lo, hi = [], [], []
    for c in problem.contacts:
        mu.append(c.wrench_model.mu)
        f_min, f_max = c.normal_force_bounds
        lo.append(f_min)
        hi.append(np.nan if f_max is None else f_max)
    th[o.mu : o.mu + 3 * k] = mu + lo + hi  # mu, lo, hi are consecutive in θ
    th[o.ccp_a : o.ccp_a + len(o.PER_SPEC) * K * k] = arrays["coef"].ravel()
    th[o.budget] = problem.normal_force_budget or 0.0
    if o.eff > o.tau or o.size > o.eff:
        H = torque_matrices_of(st, problem, S)
        if o.eff > o.tau:
            tmax = problem.torque_limits
            th[o.tau : o.eff] = (H / tmax[None, :, None]).ravel()
            ratio = problem.torque_offset / tmax  # exactly 0 without an offset
            th[o.tau_b : o.tau] = np.concatenate([1.0 - ratio, 1.0 + ratio])
        if o.size > o.eff:
            th[o.eff :] = (2.0 * np.einsum("kja,kjb->kab", H, H)).ravel()
    return th


def values_many(
    st: Structure,
    problem: GraspProblem,
    arrays: dict[str, NDArray[np.float64]],
    G: NDArray[np.float64],
    lengths: NDArray[np.float64],
    loads: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``A.data`` and ``b`` (n, ·) of n grasps that differ only in geometry (vectorised).

    Grasp ``g`` has the grasp maps ``G[g]`` (k, 6, 6), length scale ``lengths[g]`` and loads
    ``loads[g]`` (K, 6); everything else (models, specs ``arrays``, bounds) is
    ``problem``'s, which must have no hand data. Row g equals :func:`values` of that grasp.
    """
    if problem.has_hand:
        raise ValueError("values_many is for problems without hand data")
    o = st.offsets
    K, k = o.K, o.k
    n = G.shape[0]
    base = theta(st, problem, arrays, Geometry(G[0], float(lengths[0]), loads[0]))
    th = np.repeat(base[None, :], n, axis=0)
    rs = np.ones((n, 6))
    rs[:, 3:] = 1.0 / lengths[:, None]
    S = arrays["S"]
    th[:, o.eq : o.eq + K * k * 36] = (
        rs[:, None, None, :, None] * G[:, None, :, :, :] * S[None, :, :, None, :]
    ).reshape(n, -1)
    th[:, o.load : o.load + 6 * K] = (rs[:, None, :] * loads).reshape(n, -1)
    return st.a_coef * th[:, st.a_src], st.b_coef * th[:, st.b_src]


def torque_matrices_of(
    st: Structure, problem: GraspProblem, S: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(K, nv, n) ``H_k`` with ``τ_k = H_k x`` (vectorised)."""
    K, k, n = st.offsets.K, st.offsets.k, st.layout.n
    J = np.array([c.jacobian for c in problem.contacts])  # (k, 6, nv)
    R = np.array([c.frame_world for c in problem.contacts])  # (k, 3, 3)
    # τ from local component j of contact i: J_iᵀ [R e_j; 0] or J_iᵀ [0; R e_j]
    T = np.concatenate(
        [np.einsum("iav,iaj->ivj", J[:, :3], R), np.einsum("iav,iaj->ivj", J[:, 3:], R)], axis=2
    )  # (k, nv, 6)
    H = np.zeros((K * n, problem.n_joints))
    kk, rest = np.divmod(st.w_flat, k * 6)
    i, j = np.divmod(rest, 6)
    H[kk * n + st.w_cols] = T[i, :, j] * S.reshape(-1)[st.w_flat][:, None]
    return H.reshape(K, n, -1).transpose(0, 2, 1)


@dataclass
class Values:
    """The numbers of one program: ``A.data``, ``b``, ``P.data`` (``q`` is structural)."""

    A: NDArray[np.float64]
    b: NDArray[np.float64]
    P: NDArray[np.float64]
    S: NDArray[np.float64]  # (K, k, 6) component scales


def values(
    st: Structure,
    problem: GraspProblem,
    specs: SpecsIn,
    geometry: Geometry | None = None,
    force_scale: float | None = None,
    arrays: dict[str, NDArray[np.float64]] | None = None,
) -> Values:
    """``A.data``, ``b`` and ``P.data`` of ``problem`` and ``specs`` on structure ``st``.

    ``arrays`` (from :func:`spec_arrays` of the same specs and models) saves recomputing them.
    """
    geometry = geometry or Geometry.of(problem)
    if arrays is None:
        fs = force_scale_of(problem, geometry) if force_scale is None else force_scale
        arrays = spec_arrays(per_case(problem, specs), problem.models, fs)
    th = theta(st, problem, arrays, geometry)
    P = st.p_coef * th[st.p_src] if st.p_src.size else np.zeros(0)
    return Values(st.a_coef * th[st.a_src], st.b_coef * th[st.b_src], P, arrays["S"])


def wrenches_of(st: Structure, S: NDArray[np.float64], x: ArrayLike) -> NDArray[np.float64]:
    """Local contact wrenches (K, k, 6) from a solution vector (``S`` from :class:`Values`)."""
    K, k = st.offsets.K, st.offsets.k
    W = np.zeros(K * k * 6)
    W[st.w_flat] = S.reshape(-1)[st.w_flat] * np.asarray(x)[st.w_cols]
    return W.reshape(K, k, 6)


def to_data(st: Structure, vals: Values) -> ConicData:
    """The :class:`ConicData` (scipy matrices) of a structure and its values."""
    indptr, indices, shape = st.A_pattern
    A = sparse.csc_matrix((vals.A, indices, indptr), shape=shape)
    pptr, pind, pshape = st.P_pattern
    P = sparse.csc_matrix((vals.P, pind, pptr), shape=pshape)
    return ConicData(P, st.q.copy(), A, vals.b, list(st.cones), st.layout, st.pattern)


def assemble(problem: GraspProblem, specs: SpecsIn, force_scale: float | None = None) -> ConicData:
    """Build the conic program for ``problem`` with contacts entered as ``specs``.

    ``specs`` is one :class:`ContactSpec` per contact, or a list of such lists per load case;
    ``force_scale`` [N] (default :func:`force_scale_of`) is the constant of point-mode cones.
    """
    st = structure(problem, specs)
    return to_data(st, values(st, problem, specs, force_scale=force_scale))
