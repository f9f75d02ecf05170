"""Gradients of the optimal grip force with respect to the grasp (theory §8).

With equilibrium ``Σ_i G_i(p_i, R_i) λ_i + w = 0`` and the Lagrangian
``L = J + νᵀ(Σ_i G_i λ_i + w) + (contact terms on the local wrenches only)``, the envelope
theorem at a KKT point gives, per load case (and summed over the cases),

- ``∂J*/∂w = ν``,
- ``∂J*/∂p_i = F_i × ν_m`` with ``F_i = R_i f_i`` the world force of contact i,
- ``∂J*/∂R_i = (ν_f + ν_m × (p_i − o)) f_iᵀ + ν_m m_iᵀ`` (a free 3 × 3 matrix; project it
  on the tangent space of the rotations for a frame that stays orthonormal).

:func:`envelope` evaluates these. ``ν`` comes from the batched kernel's dual, or, for any
other verified optimum (exact power-law and hemicylinder patches, rows solved by the
reference path), from :func:`recover_multipliers`: the stationarity of the Lagrangian in
each contact's transmitted wrench components,

    ∂J/∂λ_i + G_iᵀ ν + Σ_c κ_ic ∇g_ic(λ_i) = 0,

over the constraints ``g_ic ≤ 0`` that are active (friction/torsion limit surface, and a
hemicylinder's tipping limits and the coupling rows of its rectangle's contact wrench cone,
:func:`grasp.contact.patch.rectangle_coupling_rows`), solved in the least-squares sense.
The gradient is two-sided only where that system has one solution with ``κ ≥ 0`` and no contact is
released; elsewhere the row is flagged ``degenerate``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from grasp.contact.models import MIN_PATCH_FORCE
from grasp.contact.patch import rectangle_coupling_rows
from grasp.grasping.problem import GraspProblem
from grasp.solvers.formulations import formulation_of
from grasp.solvers.tolerances import (
    GRADIENT_ACTIVE_TOLERANCE,
    RANK_TOLERANCE,
    RELEASED_FRACTION,
    STATIONARITY_TOLERANCE,
)


def _cross(a: NDArray, b: NDArray) -> NDArray:
    return np.cross(a, b)


def envelope(
    points: NDArray[np.float64],
    frames: NDArray[np.float64],
    origin: NDArray[np.float64],
    W: NDArray[np.float64],
    nu: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(∂J*/∂p (n, k, 3), ∂J*/∂R (n, k, 3, 3))`` from wrenches and multipliers.

    ``points`` (n, k, 3) [m], ``frames`` (n, k, 3, 3), ``W`` (n, K, k, 6) local wrenches
    [N, N·m], ``nu`` (n, K, 6) equilibrium multipliers. Units: ∂J/∂p in objective units per
    metre, ∂J/∂R in objective units.
    """
    f = W[..., :3]
    m = W[..., 3:]
    F = np.einsum("niab,nkib->nkia", frames, f)  # world forces (n, K, k, 3)
    nf = nu[:, :, None, :3]
    nm = np.broadcast_to(nu[:, :, None, 3:], F.shape)
    dp = _cross(F, nm).sum(axis=1)
    r = (points - origin)[:, None, :, :]
    left = nf + _cross(nm, np.broadcast_to(r, F.shape))
    dR = (left[..., :, None] * f[..., None, :] + nm[..., :, None] * m[..., None, :]).sum(axis=1)
    return dp, dR


#: Constraint slots per contact: the limit surface, two tipping limits, eight coupling rows.
SLOTS = 11


def _limit_gradients(model, W: NDArray[np.float64]) -> tuple[list[NDArray], list[NDArray]]:
    """Per constraint slot (:data:`SLOTS`): gradient (…, 6) in the local wrench, activity (…,).

    Slot 0: the limit surface (or the friction cone); slot 1: a linear torsion limit or the
    tipping limit on m_x; slot 2: the tipping limit on m_y; slots 3-10: a hemicylinder's
    coupling rows (over b).
    """
    fx, fy, fz, mx, my, mz = (W[..., j] for j in range(6))
    lead = W.shape[:-1]
    grads = [np.zeros((*lead, 6)) for _ in range(SLOTS)]
    active = [np.zeros(lead, dtype=bool) for _ in range(SLOTS)]
    mu = model.mu
    fpos = np.maximum(fz, MIN_PATCH_FORCE)
    form = formulation_of(model)
    arms = form.arm_arrays(model, fpos)
    if arms is None:  # a friction cone, and a linear torsion bound if the kind has torsion
        r = np.hypot(fx, fy)
        rr = np.maximum(r, 1e-300)
        grads[0][..., 0] = fx / rr
        grads[0][..., 1] = fy / rr
        grads[0][..., 2] = -mu
        active[0] = r >= (1.0 - GRADIENT_ACTIVE_TOLERANCE) * mu * fz
        if model.has_torsion:
            lim = mu * model.arm * fz
            grads[1][..., 5] = np.sign(mz)
            grads[1][..., 2] = -mu * model.arm
            active[1] = np.abs(mz) >= (1.0 - GRADIENT_ACTIVE_TOLERANCE) * lim
        return grads, active
    e, dlog = arms
    t = mz / e
    r = np.sqrt(fx * fx + fy * fy + t * t)
    rr = np.maximum(r, 1e-300)
    grads[0][..., 0] = fx / rr
    grads[0][..., 1] = fy / rr
    grads[0][..., 5] = t / (rr * e)
    grads[0][..., 2] = -mu - (t * t / rr) * dlog
    active[0] = r >= (1.0 - GRADIENT_ACTIVE_TOLERANCE) * mu * fz
    if form.tipping:
        b = model.half_length
        a = np.vectorize(model.half_width)(fpos)
        grads[1][..., 3] = np.sign(mx)
        grads[1][..., 2] = -b
        active[1] = np.abs(mx) >= (1.0 - GRADIENT_ACTIVE_TOLERANCE) * b * fz
        grads[2][..., 4] = np.sign(my)
        grads[2][..., 2] = -a * (1.0 + model.gamma)  # d(a(f) f)/df, a ∝ f^γ
        active[2] = np.abs(my) >= (1.0 - GRADIENT_ACTIVE_TOLERANCE) * a * fz
        # the coupling rows: their coefficients, and through a(f) (da/df = γ a/f) their
        # coefficients' derivative in a (the rows are linear in a)
        da = model.gamma * a / fpos
        zero = rectangle_coupling_rows(0.0, b, mu)
        unit = rectangle_coupling_rows(1.0, b, mu)
        for c, row in enumerate(rectangle_coupling_rows(a, b, mu)):
            value = sum(row[j] * W[..., j] for j in range(6))
            slope = sum((unit[c][j] - zero[c][j]) * W[..., j] for j in range(6))
            for j in range(6):
                grads[3 + c][..., j] = row[j] / b
            grads[3 + c][..., 2] += slope * da / b
            active[3 + c] = value >= -GRADIENT_ACTIVE_TOLERANCE * mu * b * fz
    return grads, active


def recover_multipliers(
    template: GraspProblem, G: NDArray[np.float64], W: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Equilibrium multipliers ``ν`` (n, K, 6) of verified optima, and a degeneracy flag (n,).

    ``G`` (n, k, 6, 6) grasp maps, ``W`` (n, K, k, 6) local wrenches of optimal rows of a
    ``min_normal_force`` template (module docstring).
    """
    n, K, k = W.shape[:3]
    ncol = 6 + SLOTS * k
    A = np.zeros((n, K, 6 * k + SLOTS * k, ncol))
    rhs = np.zeros((n, K, 6 * k + SLOTS * k))
    fz = W[..., 2]
    released = fz <= RELEASED_FRACTION * np.maximum(fz.max(axis=2, keepdims=True), 1e-300)
    for i, model in enumerate(template.models):
        grads, active = _limit_gradients(model, W[:, :, i, :])
        keep = ~released[:, :, i]
        rows = slice(6 * i, 6 * i + 6)
        sel = np.zeros(6)
        sel[list(model.selection)] = 1.0
        # stationarity rows of the transmitted components: G_iᵀ ν + Σ κ ∇g = −e_z
        A[:, :, rows, :6] = (G[:, None, i].transpose(0, 1, 3, 2) * sel[None, None, :, None]) * keep[
            ..., None, None
        ]
        rhs[:, :, 6 * i + 2] = -1.0 * keep
        for slot in range(SLOTS):
            col = 6 + SLOTS * i + slot
            on = active[slot] & keep
            A[:, :, rows, col] = grads[slot] * sel * on[..., None]
            A[:, :, 6 * k + SLOTS * i + slot, col] = ~on  # an inactive limit's κ is zero
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    inv = np.where(s > RANK_TOLERANCE * s[..., :1], 1.0 / np.maximum(s, 1e-300), 0.0)
    theta = np.einsum("nkjc,nkj,nkmj,nkm->nkc", Vt, inv, U, rhs)
    res = np.einsum("nkrc,nkc->nkr", A, theta) - rhs
    bad = (
        np.any(s[..., -1] <= RANK_TOLERANCE * s[..., 0], axis=1)
        | np.any(np.abs(res).max(axis=2) > STATIONARITY_TOLERANCE, axis=1)
        | np.any(theta[..., 6:] < -STATIONARITY_TOLERANCE, axis=(1, 2))
        | np.any(released, axis=(1, 2))
    )
    return theta[..., :6], bad
