"""The restricted steps of the sequential method: plain, extrapolated, point-contact trial.

:class:`RestrictedSteps` is the part of :class:`~grasp.solvers.sequential.method.SequentialMethod`
that runs after the first restricted program: one :meth:`~RestrictedSteps.step` solves the
restriction at the accepted iterate (:meth:`~RestrictedSteps.plain_step`), tries an
extrapolated linearisation point first (:meth:`~RestrictedSteps.accelerated`, Anderson type
II: :func:`anderson`) and a point contact for a patch creeping towards zero force
(:meth:`~RestrictedSteps.point_trial`), and applies the stopping test
(:meth:`~RestrictedSteps.remaining_of`). It reads and writes the solve's state and programs
through the attributes ``SequentialMethod`` sets (``st``, ``prog``, ``models``, ``K``, ...).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from grasp.solvers.clarabel import ClarabelProgram
from grasp.solvers.sequential import specs
from grasp.solvers.sequential.specs import (
    ANDERSON_MEMORY,
    SHRINK_FACTOR,
    SOLVER_FLOOR,
    TRIAL_POINT_RELATIVE,
)


class RestrictedSteps:
    """The restricted steps (module docstring); a base class of ``SequentialMethod``."""

    def remaining_of(self, dec: float, g_new: NDArray[np.float64]) -> float:
        """Estimated distance of the new iterate's cost to the limit (the stopping test).

        The cost at a linearisation point y exceeds the limit by a quadratic form in
        y - f*, i.e. in the residual Φ(y) - y: it falls by r = ‖g_new‖²/‖g_cur‖² from the
        last iterate to the new one, and dec = (1 - r) · gap(last), so the new gap is
        dec · r / (1 - r). The quadratic model fails for a patch creeping towards zero
        force (the curvature of f^(1+γ) grows without bound there), so r is at least the
        ratio of the last two decreases when there is one. Without a previous residual:
        the decrease itself.
        """
        g_cur, last_dec = self.st.g_cur, self.st.last_dec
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

    def shrinking(self, W_old: NDArray[np.float64], W_new: NDArray[np.float64]) -> bool:
        """Whether a variable patch is shrinking towards release.

        Its force fell by SHRINK_FACTOR in one step, to below TRIAL_POINT_RELATIVE of the max.
        """
        for kk in range(self.K):
            top = float(np.max(W_new[kk, :, 2]))
            for i, m in enumerate(self.models):
                f0, f1 = float(W_old[kk, i, 2]), float(W_new[kk, i, 2])
                low = specs.POINT_MODE_RELATIVE * top < f1 < TRIAL_POINT_RELATIVE * top
                if not m.convex and low and f1 < SHRINK_FACTOR * f0:
                    return True
        return False

    def accelerated(self, mode: tuple, tol: float) -> str | None:
        """Try an extrapolated linearisation point (Anderson type II on ``y ↦ Φ(y)``).

        Any f̄ gives a valid restriction, so its result is exact-feasible; it is kept only
        if it lowers the cost. Returns ``"accepted"`` (next step), ``"stop"`` (converged or
        out of programs) or None (go on with the plain step).
        """
        st, prog = self.st, self.prog
        run_ = []
        for ev in reversed(st.evals):
            if ev[0] != mode:
                break
            run_.append(ev)
        run_.reverse()
        y_e = anderson(run_, ANDERSON_MEMORY, 1e-9 * self.scale) if len(run_) >= 2 else None
        if y_e is None:
            return None
        arrays_e, mode_e = self.restriction_at(self.at(st.W, y_e))
        if mode_e != mode:
            return None
        prog.update_arrays(arrays_e)
        raw = self.run(prog)
        if self.usable(prog, raw):
            W_try, s_try = prog.wrenches(raw.x), prog.margin(raw.x)
            st.evals.append((mode, y_e, self.fz(W_try)))
            c_try = self.cost_of(W_try, s_try)
            if c_try < st.cost:
                g_new = self.fz(W_try) - y_e
                dec = st.cost - c_try
                remaining = self.remaining_of(dec, g_new)
                st.W, st.s, st.cost, st.g_cur, st.last_dec = W_try, s_try, c_try, g_new, dec
                st.history.append(self.sign * st.cost)
                if remaining <= tol:
                    st.converged = True
                    return "stop"
                return "accepted"
        return "stop" if st.n_solves >= self.max_iter else None

    def plain_step(
        self, arrays: dict[str, NDArray[np.float64]], mode: tuple, tol: float
    ) -> tuple[NDArray[np.float64], float, float, tuple] | None:
        """The restriction at the accepted iterate; returns ``(W, s, cost, mode)`` or None.

        A stalled program gets one fresh solver per solve; a non-improving step after a
        point-contact switch is retried without it. None: no usable point (stop).
        """
        st, problem = self.st, self.problem
        prog = self.prog
        prog.update_arrays(arrays)
        raw = self.run(prog)
        stalled = not self.usable(prog, raw) or self.cost_of(
            prog.wrenches(raw.x), prog.margin(raw.x)
        ) > (st.cost + tol)
        if stalled and not st.rescued and st.n_solves < self.max_iter:
            # Clarabel stalled (e.g. InsufficientProgress) or lost accuracy: once per solve,
            # the same restriction in a fresh solver (its own equilibration)
            st.rescued = True
            specs = self.ccp_specs(st.W)
            fresh = ClarabelProgram(problem, specs, settings=self.settings, geometry=self.geometry)
            raw_f = self.run(fresh)
            if self.usable(fresh, raw_f):
                prog, raw = fresh, raw_f
                self.prog = prog
        if not self.usable(prog, raw):
            # keep the last iterate: it is exact-feasible; it counts as converged only if
            # the last decrease was already at the restricted programs' accuracy
            floor = SOLVER_FLOOR * max(1.0, abs(st.cost))
            st.converged = st.last_dec is not None and st.last_dec <= floor
            return None
        W_new, s_new = prog.wrenches(raw.x), prog.margin(raw.x)
        c_new = self.cost_of(W_new, s_new)
        mode_new = mode
        if c_new > st.cost + tol and st.n_solves < self.max_iter:
            # not an improvement: the restriction at W contains W unless a contact was
            # just switched to a point contact (dropping its torsion); retry without it
            plain, mode_plain = self.restriction_at(st.W, 0.0)
            if mode_plain != mode:
                st.retries += 1
                st.point_relative = 0.0  # no more automatic switches (trials still run)
                prog.update_arrays(plain)
                raw = self.run(prog)
                if self.usable(prog, raw):
                    W_new, s_new = prog.wrenches(raw.x), prog.margin(raw.x)
                    c_new = self.cost_of(W_new, s_new)
                    mode_new = mode_plain
        return W_new, s_new, c_new, mode_new

    def point_trial(
        self, W_new: NDArray[np.float64], s_new: float, c_new: float, y_new: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float, float, NDArray[np.float64]]:
        """Hold a contact creeping towards zero force as a point contact, if that pays.

        The restriction (2) only shrinks f geometrically; a point contact lets it drop at
        once. Returns the better of the two ``(W, s, cost, y)``.
        """
        st, prog = self.st, self.prog
        arrays_p, mode_p = self.restriction_at(W_new, TRIAL_POINT_RELATIVE)
        prog.update_arrays(arrays_p)
        raw_p = self.run(prog)
        if self.usable(prog, raw_p):
            W_p, s_p = prog.wrenches(raw_p.x), prog.margin(raw_p.x)
            c_p = self.cost_of(W_p, s_p)
            y_p = self.fz(W_new)
            st.evals.append((mode_p, y_p, self.fz(W_p)))
            if c_p < c_new:
                return W_p, s_p, c_p, y_p
        return W_new, s_new, c_new, y_new

    def step(self) -> bool:
        """One restricted step (with its trials); True when the method stops."""
        st = self.st
        st.n_steps += 1
        tol = self.rtol * max(1.0, abs(st.cost))
        arrays, mode = self.restriction_at(st.W)
        y_plain = self.fz(st.W)
        if self.accelerate:
            outcome = self.accelerated(mode, tol)
            if outcome is not None:
                return outcome == "stop"
        new = self.plain_step(arrays, mode, tol)
        if new is None:
            return True
        W_new, s_new, c_new, mode_new = new
        y_new = y_plain
        st.evals.append((mode_new, y_new, self.fz(W_new)))
        if st.n_steps > 1 and self.shrinking(st.W, W_new) and st.n_solves < self.max_iter:
            W_new, s_new, c_new, y_new = self.point_trial(W_new, s_new, c_new, y_new)
        dec = st.cost - c_new
        if dec < -tol:
            # still worse than the last iterate, after the retry without a point switch:
            # no evidence of convergence unless the increase is at the restricted programs'
            # accuracy (the linearisation point then reproduces itself: a fixed point to
            # solver accuracy); stop with the last iterate
            noise = SOLVER_FLOOR * max(1.0, abs(st.cost))
            st.converged = -dec <= noise and (st.last_dec is None or st.last_dec <= noise)
            return True
        g_new = self.fz(W_new) - y_new
        dec = max(dec, 0.0)
        remaining = self.remaining_of(dec, g_new) if c_new <= st.cost else 0.0
        if c_new <= st.cost:
            st.W, st.s, st.cost, st.g_cur = W_new, s_new, c_new, g_new
            st.history.append(self.sign * st.cost)
        st.last_dec = dec
        if remaining <= tol:
            st.converged = True
            return True
        return False


def anderson(
    evals: list[tuple[tuple, NDArray[np.float64], NDArray[np.float64]]], memory: int, noise: float
) -> NDArray[np.float64] | None:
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
