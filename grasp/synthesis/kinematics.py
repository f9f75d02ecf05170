"""One start's hand on the object: contacts, constraints and their derivatives in ``x``.

The search variable of a start is ``x = (p_b, θ_b, q)``: the hand base position [m, world],
a rotation increment of the base [rad, world axes, applied on the left: ``R_b ← exp(θ) R_b``]
and the joint configuration [rad or m]. The base pose itself is kept as ``(position, rpy)``
(the problem file's ``[hand] position, rpy``), so a grasp is written out exactly.

For a hemisphere tip (the only tip shape the synthesis takes) the contact is a function of
the tip centre ``c`` and the tip axis ``a`` alone (:func:`grasp.hands.kinematics.tip_contact`):
the point is the object's closest point to ``c``, the frame has ``z`` the inward normal
there and ``y`` the axis projected on the tangent plane. :func:`contact_geometry` is that map,
vectorised (it gives the same numbers as ``tip_contact``); its derivatives in ``(c, a)`` are
central differences of this smooth map (step :data:`FD_STEP`), and ``∂c/∂x``, ``∂a/∂x`` come
from Pinocchio's joint Jacobians:

- ``δc = δp_b + δθ × (c − p_b) + J_c δq`` (``J_c`` the linear Jacobian at the tip centre,
  world axes);
- ``δa = δθ × a + (J_ω δq) × a`` (``J_ω`` the distal link's angular Jacobian, world axes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from grasp.geometry import GraspObject, rpy_to_matrix
from grasp.hands.collision import SELF_BROAD_PHASE, CollisionChecker, SelfCollisionChecker
from grasp.hands.hand import Hand

FloatArray = NDArray[np.float64]

#: Central-difference step [m, and for the unit axis] of the contact map's derivatives.
FD_STEP = 1e-6
#: Clearances (link-object, self) under this [m] get Jacobian rows (others: zero rows,
#: unused: the search acts on clearances under 1 mm).
SELF_ROWS_BELOW = 5e-3
#: Link shapes whose bounding sphere is at least this far [m] from the object, and pairs of
#: the hand's pieces whose bounding spheres are this far apart, are not passed to coal; their
#: distance is that lower bound (at least every clearance threshold the search tests, 5 mm
#: at most: the search takes the same steps as with coal's distances).
FAR_BOUND = 5e-3


class SelfDistances:
    """The hand's own piece-pair distances of :class:`SelfCollisionChecker`, cheaper.

    The same pairs, broad phase and coal queries; the Jacobian rows (base frame, ``∂d/∂q``)
    only for pairs closer than :data:`SELF_ROWS_BELOW` (the only ones the search's
    direction and restoration use), with ``pin.skew`` products.
    """

    def __init__(self, hand: Hand) -> None:
        self.hand = hand
        self.checker = SelfCollisionChecker(hand)
        shapes = self.checker.shapes
        # each shape's bounding-sphere centre in its joint's frame
        self.local_centres = np.array(
            [s.placement.act(np.array(s.geometry.aabb_center)) for s in shapes]
        ).reshape(-1, 3)
        self.joint_of = np.array([s.joint_id for s in shapes], dtype=int)
        self.placement_R = np.array([s.placement.rotation for s in shapes]).reshape(-1, 3, 3)
        self.placement_t = np.array([s.placement.translation for s in shapes]).reshape(-1, 3)
        self.radii = np.array([float(s.geometry.aabb_radius) for s in shapes])
        self.first = np.array([i for i, _ in self.checker.pairs], dtype=int)
        self.second = np.array([j for _, j in self.checker.pairs], dtype=int)
        self.request = coal.DistanceRequest()
        self.request.enable_signed_distance = True
        # farthest a shape's point is from its joint's origin [m] (motion bounds)
        self.reach = np.linalg.norm(self.local_centres, axis=1) + self.radii

    def __call__(self, joint_poses=None, ref=None) -> tuple[FloatArray, FloatArray]:
        """Signed distances [m] (n_pairs,) and ``∂d/∂q`` rows (n_pairs, nq).

        ``joint_poses``: ``(R, t)`` of every joint (njoints, 3, 3), (njoints, 3), the
        hand's ``data.oMi`` as arrays, when the caller has them already. ``ref``: the
        distances and joint poses ``(d, R, t)`` of a nearby configuration: a pair whose
        distance there, less how far any point of its two shapes has moved since
        (:func:`_motion`), is at least :data:`FAR_BOUND` gets that lower bound without
        coal, as the pairs the bounding spheres put that far apart.
        """
        h = self.hand
        model, data = h.model, h.data
        shapes = self.checker.shapes
        nq = h.nq
        n = self.first.size
        rows = np.zeros((n, nq))
        if n == 0:
            return np.zeros(0), rows
        RJ, tJ = joint_poses if joint_poses is not None else _joint_poses(data)
        Rj, tj = RJ[self.joint_of], tJ[self.joint_of]
        C = np.einsum("sab,sb->sa", Rj, self.local_centres) + tj
        ds = (
            np.linalg.norm(C[self.first] - C[self.second], axis=1)
            - self.radii[self.first]
            - self.radii[self.second]
        )
        bound = min(SELF_BROAD_PHASE, FAR_BOUND)
        if ref is not None:
            d_ref, RJr, tJr = ref
            move = _motion(Rj, tj, RJr[self.joint_of], tJr[self.joint_of], self.reach)
            ds = np.maximum(ds, d_ref - move[self.first] - move[self.second])
        jac: dict[int, FloatArray] = {}

        def point_jacobian(joint: int, p: FloatArray) -> FloatArray:
            if joint == 0:
                return np.zeros((3, nq))
            if joint not in jac:
                jac[joint] = np.asarray(
                    pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
                )
            J = jac[joint]
            return J[:3] - pin.skew(p - tJ[joint]) @ J[3:]

        tfs: dict[int, Any] = {}  # each shape's coal transform, once per call

        def transform(i: int) -> Any:
            if i not in tfs:
                tfs[i] = coal.Transform3s(
                    Rj[i] @ self.placement_R[i], Rj[i] @ self.placement_t[i] + tj[i]
                )
            return tfs[i]

        for k in np.flatnonzero(ds < bound):
            i, j = int(self.first[k]), int(self.second[k])
            a, b = shapes[i], shapes[j]
            result = coal.DistanceResult()
            d = coal.distance(
                a.geometry, transform(i), b.geometry, transform(j), self.request, result
            )
            ds[k] = float(d)
            if d < SELF_ROWS_BELOW:
                nrm = np.array(result.normal)
                pa, pb = np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2())
                rows[k] = nrm @ (point_jacobian(b.joint_id, pb) - point_jacobian(a.joint_id, pa))
        return ds, rows


def _motion(R: FloatArray, t: FloatArray, R0: FloatArray, t0: FloatArray, reach: FloatArray):
    """Most any point of each shape moved [m] between two poses of its frame.

    Frames ``(R, t)`` (s, 3, 3), (s, 3) now and ``(R0, t0)`` before; each shape's points
    within ``reach`` [m] of its frame's origin: ``|Δp| ≤ ‖R − R0‖_F · reach + |t − t0|``.
    """
    dR = np.sqrt(np.einsum("sab,sab->s", R - R0, R - R0))
    return dR * reach + np.linalg.norm(t - t0, axis=1)


def _joint_poses(data) -> tuple[FloatArray, FloatArray]:
    """Every joint's placement ``data.oMi`` as arrays: rotations (njoints, 3, 3), origins."""
    H = np.array([M.homogeneous for M in data.oMi])  # one accessor per joint: half the time
    return np.ascontiguousarray(H[:, :3, :3]), np.ascontiguousarray(H[:, :3, 3])


def contact_geometry(
    obj: GraspObject, centres: FloatArray, axes: FloatArray, normals: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Contact points (..., 3), frames (..., 3, 3) and outward normals of hemisphere tips.

    As :func:`grasp.hands.kinematics.tip_contact`: the point closest to the centre, ``z`` the
    inward normal, ``y`` the tip axis projected on the tangent plane, ``x = y × z``.
    ``normals``: ``obj.normal_at(centres)`` when the caller has it already.
    """
    p = obj.closest_point(centres)
    n_out = obj.normal_at(centres) if normals is None else normals
    z = -n_out
    y = axes - np.sum(axes * z, axis=-1, keepdims=True) * z
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    x = np.cross(y, z)
    return p, np.stack([x, y, z], axis=-1), n_out


@dataclass
class StartEval:
    """Everything the search needs of one start at one ``x`` (world frame, k contacts).

    Attributes:
        position, rpy: Base pose [m], [rad].
        q: Configuration.
        centres, axes, poles: Tip centres [m], tip axes and pad poles (unit), (k, 3).
        points, frames, normals: Contacts (k, 3), (k, 3, 3), outward normals (k, 3).
        gaps: (k,) signed gaps [m]; ``gap_jac`` (k, n) their gradients in ``x``.
        pads: (k,) ``z · pole`` (> 0: on the pad); ``pad_jac`` (k, n).
        dc, da: (k, 3, n) ``∂c/∂x`` and ``∂a/∂x``.
        jac_point: (k, 6, nq) the distal links' Jacobians at the contact points, world.
        clear: Signed distances [m] of links (and free tips) to the object, then of the
            hand's own piece pairs, then (with edge clearances) each contact's
            ``edge_depth − clearance`` (:meth:`HandOnObject.edge_rows`); ``clear_jac``
            their gradients in ``x``.
        n_object_shapes: How many of ``clear`` are link-object distances.
        n_edges: How many of ``clear`` (the last) are edge rows (0: none).
    """

    position: FloatArray
    rpy: FloatArray
    q: FloatArray
    centres: FloatArray
    axes: FloatArray
    poles: FloatArray
    points: FloatArray
    frames: FloatArray
    normals: FloatArray
    gaps: FloatArray
    gap_jac: FloatArray
    pads: FloatArray
    pad_jac: FloatArray
    dc: FloatArray
    da: FloatArray
    jac_point: FloatArray
    clear: FloatArray
    clear_jac: FloatArray
    n_object_shapes: int
    n_edges: int = 0
    #: The joint placements ``(R, t)`` (njoints, 3, 3), (njoints, 3) in the base frame
    #: (for the clearances of a nearby point, :meth:`HandOnObject.evaluate_many`).
    joint_poses: Any = None

    @property
    def base_pose(self) -> pin.SE3:
        """Hand base → world."""
        return pin.SE3(rpy_to_matrix(self.rpy), self.position)

    @property
    def x_size(self) -> int:
        """6 + nq."""
        return 6 + self.q.size


class HandOnObject:
    """A hand, its contacting fingers and the object: evaluates :class:`StartEval`.

    Args:
        hand: The hand with its fingertips mounted (hemispheres).
        obj: The object.
        fingers: Contacting fingers, in contact order.
        edge_clearances: (k,) least distance [m] of each contact to an edge of its face
            (a box's edges, a cylinder's cap rims; :func:`grasp.hands.edges.edge_distance`),
            or None for no edge rows (also on an object without edges).
    """

    def __init__(
        self,
        hand: Hand,
        obj: GraspObject,
        fingers: tuple[str, ...],
        edge_clearances: FloatArray | None = None,
    ) -> None:
        self.hand, self.obj, self.fingers = hand, obj, fingers
        self.tips = [hand.tip(f) for f in fingers]
        self.radii = np.array([t.radius for t in self.tips])
        edged = edge_clearances is not None and obj.shape in ("box", "cylinder", "mesh")
        self.edge_clearances = (
            np.asarray(edge_clearances, dtype=float).reshape(len(self.tips)) if edged else None
        )
        self.collision = CollisionChecker(hand, obj, pin.SE3.Identity(), fingers)
        self.self_collision = SelfDistances(hand)
        self.joint_of_shape = [s.joint_id for s in self.collision.shapes]
        # bounding spheres of the link shapes (their frames) for the far-shape shortcut;
        # not for a mesh, whose coal pieces (hulls of parts) reach outside its surface
        self.far_shortcut = obj.shape != "mesh"
        shapes = self.collision.shapes
        for sh in shapes:
            sh.geometry.computeLocalAABB()
        self.shape_local_centres = np.array(
            [sh.placement.act(np.array(sh.geometry.aabb_center)) for sh in shapes]
        ).reshape(-1, 3)
        self.obj_joint_of = np.array(self.joint_of_shape, dtype=int)
        self.obj_placement_R = np.array([sh.placement.rotation for sh in shapes]).reshape(-1, 3, 3)
        self.obj_placement_t = np.array([sh.placement.translation for sh in shapes]).reshape(-1, 3)
        self.shape_radii = np.array([float(sh.geometry.aabb_radius) for sh in shapes])

    def evaluate(
        self, position: FloatArray, rpy: FloatArray, q: FloatArray, ref: StartEval | None = None
    ) -> StartEval:
        """Forward kinematics, contacts, constraints and derivatives at ``(position, rpy, q)``.

        ``ref``: an evaluated point nearby (:meth:`evaluate_many`).
        """
        return self.evaluate_many([(position, rpy, q)], [ref])[0]

    def evaluate_many(
        self,
        xs: Sequence[tuple[FloatArray, FloatArray, FloatArray]],
        refs: Sequence[StartEval | None] | None = None,
    ) -> list[StartEval]:
        """:meth:`evaluate` at each ``(position, rpy, q)`` of ``xs``, in one call.

        Per point only what needs its own forward kinematics (Pinocchio's placements and
        Jacobians, coal's clearances); the contact maps, normals, gaps, pads and their
        derivatives of all points and tips are computed together.

        ``refs[i]`` (or None): an evaluated point near ``xs[i]`` (the point a step starts
        from). A pair of the hand's pieces whose distance there, less the most any point
        of the two pieces has moved since, is at least :data:`FAR_BOUND` gets that lower
        bound without a coal query (as the pairs the bounding spheres put that far):
        every clearance test of the search is below :data:`FAR_BOUND` and such rows are
        zero either way, so the search takes the same steps as with coal's distances.
        """
        if refs is None:
            refs = [None] * len(xs)
        h = self.hand
        model, data = h.model, h.data
        nq = h.nq
        n = 6 + nq
        B, k = len(xs), len(self.tips)
        qs = np.zeros((B, nq))
        pos = np.zeros((B, 3))
        rpys = np.zeros((B, 3))
        Rb = np.zeros((B, 3, 3))
        Rf = np.zeros((B, k, 3, 3))
        tf = np.zeros((B, k, 3))
        J6 = np.zeros((B, k, 6, nq))
        clears, poses = [], []
        for b, (position, rpy, q) in enumerate(xs):
            qs[b] = h.forward(q)
            pos[b] = position
            rpys[b] = rpy
            Rb[b] = rpy_to_matrix(rpy)
            for i, tip in enumerate(self.tips):
                oMf = data.oMf[tip.frame_id]
                Rf[b, i] = oMf.rotation
                tf[b, i] = oMf.translation
                J6[b, i] = np.asarray(
                    pin.getFrameJacobian(model, data, tip.frame_id, pin.LOCAL_WORLD_ALIGNED)
                ).reshape(6, -1)  # a one-joint model gives a (6,) array
            poses.append(_joint_poses(data))
            clears.append(self._clearances(pin.SE3(Rb[b], pos[b]), pos[b], n, poses[b], refs[b]))
        offset = np.array([t.offset for t in self.tips])
        axis = np.array([t.axis for t in self.tips])
        pole = np.array([t.pole for t in self.tips])
        Rt = np.einsum("bac,bkcd->bkad", Rb, Rf)  # tip frames, world
        r_b = np.einsum("bkac,kc->bka", Rf, offset)  # tip centre from the frame, base axes
        C = pos[:, None] + np.einsum("bac,bkc->bka", Rb, r_b + tf)
        A = np.einsum("bkac,kc->bka", Rt, axis)
        POLE = np.einsum("bkac,kc->bka", Rt, pole)
        Jc = np.einsum("bac,bkcn->bkan", Rb, J6[:, :, :3] - _skew_mul(r_b, J6[:, :, 3:]))
        Jw = np.einsum("bac,bkcn->bkan", Rb, J6[:, :, 3:])
        dc = np.zeros((B, k, 3, n))
        dc[:, :, :, :3] = np.eye(3)
        dc[:, :, :, 3:6] = -_skew(C - pos[:, None])
        dc[:, :, :, 6:] = Jc
        da = np.zeros((B, k, 3, n))
        da[:, :, :, 3:6] = -_skew(A)
        da[:, :, :, 6:] = -_skew_mul(A, Jw)
        # one normal query for c and its central-difference neighbours c ± h e_j (the
        # object's queries are elementwise: the same values as separate calls, fewer calls)
        E = np.eye(3) * FD_STEP
        Cn = C[:, :, None, :]
        normals = self.obj.normal_at(np.concatenate([Cn, Cn + E, Cn - E], axis=2))  # (B,k,7,3)
        P, R, N = contact_geometry(self.obj, C, A, normals=normals[:, :, 0])
        gaps = np.reshape(self.obj.signed_distance(C), (B, k)) - self.radii
        gap_jac = np.einsum("bka,bkan->bkn", N, dc)
        # pads: z · pole with z = -n(c); dz/dc by central differences of the normal
        Dn = np.swapaxes((normals[:, :, 1:4] - normals[:, :, 4:7]) / (2 * FD_STEP), 2, 3)
        pads = np.einsum("bka,bka->bk", -N, POLE)
        dpole = np.zeros((B, k, 3, n))
        dpole[:, :, :, 3:6] = -_skew(POLE)
        dpole[:, :, :, 6:] = -_skew_mul(POLE, Jw)
        dz = -np.einsum("bkac,bkcn->bkan", Dn, dc)
        pad_jac = np.einsum("bka,bkan->bkn", POLE, dz) - np.einsum("bka,bkan->bkn", N, dpole)
        # Jacobians at the contact points (for joint torques): v_p = v_c + ω × (p − c)
        Jp = np.concatenate([Jc - _skew_mul(P - C, Jw), Jw], axis=2)
        if self.edge_clearances is not None:
            clears = [self._with_edges(c, C[b], dc[b]) for b, c in enumerate(clears)]
        return [
            StartEval(
                pos[b].copy(),
                rpys[b].copy(),
                qs[b].copy(),
                C[b],
                A[b],
                POLE[b],
                P[b],
                R[b],
                N[b],
                gaps[b],
                gap_jac[b],
                pads[b],
                pad_jac[b],
                dc[b],
                da[b],
                Jp[b],
                *clears[b],
                joint_poses=poses[b],
            )
            for b in range(B)
        ]

    def edge_rows(self, centres: FloatArray, dc: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Each contact's ``edge_depth(c_i) − clearance_i`` [m] (k,) and its gradient in ``x``.

        :func:`grasp.hands.edges.edge_depth` of the tip centre: over the face, the
        :func:`~grasp.hands.edges.edge_distance` of the contact point (the point moves as
        the centre's tangential part, on a flat face and along a cylinder's axis); beyond
        an edge, where the contact point sits on the edge, its smooth extension, negative,
        so that a step or a restoration knows how far the tip is off its face. Its
        gradient ``g_i`` (a unit vector along the face) is chained like the contact
        point: ``∂d/∂x = g_iᵀ ∂c/∂x``.
        """
        from grasp.hands.edges import edge_depth

        d, g = edge_depth(self.obj, centres)
        return d - self.edge_clearances, np.einsum("ka,kan->kn", g, dc)

    def _with_edges(self, clears, centres: FloatArray, dc: FloatArray):
        d, rows, n_obj = clears
        e, erows = self.edge_rows(centres, dc)
        return np.concatenate([d, e]), np.vstack([rows, erows]), n_obj, e.size

    def gaps(self, position: FloatArray, rpy: FloatArray, q: FloatArray) -> FloatArray:
        """The signed gaps [m] (k,) alone: forward kinematics and tip centres, no derivatives.

        For the chord steps of :meth:`grasp.synthesis.search.Search.trial`.
        """
        h = self.hand
        data = h.data
        q = h.check_q(q)
        pin.forwardKinematics(h.model, data, q)
        pin.updateFramePlacements(h.model, data)
        Rb = rpy_to_matrix(rpy)
        C = np.array([data.oMf[t.frame_id].act(t.offset) for t in self.tips]) @ Rb.T
        C += np.asarray(position, dtype=float)
        return np.atleast_1d(self.obj.signed_distance(C)) - self.radii

    def _witnesses(self, T: pin.SE3, joint_poses=None) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`CollisionChecker.witnesses`, without coal for shapes known to be far.

        A shape whose bounding sphere is at least :data:`FAR_BOUND` from the object (the
        object's exact signed distance at the sphere's centre minus its radius, a lower
        bound of the shape's distance) gets that bound as its distance, and no witness:
        every test of the search on a clearance is below :data:`FAR_BOUND` and far shapes'
        rows are zero, so the search takes the same steps as with coal's distances.
        """
        cc = self.collision
        cc.base_pose = T
        shapes = cc.shapes
        m = len(shapes)
        d = np.full(m, np.inf)
        pw, nw = np.zeros((m, 3)), np.zeros((m, 3))
        near = np.ones(m, dtype=bool)
        RJ, tJ = joint_poses if joint_poses is not None else _joint_poses(self.hand.data)
        if self.far_shortcut and m:
            js = self.obj_joint_of
            centres = (
                np.einsum("sab,sb->sa", RJ[js], self.shape_local_centres) + tJ[js]
            ) @ T.rotation.T + T.translation
            bound = np.atleast_1d(self.obj.signed_distance(centres)) - self.shape_radii
            near = bound < FAR_BOUND
            d[~near] = bound[~near]
        Rb, pb = T.rotation, T.translation
        for j in np.flatnonzero(near):  # as CollisionChecker._distance, poses from arrays
            jj = self.obj_joint_of[j]
            R = Rb @ (RJ[jj] @ self.obj_placement_R[j])
            t = Rb @ (RJ[jj] @ self.obj_placement_t[j] + tJ[jj]) + pb
            tf = coal.Transform3s(R, t)
            best = None
            for piece, piece_tf in cc._pieces:  # a mesh: the least over its convex pieces
                result = coal.DistanceResult()
                dist = float(
                    coal.distance(shapes[j].geometry, tf, piece, piece_tf, cc._request, result)
                )
                if best is None or dist < best[0]:
                    best = (dist, result)
            d[j] = best[0]
            pw[j], nw[j] = best[1].getNearestPoint1(), best[1].normal
        return d, pw, nw

    def _clearances(self, T: pin.SE3, pos: FloatArray, n: int, joint_poses=None, ref=None):
        """Link-object then self distances [m] and their gradients in ``x``.

        ``ref``: an evaluated point nearby (:meth:`evaluate_many`), or None.
        """
        h = self.hand
        model, data = h.model, h.data
        d, pw, nw = self._witnesses(T, joint_poses)
        rows = np.zeros((d.size, n))
        Rb = T.rotation
        cache: dict[int, FloatArray] = {}
        for j in np.flatnonzero(d < SELF_ROWS_BELOW):  # far shapes: rows unused (zero)
            joint = self.joint_of_shape[j]
            rows[j, :3] = -nw[j]
            rows[j, 3:6] = -(pin.skew(pw[j] - pos) @ nw[j])
            if joint == 0:
                continue
            if joint not in cache:
                cache[joint] = np.asarray(
                    pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
                )
            J = cache[joint]
            p_b = T.actInv(pw[j])
            Jp = Rb @ (J[:3] - pin.skew(p_b - data.oMi[joint].translation) @ J[3:])
            rows[j, 6:] = -(nw[j] @ Jp)
        self_ref = None
        if ref is not None and ref.joint_poses is not None:
            m = ref.n_object_shapes
            self_ref = (ref.clear[m : m + self.self_collision.first.size], *ref.joint_poses)
        sd, sjac = self.self_collision(joint_poses, self_ref)
        srows = np.zeros((sd.size, n))
        srows[:, 6:] = sjac
        return np.concatenate([d, sd]), np.vstack([rows, srows]), d.size


def _skew(v: FloatArray) -> FloatArray:
    """``[v]×`` (..., 3, 3) of vectors (..., 3)."""
    S = np.zeros(v.shape + (3,))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _skew_mul(v: FloatArray, M: FloatArray) -> FloatArray:
    """``[v]× M`` (..., 3, n): ``v`` (..., 3) crossed with each column of ``M`` (..., 3, n)."""
    a, b, c = v[..., 0, None], v[..., 1, None], v[..., 2, None]
    x, y, z = M[..., 0, :], M[..., 1, :], M[..., 2, :]
    return np.stack([b * z - c * y, c * x - a * z, a * y - b * x], axis=-2)


def objective_gradient(
    hob: HandOnObject, ev: StartEval, d_points: FloatArray, d_frames: FloatArray
) -> FloatArray:
    """``∂J/∂x`` (n,) from the engine's ``∂J/∂p_i`` (k, 3) and ``∂J/∂R_i`` (k, 3, 3).

    The contact map ``(c, a) → (p, R)`` is differentiated by central differences of
    :func:`contact_geometry` contracted with the engine's gradients (theory §8), then
    chained with ``∂c/∂x`` and ``∂a/∂x`` (:func:`objective_gradients`).
    """
    return objective_gradients(hob, [ev], d_points[None], d_frames[None])[0]


def objective_gradients(
    hob: HandOnObject, evs: list[StartEval], d_points: FloatArray, d_frames: FloatArray
) -> FloatArray:
    """:func:`objective_gradient` of each of ``evs`` (B, n), in one call.

    ``d_points`` (B, k, 3), ``d_frames`` (B, k, 3, 3): the engine's gradients per point.
    """
    h = FD_STEP
    E = np.eye(3) * h
    centres = np.array([e.centres for e in evs])[:, :, None, :]  # (B, k, 1, 3)
    axes = np.array([e.axes for e in evs])[:, :, None, :]
    Cp, Cm = centres + E, centres - E  # (B, k, 3, 3)
    Ab = np.broadcast_to(axes, Cp.shape)
    Cb = np.broadcast_to(centres, Cp.shape)
    # the four perturbed sets in one call (elementwise queries: the values of four calls)
    P4, R4, _ = contact_geometry(
        hob.obj, np.stack([Cp, Cm, Cb, Cb]), np.stack([Ab, Ab, axes + E, axes - E])
    )
    s_c = (
        np.einsum("bka,bkja->bkj", d_points, P4[0] - P4[1])
        + np.einsum("bkac,bkjac->bkj", d_frames, R4[0] - R4[1])
    ) / (2 * h)
    s_a = np.einsum("bkac,bkjac->bkj", d_frames, R4[2] - R4[3]) / (2 * h)
    dc = np.array([e.dc for e in evs])
    da = np.array([e.da for e in evs])
    return np.einsum("bkj,bkjn->bn", s_c, dc) + np.einsum("bkj,bkjn->bn", s_a, da)


def rotate_rpy(rpy: FloatArray, theta: FloatArray) -> FloatArray:
    """The rpy of ``exp([θ]×) R(rpy)`` (a world-axes rotation increment θ [rad])."""
    R = pin.exp3(np.asarray(theta, dtype=float)) @ rpy_to_matrix(rpy)
    return np.asarray(pin.rpy.matrixToRpy(R), dtype=float)
