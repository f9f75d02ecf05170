"""The search: every start improved by a projected-gradient method, all solved in batch.

Each start's variable is ``x = (p_b, θ_b, q)`` (:mod:`grasp.synthesis.kinematics`), scaled
for the steps as ``u = (p_b / L, θ_b, q_j / s_j)`` with ``L`` the object's bounding radius
and ``s_j`` joint j's range up to 1 (rad; a prismatic joint's stroke in m). One
iteration, for every start still moving:

1. **Direction.** ``d = −P ∇_u J``: the objective's gradient (the engine's ``∂J/∂p_i``,
   ``∂J/∂R_i`` chained through the contact Jacobians) projected on the null space of the
   gap rows (contacts stay on the surface) and of the inequality rows it would break:
   clearances under :data:`CLEAR_ACTIVE`, pads near :data:`PAD_MIN`, joints at a limit.
   The clearances are the links' (and free tips') distances to the object, the hand's own
   piece pairs' and, on a box or a cylinder, each contact's distance to the nearest edge
   of its face beyond its edge clearance (``edge_depth(c_i) − e_i ≥ 0``: the
   :func:`~grasp.hands.edges.edge_distance` of the contact over the face, its smooth
   extension beyond an edge; :meth:`~grasp.synthesis.kinematics.HandOnObject.edge_rows`):
   all held alike.
2. **Trial.** ``u + α d/‖d‖∞`` (``α`` per start), shortened where its linear model would
   break a clearance or a pad (:meth:`Search._to_boundary`), its gaps closed by chord
   steps (forward kinematics only), then all starts' trials evaluated in one call and
   brought back to the surface by Gauss-Newton on the gaps (and on any clearance or pad
   it broke), joints clipped to their limits (:meth:`Search.trials`,
   :meth:`Search.restore_from`).
3. **Batch.** All trials' contact sets in one :func:`~grasp.solvers.batch.solve_contact_sets`
   call with gradients. A trial is taken if it is feasible (gaps ≤ :data:`GAP_TOL`, no
   link, tip or self penetration, pads on, joint torques ``|Σ Jᵀλ + τ_g| ≤ τ_max`` for the
   engine's forces of every load case), no contact nearer an edge than its clearance,
   and lowers ``J``; then ``α`` grows by :data:`ALPHA_GROW`, else it halves.

A start stops when ``‖P ∇_u J‖ / J`` < :data:`PG_TOL` or ``α`` < ``ALPHA_MIN``.

**Phase 1.** A start whose engine forces break a torque limit first lowers the violation
``V = Σ_C Σ_j max(|τ_Cj| − τ_max,j, 0)`` instead of ``J`` (:meth:`Search.torque_violation`;
with ``grip``, the six protocol loads' one grip is one more case): the same steps with
``V`` for ``J`` and its gradient by central differences with the forces re-solved
(:meth:`Search.violation_gradients`), a trial taken when its own solve lowers ``V``; at
``V = 0`` it goes on lowering ``J`` within the limits (docs/synthesis.md, The method).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from grasp.errors import KinematicsError, PlausibilityWarning
from grasp.geometry import rpy_to_matrix
from grasp.grasping.problem import GraspProblem
from grasp.hands.gravity import gravity_torques
from grasp.hands.hand import Hand
from grasp.hands.placement import _targets, place_fingertips
from grasp.solvers.batch import BatchResult, solve_contact_sets
from grasp.synthesis.kinematics import (
    HandOnObject,
    StartEval,
    _skew_mul,
    contact_geometry,
    objective_gradient,
    objective_gradients,
    rotate_rpy,
)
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
#: Factor on a start's step length after an accepted trial (a rejected one halves it).
#: 1.5 rather than 2: with 2 about every other trial overshot and was rejected (922 of
#: 1737 on four Allegro cases); over three start seeds of the six Allegro weight cases 1.5
#: took 11 % fewer evaluations for 11 % more verified grasps, best objectives within
#: 0.3 % or lower (docs/synthesis.md, Speed).
ALPHA_GROW = 1.5
#: Stop when the projected gradient's norm over J is below this [per scaled unit].
PG_TOL = 1e-4
#: Gradients of nearby points kept for the direction (:meth:`Search.direction`).
BUNDLE = 3
#: Iterations and step cap (scaled units) of the approach from a start.
APPROACH_ITERS, APPROACH_CAP = 40, 0.25
#: The approach of a start stops when its step is under this (scaled units): most
#: approaches then shrink their steps geometrically to the 40th iteration, moving a start
#: by about as much again, and the restoration that follows closes the gaps anyway. 1e-4
#: rather than 1e-10: 10-14 % fewer evaluations over three start seeds of the six Allegro
#: weight cases, the same verified and certified grasps per case (docs/synthesis.md, Speed).
APPROACH_TOL = 1e-4
#: Weight of the approach's pull of each tip centre to its preferred place (the targets of
#: :func:`~grasp.hands.placement.place_fingertips`: thumb opposite, the others spread).
APPROACH_TARGET = 0.3
#: Least distance [m] the approach keeps between tip centres (fingers side by side).
TIP_SPREAD = 0.03
#: Clearance [m] the approach keeps links at, and its pull to the start (scaled units).
APPROACH_MARGIN, APPROACH_REG = 3e-3, 0.02
#: Gauss-Newton iterations of the restoration that ends the approach for a start left
#: with a contact nearer an edge than its clearance (:meth:`Search.approach_many`; the
#: others :data:`RESTORE_ITERS`): the approach does not look at the edges, and a tip on
#: an edge moves up to a few tip radii (three more of the 16 Allegro cube and cylinder
#: starts feasible than with 12).
APPROACH_RESTORE = 40
#: Gauss-Newton iterations of the restoration that ends the approach for a start left
#: infeasible within :data:`APPROACH_NEAR` [m] of the object otherwise (two fingers
#: touching, a link in the object): on the 4-finger Allegro ball, 8 starts, 4 of the 5
#: starts the approach left 0.1-3.6 mm off the surface with fingers 1.1-5.2 mm into each
#: other or the object became feasible (3 with 40).
APPROACH_RESTORE_NEAR, APPROACH_NEAR = 60, 5e-3
#: A start whose end point is within this [m] of the object with a contact nearer an edge
#: than its clearance ends as "too near an edge" (not "out of reach").
EDGE_REACH = 1e-3
#: Fraction of the way to a clearance or pad that a trial step may go (:meth:`Search.step`).
TO_BOUNDARY = 0.9
#: Gauss-Newton iterations of a restoration.
RESTORE_ITERS = 12
#: Clearances [m] under this are held by a restoration step (broken ones pushed back).
RESTORE_NEAR = 5e-4
#: Largest step (scaled units) of one restoration iteration.
RESTORE_CAP = 0.05
#: Chord steps on the gaps before a trial's restoration (:meth:`Search.trial`).
CHORD_ITERS = 6
#: Accepted iterates may have clearances down to ``-CLEAR_SLACK`` [m] (round-off of the
#: restoration, far below the verification's :data:`grasp.synthesis.core.VERIFY_TOL`).
CLEAR_SLACK = 1e-7

#: Step (scaled units) of the central differences of the joint torques in ``x``
#: (:meth:`Search.violation_gradients`).
TORQUE_FD_STEP = 1e-4

#: Reasons a start gives no grasp.
REASONS = (
    "out of reach",
    "collisions",
    "too near an edge",
    "torque limits",
    "infeasible under the loads",
    "not force closure",
    "cannot resist the six directions",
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
    #: Σ of the positive parts of ``|τ| − τ_max`` [N·m] over the load cases and joints at
    #: the engine's forces (:meth:`Search.torque_violation`); > 0: the track is in phase 1,
    #: ``grad`` is this sum's gradient and the steps lower it, not ``J``.
    violation: float = 0.0
    #: The six protocol loads' violation is part of ``violation`` (:meth:`Search.repair`).
    guard: bool = False
    alpha: float = ALPHA_START
    state: str = "active"  # active, converged, failed
    reason: str = ""
    iterations: int = 0
    pg: float = np.nan
    history: list[float] = field(default_factory=list)
    bundle: list[FloatArray] = field(default_factory=list)
    #: :meth:`Search.perturbations_many`'s answer at the final iterate.
    check: tuple[float, float, int] | None = None

    @property
    def value(self) -> float:
        """The objective of the track's phase: ``violation`` in phase 1, else ``J``."""
        return self.violation if self.violation > 0.0 else self.J


class Search:
    """The search of one synthesis (module docstring).

    Args:
        hand: The hand with its fingertips mounted.
        hob: Its :class:`HandOnObject`.
        template: The batched solves' template (no hand data).
        torque_limits: (nq,) hardware limits [N·m].
        gravity: World gravity [m/s²] for the links' weight, or None to leave it out.
        engine: ``solve_contact_sets``'s ``engine``.
        grip: The load cases are the six-direction protocol's (their mean balances no
            load): the protocol's one grip from them (:func:`_grip`) is held within the
            torque limits too, as one more case of :meth:`torques`.
    """

    def __init__(
        self,
        hand: Hand,
        hob: HandOnObject,
        template: GraspProblem,
        torque_limits: FloatArray,
        gravity: FloatArray | None,
        engine: str = "auto",
        grip: bool = False,
    ) -> None:
        self.hand, self.hob, self.template = hand, hob, template
        self.grip = grip
        #: The six protocol loads as a template (:meth:`repair`), or None.
        self.six: GraspProblem | None = None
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
    def evaluate(
        self, position: FloatArray, rpy: FloatArray, q: FloatArray, ref: StartEval | None = None
    ) -> StartEval:
        """:meth:`HandOnObject.evaluate` (``ref``: the point the move started from), counted."""
        self.evaluations += 1
        return self.hob.evaluate(position, rpy, q, ref)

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
        return self._move_x(ev.position, ev.rpy, ev.q, du)

    def _move_x(self, position, rpy, q, du: FloatArray):
        dx = du * self.D
        return position + dx[:3], rotate_rpy(rpy, dx[3:6]), np.clip(q + dx[6:], self.lo, self.hi)

    def trial(self, ev: StartEval, du: FloatArray) -> StartEval:
        """``ev`` moved by ``du`` and restored (:meth:`trials`)."""
        return self.trials([ev], [du])[0]

    def trials(self, evs: list[StartEval], dus: list[FloatArray]) -> list[StartEval]:
        """Each ``evs[i]`` moved by ``dus[i]`` and restored (:meth:`restore`), gaps closed first.

        Chord steps: Gauss-Newton on the gaps alone with the start point's gap Jacobian,
        each step needing only the forward kinematics (:meth:`HandOnObject.gaps`), so that
        the restoration's first full evaluation, of all the moves in one call
        (:meth:`HandOnObject.evaluate_many`), is usually feasible already.
        """
        xs = [self._chord(ev, du) for ev, du in zip(evs, dus, strict=True)]
        if not xs:
            return []
        self.evaluations += len(xs)
        first = self.hob.evaluate_many(xs, evs)
        return self.restore_many(first)

    def _chord(self, ev: StartEval, du: FloatArray):
        position, rpy, q = self._move(ev, du)
        A = ev.gap_jac * self.D
        for _ in range(CHORD_ITERS):
            g = self.hob.gaps(position, rpy, q)
            if np.max(np.abs(g)) <= 0.5 * GAP_TOL:
                break
            free = np.ones(A.shape[1], dtype=bool)
            free[6:] = (q > self.lo + 1e-12) & (q < self.hi - 1e-12)
            dv = np.zeros(A.shape[1])
            dv[free] = np.linalg.lstsq(A[:, free], -g, rcond=None)[0]
            big = float(np.max(np.abs(dv)))
            if big > RESTORE_CAP:
                dv *= RESTORE_CAP / big
            position, rpy, q = self._move_x(position, rpy, q, dv)
        return position, rpy, q

    def restore(
        self,
        position: FloatArray,
        rpy: FloatArray,
        q: FloatArray,
        iters: int = RESTORE_ITERS,
        cap: float = RESTORE_CAP,
    ) -> StartEval:
        """Gauss-Newton back onto the surface, out of collisions, pads on (module docstring).

        ``cap``: largest |step| per iteration (scaled units), for the approach from a start.
        """
        return self.restore_from(self.evaluate(position, rpy, q), iters, cap)

    def restore_from(
        self, ev: StartEval, iters: int = RESTORE_ITERS, cap: float = RESTORE_CAP
    ) -> StartEval:
        """:meth:`restore` from the evaluated point ``ev``."""
        return self.restore_many([ev], iters, cap)[0]

    def restore_many(
        self, evs: list[StartEval], iters: int = RESTORE_ITERS, cap: float = RESTORE_CAP
    ) -> list[StartEval]:
        """:meth:`restore_from` of each of ``evs``, the moves of an iteration in one call.

        Each point takes the steps it would take alone (:meth:`_restore_step`); those
        still moving are evaluated together (:meth:`HandOnObject.evaluate_many`).
        """
        out = list(evs)
        live = list(range(len(out)))
        for _ in range(iters):
            moves = []
            for i in live:
                du = self._restore_step(out[i], cap)
                if du is not None:
                    moves.append((i, du))
            if not moves:
                break
            self.evaluations += len(moves)
            moved = self.hob.evaluate_many(
                [self._move(out[i], du) for i, du in moves], [out[i] for i, _ in moves]
            )
            for (i, _), ev in zip(moves, moved, strict=True):
                out[i] = ev
            live = [i for i, _ in moves]
        return out

    def _restore_step(self, ev: StartEval, cap: float) -> FloatArray | None:
        """One Gauss-Newton step of the restoration from ``ev``, or None when it is feasible."""
        bad = ev.clear < -CLEAR_SLACK
        badpad = ev.pads < PAD_MIN
        if np.max(np.abs(ev.gaps)) <= GAP_TOL and not bad.any() and not badpad.any():
            return None
        # the broken ones pushed back, the nearly broken ones held (no new breaks)
        near = ev.clear < RESTORE_NEAR
        nearpad = ev.pads < PAD_MIN + 0.01
        g, G = ev.gap_system()
        A = np.vstack([G, ev.clear_jac[near], ev.pad_jac[nearpad]]) * self.D
        rhs = np.concatenate(
            [
                -g,
                np.maximum(CLEAR_TARGET - ev.clear[near], 0.0),
                np.maximum(PAD_MIN + 1e-4 - ev.pads[nearpad], 0.0),
            ]
        )
        # joints at a limit are held there (a step would be clipped)
        free = np.ones(A.shape[1], dtype=bool)
        free[6:] = (ev.q > self.lo + 1e-12) & (ev.q < self.hi - 1e-12)
        if ev.line is not None:  # line contacts: a trust-region step, limits left inward
            return self._line_restore_step(A, rhs, ev.q, cap)
        du = np.zeros(A.shape[1])
        du[free] = np.linalg.lstsq(A[:, free], rhs, rcond=None)[0]
        big = float(np.max(np.abs(du)))
        if big > cap:
            du *= cap / big
        return du

    def _line_restore_step(self, A: FloatArray, rhs: FloatArray, q, cap: float) -> FloatArray:
        """A restoration step of hemicylinder tips on a cylinder or a box (:meth:`_restore_step`).

        On the Allegro the least-norm Gauss-Newton step of these rows is dominated by
        their weakest direction (least singular value ``4·10⁻⁴`` m per scaled unit against
        ``0.4``: the alignment rows, turned mostly by the abductions): many times the
        cap, so the capped step moves along it and the rows grow (from the bundled
        ``allegro-cylinder-hemicylinder`` grasp 1.9 → 2.8 mm over 15 steps). Here the
        step is Levenberg-Marquardt's ``(AᵀA + μI)⁻¹ Aᵀ rhs`` with the least ``μ`` that
        keeps it within ``cap`` (a trust region; one SVD), and a joint at a limit is held
        only when its step would leave the range there (at most three rounds).
        """
        n = A.shape[1]
        at_lo = np.zeros(n, dtype=bool)
        at_hi = np.zeros(n, dtype=bool)
        at_lo[6:] = q <= self.lo + 1e-12
        at_hi[6:] = q >= self.hi - 1e-12
        free = np.ones(n, dtype=bool)
        du = np.zeros(n)
        for _ in range(3):
            du = np.zeros(n)
            U, sv, Vt = np.linalg.svd(A[:, free], full_matrices=False)
            b = U.T @ rhs
            keep = sv > max(A.shape) * np.finfo(float).eps * max(float(sv[0]), 1e-300)
            sv, b, Vt = sv[keep], b[keep], Vt[keep]
            mu = 0.0
            for _ in range(60):
                step = Vt.T @ (sv * b / (sv * sv + mu))
                if float(np.max(np.abs(step), initial=0.0)) <= cap:
                    break
                mu = max(4.0 * mu, 1e-12 * max(float(sv[0]) ** 2, 1e-300))
            du[free] = step
            out = (at_lo & (du < 0.0)) | (at_hi & (du > 0.0))
            if not out.any():
                break
            free &= ~out
        du[(at_lo & (du < 0.0)) | (at_hi & (du > 0.0))] = 0.0
        return du

    def torques(self, ev: StartEval, wrenches: FloatArray) -> FloatArray:
        """Joint torques ``τ_C = Σ_i J_iᵀ λ_{C,i} + τ_g`` [N·m] (K, nq) of every load case.

        ``wrenches`` (K, k, 6): the contact wrenches in the contact frames (the engine's
        ``wrenches_local``), turned to the world by ``ev.frames``; ``J_i`` the distal
        link's Jacobian at contact i (``ev.jac_point``); ``τ_g`` the links' weight
        (:func:`~grasp.hands.gravity.gravity_torques`, 0 without gravity). With ``grip``
        (K + 1, nq): the last row is the protocol's one grip's (:func:`_grip`).
        """
        tau_g = (
            gravity_torques(self.hand, ev.q, ev.base_pose, self.gravity)
            if self.gravity is not None
            else 0.0
        )
        return self._torques(ev.frames, ev.jac_point, wrenches, tau_g)

    def _torques(self, frames, jac_point, wrenches, tau_g) -> FloatArray:
        tau = _contact_torques(frames, jac_point, wrenches) + tau_g
        if not self.grip:
            return tau
        # the protocol's grip: gravity and the links' weight off
        return np.vstack([tau, _contact_torques(frames, jac_point, _grip(wrenches)[None])])

    def torque_excess(self, ev: StartEval, wrenches: FloatArray) -> float:
        """Largest ``|Σ_i J_iᵀ λ_i + τ_g| − τ_max`` [N·m] over the load cases (≤ 0: within)."""
        return float(np.max(np.abs(self.torques(ev, wrenches)) - self.tau_max))

    def torque_violation(self, ev: StartEval, wrenches: FloatArray) -> float:
        """``V = Σ_C Σ_j max(|τ_Cj| − τ_max,j, 0)`` [N·m] (:meth:`torques`; 0: within)."""
        over = np.abs(self.torques(ev, wrenches)) - self.tau_max
        return float(np.sum(np.maximum(over, 0.0)))

    def contacts_at(self, xs: list[tuple]) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Contact points (B, k, 3), frames (B, k, 3, 3), Jacobians (B, k, 6, nq), ``τ_g``.

        At each ``(position, rpy, q)`` of ``xs``, only what a solve and its joint torques
        need: the forward kinematics, the tip frames' Jacobians, the contact map
        (:func:`~grasp.synthesis.kinematics.contact_geometry`, as
        :meth:`HandOnObject.evaluate_many`) and the links' weight torques ``τ_g`` (B, nq)
        (0 without gravity); no clearances, no derivatives.
        """
        h, obj = self.hand, self.hob.obj
        model, data = h.model, h.data
        tips = self.hob.tips
        B, k, nq = len(xs), len(tips), h.nq
        Rb = np.zeros((B, 3, 3))
        pos = np.zeros((B, 3))
        Rf = np.zeros((B, k, 3, 3))
        tf = np.zeros((B, k, 3))
        J6 = np.zeros((B, k, 6, nq))
        tau_g = np.zeros((B, nq))
        for b, (position, rpy, q) in enumerate(xs):
            h.forward(q)
            pos[b] = position
            Rb[b] = rpy_to_matrix(rpy)
            for i, tip in enumerate(tips):
                oMf = data.oMf[tip.frame_id]
                Rf[b, i] = oMf.rotation
                tf[b, i] = oMf.translation
                J6[b, i] = np.asarray(
                    pin.getFrameJacobian(model, data, tip.frame_id, pin.LOCAL_WORLD_ALIGNED)
                ).reshape(6, -1)
            if self.gravity is not None:  # after the Jacobians: it runs its own kinematics
                tau_g[b] = gravity_torques(h, q, pin.SE3(Rb[b], pos[b]), self.gravity)
        offset = np.array([t.offset for t in tips])
        axis = np.array([t.axis for t in tips])
        Rt = np.einsum("bac,bkcd->bkad", Rb, Rf)
        r_b = np.einsum("bkac,kc->bka", Rf, offset)
        C = pos[:, None] + np.einsum("bac,bkc->bka", Rb, r_b + tf)
        A = np.einsum("bkac,kc->bka", Rt, axis)
        Jc = np.einsum("bac,bkcn->bkan", Rb, J6[:, :, :3] - _skew_mul(r_b, J6[:, :, 3:]))
        Jw = np.einsum("bac,bkcn->bkan", Rb, J6[:, :, 3:])
        P, R, _ = contact_geometry(obj, C, A)
        Jp = np.concatenate([Jc - _skew_mul(P - C, Jw), Jw], axis=2)
        return P, R, Jp, tau_g

    def six_violations(self, P: FloatArray, R: FloatArray, Jp: FloatArray) -> FloatArray:
        """The torque violation [N·m] (B,) of the six protocol loads at contact sets (B, k).

        The :attr:`six` template solved at the points ``P`` and frames ``R`` (one batched
        call, no IPOPT rescue); per set ``Σ max(|τ| − τ_max, 0)`` over its six cases and
        the protocol's one grip from them (:func:`_grip`), with the Jacobians ``Jp`` and
        without the links' weight (gravity is off in the protocol); ``inf`` where a case
        cannot be held.
        """
        out = np.full(P.shape[0], np.inf)
        if P.shape[0] == 0:
            return out
        self.batch_calls += 1
        with warnings.catch_warnings():  # the protocol's check, not answers
            warnings.simplefilter("ignore", PlausibilityWarning)
            res = solve_contact_sets(self.six, P, R, engine=self.engine, rescue=False)
        for b in np.flatnonzero(res.status == "optimal"):
            W = res.wrenches_local[b]
            tau = np.vstack(
                [_contact_torques(R[b], Jp[b], W), _contact_torques(R[b], Jp[b], _grip(W)[None])]
            )
            out[b] = np.sum(np.maximum(np.abs(tau) - self.tau_max, 0.0))
        return out

    def _six_of(self, evs: list[StartEval]) -> FloatArray:
        return self.six_violations(
            np.array([e.points for e in evs]).reshape(len(evs), -1, 3),
            np.array([e.frames for e in evs]).reshape(len(evs), -1, 3, 3),
            np.array([e.jac_point for e in evs]).reshape(len(evs), -1, 6, self.hand.nq),
        )

    def violation_gradients(
        self, evs: list[StartEval], guards: list[bool] | None = None
    ) -> FloatArray:
        """``∂V/∂x`` (B, n) of each point's torque violation at the engine's own forces.

        ``V(x) = Σ_C Σ_j max(|τ_Cj(x)| − τ_max,j, 0)`` with ``τ_C = Σ_i J_iᵀ λ_{C,i} + τ_g``
        and ``λ(x)`` the least-force answer of the contacts at ``x``
        (:meth:`torque_violation`): the forces move with the points (often more than the
        Jacobians do), so ``V`` is differentiated with them, by central differences in the
        scaled variable (step :data:`TORQUE_FD_STEP`): ``2 (6 + nq)`` points per track,
        each only its kinematics (:meth:`contacts_at`), all of them solved in **one**
        batched call (no IPOPT rescue). A coordinate whose two points do not both solve
        gets 0. Joints are not clipped to their limits here (the derivative at a limit).
        ``guards[i]``: the six protocol loads' violation is part of point i's ``V``
        (:meth:`six_violations`, :meth:`repair`).
        """
        if not evs:
            return np.zeros((0, 0))
        n = evs[0].x_size
        h = TORQUE_FD_STEP
        xs = []
        for ev in evs:
            for j in range(n):
                for sgn in (1.0, -1.0):
                    if j < 6:
                        du = np.zeros(n)
                        du[j] = sgn * h
                        position, rpy, _ = self._move_x(ev.position, ev.rpy, ev.q, du)
                        q = ev.q
                    else:
                        position, rpy, q = ev.position, ev.rpy, ev.q.copy()
                        q[j - 6] += sgn * h * self.D[j]
                    xs.append((position, rpy, q))
        P, R, Jp, tau_g = self.contacts_at(xs)
        self.batch_calls += 1
        with warnings.catch_warnings():  # difference points, not answers
            warnings.simplefilter("ignore", PlausibilityWarning)
            res = solve_contact_sets(self.template, P, R, engine=self.engine, rescue=False)
        V = np.full(len(xs), np.nan)
        for b in np.flatnonzero(res.status == "optimal"):
            tau = self._torques(R[b], Jp[b], res.wrenches_local[b], tau_g[b])
            V[b] = np.sum(np.maximum(np.abs(tau) - self.tau_max, 0.0))
        if guards is not None and any(guards):  # with the six protocol loads' violation
            rows = np.repeat(np.asarray(guards, dtype=bool), 2 * n)
            V[rows] += self.six_violations(P[rows], R[rows], Jp[rows])
        V = V.reshape(len(evs), n, 2)
        with np.errstate(invalid="ignore"):  # inf - inf: a six load out of reach at both
            g = (V[..., 0] - V[..., 1]) / (2.0 * h * self.D[None, :])
        return np.where(np.isfinite(g), g, 0.0)

    def solve(self, evs: list[StartEval], rescue: bool = True) -> BatchResult:
        """One batched solve of the contact sets of ``evs`` (with gradients).

        ``rescue`` False (the trial steps): a contact set that neither the compiled engine
        nor the sequential method solves is a rejected trial, without IPOPT's rescue
        (``solve_contact_sets``' ``rescue``).
        """
        self.batch_calls += 1
        P = np.array([e.points for e in evs])
        R = np.array([e.frames for e in evs])
        # trial points are not answers: a near-degenerate one may need a patch larger than
        # the fingertip; the verified grasp's own solve warns if that grasp does
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PlausibilityWarning)
            return solve_contact_sets(
                self.template, P, R, gradients=True, engine=self.engine, rescue=rescue
            )

    def _to_boundary(self, ev: StartEval, du: FloatArray) -> FloatArray:
        """``du`` shortened so that no clearance or pad is predicted to break (first order).

        A clearance (from :data:`CLEAR_ACTIVE` up to 5 mm, where it has a Jacobian row)
        that the linear model puts below zero, or a pad below :data:`PAD_MIN`, limits the
        step to :data:`TO_BOUNDARY` of the way there: the trial then needs no restoration
        of it, and the next direction holds the constraint once it is active.
        """
        # the nearer ones are the direction's constraints already (:meth:`direction`)
        ok = ev.clear >= CLEAR_ACTIVE
        okpad = ev.pads >= PAD_MIN + PAD_ACTIVE
        slack = np.concatenate([ev.clear[ok], ev.pads[okpad] - PAD_MIN])
        rate = np.concatenate([(ev.clear_jac[ok] * self.D) @ du, (ev.pad_jac[okpad] * self.D) @ du])
        hit = slack + rate < 0.0
        if not hit.any():
            return du
        f = float(np.min(TO_BOUNDARY * slack[hit] / -rate[hit]))
        return du * max(f, 0.0)

    def _rows(self, ev: StartEval) -> tuple[FloatArray, FloatArray]:
        """Equality rows (gaps) and candidate inequality rows (``row · du ≥ 0``), scaled."""
        eq = ev.gap_system()[1] * self.D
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
        G = np.array([track.grad] + track.bundle) * self.D  # (m, n) scaled gradients
        eq, ineq = self._rows(ev)
        W = eq
        d = -_least_norm(_project_rows(G, W))
        for _ in range(4):
            hit = ineq @ d < -1e-12 * max(np.linalg.norm(d), 1e-300)
            if not hit.any():
                break
            W = np.vstack([W, ineq[hit]])
            ineq = ineq[~hit]
            d = -_least_norm(_project_rows(G, W))
        return d, W

    # ------------------------------------------------------------------ stages
    def approach(self, start: Start) -> StartEval:
        """From a start to the surface (:meth:`approach_many`)."""
        return self.approach_many([start])[0]

    def approach_many(self, starts: list[Start]) -> list[StartEval]:
        """From each start to the surface: damped Gauss-Newton with the base and joints free.

        The residual: the gaps; each clearance under ``APPROACH_MARGIN`` pulled to it
        (a hinge, as in :func:`~grasp.hands.placement.place_fingertips`' first solve);
        each pad under ``PAD_MIN + 0.1`` pulled up; a weak pull to the start
        (``APPROACH_REG``). Steps capped at ``APPROACH_CAP`` (scaled units), a start
        done when its step is under :data:`APPROACH_TOL`; then
        the strict restoration (up to :data:`APPROACH_RESTORE` iterations for a start
        left on an edge: the approach leaves the edges to it). The starts still moving
        are evaluated in one call per iteration.
        """
        if not starts:
            return []
        self.evaluations += len(starts)
        evs = self.hob.evaluate_many([(s.position, s.rpy, s.q0) for s in starts])
        u0 = [
            np.concatenate([s.position / self.D[:3], np.zeros(3), s.q0 / self.D[6:]])
            for s in starts
        ]
        targets = [self._targets(ev) for ev in evs]
        theta = [np.zeros(3) for _ in starts]  # rotation from the start, world axes
        live = list(range(len(starts)))
        for _ in range(APPROACH_ITERS):
            moves = []
            for i in live:
                du = self._approach_step(evs[i], theta[i], u0[i], targets[i])
                if du is not None:
                    theta[i] = theta[i] + du[3:6]
                    moves.append((i, self._move(evs[i], du)))
            if not moves:
                break
            self.evaluations += len(moves)
            moved = self.hob.evaluate_many([x for _, x in moves], [evs[i] for i, _ in moves])
            for (i, _), ev in zip(moves, moved, strict=True):
                evs[i] = ev
            live = [i for i, _ in moves]
        out = self.restore_many(evs)
        # a start left only on an edge (near the object, gaps or an edge row still open)
        # goes on: the approach does not look at the edges
        edge = [i for i, ev in enumerate(out) if self._on_an_edge(ev)]
        more = self.restore_many([out[i] for i in edge], APPROACH_RESTORE - RESTORE_ITERS)
        for i, ev in zip(edge, more, strict=True):
            out[i] = ev
        # a start left near the object but not feasible (most often two fingers touching,
        # or a link in the object) goes on too
        near = [i for i, ev in enumerate(out) if self._near(ev)]
        more = self.restore_many([out[i] for i in near], APPROACH_RESTORE_NEAR - RESTORE_ITERS)
        for i, ev in zip(near, more, strict=True):
            out[i] = ev
        return out

    def _near(self, ev: StartEval) -> bool:
        """Infeasible, no contact nearer an edge than its clearance, gaps within APPROACH_NEAR."""
        if self.feasible(ev) or float(np.max(np.abs(ev.gaps))) > APPROACH_NEAR:
            return False
        m = ev.clear.size - ev.n_edges
        return not ev.n_edges or float(ev.clear[m:].min()) >= -CLEAR_SLACK

    def _targets(self, ev: StartEval) -> FloatArray:
        """The approach's preferred tip centres (k, 3) [m] from the start ``ev``.

        :func:`~grasp.hands.placement.place_fingertips`' targets (the opposing finger
        opposite the others, spread), except for three fingers or more without an
        opposing one (e.g. TriFinger): there each tip goes to the surface point in its
        direction from the tips' centroid (:func:`_wrap_directions`), around the object,
        not (as from the object's centre) all on the face they start over.
        """
        hand, obj, fingers = self.hand, self.hob.obj, self.hob.fingers
        if hand.description.opposing is not None or len(fingers) < 3:
            return _targets(hand, obj, fingers, ev.base_pose, ev.q)
        out = []
        for f, d in zip(fingers, _wrap_directions(ev.centres), strict=True):
            p = obj.surface_point(d)
            out.append(p + hand.tip(f).radius * obj.normal_at(p))
        return np.array(out)

    def _on_an_edge(self, ev: StartEval) -> bool:
        """Infeasible, a contact nearer an edge than its clearance, gaps within EDGE_REACH."""
        if not ev.n_edges or self.feasible(ev):
            return False
        m = ev.clear.size - ev.n_edges
        near = float(np.max(np.abs(ev.gaps))) <= EDGE_REACH
        return near and float(ev.clear[m:].min()) < -CLEAR_SLACK

    def _approach_step(self, ev: StartEval, theta, u0, targets) -> FloatArray | None:
        """One step of :meth:`approach_many` from ``ev``, or None when it has arrived."""
        m = ev.clear.size - ev.n_edges  # the edge rows (last) are the restoration's
        near = ev.clear[:m] < APPROACH_MARGIN
        low = ev.pads < PAD_MIN + 0.1
        if np.max(np.abs(ev.gaps)) <= GAP_TOL and not near.any() and not low.any():
            return None
        u = np.concatenate([ev.position / self.D[:3], theta, ev.q / self.D[6:]])
        sep, dsep = _spread(ev)
        g, G = ev.gap_system()
        A = np.vstack(
            [
                G * self.D,
                ev.clear_jac[:m][near] * self.D,
                0.01 * ev.pad_jac[low] * self.D,
                dsep * self.D,
                APPROACH_TARGET * ev.dc.reshape(-1, ev.x_size) * self.D,
                APPROACH_REG * np.eye(ev.x_size),
            ]
        )
        r = np.concatenate(
            [
                g,
                ev.clear[:m][near] - APPROACH_MARGIN,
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
        if big < APPROACH_TOL:
            return None
        return du

    def place(self, start: Start, fingers: tuple[str, ...], fallback: bool = False) -> Track:
        """A start's first feasible configuration (:meth:`place_many`)."""
        return self.place_many([start], fingers, fallback)[0]

    def place_many(
        self, starts: list[Start], fingers: tuple[str, ...], fallback: bool = False
    ) -> list[Track]:
        """Each start's first feasible configuration (:meth:`approach_many`).

        With ``fallback``, a start the approach leaves infeasible is placed by
        :func:`~grasp.hands.placement.place_fingertips` from its base pose and pre-shape.
        """
        evs = self.approach_many(starts)
        return [self._placed(s, ev, fingers, fallback) for s, ev in zip(starts, evs, strict=True)]

    def _placed(self, start: Start, ev: StartEval, fingers, fallback: bool) -> Track:
        track = Track(start)
        if self.feasible(ev):
            track.ev = ev
            return track
        if not fallback:
            track.state = "failed"
            track.reason = _blocked(ev, 1e-4)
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
            track.reason = _blocked(ev, np.inf)
            return track
        track.ev = ev
        return track

    def take(self, tracks: list[Track], evs: list[StartEval], first: bool) -> None:
        """Solve ``evs`` in one batch; accept or reject each as ``tracks``' next iterate."""
        if not evs:
            return
        res = self.solve(evs, rescue=first)
        good = (res.status == "optimal") & np.all(
            np.isfinite(res.d_objective_d_points), axis=(1, 2)
        )
        grads = np.zeros((len(evs), evs[0].x_size))
        idx = np.flatnonzero(good)
        if idx.size:
            grads[idx] = objective_gradients(
                self.hob,
                [evs[i] for i in idx],
                res.d_objective_d_points[idx],
                res.d_objective_d_frames[idx],
            )
        six = np.zeros(len(evs))
        guarded = [i for i, t in enumerate(tracks) if t.guard and good[i]]
        if guarded:
            six[guarded] = self._six_of([evs[i] for i in guarded])
        phase1: list[Track] = []
        beyond: list[tuple[Track, StartEval]] = []  # rejected phase-1 trials
        for i, (t, ev) in enumerate(zip(tracks, evs, strict=True)):
            ok = bool(good[i])
            J = float(res.objective[i]) if ok else np.inf
            W = res.wrenches_local[i]
            excess = self.torque_excess(ev, W) if ok else np.inf
            violation = self.torque_violation(ev, W) + six[i] if ok else np.inf
            if six[i] > 0.0:  # over a limit in a protocol case: not within
                excess = max(excess, float(six[i]))
            if first:
                if not ok:
                    t.state, t.reason = "failed", "infeasible under the loads"
                    continue
                t.ev, t.J, t.torque_excess, t.violation = ev, J, excess, violation
            else:
                if t.violation > 0.0:  # phase 1: lower the torque violation, whatever J
                    better = ok and violation < t.violation * (1.0 - 1e-12)
                else:  # phase 2: lower J, the torques kept within the limits
                    within = excess <= max(t.torque_excess, 0.0) + 1e-12
                    better = ok and within and J < t.J * (1.0 - 1e-12)
                if not better:
                    t.alpha *= 0.5
                    if t.alpha < ALPHA_MIN:
                        t.state = "converged"
                    if ok and t.violation <= 0.0:  # the gradient beyond a kink joins the bundle
                        t.bundle = (t.bundle + [grads[i]])[-BUNDLE:]
                    elif ok and np.isfinite(violation) and violation > 0.0:  # V's, phase 1
                        beyond.append((t, ev))
                    continue
                # a new phase starts without the old phase's gradients
                t.bundle = [] if violation <= 0.0 < t.violation else (t.bundle + [t.grad])[-BUNDLE:]
                t.ev, t.J, t.torque_excess, t.violation = ev, J, excess, violation
                t.alpha = min(ALPHA_GROW * t.alpha, ALPHA_MAX)
                t.iterations += 1
            t.wrenches = W.copy()
            t.grad = grads[i].copy()
            t.history.append(J)
            if t.violation > 0.0:
                phase1.append(t)
        # phase 1: the tracks' gradients of the torque violation, in one batched solve
        evs1 = [t.ev for t in phase1] + [ev for _, ev in beyond]
        G = self.violation_gradients(evs1, [t.guard for t in phase1] + [t.guard for t, _ in beyond])
        for t, g in zip(phase1, G[: len(phase1)], strict=True):
            t.grad = g
        for (t, _), g in zip(beyond, G[len(phase1) :], strict=True):
            t.bundle = (t.bundle + [g])[-BUNDLE:]

    def step(self, tracks: list[Track]) -> None:
        """One iteration of every active track (module docstring)."""
        moving, dus = [], []
        for t in tracks:
            if t.state != "active":
                continue
            d, _ = self.direction(t)
            t.pg = float(np.linalg.norm(d)) / t.value
            if t.pg < PG_TOL:
                t.state = "converged"
                continue
            moving.append(t)
            dus.append(self._to_boundary(t.ev, t.alpha * d / np.max(np.abs(d))))
        taken, trials = [], []
        for t, ev in zip(moving, self.trials([t.ev for t in moving], dus), strict=True):
            if not self.feasible(ev):
                t.alpha *= 0.5
                if t.alpha < ALPHA_MIN:
                    t.state = "converged"
                continue
            taken.append(t)
            trials.append(ev)
        self.take(taken, trials, first=False)

    def repair(self, tracks: list[Track], max_iter: int) -> list[Track]:
        """Search ``tracks`` again with the six protocol loads' torques as a constraint.

        For end points that the verification refused as ``cannot resist the six
        directions`` (:attr:`six` set): each track's violation now includes the six
        protocol loads' and their one grip's (:meth:`six_violations`), so a track over
        them takes phase-1 steps until they are within the limits, then lowers ``J``
        keeping them there; up to ``max_iter`` iterations, all tracks together. A track
        whose six loads cannot all be held by its contacts is left as it is. Returns the
        tracks within every limit at the end.
        """
        if self.six is None or not tracks:
            return []
        live = []
        for t, v6 in zip(tracks, self._six_of([t.ev for t in tracks]), strict=True):
            if not np.isfinite(v6):
                continue
            t.guard, t.state, t.alpha, t.bundle, t.check = True, "active", ALPHA_START, [], None
            live.append(t)
        self.take(live, [t.ev for t in live], first=True)
        live = [t for t in live if t.state == "active"]
        for _ in range(max_iter):
            if not any(t.state == "active" for t in live):
                break
            self.step(live)
        for t in live:
            if t.state == "active":
                t.state = "converged"
        return [t for t in live if t.violation <= 0.0]

    def perturbations(
        self, track: Track, n_random: int = 6, size: float = 1e-3, seed: int = 0
    ) -> tuple[float, float, int]:
        """The local-optimality check of a converged track (:meth:`perturbations_many`)."""
        return self.perturbations_many([track], n_random, size, [seed])[0]

    def perturbations_many(
        self,
        tracks: list[Track],
        n_random: int = 6,
        size: float = 1e-3,
        seeds: list[int] | None = None,
        moves: bool = False,
    ) -> list[tuple[float, float, int]]:
        """The local-optimality check of converged tracks, all their moves in one batch.

        Per track: small feasible moves (``size`` in scaled units) along ``±P∇J`` and
        ``n_random`` random directions (``seeds[i]``) of the tangent space of the
        constraints the direction is projected on, each brought back onto the surface; the
        moves of every track are solved in one batched call.

        Returns:
            Per track ``(relative projected-gradient norm, largest relative decrease of J
            found, number of feasible moves)``; the decrease is ≤ 0 when no move lowers J.
            With ``moves``, a track whose best move lowers J is moved there (its answer
            still describes the point it was checked at).
        """
        seeds = list(range(len(tracks))) if seeds is None else list(seeds)
        pgs, owner, evs = [], [], []
        starts, moves_of, owners = [], [], []
        for i, (track, seed) in enumerate(zip(tracks, seeds, strict=True)):
            d, W = self.direction(track)
            pgs.append(float(np.linalg.norm(d)) / track.value)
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
            starts += [track.ev] * len(dirs)
            moves_of += [size * v for v in dirs]
            owners += [i] * len(dirs)
        for i, ev in zip(owners, self.trials(starts, moves_of), strict=True):
            if self.feasible(ev):
                evs.append(ev)
                owner.append(i)
        out = [(pg, 0.0, 0) for pg in pgs]
        if not evs:
            return out
        res = self.solve(evs)
        owner_arr = np.array(owner)
        J = np.where(res.status == "optimal", res.objective, np.inf)
        excess = np.full(len(evs), np.inf)
        guarded = [j for j in range(len(evs)) if tracks[owner[j]].guard and np.isfinite(J[j])]
        six = np.zeros(len(evs))
        if guarded:
            six[guarded] = self._six_of([evs[j] for j in guarded])
        for j, ev in enumerate(evs):
            t = tracks[owner[j]]
            if np.isfinite(J[j]) and np.all(np.isfinite(res.d_objective_d_points[j])):
                excess[j] = self.torque_excess(ev, res.wrenches_local[j])
                if six[j] > 0.0:
                    excess[j] = max(excess[j], float(six[j]))
                if excess[j] > max(t.torque_excess, 0.0):
                    J[j] = np.inf
            else:
                J[j] = np.inf
        for i, track in enumerate(tracks):
            idx = np.flatnonzero(owner_arr == i)
            if idx.size == 0:
                continue
            Ji = J[idx]
            ok = np.isfinite(Ji)
            decrease = float(np.max((track.J - Ji) / track.J)) if ok.any() else 0.0
            out[i] = (pgs[i], decrease, int(ok.sum()))
            # the best move becomes the track's iterate (not in phase 1: its moves lower J,
            # the search's steps the torque violation)
            if moves and decrease > 0.0 and track.violation <= 0.0:
                j = int(idx[np.argmin(Ji)])
                ev = evs[j]
                track.bundle = []
                track.ev, track.J, track.torque_excess = ev, float(J[j]), float(excess[j])
                track.violation = 0.0
                track.iterations += 1
                track.wrenches = res.wrenches_local[j].copy()
                track.grad = objective_gradient(
                    self.hob, ev, res.d_objective_d_points[j], res.d_objective_d_frames[j]
                )
                track.history.append(track.J)
        return out


def _contact_torques(frames: FloatArray, jac_point: FloatArray, wrenches: FloatArray) -> FloatArray:
    """``Σ_i J_iᵀ λ_{C,i}`` [N·m] (K, nq): local wrenches (K, k, 6) turned by ``frames``."""
    f = np.einsum("kab,Ckb->Cka", frames, wrenches[..., :3])
    m = np.einsum("kab,Ckb->Cka", frames, wrenches[..., 3:])
    lam = np.concatenate([f, m], axis=2)  # (K, k, 6) world
    return np.einsum("kan,Cka->Cn", jac_point, lam)


def _wrap_directions(centres: FloatArray) -> FloatArray:
    """Unit directions (k, 3) of the tip centres from their centroid (radial, around it).

    A tip at the centroid (or all of them at one point) keeps the +z direction.
    """
    d = centres - centres.mean(axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.where(n > 1e-9, d / np.maximum(n, 1e-300), np.array([0.0, 0.0, 1.0]))


def _grip(wrenches: FloatArray) -> FloatArray:
    """The six-direction protocol's one grip (k, 6) from the six cases' local wrenches.

    As ``grasp.sim.protocol.one_grip`` with no extra wrench: the mean over the cases
    (balanced already: the six loads sum to zero), times the least ``s ≥ 1`` that gives
    every contact its largest normal force over the cases (a contact the mean leaves
    unloaded: ``s = 1``).
    """
    mean = wrenches.mean(axis=0)
    need = wrenches[:, :, 2].max(axis=0)
    fz = mean[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(fz > 0.0, need / fz, np.inf)
    s = float(max(1.0, np.max(ratios)))
    return (s if np.isfinite(s) else 1.0) * mean


def _blocked(ev: StartEval, reach: float) -> str:
    """Why a configuration near the object is not feasible (a reason of :data:`REASONS`).

    Gaps within ``reach`` [m] and a broken link or self clearance: "collisions"; a contact
    nearer an edge than its clearance with the gaps within 1 mm (the restoration, pushing
    the contact off the edge, left them open or it): "too near an edge"; else "out of
    reach" (gaps or pads).
    """
    m = ev.clear.size - ev.n_edges
    gap = float(np.max(np.abs(ev.gaps)))
    if gap <= reach and m and ev.clear[:m].min() < 0:
        return "collisions"
    if ev.n_edges and gap <= EDGE_REACH and ev.clear[m:].min() < -CLEAR_SLACK:
        return "too near an edge"
    return "out of reach"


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


def _project_rows(G: FloatArray, W: FloatArray) -> FloatArray:
    """Each row of ``G`` projected on the null space of the rows of ``W`` (one SVD)."""
    if W.shape[0] == 0:
        return G
    U, s, Vt = np.linalg.svd(W, full_matrices=False)
    rank = int(np.sum(s > max(W.shape) * np.finfo(float).eps * max(s[0], 1e-300)))
    V = Vt[:rank]
    return G - (G @ V.T) @ V


def _subset_masks(m: int) -> FloatArray:
    """(s, m) 0/1 masks of the subsets of ``range(m)`` with two members or more."""
    masks = [mask for mask in range(1, 1 << m) if bin(mask).count("1") >= 2]
    return np.array([[mask >> i & 1 for i in range(m)] for mask in masks], dtype=float)


_MASKS = {m: _subset_masks(m) for m in range(2, BUNDLE + 2)}


def _least_norm(V: FloatArray) -> FloatArray:
    """The least-norm point of the convex hull of a few vectors, the rows of ``V`` (exact).

    Every subset's affine least-norm point (its Gram system ``[S 1; 1ᵀ 0] [w; λ] = [0; 1]``)
    with non-negative weights is a candidate; the shortest wins (a handful of vectors: at
    most 2^4 - 1 subsets, their systems solved as one stack, each padded to full size with
    ``w_i = 0`` for the vectors left out).
    """
    m = V.shape[0]
    if m == 1:
        return V[0]
    G = V @ V.T
    diag = np.diag(G)
    best, best_norm = V[int(np.argmin(diag))], float(np.min(diag))
    M = _MASKS.get(m)
    if M is None:
        M = _subset_masks(m)
    s = M.shape[0]
    K = np.zeros((s, m + 1, m + 1))
    both = M[:, :, None] * M[:, None, :]
    K[:, :m, :m] = G[None] * both + np.eye(m)[None] * (1.0 - M)[:, :, None]
    K[:, :m, m] = M
    K[:, m, :m] = M
    rhs = np.zeros((s, m + 1))
    rhs[:, m] = 1.0
    try:
        w = np.linalg.solve(K, rhs[..., None])[..., 0][:, :m]
    except np.linalg.LinAlgError:  # dependent vectors somewhere: the least-squares weights
        w = np.array([np.linalg.lstsq(K[i], rhs[i], rcond=None)[0][:m] for i in range(s)])
    ok = np.all(np.isfinite(w), axis=1) & (w.min(axis=1) >= -1e-12)
    if ok.any():
        X = np.maximum(w[ok], 0.0) @ V
        nx = np.einsum("ij,ij->i", X, X)
        i = int(np.argmin(nx))
        if nx[i] < best_norm:
            best = X[i]
    return best
