"""One start's hand on the object: contacts, constraints and their derivatives in ``x``.

The search variable of a start is ``x = (p_b, θ_b, q)``: the hand base position [m, world],
a rotation increment of the base [rad, world axes, applied on the left: ``R_b ← exp(θ) R_b``]
and the joint configuration [rad or m]. The base pose itself is kept as ``(position, rpy)``
(the problem file's ``[hand] position, rpy``), so a grasp is written out exactly.

For a hemisphere tip the contact is a function of the tip centre ``c`` and the tip axis
``a`` alone (:func:`grasp.hands.kinematics.tip_contact`): the point is the object's closest
point to ``c``, the frame has ``z`` the inward normal there and ``y`` the axis projected on
the tangent plane. A hemicylinder tip uses the same map at the middle ``c`` of its axis
(``y`` then runs along the patch's long side ``2b``, as the hemicylinder patch expects:
``|m_x| ≤ b f_z``), and has two more gap rows, its axis ends ``c ± b a`` (``b = L/2``)
at distance R from the object: ``d(c ± b a) − R = 0``, held like the tip gap. With the
middle's gap, three points of the axis at distance R from a convex object lay the axis
along a straight line of the surface (a line contact: a face, a cylinder's length), where
:func:`grasp.hands.kinematics.tip_contact`'s touching stretch is the whole axis and its
contact is the one of this map. :func:`contact_geometry` is that map,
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
from grasp.geometry.objects import _ON_SURFACE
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
    direction and restoration use), from the joint Jacobians of all points at once
    (:func:`_point_rows`).
    """

    def __init__(self, hand: Hand) -> None:
        self.hand = hand
        self.checker = SelfCollisionChecker(hand)
        shapes = self.checker.shapes
        self.geometries = [s.geometry for s in shapes]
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
        self.support = _support_masks(hand.model)

    def __call__(self, joint_poses=None, ref=None) -> tuple[FloatArray, FloatArray]:
        """Signed distances [m] (n_pairs,) and ``∂d/∂q`` rows (n_pairs, nq), one configuration.

        At the hand's current forward kinematics (its ``data``).
        ``joint_poses``: ``(R, t)`` of every joint (njoints, 3, 3), (njoints, 3), the
        hand's ``data.oMi`` as arrays, when the caller has them already. ``ref``: the
        distances and joint poses ``(d, R, t)`` of a nearby configuration (:meth:`many`).
        """
        RJ, tJ = joint_poses if joint_poses is not None else _joint_poses(self.hand.data)
        JW = np.reshape(self.hand.data.J, (1, 6, self.hand.nq))  # one joint: a (6,) array
        d, rows = self.many(np.asarray(RJ)[None], np.asarray(tJ)[None], JW, [ref])
        return d[0], rows[0]

    def many(
        self, RJ: FloatArray, tJ: FloatArray, JW: FloatArray, refs: Sequence[Any]
    ) -> tuple[FloatArray, FloatArray]:
        """Distances [m] (B, n_pairs) and ``∂d/∂q`` rows (B, n_pairs, nq) of B configurations.

        ``RJ``, ``tJ`` (B, njoints, 3, 3), (B, njoints, 3): every joint's placement in the
        base frame; ``JW`` (B, 6, nv): Pinocchio's ``data.J`` of each configuration (the
        joints' Jacobians, world axes at the base origin). ``refs[b]``: None, or the
        distances and joint poses ``(d, R, t)`` of a configuration near the b-th: a pair
        whose distance there, less how far any point of its two shapes has moved since
        (:func:`_motion`), is at least :data:`FAR_BOUND` gets that lower bound without
        coal, as the pairs the bounding spheres put that far apart.
        """
        B, nq, n = RJ.shape[0], self.hand.nq, self.first.size
        rows = np.zeros((B, n, nq))
        if n == 0:
            return np.zeros((B, 0)), rows
        Rj, tj = RJ[:, self.joint_of], tJ[:, self.joint_of]  # (B, s, ...)
        C = np.einsum("bsac,sc->bsa", Rj, self.local_centres) + tj
        ds = (
            np.linalg.norm(C[:, self.first] - C[:, self.second], axis=2)
            - self.radii[self.first]
            - self.radii[self.second]
        )
        bound = min(SELF_BROAD_PHASE, FAR_BOUND)
        with_ref = [b for b, r in enumerate(refs) if r is not None]
        if with_ref:
            d_ref = np.array([refs[b][0] for b in with_ref])
            RJr = np.array([refs[b][1] for b in with_ref])[:, self.joint_of]
            tJr = np.array([refs[b][2] for b in with_ref])[:, self.joint_of]
            move = _motion(Rj[with_ref], tj[with_ref], RJr, tJr, self.reach)
            ds[with_ref] = np.maximum(
                ds[with_ref], d_ref - move[:, self.first] - move[:, self.second]
            )
        bs, ks = np.nonzero(ds < bound)
        if bs.size == 0:
            return ds, rows
        # the poses of the shapes of the pairs to measure, as coal transforms (each once)
        Rs = np.matmul(Rj, self.placement_R)  # matmul: the bits of the one-shape products
        ts = _mv(Rj, self.placement_t) + tj
        S = Rs.shape[1]
        ia, ib = bs * S + self.first[ks], bs * S + self.second[ks]
        Rf, tf = Rs.reshape(-1, 3, 3), ts.reshape(-1, 3)
        tfs = {u: coal.Transform3s(Rf[u], tf[u]) for u in set(ia.tolist()) | set(ib.tolist())}
        geometries, shape_a, shape_b = self.geometries, self.first[ks], self.second[ks]
        request, result, distance = self.request, coal.DistanceResult(), coal.distance
        dists, hit, normals, pa, pb = [], [], [], [], []
        for n_, (i, j, u, v) in enumerate(
            zip(shape_a.tolist(), shape_b.tolist(), ia.tolist(), ib.tolist(), strict=True)
        ):
            result.clear()
            d = distance(geometries[i], tfs[u], geometries[j], tfs[v], request, result)
            dists.append(d)
            if d < SELF_ROWS_BELOW:
                hit.append(n_)
                # copies: coal's arrays are views into the result, reused for the next pair
                normals.append(np.array(result.normal))
                pa.append(np.array(result.getNearestPoint1()))
                pb.append(np.array(result.getNearestPoint2()))
        ds[bs, ks] = dists
        if hit:
            hb, hk = bs[hit], ks[hit]
            nrm = np.array(normals)
            ma = self.support[self.joint_of[self.first[hk]]]
            mb = self.support[self.joint_of[self.second[hk]]]
            J = JW[hb]  # nᵀ (J(p_b) − J(p_a)) over each side's support (:func:`_point_rows`)
            rows[hb, hk] = (
                np.einsum("mi,miv->mv", nrm, J[:, :3]) * (mb - ma)
                + np.einsum("mi,miv->mv", _cross(np.array(pb), nrm), J[:, 3:]) * mb
                - np.einsum("mi,miv->mv", _cross(np.array(pa), nrm), J[:, 3:]) * ma
            )
        return ds, rows


def _mv(M: FloatArray, v: FloatArray) -> FloatArray:
    """``M @ v`` of stacked matrices (..., 3, 3) and vectors (..., 3) (matmul's bits)."""
    return np.matmul(M, v[..., None])[..., 0]


def _support_masks(model) -> FloatArray:
    """(njoints, nv) 1 where a joint's velocity moves joint j's body (its supporting joints)."""
    mask = np.zeros((model.njoints, model.nv))
    for j in range(1, model.njoints):
        for s in list(model.supports[j])[1:]:
            mask[j, model.idx_vs[s] : model.idx_vs[s] + model.nvs[s]] = 1.0
    return mask


def _point_rows(JW: FloatArray, mask: FloatArray, p: FloatArray, n: FloatArray) -> FloatArray:
    """``nᵀ J(p)`` (m, nv) of m points ``p`` (m, 3) [m] on bodies with support ``mask`` (m, nv).

    ``JW`` (m, 6, nv): Pinocchio's ``data.J`` (linear part at the base origin, world axes
    of the base); a point ``p`` of a body moves with ``J(p) = J_v − [p]× J_ω`` over the
    body's supporting joints, so ``nᵀ J(p) = nᵀ J_v + (p × n)ᵀ J_ω`` (the same rows as
    ``pin.getJointJacobian`` shifted to ``p``).
    """
    return (
        np.einsum("mi,miv->mv", n, JW[:, :3]) + np.einsum("mi,miv->mv", _cross(p, n), JW[:, 3:])
    ) * mask


def _motion(R: FloatArray, t: FloatArray, R0: FloatArray, t0: FloatArray, reach: FloatArray):
    """Most any point of each shape moved [m] between two poses of its frame.

    Frames ``(R, t)`` (..., s, 3, 3), (..., s, 3) now and ``(R0, t0)`` before; each shape's
    points within ``reach`` [m] of its frame's origin: ``|Δp| ≤ ‖R − R0‖_F · reach + |t − t0|``.
    """
    dR = np.sqrt(np.einsum("...ab,...ab->...", R - R0, R - R0))
    return dR * reach + np.linalg.norm(t - t0, axis=-1)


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
    return p, _frames(axes, n_out), n_out


def _frames(axes: FloatArray, n_out: FloatArray) -> FloatArray:
    """Contact frames (..., 3, 3) of tip axes and outward normals (:func:`contact_geometry`)."""
    z = -n_out
    y = axes - np.sum(axes * z, axis=-1, keepdims=True) * z
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    x = _cross(y, z)
    return np.stack([x, y, z], axis=-1)


def _surface(obj: GraspObject, p_world: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest points [m, world], signed distances [m] and outward normals of a primitive.

    ``obj.closest_point``, ``obj.signed_distance`` and ``obj.normal_at`` of points
    (..., 3) from one pass of the object-frame queries (the same formulas and values;
    :meth:`grasp.geometry.GraspObject.normal_at`).
    """
    p = obj.to_object(p_world)
    c = obj._closest_point_local(p)
    sd = obj._signed_distance_local(p)
    d = p - c
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    outside = sd[..., None] > _ON_SURFACE
    face = obj._face_normal_local(p)
    n = np.where(outside & (dist > 0.0), d / np.where(dist > 0.0, dist, 1.0), face)
    return obj.to_world(c), sd, n @ obj.rotation.T


@dataclass
class StartEval:
    """Everything the search needs of one start at one ``x`` (world frame, k contacts).

    Attributes:
        position, rpy: Base pose [m], [rad].
        q: Configuration.
        centres, axes, poles: Tip centres [m], tip axes and pad poles (unit), (k, 3).
        points, frames, normals: Contacts (k, 3), (k, 3, 3), outward normals (k, 3).
        gaps: (k + 2 h,) signed gaps [m] of the k tips, then of the two axis ends of each
            of the h hemicylinder tips (``c + b a``, ``c − b a`` in tip order);
            ``gap_jac`` (k + 2 h, n) their gradients in ``x``.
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
    #: Hemicylinder tips on a cylinder: the alignment rows ``b a · e_θ`` [m] (h,) and their
    #: gradients (h, n) (:meth:`HandOnObject.line_rows`); on a box: each hemicylinder's end
    #: gaps' half sum less its tip gap (zero on a face); None otherwise.
    line: Any = None
    line_jac: Any = None

    def gap_system(self) -> tuple[FloatArray, FloatArray]:
        """The rows [m] and gradients the approach, restorations and direction hold at zero.

        The gaps and ``gap_jac``, except with :attr:`line` (hemicylinder tips on a
        cylinder or a box): there the tip gaps, each hemicylinder's tilt ``(g₊ − g₋)/2``
        (its end gaps' half difference) and its row :attr:`line`, in place of the two end
        gaps. The same zeros (on a cylinder: the axis along the side at R from it, both
        ends at R; on a box a recombination of the gaps' own rows), but on a cylinder
        every row of first order (:meth:`HandOnObject.line_rows`), where the end gaps'
        half sum is of second order in the axis' angle to the cylinder's.
        """
        if self.line is None:
            return self.gaps, self.gap_jac
        k = self.gaps.size - 2 * self.line.size
        e, E = self.gaps[k:], self.gap_jac[k:]
        rows = np.concatenate([self.gaps[:k], 0.5 * (e[0::2] - e[1::2]), self.line])
        jac = np.vstack([self.gap_jac[:k], 0.5 * (E[0::2] - E[1::2]), self.line_jac])
        return rows, jac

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
        hand: The hand with its fingertips mounted (hemispheres or hemicylinders).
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
        self.obj_geometries = [sh.geometry for sh in shapes]
        # a primitive's contact points, gaps and normals from one query (:func:`_surface`)
        self.fused_queries = obj.shape in ("sphere", "cylinder", "box")
        self.support = self.self_collision.support
        frames = [hand.model.frames[t.frame_id] for t in self.tips]
        self.tip_joint = np.array([int(f.parentJoint) for f in frames], dtype=int)
        self.tip_frame_R = np.array([f.placement.rotation for f in frames]).reshape(-1, 3, 3)
        self.tip_frame_t = np.array([f.placement.translation for f in frames]).reshape(-1, 3)
        self.tip_offset = np.array([t.offset for t in self.tips]).reshape(-1, 3)
        self.tip_axis = np.array([t.axis for t in self.tips]).reshape(-1, 3)
        self.tip_pole = np.array([t.pole for t in self.tips]).reshape(-1, 3)
        # hemicylinder tips: their indices and half-lengths b = L/2 [m] (the end gap rows)
        self.cylinders = np.array(
            [i for i, t in enumerate(self.tips) if t.shape == "hemicylinder"], dtype=int
        )
        self.half_lengths = np.array([0.5 * float(self.tips[i].length) for i in self.cylinders])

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

        Per point only Pinocchio's forward kinematics (its joint placements and joint
        Jacobians ``data.J`` are read, once each) and coal's distance queries; everything
        else, for all points together: the tip frames and their Jacobians (``data.J``
        over each joint's support, shifted to the point), the contact maps, normals, gaps,
        pads, the clearances' broad phases and rows, and their derivatives.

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
        data = h.data
        nq = h.nq
        n = 6 + nq
        B, k = len(xs), len(self.tips)
        qs = np.zeros((B, nq))
        pos = np.zeros((B, 3))
        Rb = np.zeros((B, 3, 3))
        H = np.zeros((B, h.model.njoints, 4, 4))
        JW = np.zeros((B, 6, nq))
        for b, (position, rpy, q) in enumerate(xs):
            qs[b] = h.forward(q)
            pos[b] = position
            Rb[b] = rpy_to_matrix(rpy)
            H[b] = [M.homogeneous for M in data.oMi]  # one accessor per joint
            JW[b] = np.reshape(data.J, (6, nq))  # a one-joint model gives a (6,) array
        rpys = np.array([np.asarray(x[1], dtype=float).reshape(3) for x in xs]).reshape(B, 3)
        RJ, tJ = np.ascontiguousarray(H[:, :, :3, :3]), np.ascontiguousarray(H[:, :, :3, 3])
        # tip frames (base frame, as updateFramePlacements) and their Jacobians
        # (getFrameJacobian, LOCAL_WORLD_ALIGNED: data.J over the support, at the frame)
        jt = self.tip_joint
        Rf = np.einsum("bkac,kcd->bkad", RJ[:, jt], self.tip_frame_R)
        tf = np.einsum("bkac,kc->bka", RJ[:, jt], self.tip_frame_t) + tJ[:, jt]
        Jw6 = JW[:, None, 3:] * self.support[jt][None, :, None]  # (B, k, 3, nq)
        Jv6 = JW[:, None, :3] * self.support[jt][None, :, None] - _skew_mul(tf, Jw6)
        Rt = np.einsum("bac,bkcd->bkad", Rb, Rf)  # tip frames, world
        r_b = np.einsum("bkac,kc->bka", Rf, self.tip_offset)  # tip centre from the frame
        C = pos[:, None] + np.einsum("bac,bkc->bka", Rb, r_b + tf)
        A = np.einsum("bkac,kc->bka", Rt, self.tip_axis)
        POLE = np.einsum("bkac,kc->bka", Rt, self.tip_pole)
        Jc = np.einsum("bac,bkcn->bkan", Rb, Jv6 - _skew_mul(r_b, Jw6))
        Jw = np.einsum("bac,bkcn->bkan", Rb, Jw6)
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
        C7 = np.concatenate([Cn, Cn + E, Cn - E], axis=2)  # (B, k, 7, 3)
        if self.fused_queries:  # a primitive: points, distances and normals of one query
            P7, sd7, normals = _surface(self.obj, C7)
            P, N = P7[:, :, 0], normals[:, :, 0]
            R = _frames(A, N)
            gaps = sd7[:, :, 0] - self.radii
        else:
            normals = self.obj.normal_at(C7)
            P, R, N = contact_geometry(self.obj, C, A, normals=normals[:, :, 0])
            gaps = np.reshape(self.obj.signed_distance(C), (B, k)) - self.radii
        gap_jac = np.einsum("bka,bkan->bkn", N, dc)
        if self.cylinders.size:
            egaps, ejac = self._end_gaps(C, A, dc, da)
            gaps = np.concatenate([gaps, egaps], axis=1)
            gap_jac = np.concatenate([gap_jac, ejac], axis=1)
        line, line_jac = self.line_rows(C, A, N, dc, da)
        if self.cylinders.size and self.obj.shape == "box":
            # a box: the end gaps' half sum less the tip's gap, zero on a face (the gaps'
            # own rows, recombined: the same zeros; the restoration's line step)
            k0 = len(self.tips)
            ends, ends_jac = gaps[:, k0:], gap_jac[:, k0:]
            line = 0.5 * (ends[:, 0::2] + ends[:, 1::2]) - gaps[:, self.cylinders]
            line_jac = 0.5 * (ends_jac[:, 0::2] + ends_jac[:, 1::2]) - gap_jac[:, self.cylinders]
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
        # clearances: link-object, then self, then (with edge clearances) the edge rows
        d_obj, rows_obj = self._object_clearances(Rb, pos, RJ, tJ, JW)
        m, pairs = d_obj.shape[1], self.self_collision.first.size
        self_refs = [
            None
            if r is None or r.joint_poses is None
            else (r.clear[r.n_object_shapes : r.n_object_shapes + pairs], *r.joint_poses)
            for r in refs
        ]
        d_self, rows_self = self.self_collision.many(RJ, tJ, JW, self_refs)
        parts = [d_obj, d_self]
        rows_self_x = np.zeros((B, pairs, n))
        rows_self_x[:, :, 6:] = rows_self
        jac_parts = [rows_obj, rows_self_x]
        n_edges = 0
        if self.edge_clearances is not None:
            e, erows = self.edge_rows(C, dc)
            parts.append(e)
            jac_parts.append(erows)
            n_edges = k
        clear = np.concatenate(parts, axis=1)
        clear_jac = np.concatenate(jac_parts, axis=1)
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
                clear[b],
                clear_jac[b],
                m,
                n_edges,
                joint_poses=(RJ[b], tJ[b]),
                line=None if line is None else line[b],
                line_jac=None if line_jac is None else line_jac[b],
            )
            for b in range(B)
        ]

    def _end_gaps(
        self, C: FloatArray, A: FloatArray, dc: FloatArray | None, da: FloatArray | None
    ) -> tuple[FloatArray, FloatArray | None]:
        """Gaps [m] (B, 2 h) of the hemicylinder tips' axis ends and their gradients (B, 2 h, n).

        End ``e = c + s b a`` (``s = ±1``) of tip centre ``c``, axis ``a`` (B, k, 3):
        ``d(e) − R`` and ``∂/∂x = n(e)ᵀ (∂c/∂x + s b ∂a/∂x)`` with ``n`` the outward normal
        (the gradient of the signed distance). ``dc``, ``da`` (B, k, 3, n), or None for the
        gaps alone.
        """
        ci, hb = self.cylinders, self.half_lengths
        s = np.array([1.0, -1.0])
        off = hb[None, :, None, None] * s[None, None, :, None] * A[:, ci, None, :]
        ends = C[:, ci, None, :] + off  # (B, h, 2, 3)
        B = C.shape[0]
        if self.fused_queries:
            _, sd, nE = _surface(self.obj, ends)
        else:
            sd = np.reshape(self.obj.signed_distance(ends), ends.shape[:-1])
            nE = np.reshape(self.obj.normal_at(ends), ends.shape)
        gaps = (sd - self.radii[ci][None, :, None]).reshape(B, -1)
        if dc is None or da is None:
            return gaps, None
        dE = dc[:, ci, None] + (hb[:, None] * s[None, :])[None, :, :, None, None] * da[:, ci, None]
        jac = np.einsum("bhea,bhean->bhen", nE, dE)
        return gaps, jac.reshape(B, -1, dc.shape[-1])

    def line_rows(
        self, C: FloatArray, A: FloatArray, N: FloatArray, dc: FloatArray, da: FloatArray
    ) -> tuple[FloatArray | None, FloatArray | None]:
        """Alignment rows of hemicylinder tips on a cylinder's side (B, h), (B, h, n), or None.

        On a cylinder of axis ``w`` (world), a tip whose centre is at R from the side and
        whose axis ``a`` makes the angle φ with ``w`` has its ends
        ``≈ b² sin²φ / (2 (r + R))`` off: the end gaps' rows vanish at a line contact, a
        double root that Gauss-Newton does not close (their Jacobian loses three ranks at
        the solution). The row ``s = b a · e_θ`` with ``e_θ = w × n`` the circumferential
        direction at the contact (``n`` its outward normal) is first order in φ and zero
        exactly where the axis lies along the cylinder's length (or along ``n``, which
        the tilt row and the pads exclude); its gradient
        ``b (e_θᵀ ∂a/∂x + (a × w)ᵀ (P − n nᵀ) ∂c/∂x / ρ)`` with ``n`` the radial unit
        vector of the centre ``c``, ``P = I − w wᵀ`` and ``ρ = |P (c − o)|`` its distance
        from the axis. A tip on a cap (``|n · w| > 0.5``: a flat face, any direction is a
        line) gets a zero row. None on any other object or without hemicylinder tips.
        ``C``, ``A``, ``N`` (B, k, 3): tip centres, axes, outward normals; ``dc``, ``da``
        (B, k, 3, n).
        """
        if not self.cylinders.size or self.obj.shape != "cylinder":
            return None, None
        ci, hb = self.cylinders, self.half_lengths
        w = self.obj.rotation[:, 2]
        n = N[:, ci]  # (B, h, 3)
        e = np.cross(w[None, None, :], n)
        norm = np.linalg.norm(e, axis=-1, keepdims=True)
        side = (np.abs(n @ w) <= 0.5)[..., None]
        e = np.where(side & (norm > 1e-12), e / np.maximum(norm, 1e-300), 0.0)
        line = hb[None, :] * np.einsum("bha,bha->bh", A[:, ci], e)
        # ∂e_θ = w × ∂n, ∂n = (P − n nᵀ) ∂c / ρ (n radial: unit, normal to w)
        P = np.eye(3) - np.outer(w, w)
        rad = np.einsum("ac,bhc->bha", P, C[:, ci] - self.obj.origin_world)
        rho = np.maximum(np.linalg.norm(rad, axis=-1), 1e-12)[..., None, None]
        nr = rad / rho[..., 0]
        M = (P[None, None] - nr[..., :, None] * nr[..., None, :]) / rho
        axw = np.cross(A[:, ci], w[None, None, :])
        dn_term = np.einsum("bha,bhac,bhcn->bhn", axw, M, dc[:, ci])
        jac = hb[None, :, None] * (np.einsum("bha,bhan->bhn", e, da[:, ci]) + side * dn_term)
        return line, jac

    def edge_rows(self, centres: FloatArray, dc: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Each contact's ``edge_depth(c_i) − clearance_i`` [m] (..., k) and its gradient in ``x``.

        :func:`grasp.hands.edges.edge_depth` of the tip centre: over the face, the
        :func:`~grasp.hands.edges.edge_distance` of the contact point (the point moves as
        the centre's tangential part, on a flat face and along a cylinder's axis); beyond
        an edge, where the contact point sits on the edge, its smooth extension, negative,
        so that a step or a restoration knows how far the tip is off its face. Its
        gradient ``g_i`` (a unit vector along the face) is chained like the contact
        point: ``∂d/∂x = g_iᵀ ∂c/∂x``. ``centres`` (..., k, 3), ``dc`` (..., k, 3, n).
        """
        from grasp.hands.edges import edge_depth

        d, g = edge_depth(self.obj, centres)
        return d - self.edge_clearances, np.einsum("...ka,...kan->...kn", g, dc)

    def gaps(self, position: FloatArray, rpy: FloatArray, q: FloatArray) -> FloatArray:
        """The signed gaps [m] (k + 2 h,) alone (:class:`StartEval`), no derivatives.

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
        gaps = np.atleast_1d(self.obj.signed_distance(C)) - self.radii
        if not self.cylinders.size:
            return gaps
        A = np.array([data.oMf[t.frame_id].rotation @ t.axis for t in self.tips]) @ Rb.T
        ends, _ = self._end_gaps(C[None], A[None], None, None)
        return np.concatenate([gaps, ends[0]])

    def _object_clearances(
        self, Rb: FloatArray, pos: FloatArray, RJ: FloatArray, tJ: FloatArray, JW: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Link-object signed distances [m] (B, m) and their gradients in ``x`` (B, m, n).

        :meth:`CollisionChecker.witnesses` at B base poses ``(Rb, pos)`` and joint
        placements ``(RJ, tJ)`` (``JW``: each configuration's ``data.J``), without coal for
        shapes known to be far: a shape whose bounding sphere is at least
        :data:`FAR_BOUND` from the object (the object's exact signed distance at the
        sphere's centre minus its radius, a lower bound of the shape's distance) gets that
        bound as its distance and a zero row: every test of the search on a clearance is
        below :data:`FAR_BOUND` and far shapes' rows are zero, so the search takes the
        same steps as with coal's distances. A shape's row, with coal's witness ``p`` on
        it and normal ``ν`` (to the object, world): ``∂d = −νᵀ (δp_b + δθ × (p − p_b) +
        R_b J(p) δq)``.
        """
        cc = self.collision
        B, m, nq = Rb.shape[0], len(self.obj_geometries), self.hand.nq
        d = np.full((B, m), np.inf)
        rows = np.zeros((B, m, 6 + nq))
        if m == 0:
            return d, rows
        js = self.obj_joint_of
        Rj, tj = RJ[:, js], tJ[:, js]
        # each shape's pose in the world, with matmul on the memory orders of one-shape
        # products with pin.SE3's (column-major) rotation: the same bits, so coal's
        # answers (whose EPA normals can turn under a last-bit change) are the same too
        RbT = np.ascontiguousarray(np.swapaxes(Rb, 1, 2))
        RbF = np.swapaxes(RbT, 1, 2)[:, None]
        Rs = np.matmul(RbF, np.matmul(Rj, self.obj_placement_R))
        ts = _mv(RbF, _mv(Rj, self.obj_placement_t) + tj) + pos[:, None]
        if self.far_shortcut:
            centres = np.einsum("bsac,sc->bsa", Rj, self.shape_local_centres) + tj
            centres = np.matmul(centres, RbT) + pos[:, None]
            bound = np.reshape(self.obj.signed_distance(centres), (B, m)) - self.shape_radii
            near = bound < FAR_BOUND
            d[~near] = bound[~near]
        else:
            near = np.ones((B, m), dtype=bool)
        bs, ss = np.nonzero(near)
        if bs.size == 0:
            return d, rows
        geometries, pieces, request = self.obj_geometries, cc._pieces, cc._request
        result, distance = coal.DistanceResult(), coal.distance
        Rf, tf = Rs[bs, ss], ts[bs, ss]
        found, pw, nw = [], [], []
        for n_, j in enumerate(ss.tolist()):
            tf_j = coal.Transform3s(Rf[n_], tf[n_])
            best, geometry = None, geometries[j]
            for piece, piece_tf in pieces:  # a mesh: the least over its convex pieces
                result.clear()
                dist = distance(geometry, tf_j, piece, piece_tf, request, result)
                if best is None or dist < best:
                    best = dist
                    # copies: coal's arrays are views into the result, reused next
                    p_, n_w = np.array(result.getNearestPoint1()), np.array(result.normal)
            found.append(best)
            pw.append(p_)
            nw.append(n_w)
        d[bs, ss] = found
        pw, nw = np.array(pw), np.array(nw)
        keep = d[bs, ss] < SELF_ROWS_BELOW  # far shapes: rows unused (zero)
        bs, ss, pw, nw = bs[keep], ss[keep], pw[keep], nw[keep]
        r = pw - pos[bs]
        rows[bs, ss, :3] = -nw
        rows[bs, ss, 3:6] = -_cross(r, nw)
        Rk = Rb[bs]
        n_b = np.einsum("kca,kc->ka", Rk, nw)  # the normal and the witness in the base frame
        p_b = np.einsum("kca,kc->ka", Rk, r)
        rows[bs, ss, 6:] = -_point_rows(JW[bs], self.support[js[ss]], p_b, n_b)
        return d, rows


def _skew(v: FloatArray) -> FloatArray:
    """``[v]×`` (..., 3, 3) of vectors (..., 3)."""
    S = np.zeros(v.shape + (3,))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _skew_mul(v: FloatArray, M: FloatArray) -> FloatArray:
    """``[v]× M`` (..., 3, n): ``v`` (..., 3) crossed with each column of ``M`` (..., 3, n)."""
    return np.matmul(_skew(v), M)  # fewer numpy calls than the columns' cross products


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` of vectors (..., 3) (``np.cross``'s values, a quarter of its overhead)."""
    return np.matmul(_skew(a), b[..., None])[..., 0]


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
