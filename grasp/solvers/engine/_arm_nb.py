"""The arms of the batched engine's contacts, compiled (numba): ``e(f)`` and its derivatives.

The arm forms of :mod:`grasp.solvers.engine._kkt_nb` (whose docstring writes them): 0 the
power law, 1 the Hertz rectangle (the 96-point Gauss rule of
:func:`grasp.contact.patch.rectangle_torsion_arm`), 2 the rectangle under uniform pressure
(the closed-form mean radius). Used by the KKT polish and, as a table, by the sweeps.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, error_model="numpy")
def arm(form, p0, p1, p2, f, nodes, weights):
    """``(e, de/df, d²e/df²)`` [m, m/N, m/N²] of one contact at ``f > 0`` (module docstring)."""
    if form == 0:
        e = p0 * f**p1
        return e, p1 * e / f, p1 * (p1 - 1.0) * e / (f * f)
    a = p0 * f**p1
    b = p2
    a_f = p1 * a / f
    a_ff = p1 * (p1 - 1.0) * a / (f * f)
    if form == 2:  # uniform pressure: the mean radius r̄(a, b) in closed form
        d = np.sqrt(a * a + b * b)
        l1 = np.log((b + d) / a)
        l2 = np.log((a + d) / b)
        e = (d + a * a / (2.0 * b) * l1 + b * b / (2.0 * a) * l2) / 3.0
        e_a = (d / (2.0 * a) + a / b * l1 - b * b / (2.0 * a * a) * l2) / 3.0
        e_aa = (l1 / b - d / (a * a) + b * b / (a * a * a) * l2) / 3.0
        return e, e_a * a_f, e_aa * a_f * a_f + e_a * a_ff
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for j in range(nodes.shape[0]):
        tj = nodes[j]
        wj = weights[j]
        x = a * tj
        d = np.sqrt(x * x + b * b)
        lg = np.log((b + d) / x)
        s0 += wj * (b * d + x * x * lg)
        s1 += wj * tj * (2.0 * x * lg)
        s2 += wj * tj * tj * (2.0 * lg - 2.0 * b / d)
    norm = b * np.pi / 2.0
    return s0 / norm, s1 / norm * a_f, s2 / norm * a_f * a_f + s1 / norm * a_ff


@njit(cache=True, parallel=True, error_model="numpy")
def arm_table(form, par, Fz, nodes, weights, chunks):
    """``(e, de/df)`` of every contact at forces ``Fz`` (B, k) > 0 (sweeps' frozen arms).

    The rows are cut into ``chunks`` pieces run on numba's threads (1: serial).
    """
    B, k = Fz.shape
    E = np.empty((B, k))
    E1 = np.empty((B, k))
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken (grasp.solvers.engine.threads)
        _arm_range(form, par, Fz, nodes, weights, E, E1, 0, B)
        return E, E1
    for ch in prange(chunks):
        b0, b1 = (B * ch) // chunks, (B * (ch + 1)) // chunks
        _arm_range(form, par, Fz, nodes, weights, E, E1, b0, b1)
    return E, E1


@njit(cache=True, error_model="numpy")
def _arm_range(form, par, Fz, nodes, weights, E, E1, b0, b1):
    """Rows ``b0 ≤ b < b1`` of :func:`arm_table`."""
    k = Fz.shape[1]
    for b in range(b0, b1):
        for i in range(k):
            e, e1, _ = arm(form[i], par[i, 0], par[i, 1], par[i, 2], Fz[b, i], nodes, weights)
            E[b, i] = e
            E1[b, i] = e1
