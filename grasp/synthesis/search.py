"""The search: every start improved by a projected-gradient method, all solved in batch.

Each start's variable is ``x = (p_b, θ_b, q)`` (:mod:`grasp.synthesis.kinematics`), scaled
for the steps as ``u = (p_b / L, θ_b, q_j / s_j)`` with ``L`` the object's bounding radius
and ``s_j`` joint j's range up to 1 (rad; a prismatic joint's stroke in m). One
iteration, for every start still moving:

1. **Direction.** ``d = −P ∇_u J``: the objective's gradient (the engine's ``∂J/∂p_i``,
   ``∂J/∂R_i`` chained through the contact Jacobians) projected on the null space of the
   gap rows (contacts stay on the surface) and of the inequality rows it would break:
   clearances under :data:`CLEAR_ACTIVE`, pads near :data:`PAD_MIN`, joints at a limit.
2. **Trial.** ``u + α d/‖d‖∞`` (``α`` per start), brought back to the surface by
   Gauss-Newton on the gaps (and on any clearance or pad it broke), joints clipped to their
   limits (:meth:`Search.restore`).
3. **Batch.** All trials' contact sets in one :func:`~grasp.solvers.batch.solve_contact_sets`
   call with gradients. A trial is taken if it is feasible (gaps ≤ :data:`GAP_TOL`, no
   link, tip or self penetration, pads on, joint torques ``|Σ Jᵀλ + τ_g| ≤ τ_max`` for the
   engine's forces of every load case, or no worse than before) and lowers ``J``; then
   ``α`` grows, else it halves.

A start stops when ``‖P ∇_u J‖ / J`` < :data:`PG_TOL` or ``α`` < ``ALPHA_MIN``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from grasp.errors import KinematicsError, PlausibilityWarning
from grasp.grasping.problem import GraspProblem
from grasp.hands.gravity import gravity_torques
from grasp.hands.hand import Hand
from grasp.hands.placement import _targets, place_fingertips
from grasp.solvers.batch import solve_contact_sets
from grasp.synthesis.kinematics import HandOnObject, StartEval, objective_gradient, rotate_rpy
from grasp.synthesis.starts import Start

FloatArray = NDArray[np.float64]

#: Largest |gap| [m] of an accepted iterate.
GAP_TOL = 1e-7
#: Clearances [m] below this are active constraints of the direction.
CLEAR_ACTIVE = 1e-3
#: What a broken clearance is pushed back to [m].
CLEAR_TARGET = 1e-6
#: Least ``z · pole`` of a contact (0: on the edge of the pad half; 0.3: 73° from the pole).
PAD_MIN = 0.3
#: Pads within this of :data:`PAD_MIN` are active constraints of the direction.
PAD_ACTIVE = 0.05
#: Step length bounds (scaled units: rad, or L for the base position) and the first step.
ALPHA_START, ALPHA_MAX, ALPHA_MIN = 0.05, 0.2, 1e-4
#: Stop when the projected gradient's norm over J is below this [per scaled unit].
PG_TOL = 1e-4
#: Gradients of nearby points kept for the direction (:meth:`Search.direction`).
BUNDLE = 3
#: Iterations and step cap (scaled units) of the approach from a start.
APPROACH_ITERS, APPROACH_CAP = 40, 0.25
#: Weight of the approach's pull of each tip centre to its preferred place (the targets of
#: :func:`~grasp.hands.placement.place_fingertips`: thumb opposite, the others spread).
APPROACH_TARGET = 0.3
#: Least distance [m] the approach keeps between tip centres (fingers side by side).
TIP_SPREAD = 0.03
#: Clearance [m] the approach keeps links at, and its pull to the start (scaled units).
APPROACH_MARGIN, APPROACH_REG = 3e-3, 0.02
#: Gauss-Newton iterations of a restoration.
RESTORE_ITERS = 12
#: Clearances [m] under this are held by a restoration step (broken ones pushed back).
RESTORE_NEAR = 5e-4
#: Largest step (scaled units) of one restoration iteration.
RESTORE_CAP = 0.05
#: Accepted iterates may have clearances down to ``-CLEAR_SLACK`` [m] (round-off of the
#: restoration, far below the verification's :data:`grasp.synthesis.core.VERIFY_TOL`).
CLEAR_SLACK = 1e-7

#: Reasons a start gives no grasp.
REASONS = (
    "out of reach",
    "collisions",
    "torque limits",
    "infeasible under the loads",
    "not verified",
)


@dataclass
class Track:
    """One start in the search (fields filled as it goes)."""

    start: Start
    ev: StartEval | None = None
    J: float = np.nan
    grad: FloatArray | None = None
    wrenches: FloatArray | None = None
    torque_excess: float = np.inf
    alpha: float = ALPHA_START
    state: str = "active"  # active, converged, failed
    reason: str = ""
    iterations: int = 0
    pg: float = np.nan
    history: list[float] = field(default_factory=list)
    bundle: list[FloatArray] = field(default_factory=list)


class Search:
    """The search of one synthesis (module docstring).

    Args:
        hand: The hand with its fingertips mounted.
        hob: Its :class:`HandOnObject`.
        template: The batched solves' template (no hand data).
        torque_limits: (nq,) hardware limits [N·m].
        gravity: World gravity [m/s²] for the links' weight, or None to leave it out.
        engine: ``solve_contact_sets``'s ``engine``.
    """

    def __init__(
        self,
        hand: Hand,
        hob: HandOnObject,
        template: GraspProblem,
        torque_limits: FloatArray,
        gravity: FloatArray | None,
        engine: str = "auto",
    ) -> None:
        self.hand, self.hob, self.template = hand, hob, template
        self.tau_max = np.asarray(torque_limits, dtype=float)
        self.gravity = gravity
        self.engine = engine
        L = max(hob.obj.bounding_radius, 1e-3)
        self.lo, self.hi = hand.lower, hand.upper
        # joints scaled by their range up to 1 (a prismatic jaw: its stroke in m)
        span = np.where(np.isfinite(self.hi - self.lo), self.hi - self.lo, 1.0)
        self.D = np.concatenate([np.full(3, L), np.ones(3), np.clip(span, 1e-3, 1.0)])
        self.evaluations = 0
        self.batch_calls = 0

    # ----------------------------------------------------------------- pieces
    def evaluate(self, position, rpy, q) -> StartEval:
        """:meth:`HandOnObject.evaluate`, counted."""
        self.evaluations += 1
        return self.hob.evaluate(position, rpy, q)

    def feasible(self, ev: StartEval) -> bool:
        """Gaps closed, nothing penetrating, pads on, joints within limits."""
        return bool(
            np.max(np.abs(ev.gaps)) <= GAP_TOL
            and (ev.clear.size == 0 or ev.clear.min() >= -CLEAR_SLACK)
            and ev.pads.min() >= PAD_MIN
            and np.all(ev.q >= self.lo - 1e-12)
            and np.all(ev.q <= self.hi + 1e-12)
        )

    def _move(self, ev: StartEval, du: FloatArray):
        dx = du * self.D
        q = np.clip(ev.q + dx[6:], self.lo, self.hi)
        return ev.position + dx[:3], rotate_rpy(ev.rpy, dx[3:6]), q

    def restore(self, position, rpy, q, iters: int = RESTORE_ITERS, cap: float = RESTORE_CAP):
        """Gauss-Newton back onto the surface, out of collisions, pads on (module docstring).

        ``cap``: largest |step| per iteration (scaled units), for the approach from a start.
        """
        ev = self.evaluate(position, rpy, q)
        for _ in range(iters):
            bad = ev.clear < -CLEAR_SLACK
            badpad = ev.pads < PAD_MIN
            if np.max(np.abs(ev.gaps)) <= GAP_TOL and not bad.any() and not badpad.any():
                return ev
            # the broken ones pushed back, the nearly broken ones held (no new breaks)
            near = ev.clear < RESTORE_NEAR
            nearpad = ev.pads < PAD_MIN + 0.01
            A = np.vstack([ev.gap_jac, ev.clear_jac[near], ev.pad_jac[nearpad]]) * self.D
            rhs = np.concatenate(
                [
                    -ev.gaps,
                    np.maximum(CLEAR_TARGET - ev.clear[near], 0.0),
                    np.maximum(PAD_MIN + 1e-4 - ev.pads[nearpad], 0.0),
                ]
            )
            # joints at a limit are held there (a step would be clipped)
            free = np.ones(A.shape[1], dtype=bool)
            free[6:] = (ev.q > self.lo + 1e-12) & (ev.q < self.hi - 1e-12)
            du = np.zeros(A.shape[1])
            du[free] = np.linalg.lstsq(A[:, free], rhs, rcond=None)[0]
            big = float(np.max(np.abs(du)))
            if big > cap:
                du *= cap / big
            ev = self.evaluate(*self._move(ev, du))
        return ev

    def torque_excess(self, ev: StartEval, wrenches: FloatArray) -> float:
        """Largest ``|Σ_i J_iᵀ λ_i + τ_g| − τ_max`` [N·m] over the load cases (≤ 0: within)."""
        tau_g = (
            gravity_torques(self.hand, ev.q, ev.base_pose, self.gravity)
            if self.gravity is not None
            else 0.0
        )
        f = np.einsum("kab,Ckb->Cka", ev.frames, wrenches[..., :3])
        m = np.einsum("kab,Ckb->Cka", ev.frames, wrenches[..., 3:])
        lam = np.concatenate([f, m], axis=2)  # (K, k, 6) world
        tau = np.einsum("kan,Cka->Cn", ev.jac_point, lam) + tau_g
        return float(np.max(np.abs(tau) - self.tau_max))

    def solve(self, evs: list[StartEval]):
        """One batched solve of the contact sets of ``evs`` (with gradients)."""
        self.batch_calls += 1
        P = np.array([e.points for e in evs])
        R = np.array([e.frames for e in evs])
        # trial points are not answers: a near-degenerate one may need a patch larger than
        # the fingertip; the verified grasp's own solve warns if that grasp does
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PlausibilityWarning)
            return solve_contact_sets(self.template, P, R, gradients=True, engine=self.engine)

    def _rows(self, ev: StartEval) -> tuple[FloatArray, FloatArray]:
        """Equality rows (gaps) and candidate inequality rows (``row · du ≥ 0``), scaled."""
        eq = ev.gap_jac * self.D
        near = [ev.clear_jac[ev.clear < CLEAR_ACTIVE], ev.pad_jac[ev.pads < PAD_MIN + PAD_ACTIVE]]
        n = ev.x_size
        at_lo = np.flatnonzero(ev.q <= self.lo + 1e-9)
        at_hi = np.flatnonzero(ev.q >= self.hi - 1e-9)
        b = np.zeros((at_lo.size + at_hi.size, n))
        b[np.arange(at_lo.size), 6 + at_lo] = 1.0
        b[at_lo.size + np.arange(at_hi.size), 6 + at_hi] = -1.0
        return eq, np.vstack([r.reshape(-1, n) * self.D for r in near] + [b])

    def direction(self, track: Track) -> tuple[FloatArray, FloatArray]:
        """``d = −P ∇_u J`` and the rows it was projected on (module docstring).

        With gradients of nearby points in ``track.bundle`` (the last rejected trials and
        the previous iterates), ``d`` is minus the least-norm point of the convex hull of
        all their projections: the objective has kinks (a contact's force reaching zero),
        across which a plain gradient step zig-zags.
        """
        ev = track.ev
        grads = [track.grad] + track.bundle
        eq, ineq = self._rows(ev)
        W = eq
        d = -_least_norm([_project(g * self.D, W) for g in grads])
        for _ in range(4):
            hit = ineq @ d < -1e-12 * max(np.linalg.norm(d), 1e-300)
            if not hit.any():
                break
            W = np.vstack([W, ineq[hit]])
            ineq = ineq[~hit]
            d = -_least_norm([_project(g * self.D, W) for g in grads])
        return d, W

    # ------------------------------------------------------------------ stages
    def approach(self, start: Start) -> StartEval:
        """From a start to the surface: damped Gauss-Newton with the base and joints free.

        The residual: the gaps; each clearance under ``APPROACH_MARGIN`` pulled to it
        (a hinge, as in :func:`~grasp.hands.placement.place_fingertips`' first solve);
        each pad under ``PAD_MIN + 0.1`` pulled up; a weak pull to the start
        (``APPROACH_REG``). Steps capped at ``APPROACH_CAP`` (scaled units); then
        the strict restoration.
        """
        ev = self.evaluate(start.position, start.rpy, start.q0)
        u0 = np.concatenate([start.position / self.D[:3], np.zeros(3), start.q0 / self.D[6:]])
        targets = _targets(self.hand, self.hob.obj, self.hob.fingers, ev.base_pose, start.q0)
        theta = np.zeros(3)  # rotation from the start, world axes (first order)
        for _ in range(APPROACH_ITERS):
            near = ev.clear < APPROACH_MARGIN
            low = ev.pads < PAD_MIN + 0.1
            if np.max(np.abs(ev.gaps)) <= GAP_TOL and not near.any() and not low.any():
                break
            u = np.concatenate([ev.position / self.D[:3], theta, ev.q / self.D[6:]])
            sep, dsep = _spread(ev)
            A = np.vstack(
                [
                    ev.gap_jac * self.D,
                    ev.clear_jac[near] * self.D,
                    0.01 * ev.pad_jac[low] * self.D,
                    dsep * self.D,
                    APPROACH_TARGET * ev.dc.reshape(-1, ev.x_size) * self.D,
                    APPROACH_REG * np.eye(ev.x_size),
                ]
            )
            r = np.concatenate(
                [
                    ev.gaps,
                    ev.clear[near] - APPROACH_MARGIN,
                    0.01 * (ev.pads[low] - PAD_MIN - 0.1),
                    sep,
                    APPROACH_TARGET * (ev.centres - targets).ravel(),
                    APPROACH_REG * (u - u0),
                ]
            )
            du = -np.linalg.lstsq(A, r, rcond=None)[0]
            big = float(np.max(np.abs(du)))
            if big > APPROACH_CAP:
                du *= APPROACH_CAP / big
            if big < 1e-10:
                break
            theta = theta + du[3:6]
            ev = self.evaluate(*self._move(ev, du))
        return self.restore(ev.position, ev.rpy, ev.q)

    def place(self, start: Start, fingers: tuple[str, ...], fallback: bool = False) -> Track:
        """A start's first feasible configuration (:meth:`approach`).

        With ``fallback``, a start the approach leaves infeasible is placed by
        :func:`~grasp.hands.placement.place_fingertips` from its base pose and pre-shape.
        """
        track = Track(start)
        ev = self.approach(start)
        if self.feasible(ev):
            track.ev = ev
            return track
        if not fallback:
            track.state = "failed"
            reach = np.max(np.abs(ev.gaps)) <= 1e-4
            track.reason = "collisions" if reach and ev.clear.min() < 0 else "out of reach"
            return track
        pose = (start.position, start.rpy)
        try:
            q = place_fingertips(
                self.hand,
                self.hob.obj,
                fingers,
                base_pose=pose,
                q0=start.q0,
                restarts=0,
                avoid_edges=False,  # only a start: the search moves the contacts from there
            )
        except KinematicsError as exn:
            track.state = "failed"
            track.reason = "collisions" if "enter it" in str(exn) else "out of reach"
            return track
        ev = self.restore(start.position, start.rpy, q)
        if not self.feasible(ev):
            track.state = "failed"
            track.reason = "collisions" if ev.clear.min() < 0 else "out of reach"
            return track
        track.ev = ev
        return track

    def take(self, tracks: list[Track], evs: list[StartEval], first: bool) -> None:
        """Solve ``evs`` in one batch; accept or reject each as ``tracks``' next iterate."""
        if not evs:
            return
        res = self.solve(evs)
        for i, (t, ev) in enumerate(zip(tracks, evs, strict=True)):
            ok = res.status[i] == "optimal" and np.all(np.isfinite(res.d_objective_d_points[i]))
            J = float(res.objective[i]) if ok else np.inf
            excess = self.torque_excess(ev, res.wrenches_local[i]) if ok else np.inf
            if first:
                if not ok:
                    t.state, t.reason = "failed", "infeasible under the loads"
                    continue
                t.ev, t.J, t.torque_excess = ev, J, excess
            else:
                within = excess <= max(t.torque_excess, 0.0) + 1e-12
                if not (ok and within and J < t.J * (1.0 - 1e-12)):
                    t.alpha *= 0.5
                    if t.alpha < ALPHA_MIN:
                        t.state = "converged"
                    if ok:  # the gradient beyond a kink joins the bundle
                        g = objective_gradient(
                            self.hob, ev, res.d_objective_d_points[i], res.d_objective_d_frames[i]
                        )
                        t.bundle = (t.bundle + [g])[-BUNDLE:]
                    continue
                t.bundle = (t.bundle + [t.grad])[-BUNDLE:]
                t.ev, t.J, t.torque_excess = ev, J, excess
                t.alpha = min(2.0 * t.alpha, ALPHA_MAX)
                t.iterations += 1
            t.wrenches = res.wrenches_local[i].copy()
            t.grad = objective_gradient(
                self.hob, ev, res.d_objective_d_points[i], res.d_objective_d_frames[i]
            )
            t.history.append(J)

    def step(self, tracks: list[Track]) -> None:
        """One iteration of every active track (module docstring)."""
        moving, trials = [], []
        for t in tracks:
            if t.state != "active":
                continue
            d, _ = self.direction(t)
            t.pg = float(np.linalg.norm(d)) / t.J
            if t.pg < PG_TOL:
                t.state = "converged"
                continue
            du = t.alpha * d / np.max(np.abs(d))
            ev = self.restore(*self._move(t.ev, du))
            if not self.feasible(ev):
                t.alpha *= 0.5
                if t.alpha < ALPHA_MIN:
                    t.state = "converged"
                continue
            moving.append(t)
            trials.append(ev)
        self.take(moving, trials, first=False)

    def perturbations(
        self, track: Track, n_random: int = 6, size: float = 1e-3, seed: int = 0
    ) -> tuple[float, float, int]:
        """The local-optimality check of a converged track.

        Small feasible moves (``size`` in scaled units) along ``±P∇J`` and ``n_random``
        random directions of the tangent space of the constraints the direction is
        projected on, each brought back onto the surface and solved in one batch.

        Returns:
            ``(relative projected-gradient norm, largest relative decrease of J found,
            number of feasible moves)``; the decrease is ≤ 0 when no move lowers J.
        """
        d, W = self.direction(track)
        pg = float(np.linalg.norm(d)) / track.J
        rng = np.random.default_rng(seed)
        n = W.shape[1]
        # tangent space of W
        _, s, Vt = np.linalg.svd(W, full_matrices=True)
        rank = int(np.sum(s > 1e-10 * max(s.max(), 1e-300)))
        N = Vt[rank:].T
        dirs = []
        if np.linalg.norm(d) > 0:
            dirs += [d / np.linalg.norm(d), -d / np.linalg.norm(d)]
        for _ in range(n_random):
            v = N @ rng.normal(size=N.shape[1]) if N.shape[1] else np.zeros(n)
            if np.linalg.norm(v) > 0:
                dirs.append(v / np.linalg.norm(v))
        evs = []
        for v in dirs:
            ev = self.restore(*self._move(track.ev, size * v))
            if self.feasible(ev):
                evs.append(ev)
        if not evs:
            return pg, 0.0, 0
        res = self.solve(evs)
        J = np.where(res.status == "optimal", res.objective, np.inf)
        within = np.array(
            [
                self.torque_excess(ev, res.wrenches_local[i]) <= max(track.torque_excess, 0.0)
                if np.isfinite(J[i])
                else False
                for i, ev in enumerate(evs)
            ]
        )
        J = np.where(within, J, np.inf)
        decrease = float(np.max((track.J - J) / track.J)) if np.isfinite(J).any() else 0.0
        return pg, decrease, int(np.isfinite(J).sum())


def _spread(ev: StartEval) -> tuple[FloatArray, FloatArray]:
    """Hinges ``min(|c_i − c_j| − TIP_SPREAD, 0)`` on the tip centres' distances, and rows.

    The approach's stand-in for :func:`~grasp.hands.placement.place_fingertips`' spread
    targets: fingers side by side keep their distal links (thicker than the tips) apart.
    """
    k = ev.centres.shape[0]
    vals, rows = [], []
    for i in range(k):
        for j in range(i + 1, k):
            d = ev.centres[i] - ev.centres[j]
            dist = float(np.linalg.norm(d))
            if dist < TIP_SPREAD:
                u = d / max(dist, 1e-12)
                vals.append(dist - TIP_SPREAD)
                rows.append(u @ (ev.dc[i] - ev.dc[j]))
    n = ev.x_size
    return np.array(vals), np.array(rows).reshape(-1, n)


def _project(g: FloatArray, W: FloatArray) -> FloatArray:
    """``g`` projected on the null space of the rows of ``W``."""
    if W.shape[0] == 0:
        return g
    y = np.linalg.lstsq(W.T, g, rcond=None)[0]
    return g - W.T @ y


def _subsets(m: int) -> list[FloatArray]:
    """Index arrays of the subsets of ``range(m)`` with two members or more."""
    return [
        np.array([i for i in range(m) if mask >> i & 1])
        for mask in range(1, 1 << m)
        if bin(mask).count("1") >= 2
    ]


_SUBSETS = {m: _subsets(m) for m in range(2, BUNDLE + 2)}


def _least_norm(vectors: list[FloatArray]) -> FloatArray:
    """The least-norm point of the convex hull of a few ``vectors`` (exact).

    Every subset's affine least-norm point (its Gram system) with non-negative weights is
    a candidate; the shortest wins (a handful of vectors: at most 2^4 - 1 subsets).
    """
    if len(vectors) == 1:
        return vectors[0]
    V = np.array(vectors)
    m = V.shape[0]
    G = V @ V.T
    diag = np.diag(G)
    best, best_norm = V[int(np.argmin(diag))], float(np.min(diag))
    for idx in _SUBSETS.get(m) or _subsets(m):
        j = idx.size
        # min wᵀ S w s.t. Σ w = 1: [S 1; 1ᵀ 0] [w; λ] = [0; 1]
        K = np.ones((j + 1, j + 1))
        K[:j, :j] = G[idx[:, None], idx[None, :]]
        K[j, j] = 0.0
        rhs = np.zeros(j + 1)
        rhs[j] = 1.0
        try:
            w = np.linalg.solve(K, rhs)[:j]
        except np.linalg.LinAlgError:  # dependent vectors: the least-squares weights
            w = np.linalg.lstsq(K, rhs, rcond=None)[0][:j]
        if not np.all(np.isfinite(w)) or w.min() < -1e-12:
            continue
        x = np.maximum(w, 0.0) @ V[idx]
        nx = float(x @ x)
        if nx < best_norm:
            best, best_norm = x, nx
    return best
