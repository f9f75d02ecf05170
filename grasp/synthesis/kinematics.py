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
#: Link shapes whose bounding sphere is at least this far [m] from the object are not passed
#: to coal; their distance is that lower bound (above every clearance threshold the search
#: tests, 5 mm at most).
FAR_BOUND = 1e-2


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
        self.centres = [np.array(s.geometry.aabb_center) for s in shapes]
        self.radii = np.array([float(s.geometry.aabb_radius) for s in shapes])
        self.first = np.array([i for i, _ in self.checker.pairs], dtype=int)
        self.second = np.array([j for _, j in self.checker.pairs], dtype=int)
        self.request = coal.DistanceRequest()
        self.request.enable_signed_distance = True

    def __call__(self) -> tuple[FloatArray, FloatArray]:
        """Signed distances [m] (n_pairs,) and ``∂d/∂q`` rows (n_pairs, nq)."""
        h = self.hand
        model, data = h.model, h.data
        shapes = self.checker.shapes
        poses = [data.oMi[s.joint_id] * s.placement for s in shapes]
        nq = h.nq
        n = self.first.size
        rows = np.zeros((n, nq))
        if n == 0:
            return np.zeros(0), rows
        C = np.array([M.act(c) for M, c in zip(poses, self.centres, strict=True)])
        ds = (
            np.linalg.norm(C[self.first] - C[self.second], axis=1)
            - self.radii[self.first]
            - self.radii[self.second]
        )
        jac: dict[int, FloatArray] = {}

        def point_jacobian(joint: int, p: FloatArray) -> FloatArray:
            if joint == 0:
                return np.zeros((3, nq))
            if joint not in jac:
                jac[joint] = np.asarray(
                    pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
                )
            J = jac[joint]
            return J[:3] - pin.skew(p - data.oMi[joint].translation) @ J[3:]

        tfs: dict[int, Any] = {}  # each shape's coal transform, once per call

        def transform(i: int) -> Any:
            if i not in tfs:
                tfs[i] = coal.Transform3s(poses[i].rotation, poses[i].translation)
            return tfs[i]

        for k in np.flatnonzero(ds <= SELF_BROAD_PHASE):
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
            hand's own piece pairs; ``clear_jac`` their gradients in ``x``.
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
    """

    def __init__(self, hand: Hand, obj: GraspObject, fingers: tuple[str, ...]) -> None:
        self.hand, self.obj, self.fingers = hand, obj, fingers
        self.tips = [hand.tip(f) for f in fingers]
        self.radii = np.array([t.radius for t in self.tips])
        self.collision = CollisionChecker(hand, obj, pin.SE3.Identity(), fingers)
        self.self_collision = SelfDistances(hand)
        self.joint_of_shape = [s.joint_id for s in self.collision.shapes]
        # bounding spheres of the link shapes (their frames) for the far-shape shortcut;
        # not for a mesh, whose coal pieces (hulls of parts) reach outside its surface
        self.far_shortcut = obj.shape != "mesh"
        shapes = self.collision.shapes
        for sh in shapes:
            sh.geometry.computeLocalAABB()
        self.shape_centres = np.array([sh.geometry.aabb_center for sh in shapes])
        self.shape_radii = np.array([float(sh.geometry.aabb_radius) for sh in shapes])

    def evaluate(self, position: FloatArray, rpy: FloatArray, q: FloatArray) -> StartEval:
        """Forward kinematics, contacts, constraints and derivatives at ``(position, rpy, q)``."""
        h = self.hand
        model, data = h.model, h.data
        q = h.forward(q)
        nq = h.nq
        n = 6 + nq
        pos = np.asarray(position, dtype=float)
        Rb = rpy_to_matrix(rpy)
        T = pin.SE3(Rb, pos)
        k = len(self.tips)
        C, A, POLE = np.zeros((k, 3)), np.zeros((k, 3)), np.zeros((k, 3))
        dc, da = np.zeros((k, 3, n)), np.zeros((k, 3, n))
        Jw_all = np.zeros((k, 3, nq))
        for i, tip in enumerate(self.tips):
            oMf = data.oMf[tip.frame_id]
            Rt = Rb @ oMf.rotation
            c = pos + Rb @ oMf.act(tip.offset)
            C[i], A[i], POLE[i] = c, Rt @ tip.axis, Rt @ tip.pole
            J = np.asarray(
                pin.getFrameJacobian(model, data, tip.frame_id, pin.LOCAL_WORLD_ALIGNED)
            ).reshape(6, -1)  # a one-joint model gives a (6,) array
            r_b = oMf.act(tip.offset) - oMf.translation
            Jc = Rb @ (J[:3] - pin.skew(r_b) @ J[3:])
            Jw = Rb @ J[3:]
            Jw_all[i] = Jw
            dc[i, :, :3] = np.eye(3)
            dc[i, :, 3:6] = -pin.skew(c - pos)
            dc[i, :, 6:] = Jc
            Sa = -pin.skew(A[i])
            da[i, :, 3:6] = Sa
            da[i, :, 6:] = Sa @ Jw
        # one normal query for c and its central-difference neighbours c ± h e_j (the
        # object's queries are elementwise: the same values as separate calls, fewer calls)
        E = np.eye(3) * FD_STEP
        normals = self.obj.normal_at(
            np.concatenate([C[:, None, :], C[:, None, :] + E[None], C[:, None, :] - E[None]], 1)
        )  # (k, 7, 3)
        P, R, N = contact_geometry(self.obj, C, A, normals=normals[:, 0])
        gaps = np.atleast_1d(self.obj.signed_distance(C)) - self.radii
        gap_jac = np.einsum("ka,kan->kn", N, dc)
        # pads: z · pole with z = -n(c); dz/dc by central differences of the normal
        Dn = np.transpose((normals[:, 1:4] - normals[:, 4:7]) / (2 * FD_STEP), (0, 2, 1))
        pads = np.einsum("ka,ka->k", -N, POLE)
        dpole = np.zeros((k, 3, n))
        for i in range(k):
            Sp = -pin.skew(POLE[i])
            dpole[i, :, 3:6] = Sp
            dpole[i, :, 6:] = Sp @ Jw_all[i]
        dz = -np.einsum("kab,kbn->kan", Dn, dc)
        pad_jac = np.einsum("ka,kan->kn", POLE, dz) + np.einsum("ka,kan->kn", -N, dpole)
        # Jacobians at the contact points (for joint torques): v_p = v_c + ω × (p − c)
        Jp = np.zeros((k, 6, nq))
        for i in range(k):
            Jp[i, :3] = dc[i, :, 6:] - pin.skew(P[i] - C[i]) @ Jw_all[i]
            Jp[i, 3:] = Jw_all[i]
        clear, clear_jac, n_obj = self._clearances(T, pos, n)
        return StartEval(
            pos.copy(),
            np.asarray(rpy, dtype=float).copy(),
            q.copy(),
            C,
            A,
            POLE,
            P,
            R,
            N,
            gaps,
            gap_jac,
            pads,
            pad_jac,
            dc,
            da,
            Jp,
            clear,
            clear_jac,
            n_obj,
        )

    def _witnesses(self, T: pin.SE3) -> tuple[FloatArray, FloatArray, FloatArray]:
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
        if self.far_shortcut and m:
            data = self.hand.data
            centres = np.array(
                [
                    (T * data.oMi[sh.joint_id] * sh.placement).act(c)
                    for sh, c in zip(shapes, self.shape_centres, strict=True)
                ]
            )
            bound = np.atleast_1d(self.obj.signed_distance(centres)) - self.shape_radii
            near = bound < FAR_BOUND
            d[~near] = bound[~near]
        for j in np.flatnonzero(near):
            d[j], pw[j], nw[j], _ = cc._distance(shapes[j])
        return d, pw, nw

    def _clearances(self, T: pin.SE3, pos: FloatArray, n: int):
        """Link-object then self distances [m] and their gradients in ``x``."""
        h = self.hand
        model, data = h.model, h.data
        d, pw, nw = self._witnesses(T)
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
        sd, sjac = self.self_collision()
        srows = np.zeros((sd.size, n))
        srows[:, 6:] = sjac
        return np.concatenate([d, sd]), np.vstack([rows, srows]), d.size


def objective_gradient(
    hob: HandOnObject, ev: StartEval, d_points: FloatArray, d_frames: FloatArray
) -> FloatArray:
    """``∂J/∂x`` (n,) from the engine's ``∂J/∂p_i`` (k, 3) and ``∂J/∂R_i`` (k, 3, 3).

    The contact map ``(c, a) → (p, R)`` is differentiated by central differences of
    :func:`contact_geometry` contracted with the engine's gradients (theory §8), then
    chained with ``∂c/∂x`` and ``∂a/∂x``.
    """
    h = FD_STEP
    E = np.eye(3) * h
    Cp = ev.centres[:, None, :] + E[None]
    Cm = ev.centres[:, None, :] - E[None]
    Ab = np.broadcast_to(ev.axes[:, None, :], Cp.shape)
    Cb = np.broadcast_to(ev.centres[:, None, :], Cp.shape)
    # the four perturbed sets in one call (elementwise queries: the values of four calls)
    P4, R4, _ = contact_geometry(
        hob.obj,
        np.stack([Cp, Cm, Cb, Cb]),
        np.stack([Ab, Ab, ev.axes[:, None, :] + E[None], ev.axes[:, None, :] - E[None]]),
    )
    Pp, Pm = P4[0], P4[1]
    Rp, Rm, Rap, Ram = R4[0], R4[1], R4[2], R4[3]
    s_c = (
        np.einsum("ka,kja->kj", d_points, Pp - Pm) + np.einsum("kab,kjab->kj", d_frames, Rp - Rm)
    ) / (2 * h)
    s_a = np.einsum("kab,kjab->kj", d_frames, Rap - Ram) / (2 * h)
    return np.einsum("kj,kjn->n", s_c, ev.dc) + np.einsum("kj,kjn->n", s_a, ev.da)


def rotate_rpy(rpy: FloatArray, theta: FloatArray) -> FloatArray:
    """The rpy of ``exp([θ]×) R(rpy)`` (a world-axes rotation increment θ [rad])."""
    R = pin.exp3(np.asarray(theta, dtype=float)) @ rpy_to_matrix(rpy)
    return np.asarray(pin.rpy.matrixToRpy(R), dtype=float)
