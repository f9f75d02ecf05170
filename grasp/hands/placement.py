"""Placing fingertips on an object: a configuration that puts each chosen tip on the surface.

The method, in two least-squares solves (``scipy.optimize.least_squares``, joint limits as
bounds):

1. **Targets.** From the pre-shape ``q0``, each chosen tip gets a preferred direction seen
   from the object's centre. With the hand's opposing finger (the thumb) among them, the
   thumb's direction is ``u`` (from the other tips' mean towards the thumb) and the others
   spread around ``−u`` along the row they form; otherwise each keeps the direction in
   which it already lies. The direction's exit point on the surface, pushed out by the tip
   radius along the normal, is the preferred tip centre.
2. **Solve 1** pulls each tip centre to its preferred place (soft), drives the gaps to zero
   (strong), keeps the pad facing the object, keeps finger links out of the object and the
   tips from overlapping each other, keeps every link's collision geometry (and the other
   fingers' tips) :data:`COLLISION_MARGIN` out of the object (coal signed distances,
   :mod:`grasp.hands.collision`), and regularises towards ``q0``.
3. **Solve 2** starts from there and drives every gap to zero (|gap| ≤ ``tol``), with the
   clearance terms and a small pull to solve 1's answer.
4. **Edges.** On a box or a cylinder, where a contact of the accepted answer is nearer than
   its clearance (:func:`default_edge_clearance`) to an edge of its face, solves 1 and 2
   again with a hinge on each contact's edge distance and the targets moved into their
   faces, from that answer and from the pre-shape; the first answer stands where neither
   keeps every contact that far from the edges (the solution then warns).
5. **Lines.** With hemicylinder tips on a box, a cylinder or a mesh, solves 1 and 2 once
   more from the accepted answer, with two more terms per hemicylinder: the ends of its
   axis ``c ± (L/2) u`` at the tip radius ``R`` from the object too (``d(c ± (L/2) u) − R``,
   as hard as the centring on a box or a cylinder, softer on a mesh, none on a sphere:
   :data:`LINE_WEIGHTS`), so that the tip lies along a straight line of the surface and
   touches along its length (a line contact: the ``2a × 2b`` patch and its tipping moments).
   The answer stands if it is accepted and its axes' ends are nearer the surface
   (:func:`max_line_lift_off`) than before; otherwise the answer of step 3 or 4 does (the
   solution then warns of each tip that touches at a point). Axes already laid (ends off
   by less than :data:`LINE_LIFT_TOLERANCE`) skip this step.

A solution is accepted when every gap is within ``tol``, no two tips overlap and no link
enters the object by more than ``penetration_tol`` (default
:data:`~grasp.hands.collision.PENETRATION_TOLERANCE`, 1 mm). Otherwise the solves start
again from the tips' collision-free reach of their preferred places (solve 1 without the
link terms: a link that meets an edge on the way can trap its finger), then from a few
perturbed starts; then :class:`grasp.errors.KinematicsError` says which fingers fail and by
how much, or which links collide with the object.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from grasp._parallel import one_blas_thread
from grasp.errors import KinematicsError, ValidationError
from grasp.geometry import GraspObject, skew
from grasp.hands.collision import PENETRATION_TOLERANCE, CollisionChecker, SelfCollisionChecker
from grasp.hands.edges import edge_distance_gradient, inset_from_edges, line_lift_off
from grasp.hands.hand import Hand, as_pose, load_hand
from grasp.hands.kinematics import _fingers, tip_contact

FloatArray = NDArray[np.float64]

#: Default tolerance on |gap| at the solution [m].
GAP_TOLERANCE = 1e-4
#: Finger link centre lines are kept this far out of the object [m] (Allegro links are
#: 19.6 mm thick, the tip sphere 12 mm in radius).
LINK_CLEARANCE = 0.008
#: Least distance between two tips' surfaces [m].
TIP_CLEARANCE = 0.001
#: The least squares keep link collision geometry this far out of the object [m] (soft).
COLLISION_MARGIN = 0.001
#: Gap between the palm and the object in :func:`default_base_pose` [m].
PALM_CLEARANCE = 0.03
#: Largest accepted |s| of a hemicylinder contact [m]: its distance along the tip axis from
#: the tip centre (:attr:`grasp.hands.kinematics.Contact.axial_offset`). theory §4 centres
#: the 2a × 2b patch on the contact with b = L/2, which fits the fingertip only at s = 0.
AXIAL_TOLERANCE = 1e-3
#: Starts of the edge-avoiding search (:func:`place_fingertips`) before it falls back to
#: the placement that does not look at edges: that placement (its contacts slide off the
#: edges), then the pre-shape. More (the free reach, perturbations) found nothing more in
#: the measured cases and cost ~4 s each where no edge-free placement exists (four 24 mm
#: hemicylinders on a 60 mm cube).
EDGE_STARTS = 2
#: Weight of the hemicylinder axis-end terms (:class:`_Problem`, ``"end"``) relative to
#: the centring term, per object shape. A box face or a cap holds a straight line in every
#: direction and a cylinder's side one along its axis: there a line contact exists and the
#: terms are as hard as the centring. A mesh may or may not be flat under the tip: soft, so
#: that where no straight line lies in the surface the tips still touch and stay centred.
#: A sphere holds no straight line (the ends stand off by ``≈ b²/(2(r + R))`` at best):
#: no term.
LINE_WEIGHTS = {"box": 1.0, "cylinder": 1.0, "mesh": 0.1}
#: Starts of the search that lays hemicylinder axes along the surface (:func:`place_fingertips`):
#: from the placement without it only (a second, from the pre-shape, found nothing more on
#: the Allegro cylinder and 60 mm cube, and cost 1-6 s).
LINE_STARTS = 1
#: Hemicylinder axes whose ends stand off the surface by less than this [m] beyond their
#: middle (:func:`max_line_lift_off`) are laid already: no search to lay them (a tip is
#: pressed in by tens of µm at the least in the bundled problems).
LINE_LIFT_TOLERANCE = 1e-6
#: Default edge clearance of a contact, as a fraction of its tip's radius R: the patch's
#: half-width a at the solved force is not known at placement, and a = R/2 already means an
#: indentation δ = a²/R = R/4, deeper than a fingertip is pressed in the bundled problems
#: (trifinger-cube: a = 2.9 mm on R = 9.5 mm tips, i.e. 0.3 R).
EDGE_CLEARANCE_FACTOR = 0.5


def default_edge_clearance(tip: Any) -> float:
    """Default least distance [m] from a tip's contact to an edge of the object's face.

    ``EDGE_CLEARANCE_FACTOR · R`` (:data:`EDGE_CLEARANCE_FACTOR`); a hemicylinder's patch is
    ``2a × 2b`` with ``b = L/2`` (theory §4), so its clearance is at least ``L/2``, the
    patch half-size ``grasp.hands.edges.edge_warnings`` compares with.
    """
    c = EDGE_CLEARANCE_FACTOR * float(tip.radius)
    if tip.shape == "hemicylinder" and tip.length is not None:
        c = max(c, 0.5 * float(tip.length))
    return c


def default_base_pose(
    hand: Hand | str, obj: GraspObject, clearance: float = PALM_CLEARANCE
) -> pin.SE3:
    """A hand base pose (base → world) that puts ``obj`` in front of the palm.

    The base keeps the world's orientation. With a finger no joint moves (a gripper's fixed
    jaw), the object touches that finger's tip, towards the ``hold_point`` (or the tip's
    pole). Otherwise the object's centre goes to the hand's
    ``hold_point`` if it has one (gripper, planar hand); otherwise to
    ``palm_point + (h + clearance) palm_normal`` with ``h`` the object's extent along
    ``−palm_normal`` (its support distance), so it sits ``clearance`` [m] from the palm.
    """
    h = load_hand(hand) if isinstance(hand, str) else hand
    d = h.description
    fixed = [f for f in d.fingers if not d.finger_joints.get(f)]
    if fixed:
        # a finger no joint moves (a gripper's fixed jaw): the object rests on its tip, on
        # the side of the hold point (or of the tip's pole)
        h.forward(h.preshape)
        tip = h.tip(fixed[0])
        pose = h.data.oMf[tip.frame_id]
        centre = pose.act(tip.offset)
        u = pose.rotation @ tip.pole
        if d.hold_point is not None and np.linalg.norm(np.array(d.hold_point) - centre) > 1e-9:
            u = np.array(d.hold_point, dtype=float) - centre
        u = u / np.linalg.norm(u)
        centre_base = centre + (tip.radius + obj.support_distance(-u)) * u
    elif d.hold_point is not None:
        centre_base = np.array(d.hold_point, dtype=float)
    else:
        n = np.array(d.palm_normal, dtype=float)
        n /= np.linalg.norm(n)
        extent = obj.support_distance(-n)
        centre_base = np.array(d.palm_point) + (extent + clearance) * n
    return pin.SE3(np.eye(3), obj.origin_world - centre_base)


def _link_points(hand: Hand, fingers: Iterable[str]) -> list[tuple[int, int]]:
    """(joint_id, joint_id_child) pairs whose origins and midpoints must clear the object."""
    model = hand.model
    pairs = []
    for f in fingers:
        names = hand.description.finger_joints[f]
        ids = [model.getJointId(n) for n in names]
        for a, b in zip(ids[1:], ids[2:], strict=False):
            pairs.append((a, b))
        if len(ids) >= 2:
            pairs.append((ids[-1], -1))
    return pairs


def _targets(
    hand: Hand,
    obj: GraspObject,
    fingers: tuple[str, ...],
    T: pin.SE3,
    q0,
    clearances: FloatArray | None = None,
) -> FloatArray:
    hand.forward(q0)
    o = obj.origin_world
    tips = {f: hand.tip_centre_world(f, T) for f in fingers}
    opp = hand.description.opposing
    dirs: dict[str, FloatArray] = {}
    others = [f for f in fingers if f != opp]
    if opp in fingers and others:
        mean = np.mean([tips[f] for f in others], axis=0)
        u = tips[opp] - mean
        u /= np.linalg.norm(u)
        dirs[opp] = u
        if len(others) > 1:
            row = tips[others[0]] - tips[others[-1]]
            row -= (row @ u) * u
            s = row / max(np.linalg.norm(row), 1e-12)
            spread = np.linspace(0.5, -0.5, len(others))
        else:
            s, spread = np.zeros(3), np.zeros(1)
        for f, sk in zip(others, spread, strict=True):
            d = -u + sk * s
            dirs[f] = d / np.linalg.norm(d)
    else:
        for f in fingers:
            d = tips[f] - o
            n = np.linalg.norm(d)
            dirs[f] = d / n if n > 0 else np.array([0.0, 0.0, 1.0])
    out = []
    for i, f in enumerate(fingers):
        p = obj.surface_point(dirs[f])
        if clearances is not None:  # moved into its face, clearances[i] from the edges
            p = inset_from_edges(obj, p, float(clearances[i]))
        n_out = obj.normal_at(p)
        out.append(p + hand.tip(f).radius * n_out)
    return np.array(out)


class _Problem:
    """Residuals and their exact Jacobians for the two solves (cached per q)."""

    def __init__(
        self,
        hand: Hand,
        obj: GraspObject,
        fingers,
        T: pin.SE3,
        q0,
        targets,
        clearances: FloatArray | None = None,
        lines: bool = False,
    ):
        self.hand, self.obj, self.fingers, self.T = hand, obj, fingers, T
        #: Each contact's least distance to an edge [m] (a hinge in both solves), or None.
        self.clearances = clearances
        # The solves' unknowns x: q = A x + b with the couplings (URDF <mimic>), else x = q.
        desc = hand.description
        self.A, self.b = desc.coupling() if desc.mimic else (None, None)
        self.actuated = [desc.joint_names.index(j) for j in desc.actuated_joints]
        self.q0 = q0
        self.targets = targets
        # Pad direction wanted at each target: the inward normal there.
        self.pad_targets = np.array([-obj.normal_at(t) for t in targets])
        self.pairs = _link_points(hand, hand.fingers)
        #: Weight of the hemicylinder axis-end terms (:data:`LINE_WEIGHTS` of the object's
        #: shape with ``lines``, else 0: no such rows).
        self.line_weight = float(LINE_WEIGHTS.get(obj.shape, 0.0)) if lines else 0.0
        self.collision = CollisionChecker(hand, obj, T, fingers)
        self.self_collision = SelfCollisionChecker(hand)
        self._key: bytes | None = None
        self._parts: dict[str, FloatArray] = {}

    def _point_jacobian(self, J_base: FloatArray, origin_base, point_base) -> FloatArray:
        J = J_base[:3] - skew(point_base - origin_base) @ J_base[3:]
        return self.T.rotation @ J

    def parts(self, q: FloatArray) -> dict[str, FloatArray]:
        key = np.asarray(q, dtype=float).tobytes()
        if key == self._key:
            return self._parts
        h, T, obj = self.hand, self.T, self.obj
        model, data = h.model, h.data
        h.forward(q)
        Rb = T.rotation
        gaps, dgaps, centres, dcentres, pads, dpads = [], [], [], [], [], []
        mids, dmids, axial, off_pad = [], [], [], []
        ends, dends = [], []
        edges, dedges = [], []
        for i, f in enumerate(self.fingers):
            tip = h.tip(f)
            pose = h.tip_pose_world(f, T)
            tc = tip_contact(tip, pose, obj)
            frame, gap, c_star = tc.frame_world, tc.gap, tc.centre_world
            J = np.reshape(
                pin.getFrameJacobian(model, data, tip.frame_id, pin.LOCAL_WORLD_ALIGNED), (6, h.nq)
            )
            o_b = data.oMf[tip.frame_id].translation
            centre = pose.act(tip.offset)
            Jc = self._point_jacobian(J, o_b, T.actInv(centre))
            Jstar = self._point_jacobian(J, o_b, T.actInv(c_star))
            gaps.append(gap)
            off_pad.append(not tc.on_pad)
            dgaps.append(-frame[:, 2] @ Jstar)
            centres.append(centre)
            dcentres.append(Jc)
            if self.clearances is not None:
                # hinge max(0, c − e) on the contact's edge distance e; on a face the contact
                # point moves along it as the tip centre does, so de/dq = ∇e · Jc
                e, de = edge_distance_gradient(obj, tc.point_world)
                short = float(self.clearances[i]) - e if np.isfinite(e) else 0.0
                edges.append(max(short, 0.0))
                dedges.append(-(de @ Jc) if short > 0.0 else np.zeros(h.nq))
            if tip.shape == "hemicylinder":
                # Centre the contact on the tip (s = 0) with a term smooth in q (s is not: it
                # jumps along a line contact): the middle of the axis at distance R. With the
                # gap at 0 the middle is then a nearest axis point.
                mids.append(float(obj.signed_distance(centre)) - tip.radius)
                dmids.append(obj.normal_at(centre) @ Jc)
                axial.append(abs(float(tc.axial_offset)))
                if self.line_weight > 0.0:
                    # Lay the axis along the surface: both ends c ± b u, b = L/2, at distance
                    # R too (a line contact, theory §4: the 2a × 2b patch and its tipping
                    # moments need the whole length pressed; grasp.hands.edges.line_lift_off
                    # measures the same ends), d(c ± b u) − R with gradient n(end) · J_end.
                    u = pose.rotation @ tip.axis
                    for end in (centre + 0.5 * tip.length * u, centre - 0.5 * tip.length * u):
                        Je = self._point_jacobian(J, o_b, T.actInv(end))
                        ends.append(float(obj.signed_distance(end)) - tip.radius)
                        dends.append(obj.normal_at(end) @ Je)
            pole_w = pose.rotation @ tip.pole
            pads.append(pole_w)
            dpads.append(-skew(pole_w) @ (Rb @ J[3:]))
        pts, dpts = [], []
        for a, b in self.pairs:
            pa = data.oMi[a].translation
            Ja = np.reshape(
                pin.getJointJacobian(model, data, a, pin.LOCAL_WORLD_ALIGNED), (6, h.nq)
            )
            pts.append(T.act(pa))
            dpts.append(Rb @ Ja[:3])
            if b >= 0:
                pb = data.oMi[b].translation
                mid = 0.5 * (pa + pb)
                pts.append(T.act(mid))
                dpts.append(self._point_jacobian(Ja, pa, mid))
        if pts:
            P = np.array(pts)
            sd = np.atleast_1d(obj.signed_distance(P))
            n_out = np.atleast_2d(obj.normal_at(P))
            active = sd < LINK_CLEARANCE
            clear = np.where(active, LINK_CLEARANCE - sd, 0.0)
            dclear = np.array(
                [
                    -(n @ Jp) if act else np.zeros(h.nq)
                    for n, Jp, act in zip(n_out, dpts, active, strict=True)
                ]
            )
        else:
            clear, dclear = np.zeros(0), np.zeros((0, h.nq))
        # Tips must not overlap: |c_i - c_j| >= R_i + R_j + TIP_CLEARANCE.
        seps, dseps = [], []
        radii = [h.tip(f).radius for f in self.fingers]
        for i in range(len(self.fingers)):
            for j in range(i + 1, len(self.fingers)):
                d = centres[i] - centres[j]
                dist = float(np.linalg.norm(d))
                need = radii[i] + radii[j] + TIP_CLEARANCE
                if dist < need:
                    u = d / max(dist, 1e-12)
                    seps.append(need - dist)
                    dseps.append(-(u @ (dcentres[i] - dcentres[j])))
                else:
                    seps.append(0.0)
                    dseps.append(np.zeros(h.nq))
        # Link collision geometry (and the other fingers' tips) out of the object.
        dist, ddist = self.collision.distances_and_jacobian()
        # The hand's own pieces apart: link-link, finger-palm, tip-link (base frame).
        sdist, dsdist = self.self_collision.distances_and_jacobian()
        dist = np.concatenate([dist, sdist])
        ddist = np.vstack([ddist.reshape(-1, h.nq), dsdist.reshape(-1, h.nq)])
        self._key = key
        self._parts = {
            "dist": dist,
            "ddist": ddist,
            "sep": np.array(seps),
            "dsep": np.array(dseps).reshape(-1, h.nq),
            "gap": np.array(gaps),
            "dgap": np.array(dgaps),
            "mid": np.array(mids),
            "dmid": np.array(dmids).reshape(-1, h.nq),
            "axial": np.array(axial),
            "end": np.array(ends),
            "dend": np.array(dends).reshape(-1, h.nq),
            "off_pad": np.array(off_pad, dtype=bool),
            "centre": np.array(centres),
            "dcentre": np.vstack(dcentres),
            "pad": np.array(pads),
            "dpad": np.vstack(dpads),
            "clear": clear,
            "dclear": dclear.reshape(-1, h.nq),
            "edge": np.array(edges),
            "dedge": np.array(dedges).reshape(-1, h.nq),
        }
        return self._parts

    @staticmethod
    def _collision(p: dict[str, FloatArray], margin: float) -> tuple[FloatArray, FloatArray]:
        """Hinge ``max(0, margin − d)`` on each link's signed distance, and its Jacobian."""
        hit = p["dist"] < margin
        return np.where(hit, margin - p["dist"], 0.0), np.where(hit[:, None], -p["ddist"], 0.0)

    # Solve 1: reach the preferred places, gap to zero, pads facing, links clear, near q0.
    _W1 = {"gap": 1e3, "axial": 1e3, "centre": 30.0, "pad": 0.3, "clear": 1e3, "reg": 0.05}
    #: Solve 1 keeps links farther out than solve 2 does, to start it in the clear.
    _MARGIN1 = 3.0 * COLLISION_MARGIN

    #: Whether solve 1 keeps links out of the object; off for the free reach of the targets
    #: (:func:`_free_reach`).
    avoid_links = True

    def _coll_1(self, p: dict[str, FloatArray]) -> tuple[FloatArray, FloatArray]:
        coll, dcoll = self._collision(p, self._MARGIN1)
        if not self.avoid_links:
            return np.zeros_like(coll), np.zeros_like(dcoll)
        return coll, dcoll

    def q_of(self, x: FloatArray) -> FloatArray:
        """The joint values of the solves' unknowns ``x`` (the actuated joints if coupled)."""
        return x if self.A is None else self.A @ x + self.b

    def x_of(self, q: FloatArray) -> FloatArray:
        """The unknowns of joint values ``q``."""
        return q if self.A is None else q[self.actuated]

    def _chain(self, jac: FloatArray) -> FloatArray:
        return jac if self.A is None else jac @ self.A

    def x_bounds(self, lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Bounds on the unknowns: the actuated joints' limits and those their mimics allow."""
        if self.A is None:
            return lo, hi
        xlo, xhi = lo[self.actuated].copy(), hi[self.actuated].copy()
        for i in range(len(lo)):
            for k in np.flatnonzero(self.A[i]):
                m = self.A[i, k]
                if i == self.actuated[k] or m == 0.0:
                    continue
                a, c = sorted(((lo[i] - self.b[i]) / m, (hi[i] - self.b[i]) / m))
                if max(xlo[k], a) <= min(xhi[k], c):
                    xlo[k], xhi[k] = max(xlo[k], a), min(xhi[k], c)
        return xlo, xhi

    def residual_1(self, x: FloatArray) -> FloatArray:
        q = self.q_of(x)
        p, w = self.parts(q), self._W1
        coll, _ = self._coll_1(p)
        return np.concatenate(
            [
                w["gap"] * p["gap"],
                w["axial"] * p["mid"],
                w["axial"] * self.line_weight * p["end"],
                w["centre"] * (p["centre"] - self.targets).ravel(),
                w["pad"] * (p["pad"] - self.pad_targets).ravel(),
                w["clear"] * p["clear"],
                w["clear"] * p["sep"],
                w["clear"] * coll,
                w["clear"] * p["edge"],
                w["reg"] * (q - self.q0),
            ]
        )

    def jacobian_1(self, x: FloatArray) -> FloatArray:
        q = self.q_of(x)
        p, w = self.parts(q), self._W1
        _, dcoll = self._coll_1(p)
        return self._chain(
            np.vstack(
                [
                    w["gap"] * p["dgap"],
                    w["axial"] * p["dmid"],
                    w["axial"] * self.line_weight * p["dend"],
                    w["centre"] * p["dcentre"],
                    w["pad"] * p["dpad"],
                    w["clear"] * p["dclear"],
                    w["clear"] * p["dsep"],
                    w["clear"] * dcoll,
                    w["clear"] * p["dedge"],
                    w["reg"] * np.eye(len(q)),
                ]
            )
        )

    # Solve 2: every gap to zero, links clear, close to solve 1's answer.
    #: The hemicylinder centring ("axial") is weaker than the gaps: where the two conflict
    #: the tips still touch, and the error names the contacts' axial offsets.
    _W2 = {"gap": 1e5, "axial": 1e4, "clear": 1e4, "reg": 0.1, "pad": 0.05}

    def residual_2(self, x: FloatArray, x_ref: FloatArray) -> FloatArray:
        q, q_ref = self.q_of(x), self.q_of(x_ref)
        p, w = self.parts(q), self._W2
        coll, _ = self._collision(p, COLLISION_MARGIN)
        return np.concatenate(
            [
                w["gap"] * p["gap"],
                w["axial"] * p["mid"],
                w["axial"] * self.line_weight * p["end"],
                w["clear"] * p["clear"],
                w["clear"] * p["sep"],
                w["clear"] * coll,
                w["clear"] * p["edge"],
                w["reg"] * (q - q_ref),
                w["pad"] * (p["pad"] - self.pad_targets).ravel(),
            ]
        )

    def jacobian_2(self, x: FloatArray, x_ref: FloatArray) -> FloatArray:
        q = self.q_of(x)
        p, w = self.parts(q), self._W2
        _, dcoll = self._collision(p, COLLISION_MARGIN)
        return self._chain(
            np.vstack(
                [
                    w["gap"] * p["dgap"],
                    w["axial"] * p["dmid"],
                    w["axial"] * self.line_weight * p["dend"],
                    w["clear"] * p["dclear"],
                    w["clear"] * p["dsep"],
                    w["clear"] * dcoll,
                    w["clear"] * p["dedge"],
                    w["reg"] * np.eye(len(q)),
                    w["pad"] * p["dpad"],
                ]
            )
        )


#: Solve 2 runs in chunks of this many evaluations, at most :data:`_CHUNKS_2` of them, while
#: the answer is not accepted but its gaps are within 10 tol (the link-clearance hinges can
#: slow its convergence).
_NFEV_2 = 100
_CHUNKS_2 = 3


def _solve(
    problem: _Problem,
    q_start: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    verdict: Callable[[FloatArray], tuple[bool, bool]],
) -> FloatArray:
    """Solves 1 and 2 from ``q_start``; ``verdict(q)`` is (accepted, worth going on).

    The unknowns are the actuated joints when the hand couples joints
    (:meth:`_Problem.q_of`); ``lo``, ``hi`` bound them.
    """
    x0 = np.clip(problem.x_of(q_start), lo, hi)
    r1 = least_squares(
        problem.residual_1, x0, jac=problem.jacobian_1, bounds=(lo, hi), max_nfev=100
    )
    x1 = x = r1.x
    for _ in range(_CHUNKS_2):
        r2 = least_squares(
            problem.residual_2,
            x,
            jac=problem.jacobian_2,
            args=(x1,),
            bounds=(lo, hi),
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=_NFEV_2,
        )
        x = np.clip(r2.x, lo, hi)
        ok, promising = verdict(problem.q_of(x))
        if ok or not promising or r2.status != 0:  # r2.status != 0: converged
            break
    return problem.q_of(x)


def _free_reach(problem: _Problem, q_start: FloatArray, lo: FloatArray, hi: FloatArray):
    """Solve 1 without the link-collision hinge: the tips go to their preferred places.

    Solve 1's hinge keeps a link 3 mm out of the object on the way to the targets too, and a
    link that meets an edge on that way can trap its finger there (the Allegro index on a
    55 mm cube ends on the side face, with its distal link in the edge, although its target
    on the top face is 3.8 mm clear). Started from this answer, solve 1 with the hinge only
    corrects links that are in the object at the targets.
    """
    problem.avoid_links = False
    try:
        r = least_squares(
            problem.residual_1,
            np.clip(problem.x_of(q_start), lo, hi),
            jac=problem.jacobian_1,
            bounds=(lo, hi),
            max_nfev=300,
        )
    finally:
        problem.avoid_links = True
        problem._key = None
    return problem.q_of(r.x)


def _errors(parts: dict[str, FloatArray]) -> tuple[float, float, float, float]:
    """Largest |gap|, tip-tip interpenetration, link penetration and hemicylinder |s| [m]."""
    gap_err = float(np.max(np.abs(parts["gap"])))
    overlap = float(parts["sep"].max()) - TIP_CLEARANCE if parts["sep"].size else -1.0
    depth = -float(parts["dist"].min()) if parts["dist"].size else -np.inf
    axial = float(parts["axial"].max()) if parts["axial"].size else 0.0
    return gap_err, overlap, depth, axial


def _colliding(problem: _Problem, dist: FloatArray, tol: float) -> str:
    """The links deeper than ``tol`` in the object, deepest first, with depths."""
    worst: dict[str, float] = {}
    names = list(problem.collision.links) + [
        f"{a} and {b} (with each other)" for a, b in problem.self_collision.names
    ]
    for link, d in zip(names, dist, strict=True):
        worst[link] = min(worst.get(link, np.inf), float(d))
    hits = sorted((d, link) for link, d in worst.items() if d < -tol)
    return ", ".join(f"{link} by {-d * 1e3:.2f} mm" for d, link in hits)


def _axial_listing(hand: Hand, fingers: tuple[str, ...], parts: dict[str, FloatArray]) -> str:
    """``finger |s| = … mm (L/2 = … mm)`` for each hemicylinder finger."""
    cyl = [f for f in fingers if hand.tip(f).shape == "hemicylinder"]
    return ", ".join(
        f"{f} |s| = {s * 1e3:.2f} mm (L/2 = {0.5 * float(hand.tip(f).length) * 1e3:g} mm)"
        for f, s in zip(cyl, parts["axial"], strict=True)
    )


#: Placement reports its progress on stderr once it has taken this long [s].
PROGRESS_AFTER = 2.0


class _Progress:
    """Progress of a slow placement on stderr.

    Nothing for the first :data:`PROGRESS_AFTER` seconds; then, on a terminal, one line
    updated in place at each start; otherwise a single line (and one when done), so that
    logs are not flooded.
    """

    def __init__(self, what: str) -> None:
        import time

        self.what, self._clock = what, time.perf_counter
        self.t0 = self._clock()
        self.shown = False
        self.tty = bool(getattr(sys.stderr, "isatty", lambda: False)())

    def update(self, attempt: int, total: int, best: float) -> None:
        elapsed = self._clock() - self.t0
        if elapsed < PROGRESS_AFTER or (self.shown and not self.tty):
            return
        if self.tty:
            best_mm = f", best error {best * 1e3:.2f} mm" if np.isfinite(best) else ""
            line = f"\r{self.what}: start {attempt + 1} of {total}, {elapsed:.0f} s{best_mm}\033[K"
        else:
            line = f"{self.what}: slow, {elapsed:.0f} s so far; trying up to {total} starts\n"
        sys.stderr.write(line)
        sys.stderr.flush()
        self.shown = True

    def done(self, attempt: int, failed: bool = False) -> None:
        if not self.shown:
            return
        how = "no start succeeded" if failed else f"placed at start {attempt + 1}"
        line = f"{self.what}: {how} in {self._clock() - self.t0:.1f} s"
        sys.stderr.write(("\r" + line + "\033[K\n") if self.tty else line + "\n")
        sys.stderr.flush()


def _jointless(hand: Hand, fingers: tuple[str, ...]) -> tuple[str, ...]:
    """The ``fingers`` no joint moves (a gripper's fixed jaw); raises unless placeable.

    One such finger is placed by the base pose (:func:`default_base_pose` rests the object
    on its tip); with no finger that a joint moves, or two fixed ones, nothing can close
    on the object.
    """
    d = hand.description
    fixed = tuple(f for f in fingers if not d.finger_joints.get(f))
    where = ", ".join(f"{f} (tip frame {hand.tip(f).frame})" for f in fixed)
    if fixed and len(fixed) == len(fingers):
        raise ValidationError(
            "fingers",
            list(fingers),
            "at least one finger that a joint moves",
            detail=f"no joint moves {where}: their tip frames hang from the base of hand "
            f"{hand.name!r}",
        )
    if len(fixed) > 1:
        raise ValidationError(
            "fingers",
            list(fingers),
            "at most one finger without joints (a gripper's fixed jaw, placed by the base pose)",
            detail=f"no joint moves {where}",
        )
    return fixed


@one_blas_thread()
def place_fingertips(
    hand: Hand | str,
    obj: GraspObject,
    fingers: Iterable[str] | str,
    base_pose: Any = None,
    q0: ArrayLike | None = None,
    *,
    tol: float = GAP_TOLERANCE,
    penetration_tol: float = PENETRATION_TOLERANCE,
    axial_tol: float = AXIAL_TOLERANCE,
    restarts: int = 16,
    seed: int = 0,
    avoid_edges: bool = True,
    edge_clearance: float | None = None,
    lay_axes: bool = True,
) -> FloatArray:
    """A configuration ``q`` (within joint limits) putting each chosen tip on ``obj``.

    Args:
        hand: A :class:`Hand` or registry name (default tips).
        obj: The object, posed in the world.
        fingers: Finger names to put on the surface; the others stay near ``q0``.
        base_pose: Hand base → world; None uses :func:`default_base_pose` (object in front
            of the palm). Pass the same pose to :func:`contact_kinematics`.
        q0: Pre-shape to start from (default: the hand's pre-shape).
        tol: Largest accepted |gap| [m] (default 0.1 mm).
        penetration_tol: Deepest accepted penetration of a link (or of a non-contacting
            finger's tip) into the object [m] (default 1 mm), from the hand's collision
            geometry (:func:`grasp.hands.collision.link_clearances`).
        axial_tol: Largest accepted |s| of a hemicylinder contact [m] (default 1 mm), its
            distance along the tip axis from the tip centre
            (:attr:`grasp.hands.kinematics.Contact.axial_offset`): the patch 2a × 2b,
            b = L/2, is centred on the contact, so it fits the fingertip only at s = 0.
        restarts: Perturbed starts tried after the first two fail (the pre-shape, then the
            tips' collision-free reach of their preferred places, :func:`_free_reach`); 16 by
            default: a 50-70 mm cube under thumb + 3 fingers can need a dozen before no link
            enters it.
        seed: Seed of the perturbations.
        avoid_edges: On a box, a cylinder or a mesh, where the placement puts a contact
            nearer than ``edge_clearance`` to an edge of its face (a cylinder's cap rim, a
            mesh's crease), look for
            one with every contact at least that far from the edges, since the flat-face
            patch, torsion and tipping limits hold only there (``grasp.hands.edges``):
            the solves with a hinge on each contact's edge distance and the targets moved
            into their faces, from the first placement, then from the pre-shape
            (:data:`EDGE_STARTS`). Where neither succeeds, the first placement stands
            (the solution then warns of each contact whose patch crosses an edge).
            False: the first placement only.
        edge_clearance: That least distance [m]; None: per tip,
            :func:`default_edge_clearance` (``R/2``, at least ``L/2`` for a hemicylinder),
            since the patch's size at the solved force is not known yet.
        lay_axes: With hemicylinder tips on a box, a cylinder or a mesh, lay each tip's
            axis along the surface: the solves again from the placement with both ends of
            the axis at the tip radius from the object (:data:`LINE_WEIGHTS`,
            :data:`LINE_STARTS`), kept where accepted and its axes' ends stand nearer the
            surface (:func:`max_line_lift_off`); the line patch and its tipping
            moments need the tip pressed along its length
            (``grasp.hands.edges.line_contact_warnings``). The base pose stays: where the
            fingers cannot turn their tips along the surface, the placement keeps what it
            had. False: the axes as the placement leaves them.

    Returns:
        ``q`` [rad or m], Pinocchio order.

    Raises:
        KinematicsError: no start reaches |gap| ≤ tol for every chosen finger (e.g. the
            object is out of reach; the message lists the gaps), or every start that does
            leaves a link in the object (the message names the links and depths) or a
            hemicylinder contact farther than ``axial_tol`` from the middle of its tip
            (the message lists each hemicylinder's s and L/2); a finger with no joints
            off the object says that only the base pose moves it.
        ValidationError: no chosen finger has a joint, or two have none.
    """
    h = load_hand(hand) if isinstance(hand, str) else hand
    names = _fingers(h, fingers)
    _check_tolerances(tol, penetration_tol, axial_tol, edge_clearance)
    fixed = _jointless(h, names)
    T = default_base_pose(h, obj) if base_pose is None else as_pose(base_pose)
    start = h.preshape if q0 is None else h.couple(np.clip(h.check_q(q0), h.lower, h.upper))
    clearances = _clearances(h, obj, names, avoid_edges, edge_clearance)
    total = [restarts + 2]  # the starts shown; the edge search, when it runs, adds its own
    progress = _Progress(f"placing the fingertips of {', '.join(names)} of hand {h.name!r}")
    last = [0]  # the last start tried, counted over both searches

    def search(
        clear: FloatArray | None,
        starts: int,
        done: int,
        first: FloatArray | None = None,
        lines: bool = False,
    ):
        """(accepted q or None, the problem, its best q): ``starts`` starts of the solves.

        The starts: ``first`` if given, the pre-shape, the free reach, then perturbations.
        """
        targets = _targets(h, obj, names, T, start, clear)
        problem = _Problem(h, obj, names, T, start, targets, clear, lines)
        lo, hi = problem.x_bounds(h.lower, h.upper)

        def verdict(q: FloatArray) -> tuple[bool, bool]:
            parts = problem.parts(q)
            gap_err, overlap, depth, axial = _errors(parts)
            ok = gap_err <= tol and overlap <= 0.0 and depth <= penetration_tol
            ok = ok and axial <= axial_tol and not parts["off_pad"].any()
            ok = ok and not (parts["edge"] > tol).any()
            return ok, gap_err <= 10.0 * tol

        rng = np.random.default_rng(seed)
        best_q, best_score = start, np.inf
        for attempt in range(starts):
            progress.update(done + attempt, total[0], best_score)
            last[0] = done + attempt
            k = attempt - (first is not None)
            if k < 0:
                q_try = first
            elif k == 0:
                q_try = start
            elif k == 1:
                q_try = _free_reach(problem, start, lo, hi)
            else:
                x = problem.x_of(start)
                q_try = problem.q_of(x + rng.normal(scale=0.25, size=x.size) * (hi - lo))
            q = _solve(problem, q_try, lo, hi, verdict)
            if verdict(q)[0]:
                return q, problem, q
            score = _score(problem.parts(q), penetration_tol, axial_tol)
            if score < best_score:
                best_q, best_score = q, score
        return None, problem, best_q

    # The placement that does not look at edges; where a contact of it is nearer an edge
    # than its clearance, the search that keeps every contact that far from the edges (from
    # that placement, then the pre-shape), else the first answer (the solution then warns of
    # each contact whose patch crosses an edge, grasp.hands.edges).
    q, problem, best_q = search(None, restarts + 2, 0)
    clear_ok = None  # the clearances the accepted placement keeps, if any
    if q is not None and clearances is not None:
        edgy = _Problem(h, obj, names, T, start, problem.targets, clearances)
        clear_ok = clearances
        if (edgy.parts(q)["edge"] > tol).any():
            total[0] += EDGE_STARTS
            q_edge, _, _ = search(clearances, EDGE_STARTS, restarts + 2, q)
            q, clear_ok = (q, None) if q_edge is None else (q_edge, clearances)
    if q is not None and lay_axes:  # hemicylinder axes along the surface, where they can be
        q = _lay_axes(h, obj, names, T, q, clear_ok, search, total)
    if q is not None:
        progress.done(last[0])
        return q
    progress.done(total[0] - 1, failed=True)
    raise _failure(h, obj, names, fixed, T, problem, best_q, tol, penetration_tol, axial_tol)


def _check_tolerances(
    tol: float, penetration_tol: float, axial_tol: float, edge_clearance: float | None
) -> None:
    """Raises :class:`ValidationError` for a tolerance :func:`place_fingertips` cannot use."""
    if not (np.isfinite(tol) and tol > 0):
        raise ValidationError("tol", tol, "a number > 0 m")
    if not (penetration_tol >= 0):
        raise ValidationError("penetration_tol", penetration_tol, "a number >= 0 m")
    if not (np.isfinite(axial_tol) and axial_tol > 0):
        raise ValidationError("axial_tol", axial_tol, "a number > 0 m")
    if edge_clearance is not None and not (np.isfinite(edge_clearance) and edge_clearance >= 0):
        raise ValidationError("edge_clearance", edge_clearance, "a number >= 0 m, or None")


def _clearances(
    h: Hand, obj: GraspObject, names: tuple[str, ...], avoid_edges: bool, edge: float | None
) -> FloatArray | None:
    """Each contact's least edge distance [m] on an object with edges, else None."""
    if not (avoid_edges and obj.shape in ("box", "cylinder", "mesh")):
        return None
    if edge is None:
        return np.array([default_edge_clearance(h.tip(f)) for f in names])
    return np.full(len(names), float(edge))


def _score(parts: dict[str, FloatArray], penetration_tol: float, axial_tol: float) -> float:
    """How far [m] a start that was not accepted is from acceptance (the best one is kept)."""
    gap_err, overlap, depth, axial = _errors(parts)
    return (
        gap_err
        + max(overlap, 0.0)
        + max(depth - penetration_tol, 0.0)
        + max(axial - axial_tol, 0.0)
        + 1e-3 * float(parts["off_pad"].sum())
    )


def _lay_axes(
    h: Hand,
    obj: GraspObject,
    names: tuple[str, ...],
    T: pin.SE3,
    q: FloatArray,
    clear: FloatArray | None,
    search: Callable[..., tuple[FloatArray | None, _Problem, FloatArray]],
    total: list[int],
) -> FloatArray:
    """Step 5 of :func:`place_fingertips`: the placement ``q`` with hemicylinder axes laid.

    With hemicylinder tips on a box, a cylinder or a mesh whose axes' ends stand off
    (:data:`LINE_LIFT_TOLERANCE`): the solves again with the axis-end terms, from ``q``,
    keeping the edge clearances ``clear`` that ``q`` keeps (``search``, ``lines=True``);
    their answer if accepted and its ends are nearer the surface, else ``q``.
    """
    hemis = [f for f in names if h.tip(f).shape == "hemicylinder" and h.tip(f).length]
    if not hemis or LINE_WEIGHTS.get(obj.shape, 0.0) <= 0.0:
        return q
    lift = max_line_lift_off(h, obj, hemis, T, q)
    if lift <= LINE_LIFT_TOLERANCE:
        return q
    done = total[0]
    total[0] += LINE_STARTS
    q_line, _, _ = search(clear, LINE_STARTS, done, q, lines=True)
    if q_line is not None and max_line_lift_off(h, obj, hemis, T, q_line) < lift:
        return q_line
    return q


def max_line_lift_off(
    hand: Hand, obj: GraspObject, fingers: Iterable[str], base_pose: Any, q: ArrayLike
) -> float:
    """The largest :func:`grasp.hands.edges.line_lift_off` [m] of the hemicylinder tips.

    Over the ``fingers`` with a hemicylinder tip, at ``q`` under ``base_pose`` (0 if none):
    how far the ends of each tip's axis (``c ± (L/2) u``) stand farther off ``obj`` than
    its middle.
    """
    T = as_pose(base_pose)
    hand.forward(np.asarray(q, dtype=float))
    worst = 0.0
    for f in fingers:
        tip = hand.tip(f)
        if tip.shape != "hemicylinder" or not tip.length:
            continue
        pose = hand.tip_pose_world(f, T)
        lift = line_lift_off(obj, pose.act(tip.offset), pose.rotation @ tip.axis, 0.5 * tip.length)
        worst = max(worst, lift)
    return worst


def _failure(
    h: Hand,
    obj: GraspObject,
    names: tuple[str, ...],
    fixed: tuple[str, ...],
    T: pin.SE3,
    problem: _Problem,
    best_q: FloatArray,
    tol: float,
    penetration_tol: float,
    axial_tol: float,
) -> KinematicsError:
    """The error of a placement no start reached: what the best start missed, and by how much."""
    parts = problem.parts(best_q)
    listed = ", ".join(f"{f}: {g * 1e3:+.2f} mm" for f, g in zip(names, parts["gap"], strict=True))
    gap_err, overlap, depth, axial = _errors(parts)
    if overlap > 0.0:
        listed += f"; two tips overlap by {overlap * 1e3:.2f} mm"
    off = [f for f, o in zip(names, parts["off_pad"], strict=True) if o]
    if off:
        listed += f"; off the pad: {', '.join(off)}"
    reached = gap_err <= tol and overlap <= 0.0
    if reached and depth <= penetration_tol and axial > axial_tol:
        return KinematicsError(
            f"the fingertips of {', '.join(names)} of hand {h.name!r} reach the {obj.shape}, "
            f"but a hemicylinder contact is more than {axial_tol * 1e3:g} mm along its axis "
            f"from the tip centre, so the patch 2a x 2b with b = L/2 would not fit on the "
            f"fingertip ({_axial_listing(h, names, parts)}); try another base_pose or q0"
        )
    if reached and depth <= penetration_tol:
        return KinematicsError(
            f"the fingertips of {', '.join(names)} of hand {h.name!r} reach the {obj.shape}, "
            f"but not with the pad: {', '.join(off)} touch it behind the tip's pole or past "
            f"a hemicylinder's end; try another base_pose or q0"
        )
    if reached:
        return KinematicsError(
            f"the fingertips of {', '.join(names)} of hand {h.name!r} reach the {obj.shape}, "
            f"but links enter it (or each other) by more than {penetration_tol * 1e3:g} mm: "
            f"{_colliding(problem, parts['dist'], penetration_tol)} (best gaps: {listed}); "
            f"try another base_pose or q0"
        )
    if depth > penetration_tol:
        hits = _colliding(problem, parts["dist"], penetration_tol)
        listed += f"; links in the object or each other: {hits}"
    if axial > axial_tol:
        listed += f"; hemicylinder contacts along the axis: {_axial_listing(h, names, parts)}"
    stuck = [f for f, g in zip(names, parts["gap"], strict=True) if f in fixed and abs(g) > tol]
    if stuck:
        f = stuck[0]
        listed += (
            f"; finger {f} has no joints (its tip frame {h.tip(f).frame} is on the base): "
            f"only the base pose moves it; leave base_pose (the file's position) out and the "
            f"object rests on its tip"
        )
    return KinematicsError(
        f"cannot put the fingertips of {', '.join(names)} of hand {h.name!r} on the "
        f"{obj.shape} within {tol * 1e3:g} mm (best gaps: {listed}); the object may be out "
        f"of reach (object centre in the hand base frame: "
        f"{np.round(T.actInv(obj.origin_world), 4).tolist()} m)"
    )
